"""The ground station's side of the live bridge: start a sweep and edit its parameters from a
Foxglove client (Foxglove's Service Call and Parameters panels, Lichtblick's Call Service and
Parameters panels, any client of the ``foxglove.sdk.v1`` protocol).

Over the WebSocket (docs/interfaces.md, "The ground station over the bridge"):

- the service :data:`SERVICE_NAME` (JSON request ``{"lambda_values": [N, ...], "alpha_deg":
  deg}``, both optional; JSON reply ``{"accepted", "sweep_id", "reason"}``): sets the response
  node's parameters all or none, calls its ``start``; a refused start puts the values back, so a
  reply ``accepted: false`` means the node is as it was. A request that is not that object is an
  error reply (the protocol's service call failure) naming the field, the value and the rule;
- the response node's sweep parameters as Foxglove parameters ``/structural_response_node.<name>``
  (the graph's namespace left out, as the topics are served): a get reads them from the node, a
  set goes through the node's own rules and answers with the node's values afterwards (the SDK
  sends that answer to every client subscribed to them too); a refused set answers the unchanged
  value and says the node's reason in a status message. A change made over ROS (``ros2 param
  set``, the service) shows at a client's next read: Foxglove and Lichtblick read every
  parameter every 15 s.

Every request goes over ROS from the bridge's own node (launchdiv_ros.runtime.sweep_requests,
the rule GraphClient follows too), relative names, so in the bridge's namespace; the bridge's
executor thread spins that node and the handlers here wait on the futures, each wait bounded.
The service runs on the SDK's blocking threads (:data:`CALL_TIMEOUT_S` a call); the parameter
callbacks run on the SDK's thread of the client's connection, a thread of the event loop that
serves every client, so each answers within :data:`PARAMETER_TIMEOUT_S` in all. A handler never
raises into the SDK except to make an error reply.

Nothing here calls the SDK's ``publish_parameter_values``: the SDK holds its parameter
subscription lock while it waits for the GIL to call the listener (a client subscribing or
disconnecting), and that call, made from Python, holds the GIL while it waits for the same lock,
so a ROS parameter change forwarded at that moment would stop the whole bridge.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from launchdiv_ros.core.errors import InputError, printable, shown_value
from launchdiv_ros.nodes.registry import RESPONSE
from launchdiv_ros.runtime.foxglove.server import SERVICE_ENCODING, FoxgloveBridge
from launchdiv_ros.runtime.sweep_requests import (
    NodeParameter,
    ResponseNodeRequests,
    StartReply,
    SweepRefusedError,
    sweep_values,
)

SERVICE_NAME = "/launchdiv/start_sweep"
SERVICE_TYPE = "launchdiv/StartSweep"
PARAMETER_PREFIX = f"/{RESPONSE.name}."
# The sweep's parameters a ground station edits, then two it may read but not set (the node
# refuses a set of them; the protocol has no read-only flag to show).
WRITABLE = ("lambda_values", "alpha_deg", "method", "real_time_factor", "time_step", "end_time",
            "compare_time", "reference_lambda")
READ_ONLY = ("config", "sweep_tag")
SERVED = WRITABLE + READ_ONLY
START_FIELDS = ("lambda_values", "alpha_deg")
STATUS_ID = "launchdiv/ground_station"
# One ROS call's bound (discovery of its service included): a human at the panel waits this long
# at most for a graph that is not there; the calls of one request are a few ms on a live graph.
CALL_TIMEOUT_S = 5.0
# The longest a request waits for the one before it (each makes at most five calls), s.
QUEUE_TIMEOUT_S = 6 * CALL_TIMEOUT_S
# A parameter get or set in all, its wait for a start in progress included, s: it holds a thread
# of the SDK's event loop (two such waits at once stall every client on a two-core machine),
# where a live graph answers in a few ms.
PARAMETER_TIMEOUT_S = 2.0

REQUEST_SCHEMA: dict[str, Any] = {
    "title": "start a λ sweep",
    "description": "Sets the response node's parameters (all or none), then starts a sweep. "
                   "A field left out keeps the node's current value; {} starts with them all.",
    "type": "object",
    "properties": {
        "lambda_values": {
            "description": "λ = q∞·A_ref of each run, N (> 0, distinct; run in increasing "
                           "order)",
            "type": "array", "items": {"type": "number", "exclusiveMinimum": 0},
            "minItems": 1},
        "alpha_deg": {"description": "gust angle of attack α0, deg (non-zero, |α0| ≤ 20)",
                      "type": "number"},
    },
    "additionalProperties": False,
}
RESPONSE_SCHEMA: dict[str, Any] = {
    "title": "the response node's answer",
    "type": "object",
    "properties": {
        "accepted": {"type": "boolean", "description": "the sweep started"},
        "sweep_id": {"type": "string",
                     "description": "its id (empty when refused); the verdict comes on "
                                    "/launchdiv/divergence/status as "
                                    "launchdiv/divergence/sweep/<sweep_id>"},
        "reason": {"type": "string",
                   "description": "why the node refused (empty when accepted); one starting "
                                  "'not ready: ' may be tried again"},
    },
    "required": ["accepted", "sweep_id", "reason"],
}


def foxglove_name(name: str) -> str:
    """The Foxglove parameter name of the response node's parameter ``name``."""
    return PARAMETER_PREFIX + name


def ros_name(name: str) -> str | None:
    """The response node's parameter behind the Foxglove name ``name``; None when not served."""
    if not name.startswith(PARAMETER_PREFIX):
        return None
    bare = name[len(PARAMETER_PREFIX):]
    return bare if bare in SERVED else None


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def parse_start_request(payload: bytes) -> dict[str, Any]:
    """The sweep values of a start request: a JSON object with ``lambda_values`` (a list of
    numbers, N) and ``alpha_deg`` (a number, deg), each optional (absent or null: the node keeps
    its value); an empty payload is ``{}``. InputError naming the field, the value and the rule.
    The ranges are the node's to check (its reason comes back in the reply)."""
    try:
        text = bytes(payload).decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"request = <{len(payload)} bytes>: must be UTF-8 JSON ({err.reason} "
                         f"at byte {err.start})") from None
    if not text.strip():
        return {}
    try:
        document = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"request = {shown_value(text)}: must be a JSON object ({err.msg} at "
                         f"character {err.pos})") from None
    except RecursionError:  # arrays nested deeper than the parser goes
        raise InputError(f"request = {shown_value(text)}: must be a JSON object "
                         '{"lambda_values": [N, ...], "alpha_deg": deg} (nested too deep)') \
            from None
    if not isinstance(document, dict):
        raise InputError(f"request = {shown_value(text)}: must be a JSON object "
                         '{"lambda_values": [N, ...], "alpha_deg": deg}')
    unknown = sorted(set(document) - set(START_FIELDS))
    if unknown:
        raise InputError(f"request.{printable(unknown[0], 60)} = "
                         f"{shown_value(document[unknown[0]])}: not a field (the fields: "
                         f"{', '.join(START_FIELDS)})")
    lambdas, alpha = document.get("lambda_values"), document.get("alpha_deg")
    if lambdas is not None and not (isinstance(lambdas, list) and
                                    all(_is_number(v) for v in lambdas)):
        raise InputError(f"lambda_values = {shown_value(lambdas)}: must be a list of numbers "
                         "(λ, N)")
    if alpha is not None and not _is_number(alpha):
        raise InputError(f"alpha_deg = {shown_value(alpha)}: must be a number (α0, deg)")
    try:
        return sweep_values(lambdas, alpha)
    except OverflowError:
        raise InputError(f"request = {shown_value(text)}: a number is beyond a double") from None


def _refused_reply(reason: str) -> StartReply:
    return StartReply(False, "", reason)


class GroundStation:
    """The start service and the parameters of ``node``'s graph (its namespace) on ``bridge``
    (a FoxgloveBridge started with ``ground_station``). ``node`` must be spun by another thread
    (the live bridge's executor). Counts: ``calls`` (service calls answered), ``malformed``
    (error replies to requests that were not a start request)."""

    def __init__(self, bridge: FoxgloveBridge, node: Any, *,
                 timeout_s: float = CALL_TIMEOUT_S) -> None:
        self.bridge = bridge
        self.node = node
        self.requests = ResponseNodeRequests(node, timeout_s=timeout_s)
        self.calls = 0
        self.malformed = 0
        self._lock = threading.Lock()  # one request at a time: a set and its start stay together
        self._count_lock = threading.Lock()  # the service runs on several SDK threads at once
        self._closed = False
        bridge.serve(services=[self.service()], parameters=self)

    # -- the service -------------------------------------------------------------------------
    def service(self) -> Any:
        """The start service as the SDK takes it."""
        import foxglove
        from foxglove.websocket import MessageSchema, Service, ServiceSchema

        def schema(name: str, body: dict[str, Any]) -> Any:
            return MessageSchema(encoding=SERVICE_ENCODING, schema=foxglove.Schema(
                name=name, encoding="jsonschema", data=json.dumps(body).encode()))

        return Service(SERVICE_NAME, schema=ServiceSchema(
            SERVICE_TYPE, request=schema(f"{SERVICE_TYPE}_Request", REQUEST_SCHEMA),
            response=schema(f"{SERVICE_TYPE}_Response", RESPONSE_SCHEMA)),
            handler=self._on_start)

    def _on_start(self, request: Any) -> bytes:
        # An exception raised here is the SDK's error reply to the client, nothing more.
        log = self.node.get_logger()
        if self._closed:
            raise RuntimeError("the bridge is stopping")
        begun = time.monotonic()
        try:
            values = parse_start_request(bytes(request.payload))
        except InputError as err:
            with self._count_lock:
                self.malformed += 1
            log.warning(f"ground station: {SERVICE_NAME}: refused a malformed request: {err}")
            raise
        if not self._lock.acquire(timeout=QUEUE_TIMEOUT_S):
            raise RuntimeError(f"busy: the previous request did not end within "
                               f"{QUEUE_TIMEOUT_S:g} s")
        try:
            reply = self.start(values)
            with self._count_lock:
                self.calls += 1
        except Exception as err:  # a bug or a ROS failure: an error reply, the bridge goes on
            log.error(f"ground station: {SERVICE_NAME}: {type(err).__name__}: {err}")
            raise RuntimeError(f"internal error: {type(err).__name__}: {err}") from None
        finally:
            self._lock.release()
        took = (time.monotonic() - begun) * 1e3
        if reply.accepted:
            log.info(f"ground station: started {reply.sweep_id} ({took:.0f} ms)")
        else:
            log.warning(f"ground station: start refused: {reply.reason} ({took:.0f} ms)")
        return json.dumps({"accepted": reply.accepted, "sweep_id": reply.sweep_id,
                           "reason": reply.reason}).encode()

    def start(self, values: dict[str, Any]) -> StartReply:
        """Set ``values`` (the node's parameter names; all or none), then start; a refused start
        puts the previous values back. The node's answer, or why there was none."""
        previous: dict[str, NodeParameter] = {}
        if values:
            try:
                previous = self.requests.get_parameters(list(values))
                results = self.requests.set_parameters(
                    values, atomic=True, types={n: p.type for n, p in previous.items()})
            except (SweepRefusedError, TypeError) as err:
                return _refused_reply(str(err))
            if not results[0].accepted:
                return _refused_reply(results[0].reason)
        try:
            reply = self.requests.start()
        except SweepRefusedError as err:
            reply = _refused_reply(str(err))
        if not reply.accepted and previous:
            self._restore(previous)
        return reply

    def _restore(self, previous: dict[str, NodeParameter]) -> None:
        try:
            results = self.requests.set_parameters(
                {n: p.value for n, p in previous.items()}, atomic=True,
                types={n: p.type for n, p in previous.items()})
            if results[0].accepted:
                return
            why = results[0].reason
        except (SweepRefusedError, TypeError) as err:
            why = str(err)
        self.node.get_logger().warning(f"ground station: the start was refused and "
                                       f"{', '.join(previous)} could not be put back: {why}")

    # -- the parameters ----------------------------------------------------------------------
    def _to_foxglove(self, parameter: NodeParameter) -> Any:
        from foxglove.websocket import Parameter, ParameterType
        from rcl_interfaces.msg import ParameterType as RosType

        value = parameter.value
        hint = None
        if parameter.type == RosType.PARAMETER_DOUBLE:
            hint = ParameterType.Float64
        elif parameter.type == RosType.PARAMETER_DOUBLE_ARRAY:
            hint = ParameterType.Float64Array
        return Parameter(foxglove_name(parameter.name), value=value, type=hint)

    def _say(self, message: str) -> None:
        self.node.get_logger().warning(f"ground station: {message}")
        self.bridge.publish_status(message, "warning", STATUS_ID)

    def get_parameters(self, names: list[str]) -> list[Any]:
        """The served parameters among ``names`` (Foxglove names; [] asks for every one) as the
        node holds them; names not served are left out. Never raises; answers within
        :data:`PARAMETER_TIMEOUT_S`."""
        wanted = list(SERVED) if not names else [n for n in map(ros_name, names) if n]
        if self._closed or not wanted:
            return []
        try:
            if not self.requests.ready():
                return []  # no response node (yet): a client's connect must not wait for one
            found = self.requests.get_parameters(wanted, timeout_s=PARAMETER_TIMEOUT_S)
            return [self._to_foxglove(p) for p in found.values()]
        except Exception as err:  # the SDK's connection thread must get an answer
            self._say(f"parameters not read: {type(err).__name__}: {err}")
            return []

    def set_parameters(self, parameters: list[Any]) -> list[Any]:
        """Set the served ones among ``parameters`` through the node (all or none); the node's
        values afterwards. A refusal answers the unchanged values and says the node's reason
        in a status message. Never raises; answers within :data:`PARAMETER_TIMEOUT_S`."""
        if self._closed:
            return []
        deadline = time.monotonic() + PARAMETER_TIMEOUT_S
        if not self._lock.acquire(timeout=PARAMETER_TIMEOUT_S):
            self._say(f"parameters not set: another request still runs after "
                      f"{PARAMETER_TIMEOUT_S:g} s; set them again")
            return []
        try:
            return self._set(parameters, deadline)
        except Exception as err:  # the SDK's connection thread must get an answer
            self._say(f"parameters not set: {type(err).__name__}: {err}")
            return []
        finally:
            self._lock.release()

    def _set(self, parameters: list[Any], deadline: float) -> list[Any]:
        def left() -> float:
            return max(deadline - time.monotonic(), 0.0)

        wanted: dict[str, Any] = {}
        unserved: list[str] = []
        for parameter in parameters:
            name = ros_name(parameter.name)
            value = parameter.get_value()
            if name is None:
                unserved.append(f"{printable(parameter.name, 60)} = {shown_value(value)}")
            elif value is None:
                self._say(f"{parameter.name}: cannot be unset")
            else:
                wanted[name] = value
        if unserved:  # one status for them all: a client's status queue is not unbounded
            more = f" and {len(unserved) - 3} more" if len(unserved) > 3 else ""
            self._say(f"{'; '.join(unserved[:3])}{more}: not a parameter of this bridge (it "
                      f"serves {PARAMETER_PREFIX}<name> for {', '.join(SERVED)})")
        if not wanted:
            return []
        if not self.requests.ready():  # discovery takes seconds: not on this thread
            self._say(f"parameters not set: no {self.requests.response_node} answers")
            return []
        try:
            current = self.requests.get_parameters(list(wanted), timeout_s=left())
        except SweepRefusedError as err:
            self._say(f"parameters not set: {err}")
            return []
        try:
            results = self.requests.set_parameters(
                wanted, atomic=True, types={n: p.type for n, p in current.items()},
                timeout_s=left())
        except (SweepRefusedError, TypeError) as err:
            self._say(f"{RESPONSE.name}: not set: {err}")
            return [self._to_foxglove(p) for p in current.values()]
        if not results[0].accepted:
            self._say(f"{RESPONSE.name} refused {', '.join(map(foxglove_name, wanted))}: "
                      f"{results[0].reason}")
            return [self._to_foxglove(p) for p in current.values()]
        try:
            actual = self.requests.get_parameters(list(wanted), timeout_s=left())
        except SweepRefusedError as err:  # set, but not read back: the client reads again
            self._say(f"{', '.join(map(foxglove_name, wanted))}: set, not read back: {err}")
            return []
        return [self._to_foxglove(p) for p in actual.values()]

    def close(self) -> None:
        """Answer no more requests (the bridge is stopping); in-flight ones end within their
        bound."""
        self._closed = True
