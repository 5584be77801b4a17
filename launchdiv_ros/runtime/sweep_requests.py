"""A sweep by request, over ROS: the response node's parameter and start services, one rule.

The protocol (docs/interfaces.md, "A sweep by request"): set the response node's parameters with its
standard parameter services (rcl_interfaces ``set_parameters``, or ``set_parameters_atomically``
when a refusal must leave every value as it was), read them with ``get_parameters``, call its
``start`` (std_srvs/Trigger), which answers the sweep id or says why it refuses; a refusal whose
reason starts with ``topics.START_NOT_READY`` only waits for the graph (its inputs, its readers)
and may be tried again. Service names are relative: the response node of the caller's namespace.

Two callers share it: :class:`launchdiv_ros.testing.GraphClient`, which spins its own executor
while it waits (``spin``), and the ground-station side of the Foxglove bridge, whose node the
bridge's executor thread spins (no ``spin``: it waits on the future). Every wait is bounded.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.interfaces import topics
from launchdiv_ros.nodes.registry import RESPONSE

CALL_TIMEOUT_S = 10.0  # longest wait for one service answer (its server discovered first), s
READY_TIMEOUT_S = 60.0  # longest wait for the graph to accept a sweep (inputs, readers), s
RETRY_PERIOD_S = 0.1  # pause between two starts refused as "not ready", s
_POLL_S = 0.02  # how often a wait without an executor of its own looks again, s

# relative names: the response node of the caller's namespace
SET_PARAMETERS_SERVICE = f"{RESPONSE.name}/set_parameters"
SET_PARAMETERS_ATOMICALLY_SERVICE = f"{RESPONSE.name}/set_parameters_atomically"
GET_PARAMETERS_SERVICE = f"{RESPONSE.name}/get_parameters"
START_SERVICE = f"{RESPONSE.name}/start"


class SweepRefusedError(InputError):
    """The response node refused a sweep or a parameter, or did not answer: one line, why."""


@dataclass(frozen=True)
class StartReply:
    """The response node's answer to ``start``: the sweep id when accepted, else its reason."""

    accepted: bool
    sweep_id: str
    reason: str

    @property
    def waiting(self) -> bool:
        """Refused only because the graph is not ready yet (worth trying again)."""
        return not self.accepted and self.reason.startswith(topics.START_NOT_READY)


@dataclass(frozen=True)
class SetResult:
    """One parameter set: the node accepted it, or refused it with ``reason``."""

    name: str
    value: Any
    accepted: bool
    reason: str

    def describe(self) -> str:
        """``name = value: reason`` on one line."""
        return f"{self.name} = {self.value!r}: {self.reason}"


@dataclass(frozen=True)
class NodeParameter:
    """A parameter as the node holds it: its ROS type (rcl_interfaces ParameterType) and value
    (a Python bool, int, float, str or list of them)."""

    name: str
    type: int
    value: Any


def sweep_values(lambda_values: Sequence[float] | None = None,
                 alpha_deg: float | None = None) -> dict[str, Any]:
    """The sweep's parameters as the node declares them: ``lambda_values`` (N) a list of floats,
    ``alpha_deg`` (deg) a float; a None is left out (the node keeps its value)."""
    values: dict[str, Any] = {}
    if lambda_values is not None:
        values["lambda_values"] = [float(v) for v in lambda_values]
    if alpha_deg is not None:
        values["alpha_deg"] = float(alpha_deg)
    return values


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def parameter_message(name: str, value: Any, type_code: int | None = None) -> Any:
    """The rcl_interfaces/msg/Parameter setting ``name`` to ``value``.

    ``type_code`` (an rcl_interfaces ParameterType constant, the type the node declared): the
    value is given that type, an integer (or a list of them) widened to a double (array) where the
    node holds one, since a JSON client cannot tell 30000 from 30000.0; TypeError naming the
    parameter, the value and the type otherwise. None: a list of numbers is a double array, any
    other value the type rclpy infers."""
    from rclpy.parameter import Parameter

    if type_code is None:
        if isinstance(value, list | tuple) and value and all(_is_number(v) for v in value):
            return Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                             [float(v) for v in value]).to_parameter_msg()
        return Parameter(name, value=value).to_parameter_msg()
    kind = Parameter.Type(type_code)
    try:
        if kind == Parameter.Type.DOUBLE and _is_number(value):
            value = float(value)
        elif kind == Parameter.Type.DOUBLE_ARRAY and isinstance(value, list | tuple) and \
                all(_is_number(v) for v in value):
            value = [float(v) for v in value]
        elif isinstance(value, tuple):
            value = list(value)
        return Parameter(name, kind, value).to_parameter_msg()
    except (TypeError, ValueError, OverflowError):
        wanted = kind.name.lower().replace("_", " ")
        raise TypeError(f"{name} = {value!r}: must be a {wanted} (the node's type)") from None


def python_value(message: Any) -> Any:
    """The value of an rcl_interfaces/msg/ParameterValue as Python (arrays as lists; None when
    the node has no such parameter)."""
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(message)


class ResponseNodeRequests:
    """The response node's services from ``node`` (relative names: the node's namespace).

    ``spin(timeout_s)``: spins the executor of ``node`` while a call waits (a caller that owns
    its executor); None: another thread spins it and a call waits on the future. Every call
    waits at most ``timeout_s`` (discovery of the service included); past that, or when the
    service is not there, SweepRefusedError says which service and how long.
    """

    def __init__(self, node: Any, *, spin: Callable[[float], None] | None = None,
                 timeout_s: float = CALL_TIMEOUT_S) -> None:
        from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
        from std_srvs.srv import Trigger

        self.node = node
        self.timeout_s = float(timeout_s)
        self._spin = spin
        self._set = node.create_client(SetParameters, SET_PARAMETERS_SERVICE)
        self._set_atomically = node.create_client(SetParametersAtomically,
                                                  SET_PARAMETERS_ATOMICALLY_SERVICE)
        self._get = node.create_client(GetParameters, GET_PARAMETERS_SERVICE)
        self._start = node.create_client(Trigger, START_SERVICE)

    @property
    def response_node(self) -> str:
        """The fully qualified name of the response node these calls reach (its namespace is
        the caller's), as /parameter_events names it."""
        namespace = self.node.get_namespace().rstrip("/")
        return f"{namespace}/{RESPONSE.name}"

    def ready(self) -> bool:
        """The response node's parameter and start services are discovered (no wait)."""
        return all(client.service_is_ready() for client in
                   (self._get, self._set, self._set_atomically, self._start))

    def pause(self, seconds: float) -> None:
        """Wait ``seconds`` (s), spinning when this caller owns its executor."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            if self._spin is not None:
                self._spin(min(0.05, left))
            else:
                time.sleep(min(_POLL_S, left))

    def _wait_until(self, done: Callable[[], bool], deadline: float) -> bool:
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.pause(min(_POLL_S, left))
        return True

    def call(self, client: Any, request: Any, timeout_s: float | None = None) -> Any:
        """One service call, its answer; SweepRefusedError when the service is not available or
        does not answer within ``timeout_s`` (s; default the instance's)."""
        timeout = self.timeout_s if timeout_s is None else float(timeout_s)
        deadline = time.monotonic() + timeout
        service = self.node.resolve_service_name(client.srv_name)  # say where it looked
        if not self._wait_until(client.service_is_ready, deadline):
            raise SweepRefusedError(f"service {service}: not available after {timeout:g} s")
        future = client.call_async(request)
        if self._spin is None:
            # another thread's executor completes the future: sleep on an event, not a poll
            finished = threading.Event()
            future.add_done_callback(lambda _future: finished.set())
            while not future.done() and (left := deadline - time.monotonic()) > 0:
                finished.wait(min(0.1, left))
            done = future.done()
        else:
            done = self._wait_until(future.done, deadline)
        if not done:
            client.remove_pending_request(future)
            raise SweepRefusedError(f"service {service}: no answer within {timeout:g} s")
        return future.result()

    def get_parameters(self, names: Sequence[str], *,
                       timeout_s: float | None = None) -> dict[str, NodeParameter]:
        """The node's current values of ``names`` (a name it does not declare is left out);
        ``timeout_s``: this call's bound (default the instance's)."""
        from rcl_interfaces.msg import ParameterType
        from rcl_interfaces.srv import GetParameters

        answer = self.call(self._get, GetParameters.Request(names=list(names)), timeout_s)
        return {name: NodeParameter(name, int(value.type), python_value(value))
                for name, value in zip(names, answer.values, strict=True)
                if value.type != ParameterType.PARAMETER_NOT_SET}

    def set_parameters(self, values: Mapping[str, Any], *, atomic: bool = False,
                       types: Mapping[str, int] | None = None,
                       timeout_s: float | None = None) -> list[SetResult]:
        """Set ``values`` (name → value; ``types``: the node's type of each, see
        :func:`parameter_message`); one result per parameter. ``atomic``: all or none (one
        refusal leaves every value as it was, and each result carries that reason).
        ``timeout_s``: this call's bound (default the instance's)."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically

        kinds = types or {}
        parameters = [parameter_message(name, value, kinds.get(name))
                      for name, value in values.items()]
        if atomic:
            answer = self.call(self._set_atomically,
                               SetParametersAtomically.Request(parameters=parameters), timeout_s)
            result = answer.result
            return [SetResult(name, value, bool(result.successful), str(result.reason))
                    for name, value in values.items()]
        answer = self.call(self._set, SetParameters.Request(parameters=parameters), timeout_s)
        return [SetResult(name, value, bool(result.successful), str(result.reason))
                for (name, value), result in zip(values.items(), answer.results, strict=True)]

    def start(self) -> StartReply:
        """Call ``start`` once: accepted with the sweep id, or refused with the node's reason."""
        from std_srvs.srv import Trigger

        answer = self.call(self._start, Trigger.Request())
        if answer.success:
            return StartReply(True, str(answer.message), "")
        return StartReply(False, "", str(answer.message))

    def start_when_ready(self, ready_timeout_s: float = READY_TIMEOUT_S) -> str:
        """Call ``start`` until the graph accepts (a refusal that only waits for the graph is
        tried again until ``ready_timeout_s``, s); the sweep id. Any other refusal is a
        SweepRefusedError with the node's reason."""
        deadline = time.monotonic() + ready_timeout_s
        while True:
            reply = self.start()
            if reply.accepted:
                return reply.sweep_id
            if not reply.waiting or time.monotonic() > deadline:
                raise SweepRefusedError(f"start refused: {reply.reason}")
            self.pause(RETRY_PERIOD_S)
