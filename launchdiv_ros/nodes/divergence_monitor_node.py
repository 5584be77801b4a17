"""divergence_monitor_node: the paper's slope criterion online, sample by sample.

Subscribes to /launchdiv/response/run_info and /launchdiv/response/state. For each run it feeds
core.divergence.OnlineSlopeCriterion with (t, α row) as the samples arrive; once t_compare is
reached it publishes the run's verdict on /launchdiv/divergence/status (a DiagnosticArray: every
finished run of the sweep, then the sweep's status with λ_div by core.divergence
.interpolate_lambda_div once the runs bracket it, and the margin). /launchdiv/divergence/unstable
(std_msgs/Bool, latched) is True once a run of the current sweep is unstable.

Staleness: a run is STALE (level STALE, no verdict) when nothing came from the response node for
``stale_timeout`` seconds of wall time before t_compare: no sample and no heartbeat record (the
response node sends one every 0.25 s while a sweep runs). While heartbeats go on, the response is
alive but held back (a slow reader, a loaded machine): the run is not stale until HELD_LIMIT_S
without a sample. Before judging silence the monitor takes what is already queued, so a monitor
that was paused or starved catches up first (and says so) instead of calling the response stopped.
The STALE message says which of the two happened.

Trust: every input is accepted only when announced by a record signed with the graph key
(interfaces.auth); the rest is refused, counted and logged. A sample is also refused when it is a
repeat, out of order, beyond the run's last step, or off the step grid; held samples of runs not
yet announced are bounded in bytes (PENDING_BYTES).

Time: a sample's stamp minus its run's start stamp (run info) is its time since the gust, rounded
to the step grid, t = i·Δt (Δt from the run info), exactly the times the stepper and the offline
history use, so the interpolation at t_compare is the same.
A sample index that jumps counts the skipped samples as lost.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from launchdiv_ros.core import limits
from launchdiv_ros.core.divergence import (
    OnlineSlopeCriterion,
    SweepRun,
    interpolate_lambda_div,
    margin_percent,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.response import step_count
from launchdiv_ros.interfaces import draining, messages, topics
from launchdiv_ros.interfaces.draining import drain_subscription, take_queued
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    DOUBLE,
    STRING,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    descriptor,
    graph_key_of,
    run_node,
    steady_timer,
)

NODE_NAME = "divergence_monitor_node"
RESPONSE_NODE = "structural_response_node"  # whose heartbeats say the stream is alive
# Samples of a run whose run info has not arrived yet are held (the two topics have no joint
# order); beyond this many bytes the oldest are dropped and counted.
PENDING_BYTES = 64 << 20
DRAIN_LIMIT = 1000
# Batching of the state stream: after a drain that found at least STATE_DENSE more samples
# queued (a dense stream, ~10 kHz), wait as the recorder does so the next wake-up takes ~50 at
# once (each wake-up costs the executor's round trip, 0.1–0.5 ms of CPU here); a sparser stream
# (1 kHz) is taken sample by sample, so its verdicts wait for no batch.
STATE_BATCH_WAIT_S = draining.BATCH_WAIT_S
STATE_DENSE = 2
# With heartbeats but no sample for this long, a run is stale anyway (a wedged response), s.
HELD_LIMIT_S = 30.0
STALE_CHECK_PERIOD_S = 0.05
# A gap this long between two stale checks means this node did not run, s; what was sent
# meanwhile gets this long to arrive before anything is called stale, s (a few heartbeat periods
# of the middleware's reliable protocol).
PAUSE_NOTICE_S = 1.0
PAUSE_GRACE_S = 10.0
# A stamp is on the step grid when within this fraction of Δt of i·Δt (stamps carry ns).
GRID_TOLERANCE = 1e-3


@dataclass
class RunTracker:
    """What the monitor knows of one run."""

    info: messages.RunInfo
    criterion: OnlineSlopeCriterion
    steps: int
    last_wall: float
    samples: int = 0
    lost: int = 0
    next_index: int = 0
    verdict: messages.RunVerdict | None = None

    @property
    def finished(self) -> bool:
        return self.next_index > self.steps


@dataclass
class SweepTracker:
    """The runs of one sweep, by run_id."""

    sweep_id: str
    run_count: int
    reference_lambda: float
    alpha_deg: float
    last_wall: float
    runs: dict[str, RunTracker] = field(default_factory=dict)
    stale: bool = False


class DivergenceMonitorNode(Node):
    """Online Δφ per run, verdicts, λ_div and the latched instability flag."""

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        self.declare_parameter(
            "stale_timeout",
            2.0,
            descriptor("wall time without samples after which a run is STALE, s", kind=DOUBLE,
                       float_range=limits.STALE_TIMEOUT_S.as_tuple),
        )
        # `launchdiv run` gives its sweeps' tag: runs of another graph in the same domain are
        # not this monitor's (they would enter its λ_div); empty: every sweep is followed.
        self.sweep_tag = str(self.declare_parameter(
            "sweep_tag", "",
            descriptor("follow only sweeps whose id contains this (empty: every sweep)",
                       kind=STRING, read_only=True)).value)
        self.foreign = 0  # run infos and samples of other sweeps, ignored
        self.sweep: SweepTracker | None = None
        self.runs: dict[str, RunTracker] = {}
        self._pending: dict[str, deque[tuple[messages.RawState, int]]] = {}
        self._pending_bytes = 0
        self.dropped_pending = 0
        self.malformed = 0
        self.received = 0
        self.refused_samples = 0  # repeats, out of order, beyond the run's end
        self._last_check = time.monotonic()
        self._grace_until = 0.0  # after a pause of this node, no run is called stale before it
        self.unstable = False
        self.last_status: messages.SweepVerdict | None = None
        # The current sweep's run statuses already built (a sweep is published at every verdict).
        self._status_cache: dict[str, tuple[messages.RunVerdict, Any]] = {}
        self.status_publisher = contract_publisher(self, DiagnosticArray, topics.STATUS)
        self.unstable_publisher = contract_publisher(self, Bool, topics.UNSTABLE)
        # run_info first: an executor serves ready subscriptions in creation order.
        self.auth.subscribe(DiagnosticStatus, topics.RUN_INFO, self._on_run_info,
                            topics.qos_profile(topics.RUN_INFO))
        # raw: the monitor parses only stamp, frame_id and effort (messages.StateParser).
        self._parse_state = messages.StateParser().parse  # the run's layout, remembered
        self._state_subscription = self.create_subscription(
            JointState, topics.relative(topics.STATE), self._on_state,
            topics.qos_profile(topics.STATE), raw=True)
        self.auth.register(topics.STATE, self._take_state)
        self._publish_unstable(False)
        steady_timer(self, STALE_CHECK_PERIOD_S, self._check_stale)

    @property
    def timeout(self) -> float:
        return float(self.get_parameter("stale_timeout").value)

    def _skip(self, topic: str, err: Exception) -> None:
        self.malformed += 1
        self.get_logger().warning(f"skipped a malformed message on {topic}: {err}")

    # --- run info ------------------------------------------------------------

    def _on_run_info(self, msg: DiagnosticStatus) -> None:
        try:
            info = messages.run_info_from_message(msg)
            steps = step_count(info.time_step_s, info.end_time_s)
            criterion = OnlineSlopeCriterion(info.alpha0_rad, info.compare_time_s)
        except InputError as err:
            self._skip(topics.RUN_INFO, err)
            return
        if self.sweep_tag and self.sweep_tag not in info.sweep_id:
            self.foreign += 1
            return
        if info.run_id in self.runs:
            return  # a transient-local repeat
        now = time.monotonic()
        if self.sweep is None or self.sweep.sweep_id != info.sweep_id:
            self.sweep = SweepTracker(
                sweep_id=info.sweep_id,
                run_count=info.run_count,
                reference_lambda=info.reference_lambda_N,
                alpha_deg=info.alpha_deg,
                last_wall=now,
            )
            self._status_cache.clear()
            self._publish_unstable(False)
        tracker = RunTracker(info=info, criterion=criterion, steps=steps, last_wall=now)
        self.runs[info.run_id] = tracker
        self.sweep.runs[info.run_id] = tracker
        self.sweep.last_wall = now
        self.get_logger().info(
            f"{info.run_id}: λ = {info.lambda_N:g} N, α0 = {info.alpha_deg:g}°, "
            f"t_compare = {info.compare_time_s:g} s"
        )
        held = self._pending.pop(info.run_id, None)
        if held:
            self._pending_bytes -= sum(size for _, size in held)
            for sample, _ in held:
                self._feed(tracker, sample)

    # --- samples ------------------------------------------------------------

    def _on_state(self, data: bytes) -> None:
        # One executor round trip per message caps rclpy near a few thousand messages/s; drain
        # what is already queued in the same callback (the 10 kHz stream needs it).
        offer = self.auth.offer
        offer(topics.STATE, data)
        drain_subscription(self._state_subscription,
                           lambda raw, _info: offer(topics.STATE, raw), DRAIN_LIMIT,
                           wait_s=STATE_BATCH_WAIT_S, dense=STATE_DENSE)

    def _take_state(self, data: bytes) -> None:
        self.received += 1
        try:
            state = self._parse_state(data)
        except InputError as err:
            self._skip(topics.STATE, err)
            return
        tracker = self.runs.get(state.run_id)
        if tracker is None:
            if self.sweep_tag and self.sweep_tag not in state.run_id:
                self.foreign += 1
                return
            self._hold(state.run_id, state, len(data))
            return
        self._feed(tracker, state)

    def _hold(self, run_id: str, msg: messages.RawState, size: int) -> None:
        queue = self._pending.setdefault(run_id, deque())
        queue.append((msg, size))
        self._pending_bytes += size
        while self._pending_bytes > PENDING_BYTES and self._pending:
            oldest = next(iter(self._pending))
            _, dropped = self._pending[oldest].popleft()
            self._pending_bytes -= dropped
            self.dropped_pending += 1
            if self.dropped_pending == 1 or self.dropped_pending % 1000 == 0:
                self.get_logger().warning(
                    f"dropped {self.dropped_pending} held sample(s) of runs never announced "
                    f"(more than {PENDING_BYTES >> 20} MiB held); oldest run {oldest!r}")
            if not self._pending[oldest]:
                del self._pending[oldest]

    def _feed(self, tracker: RunTracker, state: messages.RawState) -> None:
        info = tracker.info
        try:
            alpha = messages.raw_state_incidence(state)
            if info.station_count and alpha.size != info.station_count:
                raise messages.MalformedMessageError(
                    f"{topics.STATE} effort has {alpha.size} values: the run has "
                    f"{info.station_count} stations"
                )
            # the time since the gust: the stamp counts from the run's start stamp
            stamp = info.time_of(state.stamp_ns) if info.start_stamp_ns else state.t
            index = round(stamp / info.time_step_s)
            if abs(stamp - index * info.time_step_s) > GRID_TOLERANCE * info.time_step_s:
                raise messages.MalformedMessageError(
                    f"{topics.STATE} stamp = {stamp!r} s: not on the Δt = "
                    f"{info.time_step_s:g} s grid of {info.run_id}"
                )
        except InputError as err:
            self._skip(topics.STATE, err)
            return
        if index < tracker.next_index or index > tracker.steps:
            self.refused_samples += 1
            why = "repeated or late" if index < tracker.next_index else (
                f"beyond the run's last step {tracker.steps}")
            self._skip(topics.STATE, InputError(f"{info.run_id} sample {index}: {why}"))
            return
        now = time.monotonic()
        tracker.last_wall = now
        if self.sweep is not None and info.run_id in self.sweep.runs:
            self.sweep.last_wall = now
        tracker.lost += index - tracker.next_index
        tracker.next_index = index + 1
        tracker.samples += 1
        if tracker.verdict is not None:
            return
        # t = i·Δt, the product the stepper and the offline history use (no stamp round-off).
        result = tracker.criterion.update(index * info.time_step_s, alpha)
        if result is not None:
            tracker.verdict = messages.RunVerdict.from_criterion(
                info, result, tracker.samples, tracker.lost
            )
            if not result.stable:
                self._publish_unstable(True)
            self.publish_status()
            # Logged after publishing: rclpy's logger looks up its caller's frame, ~0.5 ms.
            self.get_logger().info(
                f"{info.run_id}: λ = {info.lambda_N:g} N {tracker.verdict.state}, "
                f"Δφ = {result.delta_phi:+.6e} rad ({tracker.samples} samples, "
                f"{tracker.lost} lost)"
            )

    # --- staleness ------------------------------------------------------------

    def _check_stale(self) -> None:
        now = time.monotonic()
        gap, self._last_check = now - self._last_check, now
        # What is queued already arrived: take it before judging that anything went silent.
        before = self.received
        self.auth.take_queued_records()
        take_queued(self._state_subscription,
                    lambda raw, _info: self.auth.offer(topics.STATE, raw))
        sweep = self.sweep
        if gap > PAUSE_NOTICE_S:
            # The time this node did not run is not silence of the others, and what they sent
            # meanwhile is still on its way: the middleware was stopped with us, and a reliable
            # writer resends what we missed only at its next heartbeat (every 3 s in Fast DDS).
            self._grace_until = now + PAUSE_GRACE_S
            self.get_logger().warning(
                f"this monitor did not run for {gap:.1f} s (paused or starved): "
                f"{self.received - before} queued sample(s) taken at once; no run is called "
                f"stale for {PAUSE_GRACE_S:g} s while the rest catches up")
        if now < self._grace_until:
            for tracker in self.runs.values():
                tracker.last_wall = max(tracker.last_wall, now)
            if sweep is not None:
                sweep.last_wall = max(sweep.last_wall, now)
            return
        if sweep is None:
            return
        now = time.monotonic()
        timeout = self.timeout
        heartbeat = self.auth.heartbeats.get(RESPONSE_NODE)
        alive = heartbeat is not None and now - heartbeat <= timeout
        changed = False
        for tracker in sweep.runs.values():
            silent = now - tracker.last_wall
            limit = self._run_timeout(tracker)
            if tracker.verdict is not None or silent <= limit:
                continue
            if alive and silent <= max(limit, HELD_LIMIT_S):
                continue  # the response is alive and held back: not a stale run yet
            tracker.verdict = messages.RunVerdict.stale(
                tracker.info, tracker.samples, tracker.lost
            )
            self.get_logger().error(
                f"{tracker.info.run_id}: STALE, no sample for {silent:.3g} s "
                f"({tracker.samples} samples, t_compare not reached): {self._silence(now)}")
            changed = True
        done = sum(t.verdict is not None for t in sweep.runs.values())
        timeout = max([timeout] + [self._run_timeout(t) for t in sweep.runs.values()])
        silent = now - sweep.last_wall
        if not sweep.stale and done < sweep.run_count and silent > timeout and not (
                alive and silent <= max(timeout, HELD_LIMIT_S)):
            sweep.stale = True
            self.get_logger().error(
                f"{sweep.sweep_id}: STALE, {done}/{sweep.run_count} runs in, nothing for "
                f"{silent:.3g} s: {self._silence(now)}"
            )
            changed = True
        if changed:
            self.publish_status()

    def _silence(self, now: float) -> str:
        """What stopped, in words: the response node's heartbeats tell a stopped response from
        one that is alive but sends no samples."""
        heartbeat = self.auth.heartbeats.get(RESPONSE_NODE)
        if not self.auth.enabled:
            return "no heartbeat can be verified without a graph key; the response stopped"
        if heartbeat is None:
            return f"{RESPONSE_NODE} never sent a heartbeat"
        age = now - heartbeat
        if age <= self.timeout:
            return (f"{RESPONSE_NODE} is alive (heartbeat {age:.2g} s ago) but sends no "
                    "samples: it is held back or wedged")
        listed = RESPONSE_NODE in self.get_node_names()
        where = "still listed in the graph" if listed else "gone from the graph"
        return f"{RESPONSE_NODE} went silent {age:.3g} s ago (no sample, no heartbeat; {where})"

    def _run_timeout(self, tracker: RunTracker) -> float:
        """stale_timeout, or longer when the run is paced so slowly that samples are further
        apart (five sample periods of wall time, Δt/R each)."""
        rate = tracker.info.real_time_factor
        if rate > 0.0 and math.isfinite(rate):
            return max(self.timeout, 5.0 * tracker.info.time_step_s / rate)
        return self.timeout

    # --- output ------------------------------------------------------------

    def sweep_verdict(self) -> messages.SweepVerdict | None:
        """The current sweep's verdict (runs in λ order), or None before any run."""
        sweep = self.sweep
        if sweep is None:
            return None
        trackers = sorted(
            (t for t in sweep.runs.values() if t.verdict is not None),
            key=lambda t: t.info.lambda_N,
        )
        judged = [
            SweepRun(t.info.lambda_N, t.criterion.result)
            for t in trackers
            if t.criterion.result is not None
        ]
        lambda_div = interpolate_lambda_div(judged) if judged else None
        reference = sweep.reference_lambda
        margin = (
            margin_percent(lambda_div, reference)
            if lambda_div is not None and math.isfinite(reference) and reference > 0.0
            else math.nan
        )
        any_stale = sweep.stale or any(
            t.verdict is not None and t.verdict.state == topics.STATE_STALE for t in trackers
        )
        complete = len(trackers) >= sweep.run_count
        state = (
            topics.SWEEP_STALE if any_stale
            else topics.SWEEP_COMPLETE if complete
            else topics.SWEEP_RUNNING
        )
        return messages.SweepVerdict(
            sweep_id=sweep.sweep_id,
            lambda_div_N=lambda_div if lambda_div is not None else math.nan,
            margin_percent=margin,
            bracketed=lambda_div is not None,
            reference_lambda_N=reference,
            alpha_deg=sweep.alpha_deg,
            runs_done=len(trackers),
            run_count=sweep.run_count,
            complete=complete,
            state=state,
            runs=tuple(t.verdict for t in trackers if t.verdict is not None),
        )

    def publish_status(self) -> None:
        """Publish the sweep's DiagnosticArray (every finished run, then the sweep)."""
        verdict = self.sweep_verdict()
        if verdict is None:
            return
        self.last_status = verdict
        vehicle = next(iter(self.sweep.runs.values())).info.vehicle if self.sweep.runs else ""
        self.auth.publish(self.status_publisher, messages.status_to_message(
            verdict, vehicle, self.get_clock().now().to_msg(), self._status_cache))
        if verdict.complete and verdict.state == topics.SWEEP_COMPLETE:
            lost = sum(r.lost_samples for r in verdict.runs)
            text = (
                f"λ_div = {verdict.lambda_div_N:.6g} N, margin {verdict.margin_percent:+.2f} %"
                if verdict.bracketed
                else "not bracketed"
            )
            self.get_logger().info(
                f"{verdict.sweep_id} complete: {text}; {sum(r.samples for r in verdict.runs)} "
                f"samples, {lost} lost"
            )

    def _publish_unstable(self, value: bool) -> None:
        self.unstable = value
        self.auth.publish(self.unstable_publisher, Bool(data=value))

    def close(self) -> None:
        close_publishers(self, [self.status_publisher, self.unstable_publisher,
                                self.auth.publisher])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(DivergenceMonitorNode, args)


if __name__ == "__main__":
    sys.exit(main())
