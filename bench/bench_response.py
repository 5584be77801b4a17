"""Benchmark: a 100-point λ sweep with the loads and the modes already computed.

Target: under 0.5 s for the whole sweep, on the previous sample vehicle's
(test/data/legacy_sample_vehicle.yaml) panel loads and TMM modes (computed once, before the
clock starts). Also prints, from the same run, the measured order of the held-load error and
what it does to λ_div at Δt = 1 ms.

    .venv/bin/python bench/bench_response.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core.divergence import divergence_sweep  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402
from launchdiv_ros.core.response import simulate_gust  # noqa: E402
from launchdiv_ros.core.stability import stability_boundary  # noqa: E402

TARGET_S = 0.5


def main() -> int:
    vehicle = load_vehicle(str(ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"))
    from launchdiv_ros.core.pipeline import prepare

    start = time.perf_counter()
    prepared = prepare(vehicle)
    basis, loads = prepared.basis, prepared.loads
    source = f"sample vehicle, panel loads + TMM modes ({time.perf_counter() - start:.2f} s)"
    a = vehicle.analysis
    alpha0 = math.radians(vehicle.flight.alpha_deg)
    print(f"inputs: {source}")
    print(f"modes: {basis.frequencies.size}, stations: {np.size(basis.stations_x)}, "
          f"Δt = {a.time_step:g} s, end = {a.end_time:g} s")

    lambdas = np.linspace(a.lambda_values[0], 4 * a.lambda_values[-1], 100)
    timing = (a.time_step, a.end_time, a.compare_time, vehicle.flight.reference_lambda)
    divergence_sweep(basis, loads, lambdas[:3], alpha0, *timing)  # warm-up
    results = {}
    for method in ("held", "exact"):
        best = math.inf
        for _ in range(5):
            start = time.perf_counter()
            sweep = divergence_sweep(basis, loads, lambdas, alpha0, *timing, method)
            best = min(best, time.perf_counter() - start)
        results[method] = sweep
        verdict = "OK" if best < TARGET_S else "OVER TARGET"
        print(f"{method:5s}: 100-point sweep {best * 1e3:7.1f} ms total, "
              f"{best / lambdas.size * 1e3:6.3f} ms per response (target < {TARGET_S} s: "
              f"{verdict})")

    start = time.perf_counter()
    boundary = stability_boundary(basis, loads, 10 * lambdas[-1])
    print(f"stability boundary: {boundary.lambda_N} N ({boundary.kind}), "
          f"{(time.perf_counter() - start) * 1e3:.1f} ms")
    for method, sweep in results.items():
        print(f"λ_div ({method}, Δt = {a.time_step:g} s): {sweep.lambda_div}")

    lam = results["exact"].lambda_div or float(lambdas[lambdas.size // 2])
    exact = simulate_gust(basis, loads, lam, alpha0, a.time_step, 0.016, "exact")
    errors = []
    steps = [a.time_step / 2**k for k in range(5)]
    for dt in steps:
        held = simulate_gust(basis, loads, lam, alpha0, dt, 0.016, "held")
        stride = round(a.time_step / dt)
        errors.append(float(np.max(np.abs(held.local_incidence[::stride]
                                          - exact.local_incidence))))
    print(f"held-load error at λ = {lam:.0f} N (max |α_held − α_exact| on the 1 ms samples):")
    for i, (dt, err) in enumerate(zip(steps, errors, strict=True)):
        order = "" if i == 0 else f"   observed order {math.log2(errors[i - 1] / err):.3f}"
        print(f"  Δt = {dt:.3e} s   error {err:.3e} rad{order}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
