"""What every test shares: the ROS environment of the run and an rclpy context on its own domain.

The ROS run-time settings (AMENT_PREFIX_PATH, RMW_IMPLEMENTATION) and localhost-only discovery
are set once, here, for the whole test process, before any test runs: an rclpy context reads them
when it is created, so no test changes the environment on its own. Each test that needs ROS takes
the ``ros_context`` fixture (a context on this process's domain, shut down after the module's
tests) or, for a graph of its own, a domain from ``dds.fresh_domain()``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper modules beside the tests

from dds import PROCESS_DOMAIN, fresh_domain, isolated_env

from launchdiv_ros.interfaces import rosenv

ROOT = Path(__file__).resolve().parent.parent


def pytest_configure(config: pytest.Config) -> None:
    rosenv.prepare()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)


@dataclass
class RosContext:
    """An rclpy context on its own domain, and the environment of a child on the same one."""

    context: Any
    domain: int
    env: dict[str, str]


@pytest.fixture(scope="module")
def ros_context() -> Iterator[RosContext]:
    """An rclpy context on this process's domain for the tests of one module (shut down after
    them); nodes the tests start as processes join it through ros_helpers.node_process."""
    import rclpy

    domain = PROCESS_DOMAIN
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        yield RosContext(context, domain, isolated_env(domain))
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope="module")
def context(ros_context: RosContext) -> Any:
    """The rclpy context of :func:`ros_context`."""
    return ros_context.context


@pytest.fixture
def launchdiv_domain_id() -> int:
    """The plugin's graph domain from this suite's one allocator (test/dds.py)."""
    return fresh_domain()
