"""Response + monitor nodes on synthetic inputs: online verdicts equal the offline sweep, malformed
messages are skipped, out-of-range parameters refused, a killed response node gives STALE.

The source of loads and modal basis is a test node publishing the messages of a 4-station
synthetic vehicle (test/ros_helpers.py), so these tests do not depend on the panel or TMM solvers.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest
import ros_helpers as rh

from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.interfaces._common import layout

pytestmark = pytest.mark.ros


import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64MultiArray  # noqa: E402

from launchdiv_ros.core.divergence import divergence_sweep  # noqa: E402
from launchdiv_ros.nodes.divergence_monitor_node import DivergenceMonitorNode  # noqa: E402
from launchdiv_ros.nodes.structural_response_node import StructuralResponseNode  # noqa: E402

DT, END, COMPARE, REFERENCE = 0.001, 0.018, 0.015, 40_000.0


class Probe:
    """A test node: publishes the synthetic inputs, records status and the unstable flag."""

    def __init__(self, context, name: str = "probe") -> None:
        self.node = rclpy.create_node(name, context=context)
        self.statuses: list[messages.SweepVerdict] = []
        self.unstable: list[bool] = []
        pub = self.node.create_publisher
        self.loads = pub(Float64MultiArray, topics.LOADS, topics.qos_profile(topics.LOADS))
        self.freq = pub(Float64MultiArray, topics.FREQUENCIES,
                        topics.qos_profile(topics.FREQUENCIES))
        self.modes = pub(Float64MultiArray, topics.MODES, topics.qos_profile(topics.MODES))
        self.run_info = pub(DiagnosticStatus, topics.RUN_INFO, topics.qos_profile(topics.RUN_INFO))
        self.state = pub(JointState, topics.STATE, topics.qos_profile(topics.STATE))
        self.node.create_subscription(
            DiagnosticArray, topics.STATUS,
            lambda m: self.statuses.append(messages.sweep_from_message(m)),
            topics.qos_profile(topics.STATUS),
        )
        self.node.create_subscription(
            Bool, topics.UNSTABLE, lambda m: self.unstable.append(bool(m.data)),
            topics.qos_profile(topics.UNSTABLE),
        )

    def publish_inputs(self) -> None:
        basis = rh.synthetic_basis()
        self.loads.publish(messages.loads_to_message(rh.synthetic_loads()))
        self.freq.publish(messages.frequencies_to_message(basis.frequencies))
        self.modes.publish(messages.modes_to_message(basis))

    def final(self, sweep_id: str | None = None) -> messages.SweepVerdict | None:
        for status in reversed(self.statuses):
            if sweep_id is None or status.sweep_id == sweep_id:
                return status
        return None


def response_overrides(**extra) -> list[Parameter]:
    values = dict(lambda_values=list(rh.SYN_LAMBDAS), alpha_deg=rh.SYN_ALPHA_DEG, time_step=DT,
                  end_time=END, compare_time=COMPARE, reference_lambda=REFERENCE,
                  real_time_factor=0.0, required_readers=["divergence_monitor_node"])
    values.update(extra)
    return [Parameter(k, value=v) for k, v in values.items()]


def test_online_verdicts_equal_the_offline_sweep_and_malformed_input_is_skipped(context) -> None:
    probe = Probe(context)
    monitor = DivergenceMonitorNode(context=context)
    response = StructuralResponseNode(
        context=context, parameter_overrides=response_overrides(autostart=True)
    )
    executor = SingleThreadedExecutor(context=context)
    for node in (probe.node, monitor, response):
        executor.add_node(node)
    try:
        # Malformed inputs first: a loads table with two columns, a modes cube whose dims are
        # swapped, a state sample of an unknown run, a run info without its keys.
        bad = Float64MultiArray()
        bad.layout = layout([("station", 4), ("x_m,cn_alpha_per_rad", 2)])
        bad.data = [0.0] * 8
        probe.loads.publish(bad)
        good_modes = messages.modes_to_message(rh.synthetic_basis())
        good_modes.layout.dim[0].label, good_modes.layout.dim[1].label = "station", "mode"
        probe.modes.publish(good_modes)
        probe.run_info.publish(DiagnosticStatus(name=topics.RUN_INFO_NAME))
        assert rh.spin_until(executor, lambda: response.malformed >= 2 and monitor.malformed >= 1,
                             10.0)
        assert response.loads is None and response.basis is None
        assert response.start_sweep() == (False, f"{topics.START_NOT_READY}waiting for "
                                                 f"{topics.LOADS}")

        probe.publish_inputs()
        assert rh.spin_until(executor, lambda: response.sweeps_started == 1, 10.0)
        assert rh.spin_until(
            executor, lambda: (s := probe.final()) is not None and s.complete, 20.0
        ), "the sweep did not complete"
        # A sample of a known run with the wrong number of stations is skipped, not counted.
        run_id = next(iter(monitor.runs))
        before = (monitor.malformed, monitor.runs[run_id].samples)
        probe.state.publish(messages.state_to_message(
            run_id, 0.019, [0.0] * 3, [0.0] * 3, [0.1] * 3, topics.station_names(3)))
        assert rh.spin_until(executor, lambda: monitor.malformed == before[0] + 1, 5.0)
        assert monitor.runs[run_id].samples == before[1]
    finally:
        response.close()
        for node in (response, monitor, probe.node):
            executor.remove_node(node)
            node.destroy_node()

    online = probe.final()
    offline = divergence_sweep(rh.synthetic_basis(), rh.synthetic_loads(), rh.SYN_LAMBDAS,
                               math.radians(rh.SYN_ALPHA_DEG), DT, END, COMPARE, REFERENCE)
    assert online.state == topics.SWEEP_COMPLETE and online.run_count == len(rh.SYN_LAMBDAS)
    assert [r.lambda_N for r in online.runs] == list(rh.SYN_LAMBDAS)
    steps = round(END / DT) + 1
    for run, ref in zip(online.runs, offline.runs, strict=True):
        # Δφ to round-off: the same stepper, the same times t = i·Δt, the same interpolation.
        assert run.delta_phi_rad == pytest.approx(ref.delta_phi, abs=1e-14, rel=1e-12)
        assert run.phi_nose_rad == pytest.approx(ref.criterion.phi_nose, abs=1e-14, rel=1e-12)
        assert run.phi_tail_rad == pytest.approx(ref.criterion.phi_tail, abs=1e-14, rel=1e-12)
        assert run.phi_initial_rad == ref.criterion.phi_initial
        assert (run.state == topics.STATE_STABLE) == ref.stable
        assert run.lost_samples == 0 and run.samples >= round(COMPARE / DT) + 1
        assert run.samples <= steps
    assert offline.bracketed and online.bracketed
    assert online.lambda_div_N == pytest.approx(offline.lambda_div, rel=1e-12)
    assert online.margin_percent == pytest.approx(offline.margin_percent, rel=1e-10)
    assert probe.unstable[-1] is True  # the λ = 1e5 N run is unstable


def test_out_of_range_parameters_are_refused_with_a_reason(context) -> None:
    response = StructuralResponseNode(context=context, parameter_overrides=response_overrides())
    monitor = DivergenceMonitorNode(context=context)
    try:
        cases = {
            "time_step": 5.0,  # descriptor range 1e-7 … 1 s
            "alpha_deg": 0.0,  # callback rule: non-zero
            "compare_time": 0.5,  # callback rule: <= end_time
            "lambda_values": [1.0e4, -2.0],  # callback rule: > 0
            "config": "/tmp/other.yaml",  # read-only
        }
        for name, value in cases.items():
            before = response.get_parameter(name).value
            (result,) = response.set_parameters([Parameter(name, value=value)])
            assert not result.successful, name
            assert result.reason, name
            assert response.get_parameter(name).value == before
        (result,) = monitor.set_parameters([Parameter("stale_timeout", value=-1.0)])
        assert not result.successful and result.reason
        (result,) = response.set_parameters([Parameter("time_step", value=0.0005)])
        assert result.successful
    finally:
        response.close()
        response.destroy_node()
        monitor.destroy_node()


def test_killed_response_node_gives_stale_not_a_verdict(context) -> None:
    probe = Probe(context, "probe_stale")
    monitor = DivergenceMonitorNode(
        context=context, parameter_overrides=[Parameter("stale_timeout", value=0.5)]
    )
    executor = SingleThreadedExecutor(context=context)
    for node in (probe.node, monitor):
        executor.add_node(node)
    # 0.05 real-time factor: each 18 ms run takes 0.36 s of wall time, t_compare at 0.3 s.
    process = rh.node_process("structural_response_node", {
        "lambda_values": [1.0e4, 3.0e4], "alpha_deg": 5.0, "real_time_factor": 0.02,
        "autostart": True, "required_readers": ["divergence_monitor_node"], "time_step": DT,
        "end_time": END,
        "compare_time": COMPARE,
    })
    try:
        probe.publish_inputs()
        assert rh.spin_until(executor, lambda: any(t.samples >= 3 for t in monitor.runs.values()),
                             30.0), "no samples arrived"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
        killed_at = time.monotonic()
        assert rh.spin_until(executor, lambda: (s := probe.final()) is not None
                             and s.state == topics.SWEEP_STALE, 10.0)
        waited = time.monotonic() - killed_at
    finally:
        rh.stop_process(process)
        for node in (monitor, probe.node):
            executor.remove_node(node)
            node.destroy_node()
    status = probe.final()
    (run,) = status.runs
    assert run.state == topics.STATE_STALE
    assert math.isnan(run.delta_phi_rad)
    assert 3 <= run.samples < round(COMPARE / DT) + 1
    assert not status.complete and not status.bracketed and math.isnan(status.lambda_div_N)
    assert 0.4 < waited < 5.0
    assert np.all([s.state != topics.STATE_STABLE for s in status.runs])
