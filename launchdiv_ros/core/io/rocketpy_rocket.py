"""A RocketPy ``Rocket`` as a vehicle, in Python: :func:`vehicle_from_rocketpy`.

RocketPy is an optional extra (``pip install -e ".[validation]"``); this module never imports
it: it reads the attributes of the Rocket it is given (duck typing), so it imports, and the rest
of the package runs, without RocketPy.

What a RocketPy Rocket holds, and how each part is mapped (docs/vehicle-config.md, "Importing
from OpenRocket / RocketPy"):

- **Geometry.** The nose cone (its kind mapped as the OpenRocket reader maps shapes: conical,
  tangent ogive, elliptical, Von Kármán, a power series of power 1; LV-Haack, the parabolic
  series, other powers and a blunted tip are refused), a cylinder of the rocket's radius, and
  each ``Tail`` as a conical transition. Positions are the Rocket's own coordinate system, either
  orientation; x is measured from the nose tip aft. The body ends at the aft-most of the tails,
  the fins' trailing edge and the motor's nozzle.
- **Fins.** One trapezoidal fin set (uncanted); RocketPy gives no fin thickness, so
  ``fin_thickness`` (m) is required when the rocket has fins. Elliptical and free-form fins,
  generic surfaces and air brakes are refused by name.
- **Masses.** A Rocket knows its mass without motor (kg), the centre of that mass and its pitch
  inertia I_11 about it (kg·m²), not how the mass is spread. The importer spreads it along the
  body with the smooth (quadratic) line density that has exactly that mass, centre and inertia
  (each slice a thin shell at the body radius, for its own section inertia); a rocket whose
  numbers no non-negative such density matches is refused. The motor (when there is one) is a
  point mass at its centre of dry mass with its own dry inertia, plus the propellant at
  ``motor_time`` s when given (else none: burnout).
- **Stiffness.** RocketPy holds none: give the airframe's ``wall_thickness`` (m) and its
  ``material`` (a name in the materials table) or ``elastic_modulus`` (Pa) (EI from the wall at
  every x, nose included), or a uniform ``flexural_rigidity`` (N·m²).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io.airframe import (
    DEFAULT_STATIONS,
    Airframe,
    FinSpec,
    FlightChoice,
    Shell,
)
from launchdiv_ros.core.io.imported import ImportedVehicle, finish
from launchdiv_ros.core.io.lumping import Distributed, Piece, PointMass, quadrature
from launchdiv_ros.core.io.materials import MaterialTable, load_materials
from launchdiv_ros.core.vehicle import Vehicle

FloatArray = NDArray[np.float64]

_NOSE_KINDS = {"conical": "cone", "ogive": "tangent_ogive", "tangent": "tangent_ogive",
               "tangentogive": "tangent_ogive", "elliptical": "ellipsoid",
               "vonkarman": "von_karman"}
_REFUSED = {"EllipticalFins": "elliptical fins cannot be mapped to the trapezoidal fin set",
            "FreeFormFins": "free-form fins cannot be mapped to the trapezoidal fin set",
            "GenericSurface": "a generic surface is aerodynamic coefficients, not a geometry "
                              "the panel method can mesh",
            "LinearGenericSurface": "a generic surface is aerodynamic coefficients, not a "
                                    "geometry the panel method can mesh",
            "AirBrakes": "air brakes are not part of the vehicle file's geometry"}
# Two radii or positions closer than this (m) are the same.
TOLERANCE_M = 1e-6


def _axial(position: Any) -> float:
    """The axial coordinate (m) of a RocketPy position: a Vector (x, y, z), a tuple, or a
    number."""
    if isinstance(position, int | float):
        return float(position)
    try:
        return float(position[2])
    except (TypeError, IndexError, KeyError):
        return float(position.z)


def _value(function_or_number: Any, t: float | None = None) -> float:
    """A RocketPy Function at ``t`` (or its constant), or a number."""
    if isinstance(function_or_number, int | float):
        return float(function_or_number)
    if callable(function_or_number):
        return float(function_or_number(0.0 if t is None else t))
    return float(function_or_number)


def _nose_shape(nose: Any) -> str:
    kind = str(nose.kind).replace(" ", "").replace("_", "").lower()
    bluffness = getattr(nose, "bluffness", None)
    if bluffness not in (None, 0, 0.0):
        raise InputError(f"RocketPy nose cone {nose.name!r}: a blunted tip (bluffness "
                         f"{bluffness:g}) cannot be mapped")
    if kind == "powerseries" and abs(float(nose.power) - 1.0) <= 1e-9:
        return "cone"
    if kind in _NOSE_KINDS:
        return _NOSE_KINDS[kind]
    detail = (f"a power series of power {nose.power:g} (only 1, a cone)" if kind == "powerseries"
              else f"kind {nose.kind!r}")
    raise InputError(f"RocketPy nose cone {nose.name!r}: {detail} cannot be mapped; the vehicle "
                     "file has cone, tangent_ogive, ellipsoid and von_karman")


def _motor(rocket: Any) -> Any | None:
    motor = getattr(rocket, "motor", None)
    if motor is None or type(motor).__name__ == "EmptyMotor":
        return None
    return motor


def _surfaces(rocket: Any) -> tuple[Any, list[tuple[Any, float]], list[tuple[Any, float]]]:
    """(the nose and its axial coordinate, the tails, the fin sets), each with its
    coordinate in the Rocket's system."""
    nose, tails, fins = None, [], []
    for surface, position in rocket.aerodynamic_surfaces:
        kind = type(surface).__name__
        name = getattr(surface, "name", kind)
        if kind in _REFUSED:
            raise InputError(f"RocketPy {kind} {name!r}: {_REFUSED[kind]}")
        if kind == "NoseCone":
            if nose is not None:
                raise InputError(f"RocketPy nose cone {name!r}: a second nose cone")
            nose = (surface, _axial(position))
        elif kind == "Tail":
            tails.append((surface, _axial(position)))
        elif kind == "TrapezoidalFins":
            fins.append((surface, _axial(position)))
        elif kind != "RailButtons":
            raise InputError(f"RocketPy {kind} {name!r}: not a surface the importer maps")
    if nose is None:
        raise InputError("the RocketPy rocket has no nose cone")
    return nose, tails, fins


def _smooth_mass(name: str, length: float, radius: Any, mass: float, centre: float,
                 inertia: float, breaks: Sequence[float]) -> Distributed:
    """The quadratic line density on [0, L] (m) with ``mass`` (kg), centre ``centre`` (m) and
    pitch inertia ``inertia`` about it (kg·m²), each slice a thin shell at ``radius(x)``."""
    x, w = quadrature([0.0, *(b for b in breaks if 0.0 < b < length), length])
    xi = 2.0 * x / length - 1.0
    basis = np.array([np.ones_like(xi), xi, 0.5 * (3.0 * xi * xi - 1.0)])
    r = radius(x)
    rows = np.array([basis @ w, basis @ (w * x),
                     basis @ (w * ((x - centre) ** 2 + 0.5 * r * r))])
    coefficients = np.linalg.solve(rows, np.array([mass, mass * centre, inertia]))

    def density(at: FloatArray) -> FloatArray:
        u = 2.0 * np.asarray(at, dtype=float) / length - 1.0
        return coefficients[0] + coefficients[1] * u + coefficients[2] * 0.5 * (3 * u * u - 1)

    grid = np.linspace(0.0, length, 2001)
    if np.min(density(grid)) < 0.0:
        uniform_inertia = mass * (length**2 / 12.0 + (centre - length / 2.0) ** 2)
        raise InputError(f"the RocketPy rocket's mass {mass:g} kg, centre of mass x = "
                         f"{centre:.4g} m from the nose tip and I_11 = {inertia:g} kg·m² match no "
                         f"non-negative smooth mass distribution along its {length:.4g} m body "
                         f"(a uniform one about that centre would have {uniform_inertia:.4g} "
                         "kg·m²); check the inertia and the centre of mass")
    return Distributed(name, 0.0, length, density,
                       lambda at: density(at) * 0.5 * radius(np.asarray(at)) ** 2,
                       tuple(breaks))


def airframe_from_rocketpy(rocket: Any, *, wall_thickness: float | None = None,
                           material: str | None = None, elastic_modulus: float | None = None,
                           flexural_rigidity: float | None = None,
                           fin_thickness: float | None = None, motor_time: float | None = None,
                           materials: MaterialTable | None = None,
                           name: str = "rocketpy_rocket") -> Airframe:
    """The :class:`~.airframe.Airframe` of a RocketPy Rocket (see the module docstring; m, kg,
    Pa, N·m², s)."""
    (nose, z_nose), tails, fin_sets = _surfaces(rocket)
    csys = float(getattr(rocket, "_csys", 1))

    def x_of(z: float) -> float:
        return (z_nose - z) * csys

    radius = float(rocket.radius)
    notes: list[str] = []
    modulus, source, wall = _stiffness_inputs(wall_thickness, material, elastic_modulus,
                                              flexural_rigidity, materials, notes)
    shells: list[Shell] = []
    base = float(nose.base_radius)
    if abs(base - radius) > TOLERANCE_M:
        raise InputError(f"RocketPy nose cone {nose.name!r}: base radius {base:g} m differs from "
                         f"the rocket's radius {radius:g} m: a step in the outline")
    shells.append(Shell(str(nose.name), "nose", 0.0, float(nose.length), 0.0, base, wall, 0.0,
                        material or "given", modulus, source, _nose_shape(nose)))
    ends = [float(nose.length)]
    fins = None
    if len(fin_sets) > 1:
        raise InputError(f"RocketPy fins {fin_sets[1][0].name!r}: a second fin set; the vehicle "
                         "file holds one")
    if fin_sets:
        surface, z = fin_sets[0]
        if abs(float(getattr(surface, "cant_angle", 0.0))) > 1e-9:
            raise InputError(f"RocketPy fins {surface.name!r}: canted fins cannot be mapped")
        if fin_thickness is None:
            raise InputError(f"RocketPy fins {surface.name!r}: a RocketPy fin set has no "
                             "thickness; give fin_thickness (m)")
        fins = FinSpec(str(surface.name), int(surface.n), float(surface.root_chord),
                       float(surface.tip_chord), float(surface.span),
                       float(surface.sweep_length), x_of(z), float(fin_thickness), 0.0)
        ends.append(fins.root_leading_edge_x + fins.root_chord)
        notes.append("assumed: geometry.fins.thickness = "
                     f"{fin_thickness:g} m: given (RocketPy has no fin thickness)")
    motor = _motor(rocket)
    if motor is not None:
        ends.append(x_of(float(rocket.nozzle_position)))
    current = base
    at = float(nose.length)
    for surface, z in sorted(tails, key=lambda item: x_of(item[1])):
        top = x_of(z)
        if abs(float(surface.top_radius) - current) > TOLERANCE_M:
            raise InputError(f"RocketPy tail {surface.name!r}: top radius "
                             f"{float(surface.top_radius):g} m differs from the body's "
                             f"{current:g} m there: a step in the outline")
        if top > at + TOLERANCE_M:
            shells.append(Shell("body tube", "section", at, top - at, current, current, wall,
                                0.0, material or "given", modulus, source))
        elif top < at - TOLERANCE_M:
            raise InputError(f"RocketPy tail {surface.name!r}: starts at x = {top:.6g} m, inside "
                             "the nose or another tail")
        length = float(surface.length)
        shells.append(Shell(str(surface.name), "section", top, length, current,
                            float(surface.bottom_radius), wall, 0.0, material or "given",
                            modulus, source))
        at, current = top + length, float(surface.bottom_radius)
    end = max(ends)
    if end > at + TOLERANCE_M:
        if current == 0.0:
            raise InputError("the RocketPy rocket's fins or nozzle lie aft of a tail that closes "
                             "the body")
        shells.append(Shell("body tube", "section", at, end - at, current, current, wall, 0.0,
                            material or "given", modulus, source))
    if flexural_rigidity is not None:
        shells = [_with_rigidity(s, flexural_rigidity) for s in shells]
    length = shells[-1].x1
    profile = _outline(shells)
    centre = x_of(float(rocket.center_of_mass_without_motor))
    pieces: list[Piece] = [_smooth_mass("rocket (without motor)", length, profile,
                                        float(rocket.mass), centre,
                                        float(rocket.I_11_without_motor),
                                        [s.x1 for s in shells[:-1]])]
    notes.append("mapped: the rocket's mass without motor spread along the body with the "
                 "smooth (quadratic) line density that keeps its mass, centre of mass and I_11 "
                 "(a RocketPy Rocket holds no mass distribution)")
    if motor is not None:
        dry_at = x_of(float(rocket.motor_center_of_dry_mass_position))
        pieces.append(PointMass("motor (dry)", dry_at, float(motor.dry_mass),
                                float(motor.dry_I_11)))
        notes.append("mapped: the motor's dry mass a point mass at its centre of dry mass, with "
                     "its own dry I_11")
        if motor_time is None:
            notes.append("left out: the propellant (burnout); give motor_time (s) for the "
                         "propellant at that time")
        else:
            pieces.append(PointMass("propellant", x_of(_value(rocket.center_of_propellant_position,
                                                              motor_time)),
                                    _value(motor.propellant_mass, motor_time),
                                    _value(motor.propellant_I_11, motor_time)))
            notes.append(f"mapped: the propellant at t = {motor_time:g} s, a point mass at its "
                         "centre with its own I_11")
    notes.append("left out: rail buttons and parachutes as geometry (their mass is in the "
                 "rocket's)")
    return Airframe(name, f"a RocketPy Rocket (radius {radius:g} m, mass without motor "
                          f"{float(rocket.mass):g} kg)", tuple(shells), tuple(pieces),
                    2.0 * radius, fins, tuple(notes))


def _stiffness_inputs(wall: float | None, material: str | None, modulus: float | None,
                      rigidity: float | None, table: MaterialTable | None, notes: list[str]
                      ) -> tuple[float, str, float | None]:
    if rigidity is not None:
        if any(v is not None for v in (wall, material, modulus)):
            raise InputError("give flexural_rigidity alone, or wall_thickness with material or "
                             "elastic_modulus")
        notes.append(f"assumed: structure.flexural_rigidity = {rigidity:g} N·m² on every span: "
                     "given")
        return 1.0, "given", None  # the spans take the given EI (_with_rigidity)
    if wall is None or (material is None) == (modulus is None):
        raise InputError("the RocketPy rocket holds no stiffness: give wall_thickness (m) with "
                         "material (a materials table name) or elastic_modulus (Pa), or a "
                         "uniform flexural_rigidity (N·m²)")
    if not wall > 0.0:
        raise InputError(f"wall_thickness = {wall!r}: must be > 0 m")
    if material is not None:
        found = (table or load_materials()).modulus(material, "RocketPy airframe")
        notes.append(f"assumed: E = {found.elastic_modulus_Pa:.4g} Pa for {found.name} (the "
                     f"airframe, wall {wall:g} m): {found.source}")
        return found.elastic_modulus_Pa, found.source, float(wall)
    from launchdiv_ros.core import limits

    limits.ELASTIC_MODULUS_PA.check("elastic_modulus", modulus)
    notes.append(f"assumed: E = {modulus:g} Pa (the airframe, wall {wall:g} m): given")
    return float(modulus), "given", float(wall)  # type: ignore[arg-type]


def _with_rigidity(shell: Shell, rigidity: float) -> Shell:
    from dataclasses import replace

    return replace(shell, rigidity=float(rigidity))


def _outline(shells: list[Shell]) -> Any:
    def radius(x: FloatArray) -> FloatArray:
        xs = np.asarray(x, dtype=float)
        out = np.zeros_like(xs)
        for shell in shells:
            inside = (xs >= shell.x0) & (xs <= shell.x1)
            out = np.where(inside, shell.radius(xs), out)
        return out

    return radius


def import_rocketpy(rocket: Any, *, stations: int = DEFAULT_STATIONS, mach: float,
                    alpha_deg: float | None = None, reference_lambda: float | None = None,
                    lambda_sweep: str | Sequence[float] = "auto",
                    wall_thickness: float | None = None, material: str | None = None,
                    elastic_modulus: float | None = None,
                    flexural_rigidity: float | None = None, fin_thickness: float | None = None,
                    motor_time: float | None = None,
                    materials: MaterialTable | str | Path | None = None,
                    name: str = "rocketpy_rocket") -> ImportedVehicle:
    """A RocketPy Rocket as an :class:`~.imported.ImportedVehicle` (the Vehicle, its file's
    text and notes; ``.write(path)`` writes the file). ``mach`` the flight Mach number,
    ``alpha_deg`` α0 (deg, default 5), ``reference_lambda`` λ_ref (N, default q∞·A_ref at sea
    level), ``lambda_sweep`` "auto" or λ values (N); the rest as the module docstring says."""
    table = materials if isinstance(materials, MaterialTable) or materials is None \
        else load_materials(materials)
    airframe = airframe_from_rocketpy(
        rocket, wall_thickness=wall_thickness, material=material,
        elastic_modulus=elastic_modulus, flexural_rigidity=flexural_rigidity,
        fin_thickness=fin_thickness, motor_time=motor_time, materials=table, name=name)
    return finish(airframe, stations=stations,
                  flight=FlightChoice(mach, alpha_deg, reference_lambda),
                  lambda_sweep=lambda_sweep)


def vehicle_from_rocketpy(rocket: Any, *, stations: int = DEFAULT_STATIONS,
                          **options: Any) -> Vehicle:
    """The validated :class:`~launchdiv_ros.core.vehicle.Vehicle` of a RocketPy Rocket on
    ``stations`` stations; ``options`` as :func:`import_rocketpy` (``mach`` required, and the
    airframe's stiffness: ``wall_thickness`` with ``material`` or ``elastic_modulus``, or
    ``flexural_rigidity``; ``fin_thickness`` with fins)."""
    return import_rocketpy(rocket, stations=stations, **options).vehicle
