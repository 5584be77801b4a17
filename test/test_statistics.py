"""The statistics a Monte Carlo study reports (core.statistics): percentiles, the exact binomial
interval and Spearman's rank correlation, against scipy's own and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from launchdiv_ros.core import statistics


@pytest.mark.parametrize(("k", "n"), [(0, 100), (1, 100), (7, 100), (50, 100), (100, 100),
                                      (0, 10_000), (3, 10_000), (1, 1)])
def test_clopper_pearson_is_scipys_exact_interval(k: int, n: int) -> None:
    p = statistics.clopper_pearson(k, n)
    reference = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert p.estimate == k / n
    assert p.ci_low == pytest.approx(reference.low, abs=1e-12)
    assert p.ci_high == pytest.approx(reference.high, abs=1e-12)


def test_no_event_in_n_trials_gives_the_rule_of_three_bound() -> None:
    # k = 0: the upper end is 1 − (α/2)^(1/n), about 3.69/n at 95 % two-sided.
    p = statistics.clopper_pearson(0, 1000)
    assert p.ci_low == 0.0
    assert p.ci_high == pytest.approx(1.0 - 0.025 ** (1 / 1000), rel=1e-12)
    assert statistics.clopper_pearson(0, 0).estimate is None


def test_summary_of_a_sample() -> None:
    values = np.arange(1.0, 101.0)
    s = statistics.summarise(np.concatenate([values, [np.nan]]))
    assert s.count == 100 and s.mean == 50.5
    assert s.std == pytest.approx(np.std(values, ddof=1), rel=1e-15)
    assert (s.p01, s.p05, s.p50, s.p95) == pytest.approx((1.99, 5.95, 50.5, 95.05), rel=1e-12)
    assert statistics.summarise([]).mean is None
    assert statistics.summarise([3.0]).std is None


def test_spearman_is_scipys_and_ranks_by_size() -> None:
    rng = np.random.default_rng(2)
    x = rng.standard_normal((500, 3))
    y = np.exp(2 * x[:, 0]) - 0.3 * x[:, 1] + 0.01 * rng.standard_normal(500)
    rho = statistics.spearman(x, y)
    for j in range(3):
        assert rho[j] == pytest.approx(scipy.stats.spearmanr(x[:, j], y).statistic, abs=1e-12)
    assert rho[0] > 0.9 and rho[1] < -0.1
    constant = statistics.spearman(np.ones((10, 1)), np.arange(10.0))
    assert math.isnan(constant[0])
    order = statistics.ranked(["a", "b", "c", "d"], [0.1, -0.8, np.nan, 0.5])
    assert order == [("b", -0.8), ("d", 0.5), ("a", 0.1), ("c", None)]
    assert statistics.noise_level(101) == pytest.approx(1.959964 / 10.0, rel=1e-6)
