"""Benchmark of the panel solver: assembly, solve, loads and their ratios to a plain LU solve.

Run: ``.venv/bin/python bench/bench_aero.py [--quick]``. For the previous sample vehicle's
(test/data/legacy_sample_vehicle.yaml) loads mesh (the one the station loads are solved on) at
each resolution it prints the panel count, the unknowns actually solved (the y → −y half
system), the influence assembly (compiled kernel, and the numpy blocks it replaced for
comparison), the solve (LU factorisation and substitution), the loads (surface velocities,
pressures, the segment integration: the rest of ``station_loads``), each the best of several
runs, and the ratios to numpy's LU solve of a random dense system of the same unknowns,
measured in the same run so the machine's load cancels. Targets: assembly ≤ 1 × LU on the
default mesh; assembly + solve + loads ≤ 3 × LU on the default and fine meshes; the default
mesh ≥ 2000 panels in < 2 s. Then what a fresh process pays for its first compiled assembly,
the α sweep, the memory model.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from launchdiv_ros.core.aero import sections, solver
from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
from launchdiv_ros.core.aero.solver import clear_cache, solve_flow, unit_solution
from launchdiv_ros.core.io import load_vehicle

SAMPLE = Path(__file__).resolve().parent.parent / "test" / "data" / "legacy_sample_vehicle.yaml"
MEMORY_BUDGET = 8e9  # bytes
ASSEMBLY_TARGET = 1.0  # × LU, default mesh
END_TO_END_TARGET = 3.0  # × LU, default and fine meshes

# A fresh interpreter's first compiled assembly of the default mesh: the numba import and the
# load of the cached machine code come on top of the arithmetic.
FRESH = """
import time, numpy as np
from launchdiv_ros.core.aero import solver
from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
from launchdiv_ros.core.io import load_vehicle
vehicle = load_vehicle({path!r})
mesh = mesh_vehicle(vehicle.geometry, Resolution.preset("default"))
rows = solver._symmetry_representatives(mesh)
images = np.asarray(mesh.mirror_index)[rows]
times = []
for _ in range(2):
    start = time.perf_counter()
    solver._assemble(mesh, rows, solver.BASE_STREAM_TUBE, images, compiled=True)
    times.append(time.perf_counter() - start)
print(*times)
"""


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


def numpy_assembly_seconds(mesh, mach: float) -> float:
    """One assembly of the half system by the numpy blocks (the path the kernel replaced)."""
    stretched = mesh.stretched(1.0 / np.sqrt(1.0 - mach * mach))
    rows = solver._symmetry_representatives(stretched)
    images = np.asarray(stretched.mirror_index)[rows]
    start = time.perf_counter()
    solver._assemble(stretched, rows, solver.BASE_STREAM_TUBE, images, compiled=False)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse and default only")
    args = parser.parse_args()
    vehicle = load_vehicle(str(SAMPLE))
    mach = vehicle.flight.mach
    names = ["coarse", "default"] if args.quick else ["coarse", "default", "fine"]
    print(f"sample vehicle {vehicle.name}, M = {mach:g}; times are the best of the repeats, "
          f"ratios against LU(N) of the N unknowns solved, in this run")
    print(f"{'resolution':>10} {'panels':>7} {'N':>5} {'assembly':>9} {'(numpy)':>8} "
          f"{'solve':>7} {'loads':>7} {'total':>7} {'LU(N)':>7} {'asm/LU':>7} {'total/LU':>8}")
    rows = []
    status = 0
    for name in names:
        mesh = sections.loads_mesh(vehicle, name)
        # Best of 9 on the small meshes: their 20–60 ms vary by 3× with the machine's other load.
        repeats = 9 if mesh.panel_count < 5000 else 2
        best = None
        for _ in range(repeats):
            clear_cache()
            start = time.perf_counter()
            sections.station_loads(vehicle, resolution=name)
            total = time.perf_counter() - start
            unit = unit_solution(mesh, mach)  # cached: the solve just done
            loads = total - unit.assembly_seconds - unit.solve_seconds
            if best is None or total < best[0]:
                best = (total, unit.assembly_seconds, unit.solve_seconds, loads, unit.unknowns)
        assert best is not None
        total, assembly, solve, loads, unknowns = best
        reference = numpy_assembly_seconds(mesh, mach)
        lu = numpy_lu_seconds(unknowns, repeats + 2)
        rows.append((name, mesh.panel_count, assembly + solve))
        print(f"{name:>10} {mesh.panel_count:7d} {unknowns:5d} {assembly:9.3f} {reference:8.3f} "
              f"{solve:7.3f} {loads:7.3f} {total:7.3f} {lu:7.3f} {assembly / lu:7.2f} "
              f"{total / lu:8.2f}")
        if name == "default":
            met = assembly / lu <= ASSEMBLY_TARGET
            status |= not met
            print(f"{'':>10} target assembly ≤ {ASSEMBLY_TARGET:g} × LU(N) on the default mesh: "
                  f"{'met' if met else 'NOT met'} ({assembly / lu:.2f})")
        if name in ("default", "fine"):
            met = total / lu <= END_TO_END_TARGET
            status |= not met
            print(f"{'':>10} target assembly + solve + loads ≤ {END_TO_END_TARGET:g} × LU(N) on "
                  f"the {name} mesh: {'met' if met else 'NOT met'} ({total / lu:.2f})")

    fresh = subprocess.run([sys.executable, "-c", FRESH.format(path=str(SAMPLE))],
                           capture_output=True, text=True, check=True).stdout.split()
    first, second = (float(t) for t in fresh)
    print(f"a fresh process's first compiled assembly (default mesh): {first:.3f} s, its "
          f"second {second:.3f} s: the numba import and the cached code's load cost "
          f"{first - second:.2f} s once per process (the first compile after an install or an "
          f"edit of influence_kernels.py takes ~10 s more and is cached)")

    default = next(r for r in rows if r[0] == "default")
    verdict = "met" if default[1] >= 2000 and default[2] < 2.0 else "NOT met"
    status |= verdict != "met"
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
    if not args.quick:
        status |= large_meshes()
    return status


CURRENT_SAMPLE = Path(__file__).resolve().parent.parent / "config" / "sample_vehicle.yaml"
CONVERGED_TARGET_S = 10.0
CONVERGED_TOLERANCE = 0.01  # of the Richardson limit of C_Nα
LARGE_CHORDWISE, LARGE_TARGET_S = 46, 60.0  # the family's (184, 92, 46, 46): 40,204 panels
LARGE_RUN = """
import time
from launchdiv_ros.core.aero import sections, solver
from launchdiv_ros.core.aero.mesh import Resolution
from launchdiv_ros.core.io import load_vehicle
vehicle = load_vehicle({sample!r})
mesh = sections.loads_mesh(vehicle, Resolution(4 * {c}, 2 * {c}, {c}, {c}))
loads = sections.sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length, {mach},
                                  float(vehicle.reference.area),
                                  float(vehicle.reference.diameter)).loads
system = next(reversed(solver._SYSTEMS.values()))
print(mesh.panel_count, system.linear_solver, system.assembly_seconds, system.factor_seconds,
      loads.total_cn_alpha)
"""


def large_meshes() -> int:
    """The current sample at its flight point: the family R2–R4 (every count ×√2) timed cold,
    its Richardson limit of C_Nα, the cheapest mesh within 1 % of it against the 10 s target,
    and 40,000 panels solved in a fresh process against the 60 s and 8 GB targets."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "test"))
    from test_aero_loads import richardson

    vehicle = load_vehicle(str(CURRENT_SAMPLE))
    mach = float(vehicle.flight.mach)

    def cold(resolution: Resolution) -> tuple[int, float, float]:
        mesh = sections.loads_mesh(vehicle, resolution)
        clear_cache()
        start = time.perf_counter()
        loads = sections.sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length,
                                          mach, float(vehicle.reference.area),
                                          float(vehicle.reference.diameter)).loads
        return mesh.panel_count, time.perf_counter() - start, float(loads.total_cn_alpha)

    print(f"large meshes: {vehicle.name}, M = {mach:g}, one cold solve each "
          "(the in-process cache cleared first)")
    chords = np.array([17, 24, 34])
    family = []
    for c in chords:
        panels, seconds, cn = cold(Resolution(4 * c, 2 * c, c, c))
        family.append((panels, seconds, cn))
        print(f"  R ({4 * c}, {2 * c}, {c}, {c}): {panels} panels, {seconds:.1f} s, "
              f"C_Nα {cn:.4f}")
    order, limit = richardson(1.0 / chords, np.array([f[2] for f in family]))
    candidate = Resolution(48, 24, 17, 12)
    panels, seconds, cn = cold(candidate)
    error = cn / limit - 1.0
    met = abs(error) <= CONVERGED_TOLERANCE and seconds < CONVERGED_TARGET_S
    print(f"  Richardson limit {limit:.4f} (p = {order:.2f}); (48, 24, 17, 12): {panels} panels "
          f"in {seconds:.2f} s, C_Nα {cn:.4f} ({100 * error:+.2f} %): target within "
          f"{100 * CONVERGED_TOLERANCE:g} % in < {CONVERGED_TARGET_S:g} s "
          f"{'met' if met else 'MISSED'} ({seconds / CONVERGED_TARGET_S:.2f} × the budget)")
    # 40,000 panels: one cold solve in a fresh process, its wall time and peak resident memory.
    c = LARGE_CHORDWISE
    start = time.perf_counter()
    child = subprocess.run([sys.executable, "-c", LARGE_RUN.format(sample=str(CURRENT_SAMPLE),
                                                                   c=c, mach=mach)],
                           capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    panels, solver_kind, assembly, preconditioner, cn = child.stdout.split()
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024.0
    large_met = wall < LARGE_TARGET_S and peak < MEMORY_BUDGET
    print(f"  ({4 * c}, {2 * c}, {c}, {c}): {panels} panels by {solver_kind} in {wall:.1f} s "
          f"(process start and mesh included; assembly {float(assembly):.1f} s, preconditioner "
          f"{float(preconditioner):.1f} s), peak resident {peak / 1e9:.2f} GB, "
          f"C_Nα {float(cn):.4f}: "
          f"target < {LARGE_TARGET_S:g} s and < {MEMORY_BUDGET / 1e9:g} GB "
          f"{'met' if large_met else 'MISSED'} ({wall / LARGE_TARGET_S:.2f} × the time, "
          f"{peak / MEMORY_BUDGET:.2f} × the memory)")
    # Memory model of the iterative path: the doublet and source half matrices, 2 × 8 B × (P/2)²
    # = 4 P² B, plus what the rest of a solve holds, read off this run.
    rest = max(peak - 4.0 * int(panels) ** 2, 0.0)
    largest = int(((MEMORY_BUDGET - rest) / 4.0) ** 0.5)
    print(f"  memory model 4·P² B + {rest / 1e9:.2f} GB: 8 GB holds about {largest} panels")
    return 0 if met and large_met else 1


if __name__ == "__main__":
    sys.exit(main())
