"""The flight-margin messages: the envelope table (std_msgs/Float64MultiArray), the telemetry
(sensor_msgs/JointState) and the live margin (diagnostic_msgs/DiagnosticArray).

Encoders build rclpy messages (imported lazily); decoders are duck-typed (rclpy or
mcap-ros2-support objects alike). Units SI; margins as fractions λ_div/λ − 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from launchdiv_ros.core.flight_margin import TABLE_FIELDS, EnvelopeTable, LiveMargin
from launchdiv_ros.interfaces import topics
from launchdiv_ros.interfaces._common import (
    MalformedMessageError,
    as_float_array,
    count,
    doubles,
    key_values,
    layout,
    level_of,
    number,
    read_multiarray,
    values_dict,
)


def envelope_to_message(table: EnvelopeTable) -> Any:
    """EnvelopeTable -> Float64MultiArray, dims point × TABLE_FIELDS (λ_div none: -1)."""
    from std_msgs.msg import Float64MultiArray

    data = table.to_array()
    msg = Float64MultiArray()
    msg.layout = layout(list(zip(topics.FLIGHT_ENVELOPE_DIMS, data.shape, strict=True)))
    msg.data = doubles(data.reshape(-1))
    return msg


def envelope_from_message(msg: Any) -> EnvelopeTable:
    """Float64MultiArray on FLIGHT_ENVELOPE -> EnvelopeTable (MalformedMessageError on a rule
    broken, naming the row and column)."""
    data, sizes = read_multiarray(msg, topics.FLIGHT_ENVELOPE, topics.FLIGHT_ENVELOPE_DIMS)
    if sizes[1] != len(TABLE_FIELDS):
        raise MalformedMessageError(f"{topics.FLIGHT_ENVELOPE} dim[1].size = {sizes[1]}: must "
                                    f"be {len(TABLE_FIELDS)}")
    try:
        return EnvelopeTable.from_array(data, topics.FLIGHT_ENVELOPE)
    except MalformedMessageError:
        raise
    except ValueError as err:  # InputError is a ValueError: the table's rule, said as malformed
        raise MalformedMessageError(str(err)) from None


@dataclass(frozen=True)
class Telemetry:
    """One flight-condition message: stamp (ns since the clock's epoch), flight time since
    ignition (s), Mach number, dynamic pressure (Pa). Values are as received (not checked:
    core.flight_margin.check_condition judges them)."""

    stamp_ns: int
    time_s: float
    mach: float
    dynamic_pressure_pa: float


def condition_to_message(time_s: float, mach: float, dynamic_pressure_pa: float,
                         stamp_ns: int, frame_id: str = "") -> Any:
    """A flight condition -> JointState: name FLIGHT_CONDITION_NAMES, position their values,
    header.stamp ``stamp_ns``."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    msg.header.frame_id = frame_id
    msg.name = list(topics.FLIGHT_CONDITION_NAMES)
    msg.position = [float(time_s), float(mach), float(dynamic_pressure_pa)]
    return msg


def condition_from_message(msg: Any) -> Telemetry:
    """JointState on FLIGHT_CONDITION -> Telemetry, the quantities found by name (any order;
    other names ignored). MalformedMessageError when a name is missing or repeated, or
    position's length differs from name's."""
    where = topics.FLIGHT_CONDITION
    names = [str(n) for n in msg.name]
    position = as_float_array(msg.position, f"{where} position")
    if position.size != len(names):
        raise MalformedMessageError(f"{where} position has {position.size} values for "
                                    f"{len(names)} names")
    values: dict[str, float] = {}
    for wanted in topics.FLIGHT_CONDITION_NAMES:
        found = [i for i, n in enumerate(names) if n == wanted]
        if len(found) != 1:
            raise MalformedMessageError(f"{where} name: {wanted!r} appears {len(found)} times; "
                                        "must appear once")
        values[wanted] = float(position[found[0]])
    stamp = msg.header.stamp
    return Telemetry(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec),
                     values["flight_time_s"], values["mach"], values["dynamic_pressure_pa"])


@dataclass(frozen=True)
class MarginStatus:
    """One live-margin status as published (see docs/interfaces.md): ``level`` (OK, WARN,
    ERROR, STALE), ``state`` (core.flight_margin.STATE_* or the node's stale / bad_telemetry /
    no_envelope), ``message``, and every numeric key (NaN where empty)."""

    level: int
    state: str
    message: str
    time_s: float
    mach: float
    mach_planned: float
    dynamic_pressure_pa: float
    propellant_fraction: float
    lambda_N: float  # noqa: N815
    lambda_div_N: float  # noqa: N815
    lambda_div_criterion_N: float  # noqa: N815
    margin: float
    margin_criterion: float
    threshold: float
    telemetry_stamp_ns: int
    received: int
    bad_telemetry: int
    stale_periods: int


def margin_status_to_message(level: int, state: str, message: str, *, live: LiveMargin | None,
                             telemetry: Telemetry | None, threshold: float, received: int,
                             bad: int, stale: int, vehicle: str, stamp: Any) -> Any:
    """DiagnosticArray of one DiagnosticStatus (FLIGHT_STATUS_NAME); ``stamp`` its header's
    (the telemetry's, or the node's clock for a stale report)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    def get(name: str) -> Any:
        return None if live is None else getattr(live, name)

    pairs = {
        "state": state,
        "time_s": None if telemetry is None else telemetry.time_s,
        "mach": None if telemetry is None else telemetry.mach,
        "mach_planned": get("mach_planned"),
        "dynamic_pressure_pa": None if telemetry is None else telemetry.dynamic_pressure_pa,
        "propellant_fraction": get("propellant_fraction"),
        "lambda_N": get("lambda_N"),
        "lambda_div_N": get("lambda_div_N"),
        "lambda_div_criterion_N": get("lambda_div_criterion_N"),
        "margin": get("margin"),
        "margin_criterion": get("margin_criterion"),
        "threshold": float(threshold),
        "telemetry_stamp_ns": None if telemetry is None else telemetry.stamp_ns,
        "received": received,
        "bad_telemetry": bad,
        "stale_periods": stale,
    }
    status = DiagnosticStatus(level=bytes([level]), name=topics.FLIGHT_STATUS_NAME,
                              message=message, hardware_id=vehicle,
                              values=key_values(pairs.items()))
    out = DiagnosticArray()
    out.header.stamp = stamp
    out.status = [status]
    return out


def margin_status_from_message(msg: Any) -> MarginStatus:
    """DiagnosticArray on FLIGHT_STATUS -> MarginStatus (MalformedMessageError on a key)."""
    where = topics.FLIGHT_STATUS
    statuses = [s for s in msg.status if str(s.name) == topics.FLIGHT_STATUS_NAME]
    if len(statuses) != 1:
        raise MalformedMessageError(f"{where}: {len(statuses)} statuses named "
                                    f"{topics.FLIGHT_STATUS_NAME!r}; must be one")
    status = statuses[0]
    values = values_dict(status)
    numbers = {key: number(values, key, where, allow_empty=True) for key in (
        "time_s", "mach", "mach_planned", "dynamic_pressure_pa", "propellant_fraction",
        "lambda_N", "lambda_div_N", "lambda_div_criterion_N", "margin", "margin_criterion",
        "threshold")}
    if "state" not in values:
        raise MalformedMessageError(f"{where}.state: missing")
    return MarginStatus(
        level=level_of(status.level), state=values["state"], message=str(status.message),
        **numbers, telemetry_stamp_ns=count(values, "telemetry_stamp_ns", where, -1),
        received=count(values, "received", where), bad_telemetry=count(values, "bad_telemetry",
                                                                        where),
        stale_periods=count(values, "stale_periods", where))


def finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def same(a: float | None, b: float | None, rtol: float) -> bool:
    """Both None/NaN, or both numbers within ``rtol`` relative (exact at 0)."""
    a = None if a is None or not np.isfinite(a) else float(a)
    b = None if b is None or not np.isfinite(b) else float(b)
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= rtol * max(abs(a), abs(b))
