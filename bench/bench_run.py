"""Benchmarks of the ROS 2 service, figures printed from this run.

1. ``launchdiv run`` end to end on the sample vehicle against ``launchdiv divergence`` on it,
   measured in this run (target: separate processes, report included, ≤ 2 × divergence), with
   --no-report and --single-process beside it, the λ_div of each (equal to the offline one), and
   where the run's time went: the command's timeline (``--json``) and the nodes' ``up:`` log
   lines give process start, imports, construction, the waits, the sweep, shutdown, report.
2. Streaming: the response node at 10,000 samples/s (Δt = 1e-4 s, real_time_factor 1) with 100
   stations for 10 s of simulated time, one process per node (response, monitor, recorder); counts
   in the monitor (samples judged, lost) and in the bag, the achieved rate, and each process's
   CPU share over the stream (from /proc, utime + stime).

Run: .venv/bin/python bench/bench_run.py [--skip-run] [--skip-stream] [--seconds S]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))

import ros_helpers as rh  # noqa: E402

from launchdiv_ros.core.loads import StationLoads  # noqa: E402
from launchdiv_ros.interfaces import messages, topics  # noqa: E402

STATIONS = 100
RATE_HZ = 10_000.0
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


RUN_TARGET = 2.0  # `launchdiv run` (separate processes, report) ≤ this × `launchdiv divergence`
NODE_UP = re.compile(r"\[(\d+\.\d+)\] \[(\w+)\]: up: process start ([\d.na]+), imports done "
                     r"([\d.]+), constructed ([\d.]+)")
NODE_DOWN = re.compile(r"down: stop ([\d.na]+),(?: drained [\d.]+,)? closed ([\d.]+)")
LOG_LINE = re.compile(r"\[(\d+\.\d+)\] \[(\w+)\]: (.*)")


def _timed(command: list[str]) -> tuple[float, float, subprocess.CompletedProcess]:
    """(epoch start, wall s, the finished process) of one command in the isolated domain."""
    start = time.time()
    t0 = time.perf_counter()
    proc = subprocess.run(command, env=rh.isolated_env(), capture_output=True, text=True,
                          timeout=300)
    return start, time.perf_counter() - t0, proc


def _node_events(log_dir: Path) -> dict[str, dict[str, float]]:
    """Per node, epoch times of its start-up stages and of the log lines the breakdown uses."""
    events: dict[str, dict[str, float]] = {}
    markers = {"modal basis received": "modes_in", "loads received": "loads_in",
               "autostart: sweep": "sweep_start", "published": "published",
               "surface published": "surface"}
    for path in sorted(log_dir.glob("*.log")):
        for line in path.read_text(errors="replace").splitlines():
            down = NODE_DOWN.search(line)
            if down:
                events.setdefault(path.stem, {}).update(
                    {"stop": float(down[1]), "closed": float(down[2])})
                continue
            up = NODE_UP.search(line)
            if up:
                events.setdefault(up[2], {}).update({
                    "process_start": float(up[3]), "imported": float(up[4]),
                    "constructed": float(up[5])})
                continue
            entry = LOG_LINE.search(line)
            if entry is None:
                continue
            for text, key in markers.items():
                if entry[3].startswith(text):
                    events.setdefault(entry[2], {}).setdefault(key, float(entry[1]))
    return events


def print_breakdown(launched: float, ended: float, doc: dict,
                    nodes: dict[str, dict[str, float]]) -> None:
    """Where the wall time of one `launchdiv run` went, from the command's timeline (--json)
    and the nodes' log lines (:func:`_node_events`; all epoch seconds, one clock)."""
    t = doc["timeline"]

    def span(a: float | None, b: float | None) -> str:
        return "   n/a" if a is None or b is None else f"{b - a:6.2f}"

    print(f"  {'stage':58s} {'s':>6}  (from the command's launch)")
    rows = [
        ("command: interpreter start + imports", launched, t.get("command_start")),
        ("command: vehicle, ROS init, the supervisor joins the domain",
         t.get("command_start"), t.get("joined")),
        ("graph: node processes spawned (and the figure pool's)", t.get("joined"),
         t.get("nodes_started")),
    ]
    for label, a, b in rows:
        print(f"  {label:58s} {span(a, b)}  at {b - launched if b else math.nan:5.2f}")
    for name, e in sorted(nodes.items(), key=lambda kv: kv[1].get("constructed", 0.0)):
        if "constructed" not in e:
            continue
        start = e["process_start"] if math.isfinite(e["process_start"]) else t["nodes_started"]
        print(f"    {name:26s} process start {start - launched:5.2f}, imports "
              f"{e['imported'] - start:5.2f} s, ROS init + construction "
              f"{e['constructed'] - e['imported']:5.2f} s, up at {e['constructed'] - launched:5.2f}"
              + "".join(f", {k} at {e[k] - launched:5.2f}"
                        for k in ("published", "surface", "modes_in", "loads_in", "sweep_start",
                                  "stop", "closed")
                        if k in e))
    response = nodes.get("structural_response_node", {})
    start = response.get("sweep_start")
    waits = [
        ("response up → its inputs received (loads, modes)", response.get("constructed"),
         max(response.get("loads_in", 0.0), response.get("modes_in", 0.0)) or None),
        ("inputs → sweep start (recorder and monitor matched)",
         max(response.get("loads_in", 0.0), response.get("modes_in", 0.0)) or None, start),
        ("the sweep: start → final verdict at the supervisor", start, t.get("verdict")),
        ("verdict → the response says its stream ended", t.get("verdict"), t.get("streamed")),
        ("→ the latched inputs and the surface at the supervisor", t.get("streamed"),
         t.get("inputs")),
        ("shutdown: the computing nodes stopped (SIGINT → exit)", t.get("stop_begin"),
         t.get("compute_stopped")),
        ("shutdown: the recorder drained, the bag closed, exit", t.get("compute_stopped"),
         t.get("recorder_stopped")),
        ("shutdown: the rest (the live bridge, the progress bar)",
         t.get("recorder_stopped") or t.get("stop_begin"), t.get("stop_end")),
        ("the bag checked", t.get("stop_end"), t.get("bag_checked")),
        ("the report's figures and report.md", t.get("bag_checked"), t.get("report_done")),
        ("command exit", t.get("report_done"), ended),
    ]
    for label, a, b in waits:
        print(f"  {label:58s} {span(a, b)}  at {b - launched if b else math.nan:5.2f}")


def bench_run(repeats: int) -> int:
    sample = str(ROOT / "config" / "sample_vehicle.yaml")
    launchdiv = str(ROOT / ".venv/bin/launchdiv")
    walls: dict[str, list[float]] = {"divergence": [], "run": [], "no-report": [],
                                     "single-process": []}
    last: dict[str, tuple[float, float, dict, Path]] = {}
    lambda_div: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            _, wall, proc = _timed([launchdiv, "divergence", sample, "--json"])
            walls["divergence"].append(wall)
            lambda_div["divergence"] = json.loads(proc.stdout)["lambda_div_N"]
            for mode, flags in (("run", []), ("no-report", ["--no-report"]),
                                ("single-process", ["--single-process"])):
                out = Path(tmp) / f"{mode}{k}"
                launched, wall, proc = _timed([launchdiv, "run", sample, "--out", str(out),
                                               "--json", *flags])
                walls[mode].append(wall)
                doc = json.loads(proc.stdout)
                if proc.returncode != 0:
                    print(f"launchdiv run {mode}: exit {proc.returncode}: {doc.get('error')}")
                    return 1
                lambda_div[mode] = doc["lambda_div_N"]
                last[mode] = (launched, launched + wall, doc, _node_events(out / "logs"))
    best = {k: min(v) for k, v in walls.items()}
    print(f"sample vehicle, best of {repeats} (load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores):")
    print(f"  launchdiv divergence                       {best['divergence']:6.2f} s")
    for mode, label in (("run", "separate processes, report"),
                        ("no-report", "separate processes, no report"),
                        ("single-process", "single process, report")):
        print(f"  launchdiv run ({label:30s}) {best[mode]:6.2f} s = "
              f"{best[mode] / best['divergence']:.2f} × divergence")
    print(f"  --single-process against the default: {best['single-process'] - best['run']:+.2f} s "
          f"({best['single-process'] / best['run']:.2f} ×)")
    spread = max(lambda_div.values()) - min(lambda_div.values())
    print(f"  λ_div (slope criterion): {lambda_div['divergence']:.1f} N offline, the runs "
          f"within {spread:.2e} N of it")
    ratio = best["run"] / best["divergence"]
    met = ratio <= RUN_TARGET
    print(f"  target launchdiv run ≤ {RUN_TARGET:g} × launchdiv divergence: "
          f"{'met' if met else 'NOT met'} ({ratio:.2f})")
    for mode in ("run", "single-process"):
        print(f"breakdown of the last `launchdiv run` ({mode}):")
        print_breakdown(*last[mode])
    return 0 if met and spread < 1e-6 * abs(lambda_div["divergence"]) else 1


def synthetic_inputs(stations: int) -> tuple[StationLoads, messages.DecodedBasis]:
    """A uniform 100-station free-free beam (core.modal) with tail-heavy load slopes."""
    from dataclasses import dataclass

    from launchdiv_ros.core.modal import modal_basis

    @dataclass
    class Beam:
        x: np.ndarray
        mass: np.ndarray
        rotary_inertia: np.ndarray
        flexural_rigidity: np.ndarray

    length = 3.68
    x = (np.arange(stations) + 0.5) * length / stations
    beam = Beam(x, np.full(stations, 1.0), np.zeros(stations), np.full(stations - 1, 2.9e5))
    basis = modal_basis(beam, count=9)
    cn = np.full(stations, 0.02)
    cn[-10:] += 0.4
    loads = StationLoads(x, cn, np.zeros(stations), 0.0201, 0.16)
    return loads, basis


def bench_stream(seconds: float, rate: float = 1.0, record: bool = True,
                 compression: str = "lz4") -> None:
    # This process joins the benchmark's private domain as its children do.
    os.environ.update(rh.isolated_env())
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    loads, basis = synthetic_inputs(STATIONS)
    samples_expected = round(seconds * RATE_HZ) + 1
    tmp = Path(tempfile.mkdtemp(prefix="launchdiv_bench_"))
    out = tmp / "stream"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=rh.DOMAIN_ID)
    node = rclpy.create_node("bench_source", context=context)
    statuses: list[messages.SweepVerdict] = []
    pubs = {t: node.create_publisher(Float64MultiArray, t, topics.qos_profile(t))
            for t in (topics.LOADS, topics.FREQUENCIES, topics.MODES)}
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    started: list[float] = []
    node.create_subscription(DiagnosticStatus, topics.RUN_INFO,
                             lambda m: started.append(time.monotonic()),
                             topics.qos_profile(topics.RUN_INFO))
    node.create_subscription(DiagnosticArray, topics.STATUS,
                             lambda m: statuses.append(messages.sweep_from_message(m)),
                             topics.qos_profile(topics.STATUS))
    # The graph signs and verifies as under `launchdiv run` (interfaces.auth): the inputs are
    # announced with the key the node processes get in their environment.
    from launchdiv_ros.interfaces import auth
    from launchdiv_ros.interfaces.graph_auth import GraphAuth

    key = auth.new_key()
    os.environ[auth.KEY_ENV] = auth.key_to_text(key)
    signer = GraphAuth(node, key)
    signer.publish(pubs[topics.LOADS], messages.loads_to_message(loads))
    signer.publish(pubs[topics.FREQUENCIES], messages.frequencies_to_message(basis.frequencies))
    signer.publish(pubs[topics.MODES], messages.modes_to_message(basis))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    procs = {"monitor": rh.node_process("divergence_monitor_node", {"stale_timeout": 5.0})}
    if record:
        procs["recorder"] = rh.node_process("recorder_node", {"out_dir": str(out),
                                                              "compression": compression})
    time.sleep(2.0)  # the recorder and monitor come up before the stream starts
    procs["response"] = rh.node_process("structural_response_node", {
        "lambda_values": [100.0], "alpha_deg": 1.0, "time_step": 1.0 / RATE_HZ,
        "end_time": seconds, "compare_time": seconds, "real_time_factor": rate,
        "autostart": True,
        "required_readers": ["divergence_monitor_node", *(["recorder"] if record else [])],
    })
    try:
        # CPU is measured from the run start (its run info) to the monitor's verdict.
        ok = rh.spin_until(executor, lambda: bool(started), 60.0)
        cpu0 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
        t0 = time.monotonic()
        ok = rh.spin_until(executor, lambda: any(s.complete for s in statuses),
                           seconds * 3 + 30.0)
        wall = time.monotonic() - t0
        cpu1 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
    finally:
        outputs = {k: rh.stop_process(p) for k, p in procs.items()}
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if not ok:
        print("stream: no final status", {k: v[-2000:] for k, v in outputs.items()})
        return
    (run,) = statuses[-1].runs
    bag_counts = _bag_counts(out)
    print(f"stream: {STATIONS} stations, Δt = {1 / RATE_HZ:g} s at real-time factor {rate:g} "
          f"for {seconds:g} s: {samples_expected} samples published, "
          f"{samples_expected / wall:.0f} samples/s achieved"
          + (f", bag compression {compression}" if record else ""))
    print(f"  monitor: {run.samples} samples judged, {run.lost_samples} lost "
          f"(expected {samples_expected})")
    if record:
        print(f"  bag: {bag_counts.get(topics.STATE, 0)} state messages "
              f"(lost {samples_expected - bag_counts.get(topics.STATE, 0)}), "
              f"all topics {bag_counts}")
    print(f"  wall {wall:.2f} s for {seconds:g} s simulated; CPU share over that window: "
          + ", ".join(f"{k} {(cpu1[k] - cpu0[k]) / wall * 100:.0f} %" for k in procs)
          + f" (of one core; {os.cpu_count()} cores); CPU per sample: "
          + ", ".join(f"{k} {(cpu1[k] - cpu0[k]) / samples_expected * 1e6:.0f} µs" for k in procs)
          + f"; load average {os.getloadavg()[0]:.1f} (other work on the machine)")


def _bag_counts(out: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    for path in out.glob("*.mcap"):
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                for _, channel, _ in reader.iter_messages():
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
                continue
            for channel_id, count in summary.statistics.channel_message_counts.items():
                topic = summary.channels[channel_id].topic
                counts[topic] = counts.get(topic, 0) + count
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-run", action="store_true")
    parser.add_argument("--skip-stream", action="store_true")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs of each command; the best is compared (default 2)")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated stream length")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="stream pace (0: as fast as possible, with ack windows)")
    parser.add_argument("--no-record", action="store_true", help="stream without the recorder")
    parser.add_argument("--compression", default="lz4", choices=("lz4", "zstd", "none"),
                        help="the recorder's chunk compression (default lz4)")
    args = parser.parse_args()
    status = 0
    if not args.skip_run:
        status = bench_run(args.repeats)
    if not args.skip_stream:
        bench_stream(args.seconds, args.real_time_factor, not args.no_record, args.compression)
    return status


if __name__ == "__main__":
    sys.exit(main())
