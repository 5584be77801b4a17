"""``launchdiv run`` end to end on the sample vehicle, in an isolated DDS domain.

- The graph's verdicts equal ``launchdiv divergence`` for the same config (Δφ to round-off), with
  one process per node and with --single-process.
- A node killed mid-run is named with its exit code, the bag is still finished, exit code 1.
- Ctrl-C (SIGINT to the command) mid-run stops the graph cleanly with the bag finished.

Coarse panel mesh and three λ keep each run to a few seconds.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import ros_helpers as rh
from dds import fresh_domain

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
LAMBDAS = ("33000", "35500", "38000")  # brackets λ_div (coarse mesh: 34.7 kN averaged, 36.9 held)
COMMON = ["--resolution", "coarse", "--no-report"]


def launchdiv(*args: str) -> list[str]:
    return [sys.executable, "-m", "launchdiv_ros.cli", *args]


@pytest.fixture(scope="module")
def offline() -> dict:
    out = subprocess.run(
        launchdiv("divergence", str(SAMPLE), "--lambda", ",".join(LAMBDAS), "--resolution",
                  "coarse", "--json"),
        capture_output=True, text=True, timeout=120, check=True,
    )
    return json.loads(out.stdout)


# processes: space-separated λ, the domain from --domain-id only (the children must inherit it,
# or the supervisor never hears them); single: comma-separated λ as `divergence` takes them.
@pytest.mark.parametrize(("mode", "lambdas"), [([], list(LAMBDAS)),
                                               (["--single-process"], [",".join(LAMBDAS)])],
                         ids=["processes", "single"])
def test_run_verdicts_equal_launchdiv_divergence(tmp_path, offline, mode, lambdas) -> None:
    out = tmp_path / "bag"
    domain = fresh_domain()
    env = rh.isolated_env(domain)
    if not mode:
        del env["ROS_DOMAIN_ID"]
        mode = ["--domain-id", str(domain)]
    temporary = set(Path(tempfile.gettempdir()).glob("launchdiv_run_*"))
    proc = subprocess.run(
        launchdiv("run", str(SAMPLE), "--out", str(out), "--json", "--lambda", *lambdas,
                  *COMMON, *mode),
        env=env, capture_output=True, text=True, timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)
    # one globally unique sweep id per run: sweep<NN>_<HHMMSS>_<uuid4 hex>
    assert re.fullmatch(r"sweep\d\d_\d{6}_[0-9a-f]{32}", doc["sweep_id"]), doc["sweep_id"]
    # the exact boundary of `divergence --json`, from the loads and modes the graph published
    assert doc["stability_boundary"]["kind"] == offline["stability_boundary"]["kind"]
    assert doc["stability_boundary"]["lambda_N"] == pytest.approx(
        offline["stability_boundary"]["lambda_N"], rel=1e-9)
    # the nodes' logs are in <out>/logs/, nothing is left in the temporary folder
    assert set(Path(tempfile.gettempdir()).glob("launchdiv_run_*")) <= temporary
    if "--single-process" not in mode:
        assert doc["logs_dir"] == str(out / "logs")
        assert doc["sweep_id"] in (out / "logs" / "structural_response_node.log").read_text()
    assert doc["state"] == "complete" and doc["error"] is None
    assert [r["lambda_N"] for r in doc["runs"]] == [float(v) for v in LAMBDAS]
    for online, ref in zip(doc["runs"], offline["runs"], strict=True):
        for key in ("phi_nose_rad", "phi_tail_rad", "phi_average_rad", "delta_phi_rad"):
            assert online[key] == pytest.approx(ref[key], abs=1e-13), key
        assert online["phi_initial_rad"] == ref["phi_initial_rad"]
        assert online["state"] == ref["state"]
        assert online["lost_samples"] == 0
    assert doc["bracketed"] and offline["bracketed"]
    assert doc["lambda_div_N"] == pytest.approx(offline["lambda_div_N"], rel=1e-10)
    assert doc["margin_percent"] == pytest.approx(offline["margin_percent"], rel=1e-9)
    assert doc["bag_written"] and (out / "metadata.yaml").exists()
    assert Path(doc["bag_file"]) == out / "bag_0.mcap"


# With the panel coupling the coarse-mesh λ_div lies lower (35.5 kN averaged): these bracket it.
PANEL_LAMBDAS = ("32000", "34000", "36000")  # brackets 33.3 kN (coarse, panel coupling)


def test_run_with_the_panel_coupling_equals_launchdiv_divergence(tmp_path) -> None:
    """``--aero-coupling panel`` through the graph: the panel-loads node solves the modes'
    normal wash once their shapes arrive and latches the matrices, the response node waits for
    them; every Δφ, λ_div and the exact boundary equal the offline command's, and the bag holds
    the matrices (the recorder takes the whole contract)."""
    offline = json.loads(subprocess.run(
        launchdiv("divergence", str(SAMPLE), "--lambda", ",".join(PANEL_LAMBDAS), "--resolution",
                  "coarse", "--aero-coupling", "panel", "--json"),
        capture_output=True, text=True, timeout=120, check=True).stdout)
    assert offline["aero_coupling"] == "panel"
    out = tmp_path / "bag"
    proc = subprocess.run(
        launchdiv("run", str(SAMPLE), "--out", str(out), "--json", "--lambda", *PANEL_LAMBDAS,
                  "--aero-coupling", "panel", "--single-process", *COMMON),
        env=rh.isolated_env(fresh_domain()), capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)
    assert doc["aero_coupling"] == "panel" and doc["state"] == "complete"
    for online, ref in zip(doc["runs"], offline["runs"], strict=True):
        for key in ("phi_nose_rad", "phi_tail_rad", "phi_average_rad", "delta_phi_rad"):
            assert online[key] == pytest.approx(ref[key], abs=1e-13), key
        assert online["state"] == ref["state"] and online["lost_samples"] == 0
    assert doc["bracketed"] and offline["bracketed"]
    assert doc["lambda_div_N"] == pytest.approx(offline["lambda_div_N"], rel=1e-10)
    assert doc["stability_boundary"]["kind"] == offline["stability_boundary"]["kind"]
    assert doc["stability_boundary"]["lambda_N"] == pytest.approx(
        offline["stability_boundary"]["lambda_N"], rel=1e-9)
    from launchdiv_ros.bag import BagReader
    from launchdiv_ros.interfaces import topics

    assert BagReader(out).topics[topics.MODAL_STIFFNESS].message_count >= 1


def _children(pid: int) -> dict[int, str]:
    """Direct children of a process: pid -> command line."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                found[int(stat.parent.name)] = cmd
        except (OSError, IndexError, ValueError):
            continue
    return found


def _start_slow_run(out: Path) -> subprocess.Popen:
    # real-time factor 0.002: each 18 ms run takes 9 s of wall time, so the signal a test sends
    # once the bag holds data lands mid-sweep even when the recorder's first chunk is late
    return subprocess.Popen(
        launchdiv("run", str(SAMPLE), "--out", str(out), "--lambda", *LAMBDAS,
                  "--real-time-factor", "0.002", "--stale-timeout", "0.5", *COMMON),
        env=rh.isolated_env(fresh_domain()), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_run_start(proc: subprocess.Popen, out: Path, timeout: float = 60.0) -> None:
    """Until the bag holds data (the recorder is writing the sweep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        mcap = out / f"{out.name}_0.mcap"
        if mcap.exists() and mcap.stat().st_size > 4096:
            time.sleep(1.0)
            return
        time.sleep(0.1)
    raise AssertionError("the run did not start")


def test_dead_node_is_named_with_its_exit_code_and_the_bag_is_finished(tmp_path) -> None:
    out = tmp_path / "bag"
    proc = _start_slow_run(out)
    try:
        _wait_for_run_start(proc, out)
        (victim,) = [pid for pid, cmd in _children(proc.pid).items()
                     if "structural_response_node" in cmd]
        os.kill(victim, signal.SIGKILL)
        _stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, stderr
    assert "node structural_response_node died (killed by SIGKILL, exit code -9)" in stderr
    assert (out / "metadata.yaml").exists(), "the bag was not finished"


def test_ctrl_c_stops_the_graph_and_finishes_the_bag(tmp_path) -> None:
    out = tmp_path / "bag"
    proc = _start_slow_run(out)
    try:
        _wait_for_run_start(proc, out)
        children = set(_children(proc.pid))
        proc.send_signal(signal.SIGINT)
        _stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    assert (out / "metadata.yaml").exists(), "the bag was not finished"
    assert children and not any(Path(f"/proc/{pid}").exists() for pid in children)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["/nonexistent/vehicle.yaml"], "no such vehicle file"),
        (["--lambda", "-5"], "--lambda"),
        (["--lambda", "1e300"], "--lambda"),  # the response overflows
        (["--lambda", "30000,x"], "--lambda"),
        (["--real-time-factor", "-1"], "--real-time-factor"),
        (["--real-time-factor", "5000"], "--real-time-factor"),  # the node's range: 0…1000
        (["--alpha-deg", "0"], "--alpha-deg"),
        (["--alpha-deg", "30"], "--alpha-deg"),
        (["--resolution", "bogus"], "--resolution"),
        (["--stale-timeout", "-1"], "--stale-timeout"),
        (["--stale-timeout", "0"], "--stale-timeout"),
        (["--domain-id", "233"], "--domain-id"),
    ],
)
@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # of imports, shown by pytest only
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, monkeypatch, args, field) -> None:
    # in this process (the checks come before any node or file): fast, and nothing may start
    from launchdiv_ros.cli import main as cli_main

    monkeypatch.setenv("ROS_DOMAIN_ID", str(rh.DOMAIN_ID))
    before = set(Path(tempfile.gettempdir()).glob("launchdiv_run_*"))
    assert cli_main(["run", "--out", str(tmp_path / "bag"), *args]) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "bag").exists()
    assert set(Path(tempfile.gettempdir()).glob("launchdiv_run_*")) == before


def test_out_is_checked_before_the_run(tmp_path, capsys, monkeypatch) -> None:
    from launchdiv_ros.cli import main as cli_main

    monkeypatch.setenv("ROS_DOMAIN_ID", str(rh.DOMAIN_ID))
    missing = tmp_path / "no" / "such" / "bag"
    assert cli_main(["run", "--out", str(missing)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()  # no parent was created
    full = tmp_path / "full"
    full.mkdir()
    (full / "other.txt").write_text("a previous run")
    assert cli_main(["run", "--out", str(full)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in full.iterdir()) == ["other.txt"]


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_run_refuses_a_domain_where_a_launchdiv_graph_runs(tmp_path, capsys) -> None:
    import rclpy

    from launchdiv_ros.cli import main as cli_main

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=rh.DOMAIN_ID)
    other = rclpy.create_node("divergence_monitor_node", context=context)  # another graph's
    try:
        started = time.monotonic()
        code = cli_main(["run", "--out", str(tmp_path / "bag"), "--domain-id",
                         str(rh.DOMAIN_ID)])
        waited = time.monotonic() - started
    finally:
        other.destroy_node()
        rclpy.try_shutdown(context=context)
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert (f"another launchdiv graph is running in ROS domain {rh.DOMAIN_ID}, the root "
            f"namespace (divergence_monitor_node); set ROS_DOMAIN_ID or --domain-id, or "
            f"--namespace") in err
    assert not (tmp_path / "bag").exists()
    assert waited < 10.0


def test_another_graph_is_a_node_name_seen_more_often_than_this_run_started_it() -> None:
    from launchdiv_ros.runtime import graph
    from launchdiv_ros.runtime.supervisor import (
        SUPERVISOR_NAME,
        foreign_graph_nodes,
        graph_node_names,
    )

    recording = graph_node_names(graph.graph_parameters("v.yaml", "/tmp/x"))
    # 5 computing nodes, the recorder and us once; the flight nodes (a run along a trajectory
    # only) not at all, so one seen in the domain is another graph's
    assert sorted(name for name, n in recording.items() if n == 0) == ["flight_margin_node",
                                                                        "flight_plan_node"]
    ours = [name for name, n in recording.items() if n == 1]
    assert len(ours) == 7
    assert foreign_graph_nodes([*ours, "flight_margin_node"], recording) == ["flight_margin_node"]
    assert foreign_graph_nodes([*ours, "talker", "talker"], recording) == []
    assert foreign_graph_nodes(ours[:2], recording) == []  # ours not discovered yet: no conflict
    assert foreign_graph_nodes([*ours, "structural_response_node", SUPERVISOR_NAME],
                               recording) == [SUPERVISOR_NAME, "structural_response_node"]
    unrecorded = graph_node_names(graph.graph_parameters("v.yaml", None))
    assert unrecorded[graph.RECORDER.name] == 0
    assert foreign_graph_nodes([graph.RECORDER.name], unrecorded) == [graph.RECORDER.name]


def _children_of(tmp_path: Path) -> list[str]:
    """Command lines of live processes naming tmp_path (the graph's nodes, by --params-file)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(tmp_path) in text and "launchdiv_ros.nodes." in text:
            found.append(text)
    return found


# The graph starts at once and the domain is watched while it comes up: a refused run must stop
# every node it started and take back the --out folder (new, or existing and empty) and runs/.
@pytest.mark.parametrize(("foreign", "mode"), [
    ("structural_response_node", "default_out"),  # a name ours has too: seen twice
    ("launchdiv_run", "empty_out_single"),  # another `launchdiv run`'s supervisor
], ids=["processes", "single"])
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_a_refused_run_stops_its_graph_and_leaves_no_out_dir(tmp_path, capsys, monkeypatch,
                                                             foreign, mode) -> None:
    import rclpy

    from launchdiv_ros.cli import main as cli_main

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "empty"
    if mode == "default_out":
        argv = ["run"]
    else:
        out.mkdir()
        argv = ["run", "--out", str(out), "--single-process"]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=rh.DOMAIN_ID)
    other = rclpy.create_node(foreign, context=context)
    try:
        started = time.monotonic()
        code = cli_main([*argv, "--resolution", "coarse", "--domain-id", str(rh.DOMAIN_ID)])
        waited = time.monotonic() - started
    finally:
        other.destroy_node()
        rclpy.try_shutdown(context=context)
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert (f"another launchdiv graph is running in ROS domain {rh.DOMAIN_ID}, the root "
            f"namespace ({foreign})") in err
    if mode == "default_out":
        assert list(tmp_path.iterdir()) == []  # neither runs/ nor runs/<stamp>_<vehicle>/
    else:
        assert sorted(tmp_path.iterdir()) == [out] and list(out.iterdir()) == []
    assert _children_of(tmp_path) == []
    assert waited < 15.0


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_figure_pool_starts_with_the_graph_and_serves_the_report(tmp_path, monkeypatch,
                                                                 capsys) -> None:
    # The report's matplotlib workers take ~1.5 s to warm up: they must do so while the graph
    # runs, not after it. A stand-in graph records what had happened when it was started.
    from launchdiv_ros import report
    from launchdiv_ros.cli import main as cli_main
    from launchdiv_ros.cli import run as run_module
    from launchdiv_ros.runtime import graph

    events: list[str] = []

    class Pool:
        def shutdown(self, *args, **kwargs) -> None:
            events.append("pool shut down")

    pool = Pool()
    out = tmp_path / "bag"

    class FakeGraph:
        def __init__(self, parameters, env=None, *, log_dir, graph_key=None,
                     namespace="") -> None:
            self.log_dir = log_dir

        def start(self) -> None:
            events.append("graph started")
            out.mkdir()
            run_module.bag_file(out).write_bytes(b"")

        def dead(self):
            return [graph.NodeExit("panel_loads_node", 1)]

        def log_tail(self, name, lines=15) -> str:
            return ""

        def stop(self, timeout=0.0):
            events.append("graph stopped")
            return {}

    def write_bag_report(bag, out_dir, **kwargs):
        given = kwargs.get("pool")
        events.append("report on the early pool" if given is pool else "report, own pool")
        raise RuntimeError("no report from an empty bag")

    monkeypatch.setenv("ROS_DOMAIN_ID", str(rh.DOMAIN_ID))
    monkeypatch.setattr(report, "figure_pool", lambda *a, **k: events.append("pool") or pool)
    monkeypatch.setattr(report, "write_bag_report", write_bag_report)
    monkeypatch.setattr(graph, "ProcessGraph", FakeGraph)
    assert cli_main(["run", "--out", str(out), "--resolution", "coarse"]) == 1
    assert "node panel_loads_node exited with code 1" in capsys.readouterr().err
    assert events == ["pool", "graph started", "graph stopped", "report on the early pool",
                      "pool shut down"]
