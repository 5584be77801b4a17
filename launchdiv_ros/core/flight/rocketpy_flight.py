"""The trajectory of a vehicle flown by RocketPy (6-DOF), from the vehicle file and a thrust curve.

RocketPy is an optional dependency (``pip install -e ".[trajectory]"``): this module imports it
only inside :func:`fly`, so the rest of the package never needs it.

What the vehicle file gives RocketPy:

- the outer shape: the reference radius, the nose (its shape and length), every conical section
  as a RocketPy tail (a cylinder needs none), the fins (count, chords, span, sweep, position);
- the dry rocket: the structure's burnt-out masses (``mass − propellant_mass``), their centre of
  mass and pitch inertia about it (Σ m (x − x_cg)² + Σ J); the motor carries the propellant
  only (its dry mass is 0: the case, the nozzle and the fins are stations of the structure);
- the propellant: its mass Σ p_j, at its centroid, as RocketPy's cylindrical chamber whose
  height is chosen so that the chamber's pitch inertia about the centroid equals the stations'
  (Σ p (x − x_p)² + Σ p_J);
- the thrust: the motor file's curve; the mass flow follows the thrust (RocketPy's
  ``GenericMotor``: a constant exhaust velocity, the total impulse over the propellant mass).

What it does not give, and :class:`FlightAssumptions` states (each lands in the CSV header):
the drag coefficient against Mach number, the launch site (elevation, rail length, rail
inclination and heading), the atmosphere (RocketPy's standard atmosphere, no wind), the roll
inertia, the nozzle exit radius. The flight ends at apogee: the envelope is the ascent's.
"""

from __future__ import annotations

import itertools
import math
import time as clock
from dataclasses import dataclass, field

import numpy as np

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, UnsupportedError
from launchdiv_ros.core.flight.trajectory import Trajectory
from launchdiv_ros.core.io.rasp_motor import ThrustCurve
from launchdiv_ros.core.vehicle import Vehicle

#: A slender finned rocket's zero-lift drag coefficient against Mach number, on π d²/4: the
#: subsonic value of a fineness-20 body with four fins (skin friction about 0.25, base drag
#: 0.12, fins 0.08), the transonic rise of the wave drag to a peak at M ≈ 1.1, its fall as
#: 1/√(M² − 1) above. A representative curve, not a measured one: give the vehicle's own with
#: ``--drag-curve`` (CSV: mach, cd) when it is known.
DEFAULT_DRAG_CURVE: tuple[tuple[float, float], ...] = (
    (0.0, 0.45), (0.6, 0.45), (0.8, 0.47), (0.9, 0.52), (1.0, 0.66), (1.1, 0.72), (1.2, 0.70),
    (1.5, 0.62), (2.0, 0.52), (2.5, 0.45), (3.0, 0.40), (4.0, 0.34), (5.0, 0.31))
_NOSE_KINDS = {"tangent_ogive": "tangent", "cone": "conical", "von_karman": "von karman",
               "ellipsoid": "elliptical"}


@dataclass(frozen=True)
class FlightAssumptions:
    """What RocketPy needs and the vehicle file does not hold (SI units, angles in degrees).

    Attributes:
        drag_curve: (Mach, C_D on the reference area) pairs, Mach increasing, used with the
            motor off and on (no base-drag reduction under thrust).
        drag_source: where the curve comes from (one line).
        elevation_m: the launch site above mean sea level. rail_length_m: the launch rail.
        inclination_deg: the rail from the horizontal (90 vertical). heading_deg: from north.
        latitude_deg: the site's latitude (gravity). max_time_s: the longest flight flown.
        sample_burn_s, sample_coast_s: the output spacing during the burn (plus 1 s) and after.
    """

    drag_curve: tuple[tuple[float, float], ...] = DEFAULT_DRAG_CURVE
    drag_source: str = ("the representative curve of core.flight.rocketpy_flight."
                        "DEFAULT_DRAG_CURVE (0.45 subsonic, 0.72 at M 1.1, 0.40 at M 3)")
    elevation_m: float = 0.0
    rail_length_m: float = 6.0
    inclination_deg: float = 85.0
    heading_deg: float = 0.0
    latitude_deg: float = 0.0
    max_time_s: float = 600.0
    sample_burn_s: float = 0.01
    sample_coast_s: float = 0.1

    def __post_init__(self) -> None:
        mach = [m for m, _ in self.drag_curve]
        if len(mach) < 2 or any(b <= a for a, b in itertools.pairwise(mach)):
            raise InputError("drag curve: needs at least 2 points, Mach strictly increasing")
        if any(not (math.isfinite(cd) and cd > 0.0) for _, cd in self.drag_curve):
            raise InputError("drag curve: every C_D must be finite and > 0")
        for name, value, bound in (("--elevation", self.elevation_m, limits.ELEVATION_M),
                                   ("--rail-length", self.rail_length_m, limits.RAIL_LENGTH_M),
                                   ("--inclination", self.inclination_deg,
                                    limits.RAIL_INCLINATION_DEG),
                                   ("--heading", self.heading_deg, limits.HEADING_DEG),
                                   ("--latitude", self.latitude_deg, limits.LATITUDE_DEG)):
            if not bound.contains(float(value)):
                raise InputError(f"{name} = {value!r}: {bound.rule}")

    def notes(self) -> list[str]:
        """The assumptions as comment lines of the trajectory CSV."""
        return [f"drag: {self.drag_source}; C_D(M) = "
                + ", ".join(f"{m:g}:{cd:g}" for m, cd in self.drag_curve)
                + " (motor off and on)",
                f"launch site: elevation {self.elevation_m:g} m, latitude {self.latitude_deg:g}"
                f" deg, rail {self.rail_length_m:g} m at {self.inclination_deg:g} deg from the "
                f"horizontal, heading {self.heading_deg:g} deg",
                "atmosphere: RocketPy's standard atmosphere, no wind",
                "flight ends at apogee (the ascent); altitude_m above mean sea level"]


@dataclass(frozen=True)
class RocketPyFlight:
    """A trajectory flown by RocketPy and what it rests on.

    Attributes:
        trajectory: the CSV columns (time, altitude, Mach, q, propellant fraction, speed).
        notes: every assumption and the derived inputs, one line each (the CSV's comments).
        apogee_m: above mean sea level. apogee_time_s, max_mach, max_q_pa, burnout_time_s.
        wall_seconds: how long RocketPy took.
    """

    trajectory: Trajectory
    notes: tuple[str, ...]
    apogee_m: float
    apogee_time_s: float
    max_mach: float
    max_q_pa: float
    burnout_time_s: float
    wall_seconds: float
    inputs: dict[str, float] = field(default_factory=dict)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rocketpy")
    except PackageNotFoundError:
        return "(version unknown)"


def rocket_inputs(vehicle: Vehicle, motor: ThrustCurve) -> dict[str, float]:
    """The numbers the vehicle file gives RocketPy (SI; x from the nose tip, aft +)."""
    structure = vehicle.structure
    if not structure.has_propellant:
        raise InputError("structure.stations.propellant_mass: launchdiv trajectory needs the "
                         "propellant per station (what the motor burns)")
    dry = structure.burnt_out
    x = np.asarray(structure.x)
    p = np.asarray(structure.propellant_mass)
    p_inertia = np.asarray(structure.propellant_rotary_inertia)
    x_p = float(np.dot(p, x) / np.sum(p))
    mass_p = float(np.sum(p))
    inertia_p = float(np.dot(p, (x - x_p) ** 2) + np.sum(p_inertia))
    radius = vehicle.geometry.max_diameter / 2.0
    chamber_radius = 0.9 * radius  # the grain inside the case wall and its insulation
    # RocketPy's chamber is a solid cylinder, I = m (3 r² + h²)/12 about its centroid: the
    # height that gives the stations' own propellant pitch inertia.
    height = math.sqrt(max(12.0 * inertia_p / mass_p - 3.0 * chamber_radius**2, 1e-6))
    return {"radius_m": radius, "dry_mass_kg": dry.total_mass,
            "dry_centre_of_mass_m": dry.centre_of_mass, "dry_pitch_inertia_kg_m2":
            dry.pitch_inertia, "dry_roll_inertia_kg_m2": 0.5 * dry.total_mass * radius**2,
            "propellant_mass_kg": mass_p, "propellant_centroid_m": x_p,
            "propellant_pitch_inertia_kg_m2": inertia_p, "chamber_radius_m": chamber_radius,
            "chamber_height_m": height, "nozzle_radius_m": 0.35 * radius,
            "burn_time_s": motor.burn_time, "total_impulse_n_s": motor.total_impulse}


def fly(vehicle: Vehicle, motor: ThrustCurve,
        assumptions: FlightAssumptions | None = None) -> RocketPyFlight:
    """Fly ``vehicle`` on ``motor`` with RocketPy to apogee and sample its trajectory.

    UnsupportedError when RocketPy is not installed (the ``trajectory`` extra) or the geometry
    is an explicit profile (RocketPy builds a rocket from a nose and conical sections);
    InputError when the flight never leaves the rail or never rises.
    """
    try:
        import rocketpy
    except ImportError:
        raise UnsupportedError("launchdiv trajectory needs RocketPy: pip install -e "
                               "\".[trajectory]\" (rocketpy>=1.10,<2)") from None
    setup = assumptions or FlightAssumptions()
    geometry = vehicle.geometry
    if geometry.nose is None:
        raise UnsupportedError("geometry.profile: launchdiv trajectory builds the RocketPy "
                               "rocket from geometry.nose and geometry.sections")
    inputs = rocket_inputs(vehicle, motor)
    curve = [list(point) for point in setup.drag_curve]
    environment = rocketpy.Environment(latitude=setup.latitude_deg, longitude=0.0,
                                       elevation=setup.elevation_m)
    rocket = rocketpy.Rocket(
        radius=vehicle.reference.diameter / 2.0, mass=inputs["dry_mass_kg"],
        inertia=(inputs["dry_pitch_inertia_kg_m2"], inputs["dry_pitch_inertia_kg_m2"],
                 inputs["dry_roll_inertia_kg_m2"]),
        power_off_drag=curve, power_on_drag=curve,
        center_of_mass_without_motor=inputs["dry_centre_of_mass_m"],
        coordinate_system_orientation="nose_to_tail")
    nose = geometry.nose
    rocket.add_nose(length=nose.length, kind=_NOSE_KINDS[nose.shape], position=0.0,
                    base_radius=nose.diameter / 2.0)
    start, fore = nose.length, nose.diameter / 2.0
    for section in geometry.sections:
        aft = section.aft_diameter / 2.0
        if aft != fore:
            rocket.add_tail(top_radius=fore, bottom_radius=aft, length=section.length,
                            position=start)
        start, fore = start + section.length, aft
    fins = geometry.fins
    if fins is not None:
        rocket.add_trapezoidal_fins(n=fins.count, root_chord=fins.root_chord,
                                    tip_chord=fins.tip_chord, span=fins.span,
                                    position=fins.root_leading_edge_x,
                                    sweep_length=fins.sweep_length, cant_angle=0.0)
    thrust = np.column_stack([motor.time, motor.thrust]).tolist()
    engine = rocketpy.GenericMotor(
        thrust_source=thrust, burn_time=motor.burn_time,
        chamber_radius=inputs["chamber_radius_m"], chamber_height=inputs["chamber_height_m"],
        chamber_position=0.0, propellant_initial_mass=inputs["propellant_mass_kg"],
        nozzle_radius=inputs["nozzle_radius_m"], dry_mass=0.0,
        center_of_dry_mass_position=0.0, dry_inertia=(0.0, 0.0, 0.0),
        nozzle_position=0.0, coordinate_system_orientation="combustion_chamber_to_nozzle")
    rocket.add_motor(engine, position=inputs["propellant_centroid_m"])
    began = clock.perf_counter()
    flight = rocketpy.Flight(rocket=rocket, environment=environment,
                             rail_length=setup.rail_length_m,
                             inclination=setup.inclination_deg, heading=setup.heading_deg,
                             terminate_on_apogee=True, max_time=setup.max_time_s)
    wall = clock.perf_counter() - began
    apogee_time = float(flight.apogee_time)
    if not apogee_time > 0.0 or not float(flight.apogee) > setup.elevation_m:
        raise InputError(f"{motor.name}: the vehicle does not climb (apogee "
                         f"{float(flight.apogee):g} m); more thrust or less mass")
    burn_end = min(motor.burn_time + 1.0, apogee_time)
    times = np.unique(np.concatenate([
        np.arange(0.0, burn_end, setup.sample_burn_s),
        np.arange(burn_end, apogee_time, setup.sample_coast_s), [apogee_time]]))
    altitude = np.array([float(flight.z(t)) for t in times])
    mach = np.maximum([float(flight.mach_number(t)) for t in times], 0.0)
    q = np.maximum([float(flight.dynamic_pressure(t)) for t in times], 0.0)
    speed = np.maximum([float(flight.speed(t)) for t in times], 0.0)
    fraction = np.clip([float(engine.propellant_mass(t)) / inputs["propellant_mass_kg"]
                        for t in times], 0.0, 1.0)
    fraction = np.minimum.accumulate(fraction)  # propellant only burns: no round-off rise
    fraction[times >= motor.burn_time] = 0.0
    trajectory = Trajectory(time=times, altitude=altitude, mach=mach, dynamic_pressure=q,
                            propellant_fraction=fraction, speed=speed)
    peak = int(np.argmax(q))
    notes = [
        f"launchdiv trajectory: vehicle {vehicle.name}, motor {motor.name} "
        f"({motor.manufacturer}), RocketPy {_version()} (6-DOF)",
        f"rocket: dry mass {inputs['dry_mass_kg']:.4g} kg at x = "
        f"{inputs['dry_centre_of_mass_m']:.4g} m, pitch inertia "
        f"{inputs['dry_pitch_inertia_kg_m2']:.4g} kg m^2 (the structure burnt out); roll "
        f"inertia {inputs['dry_roll_inertia_kg_m2']:.3g} kg m^2 (m r^2/2, not in the vehicle "
        "file; no fin cant)",
        f"motor: propellant {inputs['propellant_mass_kg']:.4g} kg at x = "
        f"{inputs['propellant_centroid_m']:.4g} m (the stations' propellant), chamber "
        f"{inputs['chamber_radius_m']:.3g} m radius x {inputs['chamber_height_m']:.3g} m "
        f"(the stations' propellant pitch inertia {inputs['propellant_pitch_inertia_kg_m2']:.4g}"
        f" kg m^2), dry mass 0 (in the structure), nozzle exit radius "
        f"{inputs['nozzle_radius_m']:.3g} m (assumed); mass flow proportional to thrust",
        f"thrust: {motor.source or motor.name}, total impulse {motor.total_impulse:.6g} N s, "
        f"burn {motor.burn_time:g} s, header propellant {motor.propellant_mass_kg:g} kg",
        *setup.notes(),
        f"result: apogee {float(flight.apogee):.6g} m at {apogee_time:.4g} s, max Mach "
        f"{float(np.max(mach)):.4g}, max q {float(q[peak]):.6g} Pa at {times[peak]:.4g} s",
    ]
    return RocketPyFlight(trajectory=trajectory, notes=tuple(notes),
                          apogee_m=float(flight.apogee), apogee_time_s=apogee_time,
                          max_mach=float(np.max(mach)), max_q_pa=float(q[peak]),
                          burnout_time_s=motor.burn_time, wall_seconds=wall, inputs=inputs)
