"""Study: strip against panel coupling (docs/method.md §8).

1. the sample (config/sample_vehicle.yaml; docs/method.md §8 also keeps the previous sample's
   figures from when this read test/data/legacy_sample_vehicle.yaml): the exact boundary
   (λ and kind) with the strip and the panel coupling, without and with the aerodynamic
   damping, on the coarse and the default mesh;
2. the flared slender beam of test_aero_coupling: the strip and panel boundaries beside
   slender-body theory without and with its curvature term 2q S α′.

    .venv/bin/python bench/bench_coupling.py          (about a minute)
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from test_aero_coupling import divergence_of, flared_beam, slender_body_stiffness  # noqa: E402

from launchdiv_ros.core.io import load_vehicle  # noqa: E402
from launchdiv_ros.core.loads import strip_matrices  # noqa: E402
from launchdiv_ros.core.pipeline import prepare, run_divergence  # noqa: E402

SAMPLE = ROOT / "config" / "sample_vehicle.yaml"


def sample_study(resolution: str) -> None:
    vehicle = load_vehicle(str(SAMPLE))
    prepared = prepare(vehicle, resolution, aero_coupling="panel")
    rows = {}
    for coupling in ("strip", "panel"):
        for damping in (False, True):
            report = run_divergence(vehicle, prepared=prepared, with_alpha_study=False,
                                    aero_coupling=coupling, aero_damping=damping)
            rows[coupling, damping] = report.boundary
            print(f"sample {resolution:8s} {coupling:5s} damping={damping!s:5s} "
                  f"{report.boundary.kind:10s} {report.boundary.lambda_N:10.1f} N", flush=True)
    for damping in (False, True):
        ratio = rows["panel", damping].lambda_N / rows["strip", damping].lambda_N - 1.0
        print(f"  panel/strip − 1 (damping={damping}): {100 * ratio:+.2f} %")


def beam_study() -> None:
    vehicle = flared_beam()
    prepared = prepare(vehicle, "coarse", aero_coupling="panel")
    basis, loads = prepared.basis, prepared.loads
    strip = divergence_of(basis, loads, strip_matrices(basis.deflection, basis.slope,
                                                       loads).stiffness)
    panel = divergence_of(basis, loads, prepared.matrices.stiffness)
    sbt = divergence_of(basis, loads, slender_body_stiffness(vehicle, basis, False))
    sbt_curved = divergence_of(basis, loads, slender_body_stiffness(vehicle, basis, True))
    print(f"flared beam: strip {strip:.1f} N, panel {panel:.1f} N "
          f"({100 * (panel / strip - 1):+.2f} %)")
    print(f"  slender body: without curvature {sbt:.1f} N, with {sbt_curved:.1f} N "
          f"({100 * (sbt_curved / sbt - 1):+.2f} %)")
    print(f"  panel vs slender body: strip {100 * (strip / sbt - 1):+.2f} %, "
          f"coupled {100 * (panel / sbt_curved - 1):+.2f} %")


def main() -> int:
    beam_study()
    for resolution in ("coarse", "default"):
        sample_study(resolution)
    return 0


if __name__ == "__main__":
    sys.exit(main())
