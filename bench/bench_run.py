"""Benchmarks of the ROS 2 service, figures printed from this run.

1. ``launchdiv run`` end to end on the previous sample vehicle
   (test/data/legacy_sample_vehicle.yaml): wall time with separate processes (target < 10 s)
   and with --single-process; the verdict must equal the offline sweep.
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


def bench_run() -> None:
    from launchdiv_ros.core.divergence import divergence_sweep
    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.pipeline import prepare

    sample = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
    vehicle = load_vehicle(str(sample))
    a = vehicle.analysis
    t0 = time.perf_counter()
    ready = prepare(vehicle)
    offline = divergence_sweep(ready.basis, ready.loads, a.lambda_values,
                               math.radians(vehicle.flight.alpha_deg), a.time_step, a.end_time,
                               a.compare_time, vehicle.flight.reference_lambda)
    offline_s = time.perf_counter() - t0
    print(f"offline sweep (prepare + {len(a.lambda_values)} runs): {offline_s:.2f} s, "
          f"λ_div = {offline.lambda_div:.2f} N")
    for mode in ([], ["--no-report"], ["--single-process"]):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "bag"
            t0 = time.perf_counter()
            proc = subprocess.run(
                [str(ROOT / ".venv/bin/launchdiv"), "run", "--out", str(out), "--json", *mode],
                env=rh.isolated_env(), capture_output=True, text=True, timeout=300,
            )
            wall = time.perf_counter() - t0
            doc = json.loads(proc.stdout)
            worst = max(abs(r["delta_phi_rad"] - o.delta_phi)
                        for r, o in zip(doc["runs"], offline.runs, strict=True))
            label = {(): "separate processes", ("--no-report",): "separate processes, no report",
                     ("--single-process",): "single process"}[tuple(mode)]
            print(f"launchdiv run ({label}): {wall:.2f} s wall in all, {doc['wall_time_s']:.2f} s "
                  f"graph up to verdict and stop (the rest: start-up, report) "
                  f"(exit {proc.returncode}), "
                  f"λ_div = {doc['lambda_div_N']:.2f} N (offline {offline.lambda_div:.2f}), "
                  f"max |Δφ online − offline| = {worst:.2e} rad, bag written: "
                  f"{doc['bag_written']}")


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
    rh.isolate_this_process()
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
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated stream length")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="stream pace (0: as fast as possible, with ack windows)")
    parser.add_argument("--no-record", action="store_true", help="stream without the recorder")
    parser.add_argument("--compression", default="lz4", choices=("lz4", "zstd", "none"),
                        help="the recorder's chunk compression (default lz4)")
    args = parser.parse_args()
    if not args.skip_run:
        bench_run()
    if not args.skip_stream:
        bench_stream(args.seconds, args.real_time_factor, not args.no_record, args.compression)
    return 0


if __name__ == "__main__":
    sys.exit(main())
