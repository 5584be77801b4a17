"""Every node of the launchdiv graph, once: its name, module, class and role.

setup.py (console scripts), the graph (launchdiv_ros.runtime.graph), the launch file and the
params.yaml
test all read this table; a new node is added here and nowhere else. Plain data: importing it
imports no ROS package (setup.py loads this file on its own).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NodeSpec:
    """One node: ``name`` (the ROS node name and its params.yaml section), ``module`` (under
    launchdiv_ros.nodes, also the console script), ``class_name``; ``stream_reader``: the
    response node waits for it by name before a sweep (it must see every sample);
    ``recorder``: the bag writer, stopped last."""

    name: str
    module: str
    class_name: str
    stream_reader: bool = False
    recorder: bool = False

    @property
    def executable(self) -> str:
        return self.module


PANEL_LOADS = NodeSpec("panel_loads_node", "panel_loads_node", "PanelLoadsNode")
MODAL_BASIS = NodeSpec("modal_basis_node", "modal_basis_node", "ModalBasisNode")
RESPONSE = NodeSpec("structural_response_node", "structural_response_node",
                    "StructuralResponseNode")
MONITOR = NodeSpec("divergence_monitor_node", "divergence_monitor_node", "DivergenceMonitorNode",
                   stream_reader=True)
# The 3D view: waited for at the start, so it sees every run, but it reads the stream best effort
# and never holds it back.
VIZ = NodeSpec("viz_node", "viz_node", "VizNode", stream_reader=True)
# The flight margin (launchdiv run --trajectory): the envelope and the planned flight as
# telemetry, and the live margin; neither reads the response's stream.
FLIGHT_PLAN = NodeSpec("flight_plan_node", "flight_plan_node", "FlightPlanNode")
FLIGHT_MARGIN = NodeSpec("flight_margin_node", "flight_margin_node", "FlightMarginNode")
RECORDER = NodeSpec("recorder", "recorder_node", "RecorderNode", stream_reader=True,
                    recorder=True)

NODES: tuple[NodeSpec, ...] = (PANEL_LOADS, MODAL_BASIS, RESPONSE, MONITOR, VIZ, FLIGHT_PLAN,
                               FLIGHT_MARGIN, RECORDER)
# The node name of the live Foxglove bridge `launchdiv run --foxglove` starts in its own process.
FOXGLOVE_BRIDGE = "launchdiv_foxglove_bridge"


def by_name(name: str) -> NodeSpec:
    for spec in NODES:
        if spec.name == name:
            return spec
    raise KeyError(name)
