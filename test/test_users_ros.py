"""What users of the ROS service need, tried as they would (docs/testing.md, docs/interfaces.md).

- A test author's fixture (the package's pytest plugin): a sweep in a few lines, by
  request/reply, with verdicts equal to the offline sweep, and the recorded bag; stamps that
  increase over the runs and sweeps.
- ``~/start`` refused, with the reason, while no monitor or recorder observes the stream.
- Two graphs in two namespaces side by side in one ROS domain.
- Simulated time: /clock carries the sample stamps, a node on use_sim_time stamps with them.

Coarse panel mesh, two or three λ per sweep.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import uuid
from itertools import pairwise
from pathlib import Path

import pytest
from dds import fresh_domain, isolated_env

from launchdiv_ros.bag import BagReader
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.pipeline import run_divergence
from launchdiv_ros.interfaces import auth, messages, topics
from launchdiv_ros.report.analyze import analyze_bag

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"


def offline_sweep(lambdas: list[float], alpha_deg: float) -> object:
    return run_divergence(load_vehicle(str(SAMPLE)), lambdas, alpha_deg, "coarse",
                          with_alpha_study=False).sweep


def assert_same_verdicts(online: messages.SweepVerdict, lambdas: list[float],
                         alpha_deg: float) -> None:
    offline = offline_sweep(lambdas, alpha_deg)
    assert [r.lambda_N for r in online.runs] == lambdas
    for mine, theirs in zip(online.runs, offline.runs, strict=True):
        assert mine.state == theirs.criterion.state
        assert mine.delta_phi_rad == pytest.approx(theirs.criterion.delta_phi, abs=1e-15)
        assert mine.lost_samples == 0
    assert online.lambda_div_N == pytest.approx(offline.lambda_div, rel=1e-12)


def test_a_user_test_runs_sweeps_with_the_fixture(launchdiv_graph) -> None:
    # what a user writes (the fixture comes with the package: a pytest11 entry point)
    verdict = launchdiv_graph.sweep([95000.0, 130000.0], alpha_deg=5.0)
    assert [run.state for run in verdict.runs] == ["stable", "unstable"]
    assert 95000.0 < verdict.lambda_div_N < 130000.0
    # the same numbers as the offline sweep; a second sweep on the same graph
    assert_same_verdicts(verdict, [95000.0, 130000.0], 5.0)
    second = launchdiv_graph.sweep([100000.0, 110000.0, 120000.0], alpha_deg=3.0)
    assert_same_verdicts(second, [100000.0, 110000.0, 120000.0], 3.0)
    bag = launchdiv_graph.stop()
    # the bag holds both sweeps and agrees with itself offline
    report = analyze_bag(bag)
    assert report.agree, report.to_dict()
    assert {s.sweep_id for s in report.sweeps} == {verdict.sweep_id, second.sweep_id}
    # stamps: each run starts after the previous one's last sample, on one increasing clock
    reader = BagReader(bag)
    infos = [messages.run_info_from_message(m.message)
             for m in reader.messages([topics.RUN_INFO], decode=True)]
    stamps: dict[str, list[int]] = {}
    for m in reader.messages([topics.STATE], decode=True):
        stamp = m.message.header.stamp
        stamps.setdefault(m.message.header.frame_id, []).append(
            stamp.sec * 10**9 + stamp.nanosec)
    assert len(infos) == 5
    previous_end = -1
    for info in sorted(infos, key=lambda i: i.start_stamp_ns):
        run = stamps[info.run_id]
        assert run[0] == info.start_stamp_ns > previous_end
        assert all(b > a for a, b in pairwise(run))
        # the stamp minus the start is the simulated time i·Δt, to the nanosecond
        step_ns = round(info.time_step_s * 1e9)
        assert all(abs(s - info.start_stamp_ns - k * step_ns) <= 1 for k, s in enumerate(run))
        previous_end = run[-1]
    # a start stamp is a clock reading (the system clock: within this test's lifetime)
    assert abs(infos[0].start_stamp_ns - time.time_ns()) < 600 * 10**9


def test_start_is_refused_while_nothing_observes_the_stream(tmp_path: Path) -> None:
    """Without monitor or recorder the samples would go nowhere: ``start`` says so; once a
    monitor subscribes, the same request starts the sweep."""
    from launchdiv_ros.runtime import graph
    from launchdiv_ros.testing import GraphClient, SweepRefusedError

    domain = fresh_domain()
    key, tag = auth.new_key(), uuid.uuid4().hex
    parameters = graph.graph_parameters(str(SAMPLE), None, resolution="coarse", sweep_tag=tag,
                                        autostart=False, alpha_study=False)
    monitor = {"divergence_monitor_node": parameters.pop("divergence_monitor_node")}
    parameters.pop("viz_node")
    parameters["structural_response_node"]["required_readers"] = []
    for values in parameters.values():
        values.pop("flush_readers", None)
    env = isolated_env(domain)
    client = GraphClient(domain, graph_key=key, sweep_tag=tag)
    nodes = graph.ProcessGraph(parameters, env, log_dir=tmp_path / "logs", graph_key=key)
    judges = graph.ProcessGraph(monitor, env, log_dir=tmp_path / "monitor_logs",
                                graph_key=key)
    try:
        nodes.start()
        with pytest.raises(SweepRefusedError) as refused:
            client.start(ready_timeout_s=25.0)  # the inputs arrive; the observers never do
        reason = str(refused.value)
        assert reason.startswith(f"start refused: {topics.START_NOT_READY}")
        assert "no divergence_monitor_node or recorder" in reason, reason
        assert "unjudged and unrecorded" in reason
        judges.start()
        client.set_parameters(lambda_values=[95000.0, 130000.0], alpha_deg=5.0)
        verdict = client.wait(client.start(ready_timeout_s=30.0), 120.0)
        assert_same_verdicts(verdict, [95000.0, 130000.0], 5.0)
    finally:
        nodes.stop()
        judges.stop()
        client.close()


def test_two_namespaced_graphs_run_side_by_side_in_one_domain(tmp_path: Path) -> None:
    domain = fresh_domain()
    env = isolated_env(domain)
    plans = {"/vehicle_a": ["95000", "130000"], "/vehicle_b": ["100000", "110000", "120000"]}
    procs = {}
    for namespace, lambdas in plans.items():
        out = tmp_path / namespace.strip("/")
        procs[namespace] = (out, subprocess.Popen(
            [sys.executable, "-m", "launchdiv_ros.cli", "run", str(SAMPLE), "--out", str(out),
             "--namespace", namespace, "--json", "--no-report", "--resolution", "coarse",
             "--lambda", *lambdas],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    results = {}
    for namespace, (out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, stderr[-3000:]
        results[namespace] = (out, json.loads(stdout))
    for namespace, (out, document) in results.items():
        lambdas = [float(v) for v in plans[namespace]]
        assert document["namespace"] == namespace
        assert [r["lambda_N"] for r in document["runs"]] == lambdas
        offline = offline_sweep(lambdas, 5.0)
        for mine, theirs in zip(document["runs"], offline.runs, strict=True):
            assert mine["delta_phi_rad"] == pytest.approx(theirs.criterion.delta_phi, abs=1e-15)
        # each bag holds its own graph only, under the contract's names
        reader = BagReader(out)
        assert reader.custom_data["launchdiv.namespace"] == namespace
        recorded = [messages.run_info_from_message(m.message).lambda_N
                    for m in reader.messages([topics.RUN_INFO], decode=True)]
        assert sorted(set(recorded)) == sorted(lambdas)
        assert analyze_bag(out).agree
        # the nodes ran in the namespace
        log = (out / "logs" / "structural_response_node.log").read_text()
        assert f"[{namespace.strip('/')}.structural_response_node]" in log


def test_simulated_time_drives_clock_and_node_stamps(tmp_path: Path) -> None:
    from rosgraph_msgs.msg import Clock

    from launchdiv_ros.testing import LaunchdivGraph

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    graph = LaunchdivGraph(SAMPLE, tmp_path / "bag", domain_id=fresh_domain(), sim_time=True)
    ticks: list[int] = []
    try:
        graph.client.domain.supervisor.node.create_subscription(
            Clock, "/clock", lambda m: ticks.append(m.clock.sec * 10**9 + m.clock.nanosec),
            topics.make_qos(1000))
        verdict = graph.sweep([95000.0, 130000.0], alpha_deg=5.0)
        assert_same_verdicts(verdict, [95000.0, 130000.0], 5.0)
        # the verdict can arrive before the last ticks: spin until the ticks have stopped
        deadline = time.monotonic() + 10.0
        quiet_since, seen = time.monotonic(), len(ticks)
        while time.monotonic() < deadline and (len(ticks) < 2
                                               or time.monotonic() - quiet_since < 1.0):
            graph.client.domain.spin_once(0.05)
            if len(ticks) != seen:
                quiet_since, seen = time.monotonic(), len(ticks)
    finally:
        bag = graph.stop()
    reader = BagReader(bag)
    samples = sorted(m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec
                     for m in reader.messages([topics.STATE], decode=True))
    # every /clock tick is a sample stamp, in order; the last tick is the last sample's
    assert ticks and all(b > a for a, b in pairwise(ticks))
    assert set(ticks) <= set(samples)
    assert ticks[-1] == samples[-1]
    # the monitor runs on use_sim_time: its sweep verdict is stamped with the simulated clock
    statuses = [m.message for m in reader.messages([topics.STATUS], decode=True)]
    final = statuses[-1].header.stamp
    assert samples[0] <= final.sec * 10**9 + final.nanosec <= samples[-1]
