"""The trust rule on a node (interfaces.auth): sign what it publishes, verify what it takes.

:class:`GraphAuth` gives a node:

- :meth:`GraphAuth.publish`: serialize, announce the digest in a signed record on the auth topic,
  then publish the bytes (the record goes first, so a reader usually knows the digest before the
  message arrives);
- :meth:`GraphAuth.announce` + raw publishing, for a stream announced a batch at a time;
- :meth:`GraphAuth.subscribe`: a raw subscription whose messages reach the callback only once a
  verified record announced them; the others wait (bounded in bytes), then are refused with a
  logged reason and counted (:attr:`GraphAuth.refused`).

Without a key (a node run by hand, outside ``launchdiv run``), nothing is signed and everything is
accepted; the node says so once in its log.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from launchdiv_ros.interfaces import auth, topics
from launchdiv_ros.interfaces.draining import take_queued

# A message not announced within this long is refused (its record would have come first, or at
# worst moments later: records and messages take the same path).
ANNOUNCE_WAIT_S = 5.0
HELD_BYTES = 64 << 20  # unannounced bytes a node holds at most


def steady_clock() -> Any:
    """rclpy's steady clock: timers of internal duties run on it, not on the node clock (which
    follows /clock under ``use_sim_time``)."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def _record_message(record: auth.Record) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=DiagnosticStatus.OK, name=record.topic, message=record.kind,
        hardware_id=record.node,
        values=[KeyValue(key=k, value=v) for k, v in record.values()])


class GraphAuth:
    """Signing and verification for one node (see the module docstring)."""

    def __init__(self, node: Node, key: bytes | None) -> None:
        self.node = node
        self.key = key
        self.verifier = auth.Verifier(key)
        self.inbox = auth.Inbox(self.verifier, max_bytes=HELD_BYTES, max_wait_s=ANNOUNCE_WAIT_S)
        self._signer = auth.Signer(key, node.get_name()) if key is not None else None
        self._lock = threading.Lock()
        self._deliver: dict[str, Callable[[bytes, Any], None]] = {}
        self.bad_records = 0
        self.heartbeats: dict[str, float] = {}  # node name -> monotonic time of its last one
        self._publisher: Any = None
        self._records: Any = None
        if key is None:
            node.get_logger().warning(
                f"no graph key (${auth.KEY_ENV} unset): messages are neither signed nor "
                "verified; any peer in this ROS domain can feed this node")
            return
        # relative names: the graph's namespace holds its own trust topic
        self._publisher = node.create_publisher(DiagnosticStatus, topics.relative(topics.AUTH),
                                                topics.qos_profile(topics.AUTH))
        self._records = node.create_subscription(
            DiagnosticStatus, topics.relative(topics.AUTH), self._on_record,
            topics.qos_profile(topics.AUTH), raw=True)
        node.create_timer(0.5, self._expire, clock=steady_clock())

    @property
    def enabled(self) -> bool:
        return self.key is not None

    @property
    def refused(self) -> dict[str, int]:
        """Messages refused per topic (not announced by the graph)."""
        return dict(self.inbox.refused)

    # -- publishing ---------------------------------------------------------------------------

    def announce(self, topic: str, digests: Sequence[bytes], kind: str = auth.RECORD_DIGESTS
                 ) -> None:
        """Publish signed records listing ``digests`` (split MAX_DIGESTS_PER_RECORD a record)."""
        if self._signer is None:
            return
        step = auth.MAX_DIGESTS_PER_RECORD
        with self._lock:
            chunks = [digests[i: i + step] for i in range(0, len(digests), step)] or [[]]
            for chunk in chunks:
                record = self._signer.record(topic, list(chunk), kind)
                self._publisher.publish(_record_message(record))

    def heartbeat(self, topic: str) -> None:
        """A signed record listing nothing: this node is alive (its ``topic`` stream is idle)."""
        self.announce(topic, [], auth.RECORD_HEARTBEAT)

    def publish(self, publisher: Any, message: Any) -> bytes:
        """Announce and publish one message (a ROS message or its serialized bytes); the bytes."""
        data = auth.wire_form(message if isinstance(message, bytes)
                              else serialize_message(message))
        self.announce(self.contract_name(publisher.topic_name), [auth.digest(data)])
        publisher.publish(data)
        return data

    def contract_name(self, resolved: str) -> str:
        """The contract name of a topic this node resolved in its namespace (records name the
        contract's topics, the same in every namespace)."""
        return topics.contract_name(resolved, self.node.get_namespace()) or resolved

    @property
    def publisher(self) -> Any:
        """The node's auth-record publisher (None without a key)."""
        return self._publisher

    # -- receiving ----------------------------------------------------------------------------

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: Any,
                  *, raw: bool = False) -> Any:
        """A subscription to contract ``topic`` (in the node's namespace) whose callback gets only
        announced messages (bytes when ``raw``)."""
        if raw:
            def deliver(data: bytes, _context: Any) -> None:
                callback(data)
        else:
            def deliver(data: bytes, _context: Any) -> None:
                callback(deserialize_message(data, msg_type))
        self._deliver[topic] = deliver
        return self.node.create_subscription(
            msg_type, topics.relative(topic), lambda data, name=topic: self.offer(name, data), qos,
            raw=True)

    def register(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """Deliver announced messages of ``topic`` offered by the node itself (:meth:`offer`) to
        ``callback`` as bytes: for a raw subscription the node drains on its own."""
        self._deliver[topic] = lambda data, _context: callback(data)

    def offer(self, topic: str, data: bytes, context: Any = None) -> None:
        """Deliver ``data`` now when announced, else hold it."""
        for name, payload, ctx in self.inbox.offer(topic, data, context, time.monotonic()):
            self._deliver[name](payload, ctx)

    def accepts_now(self, topic: str, data: bytes) -> bool:
        return self.verifier.accepts(topic, data)

    def take_queued_records(self) -> None:
        """Handle the auth records already queued (before judging that a peer went silent)."""
        if self._records is not None:
            take_queued(self._records, lambda data, _info: self._on_record(data))

    def _on_record(self, data: bytes) -> None:
        try:
            record = auth.record_from_status(deserialize_message(data, DiagnosticStatus))
            self.verifier.add(record)
            if record.kind == auth.RECORD_HEARTBEAT:
                self.heartbeats[record.node] = time.monotonic()
        except Exception as err:  # a forged or malformed record must not stop the node
            self.bad_records += 1
            if self.bad_records == 1 or self.bad_records % 1000 == 0:
                self.node.get_logger().warning(
                    f"refused {self.bad_records} auth record(s) on {topics.AUTH}: {err}")
            return
        for name, payload, ctx in self.inbox.release(record):
            self._deliver[name](payload, ctx)

    def refuse_held(self) -> None:
        """Refuse (and say) every message still waiting for its record: the node is stopping,
        nothing more will announce them."""
        self._expire(math.inf)

    def _expire(self, now: float | None = None) -> None:
        for topic, count in self.inbox.expire(time.monotonic() if now is None else now).items():
            total = self.inbox.refused.get(topic, 0)
            self.node.get_logger().warning(
                f"refused {count} message(s) on {topic} ({total} so far): not announced by any "
                f"node of this graph within {ANNOUNCE_WAIT_S:g} s (another publisher on the "
                "topic?)")
