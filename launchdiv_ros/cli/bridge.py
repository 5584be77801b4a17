"""``launchdiv bridge``: serve a running graph to Foxglove clients, its ground station too.

``launchdiv bridge [--foxglove PORT] [--host H] [--namespace NS]``.

For a graph started some other way (the launch file, nodes run by hand): the live bridge alone,
every /launchdiv topic over the Foxglove WebSocket protocol until Ctrl-C, with the ground
station (a service that starts a sweep, the response node's parameters). ``launchdiv run
--foxglove`` starts the same bridge with its own graph.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from launchdiv_ros.interfaces import topics
from launchdiv_ros.runtime.foxglove import DEFAULT_PORT, add_arguments


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("bridge", help="serve a running graph's topics to Foxglove clients",
                              description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("--namespace", default="", metavar="NS",
                   help="ROS namespace of the graph, e.g. /vehicle_a (default: the root)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.runtime.foxglove.live import LiveBridgeThread

    port = DEFAULT_PORT if args.foxglove is None else args.foxglove
    live = LiveBridgeThread(host=args.host, port=port,
                            namespace=topics.check_namespace(args.namespace))
    print(f"launchdiv: bridge: foxglove on ws://{args.host}:{live.start()} (Ctrl-C stops it)",
          file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 130
    finally:
        live.stop()
