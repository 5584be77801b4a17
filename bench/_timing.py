"""Timing shared by the benchmarks (not a benchmark itself: `make bench` runs bench_*.py)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(func: Callable[[], object], repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``func``, s (the least disturbed by the
    machine's other load)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)
