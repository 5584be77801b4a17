"""recorder_node as a subprocess against a test publisher, each test in its own DDS domain.

The bag is read back with rosbags (an independent rosbag2 implementation): topics, types,
message counts and payloads must equal what was published; after SIGKILL the MCAP must read up
to the recorder's last flush.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from bag_support import recorder_command, ros_session, start, wait_for
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from launchdiv_ros.bag import BagReader
from launchdiv_ros.interfaces import frames, topics
from launchdiv_ros.interfaces.msgdefs import SEPARATOR, type_hash

pytestmark = pytest.mark.ros
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
FLUSH_PERIOD_S = 0.2


def _publishers(node):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64MultiArray

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    # Contract topics are published with the contract's QoS (the recorder subscribes to them
    # with it at start); the topic outside the contract with a plain volatile one.
    return {
        "loads": node.create_publisher(Float64MultiArray, topics.LOADS, latched),
        "state": node.create_publisher(JointState, topics.STATE, topics.qos_profile(topics.STATE)),
        "status": node.create_publisher(DiagnosticArray, topics.STATUS,
                                        topics.qos_profile(topics.STATUS)),
        "outside": node.create_publisher(Bool, "/not_launchdiv/flag", QoSProfile(depth=10)),
    }


def _joint_state(i: int):
    from sensor_msgs.msg import JointState

    msg = JointState(name=["station_00", "station_01"], position=[float(i), 0.5],
                     velocity=[0.0, 0.0], effort=[0.1, -0.1])
    msg.header.frame_id = "run-00"
    msg.header.stamp.nanosec = i * 1000
    return msg


def _wait_matched(publishers, names, timeout=10.0) -> None:
    for name in names:
        assert wait_for(lambda n=name: publishers[n].get_subscription_count() >= 1, timeout), name


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_a_complete_bag(tmp_path: Path, stop_signal: int) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from std_msgs.msg import Bool, Float64MultiArray

    out = tmp_path / "bag"
    with ros_session() as ros:
        pubs = _publishers(ros.node)
        # latched before the recorder exists: transient local must still deliver it
        pubs["loads"].publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
        recorder = start(recorder_command(out, f"flush_period_s:={FLUSH_PERIOD_S}"), ros.env)
        try:
            _wait_matched(pubs, ("loads", "state", "status"))
            for i in range(300):
                pubs["state"].publish(_joint_state(i))
                pubs["outside"].publish(Bool(data=True))
            for level in (b"\x00", b"\x02"):
                status = DiagnosticStatus(level=level, name="launchdiv/divergence/run/x")
                pubs["status"].publish(DiagnosticArray(status=[status]))
            assert wait_for(lambda: recorder.popen.poll() is None, 0.5)
            time.sleep(0.5)  # let the last messages arrive
            recorder.popen.send_signal(stop_signal)
            assert recorder.popen.wait(timeout=15) == 0, recorder.output()
        finally:
            if recorder.popen.poll() is None:
                recorder.popen.kill()
    assert (out / "metadata.yaml").is_file()
    with Reader(out) as reader:
        found = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert found == {
            topics.LOADS: (topics.FLOAT64_MULTI_ARRAY, 1),
            topics.STATE: (topics.JOINT_STATE, 300),
            topics.STATUS: (topics.DIAGNOSTIC_ARRAY, 2),
            frames.TF_STATIC: (frames.TF_MESSAGE, 1),  # the recorder's own static transform
        }, recorder.output()
        connections = {c.topic: c for c in reader.connections}
        loads_qos = connections[topics.LOADS].ext.offered_qos_profiles
        assert [q.durability.name for q in loads_qos] == ["TRANSIENT_LOCAL"]
        assert connections[topics.STATE].ext.offered_qos_profiles[0].reliability.name == "RELIABLE"
        assert connections[topics.STATE].digest == type_hash(topics.JOINT_STATE)
        definition = connections[topics.STATUS].msgdef.data
        assert f"{SEPARATOR}\nMSG: diagnostic_msgs/DiagnosticStatus\n" in definition
        assert f"{SEPARATOR}\nMSG: std_msgs/Header\n" in definition
        positions, levels = [], []
        for connection, _, raw in reader.messages():
            msg = TYPESTORE.deserialize_cdr(raw, connection.msgtype)  # the exact DDS payload
            if connection.topic == topics.STATE:
                positions.append(msg.position[0])
            elif connection.topic == topics.STATUS:
                levels.append(msg.status[0].level)
            elif connection.topic == frames.TF_STATIC:  # decoded by rosbags' own tf2_msgs
                (transform,) = msg.transforms
                assert (transform.header.frame_id, transform.child_frame_id) == (
                    frames.WORLD_FRAME, frames.VEHICLE_FRAME)
                assert transform.transform.rotation.w == 1.0
            else:
                assert list(msg.data) == [1.0, 2.0, 3.0]
        assert positions == [float(i) for i in range(300)]
        assert levels == [0, 2]


def test_sigkill_leaves_a_bag_readable_to_its_last_flush(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    published_at: list[float] = []
    with ros_session() as ros:
        pubs = _publishers(ros.node)
        recorder = start(recorder_command(out, f"flush_period_s:={FLUSH_PERIOD_S}"), ros.env)
        try:
            _wait_matched(pubs, ("state",))
            start_time = time.monotonic()
            killed_at = None
            i = 0
            while time.monotonic() - start_time < 2.0:
                pubs["state"].publish(_joint_state(i))
                published_at.append(time.monotonic())
                i += 1
                if killed_at is None and time.monotonic() - start_time > 1.3:
                    recorder.popen.send_signal(signal.SIGKILL)  # mid-stream
                    killed_at = time.monotonic()
                time.sleep(0.002)
            assert recorder.popen.wait(timeout=10) == -signal.SIGKILL
        finally:
            if recorder.popen.poll() is None:
                recorder.popen.kill()
    assert killed_at is not None
    assert not (out / "metadata.yaml").exists()
    mcap_file = next(out.glob("*.mcap"))
    count = 0  # state samples
    state_channels: set[int] = set()
    with open(mcap_file, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Channel) and record.topic == topics.STATE:
                    state_channels.add(record.id)
                count += isinstance(record, Message) and record.channel_id in state_channels
        except Exception as err:  # the torn tail after the last flush
            assert type(err).__name__ in {"EndOfFile", "CRCValidationError", "InvalidMagic"}
    # Everything published more than one flush period (+ delivery slack) before the kill was
    # flushed; nothing after the kill can be there.
    flushed_by = killed_at - FLUSH_PERIOD_S - 0.3
    before_flush = sum(1 for t in published_at if t <= flushed_by)
    before_kill = sum(1 for t in published_at if t <= killed_at)
    assert before_flush > 100
    assert before_flush <= count <= before_kill
    reader = BagReader(out)
    assert not reader.complete
    positions = [m.message.position[0] for m in reader.messages([topics.STATE], decode=True)]
    assert positions == [float(i) for i in range(count)]  # a gapless prefix of the stream


def test_parameters_are_range_checked_and_read_only(tmp_path: Path) -> None:
    from rclpy.parameter import Parameter

    from launchdiv_ros.nodes.recorder_node import RecorderNode

    with ros_session() as ros:
        node = RecorderNode(
            context=ros.context,
            parameter_overrides=[Parameter("out_dir", value=str(tmp_path / "p"))],
        )
        try:
            refused = node.set_parameters([Parameter("flush_period_s", value=2.0)])[0]
            assert not refused.successful and "out of range" in refused.reason
            refused = node.set_parameters([Parameter("out_dir", value="/tmp/elsewhere")])[0]
            assert not refused.successful and "read-only" in refused.reason
            assert node.writer.flush_period_s == 0.5  # unchanged, still recording
            accepted = node.set_parameters([Parameter("flush_period_s", value=0.25)])[0]
            assert accepted.successful and node.writer.flush_period_s == 0.25
            descriptor = node.describe_parameter("flush_period_s")
            assert descriptor.floating_point_range[0].to_value == 1.0
        finally:
            node.close()
            node.destroy_node()
    assert (tmp_path / "p" / "metadata.yaml").is_file()
