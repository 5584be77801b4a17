"""``launchdiv replay BAG [--rate R] [--loop]``: republish a recorded run onto the ROS graph."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any

from launchdiv_ros.cli.common import add_json_flag, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay",
        help="republish a recorded bag at its recorded timing and QoS",
        description="Republish every topic of a rosbag2 MCAP bag (serialized, with a publisher "
        "of the recorded type) at its recorded timing and QoS; latched topics are republished "
        "transient local. Ctrl-C or SIGTERM stops it cleanly. Exit 2 on a bad bag.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or .mcap")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor, × recorded (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end until stopped")
    p.add_argument("--delay", type=float, default=0.5, metavar="S",
                   help="wait S seconds after creating the publishers (subscribers match)")
    p.add_argument("--linger", type=float, default=2.0, metavar="S",
                   help="keep latched topics available S seconds after the end (default 2)")
    p.add_argument("--wait-for", action="append", default=[], metavar="TOPIC",
                   help="before starting, wait until TOPIC has a subscriber (repeatable)")
    p.add_argument("--subscribers", type=int, default=1, metavar="N",
                   help="with --wait-for: wait for N subscribers on each topic (default 1)")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="republish only these topics (default: every topic of the bag)")
    p.add_argument("--wait-timeout", type=float, default=10.0, metavar="S",
                   help="longest wait for --wait-for subscribers, s (default 10; exit 2 after)")
    add_json_flag(p)
    p.add_argument("--namespace", default="", metavar="NS",
                   help="republish under this ROS namespace, e.g. /vehicle_a (default: the root)")
    from launchdiv_ros.runtime.foxglove import add_arguments as add_foxglove_arguments

    add_foxglove_arguments(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.errors import InputError
    from launchdiv_ros.interfaces import rosenv
    from launchdiv_ros.runtime.replay import check_rate, replay_bag

    rosenv.prepare()
    check_rate(args.rate)
    from launchdiv_ros.interfaces.topics import check_namespace

    check_namespace(args.namespace)
    for name in ("delay", "linger", "wait_timeout"):
        value = getattr(args, name)
        if not value >= 0.0:
            flag = name.replace("_", "-")
            raise InputError(f"--{flag} = {value!r}: must be >= 0 s")
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.set()

    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    def announce(profiles: dict[str, Any]) -> None:
        if args.json:
            return
        for topic, qos in profiles.items():
            print(f"replay: {topic}: {qos.reliability}, {qos.durability}, depth {qos.depth}",
                  file=sys.stderr, flush=True)

    # --foxglove: the same bag fed straight to a Foxglove server, at the same pace
    bridge = feeder = None
    if args.foxglove is not None:
        from launchdiv_ros.runtime.foxglove import FoxgloveBridge
        from launchdiv_ros.runtime.foxglove.stream import advertise_bag, stream_bag

        bridge = FoxgloveBridge(host=args.host, port=args.foxglove)
        print(f"replay: foxglove on ws://{args.host}:{bridge.start()}", file=sys.stderr,
              flush=True)
        advertise_bag(bridge, args.bag)
        feeder = threading.Thread(target=lambda: stop.wait(args.delay) or stream_bag(
            bridge, args.bag, rate=args.rate, loop=args.loop, stop=stop), daemon=True)
        feeder.start()
    try:
        stats = replay_bag(args.bag, rate=args.rate, loop=args.loop, start_delay_s=args.delay,
                           linger_s=args.linger, stop=stop, on_ready=announce,
                           wait_for_topics=args.wait_for, wait_timeout_s=args.wait_timeout,
                           min_subscribers=args.subscribers, only_topics=args.topics,
                           namespace=args.namespace)
    finally:
        if bridge is not None:
            if args.loop:
                stop.set()
            feeder.join()  # type: ignore[union-attr]
            bridge.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        rclpy.try_shutdown()
    if args.json:
        print_json({"bag": args.bag, "published": stats.published, "total": stats.total,
                    "passes": stats.passes, "wall_time_s": stats.wall_time_s,
                    "interrupted": stats.interrupted, "skipped": stats.skipped})
    else:
        for topic, why in stats.skipped.items():
            print(f"replay: skipped {topic}: {why}", file=sys.stderr)
        state = "interrupted" if stats.interrupted else "done"
        print(f"replay {state}: {stats.total} messages on {len(stats.published)} topics, "
              f"{stats.passes} pass(es), {stats.wall_time_s:.2f} s")
    return 0
