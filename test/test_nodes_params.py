"""config/params.yaml loads into every node with --ros-args --params-file, covers every declared
parameter, and a node refuses a value outside its descriptor over the parameter service while it
keeps running (a node process, a client in this one)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import ros_helpers as rh
import yaml

pytestmark = pytest.mark.ros

rh.isolate_this_process()

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

PARAMS = Path(__file__).resolve().parents[1] / "config" / "params.yaml"
HAVE_AERO = importlib.util.find_spec("launchdiv_ros.core.aero") is not None and hasattr(
    importlib.import_module("launchdiv_ros.core.aero"), "station_loads"
)

BUILTIN = {"use_sim_time", "start_type_description_service"}  # rclpy declares these
NODES = {
    "modal_basis_node": ("launchdiv_ros.nodes.modal_basis_node", "ModalBasisNode"),
    "structural_response_node": (
        "launchdiv_ros.nodes.structural_response_node", "StructuralResponseNode",
    ),
    "divergence_monitor_node": (
        "launchdiv_ros.nodes.divergence_monitor_node", "DivergenceMonitorNode",
    ),
    "panel_loads_node": ("launchdiv_ros.nodes.panel_loads_node", "PanelLoadsNode"),
}


def test_params_file_sets_and_covers_every_parameter() -> None:
    document = yaml.safe_load(PARAMS.read_text())
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(PARAMS)], context=context,
               domain_id=rh.DOMAIN_ID)
    try:
        for name, (module, cls_name) in NODES.items():
            if name == "panel_loads_node" and not HAVE_AERO:
                continue
            cls = getattr(importlib.import_module(module), cls_name)
            node = cls(context=context)
            try:
                expected = document[name]["ros__parameters"]
                declared = set(node._parameters) - BUILTIN
                assert declared == set(expected), name
                for key, value in expected.items():
                    got = node.get_parameter(key).value
                    if isinstance(value, list):
                        assert list(got) == pytest.approx(value), (name, key)
                    else:
                        assert got == value, (name, key)
                for key in declared:
                    desc = node.describe_parameter(key)
                    assert desc.description, (name, key)
            finally:
                close = getattr(node, "close", None)
                if close:
                    close()
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_parameter_service_refuses_out_of_range_and_the_node_keeps_running() -> None:
    from rclpy.parameter_client import AsyncParameterClient

    process = rh.node_process("modal_basis_node", {"mode_count": 4})
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=rh.DOMAIN_ID)
    node = rclpy.create_node("param_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = AsyncParameterClient(node, "modal_basis_node")
    try:
        assert rh.spin_until(executor, client.services_are_ready, 20.0), "no parameter service"

        def call(parameters):
            future = client.set_parameters(parameters)
            assert rh.spin_until(executor, future.done, 10.0)
            return future.result().results

        (refused,) = call([Parameter("mode_count", value=500)])
        assert not refused.successful and "out of range" in refused.reason.lower()
        (read_only,) = call([Parameter("config", value="/tmp/x.yaml")])
        assert not read_only.successful and read_only.reason
        (wrong_type,) = call([Parameter("mode_count", value="nine")])
        assert not wrong_type.successful and wrong_type.reason
        assert process.poll() is None, "the node died after a refused set"
        future = client.get_parameters(["mode_count"])
        assert rh.spin_until(executor, future.done, 10.0)
        assert future.result().values[0].integer_value == 4
        (accepted,) = call([Parameter("mode_count", value=6)])
        assert accepted.successful
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        output = rh.stop_process(process)
    assert process.returncode == 0, output
    assert "published 4 modes" in output and "published 6 modes" in output
