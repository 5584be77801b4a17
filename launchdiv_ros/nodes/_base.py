"""Shared pieces of the launchdiv nodes: parameter descriptors, the vehicle path, a main loop.

Importing this module imports rclpy; node mains call :func:`launchdiv_ros.interfaces.rosenv.prepare`
first
(through :func:`run_node`), and the ``python -m`` entry points do so before importing it.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.interfaces import rosenv
from launchdiv_ros.interfaces.rosenv import process_start_time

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
from rclpy.parameter import Parameter  # noqa: E402

SAMPLE_VEHICLE = "sample_vehicle.yaml"
def graph_key_of(kwargs: dict[str, Any]) -> bytes | None:
    """The graph key of a node: a ``graph_key`` keyword (removed from ``kwargs``: the in-process
    graph passes it) or $LAUNCHDIV_GRAPH_KEY; None when neither is set (no authentication).
    A malformed key in the environment is an InputError."""
    from launchdiv_ros.interfaces import auth

    if "graph_key" in kwargs:
        return kwargs.pop("graph_key")
    try:
        return auth.key_from_environment()
    except ValueError as err:
        raise InputError(str(err)) from None


# Longest wait, at shutdown, for the readers a node must reach (discovery included), s. Fast DDS
# participant discovery between processes started together takes up to ~5 s on one machine.
FLUSH_TIMEOUT_S = 10.0


def declare_flush_readers(node: Node) -> tuple[str, ...]:
    """The read-only ``flush_readers`` parameter of every graph node: the node names (in its
    namespace) that must have received what it published before it goes (the recorder, the live
    bridge); empty: none waited for."""
    names = node.declare_parameter(
        "flush_readers", Parameter.Type.STRING_ARRAY,
        descriptor("node names that must have received every message this node published "
                   "before it shuts down (it waits, bounded, for their match and "
                   "acknowledgement)", kind=STRING_ARRAY, read_only=True)).value
    return tuple(name for name in (names or ()) if name)


def flush_to(node: Node, publishers: Sequence[Any], readers: Sequence[str],
             timeout_s: float = FLUSH_TIMEOUT_S) -> list[str]:
    """Wait (bounded by ``timeout_s`` in all) until each publisher is matched with a subscription
    of every node in ``readers`` and every matched reliable reader acknowledged its messages, so
    a node stopping never takes data its recorder has not received (a reader that matches late
    gets the transient-local history on matching). Returns what was still missing, in words."""
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout_s
    namespace = node.get_namespace()
    missing: list[str] = []
    for publisher in publishers:
        if publisher is None:
            continue
        topic = publisher.topic_name
        waiting: list[str] = []
        with contextlib.suppress(Exception):  # a context shut down: nothing left to wait for
            while True:
                listed = [info.node_name for info in node.get_subscriptions_info_by_topic(topic)
                          if info.node_namespace == namespace]
                waiting = [name for name in readers if name not in listed]
                if not waiting and publisher.get_subscription_count() >= len(listed):
                    break
                if time.monotonic() >= deadline:
                    break
                time.sleep(0.02)
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(seconds=left)):
                waiting.append("acknowledgements")
        if waiting:
            missing.append(f"{topic}: {', '.join(waiting)}")
    return missing


def close_publishers(node: Node, publishers: Sequence[Any]) -> None:
    """At shutdown: refuse (and say) the messages its trust rule still holds unannounced, then
    :func:`flush_to` the node's ``flush_readers``; say what could not be done."""
    graph_auth = getattr(node, "auth", None)
    if graph_auth is not None:
        graph_auth.refuse_held()
    missing = flush_to(node, publishers, getattr(node, "flush_readers", ()))
    if missing:
        with contextlib.suppress(Exception):
            node.get_logger().warning("shutting down before every reader had everything: "
                                      + "; ".join(missing))


PARENT_PID_ENV = "LAUNCHDIV_PARENT_PID"
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent() -> None:
    """In a node started by a launchdiv graph ($LAUNCHDIV_PARENT_PID), ask Linux for a SIGTERM
    when that parent dies (the node then finishes cleanly, the recorder its bag), so a parent
    killed outright leaves no node running. A parent already gone: SIGTERM now."""
    parent = os.environ.get(PARENT_PID_ENV, "")
    if not parent.isdigit() or not sys.platform.startswith("linux"):
        return
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    if os.getppid() != int(parent):
        os.kill(os.getpid(), signal.SIGTERM)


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
STRING_ARRAY = ParameterType.PARAMETER_STRING_ARRAY


def contract_publisher(node: Node, msg_type: Any, topic: str) -> Any:
    """A publisher of contract ``topic`` on its relative name (so the node's namespace moves it)
    with the contract's QoS (interfaces.topics.CONTRACT)."""
    from launchdiv_ros.interfaces import topics

    return node.create_publisher(msg_type, topics.relative(topic), topics.qos_profile(topic))


def steady_timer(node: Node, period_s: float, callback: Callable[[], None]) -> Any:
    """A node timer on the steady clock: heartbeats, stale checks, discovery and flushing keep
    their wall-time pace when the node's clock follows /clock (``use_sim_time``), which stands
    still between sweeps."""
    from launchdiv_ros.interfaces.graph_auth import steady_clock

    return node.create_timer(period_s, callback, clock=steady_clock())


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Init rclpy, spin the node until SIGINT or SIGTERM, then close it and clean up; exit code.

    The signals only set a flag: the node's ``close()`` then runs while the ROS context is still
    valid, so it can wait for its readers to receive what it published (:func:`flush_to`) before
    the node goes. ``args`` are the process arguments (``--ros-args …`` included); None means
    sys.argv. A node whose construction raises InputError (bad vehicle file, bad parameter
    override) logs one line and exits 2.
    """
    from rclpy.exceptions import InvalidParameterValueException, ParameterException
    from rclpy.signals import SignalHandlerOptions

    from launchdiv_ros.core.errors import InputError
    from launchdiv_ros.core.tmm import RootCountError

    imported = time.time()  # the node's module and its imports are loaded by now
    rosenv.prepare()
    rclpy.init(args=list(args) if args is not None else sys.argv,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": 0}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    die_with_parent()
    node: Node | None = None
    code = 0
    try:
        node = factory()
        # Where a node's start-up goes (bench/bench_run.py reads it from the log): process
        # start, its imports done, constructed (a computing node's first result included).
        node.get_logger().info(f"up: process start {process_start_time():.3f}, imports done "
                               f"{imported:.3f}, constructed {time.time():.3f} (epoch s)")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop["signal"] and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except InputError as err:
        print(f"launchdiv node: {err.kind}: {err}", file=sys.stderr)
        code = 2
    except RootCountError as err:  # a structure beyond floating-point resolution
        print(f"launchdiv node: config error: structure: the TMM cannot find the modes: {err}"
              .splitlines()[0], file=sys.stderr)
        code = 2
    except (InvalidParameterValueException, ParameterException) as err:
        print(f"launchdiv node: parameter error: {err}".splitlines()[0], file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stopping = time.time()
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        # The shutdown's share of a run (bench/bench_run.py): the stop asked, the node closed.
        print(f"down: stop {stopping:.3f}, closed {time.time():.3f} (epoch s)", file=sys.stderr,
              flush=True)
    return code


def parameter_value(node: Node, name: str) -> Any:
    """The current value of a declared parameter."""
    return node.get_parameter(name).value


FROM_VEHICLE = "NaN, [] or 0 in a params file: from the vehicle file"


def is_unset(value: Any) -> bool:
    """True for the "from the vehicle file" markers: None (an empty YAML list parses to an
    unset parameter), NaN, an empty list, 0 for a count, an empty string for a choice, or a
    list holding only NaN."""
    if value is None:
        return True
    if isinstance(value, bool):
        return False
    if isinstance(value, float):
        return math.isnan(value)
    if isinstance(value, int):
        return value == 0
    if isinstance(value, str):
        return value == ""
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
    # An unset marker must not reach the range check (NaN is in no range). The override is read
    # through a dynamically typed declaration (public rclpy), then the parameter is declared for
    # good, the override ignored when it is only the marker.
    probe = ParameterDescriptor(dynamic_typing=True)
    override = node.declare_parameter(name, None, probe).value
    node.undeclare_parameter(name)
    from_vehicle = override is None or is_unset(override)
    description.description += f"; {FROM_VEHICLE}"
    value = node.declare_parameter(name, vehicle_value, description,
                                   ignore_override=from_vehicle).value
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

