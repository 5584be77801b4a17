"""Taking what is queued on a raw subscription in one go: the 10 kHz state stream needs it.

Importing this module imports nothing from ROS; the subscriptions handed in are rclpy's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

# A subscriber of a 10 kHz stream that wakes once per message pays the executor's wait-set round
# trip (and FastDDS's per-wake-up signalling) on every sample: ~80 µs of CPU a message, measured.
# Draining, then sleeping this long before handing back to the executor, lets ~50 samples queue
# per wake-up (~21 µs a message). The QoS depth (topics.STATE_DEPTH) holds far more than one
# batch, so nothing is dropped; other callbacks wait at most this long.
BATCH_WAIT_S = 0.005


def drain_subscription(subscription: Any, consume: Callable[[Any, Any], None],
                       limit: int, *, wait_s: float = BATCH_WAIT_S, dense: int = 0) -> int:
    """Take what is already queued on a raw subscription, then let the next batch queue up.

    Called from the subscription's callback, after it has handled the message it was given:
    ``consume(data, info)`` gets each further serialized message (bytes) and its message info,
    up to ``limit``; a full ``limit`` means a backlog, so it returns to the executor at once.
    Otherwise it sleeps ``wait_s`` when at least ``dense`` further messages were queued (the
    stream is dense enough for batching to pay; 0: always), else returns at once: a sparse
    stream's next message is then taken as soon as it comes. How many were taken.
    """
    handle, msg_type = subscription.handle, subscription.msg_type
    taken_count = 0
    try:
        with handle:
            take = handle.take_message
            for _ in range(limit):
                taken = take(msg_type, True)
                if taken is None:
                    break
                consume(taken[0], taken[1])
                taken_count += 1
            else:
                return taken_count  # a backlog: back to the executor at once, more is queued
    except RuntimeError:
        return taken_count  # the context is shutting down (SIGINT while draining a backlog)
    if taken_count >= dense:
        time.sleep(wait_s)
    return taken_count


def take_queued(subscription: Any, consume: Callable[[Any, Any], None], limit: int = 100_000
                ) -> int:
    """Take what is queued on a raw subscription now (no waiting): ``consume(data, info)`` for
    each, at most ``limit``; how many were taken. Called outside the subscription's callback, e.g.
    before a node judges that a peer went silent, so a backlog is never mistaken for silence."""
    handle, msg_type = subscription.handle, subscription.msg_type
    taken_count = 0
    try:
        with handle:
            take = handle.take_message
            while taken_count < limit:
                taken = take(msg_type, True)
                if taken is None:
                    break
                consume(taken[0], taken[1])
                taken_count += 1
    except RuntimeError:
        pass  # the context is shutting down
    return taken_count
