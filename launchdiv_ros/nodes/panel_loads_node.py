"""panel_loads_node: the station load slopes of the vehicle, latched on /launchdiv/aero/loads.

Parameters (docs/interfaces.md): ``config`` (vehicle YAML, read-only; empty = the sample vehicle),
``mach`` (free-stream Mach number within an aerodynamic method's range, core.aero.methods;
NaN = the vehicle's flight.mach),
``resolution`` (panel mesh resolution), ``aero_coupling`` (read-only; empty = the vehicle's
analysis.aero_coupling). Changing
``mach`` or ``resolution`` re-solves the panel problem before the change is accepted: a value the
solver refuses is refused with its reason and the previous loads stay published.

With ``aero_coupling`` panel the node also subscribes to the latched mode shapes
(/launchdiv/structure/modes) and publishes, latched, the panel coupling's generalised
aerodynamic matrices of those modes on /launchdiv/aero/modal_stiffness (core.aero.methods
solves them on the loads' factorisation), again after every re-solve.

The node computes nothing itself: core.aero.station_loads solves, launchdiv_ros.interfaces.messages
converts.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from launchdiv_ros.core.aero.methods import check_panel_coupling, highest_mach
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.loads import AERO_COUPLINGS, StationLoads
from launchdiv_ros.core.modal import ModeShapes
from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    DOUBLE,
    STRING,
    ResolveOnChange,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    declare_from_vehicle,
    descriptor,
    graph_key_of,
    run_node,
    vehicle_path,
)

if TYPE_CHECKING:
    from launchdiv_ros.core.vehicle import Vehicle

NODE_NAME = "panel_loads_node"


def resolutions() -> tuple[str, ...]:
    """Mesh resolutions the panel solver accepts."""
    from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS

    return RESOLUTION_PRESETS


def solve_loads(vehicle: Vehicle, mach: float, resolution: str) -> Any:
    """The station loads at the given Mach number and mesh resolution, by the aerodynamic method
    that covers the Mach number (core.aero.methods)."""
    from launchdiv_ros.core.aero.methods import station_loads

    return station_loads(vehicle, mach=mach, resolution=resolution)


class PanelLoadsNode(Node):
    """Publishes the station load slopes, latched; re-solves when mach or resolution change."""

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        config = self.declare_parameter(
            "config", "", descriptor("vehicle YAML file (empty: the sample vehicle)",
                                     kind=STRING, read_only=True)
        ).value
        self.vehicle = load_vehicle(vehicle_path(config))
        self.resolution_choices = resolutions()
        mach = declare_from_vehicle(
            self, "mach", float(self.vehicle.flight.mach),
            descriptor("free-stream Mach number (an aerodynamic method must cover it)",
                       kind=DOUBLE, float_range=(0.0, highest_mach())),
        )
        resolution = self.declare_parameter(
            "resolution",
            "default",
            descriptor("panel mesh resolution", kind=STRING,
                       constraints="one of " + ", ".join(self.resolution_choices)),
        ).value
        self._check_resolution(resolution)
        self.aero_coupling = declare_from_vehicle(
            self, "aero_coupling", self.vehicle.analysis.aero_coupling,
            descriptor("strip, or panel: also publish the modes' panel-coupled aerodynamic "
                       "matrices", kind=STRING, constraints="one of " + ", ".join(AERO_COUPLINGS),
                       read_only=True))
        if self.aero_coupling not in AERO_COUPLINGS:
            raise InputError(f"aero_coupling = {self.aero_coupling!r}: must be one of "
                             f"{', '.join(AERO_COUPLINGS)}")
        if self.aero_coupling == "panel":
            check_panel_coupling(mach, "aero_coupling")
        self.publisher = contract_publisher(self, Float64MultiArray, topics.LOADS)
        # what the slopes are normalised on, so a bag alone carries it (the report's boundary)
        self.reference_publisher = contract_publisher(self, Float64MultiArray, topics.REFERENCE)
        self.loads = solve_loads(self.vehicle, mach, resolution)
        self.shapes: ModeShapes | None = None
        self.matrices_publisher = None
        if self.aero_coupling == "panel":
            self.matrices_publisher = contract_publisher(self, Float64MultiArray,
                                                         topics.MODAL_STIFFNESS)
            self.auth.subscribe(Float64MultiArray, topics.MODES, self._on_modes,
                                topics.qos_profile(topics.MODES))
        ResolveOnChange(self, {"mach", "resolution"}, self._solve, self._commit)
        self.publish()

    def _check_resolution(self, resolution: str) -> None:
        if resolution not in self.resolution_choices:
            raise InputError(
                f"resolution = {resolution!r}: must be one of {', '.join(self.resolution_choices)}"
            )

    def publish(self) -> None:
        """Publish the current loads (latched)."""
        ref = self.vehicle.reference
        self.auth.publish(self.reference_publisher, messages.reference_to_message(
            float(ref.diameter), float(ref.area), float(self.loads.mach)))
        self.auth.publish(self.publisher, messages.loads_to_message(self.loads))
        self.get_logger().info(
            f"published {self.loads.stations_x.size} station load slopes at M = "
            f"{self.loads.mach:g}: C_Nα = {self.loads.total_cn_alpha:.4f} /rad, "
            f"x_cp = {self.loads.x_cp:.4f} m"
        )

    def _on_modes(self, msg: Float64MultiArray) -> None:
        try:
            x, deflection, slope = messages.modes_from_message(msg)
        except InputError as err:
            self.get_logger().warning(f"skipped a malformed message on {topics.MODES}: {err}")
            return
        self.shapes = ModeShapes(x, deflection, slope)
        self.publish_matrices()

    def publish_matrices(self) -> None:
        """The panel coupling's matrices of the last modes received, on the current loads'
        mesh and Mach number (latched); nothing before the modes arrive."""
        if self.matrices_publisher is None or self.shapes is None:
            return
        from launchdiv_ros.core.aero.methods import modal_matrices

        try:
            matrices = modal_matrices(self.vehicle, self.shapes, float(self.loads.mach),
                                      str(self.get_parameter("resolution").value),
                                      "aero_coupling")
        except InputError as err:
            self.get_logger().error(f"no panel-coupled matrices for these modes: {err}")
            return
        self.auth.publish(self.matrices_publisher, messages.modal_matrices_to_message(matrices))
        self.get_logger().info(f"published the panel-coupled matrices of "
                               f"{matrices.mode_count} modes at M = {self.loads.mach:g}")

    def _solve(self, wanted: dict[str, Any]) -> StationLoads:
        # Solved before the change is accepted: a Mach number the solver refuses is refused with
        # its reason.
        mach = float(wanted.get("mach", self.get_parameter("mach").value))
        resolution = str(wanted.get("resolution", self.get_parameter("resolution").value))
        self._check_resolution(resolution)
        if self.aero_coupling == "panel":
            check_panel_coupling(mach, "aero_coupling")
        return solve_loads(self.vehicle, mach, resolution)

    def _commit(self, loads: StationLoads) -> None:
        self.loads = loads
        self.publish()
        self.publish_matrices()

    def close(self) -> None:
        close_publishers(self, [p for p in (self.publisher, self.reference_publisher,
                                            self.matrices_publisher, self.auth.publisher)
                                if p is not None])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(PanelLoadsNode, args)


if __name__ == "__main__":
    sys.exit(main())
