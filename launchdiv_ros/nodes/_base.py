"""Shared pieces of the launchdiv nodes: parameter descriptors, the vehicle path, a main loop.

Importing this module imports rclpy; node mains call :func:`launchdiv_ros.rosenv.prepare` first
(through :func:`run_node`), and the ``python -m`` entry points do so before importing it.
"""

from __future__ import annotations

import importlib.resources
import sys
from collections.abc import Callable, Sequence
from typing import Any

from launchdiv_ros import rosenv

rosenv.prepare()

import rclpy  # noqa: E402
from rcl_interfaces.msg import (  # noqa: E402
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

SAMPLE_VEHICLE = "sample_vehicle.yaml"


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
