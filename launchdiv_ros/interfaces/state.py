"""The response stream (sensor_msgs/JointState, one message a time step): the sample as a
Python message, built and read. The fast path for the 10 kHz stream, on the serialized bytes, is
:mod:`launchdiv_ros.interfaces.cdr`. Units: s, m, m/s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from launchdiv_ros.interfaces import topics
from launchdiv_ros.interfaces._common import (
    FloatArray,
    MalformedMessageError,
    _add_reduce,
    as_float_array,
    doubles,
    stamp_seconds,
)


@dataclass(frozen=True, eq=False)
class StateSample:
    """One STATE sample: run_id, t (s; the stamp as read, or once its run is known the time since
    the gust), y (m), ẏ (m/s), α (rad) per station, and the stamp (ns) as published."""

    run_id: str
    t: float
    deflection: FloatArray
    velocity: FloatArray
    local_incidence: FloatArray
    stamp_ns: int = 0


def state_to_message(
    run_id: str,
    t: float,
    deflection: Any,
    velocity: Any,
    local_incidence: Any,
    names: list[str],
    reuse: Any = None,
    start_ns: int = 0,
) -> Any:
    """One response sample -> JointState (stamp = ``start_ns`` + t since the gust, frame_id =
    run_id).

    ``reuse``: a JointState to fill in place (publish serializes at once, so a publisher can
    reuse one object per run; the 10 kHz stream saves the message construction).
    """
    if reuse is None:
        from sensor_msgs.msg import JointState

        msg = JointState()
        msg.header.frame_id = run_id
        msg.name = names
    else:
        msg = reuse
    total = int(start_ns) + round(float(t) * 1e9)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(total, 1_000_000_000)
    msg.position = doubles(deflection)
    msg.velocity = doubles(velocity)
    msg.effort = doubles(local_incidence)
    return msg


def state_time(msg: Any) -> float:
    """The stamp of a STATE message, s (its run's start stamp + the time since the gust; see
    RunInfo.time_of for the latter)."""
    return stamp_seconds(msg.header.stamp)


def state_incidence(msg: Any) -> FloatArray:
    """Local incidence α_j (rad) of a STATE message, checked: finite, one per station."""
    alpha = as_float_array(msg.effort, f"{topics.STATE} effort")
    stations = len(msg.name)
    if alpha.size == 0 or (stations and alpha.size != stations):
        raise MalformedMessageError(
            f"{topics.STATE} effort has {alpha.size} values: must be one per station ({stations})"
        )
    # One reduction instead of isfinite + all: a sum is finite only if every term is (for
    # incidences, whose sum cannot overflow).
    if not math.isfinite(_add_reduce(alpha)):
        raise MalformedMessageError(f"{topics.STATE} effort: every value must be finite")
    return alpha


def state_from_message(msg: Any) -> StateSample:
    """JointState on STATE -> StateSample (position, velocity and effort one per station)."""
    alpha = state_incidence(msg)
    y = as_float_array(msg.position, f"{topics.STATE} position")
    ydot = as_float_array(msg.velocity, f"{topics.STATE} velocity")
    if y.size != alpha.size or ydot.size != alpha.size:
        raise MalformedMessageError(
            f"{topics.STATE} position/velocity/effort sizes = {y.size}/{ydot.size}/{alpha.size}: "
            "must be equal"
        )
    return StateSample(
        run_id=str(msg.header.frame_id),
        t=state_time(msg),
        deflection=y,
        velocity=ydot,
        local_incidence=alpha,
        stamp_ns=int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec),
    )
