"""Offline check of a recorded run: recompute every verdict from the recorded response.

No ROS runtime: the bag is read and decoded with mcap + mcap-ros2-support. For every run
announced on RUN_INFO, the samples on STATE whose ``header.frame_id`` is its run_id give the
local-incidence history α_j(t) (rad; t = i·Δt s since the gust, i from the stamp); the core's
:func:`~launchdiv_ros.core.divergence.slope_criterion` gives Δφ (rad) at the run's compare time
and :func:`~launchdiv_ros.core.divergence.interpolate_lambda_div` gives λ_div (N) per sweep.
They are compared with the monitor's last recorded verdicts on STATUS:

- a run agrees when both give the same state (stable / unstable) and Δφ, φ_nose, φ_tail agree
  within ``atol_rad + rtol·|Δφ|``; a run the monitor called stale agrees when the recorded
  history does not reach its compare time either;
- a sweep agrees when both are bracketed or both not, and λ_div agrees within ``rtol·λ_div``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from launchdiv_ros import messages, topics
from launchdiv_ros.bag import BagReader
from launchdiv_ros.core.divergence import (
    SlopeCriterion,
    SweepRun,
    interpolate_lambda_div,
    slope_criterion,
)
from launchdiv_ros.core.errors import BagError, InputError

# The monitor and this module run the same core function on the same recorded floats, and the
NO_RUN_JUDGED = "no run was judged (every run is stale or stops before compare_time)"
# status values are written as repr (exact round trip): agreement is expected to the last bit.
# The tolerances only absorb a monitor that formats or accumulates differently.
DEFAULT_ATOL_RAD = 1e-12
DEFAULT_RTOL = 1e-9
# A stamp is on the step grid when within this fraction of Δt of i·Δt (the monitor's rule).
GRID_TOLERANCE = 1e-3


@dataclass(frozen=True)
class RunCheck:
    """One run: the recomputed criterion, the recorded verdict and whether they agree.

    Angles in rad, λ in N, times in s. ``recomputed`` is None when the recorded history does not
    reach compare_time; ``recorded_state`` is None when the monitor recorded no verdict.
    """

    run_id: str
    sweep_id: str
    lambda_N: float  # noqa: N815
    alpha_deg: float
    compare_time_s: float
    samples: int
    recomputed: SlopeCriterion | None
    recorded_state: str | None
    recorded_delta_phi_rad: float | None
    delta_phi_difference_rad: float | None
    agree: bool
    reason: str

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (NaN becomes None)."""
        data = asdict(self)
        data["recomputed"] = (self.recomputed.document() if self.recomputed is not None
                              else None)
        return _finite(data)


@dataclass(frozen=True)
class SweepCheck:
    """One sweep: λ_div (N) recomputed and recorded (None when not bracketed)."""

    sweep_id: str
    runs: int
    lambda_div_N: float | None  # noqa: N815
    recorded_lambda_div_N: float | None  # noqa: N815
    recorded_bracketed: bool | None
    agree: bool
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return _finite(asdict(self))


@dataclass(frozen=True)
class AnalysisReport:
    """Everything ``launchdiv analyze`` reports; ``agree`` is the exit status."""

    bag: str
    complete_bag: bool
    message_count: int
    runs: tuple[RunCheck, ...]
    sweeps: tuple[SweepCheck, ...]
    atol_rad: float
    rtol: float
    notes: tuple[str, ...] = field(default=())

    @property
    def judged_runs(self) -> int:
        """Runs with a recomputed verdict (stable or unstable): stale or cut runs are not."""
        return sum(r.recomputed is not None for r in self.runs)

    @property
    def agree(self) -> bool:
        """True when every run and every sweep agrees and at least one run was judged: a bag
        whose every run went stale holds no verdict, and no verdict is not agreement."""
        return (self.judged_runs > 0 and all(r.agree for r in self.runs)
                and all(s.agree for s in self.sweeps))

    def to_dict(self) -> dict[str, Any]:
        return {
            "bag": self.bag,
            "complete_bag": self.complete_bag,
            "message_count": self.message_count,
            "agree": self.agree,
            "judged_runs": self.judged_runs,
            "tolerance": {"atol_rad": self.atol_rad, "rtol": self.rtol},
            "runs": [r.to_dict() for r in self.runs],
            "sweeps": [s.to_dict() for s in self.sweeps],
            "notes": list(self.notes),
        }


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


@dataclass
class _Recorded:
    infos: dict[str, messages.RunInfo] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)
    times: dict[str, list[float]] = field(default_factory=dict)
    rows: dict[str, list[np.ndarray]] = field(default_factory=dict)
    verdicts: dict[str, messages.RunVerdict] = field(default_factory=dict)
    sweeps: dict[str, messages.SweepVerdict] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _grid_time(stamp_s: float, info: messages.RunInfo) -> float | None:
    """t = i·Δt for a stamp on the run's step grid (None when off it).

    The stepper computes its times as i·Δt and the stamp carries them rounded to the ns; the
    monitor maps a stamp back to i·Δt, and so does this module, so both feed the criterion the
    same floats.
    """
    index = round(stamp_s / info.time_step_s)
    if abs(stamp_s - index * info.time_step_s) > GRID_TOLERANCE * info.time_step_s:
        return None
    return index * info.time_step_s


def _collect(reader: BagReader) -> _Recorded:
    recorded = _Recorded()
    wanted = [topics.RUN_INFO, topics.STATE, topics.STATUS]
    for item in reader.messages(wanted, decode=True):
        msg = item.message
        try:
            if item.topic == topics.RUN_INFO:
                info = messages.run_info_from_message(msg)
                if info.run_id not in recorded.infos:
                    recorded.order.append(info.run_id)
                recorded.infos[info.run_id] = info
                # a run restarted under the same id starts a fresh history
                recorded.times[info.run_id] = []
                recorded.rows[info.run_id] = []
            elif item.topic == topics.STATE:
                run_id = str(msg.header.frame_id)
                if run_id not in recorded.times:
                    recorded.notes.append(f"state sample of unannounced run {run_id!r} skipped")
                    continue
                time_s = _grid_time(messages.state_time(msg), recorded.infos[run_id])
                history = recorded.times[run_id]
                if time_s is None or (history and time_s <= history[-1]):
                    recorded.notes.append(
                        f"{run_id} sample at {messages.state_time(msg)!r} s off the step grid, "
                        "repeated or late: skipped"
                    )
                    continue
                history.append(time_s)
                recorded.rows[run_id].append(messages.state_incidence(msg))
            else:
                sweep = messages.sweep_from_message(msg)
                recorded.sweeps[sweep.sweep_id] = sweep  # the last one holds the final verdicts
                for verdict in sweep.runs:
                    recorded.verdicts[verdict.run_id] = verdict
        except messages.MalformedMessageError as err:
            recorded.notes.append(f"malformed message at {item.log_time_ns} ns skipped: {err}")
    return recorded


def _close(a: float, b: float, atol: float, rtol: float) -> bool:
    return abs(a - b) <= atol + rtol * max(abs(a), abs(b))


def _check_run(
    info: messages.RunInfo,
    times: list[float],
    rows: list[np.ndarray],
    verdict: messages.RunVerdict | None,
    atol: float,
    rtol: float,
) -> RunCheck:
    criterion: SlopeCriterion | None = None
    history_note = ""
    if times and times[-1] >= info.compare_time_s and times[0] <= info.compare_time_s:
        try:
            criterion = slope_criterion(
                np.asarray(times), np.vstack(rows), info.alpha0_rad, info.compare_time_s
            )
        except InputError as err:
            history_note = f"history not usable: {err}"
    else:
        span = f"[{times[0]:g}, {times[-1]:g}] s" if times else "no samples"
        history_note = f"history {span} does not reach compare_time {info.compare_time_s:g} s"

    recorded_state = verdict.state if verdict is not None else None
    recorded_dphi = verdict.delta_phi_rad if verdict is not None else None
    difference: float | None = None
    if verdict is None:
        agree = criterion is None
        reason = (
            "no recorded verdict and " + history_note
            if criterion is None
            else f"monitor recorded no verdict; recomputed {criterion.state}"
        )
    elif verdict.state == topics.STATE_STALE:
        agree = criterion is None
        reason = (
            f"stale in both: {history_note}"
            if criterion is None
            else f"monitor said stale but the bag holds the history to compare_time "
            f"(recomputed {criterion.state})"
        )
    elif criterion is None:
        agree = False
        reason = f"monitor said {verdict.state}; {history_note}"
    else:
        difference = abs(criterion.delta_phi - verdict.delta_phi_rad)
        same_numbers = all(
            _close(mine, theirs, atol, rtol)
            for mine, theirs in (
                (criterion.delta_phi, verdict.delta_phi_rad),
                (criterion.phi_nose, verdict.phi_nose_rad),
                (criterion.phi_tail, verdict.phi_tail_rad),
            )
        )
        same_state = criterion.state == verdict.state
        agree = same_numbers and same_state
        if agree:
            reason = f"{criterion.state}, |ΔΔφ| = {difference:.3g} rad"
        else:
            reason = (
                f"recomputed {criterion.state} Δφ = {criterion.delta_phi!r} rad, monitor "
                f"{verdict.state} Δφ = {verdict.delta_phi_rad!r} rad"
            )
    return RunCheck(
        run_id=info.run_id,
        sweep_id=info.sweep_id,
        lambda_N=info.lambda_N,
        alpha_deg=info.alpha_deg,
        compare_time_s=info.compare_time_s,
        samples=len(times),
        recomputed=criterion,
        recorded_state=recorded_state,
        recorded_delta_phi_rad=recorded_dphi,
        delta_phi_difference_rad=difference,
        agree=agree,
        reason=reason,
    )


def _check_sweep(
    sweep_id: str,
    runs: Iterable[RunCheck],
    recorded: messages.SweepVerdict | None,
    rtol: float,
) -> SweepCheck:
    done = [r for r in runs if r.recomputed is not None]
    ours = interpolate_lambda_div(SweepRun(r.lambda_N, r.recomputed) for r in done)  # type: ignore[arg-type]
    if recorded is None:
        reason = "no recorded sweep status"
        if ours is not None:
            reason += f"; recomputed λ_div = {ours:.6g} N"
        return SweepCheck(sweep_id, len(done), ours, None, None, ours is None, reason)
    theirs = recorded.lambda_div_N if recorded.bracketed else None
    if ours is None or theirs is None:
        agree = ours is None and theirs is None
        reason = "not bracketed in both" if agree else (
            f"bracketed differs: recomputed {ours!r}, monitor {theirs!r}"
        )  # fmt: skip
    else:
        agree = _close(ours, theirs, 0.0, rtol)
        reason = f"λ_div recomputed {ours!r} N, monitor {theirs!r} N"
    return SweepCheck(sweep_id, len(done), ours, theirs, recorded.bracketed, agree, reason)


def analyze_bag(
    bag: str | os.PathLike[str], *, atol_rad: float = DEFAULT_ATOL_RAD, rtol: float = DEFAULT_RTOL
) -> AnalysisReport:
    """Recompute every run's Δφ and every sweep's λ_div of ``bag``; compare with the monitor.

    Raises BagError when the bag is unreadable or holds no launchdiv run (no RUN_INFO).
    """
    for name, value in (("atol_rad", atol_rad), ("rtol", rtol)):
        if not (math.isfinite(value) and value >= 0.0):
            raise InputError(f"{name} = {value!r}: must be finite and >= 0")
    reader = BagReader(bag)
    recorded = _collect(reader)
    if not recorded.infos:
        raise BagError(
            f"bag = '{bag}': holds no run ({topics.RUN_INFO} has no valid message); "
            f"topics: {sorted(reader.topics)}"
        )
    checks = tuple(
        _check_run(
            recorded.infos[run_id],
            recorded.times[run_id],
            recorded.rows[run_id],
            recorded.verdicts.get(run_id),
            atol_rad,
            rtol,
        )
        for run_id in recorded.order
    )
    notes = list(recorded.notes)
    for run_id in recorded.verdicts:
        if run_id not in recorded.infos:
            notes.append(f"monitor verdict for unannounced run {run_id!r}")
    extra = [
        RunCheck(run_id, "", v.lambda_N, v.alpha_deg, v.compare_time_s, 0, None, v.state,
                 v.delta_phi_rad, None, False, "verdict for a run the bag never announced")
        for run_id, v in recorded.verdicts.items()
        if run_id not in recorded.infos
    ]  # fmt: skip
    sweep_ids = list(dict.fromkeys(c.sweep_id for c in checks))
    sweeps = tuple(
        _check_sweep(sid, [c for c in checks if c.sweep_id == sid], recorded.sweeps.get(sid), rtol)
        for sid in sweep_ids
    )
    if not any(c.recomputed is not None for c in checks):
        notes.append(NO_RUN_JUDGED)
    if not reader.complete:
        notes.append("bag was not closed cleanly (no summary or no metadata.yaml): read to its "
                     "last flush")  # fmt: skip
    return AnalysisReport(
        bag=str(bag),
        complete_bag=reader.complete,
        message_count=reader.message_count,
        runs=checks + tuple(extra),
        sweeps=sweeps,
        atol_rad=atol_rad,
        rtol=rtol,
        notes=tuple(notes),
    )
