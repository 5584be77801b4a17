"""Replay a recorded bag onto the ROS graph: every topic, serialized, at its recorded timing.

Each topic gets a publisher of its recorded type with its recorded QoS: reliability and
durability as the recording's publishers offered them (a latched topic is republished transient
local, so a subscriber that joins late still gets its last messages). DDS discovery does not
convey history depth, so a recorded depth of 0 is replaced by the contract's depth for launchdiv
topics (launchdiv_ros.interfaces.topics) and otherwise by the number of messages on the topic,
capped.

Message bytes are published as recorded (no decode); the gap between two messages is their
log-time gap divided by ``rate``. Topics are republished on relative names in the replay node's
namespace (``namespace``: /a puts /launchdiv/response/state on /a/launchdiv/response/state). A
topic whose type is not installed (the bag's /tf_static: tf2_msgs has no Python wheel here) is
skipped and said (:attr:`ReplayStats.skipped`) unless asked for by name.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from launchdiv_ros.bag import BagReader, QosProfile, TopicInfo
from launchdiv_ros.core.errors import BagError, InputError
from launchdiv_ros.interfaces import topics

DEFAULT_DEPTH_CAP = 10_000
NODE_NAME = "launchdiv_replay"


@dataclass
class ReplayStats:
    """What a replay published: messages per topic, passes over the bag, wall time (s)."""

    published: dict[str, int] = field(default_factory=dict)
    passes: int = 0
    wall_time_s: float = 0.0
    interrupted: bool = False
    skipped: dict[str, str] = field(default_factory=dict)  # topic -> why not republished

    @property
    def total(self) -> int:
        """Messages published, all topics."""
        return sum(self.published.values())


def replay_depth(topic: TopicInfo) -> int:
    """Keep-last depth of the replay publisher of ``topic`` (see the module docstring)."""
    recorded = max((p.depth for p in topic.offered_qos), default=0)
    if recorded > 0:
        return recorded
    contract = topics.TOPIC_QOS.get(topic.name)
    if contract is not None:
        return contract.depth
    return max(1, min(topic.message_count, DEFAULT_DEPTH_CAP))


def replay_profile(topic: TopicInfo) -> QosProfile:
    """The QoS the replay offers on ``topic``: the recorded one, with a usable depth."""
    offered = topic.offered_qos
    reliable = not offered or all(p.reliability == "reliable" for p in offered)
    return QosProfile(
        history="keep_last",
        depth=replay_depth(topic),
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if topic.latched else "volatile",
    )


def _rclpy_qos(profile: QosProfile) -> Any:
    return topics.make_qos(profile.depth, reliable=profile.reliability == "reliable",
                           latched=profile.latched)


def _message_class(topic: TopicInfo) -> Any:
    try:
        return topics.message_class_of_type(topic.type)
    except InputError:
        raise BagError(
            f"topic = '{topic.name}': type {topic.type} is not installed, cannot republish"
        ) from None


def check_rate(rate: float) -> float:
    """Replay rate (× recorded speed): finite and > 0."""
    value = float(rate)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"rate = {rate!r}: must be finite and > 0 (1 = recorded speed)")
    return value


def replay_bag(
    bag: str | os.PathLike[str],
    *,
    rate: float = 1.0,
    loop: bool = False,
    start_delay_s: float = 0.5,
    linger_s: float = 0.0,
    stop: threading.Event | None = None,
    on_ready: Callable[[dict[str, QosProfile]], None] | None = None,
    wait_for_topics: Sequence[str] = (),
    wait_timeout_s: float = 10.0,
    min_subscribers: int = 1,
    only_topics: Sequence[str] | None = None,
    namespace: str = "",
) -> ReplayStats:
    """Republish every topic of ``bag``; returns when done (or when ``stop`` is set).

    Args:
        bag: bag directory or .mcap file.
        rate: playback speed, × recorded (2 = twice as fast).
        loop: start over at the end until stopped.
        start_delay_s: wait after creating the publishers, s, so subscribers can match.
        linger_s: keep the publishers alive after the end, s (latched topics stay available).
        stop: set it to end the replay early.
        on_ready: called with topic -> offered QoS once the publishers exist.
        wait_for_topics: before starting, wait (at most ``wait_timeout_s``) until each of these
            topics has ``min_subscribers`` matched subscribers (DDS discovery of a new process
            can take seconds).
        only_topics: republish only these topics (e.g. the inputs of a live monitor, without
            the verdicts it will publish itself); None: every topic whose type is installed.
        namespace: the replay node's namespace ("" the root; checked like ``--namespace``).

    rclpy must be initialised by the caller (the CLI does it); a private node is created.
    """
    rate = check_rate(rate)
    reader = BagReader(bag)
    if not reader.topics:
        raise BagError(f"bag = '{bag}': holds no topics")
    selected = dict(reader.topics)
    if only_topics is not None:
        unknown = sorted(set(only_topics) - set(reader.topics))
        if unknown or not only_topics:
            raise InputError(f"topics = {unknown or []}: not in the bag {sorted(reader.topics)}")
        selected = {name: reader.topics[name] for name in only_topics}
    if int(min_subscribers) < 1:
        raise InputError(f"min_subscribers = {min_subscribers!r}: must be >= 1")
    for topic in wait_for_topics:
        if topic not in selected:
            known = sorted(reader.topics)
            raise InputError(f"wait_for_topics: {topic!r} is not in the bag {known}")
    skipped: dict[str, str] = {}
    if only_topics is None:
        for name, info in list(selected.items()):
            try:
                _message_class(info)
            except BagError as err:
                skipped[name] = str(err)
                del selected[name]
        if not selected:
            raise BagError(f"bag = '{bag}': no topic of an installed type "
                           f"({'; '.join(skipped.values())})")
    for topic in wait_for_topics:
        if topic not in selected:
            raise InputError(f"wait_for_topics: {topic!r} is not replayed ({skipped[topic]})")
    ns = topics.check_namespace(namespace, "namespace")
    stop = stop or threading.Event()
    from rclpy.duration import Duration
    from rclpy.node import Node

    node = Node(NODE_NAME, namespace=ns or None)
    stats = ReplayStats(published={name: 0 for name in selected}, skipped=skipped)
    started = time.monotonic()
    try:
        profiles = {name: replay_profile(info) for name, info in selected.items()}
        publishers = {
            name: node.create_publisher(_message_class(info), topics.relative(name),
                                        _rclpy_qos(profiles[name]))
            for name, info in selected.items()
        }
        if on_ready is not None:
            on_ready(profiles)
        deadline = time.monotonic() + float(wait_timeout_s)
        def waiting() -> list[str]:
            return [t for t in wait_for_topics
                    if publishers[t].get_subscription_count() < min_subscribers]

        while waiting():
            if time.monotonic() > deadline:
                missing = waiting()
                raise InputError(
                    f"wait_for_topics: fewer than {min_subscribers} subscriber(s) on {missing} "
                    f"after {wait_timeout_s:g} s"
                )
            if stop.wait(0.02):
                stats.interrupted = True
                return stats
        if stop.wait(max(0.0, float(start_delay_s))):
            stats.interrupted = True
            return stats
        while True:
            pass_start = time.monotonic()
            first_ns: int | None = None
            for message in reader.messages(list(selected)):
                if first_ns is None:
                    first_ns = message.log_time_ns
                due = pass_start + (message.log_time_ns - first_ns) * 1e-9 / rate
                delay = due - time.monotonic()
                if delay > 0.0 and stop.wait(delay):
                    stats.interrupted = True
                    return stats
                if stop.is_set():
                    stats.interrupted = True
                    return stats
                publishers[message.topic].publish(message.data)
                stats.published[message.topic] += 1
            stats.passes += 1
            if not loop or stop.is_set():
                break
        for publisher in publishers.values():
            # reliable delivery of the tail before lingering or leaving
            publisher.wait_for_all_acked(Duration(seconds=2.0))
        if linger_s > 0.0 and stop.wait(linger_s):
            stats.interrupted = True
        return stats
    finally:
        stats.wall_time_s = time.monotonic() - started
        node.destroy_node()
