"""Runs and verdicts (diagnostic_msgs): the run info the response node announces and the
monitor's statuses. Values are key/value strings, numbers as Python ``repr`` (an exact float round
trip). Units: N, deg (``alpha_deg`` keys), rad, s, %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from launchdiv_ros.interfaces import topics
from launchdiv_ros.interfaces._common import (
    MalformedMessageError,
    boolean,
    count,
    key_values,
    level_byte,
    level_of,
    number,
    values_dict,
)

if TYPE_CHECKING:
    from launchdiv_ros.core.divergence import SlopeCriterion


@dataclass(frozen=True)
class RunInfo:
    """One response run, announced on RUN_INFO at its start.

    run_id: the run's name (also every state sample's header.frame_id). lambda_N: λ, N.
    alpha_deg: α0, degrees. time_step_s, end_time_s, compare_time_s: s. sweep_id: the sweep it
    belongs to; run_index (0-based) of run_count runs. reference_lambda_N: λ_ref, N.
    station_count: N. method: "averaged", "held" or "exact". start_stamp_ns: the stamp of the
    run's t = 0, ns (a sample's stamp minus it is its time since the gust; 0 in older bags, whose
    stamps were that time). mach: the Mach number of the loads (NaN when not said);
    flight_speed_m_s: U∞ of the aerodynamic damping, 0 when the damping is off;
    compare_time_rule: the rule that chose compare_time_s ("" when not said).
    """

    run_id: str
    lambda_N: float  # noqa: N815 (the paper's symbol λ, in N)
    alpha_deg: float
    time_step_s: float
    end_time_s: float
    compare_time_s: float
    sweep_id: str = ""
    run_index: int = 0
    run_count: int = 1
    reference_lambda_N: float = math.nan  # noqa: N815
    station_count: int = 0
    method: str = "held"
    vehicle: str = ""
    real_time_factor: float = 0.0  # pace of the samples: 0 as fast as possible, 1 wall clock
    start_stamp_ns: int = 0
    mach: float = math.nan
    flight_speed_m_s: float = 0.0
    compare_time_rule: str = ""

    def time_of(self, stamp_ns: int) -> float:
        """A sample's simulated time since the gust, s, from its stamp (ns)."""
        return (int(stamp_ns) - self.start_stamp_ns) * 1e-9

    @property
    def alpha0_rad(self) -> float:
        """α0, rad."""
        return math.radians(self.alpha_deg)


def run_info_to_message(info: RunInfo) -> Any:
    """RunInfo -> DiagnosticStatus (level OK, name RUN_INFO_NAME, hardware_id = vehicle)."""
    from diagnostic_msgs.msg import DiagnosticStatus

    msg = DiagnosticStatus()
    msg.level = level_byte(topics.LEVEL_OK)
    msg.name = topics.RUN_INFO_NAME
    msg.hardware_id = info.vehicle
    msg.message = (
        f"run {info.run_index + 1}/{info.run_count} started: λ = {info.lambda_N:g} N, "
        f"α0 = {info.alpha_deg:g}°"
    )
    def value(key: str) -> Any:
        found = getattr(info, key)
        # a Mach number not said is left empty (NaN is no value to read back)
        return None if key == "mach" and not math.isfinite(found) else found

    msg.values = key_values((key, value(key)) for key in topics.RUN_INFO_KEYS)
    return msg


@dataclass(frozen=True)
class Progress:
    """The response node's account at the end of a run or a sweep: ``state``
    (topics.PROGRESS_RUN_DONE, PROGRESS_SWEEP_DONE or PROGRESS_STOPPED), ``sweep_id``,
    ``run_id`` ("" for a sweep), ``samples`` published (in the run, or in the whole sweep) and
    ``runs`` published (1 for a run)."""

    state: str
    sweep_id: str
    run_id: str
    samples: int
    runs: int


def progress_to_message(progress: Progress, vehicle: str = "") -> Any:
    """Progress -> DiagnosticStatus on PROGRESS."""
    from diagnostic_msgs.msg import DiagnosticStatus

    return DiagnosticStatus(
        level=level_byte(topics.LEVEL_OK), name=topics.PROGRESS_NAME, hardware_id=vehicle,
        message=f"{progress.state}: {progress.run_id or progress.sweep_id}, "
                f"{progress.samples} samples",
        values=key_values((key, getattr(progress, key))
                          for key in ("state", "sweep_id", "run_id", "samples", "runs")))


def progress_from_message(msg: Any) -> Progress:
    """DiagnosticStatus on PROGRESS -> Progress; MalformedMessageError when it breaks the
    contract."""
    where = topics.PROGRESS
    values = values_dict(msg)
    state = values.get("state", "")
    if state not in (topics.PROGRESS_RUN_DONE, topics.PROGRESS_SWEEP_DONE,
                     topics.PROGRESS_STOPPED):
        raise MalformedMessageError(f"{where}.state = {state!r}: must be "
                                    f"{topics.PROGRESS_RUN_DONE}, {topics.PROGRESS_SWEEP_DONE} "
                                    f"or {topics.PROGRESS_STOPPED}")
    sweep_id = values.get("sweep_id", "")
    if not sweep_id:
        raise MalformedMessageError(f"{where}.sweep_id: missing or empty")
    return Progress(state, sweep_id, values.get("run_id", ""), count(values, "samples", where),
                    count(values, "runs", where))


def run_info_from_message(msg: Any) -> RunInfo:
    """DiagnosticStatus on RUN_INFO -> RunInfo (checks every key and its rule)."""
    where = topics.RUN_INFO
    values = values_dict(msg)
    run_id = values.get("run_id", "")
    if not run_id:
        raise MalformedMessageError(f"{where}.run_id: missing or empty")
    numbers = {
        key: number(values, key, where)
        for key in ("lambda_N", "alpha_deg", "time_step_s", "end_time_s", "compare_time_s")
    }
    for key, value in numbers.items():
        if not math.isfinite(value):
            raise MalformedMessageError(f"{where}.{key} = {value}: must be finite")
    if numbers["time_step_s"] <= 0.0:
        raise MalformedMessageError(f"{where}.time_step_s = {numbers['time_step_s']}: must be > 0")
    if numbers["alpha_deg"] == 0.0:
        raise MalformedMessageError(f"{where}.alpha_deg = 0: must be non-zero")
    if not 0.0 <= numbers["compare_time_s"] <= numbers["end_time_s"]:
        raise MalformedMessageError(
            f"{where}.compare_time_s = {numbers['compare_time_s']}: must lie in "
            f"[0, end_time_s = {numbers['end_time_s']}]"
        )

    for key in ("mach", "flight_speed_m_s"):
        if values.get(key):
            value = number(values, key, where)
            if not (math.isfinite(value) and value >= 0.0):
                raise MalformedMessageError(f"{where}.{key} = {value}: must be finite and >= 0")
    return RunInfo(
        run_id=run_id,
        sweep_id=values.get("sweep_id", ""),
        run_index=count(values, "run_index", where, 0),
        run_count=count(values, "run_count", where, 1),
        reference_lambda_N=number(values, "reference_lambda_N", where, allow_empty=True)
        if "reference_lambda_N" in values else math.nan,
        station_count=count(values, "station_count", where, 0),
        method=values.get("method", "held"),
        vehicle=str(msg.hardware_id),
        real_time_factor=(number(values, "real_time_factor", where)
                          if values.get("real_time_factor") else 0.0),
        start_stamp_ns=count(values, "start_stamp_ns", where, 0),
        mach=(number(values, "mach", where) if values.get("mach") else math.nan),
        flight_speed_m_s=(number(values, "flight_speed_m_s", where)
                          if values.get("flight_speed_m_s") else 0.0),
        compare_time_rule=values.get("compare_time_rule", ""),
        **numbers,
    )


@dataclass(frozen=True)
class RunVerdict:
    """The monitor's verdict on one run (angles rad, λ N, time s); NaN angles when stale."""

    run_id: str
    lambda_N: float  # noqa: N815
    alpha_deg: float
    compare_time_s: float
    phi_nose_rad: float
    phi_tail_rad: float
    phi_average_rad: float
    phi_initial_rad: float
    delta_phi_rad: float
    state: str  # topics.STATE_STABLE | STATE_UNSTABLE | STATE_STALE
    samples: int = 0
    lost_samples: int = 0

    @property
    def level(self) -> int:
        return {
            topics.STATE_STABLE: topics.LEVEL_OK,
            topics.STATE_UNSTABLE: topics.LEVEL_ERROR,
        }.get(self.state, topics.LEVEL_STALE)

    @classmethod
    def from_criterion(cls, info: RunInfo, criterion: SlopeCriterion, samples: int,
                       lost: int) -> RunVerdict:
        """From a core SlopeCriterion of the run announced by ``info``."""
        return cls(
            run_id=info.run_id,
            lambda_N=info.lambda_N,
            alpha_deg=info.alpha_deg,
            compare_time_s=float(criterion.compare_time),
            phi_nose_rad=float(criterion.phi_nose),
            phi_tail_rad=float(criterion.phi_tail),
            phi_average_rad=float(criterion.phi_average),
            phi_initial_rad=float(criterion.phi_initial),
            delta_phi_rad=float(criterion.delta_phi),
            state=topics.STATE_STABLE if criterion.stable else topics.STATE_UNSTABLE,
            samples=samples,
            lost_samples=lost,
        )

    @classmethod
    def stale(cls, info: RunInfo, samples: int, lost: int) -> RunVerdict:
        nan = math.nan
        return cls(
            info.run_id, info.lambda_N, info.alpha_deg, info.compare_time_s,
            nan, nan, nan, info.alpha0_rad, nan, topics.STATE_STALE, samples, lost,
        )


@dataclass(frozen=True)
class SweepVerdict:
    """The sweep's summary: λ_div (N, NaN unless bracketed), margin (%), progress and state."""

    sweep_id: str
    lambda_div_N: float  # noqa: N815
    margin_percent: float
    bracketed: bool
    reference_lambda_N: float  # noqa: N815
    alpha_deg: float
    runs_done: int
    run_count: int
    complete: bool
    state: str  # topics.SWEEP_RUNNING | SWEEP_COMPLETE | SWEEP_STALE
    runs: tuple[RunVerdict, ...] = field(default=())

    @property
    def level(self) -> int:
        if self.state == topics.SWEEP_STALE:
            return topics.LEVEL_STALE
        if self.complete and not self.bracketed:
            return topics.LEVEL_WARN
        if self.bracketed and self.margin_percent <= 0.0:
            return topics.LEVEL_ERROR
        return topics.LEVEL_OK


def _run_status(verdict: RunVerdict, vehicle: str) -> Any:
    from diagnostic_msgs.msg import DiagnosticStatus

    status = DiagnosticStatus()
    status.level = level_byte(verdict.level)
    status.name = topics.RUN_STATUS_PREFIX + verdict.run_id
    status.hardware_id = vehicle
    if verdict.state == topics.STATE_STALE:
        status.message = f"λ = {verdict.lambda_N:g} N: stale, samples stopped before t_compare"
    else:
        status.message = (
            f"λ = {verdict.lambda_N:g} N: {verdict.state}, Δφ = {verdict.delta_phi_rad:+.6g} rad"
        )
    status.values = key_values((key, getattr(verdict, key)) for key in topics.RUN_STATUS_KEYS)
    return status


def _sweep_status(sweep: SweepVerdict, vehicle: str) -> Any:
    from diagnostic_msgs.msg import DiagnosticStatus

    status = DiagnosticStatus()
    status.level = level_byte(sweep.level)
    status.name = topics.SWEEP_STATUS_PREFIX + sweep.sweep_id
    status.hardware_id = vehicle
    if sweep.bracketed:
        status.message = (
            f"λ_div = {sweep.lambda_div_N:.6g} N, margin {sweep.margin_percent:+.3g} % "
            f"({sweep.runs_done}/{sweep.run_count} runs, {sweep.state})"
        )
    else:
        status.message = (
            f"not bracketed ({sweep.runs_done}/{sweep.run_count} runs, {sweep.state})"
        )
    status.values = key_values((key, getattr(sweep, key)) for key in topics.SWEEP_STATUS_KEYS)
    return status


def status_to_message(sweep: SweepVerdict, vehicle: str = "", stamp: Any = None,
                      cache: dict[str, tuple[RunVerdict, Any]] | None = None) -> Any:
    """SweepVerdict -> DiagnosticArray: one status per finished run (λ order), then the sweep's.

    ``cache`` (run_id -> (verdict, status)), kept by a caller that publishes the sweep again at
    every new verdict, reuses the status of a verdict already converted (the same object): each
    status costs its key/value messages, and a sweep's finished runs do not change.
    """
    from diagnostic_msgs.msg import DiagnosticArray

    msg = DiagnosticArray()
    if stamp is not None:
        msg.header.stamp = stamp
    statuses = []
    for verdict in sweep.runs:
        known = cache.get(verdict.run_id) if cache is not None else None
        if known is not None and known[0] is verdict:
            statuses.append(known[1])
            continue
        status = _run_status(verdict, vehicle)
        if cache is not None:
            cache[verdict.run_id] = (verdict, status)
        statuses.append(status)
    msg.status = [*statuses, _sweep_status(sweep, vehicle)]
    return msg


def run_verdict_from_status(status: Any) -> RunVerdict:
    """One run DiagnosticStatus of STATUS -> RunVerdict."""
    where = f"{topics.STATUS} {status.name}"
    values = values_dict(status)
    state = values.get("state", "")
    if state not in (topics.STATE_STABLE, topics.STATE_UNSTABLE, topics.STATE_STALE):
        raise MalformedMessageError(f"{where}.state = {state!r}: must be stable, unstable or stale")
    keys = ("lambda_N", "alpha_deg", "compare_time_s", "phi_nose_rad", "phi_tail_rad",
            "phi_average_rad", "phi_initial_rad", "delta_phi_rad")
    numbers = {key: number(values, key, where) for key in keys}
    return RunVerdict(
        run_id=values.get("run_id", str(status.name)[len(topics.RUN_STATUS_PREFIX) :]),
        state=state,
        samples=count(values, "samples", where),
        lost_samples=count(values, "lost_samples", where),
        **numbers,
    )


def sweep_from_message(msg: Any) -> SweepVerdict:
    """DiagnosticArray on STATUS -> SweepVerdict with its runs (the sweep status must be there)."""
    runs: list[RunVerdict] = []
    sweep_status = None
    for status in msg.status:
        name = str(status.name)
        if name.startswith(topics.RUN_STATUS_PREFIX):
            runs.append(run_verdict_from_status(status))
        elif name.startswith(topics.SWEEP_STATUS_PREFIX):
            sweep_status = status
    if sweep_status is None:
        raise MalformedMessageError(f"{topics.STATUS}: no {topics.SWEEP_STATUS_PREFIX}* status")
    where = f"{topics.STATUS} {sweep_status.name}"
    values = values_dict(sweep_status)
    return SweepVerdict(
        sweep_id=values.get("sweep_id", ""),
        lambda_div_N=number(values, "lambda_div_N", where, allow_empty=True),
        margin_percent=number(values, "margin_percent", where, allow_empty=True),
        bracketed=boolean(values, "bracketed", where),
        reference_lambda_N=number(values, "reference_lambda_N", where, allow_empty=True),
        alpha_deg=number(values, "alpha_deg", where, allow_empty=True),
        runs_done=count(values, "runs_done", where),
        run_count=count(values, "run_count", where),
        complete=boolean(values, "complete", where),
        state=values.get("state", ""),
        runs=tuple(runs),
    )


def status_level(status: Any) -> int:
    """A DiagnosticStatus level as an int (rclpy gives bytes, offline decoders an int)."""
    return level_of(status.level)
