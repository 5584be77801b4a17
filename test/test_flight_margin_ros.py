"""The live flight margin on the ROS graph.

- flight_margin_node (in this process, its own domain): the margin of each telemetry message
  equals the offline envelope at the same condition; a telemetry gap gives STALE (no margin),
  then recovers; the alarm turns on below the threshold and stays on, latched; bad telemetry
  (NaN, negative q, a missing name) is answered, logged and counted, and the node runs on.
- ``launchdiv run --trajectory`` end to end (its own domain): the bag records the envelope, the
  telemetry and every live margin; ``launchdiv analyze`` recomputes them (exit 0; a doctored
  margin disagrees); ``launchdiv replay`` of the bag drives a fresh flight_margin_node to
  the recorded margins.

A coarse mesh and a few requested envelope times keep the envelope to seconds.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
import ros_helpers as rh
from dds import fresh_domain, isolated_env

from launchdiv_ros.core.envelope import flight_envelope
from launchdiv_ros.core.flight.trajectory import read_trajectory
from launchdiv_ros.core.flight_margin import envelope_table
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import flight, topics

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "config" / "sample_vehicle.yaml"
TRAJECTORY = ROOT / "config" / "sample_trajectory.csv"
TIMES = (0.5, 1.2, 1.8, 2.0, 3.0, 4.0, 4.26, 4.5, 8.0, 22.0, 40.0)
SAMPLE_MINIMUM = 9.37  # the sample's minimum margin (docs/method.md)


def launchdiv(*args: str) -> list[str]:
    return [sys.executable, "-m", "launchdiv_ros.cli", *args]


@pytest.fixture(scope="module")
def envelope():
    vehicle = load_vehicle(str(VEHICLE))
    return flight_envelope(vehicle, read_trajectory(str(TRAJECTORY)), times=TIMES,
                           resolution="coarse", refine=0)


class Harness:
    """A flight_margin_node and a test node (publishing the envelope and telemetry, keeping
    what the node publishes), on a fresh domain, one executor."""

    def __init__(self, **parameters: float) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool, Float64, Float64MultiArray

        from launchdiv_ros.nodes.flight_margin_node import FlightMarginNode

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=fresh_domain())
        self.node = FlightMarginNode(
            context=self.context, graph_key=None,
            parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
        self.peer = rclpy.create_node("flight_test_peer", context=self.context)
        q = topics.qos_profile
        self.envelope_pub = self.peer.create_publisher(
            Float64MultiArray, topics.relative(topics.FLIGHT_ENVELOPE), q(topics.FLIGHT_ENVELOPE))
        self.condition_pub = self.peer.create_publisher(
            JointState, topics.relative(topics.FLIGHT_CONDITION), q(topics.FLIGHT_CONDITION))
        self.statuses: list[flight.MarginStatus] = []
        self.margins: list[float] = []
        self.alarms: list[bool] = []
        self.peer.create_subscription(
            DiagnosticArray, topics.relative(topics.FLIGHT_STATUS),
            lambda m: self.statuses.append(flight.margin_status_from_message(m)),
            q(topics.FLIGHT_STATUS))
        self.peer.create_subscription(Float64, topics.relative(topics.FLIGHT_MARGIN),
                                      lambda m: self.margins.append(m.data),
                                      q(topics.FLIGHT_MARGIN))
        self.peer.create_subscription(Bool, topics.relative(topics.FLIGHT_ALARM),
                                      lambda m: self.alarms.append(m.data),
                                      q(topics.FLIGHT_ALARM))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.peer)
        self.stamp = 1_000_000_000

    def spin_until(self, predicate, timeout: float = 10.0) -> bool:
        return rh.spin_until(self.executor, predicate, timeout)

    def send_envelope(self, table) -> None:
        self.envelope_pub.publish(flight.envelope_to_message(table))
        assert self.spin_until(lambda: self.node.table is not None)

    def send(self, t: float, mach: float, q: float, names=None) -> flight.MarginStatus:
        self.stamp += 1000
        msg = flight.condition_to_message(t, mach, q, self.stamp)
        if names is not None:
            msg.name = names
        before = len(self.statuses)
        self.condition_pub.publish(msg)
        assert self.spin_until(lambda: len(self.statuses) > before), "no status"
        return self.statuses[-1]

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def harness(request):
    made: list[Harness] = []

    def make(**parameters: float) -> Harness:
        made.append(Harness(**parameters))
        return made[-1]

    yield make
    for h in made:
        h.close()


def test_node_margin_equals_the_offline_envelope(envelope, harness) -> None:
    h = harness(telemetry_timeout=30.0)
    h.send_envelope(envelope_table(envelope))
    judged = 0
    for point in envelope.points:
        status = h.send(point.time_s, point.mach, point.dynamic_pressure_pa)
        if point.transonic:
            assert status.state == "transonic" and math.isnan(status.margin)
            assert status.level == topics.LEVEL_WARN
            continue
        judged += 1
        assert status.state == "margin" and status.level == topics.LEVEL_OK
        assert status.margin == pytest.approx(point.margin_boundary, rel=1e-12)
        assert status.margin_criterion == pytest.approx(point.margin_criterion, rel=1e-12)
        assert status.lambda_div_N == pytest.approx(point.result.lambda_boundary_N, rel=1e-12)
        assert status.lambda_N == pytest.approx(point.lambda_N, rel=1e-12)
    assert judged >= 9
    assert h.spin_until(lambda: len(h.margins) == judged and h.alarms == [False])
    assert h.node.received == len(envelope.points)


def test_a_telemetry_gap_gives_stale_then_recovers(envelope, harness) -> None:
    h = harness(telemetry_timeout=0.3)
    h.send_envelope(envelope_table(envelope))
    point = next(p for p in envelope.points if not p.transonic and p.time_s > 2.0)
    first = h.send(point.time_s, point.mach, point.dynamic_pressure_pa)
    assert first.state == "margin"
    count = len(h.statuses)
    assert h.spin_until(lambda: len(h.statuses) > count, timeout=3.0)
    stale = h.statuses[-1]
    assert stale.state == "stale" and stale.level == topics.LEVEL_STALE
    assert math.isnan(stale.margin) and stale.stale_periods == 1
    # one STALE report a gap, not one a check period
    h.spin_until(lambda: False, timeout=0.6)
    assert len(h.statuses) == count + 1
    again = h.send(point.time_s + 0.01, point.mach, point.dynamic_pressure_pa)
    assert again.state == "margin" and math.isfinite(again.margin)
    assert not h.node.stale


def test_alarm_latched_below_the_threshold(envelope, harness) -> None:
    h = harness(alarm_threshold=SAMPLE_MINIMUM + 1.0, telemetry_timeout=30.0)
    h.send_envelope(envelope_table(envelope))
    high = next(p for p in envelope.points if p.time_s == 40.0)
    assert h.send(high.time_s, high.mach, high.dynamic_pressure_pa).level == topics.LEVEL_OK
    assert h.spin_until(lambda: h.alarms == [False])
    low = min((p for p in envelope.points if p.margin_boundary is not None),
              key=lambda p: p.margin_boundary)
    status = h.send(low.time_s, low.mach, low.dynamic_pressure_pa)
    assert status.level == topics.LEVEL_ERROR and status.margin < SAMPLE_MINIMUM + 1.0
    assert h.spin_until(lambda: h.alarms == [False, True])
    # a margin above the threshold again does not clear it
    h.send(high.time_s, high.mach, high.dynamic_pressure_pa)
    h.spin_until(lambda: False, timeout=0.3)
    assert h.alarms == [False, True] and h.node.alarm
    # latched: a late subscriber gets True
    from std_msgs.msg import Bool

    late: list[bool] = []
    h.peer.create_subscription(Bool, topics.relative(topics.FLIGHT_ALARM),
                               lambda m: late.append(m.data),
                               topics.qos_profile(topics.FLIGHT_ALARM))
    assert h.spin_until(lambda: late and late[-1] is True)


def test_bad_telemetry_is_answered_counted_and_the_node_runs_on(envelope, harness) -> None:
    h = harness(telemetry_timeout=30.0)
    h.send_envelope(envelope_table(envelope))
    bad = [h.send(3.0, math.nan, 1e5), h.send(3.0, 2.0, -5.0),
           h.send(3.0, 2.0, 1e5, names=["flight_time_s", "mach", "q"])]
    for status, field in zip(bad, ("mach", "dynamic_pressure_pa", "dynamic_pressure_pa"),
                             strict=True):
        assert status.state == "bad_telemetry" and status.level == topics.LEVEL_ERROR
        assert field in status.message and math.isnan(status.margin)
    assert h.node.bad == 3 and bad[-1].bad_telemetry == 3 and bad[-1].received == 3
    point = next(p for p in envelope.points if p.time_s == 3.0)
    good = h.send(point.time_s, point.mach, point.dynamic_pressure_pa)
    assert good.margin == pytest.approx(point.margin_boundary, rel=1e-12)
    assert good.received == 4 and good.bad_telemetry == 3
    # no margin was published for the bad ones
    assert h.spin_until(lambda: len(h.margins) >= 1) and h.margins == [good.margin]


def test_run_trajectory_end_to_end_analyze_and_replay(tmp_path) -> None:
    from launchdiv_ros.report.flight import read_flight

    out = tmp_path / "bag"
    env = isolated_env(fresh_domain())
    started = time.monotonic()
    proc = subprocess.run(
        launchdiv("run", str(VEHICLE), "--trajectory", str(TRAJECTORY),
                  "--real-time-factor", "50", "--resolution", "coarse", "--points", "8",
                  "--alarm-threshold", str(SAMPLE_MINIMUM + 1.0), "--out", str(out),
                  # the run's own limit below the test's: a stall ends with its reason
                  "--no-report", "--json", "--timeout", "240"),
        env=env, capture_output=True, text=True, timeout=300)
    wall = time.monotonic() - started
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)
    assert doc["state"] == "complete"
    record = read_flight(out)
    rows = read_trajectory(str(TRAJECTORY)).row_count
    assert record is not None and len(record.telemetry) == rows and record.table is not None
    recorded = {(s.telemetry_stamp_ns, s.time_s): s.margin for _, s in record.statuses
                if math.isfinite(s.margin)}
    assert len(recorded) > rows // 2
    assert min(recorded.values()) < SAMPLE_MINIMUM + 1.0
    print(f"run --trajectory: {wall:.1f} s wall, {rows} rows")

    checked = subprocess.run(launchdiv("analyze", str(out), "--json"), env=env,
                             capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0, checked.stdout[-3000:]
    report = json.loads(checked.stdout)["flight"]
    assert report["agree"] and report["answered"] == rows and report["alarm"] is True
    assert report["max_relative_difference"] == 0.0
    # a margin that its recomputation does not reproduce is a disagreement
    from dataclasses import replace

    from launchdiv_ros.report.flight import check_flight

    k = next(i for i, (_, s) in enumerate(record.statuses) if math.isfinite(s.margin))
    when, status = record.statuses[k]
    record.statuses[k] = (when, replace(status, margin=status.margin * (1.0 + 1e-9)))
    doctored = check_flight(record)
    assert not doctored.agree and "margin recorded" in doctored.disagreements[0]

    # a fresh flight_margin_node driven by the replayed envelope and telemetry
    domain = fresh_domain()
    replay_env = isolated_env(domain)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = listener = replayer = None
    try:
        listener = rclpy.create_node("flight_replay_listener", context=context)
        again: dict[tuple[int, float], float] = {}

        def keep(msg) -> None:
            status = flight.margin_status_from_message(msg)
            if math.isfinite(status.margin):
                again[(status.telemetry_stamp_ns, status.time_s)] = status.margin

        listener.create_subscription(DiagnosticArray, topics.relative(topics.FLIGHT_STATUS),
                                     keep, topics.qos_profile(topics.FLIGHT_STATUS))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        node = subprocess.Popen(
            [sys.executable, "-m", "launchdiv_ros.nodes.flight_margin_node", "--ros-args",
             "-p", "telemetry_timeout:=30.0"],
            env=replay_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        replayer = subprocess.Popen(
            launchdiv("replay", str(out), "--topics", topics.FLIGHT_ENVELOPE,
                      topics.FLIGHT_CONDITION, "--wait-for", topics.FLIGHT_CONDITION,
                      "--wait-timeout", "30", "--rate", "5"),
            env=replay_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert rh.spin_until(executor, lambda: len(again) >= len(recorded), 90.0), \
            f"{len(again)} of {len(recorded)} margins"
        assert set(again) == set(recorded)
        worst = max(abs(again[k] - recorded[k]) / abs(recorded[k]) for k in recorded)
        assert worst <= 1e-12
        print(f"replay: {len(again)} margins, largest relative difference {worst:.3g}")
        replayer.wait(timeout=60)
        assert replayer.returncode == 0, replayer.stdout.read()
    finally:
        if replayer is not None and replayer.poll() is None:
            replayer.kill()
        if node is not None:
            rh.stop_process(node)
        if listener is not None:
            listener.destroy_node()
        rclpy.try_shutdown(context=context)
