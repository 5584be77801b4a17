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
- and, whatever the monitor said, when its samples are the ones the response node publishes:
  every i = 0..n (n = ``core.response.step_count(time_step_s, end_time_s)``) exactly once, on
  the grid, none before the gust or beyond end_time. A stale run may lack a tail (its samples
  stopped) but nothing else. A run that fails this names its missing or extra indices;
- a sweep agrees when both are bracketed or both not, and λ_div agrees within ``rtol·λ_div``;
- a bag that records the flight margin: every live margin recomputed from the recorded envelope
  and telemetry (launchdiv_ros.report.flight).

The order of the messages does not matter: samples are kept under their frame_id and matched
to their run_info once the whole bag is read (a sample may be recorded before its run_info:
the two topics have no joint order).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from launchdiv_ros.bag import BagReader
from launchdiv_ros.bag.history import RUN_TOPICS, read_bag
from launchdiv_ros.core.divergence import (
    SlopeCriterion,
    SweepRun,
    interpolate_lambda_div,
    slope_criterion,
)
from launchdiv_ros.core.errors import BagError, InputError
from launchdiv_ros.core.response import step_count
from launchdiv_ros.interfaces import messages, topics

NO_RUN_JUDGED = "no run was judged (every run is stale or stops before compare_time)"
# The monitor and this module run the same core function on the same recorded floats, and the
# status values are written as repr (exact round trip): agreement is expected to the last bit.
# The tolerances only absorb a monitor that formats or accumulates differently.
DEFAULT_ATOL_RAD = 1e-12
DEFAULT_RTOL = 1e-9
# A stamp is on the step grid when within this fraction of Δt of i·Δt (the monitor's rule).
GRID_TOLERANCE = 1e-3
# A run's missing / extra / duplicated indices are listed up to this many (counts are exact).
MAX_LISTED_INDICES = 1000
# Malformed messages of one topic get a note each up to this many, then one count.


@dataclass(frozen=True)
class RunCheck:
    """One run: the recomputed criterion, the recorded verdict and whether they agree.

    Angles in rad, λ in N, times in s. ``recomputed`` is None when the recorded history does not
    reach compare_time; ``recorded_state`` is None when the monitor recorded no verdict.

    The sample grid: the run's samples are t = i·Δt for i = 0..n (n from its time_step_s and
    end_time_s, ``expected_samples`` = n + 1), each exactly once. ``missing_indices`` (the first
    MAX_LISTED_INDICES of ``missing_count``), ``extra_indices`` (i < 0 or i > n: before the gust
    or beyond end_time), ``duplicate_indices``, ``off_grid_samples`` (stamps more than
    GRID_TOLERANCE·Δt from every i·Δt) and ``malformed_samples`` (skipped) say where it is not;
    ``grid_ok`` is False when any is non-empty, except the tail a stale run never produced.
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
    expected_samples: int | None = None
    grid_ok: bool = True
    missing_indices: tuple[int, ...] = ()
    missing_count: int = 0
    extra_indices: tuple[int, ...] = ()
    duplicate_indices: tuple[int, ...] = ()
    off_grid_samples: int = 0
    malformed_samples: int = 0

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
    run_count: int | None = None  # the runs its run_infos announce
    missing_run_indices: tuple[int, ...] = ()  # run_index never announced in the bag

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
    flight: Any = None  # report.flight.FlightCheck of a bag that records the flight margin
    montecarlo: dict[str, Any] | None = None  # the Monte Carlo summary the run published

    @property
    def judged_runs(self) -> int:
        """Runs with a recomputed verdict (stable or unstable): stale or cut runs are not."""
        return sum(r.recomputed is not None for r in self.runs)

    @property
    def agree(self) -> bool:
        """True when every run and every sweep agrees and at least one run was judged: a bag
        whose every run went stale holds no verdict, and no verdict is not agreement."""
        return (self.judged_runs > 0 and all(r.agree for r in self.runs)
                and all(s.agree for s in self.sweeps)
                and (self.flight is None or self.flight.agree))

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
            "flight": None if self.flight is None else self.flight.to_dict(),
            "montecarlo": self.montecarlo,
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
class _Grid:
    """A run's samples checked against its step grid (see :class:`RunCheck`)."""

    expected: int | None
    times: list[float]
    rows: list[np.ndarray]
    present: list[int]
    missing_count: int = 0
    missing: tuple[int, ...] = ()
    extra: tuple[int, ...] = ()
    duplicates: tuple[int, ...] = ()
    off_grid: list[float] = field(default_factory=list)
    malformed: int = 0
    problem: str = ""  # the grid itself cannot be built

    @property
    def tail_only(self) -> bool:
        """True when the only defect is a missing tail: indices 0..k present, k+1..n not."""
        return (not (self.extra or self.duplicates or self.off_grid or self.malformed
                     or self.problem)
                and (not self.present or self.present[-1] == len(self.present) - 1))

    @property
    def ok(self) -> bool:
        return self.tail_only and self.missing_count == 0

    def describe(self, time_step_s: float) -> str:
        """The defects in one line, indices listed (ranges as a–b)."""
        if self.problem:
            return self.problem
        parts = []
        n = (self.expected or 0) - 1
        if self.missing_count:
            listed = _ranges(self.missing)
            more = "" if len(self.missing) == self.missing_count else ", …"
            parts.append(f"missing i = {listed}{more} ({self.missing_count} of "
                         f"{self.expected} samples t = i·{time_step_s:g} s, i = 0..{n})")
        if self.extra:
            parts.append(f"extra i = {_ranges(self.extra)} (outside 0..{n}: before the gust or "
                         "beyond end_time)")
        if self.duplicates:
            parts.append(f"duplicated i = {_ranges(self.duplicates)}")
        if self.off_grid:
            shown = ", ".join(f"{t!r}" for t in self.off_grid[:5])
            more = ", …" if len(self.off_grid) > 5 else ""
            parts.append(f"{len(self.off_grid)} off the step grid (t = {shown}{more} s)")
        if self.malformed:
            parts.append(f"{self.malformed} malformed samples skipped")
        return "samples: " + "; ".join(parts)


def _ranges(indices: Iterable[int]) -> str:
    """Sorted indices as '0, 3–16, 18'."""
    out: list[str] = []
    values = sorted(indices)
    k = 0
    while k < len(values):
        j = k
        while j + 1 < len(values) and values[j + 1] == values[j] + 1:
            j += 1
        out.append(str(values[k]) if j == k else f"{values[k]}–{values[j]}")
        k = j + 1
    return ", ".join(out)


def _grid_index(stamp_s: float, info: messages.RunInfo) -> int | None:
    """i of a stamp on the run's step grid t = i·Δt (None when off it).

    The stepper computes its times as i·Δt and the stamp carries them rounded to the ns; the
    monitor maps a stamp back to i·Δt, and so does this module, so both feed the criterion the
    same floats.
    """
    index = round(stamp_s / info.time_step_s)
    if abs(stamp_s - index * info.time_step_s) > GRID_TOLERANCE * info.time_step_s:
        return None
    return index


def _check_grid(info: messages.RunInfo,
                history: list[messages.StateSample | None]) -> _Grid:
    """Every recorded sample of a run placed on its grid i = 0..n; the history for the criterion
    is the samples on it, once each (the first recorded of a duplicate), in time order."""
    try:
        ratio = info.end_time_s / info.time_step_s
        if not (math.isfinite(ratio) and ratio > 0.0):
            raise InputError(f"end_time_s / time_step_s = {ratio!r}")
        n = step_count(info.time_step_s, info.end_time_s)
    except (InputError, OverflowError, ZeroDivisionError) as err:
        return _Grid(None, [], [], [], problem=f"run_info has no step grid ({err})")
    width = info.station_count
    found: dict[int, np.ndarray] = {}
    extra: set[int] = set()
    duplicates: set[int] = set()
    off_grid: list[float] = []
    malformed = 0
    for sample in history:
        if sample is None:
            malformed += 1
            continue
        stamp, row = sample.t, sample.local_incidence
        width = width or row.size
        if row.size != width:  # the monitor skips such a sample as malformed too
            malformed += 1
            continue
        index = _grid_index(stamp, info)
        if index is None:
            off_grid.append(stamp)
        elif index < 0 or index > n:
            extra.add(index)
        elif index in found:
            duplicates.add(index)
        else:
            found[index] = row
    present = sorted(found)
    missing: list[int] = []
    previous = -1
    for index in [*present, n + 1]:
        # the gaps between present indices, listed up to MAX_LISTED_INDICES
        gap = range(previous + 1, min(index, previous + 1 + MAX_LISTED_INDICES - len(missing)))
        missing.extend(gap)
        previous = index
        if len(missing) >= MAX_LISTED_INDICES:
            break
    return _Grid(
        expected=n + 1,
        times=[i * info.time_step_s for i in present],
        rows=[found[i] for i in present],
        present=present,
        missing_count=n + 1 - len(present),
        missing=tuple(missing),
        extra=tuple(sorted(extra))[:MAX_LISTED_INDICES],
        duplicates=tuple(sorted(duplicates))[:MAX_LISTED_INDICES],
        off_grid=off_grid,
        malformed=malformed,
    )


def _close(a: float, b: float, atol: float, rtol: float) -> bool:
    return abs(a - b) <= atol + rtol * max(abs(a), abs(b))


def _check_run(
    info: messages.RunInfo,
    grid: _Grid,
    verdict: messages.RunVerdict | None,
    atol: float,
    rtol: float,
    conflict: str = "",
) -> RunCheck:
    times, rows = grid.times, grid.rows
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
    # The sample grid is checked whatever the monitor said: a verdict, even a matching one, on
    # a history with holes or extra samples is not a verdict on the run that was published.
    # The one exception is a stale run: its samples stopped (that is what stale means), so a
    # missing tail, and only a tail, is what the monitor reported.
    stale = verdict is not None and verdict.state == topics.STATE_STALE
    grid_ok = grid.ok or (stale and grid.tail_only)
    if conflict:
        agree, reason = False, f"{conflict}; {reason}"
    if not grid_ok:
        agree, reason = False, f"{grid.describe(info.time_step_s)}; {reason}"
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
        expected_samples=grid.expected,
        grid_ok=grid_ok,
        missing_indices=grid.missing,
        missing_count=grid.missing_count,
        extra_indices=grid.extra,
        duplicate_indices=grid.duplicates,
        off_grid_samples=len(grid.off_grid),
        malformed_samples=grid.malformed,
    )


def _sweep_coverage(infos: Iterable[messages.RunInfo]) -> tuple[int | None, tuple[int, ...], str]:
    """(run_count, run indices never announced, why the runs do not add up or "").

    Every run_info of a sweep carries its run_index of run_count: a bag that lacks one of them
    lacks a whole run (cut short, or the run never started), which no per-run check can see.
    """
    infos = list(infos)
    counts = sorted({info.run_count for info in infos})
    if len(counts) != 1:
        return None, (), f"its runs disagree on run_count ({counts})"
    count = counts[0]
    indices = [info.run_index for info in infos]
    outside = sorted({i for i in indices if not 0 <= i < count})
    if outside:
        return count, (), f"run_index {_ranges(outside)} outside 0..{count - 1}"
    repeated = sorted({i for i in indices if indices.count(i) > 1})
    if repeated:
        return count, (), f"run_index {_ranges(repeated)} announced by two runs"
    absent = tuple(sorted(set(range(min(count, MAX_LISTED_INDICES))) - set(indices)))
    if absent:
        return count, absent, (f"the bag holds {len(indices)} of its {count} runs "
                               f"(run_index {_ranges(absent)} never announced)")
    return count, (), ""


def _check_sweep(
    sweep_id: str,
    runs: Iterable[RunCheck],
    recorded: messages.SweepVerdict | None,
    rtol: float,
    infos: Iterable[messages.RunInfo] = (),
) -> SweepCheck:
    done = [r for r in runs if r.recomputed is not None]
    ours = interpolate_lambda_div(SweepRun(r.lambda_N, r.recomputed) for r in done)  # type: ignore[arg-type]
    run_count, absent, coverage = _sweep_coverage(infos)
    theirs: float | None = None
    if recorded is None:
        reason = "no recorded sweep status"
        if ours is not None:
            reason += f"; recomputed λ_div = {ours:.6g} N"
        agree = ours is None
    else:
        theirs = recorded.lambda_div_N if recorded.bracketed else None
        if ours is None or theirs is None:
            agree = ours is None and theirs is None
            reason = "not bracketed in both" if agree else (
                f"bracketed differs: recomputed {ours!r}, monitor {theirs!r}"
            )
        else:
            agree = _close(ours, theirs, 0.0, rtol)
            reason = f"λ_div recomputed {ours!r} N, monitor {theirs!r} N"
    if coverage:
        agree, reason = False, f"{coverage}; {reason}"
    return SweepCheck(sweep_id, len(done), ours, theirs,
                      None if recorded is None else recorded.bracketed, agree, reason,
                      run_count, absent)


def analyze_bag(
    bag: str | os.PathLike[str], *, atol_rad: float = DEFAULT_ATOL_RAD, rtol: float = DEFAULT_RTOL
) -> AnalysisReport:
    """Recompute every run's Δφ and every sweep's λ_div of ``bag``; compare with the monitor.

    Raises BagError when the bag is unreadable or holds no launchdiv run (no RUN_INFO), unless
    it is a recording cut short before its first run_info (then no run is judged: disagree).
    """
    for name, value in (("atol_rad", atol_rad), ("rtol", rtol)):
        if not (math.isfinite(value) and value >= 0.0):
            raise InputError(f"{name} = {value!r}: must be finite and >= 0")
    reader = BagReader(bag)
    # a contract topic of another type would be decoded as that type and read as garbage
    reader.check_types(topics.TOPIC_TYPES)
    recorded = read_bag(reader, RUN_TOPICS)
    cut_before_runs = not reader.complete and topics.RUN_INFO in reader.topics
    if not recorded.infos and cut_before_runs:
        # a launchdiv recording (its RUN_INFO channel is declared) cut short before its first
        # run_info: nothing can be judged, which is not agreement (exit 1), not a foreign bag
        recorded.notes.append(f"the bag ends before its first complete {topics.RUN_INFO} "
                              "message: no run to judge")
    elif not recorded.infos:
        raise BagError(
            f"bag = '{bag}': holds no run ({topics.RUN_INFO} has no valid message); "
            f"topics: {sorted(reader.topics)}"
        )
    checks = tuple(
        _check_run(
            recorded.infos[run_id],
            _check_grid(recorded.infos[run_id], recorded.samples.get(run_id, [])),
            recorded.verdicts.get(run_id),
            atol_rad,
            rtol,
            recorded.conflicts.get(run_id, ""),
        )
        for run_id in recorded.order
    )
    notes = list(reader.notes) + list(recorded.notes)
    for run_id in recorded.verdicts:
        if run_id not in recorded.infos:
            notes.append(f"monitor verdict for unannounced run {run_id!r}")
    extra = [
        RunCheck(run_id, "", v.lambda_N, v.alpha_deg, v.compare_time_s,
                 len(recorded.samples.get(run_id, [])), None, v.state, v.delta_phi_rad, None,
                 False, "verdict for a run the bag never announced", grid_ok=False)
        for run_id, v in recorded.verdicts.items()
        if run_id not in recorded.infos
    ]
    sweep_ids = list(dict.fromkeys(c.sweep_id for c in checks))
    sweeps = tuple(
        _check_sweep(sid, [c for c in checks if c.sweep_id == sid], recorded.sweeps.get(sid), rtol,
                     [i for i in recorded.infos.values() if i.sweep_id == sid])
        for sid in sweep_ids
    )
    if not any(c.recomputed is not None for c in checks):
        notes.append(NO_RUN_JUDGED)
    if not reader.complete and not reader.notes:
        notes.append("bag was not closed cleanly (no summary or no metadata.yaml): read to its "
                     "last flush")
    from launchdiv_ros.report.flight import check_flight, read_flight, recorded_alarm

    flight_record = read_flight(reader)
    flight_check = None
    if flight_record is not None:
        notes.extend(flight_record.notes)
        # the live margin is recomputed exactly: the angles' tolerance does not apply
        flight_check = check_flight(flight_record, alarm=recorded_alarm(reader))
    study = montecarlo_summary(reader, notes)
    return AnalysisReport(
        flight=flight_check,
        bag=str(bag),
        complete_bag=reader.complete,
        message_count=reader.message_count,
        runs=checks + tuple(extra),
        sweeps=sweeps,
        atol_rad=atol_rad,
        rtol=rtol,
        notes=tuple(notes),
        montecarlo=study,
    )


def montecarlo_summary(reader: BagReader, notes: list[str]) -> dict[str, Any] | None:
    """The last Monte Carlo summary recorded in the bag (``launchdiv run --montecarlo``): its
    JSON document, or None (with a note when one was recorded but does not read as one). It is
    reported as recorded, not recomputed: ``launchdiv montecarlo`` with the summary's seed and
    settings reproduces it."""
    topic = topics.MONTECARLO_SUMMARY
    if topic not in reader.topics:
        return None
    if reader.topics[topic].type != topics.STRING:
        notes.append(f"{topic}: type {reader.topics[topic].type}, not {topics.STRING}: skipped")
        return None
    last = None
    for message in reader.messages([topic], decode=True):
        last = message
    if last is None:
        return None
    try:
        document = json.loads(str(last.message.data))
    except (AttributeError, ValueError) as err:
        notes.append(f"{topic}: the summary is not JSON ({type(err).__name__}): skipped")
        return None
    if not isinstance(document, dict) or "samples" not in document or "margin" not in document:
        notes.append(f"{topic}: not a Monte Carlo summary document: skipped")
        return None
    return document
