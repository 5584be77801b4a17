"""Benchmark of the panel solver: assembly, solve and their ratio to a plain LU solve.

Run: ``.venv/bin/python bench/bench_aero.py [--quick]``. For the previous sample vehicle
(test/data/legacy_sample_vehicle.yaml) at each mesh resolution it prints the panel count, the
unknowns actually solved (the y → −y half system), the assembly and solve times (best of
several runs) and the ratio
(assembly + solve) / (numpy LU solve of a random dense matrix of P × P), measured in the same
run so the machine's load cancels. Targets: default resolution ≥ 2000 panels in
< 2 s, ratio ≤ 3. It then prints the memory model and how far the panel count goes in 8 GB.
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
from launchdiv_ros.core.aero.solver import clear_cache, solve_flow, unit_solution
from launchdiv_ros.core.io import load_vehicle

SAMPLE = Path(__file__).resolve().parent.parent / "test" / "data" / "legacy_sample_vehicle.yaml"
MEMORY_BUDGET = 8e9  # bytes


def numpy_lu_seconds(size: int, repeats: int) -> float:
    """Best time of numpy.linalg.solve (LAPACK getrf + getrs) on a random size × size system."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((size, size)) + size**0.5 * np.eye(size)
    b = rng.standard_normal((size, 2))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        np.linalg.solve(a, b)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse and default only")
    args = parser.parse_args()
    vehicle = load_vehicle(str(SAMPLE))
    names = ["coarse", "default"] if args.quick else ["coarse", "default", "fine"]
    print(f"sample vehicle {vehicle.name}, M = {vehicle.flight.mach:g}")
    print(f"{'resolution':>10} {'panels':>7} {'unknowns':>8} {'assembly s':>11} {'solve s':>8} "
          f"{'total s':>8} {'LU(P) s':>8} {'ratio':>6} {'LU(P/2) s':>9} {'ratio½':>7}")
    rows = []
    for name in names:
        mesh = mesh_vehicle(vehicle.geometry, Resolution.preset(name))
        repeats = 3 if mesh.panel_count < 5000 else 2
        best = None
        for _ in range(repeats):
            clear_cache()
            unit = unit_solution(mesh, vehicle.flight.mach)
            if best is None or unit.assembly_seconds + unit.solve_seconds < \
                    best.assembly_seconds + best.solve_seconds:
                best = unit
        assert best is not None
        lu_full = numpy_lu_seconds(mesh.panel_count, repeats)
        lu_half = numpy_lu_seconds(best.unknowns, repeats)
        total = best.assembly_seconds + best.solve_seconds
        rows.append((name, mesh.panel_count, total))
        print(f"{name:>10} {mesh.panel_count:7d} {best.unknowns:8d} {best.assembly_seconds:11.3f} "
              f"{best.solve_seconds:8.3f} {total:8.3f} {lu_full:8.3f} {total / lu_full:6.2f} "
              f"{lu_half:9.3f} {total / lu_half:7.2f}")

    default = next(r for r in rows if r[0] == "default")
    verdict = "met" if default[1] >= 2000 and default[2] < 2.0 else "NOT met"
    print(f"target default ≥ 2000 panels in < 2 s: {verdict} ({default[1]} panels, "
          f"{default[2]:.2f} s)")

    # An α sweep reuses the cached unit solutions: the flow at any α is a linear combination.
    mesh = mesh_vehicle(vehicle.geometry, Resolution.preset("default"))
    solve_flow(mesh, vehicle.flight.mach, 0.0)  # solves (or finds) the unit solutions once
    start = time.perf_counter()
    for alpha_deg in np.linspace(-10.0, 10.0, 41):
        solve_flow(mesh, vehicle.flight.mach, np.radians(alpha_deg))
    print(f"α sweep of 41 incidences on the cached default solution: "
          f"{time.perf_counter() - start:.3f} s")

    # Memory: the folded half matrix (P/2)² float64 = 2 P² bytes is the only O(P²) store (LU
    # works in place); an assembly block is bounded (_BLOCK_ENTRIES entries × ~12 arrays).
    # tracemalloc sees numpy's buffers.
    sizes, peaks = [], []
    for name in names[-2:]:
        mesh = mesh_vehicle(vehicle.geometry, Resolution.preset(name))
        clear_cache()
        tracemalloc.start()
        unit_solution(mesh, vehicle.flight.mach)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        sizes.append(mesh.panel_count)
        print(f"peak traced memory of one solve, {name} ({mesh.panel_count} panels): "
              f"{peaks[-1] / 1e9:.3f} GB")
    # The O(P²) store is exactly the half matrix: 8 bytes × (P/2)² = 2·P²; the rest is the
    # bounded assembly block, measured as the remainder at the largest mesh.
    a = 2.0
    b = max(peaks[-1] - a * sizes[-1] ** 2, 0.0)
    max_panels = int(((MEMORY_BUDGET - b) / a) ** 0.5)
    lu_small = numpy_lu_seconds(2000, 2)
    projected = lu_small * (max_panels / 2 / 2000) ** 3
    print(f"memory model 2·P² B + {b / 1e6:.0f} MB: 8 GB holds about {max_panels} panels "
          f"({max_panels // 2} unknowns); its LU alone would take ≈ {projected:.0f} s here "
          f"(n³ from LU(2000) = {lu_small:.3f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
