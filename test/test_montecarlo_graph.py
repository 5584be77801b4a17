"""``launchdiv run --montecarlo N``: the study's summary on the graph, latched, and in the bag.

A listener of this test joins a fresh ROS domain before the run and takes the summary from
/launchdiv/montecarlo/summary as any ground-station tool would (std_msgs/String, JSON); it must
equal, key for key and float for float, the document of ``launchdiv montecarlo --json`` with the
same vehicle, samples and seed run offline in this process's own subprocess (no Dask): a study's
results do not depend on the engine. The bag holds the same document (``launchdiv analyze``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import ros_helpers as rh
from dds import fresh_domain

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
SAMPLES, SEED = "24", "5"


def launchdiv(*args: str) -> list[str]:
    return [sys.executable, "-m", "launchdiv_ros.cli", *args]


def test_the_latched_summary_arrives_and_equals_the_offline_study(tmp_path: Path) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from launchdiv_ros.interfaces import topics

    offline = subprocess.run(
        launchdiv("montecarlo", str(SAMPLE), "--samples", SAMPLES, "--seed", SEED,
                  "--resolution", "coarse", "--workers", "0", "--json"),
        capture_output=True, text=True, timeout=300, check=True)
    expected = json.loads(offline.stdout)

    domain = fresh_domain()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    received: list[str] = []
    try:
        node = rclpy.create_node("montecarlo_listener", context=context)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, topics.MONTECARLO_SUMMARY,
                                 lambda msg: received.append(msg.data), qos)
        out = tmp_path / "bag"
        env = rh.isolated_env(domain)
        run = subprocess.Popen(
            launchdiv("run", str(SAMPLE), "--out", str(out), "--json", "--resolution", "coarse",
                      "--no-report", "--lambda", "36000", "38000", "40000",
                      "--montecarlo", SAMPLES, "--montecarlo-seed", SEED,
                      "--montecarlo-workers", "2"),
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 400
        while run.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        if run.poll() is None:
            run.kill()
        stdout, stderr = run.communicate(timeout=30)
        executor.remove_node(node)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert run.returncode == 0, stderr[-3000:]
    assert received, "no summary arrived on " + topics.MONTECARLO_SUMMARY
    assert json.loads(received[-1]) == expected
    document = json.loads(stdout)
    assert document["montecarlo"] == expected and document["state"] == "complete"

    analysis = subprocess.run(launchdiv("analyze", str(out), "--json"), capture_output=True,
                              text=True, timeout=120, env=env)
    assert analysis.returncode == 0, analysis.stderr[-2000:]
    assert json.loads(analysis.stdout)["montecarlo"] == expected



@pytest.mark.parametrize(("uncertain", "extra", "message"), [
    (False, ["--montecarlo", "5"], "--montecarlo = 5: the vehicle file v.yaml has no "
                                   "uncertainty section"),
    (True, ["--montecarlo-seed", "3"], "--montecarlo-seed and --montecarlo-workers: apply to "
                                       "a study; give --montecarlo N"),
    (True, ["--montecarlo", "0"], "argument --montecarlo: '0': must be in [1,"),
    (True, ["--montecarlo", "5", "--mach", "0.8"], "--mach = 0.8: a study (--montecarlo) "
                                                   "draws its samples from the vehicle file"),
])
def test_a_bad_study_on_the_graph_is_one_line_exit_2_and_starts_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        uncertain: bool, extra: list[str], message: str) -> None:
    from launchdiv_ros.cli import main

    text = SAMPLE.read_text()
    config = tmp_path / "v.yaml"
    config.write_text(text if uncertain else text[:text.index("\nuncertainty:")] + "\n")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
    out = tmp_path / "bag"
    assert main(["run", str(config), "--out", str(out), *extra]) == 2
    # (a library's deprecation warning, shown once in this process, is not the command's)
    lines = [line for line in capsys.readouterr().err.splitlines()
             if line.strip() and "is deprecated" not in line]
    assert len(lines) == 1 and message in lines[0], lines
    assert not out.exists()
