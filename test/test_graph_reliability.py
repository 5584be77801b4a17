"""The graph under stress: every sample recorded, nothing forged accepted, no false STALE.

Each test builds a real graph of node processes on a private DDS domain (bag_support) and
provokes one failure: a recorder that starts 5 s late (with and without an extra subscriber that
fills a subscription count), a hostile peer, a monitor paused for 5 s, a 3D view that stops
reading, a response node that stops, a second Ctrl-C, values a node would refuse mid-run.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from bag_support import domain_env, launchdiv_command, ros_session, unique_domain, wait_for

from launchdiv_ros.cli.run import bag_problems
from launchdiv_ros.interfaces import auth, messages, topics
from launchdiv_ros.report.analyze import analyze_bag
from launchdiv_ros.runtime import graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
LAMBDAS = [33000.0, 35500.0, 38000.0]  # brackets λ_div (coarse: 34.7 kN averaged, 36.9 held)


class StatusWatch:
    """The monitor's statuses as the test sees them (raw, unauthenticated: the test trusts its
    own domain)."""

    def __init__(self, node: Any) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.statuses: list[messages.SweepVerdict] = []
        node.create_subscription(DiagnosticArray, topics.STATUS, self._on_status,
                                 topics.qos_profile(topics.STATUS))

    def _on_status(self, msg: Any) -> None:
        with contextlib.suppress(messages.MalformedMessageError):
            self.statuses.append(messages.sweep_from_message(msg))

    def final(self) -> messages.SweepVerdict | None:
        for status in reversed(self.statuses):
            if topics.ALPHA_STUDY_TAG in status.sweep_id:
                continue
            if status.complete or status.state == topics.SWEEP_STALE:
                return status
        return None


def graph_parameters(out: Path | None, **response: Any) -> dict[str, dict[str, Any]]:
    parameters = graph.graph_parameters(str(SAMPLE), None if out is None else str(out),
                                        lambda_values=LAMBDAS, resolution="coarse")
    parameters["structural_response_node"].update(response)
    return parameters


def _without(parameters: dict[str, dict[str, Any]], *names: str
             ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    rest = {k: v for k, v in parameters.items() if k not in names}
    return rest, {k: v for k, v in parameters.items() if k in names}


def _log(log_dir: Path, node: str) -> str:
    path = log_dir / f"{node}.log"
    return path.read_text(errors="replace") if path.exists() else ""


@pytest.mark.parametrize("extra_subscriber", [False, True], ids=["alone", "extra-subscriber"])
def test_a_recorder_started_late_still_records_every_sample(tmp_path: Path,
                                                           extra_subscriber: bool) -> None:
    """The response waits for the recorder by name: a subscriber that fills a subscription count
    does not start the sweep, and the recorder started 5 s late gets the whole run."""
    out = tmp_path / "bag"
    key = auth.new_key()
    with ros_session("late_recorder_test") as ros:
        watch = StatusWatch(ros.node)
        if extra_subscriber:
            from sensor_msgs.msg import JointState

            ros.node.create_subscription(JointState, topics.STATE, lambda _m: None,
                                         topics.qos_profile(topics.STATE))
        ros.spin_in_background()
        parameters = graph_parameters(out)
        compute, recording = _without(parameters, "recorder")
        nodes = graph.ProcessGraph(compute, ros.env, log_dir=tmp_path / "logs", graph_key=key)
        late = graph.ProcessGraph(recording, ros.env, log_dir=tmp_path / "logs_rec",
                                  graph_key=key)
        try:
            nodes.start()
            # every other reader up (the 3D view solves its panels first: slow on a loaded
            # machine), the response still waits, for the recorder alone
            assert wait_for(lambda: "waiting for recorder" in _log(
                tmp_path / "logs", "structural_response_node"), 90.0), \
                _log(tmp_path / "logs", "structural_response_node")
            time.sleep(1.0)
            assert not watch.statuses, "a sweep started before the recorder was there"
            late.start()
            assert wait_for(lambda: watch.final() is not None, 60.0), \
                _log(tmp_path / "logs", "structural_response_node")
        finally:
            nodes.stop()
            late.stop()
    final = watch.final()
    assert final is not None and final.state == topics.SWEEP_COMPLETE
    assert bag_problems(out, parameters, final) == []
    report = analyze_bag(out)
    assert report.agree, report.to_dict()
    assert all(r.samples == 19 for r in report.runs)


def _offline() -> dict[str, Any]:
    proc = subprocess.run(
        launchdiv_command("divergence", str(SAMPLE), "--lambda",
                          ",".join(f"{v:g}" for v in LAMBDAS), "--resolution", "coarse",
                          "--json"),
        capture_output=True, text=True, timeout=120, check=True)
    return json.loads(proc.stdout)


def test_a_spoofing_peer_changes_no_verdict(tmp_path: Path) -> None:
    """A peer without the graph key publishes forged loads (before the graph's own), a whole
    forged run and a future sample per run, a decoy run info, forged verdicts and auth records,
    and megabyte frame ids: the live verdicts and the offline analysis equal the offline sweep."""
    domain = unique_domain()
    env = domain_env(domain)
    spoofer = subprocess.Popen([sys.executable, str(ROOT / "test" / "spoofer.py"), "45"],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    try:
        time.sleep(4.0)  # its latched loads are out before the graph's
        out = tmp_path / "bag"
        proc = subprocess.run(
            # each run streams for about a second, so the forgeries the spoofer sends on seeing
            # a run's info reach the nodes while the sweep runs, however fast it starts
            launchdiv_command("run", str(SAMPLE), "--out", str(out), "--json", "--lambda",
                              *[f"{v:g}" for v in LAMBDAS], "--resolution", "coarse",
                              "--real-time-factor", "0.02", "--no-report"),
            env=env, capture_output=True, text=True, timeout=180)
    finally:
        spoofer.send_signal(signal.SIGINT)
        try:
            spoofed = spoofer.communicate(timeout=20)[0]
        except subprocess.TimeoutExpired:
            spoofer.kill()
            spoofed = spoofer.communicate()[0]
    assert "forged samples" in spoofed, spoofed
    assert proc.returncode == 0, proc.stderr[-3000:]
    live = json.loads(proc.stdout)
    offline = _offline()
    assert [r["state"] for r in live["runs"]] == [r["state"] for r in offline["runs"]]
    for mine, theirs in zip(live["runs"], offline["runs"], strict=True):
        assert mine["delta_phi_rad"] == pytest.approx(theirs["delta_phi_rad"], abs=1e-15)
    assert live["lambda_div_N"] == pytest.approx(offline["lambda_div_N"], rel=1e-12)
    # the monitor refused the forged samples, the response the forged loads
    logs = out / "logs"
    assert "refused" in _log(logs, "divergence_monitor_node")
    assert "refused" in _log(logs, "structural_response_node")
    # offline, the same rule on the same bag: the forged messages are in it, and refused
    report = analyze_bag(out)
    assert report.agree, report.to_dict()
    assert report.sweeps[-1].lambda_div_N == pytest.approx(offline["lambda_div_N"], rel=1e-12)
    assert any("refused: not announced by the graph" in note for note in report.notes)


def test_a_paused_monitor_catches_up_instead_of_calling_the_response_stale(
        tmp_path: Path) -> None:
    """SIGSTOP the monitor for 5 s (stale timeout 2 s) while the sweep streams: once resumed it
    takes what queued up before judging silence, says so, and every run gets its verdict."""
    with ros_session("paused_monitor_test") as ros:
        watch = StatusWatch(ros.node)
        ros.spin_in_background()
        parameters = graph_parameters(None, real_time_factor=0.02, alpha_study=False)
        nodes = graph.ProcessGraph(parameters, ros.env, log_dir=tmp_path / "logs")
        try:
            nodes.start()
            assert wait_for(lambda: bool(watch.statuses), 60.0)
            monitor = nodes.processes["divergence_monitor_node"]
            monitor.send_signal(signal.SIGSTOP)
            time.sleep(5.0)
            monitor.send_signal(signal.SIGCONT)
            assert wait_for(lambda: watch.final() is not None, 60.0)
        finally:
            nodes.stop()
    final = watch.final()
    assert final.state == topics.SWEEP_COMPLETE, final
    assert all(r.state != topics.STATE_STALE for r in final.runs)
    assert "did not run for" in _log(tmp_path / "logs", "divergence_monitor_node")


def test_a_stopped_3d_view_never_holds_the_stream(tmp_path: Path) -> None:
    """The viz node reads the stream best effort: stopped (SIGSTOP) for the whole sweep, the
    response is not held back and the monitor calls nothing stale."""
    with ros_session("stopped_viz_test") as ros:
        watch = StatusWatch(ros.node)
        ros.spin_in_background()
        # 3 runs of 12,001 samples at full speed: the response waits for acknowledgements every
        # 2,500 samples, which a reliable stopped reader would never give
        parameters = graph_parameters(None, end_time=1.2, time_step=1e-4, compare_time=0.015,
                                      alpha_study=False)
        # what is judged is the stream being held, not a loaded machine's scheduling
        parameters["divergence_monitor_node"]["stale_timeout"] = 10.0
        nodes = graph.ProcessGraph(parameters, ros.env, log_dir=tmp_path / "logs")
        try:
            nodes.start()
            viz = nodes.processes["viz_node"]
            # stopped once the sweep runs (the start waits for the 3D view by name, so a view
            # stopped before the response saw it would hold the start: a reader required)
            assert wait_for(lambda: bool(watch.statuses), 60.0)
            viz.send_signal(signal.SIGSTOP)
            started = time.monotonic()
            assert wait_for(lambda: watch.final() is not None, 90.0)
            took = time.monotonic() - started
            viz.send_signal(signal.SIGCONT)
        finally:
            nodes.stop()
    final = watch.final()
    assert final.state == topics.SWEEP_COMPLETE, final
    assert "acknowledged nothing" not in _log(tmp_path / "logs", "structural_response_node")
    assert took < 60.0


def test_stale_says_the_response_went_silent(tmp_path: Path) -> None:
    """A response node stopped mid-sweep (SIGSTOP: no sample, no heartbeat) makes the run STALE
    with a message naming the response node and saying it went silent."""
    with ros_session("silent_response_test") as ros:
        watch = StatusWatch(ros.node)
        ros.spin_in_background()
        parameters = graph_parameters(None, real_time_factor=0.01, alpha_study=False)
        parameters["divergence_monitor_node"]["stale_timeout"] = 1.0
        nodes = graph.ProcessGraph(parameters, ros.env, log_dir=tmp_path / "logs")
        try:
            nodes.start()
            assert wait_for(lambda: bool(watch.statuses), 60.0)
            response = nodes.processes["structural_response_node"]
            response.send_signal(signal.SIGSTOP)
            assert wait_for(lambda: watch.final() is not None, 30.0)
            response.send_signal(signal.SIGCONT)
        finally:
            nodes.stop()
    assert watch.final().state == topics.SWEEP_STALE
    log = _log(tmp_path / "logs", "divergence_monitor_node")
    assert "structural_response_node went silent" in log, log


def _processes_naming(text: str) -> list[str]:
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            line = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in line:
            found.append(line)
    return found


def test_a_second_ctrl_c_still_finishes_the_bag_and_leaves_no_process(tmp_path: Path) -> None:
    out = tmp_path / "bag"
    env = domain_env(unique_domain())
    run = subprocess.Popen(
        launchdiv_command("run", str(SAMPLE), "--out", str(out), "--real-time-factor", "0.01",
                          "--resolution", "coarse", "--no-report"),
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for(lambda: "autostart: sweep" in _log(out / "logs",
                                                            "structural_response_node"), 60.0)
        run.send_signal(signal.SIGINT)
        time.sleep(0.3)
        run.send_signal(signal.SIGINT)
        output = run.communicate(timeout=90)[0]
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 130, output
    assert (out / "metadata.yaml").is_file(), output
    from launchdiv_ros.bag import BagReader

    assert BagReader(out).complete
    assert wait_for(lambda: not _processes_naming(str(out / "logs")), 10.0), \
        _processes_naming(str(out / "logs"))


@pytest.mark.parametrize(("field", "value", "fragment"), [
    ("flight.mach", 0.999999, "flight.mach = 0.999999"),
    ("flight.reference_lambda", 5e-324, "flight.reference_lambda"),
    ("analysis.time_step", 1.8e-8, "analysis.time_step = 1.8e-08"),
    ("structure.flexural_rigidity", 1e308, "structure.flexural_rigidity"),
], ids=["mach", "lambda-ref", "time-step", "rigidity"])
def test_values_a_node_would_refuse_never_start_the_graph(tmp_path: Path, field: str,
                                                          value: float, fragment: str) -> None:
    import yaml

    data = yaml.safe_load(SAMPLE.read_text())
    section, key = field.split(".")
    if key == "flexural_rigidity":
        data[section][key] = [value] * len(data[section][key])
    else:
        data[section][key] = value
    vehicle = tmp_path / "vehicle.yaml"
    vehicle.write_text(yaml.safe_dump(data))
    out = tmp_path / "bag"
    started = time.monotonic()
    proc = subprocess.run(launchdiv_command("run", str(vehicle), "--out", str(out)),
                          env=domain_env(unique_domain()), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and fragment in lines[0], proc.stderr
    assert not out.exists()
    assert time.monotonic() - started < 20.0
    assert "Traceback" not in proc.stderr
    assert not os.environ.get("LAUNCHDIV_GRAPH_KEY")  # nothing leaked into this process
