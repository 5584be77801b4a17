"""Benchmark of the supersonic panel solver: assembly + marching solve against a dense LU.

Run: ``.venv/bin/python bench/bench_supersonic.py [--quick] [--study]``. For the previous
sample vehicle (test/data/legacy_sample_vehicle.yaml, as in docs/supersonic.md) at M = 2 and
each mesh resolution it prints the panel and triangle counts, the unknowns (every
vertex unknown of the full model, N, and the rows the y → −y half model solves), the block
structure, the influence evaluations by kind, the times (best of a few fresh solves, the
kernels compiled first; the discretisation — triangles, clones, control points — depends on
the mesh only, is cached with it and is timed apart) and the ratio (assembly + solve) / (numpy
LU solve of a random dense matrix of N and of the half model's size), measured in the same
run. Target: default resolution ≤ 0.5 × LU(N).

``--study`` adds the mesh refinement study of the sample (coarse, default, fine and one finer
mesh) at M = 1.5, 2 and 3 with Richardson estimates, and the engineering estimate of
core.aero.supersonic_reference beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
from launchdiv_ros.core.aero.sections import integrate_slopes
from launchdiv_ros.core.aero.supersonic_reference import vehicle_estimate
from launchdiv_ros.core.aero.supersonic_solver import (
    clear_cache,
    solve_flow,
    unit_solution,
    vertex_discretization,
)
from launchdiv_ros.core.io import load_vehicle

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_aero import numpy_lu_seconds

SAMPLE = Path(__file__).resolve().parent.parent / "test" / "data" / "legacy_sample_vehicle.yaml"
MACH = 2.0
#: The refinement study's meshes: the three presets and one finer.
STUDY = {"coarse": Resolution.preset("coarse"), "default": Resolution.preset("default"),
         "fine": Resolution.preset("fine"),
         "finer": Resolution(axial=150, circumferential=56, chordwise=28, spanwise=16)}


def single_thread_lu_seconds(sizes: list[int], repeats: int = 5) -> list[float]:
    """numpy_lu_seconds with BLAS held to one thread (the march is single-threaded; a
    multithreaded LU on a shared machine can be slowed down by other work), measured in a
    child process of this run so that the thread count applies from the start."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); "
            "from bench_aero import numpy_lu_seconds; "
            "print(json.dumps([numpy_lu_seconds(int(n), int(sys.argv[2])) "
            "for n in sys.argv[3:]]))")
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).resolve().parent),
                          str(repeats), *map(str, sizes)], env=env, check=True,
                         capture_output=True, text=True).stdout
    return [float(v) for v in json.loads(out)]


def _mesh(vehicle: object, name: str) -> object:
    return mesh_vehicle(vehicle.geometry, STUDY[name], fin_section="biconvex")


def timing(vehicle: object, names: list[str]) -> None:
    load = Path("/proc/loadavg")
    average = load.read_text().split()[0] if load.exists() else "?"
    print(f"sample vehicle {vehicle.name}, M = {MACH:g} (load average {average})")
    print(f"{'mesh':>8} {'panels':>6} {'tri':>6} {'N':>6} {'half':>5} {'blocks':>6} "
          f"{'comp':>5} {'big':>4} {'exact':>7} {'3/12pt':>7} {'far':>8} {'disc s':>6} "
          f"{'asm ms':>7} {'solve ms':>8} {'LU(N) ms':>8} {'1 thr':>7} {'ratio':>6} "
          f"{'LU(½) ms':>8} {'ratio':>6}")
    warm = _mesh(vehicle, "coarse")
    unit_solution(warm, MACH)  # compiles (or loads) the kernels
    sizes, totals, rows = [], [], []
    for name in names:
        mesh = _mesh(vehicle, name)
        start = time.perf_counter()
        d = vertex_discretization(mesh)
        discretize_s = time.perf_counter() - start
        best = None
        for _ in range(5 if mesh.panel_count < 5000 else 3):
            clear_cache()
            vertex_discretization(mesh)  # mesh-only, cached with the mesh
            unit = unit_solution(mesh, MACH)
            if best is None or (unit.assembly_seconds + unit.solve_seconds
                                < best.assembly_seconds + best.solve_seconds):
                best = unit
        assert best is not None and best.marching is not None
        rows.append((name, mesh, d, best, discretize_s))
    one = single_thread_lu_seconds([r[2].unknown_count for r in rows])
    for (name, mesh, d, best, discretize_s), lu_one in zip(rows, one, strict=True):
        total = best.assembly_seconds + best.solve_seconds
        lu_n = min(numpy_lu_seconds(d.unknown_count, 5), lu_one)
        lu_half = numpy_lu_seconds(best.unknowns, 5)
        s = best.marching
        sizes.append(d.unknown_count)
        totals.append(total)
        print(f"{name:>8} {mesh.panel_count:6d} {s.triangles:6d} {s.full_unknowns:6d} "
              f"{s.unknowns:5d} {s.blocks:6d} {s.components:5d} {s.largest_component:4d} "
              f"{s.exact_pairs:7d} {s.middle_pairs:7d} {s.far_pairs:8d} {discretize_s:6.2f} "
              f"{1e3 * best.assembly_seconds:7.1f} {1e3 * best.solve_seconds:8.1f} "
              f"{1e3 * lu_n:8.1f} {1e3 * lu_one:7.1f} {total / lu_n:6.2f} "
              f"{1e3 * lu_half:8.1f} {total / lu_half:6.2f}")
    print("LU(N): the faster of numpy's LU with the default BLAS threads and with one thread "
          "(the '1 thr' column); ratios are (asm + solve) / LU")
    if len(sizes) >= 2:
        slope = np.polyfit(np.log(sizes), np.log(totals), 1)[0]
        print(f"assembly + solve ∝ N^{slope:.2f} over {', '.join(names)} (O(N²) influence "
              "evaluations; dense LU is O(N³))")


def study(vehicle: object) -> None:
    area, length = float(vehicle.reference.area), float(vehicle.reference.diameter)
    for mach in (1.5, 2.0, 3.0):
        reference = vehicle_estimate(vehicle, mach)
        print(f"M = {mach:g}: estimate C_Nα {reference.cn_alpha:.3f} x_cp "
              f"{reference.x_cp:.3f} m (nose {reference.nose_cn_alpha:.3f}, fins "
              f"{reference.fins_cn_alpha:.3f}, carry-over {reference.body_cn_alpha:.3f}; "
              f"K_W(B) {reference.k_wb:.3f}, K_B(W) {reference.k_bw:.3f}, slender "
              f"{reference.k_bw_slender:.3f})")
        rows = []
        for name in STUDY:
            mesh = _mesh(vehicle, name)
            flow = solve_flow(mesh, mach, 0.0)
            loads, _ = integrate_slopes(mesh, flow.dcp_dalpha, vehicle.structure.x,
                                        vehicle.geometry.length, mach, area, length)
            fins = np.asarray(mesh.component) >= 2
            force = -(flow.dcp_dalpha * mesh.areas * mesh.normals[:, 2])
            h = 1.0 / math.sqrt(mesh.panel_count)
            rows.append((name, mesh.panel_count, h, loads.total_cn_alpha, loads.x_cp,
                         force[fins].sum() / area, force[~fins].sum() / area))
            print(f"  {name:>8} {mesh.panel_count:6d} panels: C_Nα {loads.total_cn_alpha:.4f} "
                  f"x_cp {loads.x_cp:.4f} m (fin panels {rows[-1][5]:.3f}, body panels "
                  f"{rows[-1][6]:.3f}); error against the estimate "
                  f"{100 * (loads.total_cn_alpha / reference.cn_alpha - 1):+.1f} %")
        # Richardson from the last three meshes, h ∝ P^(-1/2) (not a constant ratio): fit
        # C = C∞ + a h^p through the three points.
        (_, _, h1, c1, x1, *_), (_, _, h2, c2, x2, *_), (_, _, h3, c3, x3, *_) = rows[-3:]
        def gap(p: float, c: tuple[float, ...] = (c1, c2, c3),
                h: tuple[float, ...] = (h1, h2, h3)) -> float:
            return (c[0] - c[1]) / (c[1] - c[2]) - (h[0]**p - h[1]**p) / (h[1]**p - h[2]**p)

        try:
            p = brentq(gap, 0.2, 6.0)
            a = (c2 - c3) / (h2**p - h3**p)
            limit = c3 - a * h3**p
            print(f"  Richardson (default, fine, finer): order {p:.2f}, C_Nα → {limit:.3f} "
                  f"({100 * (limit / reference.cn_alpha - 1):+.1f} % against the estimate); "
                  f"x_cp changes {x2 - x1:+.4f}, {x3 - x2:+.4f} m")
        except ValueError:
            print("  Richardson: the last three meshes are not in a monotone range")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse and default only")
    parser.add_argument("--study", action="store_true", help="also the refinement study")
    args = parser.parse_args()
    vehicle = load_vehicle(str(SAMPLE))
    timing(vehicle, ["coarse", "default"] if args.quick else ["coarse", "default", "fine"])
    if args.study:
        study(vehicle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
