"""config/params.yaml loads into every node with --ros-args --params-file, covers every declared
parameter, and a node refuses a value outside its descriptor over the parameter service while it
keeps running (a node process, a client in this one)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import ros_helpers as rh
import yaml

from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.nodes.registry import NODES as REGISTRY

pytestmark = pytest.mark.ros


import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

PARAMS = Path(__file__).resolve().parents[1] / "config" / "params.yaml"

BUILTIN = {"use_sim_time", "start_type_description_service"}  # rclpy declares these
SAMPLE = Path(__file__).resolve().parents[1] / "config" / "sample_vehicle.yaml"
# The sample vehicle's own numbers, read from its YAML (not through load_vehicle): the λ sweep
# is start … stop in steps, stop included.
_SAMPLE_DOC = yaml.safe_load(SAMPLE.read_text())
_SAMPLE_VEHICLE = load_vehicle(str(SAMPLE))
_SWEEP = _SAMPLE_DOC["analysis"]["lambda_sweep"]
SAMPLE_LAMBDAS = [
    _SWEEP["start"] + k * _SWEEP["step"]
    for k in range(round((_SWEEP["stop"] - _SWEEP["start"]) / _SWEEP["step"]) + 1)
]
FROM_VEHICLE = {
    ("panel_loads_node", "mach"): _SAMPLE_DOC["flight"]["mach"],
    # the sample sets no coupling: the default, the paper's strip loads
    ("panel_loads_node", "aero_coupling"): "strip",
    ("structural_response_node", "aero_coupling"): "strip",
    ("viz_node", "mach"): _SAMPLE_DOC["flight"]["mach"],
    ("viz_node", "alpha_deg"): _SAMPLE_DOC["flight"]["alpha_deg"],
    ("modal_basis_node", "mode_count"): _SAMPLE_DOC["analysis"]["modes"],
    ("structural_response_node", "lambda_values"): SAMPLE_LAMBDAS,
    ("structural_response_node", "alpha_deg"): _SAMPLE_DOC["flight"]["alpha_deg"],
    ("structural_response_node", "reference_lambda"): _SAMPLE_DOC["flight"]["reference_lambda"],
    ("structural_response_node", "alpha_study_deg"): _SAMPLE_DOC["analysis"]["alpha_study_deg"],
    # the times as the node resolves them (the sample gives end_time and compare_time as auto)
    **{("structural_response_node", key): float(getattr(_SAMPLE_VEHICLE.analysis, key))
       for key in ("time_step", "end_time", "compare_time")},
}


def is_unset(value) -> bool:
    """The params file's "from the vehicle file" markers: .nan, [], a 0 count and "" for a
    choice."""
    return value == [] or value == "" or (type(value) is int and value == 0) or (
        isinstance(value, float) and math.isnan(value))
# Every node of the registry but the recorder (its section is read by its own main()).
NODES = {spec.name: (f"launchdiv_ros.nodes.{spec.module}", spec.class_name)
         for spec in REGISTRY if not spec.recorder}


def test_params_file_has_a_section_for_every_node_of_the_registry() -> None:
    document = yaml.safe_load(PARAMS.read_text())
    assert set(document) == {spec.name for spec in REGISTRY}


def test_params_file_sets_and_covers_every_parameter() -> None:
    document = yaml.safe_load(PARAMS.read_text())
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(PARAMS)], context=context,
               domain_id=rh.DOMAIN_ID)
    try:
        for name, (module, cls_name) in NODES.items():
            cls = getattr(importlib.import_module(module), cls_name)
            node = cls(context=context)
            try:
                expected = document[name]["ros__parameters"]
                declared = set(node._parameters) - BUILTIN
                assert declared == set(expected), name
                for key, value in expected.items():
                    if value == [] and (name, key) not in FROM_VEHICLE:
                        # an empty list in a params file leaves a list parameter unset
                        assert not node.get_parameter_or(key, None).value, (name, key)
                        continue
                    got = node.get_parameter(key).value
                    if (name, key) in FROM_VEHICLE:  # "from the vehicle file": its value
                        assert is_unset(value), (name, key)
                        want = FROM_VEHICLE[name, key]
                        if isinstance(want, list):
                            assert list(got) == pytest.approx(want, rel=1e-15), (name, key)
                        else:
                            assert got == want, (name, key)
                    elif isinstance(value, list):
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


def test_params_file_keeps_no_number_the_vehicle_file_owns() -> None:
    document = yaml.safe_load(PARAMS.read_text())
    for name, key in FROM_VEHICLE:
        assert is_unset(document[name]["ros__parameters"][key]), (name, key)


def _response_node(overrides=()):
    """A response node from params.yaml and the sample, with constructor overrides."""
    from launchdiv_ros.nodes.structural_response_node import StructuralResponseNode

    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(PARAMS)], context=context,
               domain_id=rh.DOMAIN_ID)
    try:
        return context, StructuralResponseNode(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides])
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise


def _close(context, node) -> None:
    node.close()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_params_file_and_sample_give_the_sample_sweep_and_explicit_overrides_win() -> None:
    context, node = _response_node()
    try:
        assert list(node.get_parameter("lambda_values").value) == SAMPLE_LAMBDAS
        assert SAMPLE_LAMBDAS[0] == 100000.0 and SAMPLE_LAMBDAS[-1] == 130000.0
        assert node.get_parameter("reference_lambda").value == 1757.8
    finally:
        _close(context, node)
    context, node = _response_node([("lambda_values", [1.0e3, 2.0e3]), ("alpha_deg", -3.0),
                                    ("reference_lambda", 1500.0)])
    try:
        assert list(node.get_parameter("lambda_values").value) == [1.0e3, 2.0e3]
        assert node.get_parameter("alpha_deg").value == -3.0
        assert node.get_parameter("reference_lambda").value == 1500.0
        assert node.get_parameter("time_step").value == _SAMPLE_DOC["analysis"]["time_step"]
    finally:
        _close(context, node)


@pytest.mark.parametrize("key, value", [("alpha_deg", 45.0), ("time_step", 2.0),
                                        ("reference_lambda", -1.0)])
def test_out_of_range_override_is_refused(key, value) -> None:
    from rclpy.exceptions import InvalidParameterValueException

    with pytest.raises(InvalidParameterValueException, match="out of range"):
        _response_node([(key, value)])


def test_unset_marker_set_at_runtime_is_refused_and_the_value_stays() -> None:
    context, node = _response_node()
    try:
        (result,) = node.set_parameters([Parameter("alpha_deg", value=math.nan)])
        assert not result.successful and result.reason
        (result,) = node.set_parameters([Parameter("lambda_values", value=[1.0e3])])
        assert result.successful
        assert node.get_parameter("alpha_deg").value == _SAMPLE_DOC["flight"]["alpha_deg"]
    finally:
        _close(context, node)


def test_panel_loads_node_with_params_file_solves_at_the_vehicle_mach() -> None:
    from launchdiv_ros.nodes.panel_loads_node import PanelLoadsNode

    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(PARAMS)], context=context,
               domain_id=rh.DOMAIN_ID)
    try:
        node = PanelLoadsNode(context=context,
                              parameter_overrides=[Parameter("resolution", value="coarse")])
        try:
            assert node.get_parameter("mach").value == _SAMPLE_DOC["flight"]["mach"]
            assert node.loads.mach == _SAMPLE_DOC["flight"]["mach"]  # what the solver used
            (result,) = node.set_parameters([Parameter("mach", value=0.5)])
            assert result.successful and node.loads.mach == 0.5  # an explicit set still wins
            (result,) = node.set_parameters([Parameter("mach", value=4.0)])
            assert not result.successful and "out of range" in result.reason.lower()
            assert node.loads.mach == 0.5
            # refused by the solve itself (ResolveOnChange), with the solver's reason
            (result,) = node.set_parameters([Parameter("resolution", value="ultra")])
            assert not result.successful and "resolution = 'ultra'" in result.reason
            assert node.get_parameter("resolution").value == "coarse"
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_launchdiv_run_passes_only_the_command_line_overrides() -> None:
    from launchdiv_ros.runtime.graph import graph_parameters

    plain = graph_parameters("/v.yaml", "/out")
    owned = {key for _, key in FROM_VEHICLE}
    for node, values in plain.items():
        assert not owned & set(values), node
    assert "real_time_factor" not in plain["structural_response_node"]
    given = graph_parameters("/v.yaml", None, lambda_values=[1.0e3], alpha_deg=2.0,
                             real_time_factor=1.0)
    response = given["structural_response_node"]
    assert response["lambda_values"] == [1.0e3] and response["alpha_deg"] == 2.0
    assert response["real_time_factor"] == 1.0 and "time_step" not in response


def test_response_node_with_the_panel_coupling_refuses_to_start_until_it_has_the_matrices() -> None:
    """The loads and the modes are there, the panel-coupled matrices not yet: ~/start is refused
    and says what it waits for; once matrices of another basis size arrive it says that; with
    those of its basis only the readers params.yaml requires are left to wait for."""
    from launchdiv_ros.core.aero.coupling import modal_matrices
    from launchdiv_ros.core.aero.methods import station_loads
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.interfaces import messages

    context, node = _response_node([("aero_coupling", "panel"), ("lambda_values", [1.0e3]),
                                    ("real_time_factor", 0.0)])
    try:
        assert node.aero_coupling == "panel"
        vehicle = node.vehicle
        basis = modal_basis(vehicle.structure, vehicle.analysis.modes)
        node.loads = station_loads(vehicle, resolution="coarse")
        node.basis = basis
        accepted, reason = node.start_sweep()
        assert not accepted
        assert reason == "waiting for /launchdiv/aero/modal_stiffness (aero_coupling panel)"
        other = modal_matrices(vehicle, modal_basis(vehicle.structure, 4), resolution="coarse")
        node._on_matrices(messages.modal_matrices_to_message(other))
        accepted, reason = node.start_sweep()
        assert not accepted and "of the 9 modes of the basis (it holds 4)" in reason
        node._on_matrices(messages.modal_matrices_to_message(
            modal_matrices(vehicle, basis, resolution="coarse")))
        assert node._matrices(basis).mode_count == basis.count
        assert node._not_ready().startswith("waiting for divergence_monitor_node")
    finally:
        _close(context, node)
