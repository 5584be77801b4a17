"""The live side of the bridge: raw DDS subscriptions to the contract, forwarded as they come.

The forwarder subscribes to every contract topic when it starts, and ``launchdiv run`` names its
node (nodes.registry.FOXGLOVE_BRIDGE) among the readers the sweep waits for: nothing of a run is
published before the bridge is matched. Its own rclpy context keeps it independent of whatever
the calling process does with rclpy.

The bridge runs in its graph's namespace and serves each topic under its contract name (the
namespace removed, as the recorder writes it), so a layout made on one bag fits every live graph;
it also serves the static transform world → vehicle on /tf_static (interfaces.frames). With its
ground station (the default) a client can also start a sweep and edit the response node's
parameters (:mod:`.ground_station`), over ROS from the bridge's own node.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

from launchdiv_ros.core.errors import BagError
from launchdiv_ros.interfaces import frames, topics
from launchdiv_ros.runtime.foxglove.server import DEFAULT_HOST, DEFAULT_PORT, FoxgloveBridge

READER_DEPTH = 1000  # the live forwarder's DDS queue, messages per topic


class LiveForwarder:
    """Subscribe (raw, no decode) to every /launchdiv topic on the graph and forward the bytes.

    Every contract topic (topics.CONTRACT) is subscribed at once with its contract QoS; any other
    /launchdiv topic is picked up by a discovery timer (``discovery_period_s``) with its
    publisher's durability, so a topic outside the contract is still served.
    """

    def __init__(self, bridge: FoxgloveBridge, node: Any, *, discovery_period_s: float = 0.5,
                 extra_topics: dict[str, str] | None = None) -> None:
        self.bridge = bridge
        self.node = node
        self.namespace = topics.check_namespace(node.get_namespace(), "namespace")
        self._subscriptions: dict[str, Any] = {}
        bridge.advertise(frames.TF_STATIC, frames.TF_MESSAGE, latched=True, depth=1,
                         schema_text=frames.tf_message_definition())
        import time

        now = time.time_ns()
        bridge.publish(frames.TF_STATIC, frames.static_transform_cdr(), now)
        contract = {name: spec.type for name, spec in topics.CONTRACT.items()}
        for name, type_name in {**contract, **(extra_topics or {})}.items():
            spec = topics.TOPIC_QOS.get(name)
            self._subscribe(name, type_name, latched=spec.latched if spec else False,
                            depth=spec.depth if spec else 100)
        from launchdiv_ros.interfaces.graph_auth import steady_clock

        self._timer = node.create_timer(discovery_period_s, self.discover, clock=steady_clock())

    def _subscribe(self, name: str, type_name: str, *, latched: bool, depth: int) -> None:
        if name in self._subscriptions:
            return
        msg_class = topics.message_class_of_type(type_name)
        self.bridge.advertise(name, type_name, latched=latched, depth=depth)
        # the reader's queue deeper than the topic's history: messages coming fast (a latched
        # flag set twice in a millisecond) must not overwrite each other before forwarding
        qos = topics.make_qos(max(depth, READER_DEPTH), latched=latched)

        def forward(data: bytes, topic: str = name) -> None:
            self.bridge.publish(topic, data)

        self._subscriptions[name] = self.node.create_subscription(
            msg_class, topics.in_namespace(name, self.namespace), forward, qos, raw=True)

    def discover(self) -> None:
        """Subscribe to /launchdiv topics that appeared since the last look."""
        from rclpy.qos import DurabilityPolicy

        for ros_name, types in self.node.get_topic_names_and_types():
            name = topics.contract_name(ros_name, self.namespace)
            if name is None or not name.startswith(topics.NAMESPACE + "/") or \
                    name in self._subscriptions:
                continue
            if len(types) != 1:
                continue  # a topic with two types is a graph error; serve neither
            infos = self.node.get_publishers_info_by_topic(ros_name)
            latched = any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in infos)
            depth = max([i.qos_profile.depth for i in infos] + [1]) if latched else 1000
            try:
                self._subscribe(name, types[0], latched=latched, depth=depth)
            except BagError as err:  # no installed .msg: cannot give a schema, so do not serve
                self.node.get_logger().warning(f"foxglove: skipping {name}: {err}")


class LiveBridgeThread:
    """A bridge plus its own rclpy context, node and executor, spun in a daemon thread.

    Its own context keeps it independent of whatever the calling process does with rclpy.
    ``ground_station``: also offer the start service and the response node's parameters
    (:class:`~launchdiv_ros.runtime.foxglove.ground_station.GroundStation`, on :attr:`ground`).
    """

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 domain_id: int | None = None, namespace: str = "",
                 ground_station: bool = True) -> None:
        self.bridge = FoxgloveBridge(host=host, port=port, ground_station=ground_station)
        self.ground: Any = None
        self.domain_id = domain_id  # None: $ROS_DOMAIN_ID, as any node
        self.namespace = namespace
        self._context: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self.node: Any = None

    def start(self) -> int:
        from launchdiv_ros.interfaces import rosenv
        rosenv.prepare()
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        port = self.bridge.start()
        self._context = rclpy.Context()
        if self.domain_id is None:
            rclpy.init(context=self._context)
        else:
            rclpy.init(context=self._context, domain_id=self.domain_id)
        from launchdiv_ros.nodes.registry import FOXGLOVE_BRIDGE

        self.node = rclpy.create_node(FOXGLOVE_BRIDGE, context=self._context,
                                      namespace=self.namespace or None)
        LiveForwarder(self.bridge, self.node)
        if self.bridge.ground_station:
            from launchdiv_ros.runtime.foxglove.ground_station import GroundStation

            self.ground = GroundStation(self.bridge, self.node)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name="foxglove-bridge", daemon=True)
        self._thread.start()
        return port

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):
            self._executor.spin()

    def stop(self) -> None:
        if self.ground is not None:
            self.ground.close()
        if self._context is not None:
            self._executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self._context.try_shutdown()
            self._context = None
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.bridge.stop()

    def __enter__(self) -> LiveBridgeThread:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
