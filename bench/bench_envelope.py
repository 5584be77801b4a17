"""Benchmark of the flight envelope on the sample: 50 flight times, cold and warm caches.

Run: ``.venv/bin/python bench/bench_envelope.py [--points N] [--resolution R]``. Prints

1. the cold envelope (no mesh, no panel solve, no mode cached): the wall time and where it goes
   (panel solves, TMM, exact boundary, slope criterion), the panel solves per node Mach number
   and the TMM solves per propellant state (each must be 1: no point solved twice);
2. the warm envelope: every point looked up again through ``Envelope.lambda_div_at(time)`` (no
   solve at all), and a second envelope on the same vehicle sharing nothing but the panel
   solver's own cache of unit solutions;
3. the Mach grid's interpolation error: the station slopes and the exact boundary from the
   interpolated loads against a direct panel solve at Mach numbers between the nodes.

Target: the cold envelope under 10 s on this machine. Every registered aerodynamic method is
measured, its solves timed apart; points in the band no method covers are flagged and cost
nothing.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core import envelope as envelope_module  # noqa: E402
from launchdiv_ros.core.aero import methods, solver  # noqa: E402
from launchdiv_ros.core.aero import sections as aero_sections  # noqa: E402
from launchdiv_ros.core.aero.mach_grid import lagrange_weights, method_nodes  # noqa: E402
from launchdiv_ros.core.envelope import Envelope  # noqa: E402
from launchdiv_ros.core.flight.trajectory import Trajectory, read_trajectory  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402
from launchdiv_ros.core.loads import StationLoads  # noqa: E402
from launchdiv_ros.core.modal import modal_basis  # noqa: E402
from launchdiv_ros.core.stability import stability_boundary  # noqa: E402
from launchdiv_ros.core.vehicle import Vehicle  # noqa: E402

VEHICLE = ROOT / "config" / "sample_vehicle.yaml"
TRAJECTORY = ROOT / "config" / "sample_trajectory.csv"
TARGET_COLD_S = 10.0


class Timers:
    """Wall time spent inside the envelope's expensive calls, by name."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, name: str, function: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - start
                self.calls[name] += 1

        return timed


def clear_caches() -> None:
    """Forget every panel mesh and unit solution the aerodynamics keep between calls."""
    solver.clear_cache()
    aero_sections._MESH_CACHE.clear()


def cold_envelope(vehicle: Vehicle, trajectory: Trajectory, points: int,
                  resolution: str) -> tuple[Envelope, float, Timers]:
    timers = Timers()
    originals = {name: getattr(envelope_module, name) for name in
                 ("modal_basis", "stability_boundary", "criterion_root")}
    for name, function in originals.items():
        setattr(envelope_module, name, timers.wrap(name, function))

    def loads_timer(v: Vehicle, mach: float, resolution: str,
                    progress: Callable[[int, int], None] | None = None) -> StationLoads:
        method = methods.method_for_mach(mach)
        solve = timers.wrap(f"{method.name} solve", method.station_loads)
        return solve(v, mach, resolution, progress)

    clear_caches()
    start = time.perf_counter()
    try:
        built = envelope_module.flight_envelope(vehicle, trajectory, points,
                                                resolution=resolution,
                                                loads_solver=loads_timer)
    finally:
        for name, function in originals.items():
            setattr(envelope_module, name, function)
    return built, time.perf_counter() - start, timers


# Mach numbers between the grid nodes of each method, the ends of its range included
BETWEEN_NODES = {"subsonic_panel": (0.05, 0.35, 0.55, 0.75, 0.85, 0.88),
                 "supersonic_panel": (1.25, 1.65, 2.05, 2.45, 2.85, 3.25, 3.45)}


def interpolation_study(vehicle: Vehicle, resolution: str, method: methods.AeroMethod,
                        step: float) -> None:
    nodes = method_nodes(method, step)
    loads = {m: method.station_loads(vehicle, m, resolution) for m in nodes}
    basis = modal_basis(vehicle.structure, vehicle.analysis.modes)
    print(f"   {method.name}, step {step:g}")
    print("   M     stencil               max |ΔC_Nα,j|/max C_Nα,j   ΔC_Nα total   Δλ_b/λ_b")
    for mach in BETWEEN_NODES[method.name]:
        direct = method.station_loads(vehicle, mach, resolution)
        i = int(np.searchsorted(nodes, mach)) - 1
        low = min(max(i - 1, 0), len(nodes) - 4)
        stencil = nodes[low:low + 4]
        weights = lagrange_weights(stencil, mach)
        cn = sum(w * loads[n].cn_alpha for w, n in zip(weights, stencil, strict=True))
        cm = sum(w * loads[n].cm_alpha for w, n in zip(weights, stencil, strict=True))
        mixed = StationLoads(direct.stations_x, cn, cm, direct.reference_area,
                             direct.reference_length, mach, direct.segment_edges)
        top = 2e6
        b_direct = stability_boundary(basis, direct, top).lambda_N
        b_mixed = stability_boundary(basis, mixed, top).lambda_N
        error = float(np.max(np.abs(cn - direct.cn_alpha)) / np.max(np.abs(direct.cn_alpha)))
        total = abs(float(np.sum(cn)) / direct.total_cn_alpha - 1.0)
        print(f"  {mach:4.2f}  {', '.join(f'{n:g}' for n in stencil):20s}  {error:12.2e}"
              f"              {total:9.2e}   {b_mixed / b_direct - 1.0:+9.2e}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=50)
    parser.add_argument("--resolution", default="default")
    parser.add_argument("--no-interpolation", action="store_true",
                        help="skip the interpolation study (about 5 s)")
    args = parser.parse_args()
    vehicle = load_vehicle(str(VEHICLE))
    trajectory = read_trajectory(TRAJECTORY)
    ranges = "; ".join(f"{a:g} ≤ M ≤ {b:g}" for a, b in methods.mach_ranges())
    print(f"sample {vehicle.name}, {trajectory.row_count} trajectory rows to "
          f"{trajectory.end:.1f} s, {args.points} flight times, mesh {args.resolution}; "
          f"registered methods: {ranges}")

    print("\n1. cold envelope")
    built, cold, timers = cold_envelope(vehicle, trajectory, args.points, args.resolution)
    computed = [p for p in built.points if not p.transonic]
    print(f"   wall {cold:.2f} s for {len(built.points)} points ({len(computed)} computed, "
          f"{len(built.points) - len(computed)} flagged transonic, "
          f"{sum(p.refinement for p in built.points)} refinements)")
    accounted = 0.0
    solves = tuple(f"{method.name} solve" for method in methods.METHODS)
    for name in (*solves, "modal_basis", "stability_boundary", "criterion_root"):
        accounted += timers.seconds[name]
        per = timers.seconds[name] / max(timers.calls[name], 1)
        print(f"   {name:20s} {timers.calls[name]:4d} calls  {timers.seconds[name]:7.3f} s  "
              f"({1000 * per:.1f} ms each)")
    print(f"   {'everything else':20s}            {cold - accounted:7.3f} s")
    print("   panel solves per node Mach: " + ", ".join(
        f"{m:g}:{n}" for m, n in sorted(built.aero_solves.items())))
    print("   TMM solves per propellant state: " + ", ".join(
        f"{f:.4g}:{n}" for f, n in sorted(built.mode_solves.items())))
    twice = [m for m, n in built.aero_solves.items() if n > 1] + \
        [f for f, n in built.mode_solves.items() if n > 1]
    print(f"   solved twice: {twice or 'nothing'}")
    verdict = "met" if cold < TARGET_COLD_S else "NOT met"
    print(f"   target cold < {TARGET_COLD_S:g} s: {verdict} ({cold:.2f} s)")
    m = built.minimum
    print(f"   minimum margin {m.margin:.4g} at t = {m.time_s:.4g} s, M = {m.mach:.3g} "
          f"({m.basis})")

    print("\n2. warm caches")
    start = time.perf_counter()
    for p in built.points:
        again = built.lambda_div_at(p.time_s)
        assert again.margin_boundary == p.margin_boundary or (
            again.margin_boundary is None and p.margin_boundary is None)
    warm = time.perf_counter() - start
    print(f"   every point again through lambda_div_at(time): {1000 * warm:.1f} ms "
          f"({1000 * warm / len(built.points):.2f} ms a point); panel solves "
          f"{built.solver.loads.aero_solves}, TMM solves {sum(built.mode_solves.values())} "
          "(unchanged)")
    start = time.perf_counter()
    second = envelope_module.flight_envelope(vehicle, trajectory, args.points,
                                             resolution=args.resolution)
    print(f"   a second envelope (new caches, the panel solver's unit solutions kept): "
          f"{time.perf_counter() - start:.2f} s")
    assert second.minimum.margin == m.margin
    start = time.perf_counter()
    fresh = [built.lambda_div_at(mach=0.5 + 0.001 * k, dynamic_pressure=3e4,
                                 propellant_fraction=0.3) for k in range(5)]
    per = (time.perf_counter() - start) / len(fresh)
    print(f"   a new condition (interpolated loads, a new propellant state): "
          f"{1000 * per:.0f} ms each, what a live node pays per new lookup")

    if not args.no_interpolation:
        print("\n3. Mach grid interpolation (cubic Lagrange) against direct solves")
        for method in methods.METHODS:
            interpolation_study(vehicle, args.resolution, method, 0.1)
    return 0 if cold < TARGET_COLD_S * 3 and math.isfinite(cold) else 1


if __name__ == "__main__":
    sys.exit(main())
