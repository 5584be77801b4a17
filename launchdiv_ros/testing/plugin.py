"""The launchdiv pytest plugin (entry point ``pytest11: launchdiv``): a graph per test.

Fixtures:

- ``launchdiv_graph``: a :class:`~launchdiv_ros.testing.client.LaunchdivGraph` of
  ``launchdiv_vehicle`` in ``launchdiv_domain_id``, recording to ``<tmp_path>/bag``; its
  ``sweep(lambdas, alpha_deg)`` returns the monitor's verdict, ``stop()`` (also at teardown) the
  finished bag.
- ``launchdiv_vehicle``: the vehicle file (default the sample vehicle); override it in a
  conftest.py to test your own.
- ``launchdiv_domain_id``: the graph's ROS domain (default $LAUNCHDIV_TEST_DOMAIN_ID, else one
  derived from the process id and a counter in 150…229, a new one per graph: a node stopped by one
  test lingers in its domain for its lease); override it to use your own allocator.

Nothing here imports ROS until a fixture is used, so the plugin costs nothing to other tests.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

_FIRST, _COUNT = 150, 80
_counter = itertools.count()


def _next_domain() -> int:
    given = os.environ.get("LAUNCHDIV_TEST_DOMAIN_ID", "").strip()
    if given:
        return int(given)
    return _FIRST + ((os.getpid() * 13) + next(_counter)) % _COUNT


@pytest.fixture
def launchdiv_domain_id() -> int:
    """The ROS domain of the test's graph (see the module docstring)."""
    return _next_domain()


@pytest.fixture
def launchdiv_vehicle() -> str:
    """The vehicle file the graph analyses: the sample vehicle unless overridden."""
    from importlib.resources import files

    return str(files("launchdiv_ros") / "data" / "sample_vehicle.yaml")


@pytest.fixture
def launchdiv_graph(tmp_path: Path, launchdiv_domain_id: int,
                    launchdiv_vehicle: str) -> Iterator[Any]:
    """A running launchdiv graph for one test, stopped (its bag finished) at teardown."""
    # Localhost discovery for this process's own client context too: the graph stays on the
    # machine whatever the caller's environment says.
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    from launchdiv_ros.testing.client import LaunchdivGraph

    graph = LaunchdivGraph(launchdiv_vehicle, tmp_path / "bag", domain_id=launchdiv_domain_id)
    try:
        yield graph
    finally:
        graph.stop()
