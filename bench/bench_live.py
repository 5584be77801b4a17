"""The live path: a state sample's publication to its verdict's, through the monitor, with the
recorder on the same stream; figures printed from this run.

For each rate (default 1 kHz and 10 kHz, 100 stations) a fresh divergence_monitor_node and
recorder_node run as subprocesses in a private ROS domain (ROS_AUTOMATIC_DISCOVERY_RANGE =
LOCALHOST) with a fresh graph key. This process plays the response node: short runs, each
announced on run_info, whose samples are signed (one record per 64 samples, announced ahead as
the response node does) and published on /launchdiv/response/state at the rate, on the wall
clock. A run's verdict is due at the first sample past its compare time (the trigger); the
latency of a run is the verdict status's header stamp (taken by the monitor as it publishes)
minus the wall time at which the trigger was published, both CLOCK_REALTIME on this machine.
Printed per rate: p50, p99 and max latency, and the same to this process's receipt of the
status; runs judged, samples lost (the monitor's count and the recorder's bag against what was
published); CPU of the monitor and of the recorder (utime + stime from /proc over the stream),
per sample and as a share of one core. Targets: p99 < 1 ms at 1 kHz; at 10 kHz zero loss with
recorder + monitor within one core.

    .venv/bin/python bench/bench_live.py [--rates 1000 10000] [--stations 100] [--seconds 10]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.interfaces import auth, messages, rosenv, topics  # noqa: E402

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
RUNS_PER_SWEEP = 10
TRIGGER_FRACTION = 0.8  # the compare time lies this far into each run


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, s (fields 14 and 15 of /proc/<pid>/stat)."""
    text = Path(f"/proc/{pid}/stat").read_text()
    fields = text[text.rindex(")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


@dataclass
class Case:
    rate: float
    stations: int
    seconds: float
    samples_per_run: int
    published: int = 0
    triggers: dict[str, int] = field(default_factory=dict)  # run_id -> publication, ns
    verdict_stamp: dict[str, int] = field(default_factory=dict)  # run_id -> status stamp, ns
    verdict_seen: dict[str, int] = field(default_factory=dict)  # run_id -> receipt here, ns
    lost_at_verdict: int = 0
    stale: int = 0


def run_case(case: Case, domain: int, workdir: Path) -> dict[str, float]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from launchdiv_ros.interfaces.graph_auth import GraphAuth

    key = auth.new_key()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env[auth.KEY_ENV] = auth.key_to_text(key)
    bag = workdir / f"bag_{int(case.rate)}"
    monitor = subprocess.Popen(
        [sys.executable, "-m", "launchdiv_ros.nodes.divergence_monitor_node"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    recorder = subprocess.Popen(
        [sys.executable, "-m", "launchdiv_ros.nodes.recorder_node", "--ros-args",
         "-p", f"out_dir:={bag}", "-p", "flush_period_s:=0.5"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_live_publisher", context=context)
    signer = GraphAuth(node, key)
    state_pub = node.create_publisher(JointState, topics.STATE, topics.qos_profile(topics.STATE))
    info_pub = node.create_publisher(DiagnosticStatus, topics.RUN_INFO,
                                     topics.qos_profile(topics.RUN_INFO))

    def on_status(msg: DiagnosticArray) -> None:
        seen = time.time_ns()
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        try:
            sweep = messages.sweep_from_message(msg)
        except Exception:  # a status this bench cannot read is not a verdict
            return
        for run in sweep.runs:
            if run.run_id not in case.verdict_stamp:
                case.verdict_stamp[run.run_id] = stamp
                case.verdict_seen[run.run_id] = seen
                case.lost_at_verdict += run.lost_samples
                case.stale += run.state == topics.STATE_STALE

    node.create_subscription(DiagnosticArray, topics.STATUS, on_status,
                             topics.qos_profile(topics.STATUS))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 30.0
        while (state_pub.get_subscription_count() < 2 or info_pub.get_subscription_count() < 2
               or signer.publisher.get_subscription_count() < 2
               or node.count_publishers(topics.STATUS) < 1):
            if time.monotonic() > deadline or monitor.poll() is not None \
                    or recorder.poll() is not None:
                raise RuntimeError("the monitor or the recorder never joined the graph")
            time.sleep(0.02)
        time.sleep(0.5)  # the last endpoints' matching completes on the other side too
        cpu_monitor0, cpu_recorder0 = cpu_seconds(monitor.pid), cpu_seconds(recorder.pid)
        wall0 = time.monotonic()
        stream_time = stream(case, node, signer, state_pub, info_pub)
        state_pub.wait_for_all_acked(Duration(seconds=20.0))
        runs = len(case.triggers)
        deadline = time.monotonic() + 10.0
        while len(case.verdict_stamp) < runs and time.monotonic() < deadline:
            time.sleep(0.01)
        window = time.monotonic() - wall0
        cpu_monitor = cpu_seconds(monitor.pid) - cpu_monitor0
        cpu_recorder = cpu_seconds(recorder.pid) - cpu_recorder0
    finally:
        for process in (monitor, recorder):
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        codes = [process.wait(timeout=60) for process in (monitor, recorder)]
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)

    from launchdiv_ros.bag import BagReader

    in_bag = BagReader(bag).topics[topics.STATE].message_count
    judged = [run for run in case.triggers if run in case.verdict_stamp]
    to_publication = np.array([case.verdict_stamp[r] - case.triggers[r] for r in judged]) * 1e-9
    to_receipt = np.array([case.verdict_seen[r] - case.triggers[r] for r in judged]) * 1e-9
    return {
        "stream_time": stream_time, "window": window, "runs": runs, "judged": len(judged),
        "to_publication": to_publication, "to_receipt": to_receipt, "in_bag": in_bag,
        "cpu_monitor": cpu_monitor, "cpu_recorder": cpu_recorder, "codes": codes,
    }


def stream(case: Case, node: object, signer: object, state_pub: object, info_pub: object) -> float:
    """Publish runs back to back at ``case.rate`` for ``case.seconds``; the stream's duration."""
    rng = np.random.default_rng(16)
    names = topics.station_names(case.stations)
    dt = 1.0 / case.rate  # simulated step = wall period: real time
    per_run = case.samples_per_run
    trigger = round(TRIGGER_FRACTION * per_run)
    compare_time = (trigger - 0.5) * dt
    runs = max(1, round(case.seconds * case.rate / per_run))
    zeros = np.zeros(case.stations)
    alpha0 = math.radians(5.0)
    publish = state_pub.handle.publish_raw
    step = auth.MAX_DIGESTS_PER_RECORD
    start = time.monotonic()
    published = 0
    with state_pub.handle:
        for index in range(runs):
            sweep = index // RUNS_PER_SWEEP
            run_id = f"bench-live-{int(case.rate)}-{sweep:04d}/run{index % RUNS_PER_SWEEP:03d}"
            start_ns = time.time_ns()
            info = messages.RunInfo(
                run_id=run_id, lambda_N=1000.0 + index % RUNS_PER_SWEEP, alpha_deg=5.0,
                time_step_s=dt, end_time_s=(per_run - 1) * dt, compare_time_s=compare_time,
                sweep_id=f"bench-live-{int(case.rate)}-{sweep:04d}",
                run_index=index % RUNS_PER_SWEEP, run_count=RUNS_PER_SWEEP,
                station_count=case.stations, real_time_factor=1.0, vehicle="bench",
                start_stamp_ns=start_ns)
            signer.publish(info_pub, messages.run_info_to_message(info))
            encoder = messages.StateEncoder(run_id, names)
            alpha = alpha0 + 1e-4 * rng.standard_normal((per_run, case.stations))
            samples = [encoder.encode(i * dt, zeros, zeros, alpha[i], start_ns)
                       for i in range(per_run)]
            for i, data in enumerate(samples):
                if i % step == 0:  # announced ahead, a record per 64 samples
                    signer.announce(topics.STATE, [auth.digest(d) for d in samples[i:i + step]])
                delay = start + published * dt - time.monotonic()
                if delay > 0.0002:
                    time.sleep(delay)
                if i == trigger:
                    case.triggers[run_id] = time.time_ns()
                publish(data)
                published += 1
    case.published = published
    return time.monotonic() - start


def report(case: Case, result: dict[str, object]) -> bool:
    pub, rec = result["to_publication"], result["to_receipt"]
    print(f"{case.rate:.0f} samples/s x {case.stations} stations, {case.seconds:g} s "
          f"({case.samples_per_run} samples a run, {result['runs']} runs)")
    if len(pub):
        print(f"   latency to the verdict's publication  p50 {np.percentile(pub, 50) * 1e3:6.3f} ms"
              f"  p99 {np.percentile(pub, 99) * 1e3:6.3f} ms  max {pub.max() * 1e3:6.3f} ms")
        print(f"   latency to its receipt here           p50 {np.percentile(rec, 50) * 1e3:6.3f} ms"
              f"  p99 {np.percentile(rec, 99) * 1e3:6.3f} ms  max {rec.max() * 1e3:6.3f} ms")
    published = case.published
    rate = published / result["stream_time"]
    print(f"   published {published} samples at {rate:.0f}/s; verdicts {result['judged']}/"
          f"{result['runs']} (stale {case.stale}); lost before verdicts (monitor) "
          f"{case.lost_at_verdict}; in the bag {result['in_bag']} (lost "
          f"{published - result['in_bag']})")
    window = result["window"]
    mon, rec_cpu = result["cpu_monitor"], result["cpu_recorder"]
    both = mon + rec_cpu
    print(f"   CPU per sample: monitor {mon / published * 1e6:.1f} µs, recorder "
          f"{rec_cpu / published * 1e6:.1f} µs, together {both / published * 1e6:.1f} µs; "
          f"{100 * both / window:.0f} % of one core over {window:.1f} s "
          f"(monitor {100 * mon / window:.0f} %, recorder {100 * rec_cpu / window:.0f} %)")
    lossless = (published == result["in_bag"] and case.lost_at_verdict == 0
                and result["judged"] == result["runs"] and case.stale == 0)
    verdicts = []
    if case.rate <= 1000 and len(pub):
        p99 = float(np.percentile(pub, 99))
        verdicts.append(f"p99 < 1 ms: {'ok' if p99 < 1e-3 else 'MISSED'}")
    if case.rate >= 10_000:
        verdicts.append(f"zero loss: {'ok' if lossless else 'MISSED'}")
        verdicts.append(f"within one core: {'ok' if both <= window else 'MISSED'}")
    print("   " + "; ".join([*verdicts, f"exit codes {result['codes']}"]))
    return lossless and all("MISSED" not in v for v in verdicts)


ECHO_TOPIC = "/bench_live/echo"


def echo_node() -> int:
    """The floor: a bare rclpy node (one raw subscription, no parameter services) that answers
    each state sample with its stamp and the wall time it got it (std_msgs/Header)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    rclpy.init()
    node = rclpy.create_node("bench_live_echo", start_parameter_services=False)
    reply = node.create_publisher(Header, ECHO_TOPIC, 1000)
    answer = Header()

    def on_state(data: bytes) -> None:
        answer.frame_id = str(time.time_ns())
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        answer.stamp.sec, answer.stamp.nanosec = sec, nanosec
        reply.publish(answer)

    node.create_subscription(JointState, topics.STATE, on_state, topics.qos_profile(topics.STATE),
                             raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    with contextlib.suppress(KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        executor.spin()
    return 0


def floor(rate: float, stations: int, seconds: float, domain: int) -> np.ndarray:
    """Receipt minus publication of every sample by :func:`echo_node`, s."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    echo = subprocess.Popen([sys.executable, __file__, "--echo"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_live_floor", context=context)
    pub = node.create_publisher(JointState, topics.STATE, topics.qos_profile(topics.STATE))
    received: dict[int, int] = {}

    def on_echo(msg: Header) -> None:
        received[msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec] = int(msg.frame_id)

    node.create_subscription(Header, ECHO_TOPIC, on_echo, 1000)
    sent: dict[int, int] = {}
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 or node.count_publishers(ECHO_TOPIC) < 1:
            if time.monotonic() > deadline or echo.poll() is not None:
                raise RuntimeError("the echo node never joined the graph")
            time.sleep(0.02)
        time.sleep(0.5)
        encoder = messages.StateEncoder("bench-live-floor/run000", topics.station_names(stations))
        zeros = np.zeros(stations)
        dt = 1.0 / rate
        start = time.monotonic()
        with pub.handle:
            publish = pub.handle.publish_raw
            for i in range(round(rate * seconds)):
                data = encoder.encode(i * dt, zeros, zeros, zeros, 0)
                delay = start + i * dt - time.monotonic()
                if delay > 0.0002:
                    time.sleep(delay)
                sent[round(i * dt * 1e9)] = time.time_ns()
                publish(data)
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 5.0
        while len(received) < len(sent) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        echo.send_signal(signal.SIGINT)
        echo.wait(timeout=30)
        node.destroy_node()
        rclpy.shutdown(context=context)
    return np.array([received[k] - sent[k] for k in sent if k in received]) * 1e-9


def main() -> int:
    if sys.argv[1:] == ["--echo"]:
        return echo_node()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[1000.0, 10_000.0])
    parser.add_argument("--stations", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    rosenv.prepare()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    workdir = Path(tempfile.mkdtemp(prefix="bench_live_"))
    # below the tests' domains (test/dds.py hands out 101..230): a bench run beside the suite
    # must not feed its samples to a test's monitor
    base = 30 + os.getpid() % 60
    ok = True
    for number, rate in enumerate(args.rates):
        if rate <= 1000:
            lag = floor(rate, args.stations, min(args.seconds, 5.0), base + 2 * number + 1)
            print(f"floor at {rate:.0f}/s: a bare rclpy subscriber in its own process gets a "
                  f"sample p50 {np.percentile(lag, 50) * 1e3:.3f} ms, p99 "
                  f"{np.percentile(lag, 99) * 1e3:.3f} ms, max {lag.max() * 1e3:.3f} ms after its "
                  f"publication ({lag.size} samples): the middleware and this machine's "
                  "scheduling, which no node can go below")
        # about 20 runs a second: enough verdicts for a p99 in 10 s
        case = Case(rate=rate, stations=args.stations, seconds=args.seconds,
                    samples_per_run=max(20, round(rate / 20)))
        ok &= report(case, run_case(case, base + 2 * number, workdir))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
