"""flight_plan_node: the flight envelope before flight, latched, and the planned flight played as
telemetry.

At start it computes the envelope of the vehicle (``config``) along the trajectory
(``trajectory``) with core.envelope.flight_envelope (``points``, ``resolution``, ``mach_step``;
no golden-section refinement, so a live run starts in seconds) and publishes its table on
/launchdiv/flight/envelope (Float64MultiArray, latched). With ``play_telemetry`` it then plays
the trajectory's rows on /launchdiv/flight/condition (JointState: flight time, Mach number,
dynamic pressure), row i due ``(t_i − t_0)/real_time_factor`` seconds of wall time after the
start of play (0: every row at once, in batches), once every node of ``telemetry_readers`` has
its subscription matched (waited for at most READERS_WAIT_S; the topic is transient local
besides). In flight the vehicle's own telemetry takes this node's second role:
``play_telemetry`` false publishes the envelope only.

The node computes nothing itself: core.envelope and core.flight_margin compute,
interfaces.flight converts.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.aero.mach_grid import DEFAULT_MACH_STEP
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import auth, flight, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    BOOL,
    DOUBLE,
    INTEGER,
    STRING,
    STRING_ARRAY,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    descriptor,
    graph_key_of,
    run_node,
    steady_timer,
    vehicle_path,
)

NODE_NAME = "flight_plan_node"
#: The live run's envelope: coarser than ``launchdiv envelope``'s (50 points, default mesh) so
#: that the graph is up in seconds; the characteristic times are always among the points.
DEFAULT_POINTS = 12
DEFAULT_RESOLUTION = "coarse"
DEFAULT_READERS = ("flight_margin_node", "recorder")
READERS_WAIT_S = 30.0
PLAY_PERIOD_S = 0.005
BATCH = 200  # rows a play tick publishes at most (R = 0: the executor still turns)


def sample_trajectory_path() -> str:
    """The sample's flight shipped with the package (launchdiv_ros/data/sample_trajectory.csv)."""
    import importlib.resources

    return str(importlib.resources.files("launchdiv_ros") / "data" / "sample_trajectory.csv")


class FlightPlanNode(Node):
    """Publishes the envelope (latched) and plays the trajectory as telemetry."""

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS
        from launchdiv_ros.core.envelope import flight_envelope
        from launchdiv_ros.core.flight.trajectory import read_trajectory
        from launchdiv_ros.core.flight_margin import envelope_table

        def declare(name: str, default: Any, text: str, kind: int, **extra: Any) -> Any:
            return self.declare_parameter(name, default, descriptor(text, kind=kind,
                                                                    read_only=True, **extra)
                                          ).value

        config = declare("config", "", "vehicle YAML file (empty: the sample vehicle)", STRING)
        path = declare("trajectory", "", "trajectory CSV (docs/vehicle-config.md; empty: the "
                       "sample's flight)", STRING)
        points = declare("points", DEFAULT_POINTS, "about this many envelope flight times",
                         INTEGER, int_range=(2, limits.MAX_ENVELOPE_POINTS))
        resolution = declare("resolution", DEFAULT_RESOLUTION, "panel mesh resolution of the "
                             "envelope's loads", STRING,
                             constraints="one of " + ", ".join(RESOLUTION_PRESETS))
        mach_step = declare("mach_step", DEFAULT_MACH_STEP, "spacing of the envelope's Mach "
                            "grid", DOUBLE, float_range=(limits.MACH_GRID_STEP.low,
                                                         limits.MACH_GRID_STEP.high))
        self.rate = float(declare("real_time_factor", 0.0, "telemetry pace, × real time (0: "
                                  "as fast as possible)", DOUBLE,
                                  float_range=(limits.REAL_TIME_FACTOR.low,
                                               limits.REAL_TIME_FACTOR.high)))
        self.play = bool(declare("play_telemetry", True, "play the trajectory's rows as "
                                 "telemetry after publishing the envelope", BOOL))
        self.readers = tuple(declare("telemetry_readers", list(DEFAULT_READERS),
                                     "node names whose telemetry subscription is waited for "
                                     "before playing", STRING_ARRAY) or ())
        if resolution not in RESOLUTION_PRESETS:
            raise InputError(f"resolution = {resolution!r}: must be one of "
                             f"{', '.join(RESOLUTION_PRESETS)}")
        self.vehicle = load_vehicle(vehicle_path(config))
        self.trajectory = read_trajectory(path or sample_trajectory_path())
        self.envelope_publisher = contract_publisher(self, Float64MultiArray,
                                                     topics.FLIGHT_ENVELOPE)
        self.condition_publisher = contract_publisher(self, JointState, topics.FLIGHT_CONDITION)
        started = time.monotonic()
        envelope = flight_envelope(self.vehicle, self.trajectory, int(points),
                                   resolution=resolution, mach_step=float(mach_step), refine=0)
        self.table = envelope_table(envelope)
        self.auth.publish(self.envelope_publisher, flight.envelope_to_message(self.table))
        minimum = envelope.minimum
        where = ("no margin computed" if minimum.margin is None else
                 f"minimum margin {minimum.margin:.4g} at t = {minimum.time_s:.4g} s, "
                 f"M = {minimum.mach:.4g}")
        self.get_logger().info(
            f"envelope: {self.table.size} points in {time.monotonic() - started:.2f} s, "
            f"{where}")
        self.next_row = 0
        self.play_start: float | None = None
        self._wait_start = time.monotonic()
        self.done = not self.play
        if self.play:
            self._timer = steady_timer(self, PLAY_PERIOD_S, self._tick)

    def _readers_matched(self) -> bool:
        namespace = self.get_namespace()
        listed = {info.node_name for info in self.get_subscriptions_info_by_topic(
            self.condition_publisher.topic_name) if info.node_namespace == namespace}
        return all(name in listed for name in self.readers)

    def _tick(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if self.play_start is None:
            if not self._readers_matched():
                if now - self._wait_start < READERS_WAIT_S:
                    return
                self.get_logger().warning(f"playing without {', '.join(self.readers)} matched "
                                          f"after {READERS_WAIT_S:g} s")
            self.play_start = now
            self.get_logger().info(f"playing {self.trajectory.row_count} telemetry rows at "
                                   f"{self.rate:g}× real time (0: as fast as possible)")
        rows = self.trajectory
        t0 = float(rows.time[0])
        batch: list[bytes] = []
        while self.next_row < rows.row_count and len(batch) < BATCH:
            i = self.next_row
            if self.rate > 0.0 and self.play_start + (rows.time[i] - t0) / self.rate > now:
                break
            stamp = self.get_clock().now().nanoseconds
            message = flight.condition_to_message(rows.time[i], rows.mach[i],
                                                  rows.dynamic_pressure[i], stamp)
            batch.append(auth.wire_form(serialize_message(message)))
            self.next_row += 1
        if batch:
            # one signed record for the batch, then the bytes (interfaces.graph_auth)
            self.auth.announce(topics.FLIGHT_CONDITION, [auth.digest(b) for b in batch])
            for data in batch:
                self.condition_publisher.publish(data)
        if self.next_row >= rows.row_count:
            self.done = True
            self.get_logger().info(f"played {rows.row_count} telemetry rows in "
                                   f"{time.monotonic() - self.play_start:.2f} s")

    def close(self) -> None:
        close_publishers(self, [self.envelope_publisher, self.condition_publisher,
                                self.auth.publisher])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(FlightPlanNode, args)


if __name__ == "__main__":
    sys.exit(main())
