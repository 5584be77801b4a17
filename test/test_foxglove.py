"""The Foxglove WebSocket bridge, checked with a real client (the ``websockets`` package).

The server is fed directly from Python (CDR bytes serialized by rclpy, no DDS), so the tests need no
ROS graph; the one live test starts a publisher and the bridge in one process on an isolated
domain. Messages are decoded client-side from the advertised ros2msg schema with mcap_ros2, an
independent CDR decoder, and compared with what was published.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import struct
import threading
import time
from pathlib import Path

import pytest
from dds import fresh_domain, isolated_env
from samples import LEGACY_SAMPLE

from launchdiv_ros.interfaces import rosenv, topics

rosenv.prepare()

import websockets  # noqa: E402  (a test dependency, setup.py extras "test")
from builtin_interfaces.msg import Time  # noqa: E402
from mcap.records import Schema  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

from launchdiv_ros.core.errors import ConfigError  # noqa: E402
from launchdiv_ros.runtime.foxglove import SUBPROTOCOL, FoxgloveBridge  # noqa: E402
from launchdiv_ros.runtime.foxglove.stream import iter_bag, stream_bag  # noqa: E402


def _state(t: float, run_id: str, n: int = 4) -> JointState:
    msg = JointState()
    msg.header.stamp = Time(sec=int(t), nanosec=round((t % 1) * 1e9))
    msg.header.frame_id = run_id
    msg.name = topics.station_names(n)
    msg.position = [1e-4 * (j + 1) * (1 + t) for j in range(n)]
    msg.velocity = [-2e-3 * j for j in range(n)]
    msg.effort = [0.0873 - 1e-3 * j * t for j in range(n)]
    return msg


def _decoder(channel: dict) -> object:
    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    decode = DecoderFactory().decoder_for(channel["encoding"], schema)
    assert decode is not None
    return decode


async def _collect(port: int, topic: str, count: int, *, after_subscribe=None,
                   timeout: float = 5.0) -> tuple[dict, list[tuple[int, bytes]]]:
    """Connect, subscribe to ``topic``, return (its advertised channel, ``count`` messages)."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        channels: dict[str, dict] = {}
        deadline = time.monotonic() + timeout
        while topic not in channels:
            frame = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            if isinstance(frame, str):
                doc = json.loads(frame)
                if doc["op"] == "advertise":
                    channels.update({c["topic"]: c for c in doc["channels"]})
        channel = channels[topic]
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 42, "channelId": channel["id"]}]}))
        if after_subscribe is not None:
            await asyncio.sleep(0.2)  # the server registers the subscription asynchronously
            await asyncio.get_running_loop().run_in_executor(None, after_subscribe)
        received: list[tuple[int, bytes]] = []
        while len(received) < count:
            frame = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            if isinstance(frame, bytes) and frame[0] == 1:  # MessageData
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                assert sub_id == 42
                received.append((log_time, frame[13:]))
        return channel, received


@pytest.fixture
def bridge():
    with FoxgloveBridge(port=0) as server:
        server.advertise_contract()
        yield server


def test_client_decodes_state_equal_to_published(bridge: FoxgloveBridge) -> None:
    sent = [_state(0.001 * k, "run_0003") for k in range(5)]

    def publish() -> None:
        for k, msg in enumerate(sent):
            bridge.publish(topics.STATE, serialize_message(msg), log_time_ns=1_000 + k)

    channel, received = asyncio.run(_collect(bridge.port, topics.STATE, len(sent),
                                             after_subscribe=publish))
    assert channel["encoding"] == "cdr"
    assert channel["schemaEncoding"] == "ros2msg"
    assert channel["schemaName"] == "sensor_msgs/msg/JointState"
    # the full concatenated definition: nested Header and Time with rosbag2's separators
    assert "MSG: std_msgs/Header" in channel["schema"] and "=" * 80 in channel["schema"]
    decode = _decoder(channel)
    assert [t for t, _ in received] == [1_000 + k for k in range(len(sent))]
    for msg, (_, data) in zip(sent, received, strict=True):
        got = decode(data)
        assert got.header.frame_id == "run_0003"
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == (
            msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert list(got.name) == list(msg.name)
        # bytes are forwarded untouched, so the doubles are bit-identical
        assert list(got.position) == list(msg.position)
        assert list(got.velocity) == list(msg.velocity)
        assert list(got.effort) == list(msg.effort)


def test_latched_topic_reaches_a_late_subscriber(bridge: FoxgloveBridge) -> None:
    loads = Float64MultiArray()
    loads.layout.dim = [MultiArrayDimension(label="station", size=2, stride=6),
                        MultiArrayDimension(label=topics.LOADS_DIMS[1], size=3, stride=3)]
    loads.data = [0.1, 2.0, -0.01, 3.4, 5.5, 0.02]
    bridge.publish(topics.LOADS, serialize_message(loads))  # before any client exists
    channel, received = asyncio.run(_collect(bridge.port, topics.LOADS, 1))
    assert channel["metadata"]["durability"] == "transient_local"
    assert list(_decoder(channel)(received[0][1]).data) == list(loads.data)


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of LISTEN sockets on ``port`` from /proc/net/tcp{,6} (hex decoded)."""
    found: set[str] = set()
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if int(port_hex, 16) != port or fields[3] != "0A":  # 0A = LISTEN
                continue
            raw = bytes.fromhex(address)
            if name == "tcp":
                found.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
            else:
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                found.add(socket.inet_ntop(socket.AF_INET6, words))
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net")
def test_default_binds_loopback_only() -> None:
    with FoxgloveBridge(port=0) as loopback:
        assert loopback.host == "127.0.0.1"
        assert _listening_addresses(loopback.port) == {"127.0.0.1"}
    # the check can fail: an explicit wildcard host shows up as such
    with FoxgloveBridge(host="0.0.0.0", port=0) as everywhere:
        assert _listening_addresses(everywhere.port) == {"0.0.0.0"}


def test_bad_host_and_port_are_refused() -> None:
    with pytest.raises(ConfigError, match="--host"):
        FoxgloveBridge(host="not a host")
    with pytest.raises(ConfigError, match="--foxglove"):
        FoxgloveBridge(port=70000)
    with FoxgloveBridge(port=0) as taken, pytest.raises(ConfigError, match="cannot listen"):
        FoxgloveBridge(port=taken.port).start()


def _write_bag(path: Path, messages: list[JointState]) -> None:
    from mcap_ros2.writer import Writer

    from launchdiv_ros.interfaces.msgdefs import message_definition

    with path.open("wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/JointState",
                                        message_definition("sensor_msgs/msg/JointState"))
        for k, msg in enumerate(messages):
            writer.write_message(topic=topics.STATE, schema=schema, message={
                "header": {"stamp": {"sec": msg.header.stamp.sec,
                                     "nanosec": msg.header.stamp.nanosec},
                           "frame_id": msg.header.frame_id},
                "name": list(msg.name), "position": list(msg.position),
                "velocity": list(msg.velocity), "effort": list(msg.effort)},
                log_time=10_000_000 * (k + 1), publish_time=10_000_000 * (k + 1))
        writer.finish()


def test_replay_from_bag_forwards_recorded_bytes_at_recorded_pace(tmp_path: Path) -> None:
    sent = [_state(0.001 * k, "run_0001") for k in range(4)]
    bag = tmp_path / "bag_0.mcap"  # a bare .mcap (no metadata.yaml) reads too
    _write_bag(bag, sent)
    records = list(iter_bag(tmp_path))
    assert [r.topic for r in records] == [topics.STATE] * 4
    with FoxgloveBridge(port=0) as server:
        server.advertise(topics.STATE, "sensor_msgs/msg/JointState")
        elapsed: list[float] = []

        def replay() -> None:
            start = time.monotonic()
            assert stream_bag(server, tmp_path, rate=1.0) == 4
            elapsed.append(time.monotonic() - start)

        channel, received = asyncio.run(_collect(server.port, topics.STATE, 4,
                                                 after_subscribe=replay))
    decode = _decoder(channel)
    for msg, (_, data) in zip(sent, received, strict=True):
        assert list(decode(data).effort) == list(msg.effort)
    # recorded spacing 10 ms → 30 ms from first to last at rate 1 (generous upper bound for CI)
    assert 0.025 <= elapsed[0] < 1.0


@pytest.mark.ros
def test_live_dds_messages_are_forwarded(monkeypatch: pytest.MonkeyPatch) -> None:
    """A real DDS publisher → raw subscription → bridge → WebSocket client."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from launchdiv_ros.runtime.foxglove.live import LiveBridgeThread

    with LiveBridgeThread(port=0) as live:
        node = live.node
        publisher = node.create_publisher(JointState, topics.STATE,
                                          topics.qos_profile(topics.STATE))
        sent = _state(0.002, "run_live")
        stop = threading.Event()

        def publish_until_received() -> None:
            # discovery takes a moment: publish repeatedly until the client has what it needs
            while not stop.is_set():
                publisher.publish(sent)
                stop.wait(0.05)

        def start_publishing() -> None:
            threading.Thread(target=publish_until_received, daemon=True).start()

        try:
            channel, received = asyncio.run(_collect(live.bridge.port, topics.STATE, 1,
                                                     after_subscribe=start_publishing,
                                                     timeout=15.0))
        finally:
            stop.set()
    got = _decoder(channel)(received[0][1])
    assert got.header.frame_id == "run_live"
    assert list(got.position) == list(sent.position)


def test_layout_file_is_the_generated_one_and_names_our_topics() -> None:
    from launchdiv_ros.runtime.foxglove.layout import foxglove_layout

    path = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
    committed = json.loads(path.read_text(encoding="utf-8"))
    assert committed == json.loads(foxglove_layout().to_json())
    text = path.read_text(encoding="utf-8")
    panel_types = {p for p in ("Plot", "ThreeDee", "DiagnosticsSummary", "DiagnosticsDetail",
                               "Indicator") if f'"panelType": "{p}"' in text}
    assert len(panel_types) == 5, panel_types
    for topic in (topics.STATE, topics.STATUS, topics.VIZ_SURFACE, topics.VIZ_DEFORMATION,
                  topics.UNSTABLE):
        assert topic in text
    assert f"{topics.STATE}.effort[0]" in text and f"{topics.STATE}.effort[9]" in text


def _subprocess_env() -> dict[str, str]:
    env = isolated_env(fresh_domain())
    env["LAUNCHDIV_PROGRESS"] = "0"
    return env


def _start_cli(*args: str) -> tuple[object, list[str]]:
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-m", "launchdiv_ros.cli", *args],
                               env=_subprocess_env(), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []

    def pump() -> None:
        for line in process.stdout:  # type: ignore[union-attr]
            lines.append(line)

    threading.Thread(target=pump, daemon=True).start()
    return process, lines


def _port_from(lines: list[str], timeout: float = 20.0) -> int:
    import re

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in list(lines):
            found = re.search(r"foxglove on ws://127\.0\.0\.1:(\d+)", line)
            if found:
                return int(found.group(1))
        time.sleep(0.05)
    raise AssertionError("no foxglove port announced:\n" + "".join(lines))


def _bag_states(bag: Path) -> dict[bytes, object]:
    from launchdiv_ros.bag import BagReader

    return {m.data: m for m in BagReader(bag).messages([topics.STATE])}


@pytest.mark.ros
def test_launchdiv_run_streams_live_to_a_client(tmp_path: Path) -> None:
    """`launchdiv run --foxglove 0`: a client sees state samples while the sweep runs, and each
    is byte for byte a sample the recorder wrote (decoded, its values are the bag's)."""
    out = tmp_path / "run"
    # the previous sample: ten stations and the λ values of its sweep; about 1.8 s of streaming
    # a run, so the client, which connects once the bridge is up, has its samples while the
    # sweep still runs however late it subscribes
    process, lines = _start_cli("run", str(LEGACY_SAMPLE), "--out", str(out), "--foxglove", "0",
                                "--real-time-factor", "0.01", "--lambda", "30000", "45000",
                                "--no-report")
    try:
        port = _port_from(lines)
        channel, received = asyncio.run(_collect(port, topics.STATE, 20, timeout=60.0))
        # live, not after the fact: the run is still going when the client has its samples
        still_running = process.poll() is None  # type: ignore[attr-defined]
        assert process.wait(timeout=120) == 0, "".join(lines)  # type: ignore[attr-defined]
    finally:
        if process.poll() is None:  # type: ignore[attr-defined]
            process.kill()  # type: ignore[attr-defined]
    recorded = _bag_states(out)
    decode = _decoder(channel)
    for _, data in received:
        assert data in recorded  # the same CDR bytes the bag holds
        got = decode(data)
        assert got.header.frame_id.startswith("sweep")
        assert len(got.effort) == 10 and all(math.isfinite(a) for a in got.effort)
    assert still_running
    assert "λ_div = " in "".join(lines)


@pytest.mark.ros
def test_launchdiv_replay_streams_the_bag(tmp_path: Path) -> None:
    sent = [_state(0.001 * k, "run_r") for k in range(30)]
    bag = tmp_path / "bag_0.mcap"
    _write_bag(bag, sent)
    process, lines = _start_cli("replay", str(bag), "--foxglove", "0", "--delay", "1.5",
                                "--rate", "0.2", "--linger", "0")
    try:
        port = _port_from(lines)
        channel, received = asyncio.run(_collect(port, topics.STATE, 5, timeout=30.0))
        assert process.wait(timeout=60) == 0, "".join(lines)  # type: ignore[attr-defined]
    finally:
        if process.poll() is None:  # type: ignore[attr-defined]
            process.kill()  # type: ignore[attr-defined]
    decode = _decoder(channel)
    by_effort = {tuple(m.effort): m for m in sent}
    for _, data in received:
        got = decode(data)
        want = by_effort[tuple(got.effort)]
        assert list(got.position) == list(want.position)
        assert got.header.frame_id == "run_r"
