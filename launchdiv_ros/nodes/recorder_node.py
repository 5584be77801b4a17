"""recorder_node: record every topic under a prefix (default <namespace>/launchdiv) into a rosbag2
MCAP bag.

Every topic of the contract (topics.CONTRACT) under the prefix is subscribed at start, with the
contract's QoS (reliable, transient local: what was published before the recorder matched still
arrives, up to the topic's depth), so no topic depends on discovery timing. Other topics under the
prefix are found by a periodic poll of the ROS graph and subscribed once they have a publisher,
with a QoS compatible with every publisher's offer, as rosbag2 does: reliable only when every
publisher is reliable, transient local only when every publisher is transient local. All
subscriptions are raw (the serialized CDR bytes are written as they arrive, nothing is decoded);
the offered profiles are stored in the channel metadata and in metadata.yaml.

Names: the recorder runs in its graph's namespace and records the topics under it; the bag holds
them under the contract's names (the namespace removed: /a/launchdiv/response/state is written as
/launchdiv/response/state), so every bag reads the same and replays anywhere, and the namespace is
in the bag's custom data (NAMESPACE_KEY). It also writes the static transform world → vehicle on
/tf_static (interfaces.frames), so Foxglove's 3D panel places the markers with no set-up.

The recorder keeps every message, forged ones included: it is the record of what the domain
carried. The graph key (interfaces.auth), when set, is kept in the bag's custom data so the
offline analysis applies the nodes' trust rule.

The bag is flushed (a complete compressed chunk handed to the OS) at least every
``flush_period_s``. SIGINT or SIGTERM: the recorder takes what is still arriving (until nothing
came for DRAIN_QUIET_S, at most DRAIN_LIMIT_S), then finishes the file and writes metadata.yaml.

Parameters (all with descriptors):
    out_dir (string, read-only): the bag directory; default ``rosbag2_<UTC time>`` in the cwd.
    name (string, read-only): file stem of ``<name>_0.mcap``; default the directory name.
    topic_prefix (string, read-only): record topics equal to it or below it (fully qualified;
        empty: <namespace>/launchdiv).
    flush_period_s (double, 0.05..1.0 s): longest time between flushes.
    discovery_period_s (double, 0.05..5.0 s): graph poll period.
    queue_depth (integer, 1..100000, read-only): keep-last depth of every subscription.
    compression (string, read-only): lz4 (default), zstd or none.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from launchdiv_ros.interfaces import rosenv, topics

rosenv.prepare()

import rclpy  # noqa: E402
import rclpy.exceptions  # noqa: E402
from rclpy.event_handler import SubscriptionEventCallbacks  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import (  # noqa: E402
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from launchdiv_ros.bag import BagWriter, QosProfile  # noqa: E402
from launchdiv_ros.core.errors import BagError, InputError  # noqa: E402
from launchdiv_ros.interfaces import auth, frames  # noqa: E402
from launchdiv_ros.interfaces.draining import drain_subscription, take_queued  # noqa: E402
from launchdiv_ros.interfaces.rosenv import process_start_time  # noqa: E402
from launchdiv_ros.nodes._base import (  # noqa: E402
    DOUBLE,
    INTEGER,
    STRING,
    descriptor,
    die_with_parent,
    graph_key_of,
    steady_timer,
)

NODE_NAME = "recorder"
NAMESPACE_KEY = "launchdiv.namespace"  # bag custom data: the graph's namespace ("/" the root)
DRAIN_QUIET_S = 0.2
DRAIN_LIMIT_S = 3.0
# A callback drains what is queued, up to this many messages, so the executor's per-callback
# cost is paid once per burst rather than per message (10 kHz streams).
DRAIN_LIMIT = 2000

_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "best_available"}


def _duration_ns(value: Any) -> int:
    return int(value.nanoseconds)


def offered_profile(qos: QoSProfile) -> QosProfile:
    """An rclpy QoSProfile (as discovered on an endpoint) -> the bag's QosProfile."""
    return QosProfile(
        history=_HISTORY.get(int(qos.history), "unknown"),
        depth=int(qos.depth),
        reliability=_RELIABILITY.get(int(qos.reliability), "unknown"),
        durability=_DURABILITY.get(int(qos.durability), "unknown"),
        deadline_ns=_duration_ns(qos.deadline),
        lifespan_ns=_duration_ns(qos.lifespan),
        liveliness=_LIVELINESS.get(int(qos.liveliness), "unknown"),
        liveliness_lease_duration_ns=_duration_ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: Sequence[QosProfile], depth: int) -> QoSProfile:
    """The QoS that matches every offered profile and loses nothing it can keep (rosbag2's rule)."""
    reliable = bool(offered) and all(p.reliability == "reliable" for p in offered)
    latched = bool(offered) and all(p.durability == "transient_local" for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def default_out_dir() -> str:
    """rosbag2's default bag name: rosbag2_YYYY_MM_DD-HH_MM_SS (UTC here)."""
    return datetime.now(UTC).strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def _under(topic: str, prefix: str) -> bool:
    prefix = prefix.rstrip("/") or "/"
    return prefix == "/" or topic == prefix or topic.startswith(prefix + "/")


class RecorderNode(Node):
    """Subscribe to every topic under ``topic_prefix`` and write it, serialized, to a bag."""

    def __init__(self, **kwargs: Any) -> None:
        # kwargs (context, parameter_overrides, …) go to rclpy's Node: the graph can run the
        # recorder in-process with its parameters.
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameter(
            "out_dir",
            "",
            descriptor("bag directory (must not exist); empty: rosbag2_<UTC>", kind=STRING,
                       read_only=True),
        )
        self.declare_parameter(
            "name", "", descriptor("file stem of <name>_0.mcap; empty: the directory name",
                                   kind=STRING, read_only=True)
        )
        self.declare_parameter(
            "topic_prefix",
            "",
            descriptor("record every topic equal to or under this fully qualified prefix "
                       "(empty: <this node's namespace>/launchdiv)", kind=STRING,
                       read_only=True),
        )
        self.declare_parameter(
            "flush_period_s",
            0.5,
            descriptor("longest time between flushes to disk, s", kind=DOUBLE,
                       float_range=(0.05, 1.0)),
        )
        self.declare_parameter(
            "discovery_period_s",
            0.1,
            descriptor("ROS graph poll period, s", kind=DOUBLE, float_range=(0.05, 5.0),
                       read_only=True),
        )
        self.declare_parameter(
            "queue_depth",
            topics.STATE_DEPTH,
            descriptor("keep-last depth of every subscription", kind=INTEGER,
                       int_range=(1, 100_000), read_only=True),
        )
        self.declare_parameter(
            "compression",
            "lz4",
            descriptor("chunk compression", kind=STRING, read_only=True,
                       constraints="one of lz4, zstd, none"),
        )
        out_dir = self.get_parameter("out_dir").value or default_out_dir()
        name = self.get_parameter("name").value or None
        self.namespace = topics.check_namespace(self.get_namespace(), "namespace")
        self.prefix = str(self.get_parameter("topic_prefix").value) or topics.in_namespace(
            topics.NAMESPACE, self.namespace)
        if not self.prefix.startswith("/"):
            raise InputError(f"topic_prefix = {self.prefix!r}: must be an absolute topic name")
        self.depth = int(self.get_parameter("queue_depth").value)
        self.writer = BagWriter(
            out_dir,
            name,
            flush_period_s=float(self.get_parameter("flush_period_s").value),
            compression=str(self.get_parameter("compression").value),
            custom_data={NAMESPACE_KEY: self.namespace or "/",
                         **({} if key is None else {auth.BAG_KEY: auth.key_to_text(key)})},
        )
        self._recorded_subscriptions: dict[str, Any] = {}
        self._offered: dict[str, list[QosProfile]] = {}
        self._takers: list[tuple[Any, Any]] = []  # (subscription, its record function)
        self._warned: set[str] = set()
        self.add_post_set_parameters_callback(self._on_parameters)
        period = float(self.get_parameter("discovery_period_s").value)
        steady_timer(self, period, self._discover)
        steady_timer(self, min(0.1, self.writer.flush_period_s / 2.0), self.writer.maybe_flush)
        self.get_logger().info(f"recording {self.prefix} to {self.writer.mcap_path}")
        self.last_write = time.monotonic()
        self._write_static_transform()
        for spec in topics.CONTRACT.values():
            if _under(self._ros_name(spec.name), self.prefix):
                self._subscribe(spec.name, spec.type, None)
        self._discover()

    def _ros_name(self, recorded: str) -> str:
        """The fully qualified graph name of a topic recorded as ``recorded``."""
        return topics.in_namespace(recorded, self.namespace)

    def _write_static_transform(self) -> None:
        now = time.time_ns()
        self.writer.add_topic(frames.TF_STATIC, frames.TF_MESSAGE,
                              [QosProfile(depth=1, reliability="reliable",
                                          durability="transient_local")],
                              definition=frames.tf_message_definition())
        self.writer.write(frames.TF_STATIC, frames.static_transform_cdr(), now, now, 0)

    def _on_parameters(self, parameters: list[Any]) -> None:
        for parameter in parameters:
            if parameter.name == "flush_period_s":
                self.writer.flush_period_s = float(parameter.value)

    # -- discovery ------------------------------------------------------------------------------

    def _discover(self) -> None:
        for ros_name, types in self.get_topic_names_and_types():
            if not _under(ros_name, self.prefix):
                continue
            topic = topics.contract_name(ros_name, self.namespace) or ros_name
            spec = topics.CONTRACT.get(topic)
            if spec is not None:
                if types != [spec.type]:
                    self._warn_once(f"type:{topic}", f"{topic} carries {types} in the graph; "
                                    f"only {spec.type} (the contract's) is recorded")
                publishers = self.get_publishers_info_by_topic(ros_name)
                offered = [offered_profile(info.qos_profile) for info in publishers]
                if offered and self._offered.get(topic) != offered:
                    self._offered[topic] = offered
                    self.writer.set_offered_qos(topic, offered)
                continue
            if topic in self._recorded_subscriptions:
                continue
            if len(types) != 1:
                self._warn_once(topic, f"{topic} has several types {types}: not recorded")
                continue
            publishers = self.get_publishers_info_by_topic(ros_name)
            if not publishers:
                continue  # a subscriber alone announced it; nothing to record yet
            self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic: str, msg_type: str, publishers: list[Any] | None) -> None:
        """Record ``topic`` (its name in the bag; in the graph, in this node's namespace): with
        the contract's QoS when ``publishers`` is None (a contract topic, subscribed at start),
        else with rosbag2's rule on the publishers' offers."""
        try:
            msg_class = topics.message_class_of_type(msg_type)
        except InputError as err:
            self._warn_once(topic, f"{topic} [{msg_type}]: not recorded ({err})")
            return
        ros_name = self._ros_name(topic)
        if publishers is None:
            spec = topics.CONTRACT[topic].qos
            # A deep reader queue even for a latched topic: its history offers a late joiner
            # only the last message, but live messages coming fast must not overwrite each other.
            qos = topics.make_qos(max(spec.depth, self.depth),
                                  reliable=spec.reliability == "reliable", latched=spec.latched)
        else:
            qos = subscription_qos([offered_profile(i.qos_profile) for i in publishers],
                                   self.depth)
        holder: dict[str, Any] = {}

        def declare() -> bool:
            # On the first message: the bag lists the topics that carried something, with the
            # offers of the publishers seen then (the contract's when none is listed yet).
            infos = publishers if publishers is not None else \
                self.get_publishers_info_by_topic(ros_name)
            offered = [offered_profile(info.qos_profile) for info in infos]
            if not offered and topic in topics.CONTRACT:
                spec = topics.CONTRACT[topic].qos
                offered = [QosProfile(depth=spec.depth, reliability=spec.reliability,
                                      durability=spec.durability)]
            hashes = {str(info.topic_type_hash) for info in infos} - {"INVALID"}
            try:
                self.writer.add_topic(topic, msg_type, offered,
                                      type_hash=hashes.pop() if len(hashes) == 1 else None)
            except InputError as err:
                self._warn_once(topic, f"{topic} [{msg_type}]: not recorded ({err})")
                return False
            return True

        def record(data: bytes, info: Any) -> None:
            if not self.writer.has_topic(topic) and not declare():
                return
            self._record(topic, data, info)

        def on_message(data: bytes, info: Any) -> None:
            record(data, info)
            drain_subscription(holder["subscription"], record, DRAIN_LIMIT)

        def incompatible(event: Any, name: str = topic) -> None:
            # A publisher whose offer this subscription cannot match: its messages never reach
            # the bag, so say it (the contract QoS is in topics.CONTRACT).
            self._warn_once(f"qos:{name}", f"{name}: a publisher's QoS is incompatible with the "
                            f"recorder's ({event.last_policy_kind.name.lower()}); its messages "
                            "are not recorded")

        holder["subscription"] = self.create_subscription(
            msg_class, ros_name, on_message, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible))
        self._recorded_subscriptions[topic] = holder["subscription"]
        self._takers.append((holder["subscription"], record))
        self.get_logger().info(
            f"subscribed {ros_name} [{msg_type}] {qos.reliability.name.lower()} "
            f"{qos.durability.name.lower()} depth {qos.depth}"
        )

    def _record(self, topic: str, data: bytes, info: Any) -> None:
        # rclpy's message info is a dict of ints (0 when the middleware gives none)
        self.last_write = time.monotonic()
        get = info.get
        try:
            self.writer.write(
                topic,
                data,
                get("received_timestamp") or time.time_ns(),
                get("source_timestamp") or 0,
                get("publication_sequence_number") or 0,
            )
        except BagError:
            if not self.writer.closed:
                raise
            # a sample delivered while close() finished the bag (e.g. a latched topic matched
            # during shutdown): the bag is final, drop it

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(message)

    # -- end ------------------------------------------------------------------------------------

    def take_pending(self) -> int:
        """Record what is already queued on every subscription; how many messages."""
        return sum(take_queued(subscription, record) for subscription, record in self._takers)

    def drain(self, spin: Any = None) -> None:
        """Record what is still arriving until nothing came for DRAIN_QUIET_S (at most
        DRAIN_LIMIT_S): the last samples and the final verdict belong in the bag. ``spin``: a
        function that lets the node's executor run once (its own process), or None when another
        thread spins it (the in-process graph)."""
        end = time.monotonic() + DRAIN_LIMIT_S
        while time.monotonic() < end:
            if self.take_pending() == 0 and time.monotonic() - self.last_write >= DRAIN_QUIET_S:
                return
            if spin is not None:
                spin()
            else:
                time.sleep(0.02)

    def unmatched(self) -> list[str]:
        """Topics with more publishers listed in the graph than this recorder's subscription is
        matched with (their messages may be missing from the bag), as ``topic (matched/listed)``."""
        out = []
        for topic, subscription in self._recorded_subscriptions.items():
            with contextlib.suppress(Exception):  # a context shutting down
                listed = len(self.get_publishers_info_by_topic(self._ros_name(topic)))
                matched = subscription.get_publisher_count()
                if matched < listed:
                    out.append(f"{topic} ({matched}/{listed})")
        return out

    def close(self) -> None:
        """Finish the bag (summary, footer, metadata.yaml). Safe to call twice."""
        unmatched = self.unmatched()
        if unmatched:
            self.get_logger().warning("publishers listed but not matched at the end: "
                                      + ", ".join(unmatched))
        if not self.writer.closed:
            path = self.writer.close()
            counts = self.writer.message_counts
            print(
                f"recorder: bag {path} closed, {sum(counts.values())} messages on "
                f"{len(counts)} topics",
                file=sys.stderr,
                flush=True,
            )


def main(args: Sequence[str] | None = None) -> int:
    """Console script: run until SIGINT/SIGTERM, then finish the bag. Exit 2 on bad input."""
    imported = time.time()  # the start-up timeline's "imports done"
    rclpy.init(
        args=list(args) if args is not None else sys.argv,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    stop = {"signal": 0}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    die_with_parent()
    node: RecorderNode | None = None
    code = 0
    stopping = math.nan
    try:
        node = RecorderNode()
        node.get_logger().info(f"up: process start {process_start_time():.3f}, imports done "
                               f"{imported:.3f}, constructed {time.time():.3f} (epoch s)")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop["signal"] and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
        stopping = time.time()
        # What is still on its way (the last samples, the final verdict) goes in the bag too.
        if rclpy.ok():
            node.drain(lambda: executor.spin_once(timeout_sec=0.02))
    except InputError as err:
        print(f"recorder_node: {err.kind}: {err}", file=sys.stderr)
        code = 2
    except rclpy.exceptions.InvalidParameterValueException as err:
        print(f"recorder_node: parameter error: {err}".splitlines()[0], file=sys.stderr)
        code = 2
    finally:
        drained = time.time()
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        print(f"down: stop {stopping:.3f}, drained {drained:.3f}, closed {time.time():.3f} "
              f"(epoch s)", file=sys.stderr, flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
