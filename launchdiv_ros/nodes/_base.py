"""Shared pieces of the launchdiv nodes: parameter descriptors, the vehicle path, a main loop.

Importing this module imports rclpy; node mains call :func:`launchdiv_ros.rosenv.prepare` first
(through :func:`run_node`), and the ``python -m`` entry points do so before importing it.
"""

from __future__ import annotations

import importlib.resources
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

from launchdiv_ros import rosenv
from launchdiv_ros.core.errors import InputError

rosenv.prepare()

import rclpy  # noqa: E402
from rcl_interfaces.msg import (  # noqa: E402
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

SAMPLE_VEHICLE = "sample_vehicle.yaml"
# A subscriber of a 10 kHz stream that wakes once per message pays the executor's wait-set round
# trip (and FastDDS's per-wake-up signalling) on every sample: ~80 µs of CPU a message, measured.
# Draining, then sleeping this long before handing back to the executor, lets ~50 samples queue
# per wake-up (~21 µs a message). The QoS depth (topics.STATE_DEPTH) holds far more than one
# batch, so nothing is dropped; other callbacks wait at most this long.
BATCH_WAIT_S = 0.005


def drain_subscription(subscription: Any, consume: Callable[[Any, Any], None],
                       limit: int) -> None:
    """Take what is already queued on a raw subscription, then let the next batch queue up.

    Called from the subscription's callback, after it has handled the message it was given:
    ``consume(data, info)`` gets each further serialized message (bytes) and its message info,
    up to ``limit``; a full ``limit`` means a backlog, so it returns to the executor at once,
    else it sleeps BATCH_WAIT_S.
    """
    import time

    handle, msg_type = subscription.handle, subscription.msg_type
    try:
        with handle:
            take = handle.take_message
            for _ in range(limit):
                taken = take(msg_type, True)
                if taken is None:
                    break
                consume(taken[0], taken[1])
            else:
                return  # a backlog: back to the executor at once, more is queued
    except RuntimeError:
        return  # the context is shutting down (SIGINT while draining a backlog)
    time.sleep(BATCH_WAIT_S)


def sample_vehicle_path() -> str:
    """The sample vehicle shipped with the package (launchdiv_ros/data/sample_vehicle.yaml)."""
    return str(importlib.resources.files("launchdiv_ros") / "data" / SAMPLE_VEHICLE)


def vehicle_path(config: str) -> str:
    """The vehicle file a node loads: its ``config`` parameter, or the sample when empty."""
    return config if config else sample_vehicle_path()


def descriptor(
    description: str,
    *,
    kind: int,
    read_only: bool = False,
    float_range: tuple[float, float] | None = None,
    int_range: tuple[int, int] | None = None,
    constraints: str = "",
) -> ParameterDescriptor:
    """A ParameterDescriptor with its type fixed, optional range and read-only flag.

    rclpy itself refuses a set outside the range (or of another type, or of a read-only
    parameter) with a reason, before any node callback runs.
    """
    desc = ParameterDescriptor(
        description=description,
        type=kind,
        read_only=read_only,
        additional_constraints=constraints,
    )
    if float_range is not None:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(float_range[0]), to_value=float(float_range[1]))
        ]
    if int_range is not None:
        low, high = int(int_range[0]), int(int_range[1])
        desc.integer_range = [IntegerRange(from_value=low, to_value=high)]
    return desc


DOUBLE = ParameterType.PARAMETER_DOUBLE
INTEGER = ParameterType.PARAMETER_INTEGER
STRING = ParameterType.PARAMETER_STRING
BOOL = ParameterType.PARAMETER_BOOL
DOUBLE_ARRAY = ParameterType.PARAMETER_DOUBLE_ARRAY


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Init rclpy (SIGINT and SIGTERM shut it down), spin the node, clean up; exit code.

    ``args`` are the process arguments (``--ros-args …`` included); None means sys.argv.
    A node whose construction raises InputError (bad vehicle file, bad parameter override)
    logs one line and exits 2.
    """
    from rclpy.exceptions import InvalidParameterValueException, ParameterException

    from launchdiv_ros.core.errors import InputError

    rosenv.prepare()
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node: Node | None = None
    code = 0
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except InputError as err:
        print(f"launchdiv node: {err.kind}: {err}", file=sys.stderr)
        code = 2
    except (InvalidParameterValueException, ParameterException) as err:
        print(f"launchdiv node: parameter error: {err}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def parameter_value(node: Node, name: str) -> Any:
    """The current value of a declared parameter."""
    return node.get_parameter(name).value


FROM_VEHICLE = "NaN, [] or 0 in a params file: from the vehicle file"


def is_unset(value: Any) -> bool:
    """True for the "from the vehicle file" markers: None (an empty YAML list parses to an
    unset parameter), NaN, an empty list, 0 for a count, or a list holding only NaN."""
    if value is None:
        return True
    if isinstance(value, bool):
        return False
    if isinstance(value, float):
        return math.isnan(value)
    if isinstance(value, int):
        return value == 0
    if isinstance(value, str):
        return False
    try:
        items = list(value)
    except TypeError:
        return False
    return not items or all(isinstance(v, float) and math.isnan(v) for v in items)


def declare_from_vehicle(node: Node, name: str, vehicle_value: Any,
                         description: ParameterDescriptor) -> Any:
    """Declare ``name`` defaulting to the vehicle file's value; its value after declaration.

    A params-file or constructor override holding an unset marker (:func:`is_unset`) is dropped
    before the declaration, so the parameter takes ``vehicle_value`` and the descriptor's range
    still refuses any explicit out-of-range override. The resolved value is logged.
    """
    # rclpy offers no public way to see an override before declaring; an unset marker must not
    # reach the range check (NaN is in no range), so it is removed here.
    overrides = node._parameter_overrides
    override = overrides.get(name)
    from_vehicle = override is None or is_unset(override.value)
    if override is not None and from_vehicle:
        del overrides[name]
    description.description += f"; {FROM_VEHICLE}"
    value = node.declare_parameter(name, vehicle_value, description).value
    source = "the vehicle file" if from_vehicle else "an override"
    shown = value if isinstance(value, (bool, int, float, str)) else list(value)
    node.get_logger().info(f"{name} = {shown} (from {source})")
    return value


class ResolveOnChange:
    """Re-solve a node's published result when some of its parameters change.

    The solve runs in the set-parameters callback, before the change is accepted, so a value the
    solver refuses (an InputError) is refused with its reason and the node keeps its result;
    once the parameters are set, ``commit(result)`` takes and publishes the new one.
    ``solve(wanted)`` gets the changed parameters by name.
    """

    def __init__(self, node: Node, names: set[str], solve: Callable[[dict[str, Any]], Any],
                 commit: Callable[[Any], None]) -> None:
        self._names, self._solve, self._commit = names, solve, commit
        self._pending: Any = None
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _validate(self, parameters: Sequence[Any]) -> SetParametersResult:
        wanted = {p.name: p.value for p in parameters if p.name in self._names}
        if not wanted:
            return SetParametersResult(successful=True)
        try:
            self._pending = self._solve(wanted)
        except InputError as err:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: Sequence[Any]) -> None:
        if self._pending is not None:
            result, self._pending = self._pending, None
            self._commit(result)

