"""Driving a launchdiv graph from a test: :class:`LaunchdivGraph` (start a graph, run sweeps
request/reply, get its bag) and the pytest plugin (:mod:`launchdiv_ros.testing.plugin`, installed
as the ``launchdiv`` pytest11 entry point: the ``launchdiv_graph`` fixture). See docs/testing.md.
"""

from launchdiv_ros.testing.client import GraphClient, LaunchdivGraph, SweepRefusedError

__all__ = ["GraphClient", "LaunchdivGraph", "SweepRefusedError"]
