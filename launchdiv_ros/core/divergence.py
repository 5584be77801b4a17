"""The paper's divergence criterion: nose/tail slopes at a comparison time (docs/conventions.md §5).

φ_nose and φ_tail are the local incidences (rad) at the first and the last station,
φ_average = (φ_nose + φ_tail)/2 at t_compare (s), φ_initial = α0 and Δφ = φ_average − φ_initial.
For α0 > 0 the vehicle is stable when Δφ < 0 (the paper's rule). The response is linear in α0,
so for α0 < 0 everything flips sign; the verdict used here is sign(α0)·Δφ < 0, which is the
paper's rule for α0 > 0 and keeps the verdict independent of α0. α0 = 0 excites nothing and
is refused.

Over a λ sweep, λ_div is the linear interpolation between the last stable λ_s and the first
unstable λ_u: λ_div = λ_s + (−Δφ_s)/(Δφ_u − Δφ_s)·(λ_u − λ_s); margin = (λ_div − λ_ref)/λ_ref.
A sweep without a stable→unstable change is "not bracketed": no λ_div is invented.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import ModalAeroMatrices, StationLoads
from launchdiv_ros.core.response import (
    DEFAULT_METHOD,
    GustResponse,
    Method,
    modal_operators,
    simulate_gust,
    step_count,
)

if TYPE_CHECKING:
    from launchdiv_ros.core.modal import ModalBasisLike

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SlopeCriterion:
    """The paper's slope criterion at t_compare (all angles in rad, time in s).

    Attributes:
        compare_time: t_compare, s.
        phi_nose, phi_tail: local incidence at the first / last station at t_compare, rad.
        phi_average: (φ_nose + φ_tail)/2, rad.
        phi_initial: α0, rad.
        delta_phi: φ_average − φ_initial, rad.
        stable: sign(α0)·Δφ < 0 (Δφ < 0 for a positive gust).
    """

    compare_time: float
    phi_nose: float
    phi_tail: float
    phi_average: float
    phi_initial: float
    delta_phi: float
    stable: bool

    @property
    def state(self) -> str:
        """"stable" or "unstable"."""
        return "stable" if self.stable else "unstable"

    def document(self) -> dict[str, float | str]:
        """The JSON form used by every launchdiv document: keys carry their unit."""
        return {
            "compare_time_s": self.compare_time,
            "phi_nose_rad": self.phi_nose,
            "phi_tail_rad": self.phi_tail,
            "phi_average_rad": self.phi_average,
            "phi_initial_rad": self.phi_initial,
            "delta_phi_rad": self.delta_phi,
            "state": self.state,
        }


def _check_alpha0(alpha0_rad: float) -> float:
    alpha0 = float(alpha0_rad)
    if not math.isfinite(alpha0) or alpha0 == 0.0:
        raise InputError(
            f"alpha0_rad = {alpha0_rad!r}: must be finite and non-zero (φ_initial = α0 is the "
            "reference of the criterion)"
        )
    return alpha0


def _criterion(alpha0: float, compare_time: float, nose: float, tail: float) -> SlopeCriterion:
    average = 0.5 * (nose + tail)
    delta = average - alpha0
    return SlopeCriterion(
        compare_time=compare_time,
        phi_nose=nose,
        phi_tail=tail,
        phi_average=average,
        phi_initial=alpha0,
        delta_phi=delta,
        stable=bool(math.copysign(1.0, alpha0) * delta < 0.0),
    )


def _interpolated_ends(
    t0: float, row0: FloatArray, t1: float, row1: FloatArray, compare_time: float
) -> tuple[float, float]:
    """Nose and tail incidence at compare_time, linear between samples (t0, row0), (t1, row1).

    Offline and online criteria both call this, so they agree bit for bit.
    """
    if compare_time == t1:
        return float(row1[0]), float(row1[-1])
    weight = (compare_time - t0) / (t1 - t0)
    nose = row0[0] + weight * (row1[0] - row0[0])
    tail = row0[-1] + weight * (row1[-1] - row0[-1])
    return float(nose), float(tail)


def slope_criterion(
    time: FloatArray, local_incidence: FloatArray, alpha0_rad: float, compare_time: float
) -> SlopeCriterion:
    """The paper's criterion from a history: time (T,) s, local incidence (T, N) rad.

    φ_nose, φ_tail are linearly interpolated at compare_time (s) when it falls between samples.
    Stable when sign(α0)·Δφ < 0: the paper's Δφ < 0 for a positive (nose-up) gust; the
    response is linear in α0, so a negative gust mirrors it and flips the sign of Δφ.
    Raises InputError when compare_time is outside the history or α0 = 0.
    """
    alpha0 = _check_alpha0(alpha0_rad)
    t = np.asarray(time, dtype=float)
    alpha = np.asarray(local_incidence, dtype=float)
    if alpha.ndim != 2 or alpha.shape[0] != t.size or t.size == 0:
        raise InputError(
            f"local_incidence shape = {alpha.shape}: must be (samples, stations) with "
            f"{t.size} samples"
        )
    tc = float(compare_time)
    if not (math.isfinite(tc) and t[0] <= tc <= t[-1]):
        raise InputError(
            f"compare_time = {compare_time!r} s: must lie within the history "
            f"[{t[0]:g}, {t[-1]:g}] s"
        )
    index = int(np.searchsorted(t, tc, side="left"))
    if index == 0:
        nose, tail = float(alpha[0, 0]), float(alpha[0, -1])
    else:
        nose, tail = _interpolated_ends(t[index - 1], alpha[index - 1], t[index], alpha[index], tc)
    return _criterion(alpha0, tc, nose, tail)


class OnlineSlopeCriterion:
    """The paper's criterion fed sample by sample, for a monitor that sees the response live.

    ``update(t, local_incidence_row)`` returns None until compare_time is reached or passed, then
    (once) the same :class:`SlopeCriterion` that :func:`slope_criterion` gives on the whole
    history; afterwards ``result`` keeps it and further updates return None. Samples must arrive
    in increasing time (s); rows are the local incidence at every station (rad), nose first.
    """

    def __init__(self, alpha0_rad: float, compare_time: float) -> None:
        self.alpha0_rad = _check_alpha0(alpha0_rad)
        self.compare_time = float(compare_time)
        if not math.isfinite(self.compare_time) or self.compare_time < 0.0:
            raise InputError(f"compare_time = {compare_time!r} s: must be finite and >= 0")
        self.result: SlopeCriterion | None = None
        self._previous: tuple[float, FloatArray] | None = None

    @property
    def done(self) -> bool:
        """True once the criterion has been evaluated."""
        return self.result is not None

    def reset(self) -> None:
        """Forget every sample (a new run starts)."""
        self.result = None
        self._previous = None

    def update(self, t: float, local_incidence_row: FloatArray) -> SlopeCriterion | None:
        """Feed one sample (t s, α_j rad per station); the criterion once t >= compare_time."""
        if self.result is not None:
            return None
        time = float(t)
        row = np.asarray(local_incidence_row, dtype=float).reshape(-1)
        if row.size == 0:
            raise InputError("local_incidence_row = []: needs at least one station")
        previous = self._previous
        if previous is not None and time <= previous[0]:
            raise InputError(f"t = {time:g} s: samples must arrive in increasing time")
        if time < self.compare_time:
            self._previous = (time, row.copy())
            return None
        if previous is None:
            if time != self.compare_time:
                raise InputError(
                    f"compare_time = {self.compare_time:g} s: before the first sample "
                    f"(t = {time:g} s)"
                )
            nose, tail = float(row[0]), float(row[-1])
        else:
            nose, tail = _interpolated_ends(previous[0], previous[1], time, row, self.compare_time)
        self.result = _criterion(self.alpha0_rad, self.compare_time, nose, tail)
        return self.result


@dataclass(frozen=True, eq=False)
class SweepRun:
    """One λ of a sweep: λ (N), the criterion, and (optionally) the response history."""

    lambda_N: float  # noqa: N815 (the paper's symbol λ, in N)
    criterion: SlopeCriterion
    response: GustResponse | None = None

    @property
    def delta_phi(self) -> float:
        """Δφ at t_compare, rad."""
        return self.criterion.delta_phi

    @property
    def stable(self) -> bool:
        """The paper's verdict at t_compare."""
        return self.criterion.stable


def _as_points(runs: Iterable[Any]) -> list[tuple[float, float, bool]]:
    points: list[tuple[float, float, bool]] = []
    for run in runs:
        if isinstance(run, SweepRun):
            points.append((run.lambda_N, run.delta_phi, run.stable))
        else:
            lam, delta = (float(v) for v in run)
            points.append((lam, delta, delta < 0.0))
    return sorted(points, key=lambda point: point[0])


def interpolate_lambda_div(runs: Iterable[Any]) -> float | None:
    """λ_div (N) by the paper's linear interpolation, or None when nothing is bracketed.

    runs: :class:`SweepRun` objects, or (λ N, Δφ rad) pairs for a positive gust (stable when
    Δφ < 0). They are sorted by λ; the first stable→unstable change gives λ_s, λ_u and
    λ_div = λ_s + (−Δφ_s)/(Δφ_u − Δφ_s)·(λ_u − λ_s).
    """
    points = _as_points(runs)
    for (lam_s, dphi_s, stable_s), (lam_u, dphi_u, stable_u) in itertools.pairwise(points):
        if stable_s and not stable_u:
            return lam_s + (-dphi_s) / (dphi_u - dphi_s) * (lam_u - lam_s)
    return None


def margin_percent(lambda_div: float, reference_lambda: float) -> float:
    """Margin (λ_div − λ_ref)/λ_ref, percent (both λ in N)."""
    return 100.0 * (lambda_div - reference_lambda) / reference_lambda


def suggest_range(runs: Sequence[SweepRun]) -> tuple[float, float] | None:
    """A λ range (N) likely to bracket the sign change of a sweep that did not bracket one.

    All stable: Δφ is extrapolated linearly through the two largest λ to its zero (when it rises
    with λ), else the range goes up to four times the largest λ (Δφ(λ) need not be monotone:
    it often falls before it rises). All unstable: the same through the two smallest λ
    downward, else down to a tenth. The range is a suggestion to rerun, never a λ_div.
    """
    points = _as_points(runs)
    if not points:
        return None
    if all(stable for _, _, stable in points):
        top = points[-1][0]
        guess = 4.0 * top / 1.2
        if len(points) >= 2:
            (l0, d0, _), (l1, d1, _) = points[-2], points[-1]
            if d1 != d0 and (d1 - d0) * (l1 - l0) * math.copysign(1.0, -d1) > 0.0:
                guess = l1 - d1 * (l1 - l0) / (d1 - d0)
        guess = min(max(guess, 1.05 * top), 10.0 * top)
        return top, 1.2 * guess
    if not any(stable for _, _, stable in points):
        bottom = points[0][0]
        guess = 0.1 * bottom
        if len(points) >= 2:
            (l0, d0, _), (l1, d1, _) = points[0], points[1]
            if d1 != d0:
                zero = l0 - d0 * (l1 - l0) / (d1 - d0)
                if 0.0 < zero < bottom:
                    guess = zero
        guess = max(min(guess, 0.95 * bottom), 0.1 * bottom)
        return 0.8 * guess, bottom
    return None


@dataclass(frozen=True, eq=False)
class DivergenceSweep:
    """A λ sweep at fixed α0 and its interpolated divergence parameter.

    Attributes:
        runs: one :class:`SweepRun` per λ, increasing λ.
        alpha0_rad: α0, rad. compare_time: t_compare, s. reference_lambda: λ_ref, N.
        lambda_div: λ_div, N, or None when not bracketed.
        bracketed: True when a stable→unstable change was found.
        margin_percent: (λ_div − λ_ref)/λ_ref in percent, or None.
        suggested_range: (λ_low, λ_high) N to rerun when not bracketed, else None.
    """

    runs: tuple[SweepRun, ...]
    alpha0_rad: float
    compare_time: float
    reference_lambda: float
    lambda_div: float | None
    bracketed: bool
    margin_percent: float | None
    suggested_range: tuple[float, float] | None


def _lambda_values(lambda_values: Iterable[float]) -> list[float]:
    values = sorted(float(v) for v in lambda_values)
    if not values:
        raise InputError("lambda_values = []: needs at least one λ")
    for value in values:
        if not math.isfinite(value) or value <= 0.0:
            raise InputError(f"lambda_values contains {value:g}: every λ must be finite and > 0 N")
    if len(set(values)) != len(values):
        raise InputError(f"lambda_values = {values}: must not repeat a λ")
    return values


def divergence_sweep(
    basis: ModalBasisLike,
    loads: StationLoads,
    lambda_values: Iterable[float],
    alpha0_rad: float,
    time_step: float,
    end_time: float,
    compare_time: float,
    reference_lambda: float,
    method: Method = DEFAULT_METHOD,
    *,
    keep_responses: bool = True,
    progress: Callable[[int, int], None] | None = None,
    flight_speed: float | None = None,
    matrices: ModalAeroMatrices | None = None,
) -> DivergenceSweep:
    """The paper's λ sweep: one gust response per λ (N) at α0 (rad), criterion at t_compare (s).

    Δt and end_time in s; reference_lambda λ_ref in N (> 0). Returns the runs, λ_div (N) by
    interpolation or None with a suggested range when the sweep does not bracket a change.
    ``progress(done, total)`` is called after each λ (runs done of the sweep).
    ``flight_speed`` U∞ (m/s): with the aerodynamic damping (the criterion then reads the local
    incidence α0 − ψ − ẏ/U∞ the loads see); None: without (the paper's model).
    ``matrices``: the coupling's generalised aerodynamic matrices (None: the strip loads;
    core.response.modal_operators).
    """
    alpha0 = _check_alpha0(alpha0_rad)
    values = _lambda_values(lambda_values)
    reference = float(reference_lambda)
    if not math.isfinite(reference) or reference <= 0.0:
        raise InputError(f"reference_lambda = {reference_lambda!r}: must be finite and > 0 N")
    steps = step_count(time_step, end_time)
    if not 0.0 <= compare_time <= steps * time_step:
        raise InputError(
            f"compare_time = {compare_time!r} s: must lie within [0, end_time = {end_time:g}] s"
        )
    operators = modal_operators(basis, loads, flight_speed, matrices)
    runs = []
    for lam in values:
        response = simulate_gust(
            basis, loads, lam, alpha0, time_step, end_time, method, operators=operators
        )
        criterion = slope_criterion(response.time, response.local_incidence, alpha0, compare_time)
        runs.append(SweepRun(lam, criterion, response if keep_responses else None))
        if progress is not None:
            progress(len(runs), len(values))
    lambda_div = interpolate_lambda_div(runs)
    bracketed = lambda_div is not None
    return DivergenceSweep(
        runs=tuple(runs),
        alpha0_rad=alpha0,
        compare_time=float(compare_time),
        reference_lambda=reference,
        lambda_div=lambda_div,
        bracketed=bracketed,
        margin_percent=margin_percent(lambda_div, reference) if lambda_div is not None else None,
        suggested_range=None if bracketed else suggest_range(runs),
    )


@dataclass(frozen=True, eq=False)
class AlphaStudy:
    """The paper's Fig. 5 study: the same λ sweep at several gust angles α0.

    Attributes:
        sweeps: one :class:`DivergenceSweep` per α0 (in the order given).
        verdicts_agree: every λ gets the same stable/unstable verdict at every α0.
        lambda_div_spread: max − min of λ_div over α0, N (0 when all agree; None if unbracketed).
        normalised_spread: max over λ of the spread of Δφ/α0 across α0, dimensionless (linearity
            makes it round-off).
    """

    sweeps: tuple[DivergenceSweep, ...]
    verdicts_agree: bool
    lambda_div_spread: float | None
    normalised_spread: float

    @property
    def alphas_rad(self) -> tuple[float, ...]:
        """The gust angles α0 studied, rad."""
        return tuple(sweep.alpha0_rad for sweep in self.sweeps)


def alpha_study(
    basis: ModalBasisLike,
    loads: StationLoads,
    lambda_values: Iterable[float],
    alphas_rad: Iterable[float],
    time_step: float,
    end_time: float,
    compare_time: float,
    reference_lambda: float,
    method: Method = DEFAULT_METHOD,
    progress: Callable[[int, int], None] | None = None,
    *,
    flight_speed: float | None = None,
    matrices: ModalAeroMatrices | None = None,
) -> AlphaStudy:
    """Repeat the λ sweep (N) for every gust angle α0 (rad); check the verdict does not move.

    Times in s, λ_ref in N. The response is linear in α0, so Δφ/α0 and λ_div must agree across α0
    to round-off; the returned spreads say how close they are. ``progress(done, total)`` counts
    runs over all the sweeps.
    """
    values = _lambda_values(lambda_values)
    alphas = [_check_alpha0(a) for a in alphas_rad]
    if not alphas:
        raise InputError("alphas_rad = []: needs at least one gust angle")
    sweeps = tuple(
        divergence_sweep(
            basis,
            loads,
            values,
            alpha,
            time_step,
            end_time,
            compare_time,
            reference_lambda,
            method,
            keep_responses=False,
            flight_speed=flight_speed,
            matrices=matrices,
            progress=None if progress is None else (
                lambda done, _n, k=k: progress(k * len(values) + done, len(alphas) * len(values))
            ),
        )
        for k, alpha in enumerate(alphas)
    )
    verdicts = {tuple(run.stable for run in sweep.runs) for sweep in sweeps}
    divs = [sweep.lambda_div for sweep in sweeps]
    known = [d for d in divs if d is not None]
    spread_div = max(known) - min(known) if len(known) == len(divs) else None
    ratios = np.array([[run.delta_phi / s.alpha0_rad for run in s.runs] for s in sweeps])
    return AlphaStudy(
        sweeps=sweeps,
        verdicts_agree=len(verdicts) == 1,
        lambda_div_spread=spread_div,
        normalised_spread=float(np.max(np.ptp(ratios, axis=0))),
    )


@dataclass(frozen=True)
class CriterionRoot:
    """Where the slope criterion first turns unstable, found without a given sweep.

    Attributes:
        lambda_div: the smallest λ (N) of the scan where sign(α0)·Δφ crosses zero from stable
            to unstable, refined by Brent's method to ``rtol``; None when the scan finds no
            such change.
        reason: one line, how it was found or why not.
        lambda_low, lambda_high: the scanned range, N. evaluations: gust responses run.
    """

    lambda_div: float | None
    reason: str
    lambda_low: float
    lambda_high: float
    evaluations: int


def criterion_root(
    basis: ModalBasisLike,
    loads: StationLoads,
    alpha0_rad: float,
    time_step: float,
    end_time: float,
    compare_time: float,
    method: Method = DEFAULT_METHOD,
    *,
    lambda_low: float,
    lambda_high: float,
    points: int = 80,
    flight_speed: float | None = None,
    rtol: float = 1e-10,
) -> CriterionRoot:
    """The paper's λ_div without a sweep to bracket it: Δφ at t_compare (s) on ``points``
    geometrically spaced λ from ``lambda_low`` to ``lambda_high`` (N), the first stable →
    unstable pair refined by Brent's method on sign(α0)·Δφ(λ) to a relative ``rtol``.

    Each Δφ is the same gust response and criterion :func:`divergence_sweep` computes (α0 in
    rad, Δt and end_time in s, ``flight_speed`` U∞ in m/s with the aerodynamic damping), so a
    sweep bracketing the root tightly interpolates to the same λ_div. A response that
    overflows floating point counts as unstable.
    """
    import scipy.optimize

    alpha0 = _check_alpha0(alpha0_rad)
    low, high = float(lambda_low), float(lambda_high)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low < high):
        raise InputError(f"lambda range = [{lambda_low!r}, {lambda_high!r}] N: must be finite "
                         "with 0 < low < high")
    if points < 2:
        raise InputError(f"points = {points}: must be ≥ 2")
    operators = modal_operators(basis, loads, flight_speed)
    sign = math.copysign(1.0, alpha0)
    count = [0]

    def signed_delta(lam: float) -> float:
        count[0] += 1
        try:
            response = simulate_gust(basis, loads, lam, alpha0, time_step, end_time, method,
                                     operators=operators)
        except InputError:  # overflow: far past any boundary
            return 1e300
        criterion = slope_criterion(response.time, response.local_incidence, alpha0,
                                    compare_time)
        return sign * criterion.delta_phi

    grid = np.geomspace(low, high, points)
    previous = signed_delta(float(grid[0]))
    if not previous < 0.0:
        return CriterionRoot(None, f"unstable already at the lowest λ scanned, {low:.4g} N",
                             low, high, count[0])
    for k in range(1, grid.size):
        value = signed_delta(float(grid[k]))
        if not value < 0.0:
            left, right = float(grid[k - 1]), float(grid[k])
            if value == 0.0:
                root = right
            else:
                root = float(scipy.optimize.brentq(signed_delta, left, right, xtol=1e-300,
                                                   rtol=max(rtol, 4 * np.finfo(float).eps)))
            return CriterionRoot(root, f"first stable → unstable change of Δφ between "
                                       f"{left:.5g} and {right:.5g} N, Brent's method",
                                 low, high, count[0])
        previous = value
    return CriterionRoot(None, f"stable on every λ scanned up to {high:.4g} N", low, high,
                         count[0])
