"""The vehicle files the tests use besides the ones they build.

``LEGACY_SAMPLE`` is the previous sample vehicle (160 mm, L/D 23, no propellant): the tests that
assert its numbers (λ_div, the boundary, the loads, the modes, the report) read it. The sample
itself (config/sample_vehicle.yaml, the package's default) is a burning sounding rocket with its
motor and trajectory beside it.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LEGACY_SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
SAMPLE_MOTOR = ROOT / "config" / "sample_motor.eng"
SAMPLE_TRAJECTORY = ROOT / "config" / "sample_trajectory.csv"
