"""flight_margin_node: the live divergence margin at the telemetered flight condition.

Subscribes to /launchdiv/flight/envelope (the envelope table, latched) and
/launchdiv/flight/condition (telemetry: flight time, Mach number, dynamic pressure). For every
telemetry message it publishes one status on /launchdiv/flight/status (DiagnosticArray): the
margin λ_div/λ − 1 by core.flight_margin.live_margin (level OK, or ERROR below
``alarm_threshold``), or why there is none (WARN: transonic band, outside the envelope, q = 0;
ERROR: bad telemetry, logged and counted; STALE: no envelope yet). The margin alone goes on
/launchdiv/flight/margin (std_msgs/Float64), and /launchdiv/flight/alarm (std_msgs/Bool,
latched) turns True the first time the margin falls below the threshold and stays True (an alarm
a range-safety officer must see is not cleared by the next sample).

Staleness: when no valid telemetry arrived for ``telemetry_timeout`` seconds of wall time (from
the node's start, or the last one), one STALE status says so (never a margin); the next valid
message recovers. The node computes nothing itself: the rule is core.flight_margin's, the
conversions interfaces.flight's.

Parameters: ``alarm_threshold`` (double, −1 … 1e6, a fraction; default 0.5),
``telemetry_timeout`` (double, 0.01 … 3600 s; default 1), ``flush_readers``.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.envelope import DEFAULT_THRESHOLD
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.flight_margin import STATE_MARGIN, EnvelopeTable, LiveMargin, live_margin
from launchdiv_ros.interfaces import flight, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    DOUBLE,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    descriptor,
    graph_key_of,
    run_node,
    steady_timer,
)

NODE_NAME = "flight_margin_node"
DEFAULT_TIMEOUT_S = 1.0
STALE_CHECK_PERIOD_S = 0.05


class FlightMarginNode(Node):
    """The live margin from the envelope and the telemetry (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        self.declare_parameter(
            "alarm_threshold", DEFAULT_THRESHOLD,
            descriptor("the alarm turns on when the live margin λ_div/λ − 1 (a fraction) falls "
                       "below this", kind=DOUBLE,
                       float_range=(limits.MARGIN_THRESHOLD.low, limits.MARGIN_THRESHOLD.high)))
        self.declare_parameter(
            "telemetry_timeout", DEFAULT_TIMEOUT_S,
            descriptor("wall time without valid telemetry before the margin is STALE, s",
                       kind=DOUBLE, float_range=(limits.STALE_TIMEOUT_S.low,
                                                 limits.STALE_TIMEOUT_S.high)))
        self.table: EnvelopeTable | None = None
        self.received = 0  # telemetry messages taken, bad ones included
        self.bad = 0  # telemetry that broke a rule (logged, counted, reported)
        self.stale_periods = 0
        self.stale = False
        self.alarm = False
        self.last: LiveMargin | None = None
        self._last_valid = time.monotonic()  # the timeout counts from the start too
        self._last_state = ""
        self.status_publisher = contract_publisher(self, DiagnosticArray, topics.FLIGHT_STATUS)
        self.margin_publisher = contract_publisher(self, Float64, topics.FLIGHT_MARGIN)
        self.alarm_publisher = contract_publisher(self, Bool, topics.FLIGHT_ALARM)
        self.auth.subscribe(Float64MultiArray, topics.FLIGHT_ENVELOPE, self._on_envelope,
                            topics.qos_profile(topics.FLIGHT_ENVELOPE))
        self.auth.subscribe(JointState, topics.FLIGHT_CONDITION, self._on_condition,
                            topics.qos_profile(topics.FLIGHT_CONDITION))
        self._publish_alarm(False)
        steady_timer(self, STALE_CHECK_PERIOD_S, self._check_stale)

    @property
    def threshold(self) -> float:
        return float(self.get_parameter("alarm_threshold").value)

    @property
    def timeout(self) -> float:
        return float(self.get_parameter("telemetry_timeout").value)

    def _on_envelope(self, msg: Float64MultiArray) -> None:
        try:
            self.table = flight.envelope_from_message(msg)
        except InputError as err:
            self.get_logger().warning(f"skipped a malformed envelope: {err}")
            return
        t = self.table.time_s
        self.get_logger().info(f"envelope: {self.table.size} points over t = {t[0]:g} … "
                               f"{t[-1]:g} s, {int(self.table.transonic.sum())} not computed")

    def _on_condition(self, msg: JointState) -> None:
        self.received += 1
        telemetry = None
        try:
            telemetry = flight.condition_from_message(msg)
            if self.table is None:
                self._report(topics.LEVEL_STALE, topics.FLIGHT_STATE_NO_ENVELOPE,
                             "no envelope received yet: no λ_div to compare with", None,
                             telemetry)
                return
            live = live_margin(self.table, telemetry.time_s, telemetry.mach,
                               telemetry.dynamic_pressure_pa)
        except InputError as err:
            self.bad += 1
            if self.bad == 1 or self.bad % 100 == 0:
                self.get_logger().warning(f"bad telemetry ({self.bad} so far) on "
                                          f"{topics.FLIGHT_CONDITION}: {err}")
            self._report(topics.LEVEL_ERROR, topics.FLIGHT_STATE_BAD, f"bad telemetry: {err}",
                         None, telemetry)
            return
        self._last_valid = time.monotonic()
        if self.stale:
            self.stale = False
            self.get_logger().info(f"telemetry resumed at t = {telemetry.time_s:g} s")
        self.last = live
        threshold = self.threshold
        below = live.below(threshold)
        if live.state == STATE_MARGIN:
            level = topics.LEVEL_ERROR if below else topics.LEVEL_OK
            text = (f"margin {live.margin:.4g} below the threshold {threshold:g}" if below
                    else f"margin {live.margin:.4g}")
        else:
            level, text = topics.LEVEL_WARN, live.reason
        self._report(level, live.state, text, live, telemetry)
        if live.margin is not None:
            self.auth.publish(self.margin_publisher, Float64(data=float(live.margin)))
        if below and not self.alarm:
            self.get_logger().error(
                f"ALARM at t = {live.time_s:g} s, M = {live.mach:g}: margin {live.margin:.4g} "
                f"below {threshold:g} (λ = {live.lambda_N:.6g} N, λ_div = "
                f"{live.lambda_div_N:.6g} N)")
            self._publish_alarm(True)

    def _report(self, level: int, state: str, text: str, live: LiveMargin | None,
                telemetry: flight.Telemetry | None) -> None:
        if state != self._last_state:
            self._last_state = state
            when = "" if telemetry is None or not math.isfinite(telemetry.time_s) else \
                f" at t = {telemetry.time_s:g} s"
            self.get_logger().info(f"flight margin: {state}{when}: {text}")
        if telemetry is not None and telemetry.stamp_ns > 0:
            from builtin_interfaces.msg import Time

            sec, nanosec = divmod(telemetry.stamp_ns, 1_000_000_000)
            stamp = Time(sec=sec, nanosec=nanosec)
        else:
            stamp = self.get_clock().now().to_msg()
        self.auth.publish(self.status_publisher, flight.margin_status_to_message(
            level, state, text, live=live, telemetry=telemetry, threshold=self.threshold,
            received=self.received, bad=self.bad, stale=self.stale_periods, vehicle="",
            stamp=stamp))

    def _check_stale(self) -> None:
        if self.stale:
            return
        self.auth.take_queued_records()
        silent = time.monotonic() - self._last_valid
        if silent <= self.timeout:
            return
        self.stale = True
        self.stale_periods += 1
        self.get_logger().error(f"STALE: no valid telemetry for {silent:.3g} s "
                                f"({self.received} received, {self.bad} bad)")
        self._report(topics.LEVEL_STALE, topics.FLIGHT_STATE_STALE,
                     f"no valid telemetry for {silent:.3g} s: no margin", None, None)

    def _publish_alarm(self, value: bool) -> None:
        self.alarm = value
        self.auth.publish(self.alarm_publisher, Bool(data=value))

    def close(self) -> None:
        close_publishers(self, [self.status_publisher, self.margin_publisher,
                                self.alarm_publisher, self.auth.publisher])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(FlightMarginNode, args)


if __name__ == "__main__":
    sys.exit(main())
