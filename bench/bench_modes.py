"""Benchmark of the free-free modal basis, figures printed from this run.

1. All modes of a 200-station non-uniform model: the TMM (``modal_basis``: every root, shapes,
   moments and shears, normalised) against ``scipy.linalg.eigh`` on the FE model's K, M alone
   (2N × 2N). Target: ratio ≤ 2. Best of several repeats, interleaved, in the same process.
   eigh is timed with the BLAS's default threads and with one thread (the TMM uses one core):
   the ratio is taken against the faster, so a loaded machine cannot flatter the TMM.
2. Where the TMM's time goes: model set-up, root isolation by the eigenvalue count, refinement
   on the determinant, shapes, normalisation; with the number of count and Δ evaluations.
3. The same at 400 stations (all 800 modes), target ratio ≤ 1.5, and agreement with eigh.
4. The previous sample vehicle's 9 modes (test/data/legacy_sample_vehicle.yaml, 10 stations):
   target under 10 ms.

    .venv/bin/python bench/bench_modes.py
"""

from __future__ import annotations

import ctypes
import glob
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg
from _timing import best_of  # bench/ is this script's own folder on sys.path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core import fe_beam, tmm  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402
from launchdiv_ros.core.modal import compare_bases, modal_basis  # noqa: E402
from launchdiv_ros.core.vehicle import Structure  # noqa: E402


def _scipy_blas() -> ctypes.CDLL | None:
    """scipy's bundled OpenBLAS (already loaded by scipy.linalg), to set its thread count."""
    import scipy

    libs = sorted(glob.glob(str(Path(scipy.__file__).parent.parent / "scipy.libs"
                                / "libscipy_openblas*.so")))
    for path in libs:
        lib = ctypes.CDLL(path)
        if hasattr(lib, "scipy_openblas_set_num_threads"):
            return lib
    return None


def time_eigh(K: np.ndarray, M: np.ndarray, repeats: int) -> tuple[float, float | None]:
    """Best eigh(K, M) time with the default BLAS threads, and with one thread (None if the
    BLAS cannot be told)."""
    default = best_of(lambda: scipy.linalg.eigh(K, M), repeats)
    blas = _scipy_blas()
    if blas is None:
        return default, None
    threads = blas.scipy_openblas_get_num_threads()
    blas.scipy_openblas_set_num_threads(1)
    try:
        single = best_of(lambda: scipy.linalg.eigh(K, M), repeats)
    finally:
        blas.scipy_openblas_set_num_threads(threads)
    return default, single


class Breakdown:
    """Wall time of each TMM phase in one ``modal_basis`` call, and the kernel evaluations."""

    def __init__(self) -> None:
        self.time: dict[str, float] = {}
        self.points = {"count": 0, "delta": 0}

    def measure(self, structure: Structure) -> float:
        patches: list[tuple[object, str, object]] = []

        def wrap(owner: object, name: str, phase: str | None, points: str | None) -> None:
            original = getattr(owner, name)
            patches.append((owner, name, original))

            def timed(*args: object, **kwargs: object) -> object:
                start = time.perf_counter()
                result = original(*args, **kwargs)
                if phase:
                    self.time[phase] = self.time.get(phase, 0.0) + time.perf_counter() - start
                if points:
                    self.points[points] += int(np.size(args[1]))
                return result

            setattr(owner, name, timed)

        wrap(tmm.TransferModel, "__init__", "model set-up", None)
        wrap(tmm, "_isolate", "isolation (count)", None)
        wrap(tmm, "_refine_roots", "refinement (Δ, Newton)", None)
        wrap(tmm, "_polish_close_roots", "close roots (count)", None)
        wrap(tmm.TransferModel, "mode_states_nd", "shapes (shooting)", None)
        wrap(tmm, "_separate_clusters", "clusters (Rayleigh–Ritz)", None)
        wrap(tmm.TransferModel, "count_below_nd", None, "count")
        wrap(tmm.TransferModel, "_propagate", None, "delta")
        try:
            start = time.perf_counter()
            modal_basis(structure)
            total = time.perf_counter() - start
        finally:
            for owner, name, original in reversed(patches):
                setattr(owner, name, original)
        self.time["normalisation, rest"] = total - sum(self.time.values())
        return total

    def print(self, total: float, roots: int) -> None:
        for phase, seconds in self.time.items():
            print(f"     {phase:26s} {seconds * 1e3:7.1f} ms  {seconds / total:5.1%}")
        print(f"     evaluations per root: count {self.points['count'] / roots:.1f}, "
              f"Δ {self.points['delta'] / roots:.1f} (instrumented run {total * 1e3:.1f} ms)")


def compare_with_eigh(n: int, target: float, repeats: int, label: str) -> bool:
    structure = random_structure(n, seed=n)
    K, M = fe_beam.stiffness_matrix(structure), fe_beam.mass_matrix(structure)
    modal_basis(structure)  # warm-up (imports, compiled kernels from the cache)
    t_tmm = best_of(lambda: modal_basis(structure), repeats)
    t_default, t_single = time_eigh(K, M, repeats)
    t_tmm = min(t_tmm, best_of(lambda: modal_basis(structure), repeats))  # interleaved
    t_eigh = t_default if t_single is None else min(t_default, t_single)
    ratio = t_tmm / t_eigh
    basis = modal_basis(structure)
    print(f"{label}. {n} stations, all {basis.count} modes ({basis.elastic_count} elastic)")
    print(f"   TMM modal_basis              {t_tmm * 1e3:8.1f} ms")
    single = "n/a" if t_single is None else f"{t_single * 1e3:.1f} ms"
    print(f"   scipy.linalg.eigh(K, M)      {t_default * 1e3:8.1f} ms default threads, "
          f"{single} one thread")
    verdict = "ok" if ratio <= target else "MISSED"
    print(f"   ratio TMM / eigh             {ratio:8.2f}   (target ≤ {target}: {verdict})")
    runs = []
    for _ in range(3):  # the quickest of three instrumented runs (the machine is shared)
        breakdown = Breakdown()
        runs.append((breakdown.measure(structure), breakdown))
    total, breakdown = min(runs, key=lambda run: run[0])
    print("   breakdown:")
    breakdown.print(total, basis.elastic_count)
    fe = scipy.linalg.eigh(K, M, eigvals_only=True)
    w2 = basis.frequencies[2:] ** 2
    worst_abs = float(np.max(np.abs(w2 - fe[2:])) / fe[-1])
    check = compare_bases(basis, modal_basis(structure, method="fe"))
    agrees = check.frequency_ok and check.shape_ok and basis.count == structure.degrees_of_freedom
    print(f"   agreement with FE: max |ω²_tmm − ω²_eigh| / ω²_max = {worst_abs:.2e} (eigh's own "
          f"error ~eps·ω²_max), shapes {check.shape:.2e}; {basis.count} modes of "
          f"{structure.degrees_of_freedom} degrees of freedom ({'ok' if agrees else 'FAILED'})")
    return ratio <= target and agrees


def random_structure(n: int, seed: int) -> Structure:
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, n - 1))]) + 0.1
    return Structure(x=x, mass=rng.uniform(5.0, 50.0, n), rotary_inertia=rng.uniform(0.05, 2.0, n),
                     flexural_rigidity=rng.uniform(1e5, 1e7, n - 1))


def main() -> int:
    ok = compare_with_eigh(200, 2.0, 7, "1–2")
    ok &= compare_with_eigh(400, 1.5, 3, "3")

    vehicle = load_vehicle(str(ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"))
    count = vehicle.analysis.modes
    modal_basis(vehicle.structure, count)
    t_sample = best_of(lambda: modal_basis(vehicle.structure, count), 30)
    print(f"4. sample vehicle, {vehicle.structure.x.size} stations, {count} modes")
    print(f"   TMM modal_basis       {t_sample * 1e3:8.2f} ms   "
          f"(target < 10 ms: {'ok' if t_sample < 0.010 else 'MISSED'})")
    ok &= t_sample < 0.010
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
