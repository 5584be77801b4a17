"""The flight margin of a recorded run, offline: the envelope, the telemetry and the live margins
of a bag, and their recomputation.

No ROS runtime: the bag is read through the nodes' trust rule (bag.trust). Every recorded
status of the flight-margin node that answers a telemetry message (``telemetry_stamp_ns``) is
recomputed from the envelope recorded before it and that telemetry message by the node's own
rule, core.flight_margin.live_margin, and compared: the same state, and λ_div, the margins and
λ equal within ``rtol`` (the node and this module run the same function on the same floats, and
the status values are repr: agreement to the last bit is expected). Every telemetry message
must have its status, and no status may answer a message the bag does not hold.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from launchdiv_ros.bag import BagReader
from launchdiv_ros.bag.trust import TrustedReader
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.flight_margin import EnvelopeTable, live_margin
from launchdiv_ros.interfaces import flight, topics

FLIGHT_TOPICS = (topics.FLIGHT_ENVELOPE, topics.FLIGHT_CONDITION, topics.FLIGHT_STATUS)
DEFAULT_RTOL = 1e-12
MAX_LISTED = 20  # disagreements named, at most


@dataclass
class FlightRecord:
    """What a bag holds of the flight: the envelopes (log time ns, table), the telemetry in
    log-time order, the node's statuses in log-time order, and what could not be read."""

    envelopes: list[tuple[int, EnvelopeTable]] = field(default_factory=list)
    telemetry: list[tuple[int, flight.Telemetry]] = field(default_factory=list)
    statuses: list[tuple[int, flight.MarginStatus]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def table(self) -> EnvelopeTable | None:
        """The last envelope recorded (None without one)."""
        return self.envelopes[-1][1] if self.envelopes else None

    def margins(self) -> list[tuple[float, float]]:
        """(flight time s, margin) of every status that carries a margin, in log-time order."""
        return [(s.time_s, s.margin) for _, s in self.statuses if math.isfinite(s.margin)]


def read_flight(bag: str | os.PathLike[str] | BagReader) -> FlightRecord | None:
    """The flight part of ``bag``; None when it records no flight margin."""
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    if topics.FLIGHT_STATUS not in reader.topics and \
            topics.FLIGHT_ENVELOPE not in reader.topics:
        return None
    record = FlightRecord()
    wanted = [t for t in FLIGHT_TOPICS if t in reader.topics]
    trusted = TrustedReader.open(reader)
    for item in trusted.messages(wanted, decode=True):
        try:
            if item.topic == topics.FLIGHT_ENVELOPE:
                record.envelopes.append((item.log_time_ns,
                                         flight.envelope_from_message(item.message)))
            elif item.topic == topics.FLIGHT_CONDITION:
                record.telemetry.append((item.log_time_ns,
                                         flight.condition_from_message(item.message)))
            else:
                record.statuses.append((item.log_time_ns,
                                        flight.margin_status_from_message(item.message)))
        except (InputError, AttributeError, TypeError) as err:
            record.notes.append(f"{item.topic} at {item.log_time_ns} ns: {err}")
    if not (record.envelopes or record.telemetry or record.statuses or record.notes):
        return None  # the recorder lists every contract topic; a run without a flight has none
    record.notes.extend(n for n in trusted.notes() if "holds no graph key" not in n)
    return record


@dataclass(frozen=True)
class FlightCheck:
    """The recorded live margins against their recomputation. ``agree``: every status answered
    and recomputed alike, every telemetry message answered."""

    telemetry: int
    statuses: int
    answered: int
    margins: int
    stale: int
    bad_telemetry: int
    alarm: bool | None
    minimum_margin: float | None
    minimum_time_s: float | None
    max_relative_difference: float
    unanswered: int
    disagreements: tuple[str, ...]
    rtol: float

    @property
    def agree(self) -> bool:
        return self.answered > 0 and not self.disagreements and self.unanswered == 0

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["disagreements"] = list(self.disagreements)
        out["agree"] = self.agree
        return out


def _relative(a: float, b: float) -> float:
    if not (math.isfinite(a) or math.isfinite(b)):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def check_flight(record: FlightRecord, rtol: float = DEFAULT_RTOL,
                 alarm: bool | None = None) -> FlightCheck:
    """Recompute every answered status of ``record`` (see the module docstring)."""
    by_key: dict[tuple[int, float], int] = {}
    for _, t in record.telemetry:
        key = (t.stamp_ns, t.time_s)
        by_key[key] = by_key.get(key, 0) + 1
    answered: dict[tuple[int, float], int] = {}
    problems: list[str] = []
    worst = 0.0
    margins = stale = bad = 0
    for log_time, status in record.statuses:
        if status.state == topics.FLIGHT_STATE_STALE:
            stale += 1
            continue
        key = (status.telemetry_stamp_ns, status.time_s)
        if status.state == topics.FLIGHT_STATE_BAD:
            bad += 1
            # a bad message may carry NaN in its flight time: matched by stamp alone
            key = next((k for k in by_key if k[0] == status.telemetry_stamp_ns), key)
        if key not in by_key:
            problems.append(f"status at t = {status.time_s:g} s answers telemetry the bag does "
                            f"not hold (stamp {status.telemetry_stamp_ns} ns)")
            continue
        answered[key] = answered.get(key, 0) + 1
        telemetry = next(t for _, t in record.telemetry if (t.stamp_ns, t.time_s) == key)
        tables = [table for when, table in record.envelopes if when <= log_time]
        if status.state == topics.FLIGHT_STATE_NO_ENVELOPE:
            continue  # the node had no envelope yet: nothing to recompute
        if not tables:
            problems.append(f"t = {status.time_s:g} s: a {status.state} status before any "
                            "recorded envelope")
            continue
        try:
            live = live_margin(tables[-1], telemetry.time_s, telemetry.mach,
                               telemetry.dynamic_pressure_pa)
        except InputError as err:
            if status.state != topics.FLIGHT_STATE_BAD:
                problems.append(f"t = {status.time_s:g} s: recorded {status.state}, "
                                f"recomputed bad telemetry ({err})")
            continue
        if status.state != live.state:
            problems.append(f"t = {status.time_s:g} s: recorded {status.state}, recomputed "
                            f"{live.state}")
            continue
        for name, recorded, mine in (
                ("margin", status.margin, live.margin),
                ("margin_criterion", status.margin_criterion, live.margin_criterion),
                ("lambda_div_N", status.lambda_div_N, live.lambda_div_N),
                ("lambda_N", status.lambda_N, live.lambda_N)):
            difference = _relative(recorded, math.nan if mine is None else mine)
            worst = max(worst, difference)
            if difference > rtol:
                problems.append(f"t = {status.time_s:g} s: {name} recorded {recorded!r}, "
                                f"recomputed {mine!r}")
        if math.isfinite(status.margin):
            margins += 1
    missing = sum(max(0, n - answered.get(k, 0)) for k, n in by_key.items())
    live_margins = record.margins()
    low = min(live_margins, key=lambda p: p[1]) if live_margins else None
    listed = problems[:MAX_LISTED]
    if len(problems) > MAX_LISTED:
        listed.append(f"… and {len(problems) - MAX_LISTED} more")
    if missing:
        listed.append(f"{missing} telemetry message(s) have no status")
    return FlightCheck(
        telemetry=len(record.telemetry), statuses=len(record.statuses),
        answered=sum(answered.values()), margins=margins, stale=stale, bad_telemetry=bad,
        alarm=alarm, minimum_margin=None if low is None else low[1],
        minimum_time_s=None if low is None else low[0], max_relative_difference=worst,
        unanswered=missing, disagreements=tuple(listed), rtol=rtol)


def recorded_alarm(bag: str | os.PathLike[str] | BagReader) -> bool | None:
    """The last recorded value of the alarm (None when the bag has none)."""
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    if topics.FLIGHT_ALARM not in reader.topics:
        return None
    value = None
    for item in TrustedReader.open(reader).messages([topics.FLIGHT_ALARM], decode=True):
        value = bool(item.message.data)
    return value


#: Rows of the report's table of the live margin against flight time, at most.
TABLE_ROWS = 20
FIGURE = "fig_flight_envelope.png"


def flight_section(record: FlightRecord, out_dir: str | os.PathLike[str]) -> tuple[list[str],
                                                                                  str | None]:
    """The report's flight-margin section (markdown lines) and its figure's file name (None
    when not drawn): the envelope figure (plots.envelope) from the recorded table and
    telemetry, and the live margin against flight time (about TABLE_ROWS rows evenly spaced in
    the recorded answers, the minimum among them)."""
    import numpy as np

    lines = ["## Flight margin (live)", ""]
    table = record.table
    if table is None:
        return [*lines, "No envelope recorded.", ""], None
    answered = [s for _, s in record.statuses if s.state != topics.FLIGHT_STATE_STALE
                and math.isfinite(s.time_s)]
    live = record.margins()
    minimum = min(live, key=lambda p: p[1]) if live else None
    threshold = next((s.threshold for s in answered if math.isfinite(s.threshold)), math.nan)
    name: str | None = FIGURE
    try:
        from launchdiv_ros.plots.envelope import plot_envelope_arrays

        area = table.reference_area_m2
        times = np.array([t.time_s for _, t in record.telemetry])
        keep = np.isfinite(times)
        with np.errstate(invalid="ignore", divide="ignore"):
            lam = table.lambda_N
            plot_envelope_arrays(
                table.time_s, table.lambda_boundary_N, table.lambda_criterion_N,
                table.lambda_boundary_N / lam - 1.0, table.lambda_criterion_N / lam - 1.0,
                table.transonic, times[keep],
                np.array([t.dynamic_pressure_pa for _, t in record.telemetry])[keep] * area,
                np.array([t.mach for _, t in record.telemetry])[keep], threshold, minimum,
                "flight envelope and the telemetry's λ (grey: no aerodynamic method covers "
                "the Mach number)", Path(out_dir) / FIGURE, row_label="λ = q·A_ref, telemetry")
    except Exception as err:  # the table stands without its figure: say why
        name = None
        lines += [f"Figure not drawn: {type(err).__name__}: {err}", ""]
    if name is not None:
        lines += [f"![flight envelope]({name})", ""]
    lines += [f"{len(record.telemetry)} telemetry messages, {len(answered)} answered, "
              f"{len(live)} margins; alarm threshold {threshold:g}"
              + ("" if minimum is None else
                 f"; minimum live margin {minimum[1]:.4g} at t = {minimum[0]:.4g} s") + ".", "",
              "| t (s) | Mach | q (Pa) | λ (N) | λ_div (N) | margin | state |",
              "|---|---|---|---|---|---|---|"]
    step = max(1, len(answered) // TABLE_ROWS)
    chosen = answered[::step]
    low = next((s for s in answered if minimum is not None and s.time_s == minimum[0]), None)
    if low is not None and low not in chosen:
        chosen = sorted([*chosen, low], key=lambda s: s.time_s)

    def g(value: float, spec: str = ".5g") -> str:
        return format(value, spec) if math.isfinite(value) else "—"

    for s in chosen:
        lines.append(f"| {g(s.time_s, '.4g')} | {g(s.mach, '.4g')} | "
                     f"{g(s.dynamic_pressure_pa, '.4g')} | {g(s.lambda_N)} | "
                     f"{g(s.lambda_div_N)} | {g(s.margin, '.4g')} | {s.state} |")
    return [*lines, ""], name
