"""RocketPy's Barrowman C_Nα and x_cp of the previous sample vehicle (the geometry of
test/data/legacy_sample_vehicle.yaml) at supersonic Mach numbers.

Run once (needs the ``validation`` extra: ``pip install -e ".[validation]"``):
``.venv/bin/python bench/rocketpy_supersonic.py``. The numbers are written into
docs/validation.md; no test needs RocketPy. RocketPy keeps the subsonic forms above M = 1:
nose C_Nα = 2 at x_cp = l − V/S, and the fins' Diederich planform formula with the 2D slope
2π/β, β = √(M² − 1) above M = 1.1, the interference factor K = 1 + r/(s + r) and the subsonic
fin centre of pressure.
"""

from __future__ import annotations

import importlib.metadata
import sys

from rocketpy import Rocket


def main() -> int:
    rocket = Rocket(radius=0.08, mass=100.0, inertia=(10.0, 10.0, 0.1), power_off_drag=0.5,
                    power_on_drag=0.5, center_of_mass_without_motor=2.0,
                    coordinate_system_orientation="nose_to_tail")
    nose = rocket.add_nose(length=0.64, kind="tangent", position=0.0)
    fins = rocket.add_trapezoidal_fins(n=4, root_chord=0.24, tip_chord=0.12, span=0.16,
                                       position=3.42, sweep_length=0.12)
    rocket.evaluate_center_of_pressure()
    print(f"RocketPy {importlib.metadata.version('rocketpy')}: sample vehicle")
    print(f"{'M':>4} {'C_Nα':>8} {'x_cp m':>8} {'nose':>6} {'fins':>7} {'fin x_cp':>8}")
    for mach in (0.0, 0.8, 1.5, 2.0, 3.0):
        print(f"{mach:4.1f} {rocket.total_lift_coeff_der(mach):8.3f} "
              f"{rocket.cp_position(mach):8.3f} {nose.clalpha(mach):6.3f} "
              f"{fins.clalpha(mach):7.3f} {3.42 + fins.cpz:8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
