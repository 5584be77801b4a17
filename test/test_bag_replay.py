"""launchdiv replay: republish a bag at its recorded timing with its recorded QoS.

The bag is written with the project's writer; ``launchdiv replay`` runs as a subprocess in the
test's own DDS domain and the test subscribes to what it republishes.
"""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path

import pytest
from bag_support import launchdiv_command, ros_session, start, wait_for

from launchdiv_ros import topics
from launchdiv_ros.bag import BagWriter, QosProfile

pytestmark = pytest.mark.ros
T0 = 1_700_000_000_000_000_000
STATE_COUNT = 50
STATE_SPACING_NS = 20_000_000  # 20 ms: the recorded span of STATE is 0.98 s
RATE = 2.0


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    out = tmp_path_factory.mktemp("replay") / "bag"
    with BagWriter(out) as writer:
        writer.add_topic(topics.LOADS, topics.FLOAT64_MULTI_ARRAY,
                         [QosProfile(history="unknown", depth=0, durability="transient_local")])
        writer.add_topic(topics.STATE, topics.JOINT_STATE, [QosProfile(depth=0)])
        writer.add_topic(topics.STATUS, topics.DIAGNOSTIC_ARRAY, [QosProfile(depth=0)])
        writer.write(topics.LOADS, serialize_message(Float64MultiArray(data=[4.0, 5.0])), T0)
        for i in range(STATE_COUNT):
            msg = JointState(name=["a"], position=[float(i)], velocity=[0.0], effort=[0.0])
            writer.write(topics.STATE, serialize_message(msg), T0 + 10**7 + i * STATE_SPACING_NS)
        status = DiagnosticArray(status=[DiagnosticStatus(level=b"\x02", name="done")])
        writer.write(topics.STATUS, serialize_message(status),
                     T0 + 10**7 + STATE_COUNT * STATE_SPACING_NS)  # fmt: skip
    return out


def test_replay_keeps_timing_and_qos_and_latches(bag: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    with ros_session() as ros:
        node = ros.node
        lock = threading.Lock()
        states: list[tuple[float, float]] = []
        statuses: list[int] = []

        def on_state(msg: JointState) -> None:
            with lock:
                states.append((time.monotonic(), msg.position[0]))

        node.create_subscription(JointState, topics.STATE, on_state, QoSProfile(depth=100))
        node.create_subscription(DiagnosticArray, topics.STATUS,
                                 lambda m: statuses.append(m.status[0].level[0]),
                                 QoSProfile(depth=10))  # fmt: skip
        ros.spin_in_background()
        replay = start(launchdiv_command("replay", str(bag), "--rate", str(RATE),
                                         "--wait-for", topics.STATE, "--wait-for", topics.STATUS,
                                         "--delay", "0.2", "--linger", "6"), ros.env)  # fmt: skip
        try:
            assert wait_for(lambda: len(states) == STATE_COUNT and statuses, 20), (
                replay.output(), ros.errors)
            with lock:
                received = list(states)
            assert [p for _, p in received] == [float(i) for i in range(STATE_COUNT)]
            span = received[-1][0] - received[0][0]
            expected = (STATE_COUNT - 1) * STATE_SPACING_NS * 1e-9 / RATE  # 0.49 s
            assert span == pytest.approx(expected, abs=0.15)
            assert statuses == [2]
            # the recorded QoS, republished: latched stays transient local, the rest volatile
            offered = {
                topic: node.get_publishers_info_by_topic(topic)[0].qos_profile
                for topic in (topics.LOADS, topics.STATE)
            }
            assert offered[topics.LOADS].durability == DurabilityPolicy.TRANSIENT_LOCAL
            assert offered[topics.STATE].durability == DurabilityPolicy.VOLATILE
            # a late joiner on the latched topic still gets the recorded message
            latched: list[list[float]] = []
            node.create_subscription(
                Float64MultiArray, topics.LOADS, lambda m: latched.append(list(m.data)),
                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
            )  # fmt: skip
            assert wait_for(lambda: latched, 5.0), replay.output()
            assert latched == [[4.0, 5.0]]
            replay.popen.send_signal(signal.SIGINT)
            assert replay.popen.wait(timeout=10) == 0, replay.output()
            assert "replay interrupted: 52 messages on 3 topics" in replay.output()
        finally:
            if replay.popen.poll() is None:
                replay.popen.kill()


def test_replay_refuses_a_bad_bag_and_rate(tmp_path: Path, bag: Path) -> None:
    from launchdiv_ros.cli import main as cli_main

    assert cli_main(["replay", str(tmp_path / "missing")]) == 2
    assert cli_main(["replay", str(bag), "--rate", "0"]) == 2
    assert cli_main(["replay", str(bag), "--rate", "nan"]) == 2
