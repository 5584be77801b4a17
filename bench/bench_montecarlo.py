"""Benchmark of Monte Carlo studies on Dask, figures printed from this run (docs/scaling.md).

1. One structure-only sample of the sample vehicle, part by part (best of several): the draw,
   the vehicle rebuilt from the perturbed file, the TMM (9 modes), the exact boundary, the
   criterion's λ sweep.
2. The sample vehicle's own uncertainty section (structure, loads, flight: the panel loads are
   shared), N samples on an embedded LocalCluster of one and of two workers (in turn, twice, the
   best of each): samples per second from the first task to the last result, the cluster's
   start apart, and the parallel
   efficiency. Targets: ≥ 1.8× on two workers, ≥ 1,000 samples a minute on this machine. The
   share of their cores the workers' processes got (their CPU time over the run's wall time)
   tells the engine's own cost from the machine's other load.
3. A geometry study (fin span and root chord, the Mach number: every sample solves its own
   panels at the default mesh), a few samples on one and two workers.
4. What limits a large cluster: the scheduler's rate of empty tasks on two workers, the size of
   the scattered plan and of one sample's result.
5. The envelope study along the sample's ascent (``--trajectory``): the plan's shared Mach-grid
   solves, one sample's cost in this process, N samples on one and two workers.

The machine's other load shows in every number: run it on a quiet machine.

    .venv/bin/python bench/bench_montecarlo.py [--samples N] [--geometry-samples M]
        [--envelope-samples E] [--only 2,5]
"""

from __future__ import annotations

import argparse
import copy
import pickle
import sys
import time
from pathlib import Path

from _timing import best_of  # bench/ is this script's own folder on sys.path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core.io import load_vehicle, parse_yaml_text, vehicle_from_mapping  # noqa: E402
from launchdiv_ros.core.io.yaml_vehicle import read_vehicle_text  # noqa: E402
from launchdiv_ros.core.montecarlo import (  # noqa: E402
    analyse_batch,
    make_plan,
)
from launchdiv_ros.study.engine import local_cluster, run_study  # noqa: E402

SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
FLIGHT = ROOT / "config" / "sample_trajectory.csv"
GEOMETRY = {"parameters": [
    {"field": "geometry.fins.span", "scale": {"distribution": "normal", "sigma": 0.03}},
    {"field": "geometry.fins.root_chord", "scale": {"distribution": "normal", "sigma": 0.02}},
    {"field": "flight.mach", "shift": {"distribution": "normal", "sigma": 0.02, "high": 0.08}},
    {"field": "structure.flexural_rigidity", "scale": {"distribution": "normal", "sigma": 0.05}},
]}




def parts() -> float:
    """Section 1; returns the whole sample's time, s."""
    from threadpoolctl import threadpool_limits

    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.perturbation import perturbed_loads, perturbed_mapping
    from launchdiv_ros.core.pipeline import BOUNDARY_SEARCH_FACTOR
    from launchdiv_ros.core.stability import stability_boundary

    plan = make_plan(load_vehicle(str(SAMPLE)), 1)
    model = plan.model
    values = model.draw(1, 0)
    changes = model.changes(values)
    vehicle = vehicle_from_mapping(perturbed_mapping(model.nominal, changes))
    loads = perturbed_loads(plan.loads, changes)  # type: ignore[arg-type]
    basis = modal_basis(vehicle.structure, count=9)
    lam_max = BOUNDARY_SEARCH_FACTOR * max(vehicle.analysis.lambda_values)
    from launchdiv_ros.core.divergence import divergence_sweep

    a = vehicle.analysis
    inputs, stations = len(model.inputs), vehicle.structure.station_count
    with threadpool_limits(1):
        rows = [
            (f"draw (SeedSequence, {inputs} inputs, copula)",
             best_of(lambda: model.draw(1, 0), 20)),
            ("vehicle from the perturbed file", best_of(lambda: vehicle_from_mapping(
                perturbed_mapping(model.nominal, changes)), 20)),
            (f"TMM, 9 modes of {stations} stations",
             best_of(lambda: modal_basis(vehicle.structure, count=9), 10)),
            ("exact boundary (2000-point scan + roots)",
             best_of(lambda: stability_boundary(basis, loads, lam_max), 5)),
            ("criterion: 9 gust responses of 18 steps",
             best_of(lambda: divergence_sweep(basis, loads, a.lambda_values, 0.087, a.time_step,
                                              a.end_time, a.compare_time, 912.7), 10)),
            ("the whole sample (analyse_batch of 20, per sample)",
             best_of(lambda: analyse_batch(plan, 0, 20), 3) / 20),
        ]
    print("1. one structure-only sample of the sample vehicle (best of several)")
    for name, seconds in rows:
        print(f"   {name:52s} {seconds * 1e3:8.3f} ms")
    return rows[-1][1]


def _cpu_seconds() -> float:
    import psutil

    times = psutil.Process().cpu_times()
    return float(times.user + times.system)


def study(plan: object, samples: int, workers: int) -> tuple[float, float, float, list[bytes]]:
    """(samples/s from the first task to the last result, cluster start s, the share of its
    cores the workers got over the run, fingerprints)."""
    import distributed

    start = time.perf_counter()
    with local_cluster(workers) as cluster, distributed.Client(cluster) as client:
        setup = time.perf_counter() - start
        before = sum(client.run(_cpu_seconds).values())
        run = run_study(plan, samples, scheduler=cluster.scheduler_address)  # type: ignore[arg-type]
        used = sum(client.run(_cpu_seconds).values()) - before
    share = used / (workers * run.info.wall_s)
    return run.info.samples_per_second, setup, share, [r.fingerprint() for r in run.results]


def load() -> str:
    import os

    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def structure_only(samples: int) -> bool:
    plan = make_plan(load_vehicle(str(SAMPLE)), 2024)
    print(f"\n2. structure-only study, {samples} samples (the sample file's "
          f"{len(plan.model.inputs)} inputs); {load()}")
    # One and two workers in turn, twice, the best of each: the other jobs' load comes and goes.
    runs = [study(plan, samples, n) for _ in range(2) for n in (1, 2)]
    rate1, setup1, share1, first = max(runs[0::2], key=lambda run: run[0])
    rate2, setup2, share2, second = max(runs[1::2], key=lambda run: run[0])
    speedup = rate2 / rate1
    per_minute = 60.0 * rate2
    for n, rate, setup, share in ((1, rate1, setup1, share1), (2, rate2, setup2, share2)):
        print(f"   {n} worker{'s' if n > 1 else ' '}: {rate:7.1f} samples/s "
              f"({60 * rate:7.0f}/min), "
              f"cluster start {setup:.2f} s, CPU the workers got {share:.0%} of their cores")
    ok_speed = speedup >= 1.8
    ok_rate = per_minute >= 1000.0
    print(f"   speed-up {speedup:.2f}×, parallel efficiency {speedup / 2:.0%} "
          f"(target ≥ 1.8×: {'ok' if ok_speed else 'MISSED'}); "
          f"{per_minute:.0f} samples/min (target ≥ 1000: {'ok' if ok_rate else 'MISSED'})")
    print(f"   per CPU second the workers got: {rate1 / share1:.1f} and "
          f"{rate2 / share2 / 2:.1f} samples a worker (1 and 2 workers): the engine's own "
          f"efficiency {rate2 / share2 / 2 / (rate1 / share1):.0%}")
    print(f"   {load()}; results of 1 and 2 workers bit-identical: {first == second}")
    return ok_speed and ok_rate and first == second


def geometry(samples: int) -> None:
    data = parse_yaml_text(read_vehicle_text(SAMPLE))
    assert isinstance(data, dict)
    data = copy.deepcopy(data)
    data["uncertainty"] = GEOMETRY
    plan = make_plan(vehicle_from_mapping(data), 7)
    print(f"\n3. geometry study (fin span, root chord, Mach, EI): {samples} samples, a panel "
          f"solve each (default mesh); {load()}")
    rate1, _, share1, first = study(plan, samples, 1)
    rate2, _, share2, second = study(plan, samples, 2)
    print(f"   1 worker : {1 / rate1:6.2f} s a sample (CPU {share1:.0%}); 2 workers: "
          f"{rate2:.2f} samples/s (CPU {share2:.0%}), speed-up {rate2 / rate1:.2f}× "
          f"(efficiency {rate2 / rate1 / 2:.0%}); bit-identical: {first == second}")


def _nothing(i: int) -> int:
    return i


def overheads() -> None:
    import distributed

    structure = make_plan(load_vehicle(str(SAMPLE)), 1)
    data = parse_yaml_text(read_vehicle_text(SAMPLE))
    assert isinstance(data, dict)
    data["uncertainty"] = GEOMETRY
    panels = make_plan(vehicle_from_mapping(data), 1)
    result = analyse_batch(structure, 0, 1)[0]
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        client.gather(client.map(_nothing, range(100), pure=False))  # warm-up
        count = 2000
        start = time.perf_counter()
        client.gather(client.map(_nothing, range(count), pure=False))
        elapsed = time.perf_counter() - start
    print("\n4. what limits a large cluster")
    print(f"   scheduler: {count} empty tasks on 2 workers in {elapsed:.2f} s: "
          f"{count / elapsed:.0f} tasks/s ({1e3 * elapsed / count:.2f} ms a task)")
    print(f"   scattered plan, structure-only (vehicle, section, loads, basis): "
          f"{len(pickle.dumps(structure)) / 1e3:.1f} kB; geometry study: "
          f"{len(pickle.dumps(panels)) / 1e3:.1f} kB")
    print(f"   one sample's result: {len(pickle.dumps(result))} bytes pickled")


def envelope(samples: int) -> None:
    from threadpoolctl import threadpool_limits

    from launchdiv_ros.core.flight.trajectory import read_trajectory

    start = time.perf_counter()
    plan = make_plan(load_vehicle(str(SAMPLE)), 2024, trajectory=read_trajectory(FLIGHT))
    shared = time.perf_counter() - start
    assert plan.envelope is not None and plan.envelope.nodes is not None
    print(f"\n5. envelope study along config/sample_trajectory.csv ({len(plan.envelope.times)} "
          f"flight times + {plan.envelope.refine} refinement evaluations a sample); {load()}")
    print(f"   shared Mach grid: {len(plan.envelope.nodes)} node solves (default mesh) in "
          f"{shared:.1f} s, once in the client; the plan pickled "
          f"{len(pickle.dumps(plan)) / 1e3:.0f} kB")
    with threadpool_limits(1):
        analyse_batch(plan, 0, 1)  # warm-up
        one = best_of(lambda: analyse_batch(plan, 1, 6), 2) / 5
    print(f"   one sample in this process: {one * 1e3:.0f} ms wall (one BLAS thread)")
    rate1, _, share1, first = study(plan, samples, 1)
    rate2, _, share2, second = study(plan, samples, 2)
    print(f"   {samples} samples: 1 worker {rate1:.2f} samples/s (CPU {share1:.0%}), 2 workers "
          f"{rate2:.2f} samples/s (CPU {share2:.0%}): speed-up {rate2 / rate1:.2f}× "
          f"(efficiency {rate2 / rate1 / 2:.0%}); per CPU second {rate1 / share1:.2f} and "
          f"{rate2 / share2 / 2:.2f} samples a worker; bit-identical: {first == second}")
    print(f"   {load()}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1200)
    parser.add_argument("--geometry-samples", type=int, default=12)
    parser.add_argument("--envelope-samples", type=int, default=60)
    parser.add_argument("--only", default="1,2,3,4,5",
                        help="the sections to run, comma-separated (default: all)")
    args = parser.parse_args()
    sections = {int(part) for part in args.only.split(",") if part.strip()}
    ok = True
    if 1 in sections:
        parts()
    if 2 in sections:
        ok = structure_only(args.samples)
    if 3 in sections:
        geometry(args.geometry_samples)
    if 4 in sections:
        overheads()
    if 5 in sections:
        envelope(args.envelope_samples)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
