"""The statistics of a Monte Carlo study: summaries of a sample, a binomial probability with an
exact confidence interval, and rank correlations for the sensitivity.

- **Percentiles**: numpy's default (linear interpolation between order statistics, Hyndman and
  Fan's type 7); the standard deviation is the sample one (ddof = 1).
- **Probability of an event** (the margin below a threshold): the estimate k/n with the
  Clopper–Pearson interval, exact (the binomial tails inverted through the beta distribution):
  its coverage is at least the nominal level for every n and every p, including k = 0, where a
  range-safety question usually is and where Wald's interval collapses to [0, 0] and Wilson's
  can undercover. It is conservative (wider than needed on average), the right side to err on.
- **Sensitivity**: Spearman's rank correlation of each input with the output (the Pearson
  correlation of the ranks, ties given their mean rank). See :func:`spearman` for why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Two-sided confidence level of every interval a study reports.
CONFIDENCE = 0.95
PERCENTILES = (1.0, 5.0, 50.0, 95.0)
PERCENTILE_METHOD = "linear interpolation between order statistics (numpy's default, type 7)"
CI_METHOD = "Clopper–Pearson (exact binomial), two-sided 95 %"


@dataclass(frozen=True)
class Summary:
    """Mean, standard deviation (ddof 1) and the 1st/5th/50th/95th percentiles of ``count``
    finite values, in their unit; None where too few values (std needs two)."""

    count: int
    mean: float | None
    std: float | None
    p01: float | None
    p05: float | None
    p50: float | None
    p95: float | None

    def document(self) -> dict[str, Any]:
        return {"mean": self.mean, "std": self.std, "p01": self.p01, "p05": self.p05,
                "p50": self.p50, "p95": self.p95, "count": self.count}


def summarise(values: ArrayLike) -> Summary:
    """The :class:`Summary` of the finite entries of ``values`` (NaN marks a missing one)."""
    data = np.asarray(values, dtype=float)
    data = data[np.isfinite(data)]
    if data.size == 0:
        return Summary(0, None, None, None, None, None, None)
    p01, p05, p50, p95 = (float(v) for v in np.percentile(data, PERCENTILES))
    std = float(np.std(data, ddof=1)) if data.size > 1 else None
    return Summary(int(data.size), float(np.mean(data)), std, p01, p05, p50, p95)


@dataclass(frozen=True)
class Probability:
    """P(event) from ``events`` of ``trials``: ``estimate`` k/n and the Clopper–Pearson
    interval [ci_low, ci_high] at ``confidence`` (None without trials)."""

    events: int
    trials: int
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    confidence: float = CONFIDENCE

    def document(self) -> dict[str, Any]:
        return {"estimate": self.estimate, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "events": self.events, "samples": self.trials, "confidence": self.confidence,
                "method": CI_METHOD}


def clopper_pearson(events: int, trials: int, confidence: float = CONFIDENCE) -> Probability:
    """The exact binomial interval: [B(α/2; k, n−k+1), B(1−α/2; k+1, n−k)] with B the beta
    quantile, 0 at k = 0 and 1 at k = n."""
    k, n = int(events), int(trials)
    if n <= 0:
        return Probability(k, n, None, None, None, confidence)
    if not 0 <= k <= n:
        raise ValueError(f"events = {k}: must be in [0, {n}]")
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(scipy.stats.beta.ppf(alpha / 2.0, k, n - k + 1))
    high = 1.0 if k == n else float(scipy.stats.beta.ppf(1.0 - alpha / 2.0, k + 1, n - k))
    return Probability(k, n, k / n, low, high, confidence)


def spearman(inputs: ArrayLike, output: ArrayLike) -> FloatArray:
    """Spearman's ρ of each column of ``inputs`` (n × d) with ``output`` (n), NaN for a column
    (or an output) that does not vary.

    Why Spearman and not variance-based (Sobol) indices: the indices need a design of their own
    (Saltelli's N·(d + 2) runs: 22 times the study for 20 inputs, and the runs the probability
    needs cannot be reused), while the rank correlation comes free from the same random sample;
    it follows any monotone relation (the boundary is not linear in a mass), ignores outliers in
    the output, and its sign says which way the input moves the margin. What it misses: a
    non-monotone effect and interactions, and correlated inputs share the credit (the
    ``correlations`` of the file show in it).
    """
    x = np.asarray(inputs, dtype=float)
    y = np.asarray(output, dtype=float)
    if x.ndim != 2 or x.shape[0] != y.size:
        raise ValueError("inputs must be (n, d) and output (n,)")
    result = np.full(x.shape[1], np.nan)
    if y.size < 3:
        return result
    # Sums, not BLAS dot products: a threaded BLAS splits a long dot product differently with
    # its thread count, and the study's summary must not depend on the machine's threads.
    ry = scipy.stats.rankdata(y)
    ry = ry - ry.mean()
    sy = math.sqrt(float(np.sum(ry * ry)))
    if sy == 0.0:
        return result
    for j in range(x.shape[1]):
        rx = scipy.stats.rankdata(x[:, j])
        rx = rx - rx.mean()
        sx = math.sqrt(float(np.sum(rx * rx)))
        if sx > 0.0:
            result[j] = float(np.sum(rx * ry)) / (sx * sy)
    return result


def noise_level(count: int, confidence: float = CONFIDENCE) -> float | None:
    """|ρ| a rank correlation of ``count`` independent pairs stays below with probability
    ``confidence`` (the normal approximation z/√(n − 1)); None below three pairs."""
    if count < 3:
        return None
    return float(scipy.stats.norm.ppf(0.5 + confidence / 2.0) / math.sqrt(count - 1))


def ranked(names: Sequence[str], indices: ArrayLike) -> list[tuple[str, float | None]]:
    """(name, index) sorted by |index| descending, ties and NaN (None, last) by name."""
    values = np.asarray(indices, dtype=float)
    rows = [(name, None if not math.isfinite(v) else float(v))
            for name, v in zip(names, values, strict=True)]
    return sorted(rows, key=lambda row: (row[1] is None, -abs(row[1] or 0.0), row[0]))
