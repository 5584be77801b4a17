"""A ground station on the live bridge: a WebSocket client of ``foxglove.sdk.v1`` starts a sweep
and edits the response node's parameters, as Foxglove's Service Call and Parameters panels do.

The client here is written from the protocol (JSON ops; the binary service call request, opcode
0x02: service id, call id, encoding length, encoding, payload, all little-endian u32; the reply
opcode 0x03 the same), not from the SDK, against a real graph: LaunchdivGraph (every node its own
process, autostart off) with the bridge of LiveBridgeThread in the graph's namespace, and
``launchdiv run --foxglove 0``. The verdict read on the bridge's status channel is decoded with
mcap_ros2 (an independent CDR decoder) and checked against the offline sweep
(core.pipeline.run_divergence, coarse mesh): Δφ to 1e-15 rad, λ_div to 1e-12 relative.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import struct
import time
from pathlib import Path
from typing import Any

import pytest
from dds import fresh_domain

from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.pipeline import run_divergence
from launchdiv_ros.interfaces import messages, rosenv, topics
from launchdiv_ros.runtime.foxglove import SUBPROTOCOL
from launchdiv_ros.runtime.foxglove.ground_station import (
    PARAMETER_PREFIX,
    SERVED,
    SERVICE_NAME,
    parse_start_request,
    ros_name,
)

rosenv.prepare()

import websockets  # noqa: E402  (a test dependency, setup.py extras "test")

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
RESPONSE_NODE = "/structural_response_node"
READY_TIMEOUT_S = 90.0  # a graph of six processes on a shared 2-core machine comes up in this


def param(name: str) -> str:
    return f"{RESPONSE_NODE}.{name}"


class GroundStationClient:
    """A foxglove.sdk.v1 client: every JSON op kept in arrival order, service replies by call
    id, message data by subscription id."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.ops: list[dict[str, Any]] = []
        self.replies: dict[int, bytes] = {}
        self.data: dict[int, list[bytes]] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.services: dict[str, dict[str, Any]] = {}
        self._changed = asyncio.Event()
        self._next_call = 0
        self._next_sub = 0
        self._reader = asyncio.get_running_loop().create_task(self._read())

    async def _read(self) -> None:
        with contextlib.suppress(websockets.exceptions.ConnectionClosed):
            async for frame in self.ws:
                if isinstance(frame, str):
                    doc = json.loads(frame)
                    self.ops.append(doc)
                    if doc["op"] == "advertise":
                        self.channels.update({c["topic"]: c for c in doc["channels"]})
                    elif doc["op"] == "advertiseServices":
                        self.services.update({s["name"]: s for s in doc["services"]})
                elif frame[0] == 1:  # MessageData: subscription id u32, log time u64, payload
                    sub_id = struct.unpack_from("<I", frame, 1)[0]
                    self.data.setdefault(sub_id, []).append(bytes(frame[13:]))
                elif frame[0] == 3:  # ServiceCallResponse
                    service_id, call_id, length = struct.unpack_from("<III", frame, 1)
                    assert service_id == self.services[SERVICE_NAME]["id"]
                    assert frame[13:13 + length] == b"json"
                    self.replies[call_id] = bytes(frame[13 + length:])
                self._changed.set()

    async def until(self, check: Any, timeout: float, what: str) -> Any:
        """Wait until ``check()`` returns something truthy; that."""
        deadline = time.monotonic() + timeout
        while True:
            found = check()
            if found:
                return found
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {what} within {timeout:g} s; ops seen: "
                                     f"{[o['op'] for o in self.ops][-20:]}")
            self._changed.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._changed.wait(), min(left, 0.5))

    def op(self, name: str, **fields: Any) -> dict[str, Any] | None:
        """The latest JSON op ``name`` whose fields include ``fields``."""
        for doc in reversed(self.ops):
            if doc["op"] == name and all(doc.get(k) == v for k, v in fields.items()):
                return doc
        return None

    async def call(self, payload: bytes, timeout: float = 30.0) -> tuple[str, Any]:
        """Call the start service: ("reply", the JSON reply) or ("failure", its message)."""
        service = await self.until(lambda: self.services.get(SERVICE_NAME), 10.0, "service")
        self._next_call += 1
        call_id = self._next_call
        await self.ws.send(struct.pack("<BIII", 2, service["id"], call_id, 4) + b"json" +
                           payload)

        def answered() -> tuple[str, Any] | None:
            if call_id in self.replies:
                return "reply", json.loads(self.replies[call_id])
            failure = self.op("serviceCallFailure", callId=call_id)
            return ("failure", failure["message"]) if failure else None

        return await self.until(answered, timeout, f"answer to call {call_id}")

    async def get(self, names: list[str], request_id: str) -> dict[str, Any]:
        await self.ws.send(json.dumps({"op": "getParameters", "parameterNames": names,
                                       "id": request_id}))
        doc = await self.until(lambda: self.op("parameterValues", id=request_id), 10.0,
                               f"parameterValues {request_id}")
        return {p["name"]: p for p in doc["parameters"]}

    async def set(self, values: dict[str, Any], request_id: str) -> dict[str, Any]:
        await self.ws.send(json.dumps({"op": "setParameters", "id": request_id, "parameters": [
            {"name": name, "value": value} for name, value in values.items()]}))
        doc = await self.until(lambda: self.op("parameterValues", id=request_id), 20.0,
                               f"parameterValues {request_id}")
        return {p["name"]: p for p in doc["parameters"]}

    async def subscribe(self, topic: str) -> int:
        channel = await self.until(lambda: self.channels.get(topic), 10.0, f"channel {topic}")
        self._next_sub += 1
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": self._next_sub, "channelId": channel["id"]}]}))
        return self._next_sub

    def statuses(self) -> list[str]:
        return [o["message"] for o in self.ops if o["op"] == "status"]


def decoder(channel: dict[str, Any]) -> Any:
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return DecoderFactory().decoder_for(channel["encoding"], schema)


def assert_offline_verdict(verdict: messages.SweepVerdict, lambdas: list[float],
                           alpha_deg: float) -> None:
    offline = run_divergence(load_vehicle(str(SAMPLE)), lambdas, alpha_deg, "coarse",
                             with_alpha_study=False).sweep
    assert [r.lambda_N for r in verdict.runs] == lambdas
    for mine, theirs in zip(verdict.runs, offline.runs, strict=True):
        assert mine.state == theirs.criterion.state
        assert mine.delta_phi_rad == pytest.approx(theirs.criterion.delta_phi, abs=1e-15)
        assert mine.lost_samples == 0
    assert verdict.lambda_div_N == pytest.approx(offline.lambda_div, rel=1e-12)
    assert verdict.alpha_deg == alpha_deg


async def start_when_ready(client: GroundStationClient,
                           payload: bytes) -> tuple[dict[str, Any], float]:
    """What a ground station does: retry while the reason says the graph is not ready. The last
    answer and its round trip, s."""
    deadline = time.monotonic() + READY_TIMEOUT_S
    while True:
        begun = time.monotonic()
        kind, answer = await client.call(payload)
        took = time.monotonic() - begun
        assert kind == "reply", answer
        if answer["accepted"] or not answer["reason"].startswith(topics.START_NOT_READY) or \
                time.monotonic() > deadline:
            return answer, took
        await asyncio.sleep(0.2)


@pytest.mark.ros
def test_a_ground_station_starts_a_sweep_and_edits_parameters(tmp_path: Path) -> None:
    from launchdiv_ros.runtime.foxglove.live import LiveBridgeThread
    from launchdiv_ros.testing import LaunchdivGraph

    vehicle = load_vehicle(str(SAMPLE))
    domain, namespace = fresh_domain(), "/station"
    graph = LaunchdivGraph(SAMPLE, tmp_path / "bag", domain_id=domain, namespace=namespace)
    live = LiveBridgeThread(port=0, domain_id=domain, namespace=namespace)
    timings: dict[str, float] = {}

    async def scenario() -> messages.SweepVerdict:
        async with websockets.connect(f"ws://127.0.0.1:{live.bridge.port}",
                                      subprotocols=[SUBPROTOCOL], max_size=None) as ws:
            client = GroundStationClient(ws)
            info = await client.until(lambda: client.op("serverInfo"), 10.0, "serverInfo")
            assert {"services", "parameters"} <= set(info["capabilities"])
            assert "json" in info["supportedEncodings"]  # what the service panels need
            service = await client.until(lambda: client.services.get(SERVICE_NAME), 10.0,
                                         "the start service")
            assert service["request"]["encoding"] == "json"
            assert service["request"]["schemaEncoding"] == "jsonschema"
            request_schema = json.loads(service["request"]["schema"])
            assert set(request_schema["properties"]) == {"lambda_values", "alpha_deg"}
            status_sub = await client.subscribe(topics.STATUS)  # contract name: no namespace

            # -- the parameters, as the node holds them (the vehicle file's values) ----------
            async def all_parameters() -> dict[str, Any]:
                for k in range(int(READY_TIMEOUT_S / 0.5)):
                    found = await client.get([], f"all-{k}")
                    if found:
                        return found
                    await asyncio.sleep(0.5)  # the response node is not up yet
                raise AssertionError("the response node's parameters never came")

            values = await all_parameters()
            assert set(values) == {PARAMETER_PREFIX + name for name in SERVED}
            assert values[param("lambda_values")]["value"] == \
                [float(v) for v in vehicle.analysis.lambda_values]
            assert values[param("lambda_values")]["type"] == "float64_array"
            assert values[param("alpha_deg")]["value"] == vehicle.flight.alpha_deg
            assert values[param("time_step")]["value"] == vehicle.analysis.time_step
            assert values[param("method")]["value"] == "averaged"
            assert values[param("config")]["value"] == str(SAMPLE.resolve())
            tag = values[param("sweep_tag")]["value"]
            assert len(tag) == 32

            # -- a set through the node's rules: integers from JSON become λ in N ------------
            await ws.send(json.dumps({"op": "subscribeParameterUpdates", "parameterNames": [
                param("lambda_values"), param("real_time_factor")]}))
            begun = time.monotonic()
            answer = await client.set({param("lambda_values"): [95000, 130000]}, "set-lambda")
            timings["parameter set"] = time.monotonic() - begun
            assert answer[param("lambda_values")]["value"] == [95000.0, 130000.0]
            assert (await client.get([param("lambda_values")], "read-lambda"))[
                param("lambda_values")]["value"] == [95000.0, 130000.0]
            # the SDK sends a set's answer to the clients subscribed to it as an update
            await client.until(lambda: any(
                p["name"] == param("lambda_values") and p["value"] == [95000.0, 130000.0]
                for o in client.ops if o["op"] == "parameterValues" and "id" not in o
                for p in o["parameters"]), 10.0, "the lambda_values update")
            # a change made over ROS by someone else, while clients subscribe and leave (the
            # SDK's parameter-subscription lock held): the bridge goes on, the next read has it
            churn = [{"op": op, "parameterNames": [param("real_time_factor"), f"/churn{k}"]}
                     for k in range(100)
                     for op in ("subscribeParameterUpdates", "unsubscribeParameterUpdates")]
            for k, factor in enumerate((0.03, 0.02, 0.01)):  # the last: the sweep below, ~4 s
                for doc in churn[k::3]:
                    await ws.send(json.dumps(doc))
                graph.client.set_parameters(real_time_factor=factor)
            assert (await client.get([param("real_time_factor")], "read-factor"))[
                param("real_time_factor")]["value"] == 0.01

            # -- refused sets: the unchanged value, and the node's reason as a status --------
            answer = await client.set({param("alpha_deg"): 0}, "set-alpha-zero")
            assert answer[param("alpha_deg")]["value"] == vehicle.flight.alpha_deg
            reason = await client.until(lambda: [m for m in client.statuses()
                                                 if "alpha_deg = 0" in m], 10.0, "status")
            assert "must be non-zero" in reason[-1]
            answer = await client.set({param("config"): "/tmp/other.yaml"}, "set-config")
            assert answer[param("config")]["value"] == str(SAMPLE.resolve())
            await client.until(lambda: [m for m in client.statuses() if "read-only" in m],
                               10.0, "the read-only status")
            await client.set({param("autostart"): True}, "set-unserved")
            await client.until(lambda: [m for m in client.statuses()
                                        if "not a parameter of this bridge" in m], 10.0,
                               "the not-served status")

            # -- malformed requests: an error reply each, and the bridge goes on ------------
            for payload, says in ((b"not json", "must be a JSON object"),
                                  (b'[30000]', "must be a JSON object"),
                                  (b'{"lambda_values": "many"}', "lambda_values = 'many'"),
                                  (b'{"alpha": 5}', "request.alpha = 5: not a field"),
                                  (b"\xff\xfe", "must be UTF-8 JSON")):
                kind, message = await client.call(payload)
                assert kind == "failure" and says in message, (payload, message)

            # -- a refused start: the node's reason, and the node's values as they were ------
            begun = time.monotonic()
            kind, answer = await client.call(b'{"lambda_values": [30000, 30000]}')
            timings["refused start"] = time.monotonic() - begun
            assert kind == "reply" and answer["accepted"] is False, answer
            assert "must not repeat a λ" in answer["reason"] and answer["sweep_id"] == ""
            assert (await client.get([param("lambda_values")], "after-refusal"))[
                param("lambda_values")]["value"] == [95000.0, 130000.0]

            # -- the sweep: λ from the parameters, α0 from the request -----------------------
            answer, timings["accepted start"] = await start_when_ready(client,
                                                                      b'{"alpha_deg": 5}')
            assert answer["accepted"] is True, answer
            sweep_id = answer["sweep_id"]
            assert tag in sweep_id and answer["reason"] == ""
            # a second start while it runs: refused, and its λ are put back
            begun = time.monotonic()
            kind, again = await client.call(b'{"lambda_values": [100000, 110000]}')
            timings["start refused while running"] = time.monotonic() - begun
            assert kind == "reply" and again == {"accepted": False, "sweep_id": "",
                                                 "reason": "a sweep is already running"}
            assert (await client.get([param("lambda_values")], "after-running"))[
                param("lambda_values")]["value"] == [95000.0, 130000.0]

            # -- the verdict, on the status channel as the Diagnostics panels read it --------
            decode = decoder(client.channels[topics.STATUS])

            def final() -> messages.SweepVerdict | None:
                for data in reversed(client.data.get(status_sub, [])):
                    sweep = messages.sweep_from_message(decode(data))
                    if sweep.sweep_id == sweep_id and sweep.complete:
                        return sweep
                return None

            return await client.until(final, 60.0, f"the final verdict of {sweep_id}")

    try:
        live.start()
        verdict = asyncio.run(scenario())
    finally:
        live.stop()
        graph.stop()
    assert_offline_verdict(verdict, [95000.0, 130000.0], 5.0)
    assert live.ground.malformed == 5
    print("ground-station round trips: " +
          ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in timings.items()))


@pytest.mark.ros
def test_launchdiv_run_serves_its_parameters_and_refuses_a_second_sweep(tmp_path: Path) -> None:
    """`launchdiv run --foxglove 0`: the parameters its command line gave, read over the bridge;
    its own sweep runs, so a start from the ground station is refused with the node's reason."""
    from test_foxglove import _port_from, _start_cli

    process, lines = _start_cli("run", "--out", str(tmp_path / "run"), "--foxglove", "0",
                                "--lambda", "30000", "45000", "--real-time-factor", "0.02",
                                "--resolution", "coarse", "--no-report")

    async def scenario(port: int) -> tuple[dict[str, Any], tuple[str, Any]]:
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                      max_size=None) as ws:
            client = GroundStationClient(ws)
            status_sub = await client.subscribe(topics.STATUS)
            await client.until(lambda: client.data.get(status_sub), READY_TIMEOUT_S,
                               "a status of the run's sweep")
            values = await client.get([param("lambda_values"), param("real_time_factor")],
                                      "run")
            return values, await client.call(b"{}")

    try:
        values, (kind, answer) = asyncio.run(scenario(_port_from(lines)))
        assert process.wait(timeout=180) == 0, "".join(lines)
    finally:
        if process.poll() is None:
            process.kill()
    assert values[param("lambda_values")]["value"] == [30000.0, 45000.0]
    assert values[param("real_time_factor")]["value"] == 0.02
    assert kind == "reply" and answer == {"accepted": False, "sweep_id": "",
                                          "reason": "a sweep is already running"}


@pytest.mark.ros
def test_a_bridge_without_a_graph_answers_within_its_bound() -> None:
    """`launchdiv bridge` where no graph runs: a client's parameter read and set answer at once
    (empty), a start answers, accepted false, naming the service it could not reach, after the
    bridge's bound and not later."""
    from test_foxglove import _port_from, _start_cli

    from launchdiv_ros.runtime.foxglove.ground_station import CALL_TIMEOUT_S, PARAMETER_TIMEOUT_S

    process, lines = _start_cli("bridge", "--foxglove", "0", "--namespace", "/nobody")

    async def scenario(port: int) -> tuple[float, dict[str, Any], float, tuple[str, Any]]:
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) \
                as ws:
            client = GroundStationClient(ws)
            begun = time.monotonic()
            values = await client.get([], "empty")
            # a set holds the SDK's connection thread: answered empty at once, and said why
            values.update(await client.set({param("alpha_deg"): 5}, "set-nobody"))
            read = time.monotonic() - begun
            await client.until(lambda: [m for m in client.statuses() if
                                        "no /nobody/structural_response_node answers" in m],
                               10.0, "the no-node status")
            begun = time.monotonic()
            answer = await client.call(b'{"alpha_deg": 5}')
            return read, values, time.monotonic() - begun, answer

    try:
        read, values, took, (kind, answer) = asyncio.run(scenario(_port_from(lines)))
    finally:
        process.terminate()
        process.wait(timeout=30)
    assert values == {} and read < PARAMETER_TIMEOUT_S
    assert kind == "reply" and answer["accepted"] is False
    # the first call of a start with values reads them: the node's get_parameters
    assert answer["reason"] == (f"service /nobody/structural_response_node/get_parameters: "
                                f"not available after {CALL_TIMEOUT_S:g} s")
    assert CALL_TIMEOUT_S <= took < 3 * CALL_TIMEOUT_S


def test_start_requests_are_read_by_the_rule() -> None:
    assert parse_start_request(b"") == {}
    assert parse_start_request(b"{}") == {}
    assert parse_start_request(b'{"lambda_values": null, "alpha_deg": null}') == {}
    assert parse_start_request(b'{"lambda_values": [30000, 4.5e4], "alpha_deg": -3}') == \
        {"lambda_values": [30000.0, 45000.0], "alpha_deg": -3.0}
    for payload, says in ((b'{"alpha_deg": true}', "alpha_deg = True: must be a number"),
                          (b'{"lambda_values": [1, "2"]}', "must be a list of numbers"),
                          (b'{"lambda_values": 30000}', "lambda_values = 30000: must be a list"),
                          (b'{"alpha_deg": 1e999}', None),
                          (b"[" * 100_000 + b"]" * 100_000, "nested too deep"),
                          (b'{"lambda_values": [1' + b"0" * 400 + b"]}", "beyond a double")):
        if says is None:  # JSON's 1e999 is a float inf: the node's range check refuses it
            assert parse_start_request(payload) == {"alpha_deg": float("inf")}
            continue
        with pytest.raises(Exception, match=says.replace("[", r"\[")):
            parse_start_request(payload)
    assert ros_name(param("alpha_deg")) == "alpha_deg"
    assert ros_name(param("autostart")) is None  # not served
    assert ros_name("/station/structural_response_node.alpha_deg") is None


def test_nothing_publishes_parameter_values_from_python() -> None:
    """The SDK calls the listener holding its parameter-subscription lock, and
    publish_parameter_values, called from Python, waits for that lock holding the GIL: one such
    call while a client subscribes or leaves stops the whole bridge. So no module calls it."""
    import ast

    calls = []
    for path in sorted((ROOT / "launchdiv_ros").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Attribute) and node.attr == "publish_parameter_values":
                calls.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not calls, calls


def test_the_sdk_server_speaks_only_foxglove_sdk_v1() -> None:
    """What the README says of older clients: a client offering only foxglove.websocket.v1 (the
    Foxglove Studio 1.x and Lichtblick ≤ 1.21 subprotocol) is refused at the handshake."""
    from launchdiv_ros.runtime.foxglove import FoxgloveBridge

    async def connect(port: int, subprotocol: str) -> str | None:
        async with websockets.connect(f"ws://127.0.0.1:{port}",
                                      subprotocols=[subprotocol]) as ws:
            return ws.subprotocol

    with FoxgloveBridge(port=0, ground_station=True) as bridge:
        assert asyncio.run(connect(bridge.port, SUBPROTOCOL)) == SUBPROTOCOL
        with pytest.raises(websockets.exceptions.InvalidStatus, match="HTTP 400"):
            asyncio.run(connect(bridge.port, "foxglove.websocket.v1"))
