"""Study: mesh convergence of the finned sample's C_Nα and x_cp at M 0 (docs/validation.md).

The presets, the family R (every count ×√2 per step, fin span included) with Richardson
estimates through three meshes of unequal ratio, and the fin counts alone on the default body.

    .venv/bin/python bench/bench_convergence.py          (about two minutes; R4 alone ~1 min)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from test_aero_loads import richardson  # noqa: E402

from launchdiv_ros.core.aero.mesh import Resolution  # noqa: E402
from launchdiv_ros.core.aero.sections import loads_mesh, sectional_slopes  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402

SAMPLE = ROOT / "config" / "sample_vehicle.yaml"


def solve(vehicle, resolution: Resolution) -> tuple[float, float]:
    start = time.perf_counter()
    mesh = loads_mesh(vehicle, resolution)
    loads = sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length, 0.0,
                             float(vehicle.reference.area),
                             float(vehicle.reference.diameter)).loads
    r = resolution
    print(f"({r.axial}, {r.circumferential}, {r.chordwise}, {r.spanwise}) {mesh.panel_count:6d} "
          f"panels  C_Nα {loads.total_cn_alpha:.4f}  x_cp {loads.x_cp:.4f} m  "
          f"{time.perf_counter() - start:.1f} s", flush=True)
    return loads.total_cn_alpha, loads.x_cp


def main() -> int:
    vehicle = load_vehicle(str(SAMPLE))
    for name in ("default", "fine"):
        solve(vehicle, Resolution.preset(name))
    chords = np.array([12, 17, 24, 34])
    family = np.array([solve(vehicle, Resolution(4 * c, 2 * c, c, c)) for c in chords])
    for first in (0, 1):
        picked = slice(first, first + 3)
        for column, name in ((0, "C_Nα"), (1, "x_cp")):
            order, limit = richardson(1.0 / chords[picked], family[picked, column])
            print(f"Richardson R{first + 1}–R{first + 3} {name}: {limit:.4f} (p = {order:.2f})")
    for chord, span in ((12, 16), (12, 32), (12, 64), (16, 32), (24, 32)):
        solve(vehicle, Resolution(48, 24, chord, span))
    return 0


if __name__ == "__main__":
    sys.exit(main())
