"""A RocketPy ``Rocket`` as a vehicle (core/io/rocketpy_rocket.py).

The reader only reads attributes, so most of it is tested on stand-ins with RocketPy's class
and attribute names (fast, and RocketPy need not be installed). One test builds a real Rocket
with a motor; it skips cleanly when the optional extra is absent
(``pip install -e ".[validation]"``), and is slow (importing RocketPy takes seconds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import pytest

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.io.rocketpy_rocket import import_rocketpy, vehicle_from_rocketpy
from launchdiv_ros.core.io.writer import vehicle_differences


class NoseCone:
    def __init__(self, length: float, kind: str, base_radius: float, power: float | None = None,
                 bluffness: float | None = None) -> None:
        self.length, self.kind, self.base_radius = length, kind, base_radius
        self.power, self.bluffness, self.name = power, bluffness, "Nose Cone"


class TrapezoidalFins:
    def __init__(self, n: int = 4, root_chord: float = 0.12, tip_chord: float = 0.06,
                 span: float = 0.11, sweep_length: float = 0.06, cant_angle: float = 0.0) -> None:
        self.n, self.root_chord, self.tip_chord, self.span = n, root_chord, tip_chord, span
        self.sweep_length, self.cant_angle, self.name = sweep_length, cant_angle, "Fins"


class Tail:
    def __init__(self, top_radius: float, bottom_radius: float, length: float) -> None:
        self.top_radius, self.bottom_radius, self.length = top_radius, bottom_radius, length
        self.name = "Tail"


class EllipticalFins:
    name = "Ellipse"


class EmptyMotor:
    pass


@dataclass
class FakeRocket:
    """RocketPy's Calisto example's airframe, without its motor (tail_to_nose)."""

    surfaces: list[tuple[Any, tuple[float, float, float]]] = field(default_factory=lambda: [
        (NoseCone(0.55829, "vonKarman", 0.0635), (0.0, 0.0, 1.278)),
        (TrapezoidalFins(), (0.0, 0.0, -1.04956)),
        (Tail(0.0635, 0.0435, 0.06), (0.0, 0.0, -1.194656))])
    radius: float = 0.0635
    mass: float = 14.426
    I_11_without_motor: float = 6.321
    center_of_mass_without_motor: float = 0.0
    _csys: int = 1
    motor: Any = field(default_factory=EmptyMotor)

    @property
    def aerodynamic_surfaces(self) -> list[tuple[Any, tuple[float, float, float]]]:
        return self.surfaces


OPTIONS = {"mach": 0.6, "wall_thickness": 0.003, "material": "Fiberglass",
           "fin_thickness": 0.004, "lambda_sweep": [20000.0, 25000.0]}


def test_calisto_airframe_maps_geometry_and_keeps_mass_centre_and_inertia(tmp_path) -> None:
    imported = import_rocketpy(FakeRocket(), stations=20, **OPTIONS)
    vehicle = imported.vehicle
    geometry = vehicle.geometry
    assert geometry.nose.shape == "von_karman"
    assert geometry.nose.length == 0.55829 and geometry.nose.diameter == 0.127
    # x from the nose tip: the tail's top at 1.278 + 1.194656, 0.06 long
    assert geometry.length == pytest.approx(1.278 + 1.194656 + 0.06, abs=1e-12)
    assert geometry.sections[-1].aft_diameter == pytest.approx(0.087)
    assert geometry.fins.root_leading_edge_x == pytest.approx(1.278 + 1.04956, abs=1e-12)
    assert geometry.fins.thickness == 0.004
    s = vehicle.structure
    assert s.total_mass == pytest.approx(14.426, rel=1e-12)
    assert s.centre_of_mass == pytest.approx(1.278, rel=1e-12)
    assert s.pitch_inertia == pytest.approx(6.321, rel=1e-10)
    # EI of the 3 mm glass-fibre wall on the cylinder: E π (R⁴ − r⁴)/4
    ei = 1.8e10 * math.pi * (0.0635**4 - 0.0605**4) / 4
    cylinder = (s.x[:-1] > 0.6) & (s.x[1:] < 2.4)
    assert s.flexural_rigidity[cylinder] == pytest.approx(ei, rel=1e-12)
    path = imported.write(tmp_path / "calisto.yaml")
    assert vehicle_differences(load_vehicle(str(path)), vehicle) == []
    assert "spread along the body with the smooth (quadratic) line density" in path.read_text()


def test_nose_to_tail_orientation_gives_the_same_vehicle() -> None:
    flipped = FakeRocket(surfaces=[(s, (0.0, 0.0, -z)) for s, (_, _, z) in FakeRocket().surfaces],
                         _csys=-1)
    a = vehicle_from_rocketpy(FakeRocket(), stations=10, **OPTIONS)
    b = vehicle_from_rocketpy(flipped, stations=10, **OPTIONS)
    assert vehicle_differences(a, b) == []


def test_uniform_rigidity_and_refusals() -> None:
    options = {k: v for k, v in OPTIONS.items() if k not in ("wall_thickness", "material")}
    vehicle = vehicle_from_rocketpy(FakeRocket(), stations=8, flexural_rigidity=2e4, **options)
    assert vehicle.structure.flexural_rigidity == pytest.approx([2e4] * 7, rel=1e-14)
    with pytest.raises(InputError, match="holds no stiffness"):
        vehicle_from_rocketpy(FakeRocket(), stations=8, **options)
    with pytest.raises(InputError, match="no thickness; give fin_thickness"):
        vehicle_from_rocketpy(FakeRocket(), stations=8, mach=0.6, flexural_rigidity=2e4)
    rocket = FakeRocket()
    rocket.surfaces[0] = (NoseCone(0.5, "lvhaack", 0.0635), (0.0, 0.0, 1.278))
    with pytest.raises(InputError, match="nose cone 'Nose Cone': kind 'lvhaack' cannot be mapped"):
        vehicle_from_rocketpy(rocket, **OPTIONS)
    rocket = FakeRocket()
    rocket.surfaces.append((EllipticalFins(), (0.0, 0.0, -0.5)))
    with pytest.raises(InputError, match="EllipticalFins 'Ellipse': elliptical fins cannot"):
        vehicle_from_rocketpy(rocket, **OPTIONS)
    rocket = FakeRocket(I_11_without_motor=40.0)  # far more than any mass on 2.5 m can have
    with pytest.raises(InputError, match="match no non-negative smooth mass distribution"):
        vehicle_from_rocketpy(rocket, **OPTIONS)


@pytest.mark.slow
def test_real_rocketpy_rocket_with_its_motor(tmp_path) -> None:
    rocketpy = pytest.importorskip("rocketpy")
    motor = rocketpy.SolidMotor(
        thrust_source=[[0, 1500.0], [3.9, 1500.0]], dry_mass=1.815,
        dry_inertia=(0.125, 0.125, 0.002), nozzle_radius=0.033, grain_number=5,
        grain_density=1815, grain_outer_radius=0.033, grain_initial_inner_radius=0.015,
        grain_initial_height=0.12, grain_separation=0.005, grains_center_of_mass_position=0.397,
        center_of_dry_mass_position=0.317, nozzle_position=0, burn_time=3.9,
        throat_radius=0.011, coordinate_system_orientation="nozzle_to_combustion_chamber")
    rocket = rocketpy.Rocket(radius=0.0635, mass=14.426, inertia=(6.321, 6.321, 0.034),
                             power_off_drag=0.5, power_on_drag=0.5,
                             center_of_mass_without_motor=0,
                             coordinate_system_orientation="tail_to_nose")
    rocket.add_motor(motor, position=-1.255)
    rocket.add_nose(length=0.55829, kind="vonKarman", position=1.278)
    rocket.add_trapezoidal_fins(n=4, root_chord=0.12, tip_chord=0.06, span=0.11,
                                position=-1.04956)
    rocket.add_tail(top_radius=0.0635, bottom_radius=0.0435, length=0.06, position=-1.194656)
    # burnout: the rocket's dry mass, its centre and inertia (RocketPy's I_11 is about it)
    dry = vehicle_from_rocketpy(rocket, stations=20, **OPTIONS).structure
    assert dry.total_mass == pytest.approx(rocket.dry_mass, rel=1e-12)
    assert dry.centre_of_mass == pytest.approx(1.278 - rocket.center_of_dry_mass_position,
                                               rel=1e-12)
    assert dry.pitch_inertia == pytest.approx(rocket.dry_I_11, rel=1e-10)
    # one second into the burn: RocketPy's I_11 is about the centre of dry mass, the
    # vehicle's about the centre of the whole mass: they differ by M d². RocketPy tabulates its
    # functions of time, and its centre of mass and the propellant's agree to its interpolation
    # (about 1e-7 m), not to round-off.
    t = 1.0
    burning = import_rocketpy(rocket, stations=20, motor_time=t, **OPTIONS)
    s = burning.vehicle.structure
    mass = float(rocket.total_mass(t))
    d = float(rocket.center_of_mass(t)) - rocket.center_of_dry_mass_position
    assert s.total_mass == pytest.approx(mass, rel=1e-12)
    assert s.centre_of_mass == pytest.approx(1.278 - float(rocket.center_of_mass(t)), rel=1e-6)
    assert s.pitch_inertia == pytest.approx(float(rocket.I_11(t)) - mass * d * d, rel=1e-6)
    path = burning.write(tmp_path / "calisto_burning.yaml")
    assert vehicle_differences(load_vehicle(str(path)), burning.vehicle) == []
