"""viz_node: 3D markers for Foxglove and RViz (frame ``vehicle``).

Publishes
- ``/launchdiv/viz/surface`` (visualization_msgs/MarkerArray, latched): the panel mesh coloured
  by Cp at (``mach``, ``alpha_deg``), solved once at start and again when either changes;
- ``/launchdiv/viz/deformation`` (MarkerArray, every ``decimation``-th step): the deformed axis
  (x_j, 0, ``exaggeration``·y_j) of the run in progress, stamped with the simulation time.

Subscribes ``/launchdiv/structure/modes`` and ``/launchdiv/aero/loads`` for the station
positions x_j (m), ``/launchdiv/response/state`` for the deflections y_j (m) and
``/launchdiv/response/run_info``. The state subscription is best effort: the 3D view is an
optional reader and must never hold the stream back (a reliable reader takes part in the
response node's flow control). Samples that arrive before the station positions are held (at most
HELD_SAMPLES); every sample received and not drawn is counted and said at the end.

Parameters: ``config`` (vehicle YAML, read-only; empty = the sample), ``resolution`` (mesh
preset, read-only: coarse, default, fine), ``mach`` (within an aerodynamic method's range),
``alpha_deg`` (limits.ALPHA_DEG, the incidence of the Cp colouring; both NaN = the vehicle's
flight values),
``exaggeration`` (> 0, display scale of y), ``decimation`` (≥ 1).
The node computes no physics: core.aero meshes and solves, launchdiv_ros.interfaces.markers builds
the markers.
"""

from __future__ import annotations

import math
import os
import sys
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS as RESOLUTIONS
from launchdiv_ros.core.aero.methods import highest_mach
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import markers as viz
from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    DOUBLE,
    INTEGER,
    STRING,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    declare_from_vehicle,
    descriptor,
    graph_key_of,
    parameter_value,
    run_node,
    vehicle_path,
)

if TYPE_CHECKING:
    from launchdiv_ros.core.vehicle import Vehicle

NODE_NAME = "viz_node"
HELD_SAMPLES = 10_000  # samples kept while the station positions are not known yet
SOLUTION_DIR_ENV = "LAUNCHDIV_SOLUTION_DIR"  # core.aero.solver.SOLUTION_DIR_ENV
SURFACE_WAIT_S = 20.0  # longest wait for the loads before the surface is solved here anyway, s


def surface_message(vehicle: Vehicle, resolution: str, mach: float, alpha_deg: float) -> Any:
    """The surface MarkerArray of a vehicle: core mesh + core panel solution, Cp per panel."""
    from launchdiv_ros.core.aero.surface import compute_surface

    surface = compute_surface(vehicle, resolution, mach, alpha_deg)
    return viz.surface_markers(
        surface.vertices, surface.panels, surface.cp, component=surface.component,
        mach=surface.mach, alpha_deg=surface.alpha_deg,
        reference_length=surface.reference_length, reference_area=surface.reference_area)


class VizNode(Node):
    """Surface coloured by Cp (latched) and the deformed axis per step."""

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        config = self.declare_parameter(
            "config", "", descriptor("vehicle YAML file (empty: the sample vehicle)",
                                     kind=STRING, read_only=True)).value
        self.vehicle = load_vehicle(vehicle_path(config))
        self.resolution = self.declare_parameter(
            "resolution", "default",
            descriptor("panel mesh preset of the surface view", kind=STRING, read_only=True,
                       constraints="one of " + ", ".join(RESOLUTIONS))).value
        if self.resolution not in RESOLUTIONS:
            raise InputError(f"resolution = {self.resolution!r}: must be one of "
                             + ", ".join(RESOLUTIONS))
        declare_from_vehicle(self, "mach", float(self.vehicle.flight.mach),
                             descriptor("free-stream Mach number of the Cp view", kind=DOUBLE,
                                        float_range=(0.0, highest_mach())))
        declare_from_vehicle(self, "alpha_deg", float(self.vehicle.flight.alpha_deg),
                             descriptor("incidence of the Cp view, deg", kind=DOUBLE,
                                        float_range=limits.ALPHA_DEG.as_tuple))
        self.declare_parameter("exaggeration", viz.DEFAULT_EXAGGERATION,
                               descriptor("display scale of the deflection (z = k·y)",
                                          kind=DOUBLE, float_range=(1e-6, 1e6)))
        self.declare_parameter("decimation", 1,
                               descriptor("publish the axis every n-th state sample",
                                          kind=INTEGER, int_range=(1, 1_000_000)))
        self.surface_publisher = contract_publisher(self, MarkerArray, topics.VIZ_SURFACE)
        self.deformation_publisher = contract_publisher(self, MarkerArray, topics.VIZ_DEFORMATION)
        self.stations_x: Any = None
        self._count = 0
        self._lock = threading.Lock()
        self._solver: threading.Thread | None = None
        self._closing = False
        self._closing_lock = threading.Lock()
        self._held: list[JointState] = []
        self.not_drawn = 0  # samples received but not drawn (no station positions, malformed)
        subscribe = self.auth.subscribe
        subscribe(Float64MultiArray, topics.MODES, self._on_modes,
                  topics.qos_profile(topics.MODES))
        subscribe(Float64MultiArray, topics.LOADS, self._on_loads,
                  topics.qos_profile(topics.LOADS))
        subscribe(JointState, topics.STATE, self._on_state,
                  topics.make_qos(topics.STATE_DEPTH, reliable=False))
        self.runs_seen = 0
        subscribe(DiagnosticStatus, topics.RUN_INFO, self._on_run_info,
                  topics.qos_profile(topics.RUN_INFO))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        # In a graph that shares panel solutions between its processes (core.aero.solver's
        # SOLUTION_DIR_ENV) the panel-loads node solves the same mesh: the surface waits for its
        # loads and reads that solution instead of solving beside it (bounded: alone, it solves).
        self._surface_waits = bool(os.environ.get(SOLUTION_DIR_ENV))
        self._surface_timer: Any = None
        if self._surface_waits:
            self._surface_timer = self.create_timer(SURFACE_WAIT_S, self._surface_after_loads)
        else:
            self._solve_surface()

    # -- surface -------------------------------------------------------------------------------
    def _surface_after_loads(self) -> None:
        """The first surface solve, once the loads arrived (or SURFACE_WAIT_S passed)."""
        if not self._surface_waits:
            return
        self._surface_waits = False
        if self._surface_timer is not None:
            self._surface_timer.cancel()
        self._solve_surface()

    def _solve_surface(self) -> None:
        """Solve in a thread: a fine mesh takes seconds and the axis must keep flowing."""
        mach = float(parameter_value(self, "mach"))
        alpha = float(parameter_value(self, "alpha_deg"))

        def work() -> None:
            try:
                message = surface_message(self.vehicle, self.resolution, mach, alpha)
            except Exception as err:  # a failed solve must not take the node down
                self.get_logger().error(f"surface: panel solve failed: {err}")
                return
            with self._closing_lock:  # close() may be destroying the node meanwhile
                if self._closing:
                    return
                self.auth.publish(self.surface_publisher, message)
            self.get_logger().info(f"surface published: M = {mach:g}, α = {alpha:g}°")

        self._solver = threading.Thread(target=work, name="viz-surface", daemon=True)
        self._solver.start()

    def close(self) -> None:
        """Before the node is destroyed: a surface solve still running must not publish; the
        readers get what was published; the samples not drawn are said."""
        with self._closing_lock:
            self._closing = True
        if self._solver is not None:
            self._solver.join(timeout=0.1)
        close_publishers(self, [self.surface_publisher, self.deformation_publisher,
                          self.auth.publisher])
        not_drawn = self.not_drawn + len(self._held)
        if not_drawn:
            self.get_logger().warning(
                f"{not_drawn} of {self._count} state samples received were not drawn")

    def _validate(self, parameters: Sequence[Any]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name in ("mach", "alpha_deg", "exaggeration") and not math.isfinite(
                    float(parameter.value)):
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name}: must be finite")
        return SetParametersResult(successful=True)

    def _apply(self, parameters: Sequence[Any]) -> None:
        if any(p.name in ("mach", "alpha_deg") for p in parameters):
            self._surface_waits = False  # solved now, at the new condition
            self._solve_surface()

    # -- deformed axis -------------------------------------------------------------------------
    def _set_stations(self, x: Any) -> None:
        with self._lock:
            self.stations_x = x
        held, self._held = self._held, []
        for msg in held:
            self._draw(msg)

    def _on_modes(self, msg: Float64MultiArray) -> None:
        try:
            x, _, _ = messages.modes_from_message(msg)
        except messages.MalformedMessageError as err:
            self.get_logger().warning(f"{topics.MODES}: skipped ({err})")
            return
        self._set_stations(x)

    def _on_loads(self, msg: Float64MultiArray) -> None:
        self._surface_after_loads()
        if self.stations_x is not None:
            return  # the modes' stations are the structure's; loads only stand in until then
        try:
            loads = messages.loads_from_message(msg, math.nan, math.nan)
        except messages.MalformedMessageError as err:
            self.get_logger().warning(f"{topics.LOADS}: skipped ({err})")
            return
        self._set_stations(loads.stations_x)

    def _on_run_info(self, msg: DiagnosticStatus) -> None:
        self.runs_seen += 1

    def _on_state(self, msg: JointState) -> None:
        self._count += 1
        if (self._count - 1) % int(parameter_value(self, "decimation")):
            return
        if self.stations_x is None:
            self._held.append(msg)  # drawn once the station positions arrive
            if len(self._held) > HELD_SAMPLES:
                self._held.pop(0)
                self.not_drawn += 1
            return
        self._draw(msg)

    def _draw(self, msg: JointState) -> None:
        with self._lock:
            x = self.stations_x
        try:
            sample = messages.state_from_message(msg)
        except messages.MalformedMessageError as err:
            self.not_drawn += 1
            self.get_logger().warning(f"{topics.STATE}: skipped ({err})")
            return
        if sample.deflection.size != x.size:
            self.not_drawn += 1
            self.get_logger().warning(
                f"{topics.STATE}: {sample.deflection.size} stations, the modes have {x.size}")
            return
        self.auth.publish(self.deformation_publisher, viz.deformation_markers(
            x, sample.deflection, time_s=sample.t, run_id=sample.run_id,
            exaggeration=float(parameter_value(self, "exaggeration"))))


def main(args: Sequence[str] | None = None) -> int:
    return run_node(VizNode, args)


if __name__ == "__main__":
    sys.exit(main())
