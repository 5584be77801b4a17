"""Benchmark of the free-free modal basis, figures printed from this run.

1. All modes of a 200-station non-uniform model: the TMM (``modal_basis``: every root, shapes,
   moments and shears, normalised) against ``scipy.linalg.eigh`` on the FE model's K, M alone.
   Target: time ratio ≤ 10. Best of several repeats for both, in the same process.
2. The sample vehicle's 9 modes (10 stations): target under 10 ms.
3. For scale: all 798 elastic modes of a 400-station model, and its agreement with eigh.

    .venv/bin/python bench/bench_modes.py
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.linalg

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core import fe_beam  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402
from launchdiv_ros.core.modal import compare_bases, modal_basis  # noqa: E402
from launchdiv_ros.core.vehicle import Structure  # noqa: E402


def best_of(func: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def random_structure(n: int, seed: int) -> Structure:
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, n - 1))]) + 0.1
    return Structure(x=x, mass=rng.uniform(5.0, 50.0, n), rotary_inertia=rng.uniform(0.05, 2.0, n),
                     flexural_rigidity=rng.uniform(1e5, 1e7, n - 1))


def main() -> int:
    ok = True
    s200 = random_structure(200, seed=200)
    K, M = fe_beam.stiffness_matrix(s200), fe_beam.mass_matrix(s200)
    modal_basis(s200)  # warm-up (imports, caches)
    t_tmm = best_of(lambda: modal_basis(s200), 5)
    t_eigh = best_of(lambda: scipy.linalg.eigh(K, M), 5)
    ratio = t_tmm / t_eigh
    check = compare_bases(modal_basis(s200), modal_basis(s200, method="fe"))
    print("1. 200 stations, all 400 modes (398 elastic)")
    print(f"   TMM modal_basis       {t_tmm * 1e3:8.1f} ms")
    print(f"   scipy.linalg.eigh(K,M) {t_eigh * 1e3:7.1f} ms")
    verdict = "ok" if ratio <= 10 else "MISSED"
    print(f"   ratio TMM / eigh      {ratio:8.2f}   (target ≤ 10: {verdict})")
    print(f"   agreement: max |ω_tmm/ω_fe − 1| = {check.frequency:.2e}, shapes {check.shape:.2e}"
          f" ({'ok' if check.frequency_ok and check.shape_ok else 'FAILED'})")
    ok &= ratio <= 10 and check.frequency_ok and check.shape_ok

    vehicle = load_vehicle(str(ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"))
    count = vehicle.analysis.modes
    modal_basis(vehicle.structure, count)
    t_sample = best_of(lambda: modal_basis(vehicle.structure, count), 30)
    print(f"2. sample vehicle, {vehicle.structure.x.size} stations, {count} modes")
    print(f"   TMM modal_basis       {t_sample * 1e3:8.2f} ms   "
          f"(target < 10 ms: {'ok' if t_sample < 0.010 else 'MISSED'})")
    ok &= t_sample < 0.010

    s400 = random_structure(400, seed=400)
    K4, M4 = fe_beam.stiffness_matrix(s400), fe_beam.mass_matrix(s400)
    t400 = best_of(lambda: modal_basis(s400), 2)
    t400_eigh = best_of(lambda: scipy.linalg.eigh(K4, M4), 2)
    basis = modal_basis(s400)
    fe = scipy.linalg.eigh(K4, M4, eigvals_only=True)
    w2 = basis.frequencies[2:] ** 2
    worst_abs = float(np.max(np.abs(w2 - fe[2:])) / fe[-1])
    print("3. 400 stations, all 800 modes")
    print(f"   TMM {t400 * 1e3:.0f} ms, eigh {t400_eigh * 1e3:.0f} ms, "
          f"ratio {t400 / t400_eigh:.2f};"
          f" {basis.count} modes found of {s400.degrees_of_freedom} degrees of freedom")
    print(f"   max |ω²_tmm − ω²_eigh| / ω²_max = {worst_abs:.2e} (eigh's own error is ~eps·ω²_max)")
    ok &= basis.count == s400.degrees_of_freedom
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
