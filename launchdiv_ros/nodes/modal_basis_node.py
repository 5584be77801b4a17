"""modal_basis_node: the vehicle's modal basis, latched on /launchdiv/structure/{frequencies,modes}.

Parameters (docs/interfaces.md): ``config`` (vehicle YAML, read-only; empty = the sample vehicle),
``mode_count`` (modes retained, the two rigid modes included; 2 … the structure's degrees of
freedom; 0 = the vehicle's analysis.modes). Changing ``mode_count`` recomputes and
republishes the basis.

The node computes nothing itself: core.modal.modal_basis solves, launchdiv_ros.interfaces.messages
converts.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.interfaces.messages import structure_to_message
from launchdiv_ros.nodes._base import (
    INTEGER,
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
    from launchdiv_ros.core.modal import ModalBasisLike
    from launchdiv_ros.core.tmm import StructureLike

NODE_NAME = "modal_basis_node"


def solve_basis(structure: StructureLike, count: int) -> Any:
    """core.modal.modal_basis with ``count`` modes (rigid ones included)."""
    from launchdiv_ros.core.modal import modal_basis

    return modal_basis(structure, count=count)


class ModalBasisNode(Node):
    """Publishes frequencies (rad/s) and mode shapes, latched; recomputes on mode_count."""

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
        dof = int(self.vehicle.structure.degrees_of_freedom)
        count = declare_from_vehicle(
            self, "mode_count", int(self.vehicle.analysis.modes),
            descriptor("modes retained, the two rigid modes included", kind=INTEGER,
                       int_range=(2, dof)),
        )
        self.frequencies_publisher = contract_publisher(self, Float64MultiArray, topics.FREQUENCIES)
        self.modes_publisher = contract_publisher(self, Float64MultiArray, topics.MODES)
        # the lumped structure too, latched, so a bag alone can draw Fig. 1
        self.structure_publisher = contract_publisher(self, Float64MultiArray, topics.STRUCTURE)
        self.basis = solve_basis(self.vehicle.structure, count)
        ResolveOnChange(
            self, {"mode_count"},
            lambda wanted: solve_basis(self.vehicle.structure, int(wanted["mode_count"])),
            self._commit)
        self.publish()

    def publish(self) -> None:
        """Publish the current basis: frequencies first, then the shapes (both latched)."""
        publish = self.auth.publish
        publish(self.frequencies_publisher, messages.frequencies_to_message(self.basis.frequencies))
        publish(self.modes_publisher, messages.modes_to_message(self.basis))
        publish(self.structure_publisher, structure_to_message(self.vehicle.structure))
        omega = self.basis.frequencies
        self.get_logger().info(
            f"published {len(omega)} modes, ω = "
            + ", ".join(f"{w:.4g}" for w in omega)
            + " rad/s"
        )

    def _commit(self, basis: ModalBasisLike) -> None:
        self.basis = basis
        self.publish()

    def close(self) -> None:
        close_publishers(self, [self.frequencies_publisher, self.modes_publisher,
                          self.structure_publisher, self.auth.publisher])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ModalBasisNode, args)


if __name__ == "__main__":
    sys.exit(main())
