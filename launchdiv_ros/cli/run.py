"""``launchdiv run``: bring up the ROS 2 graph, run the λ sweep, record it, print the verdict.

The graph is the four computing nodes and the recorder (launchdiv_ros.graph), each its own
process by default or all in this one with ``--single-process``. This command is a supervisor:
it subscribes to /launchdiv/divergence/status, waits for the sweep's final status (complete, or
stale when the response stopped), stops the graph (the recorder last, so the bag is finished) and
prints the paper's Table 1, λ_div, the margin and the bag path.

Exit codes: 0 the sweep completed; 1 a node died (named, with its exit code) or the sweep went
stale; 2 bad input; 130 interrupted (Ctrl-C: the graph is stopped and the bag finished).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from launchdiv_ros import graph, messages, rosenv, topics
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.vehicle import load_vehicle

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
SURFACE_WAIT_S = 30.0  # longest wait for /launchdiv/viz/surface after the verdict, s


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run the ROS 2 graph on a vehicle, record an MCAP bag, print the verdict",
        description=__doc__.splitlines()[0],
    )
    p.add_argument("config", nargs="?", default=None,
                   help="vehicle YAML (default: the sample vehicle)")
    p.add_argument("--out", default=None,
                   help="bag directory (default runs/<UTC timestamp>_<vehicle name>/)")
    p.add_argument("--single-process", action="store_true",
                   help="all nodes in this process (MultiThreadedExecutor)")
    p.add_argument("--real-time-factor", type=float, default=0.0, metavar="R",
                   help="0 = as fast as possible (default), 1 = wall-clock pace")
    p.add_argument("--lambda", dest="lambda_values", type=float, nargs="+", default=None,
                   metavar="N", help="λ values, N (default: the vehicle's analysis.lambda_sweep)")
    p.add_argument("--alpha-deg", type=float, default=None, metavar="A",
                   help="gust angle α0, deg (default: flight.alpha_deg)")
    p.add_argument("--resolution", default=None, help="panel mesh resolution")
    p.add_argument("--stale-timeout", type=float, default=None, metavar="S",
                   help="monitor: seconds without samples before a run is STALE")
    p.add_argument("--timeout", type=float, default=600.0, metavar="S",
                   help="give up after this many seconds (default 600)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--no-report", action="store_true",
                   help="do not write <out>/report/ (report.md and the figures) from the bag")
    from launchdiv_ros.foxglove_bridge import add_arguments as add_foxglove_arguments

    add_foxglove_arguments(p)
    p.set_defaults(handler=run)


def _check_arguments(args: argparse.Namespace) -> None:
    rate = args.real_time_factor
    if not math.isfinite(rate) or rate < 0.0:
        raise InputError(f"--real-time-factor = {rate:g}: must be >= 0")
    if args.lambda_values is not None:
        for value in args.lambda_values:
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f"--lambda {value:g}: every λ must be finite and > 0 N")
        if len(set(args.lambda_values)) != len(args.lambda_values):
            raise InputError(f"--lambda {args.lambda_values}: must not repeat a λ")
    if args.alpha_deg is not None:
        a = args.alpha_deg
        if not math.isfinite(a) or a == 0.0 or abs(a) > 20.0:
            raise InputError(f"--alpha-deg = {a:g}: must be non-zero with |α| <= 20°")
    if args.timeout <= 0.0:
        raise InputError(f"--timeout = {args.timeout:g}: must be > 0 s")


def default_out_dir(vehicle_name: str, root: str = "runs") -> Path:
    """runs/<UTC timestamp>_<vehicle name>/ under the current directory."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    return Path(root) / f"{stamp}_{vehicle_name}"


def bag_file(out_dir: Path) -> Path:
    """The MCAP file the recorder writes: <out>/<dir name>_0.mcap."""
    return out_dir / f"{out_dir.name}_0.mcap"


class Supervisor:
    """A small node of this command: keeps the monitor's latest sweep status."""

    def __init__(self, context: Any) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = rclpy.create_node("launchdiv_run", context=context)
        self.latest: messages.SweepVerdict | None = None
        self.node.create_subscription(
            DiagnosticArray, topics.STATUS, self._on_status, topics.qos_profile(topics.STATUS)
        )
        from visualization_msgs.msg import MarkerArray

        self.surface = False
        self.node.create_subscription(MarkerArray, topics.VIZ_SURFACE, self._on_surface,
                                      topics.qos_profile(topics.VIZ_SURFACE))

    def _on_surface(self, msg: Any) -> None:
        self.surface = True

    def _on_status(self, msg: Any) -> None:
        try:
            self.latest = messages.sweep_from_message(msg)
        except InputError as err:
            self.node.get_logger().warning(f"skipped a status: {err}")

    @property
    def final(self) -> messages.SweepVerdict | None:
        status = self.latest
        if status is not None and status.state == topics.SWEEP_STALE:
            return status
        # the α-study runs are one-run sweeps recorded before the λ sweep: not the end
        if status is not None and status.complete and \
                topics.ALPHA_STUDY_TAG not in status.sweep_id:
            return status
        return None


def run(args: argparse.Namespace) -> int:
    _check_arguments(args)
    config = str(Path(args.config).resolve()) if args.config else ""
    vehicle = load_vehicle(config or _sample_path())
    out_dir = Path(args.out) if args.out else default_out_dir(vehicle.name)
    if out_dir.exists():
        raise InputError(f"--out {out_dir}: already exists; the recorder needs a new directory")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    parameters = graph.graph_parameters(
        config, str(out_dir.resolve()),
        lambda_values=args.lambda_values, alpha_deg=args.alpha_deg,
        real_time_factor=args.real_time_factor, resolution=args.resolution,
        stale_timeout=args.stale_timeout,
    )  # fmt: skip

    rosenv.prepare()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    # Ctrl-C must reach this loop as KeyboardInterrupt, so rclpy installs no handler.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    started = time.monotonic()
    supervisor = Supervisor(context)
    if args.single_process:
        nodes: Any = graph.InProcessGraph(parameters, context)
    else:
        nodes = graph.ProcessGraph(parameters)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(supervisor.node)
    code = EXIT_OK
    failure = ""
    from launchdiv_ros.progress import Progress, progress_enabled

    bar = Progress("λ sweep", enabled=progress_enabled(json_output=args.json), unit="run")
    live = None
    if args.foxglove is not None:
        from launchdiv_ros.foxglove_bridge import LiveBridgeThread

        live = LiveBridgeThread(host=args.host, port=args.foxglove)
        print(f"launchdiv: run: foxglove on ws://{args.host}:{live.start()}", file=sys.stderr)
    try:
        nodes.start()
        deadline = started + args.timeout
        while supervisor.final is None:
            executor.spin_once(timeout_sec=0.05)
            latest = supervisor.latest
            if latest is not None and topics.ALPHA_STUDY_TAG not in latest.sweep_id:
                bar(latest.runs_done, max(latest.run_count, 1))
            dead = nodes.dead()
            if dead:
                failure = "; ".join(d.describe() for d in dead)
                for d in dead:
                    tail = nodes.log_tail(d.name)
                    if tail:
                        failure += f"\n--- last lines of {d.name} ---\n{tail}"
                code = EXIT_FAILED
                break
            if time.monotonic() > deadline:
                failure = f"no final verdict within --timeout {args.timeout:g} s"
                code = EXIT_FAILED
                break
        # The report draws Fig. 3 from the bag: give the viz node's panel solve time to land.
        end = time.monotonic() + SURFACE_WAIT_S
        while code == EXIT_OK and not supervisor.surface and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        # The recorder must see the final status before it is stopped.
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
        failure = "interrupted"
    finally:
        bar.close()
        exits = nodes.stop()
        if live is not None:
            live.stop()
        executor.remove_node(supervisor.node)
        supervisor.node.destroy_node()
        rclpy.try_shutdown(context=context)
    wall = time.monotonic() - started

    final = supervisor.final or supervisor.latest
    if final is not None and final.state == topics.SWEEP_STALE and code == EXIT_OK:
        code = EXIT_FAILED
        failure = "the sweep went STALE: the response stopped before every run was judged"
    recorder_code = exits.get(graph.RECORDER[0])
    if code == EXIT_OK and recorder_code not in (0, None):
        code = EXIT_FAILED
        failure = f"the recorder exited with code {recorder_code}: the bag may be incomplete"
    bag = bag_file(out_dir)
    report_dir = None
    if not args.no_report and bag.exists() and code != EXIT_INTERRUPTED:
        from launchdiv_ros.report import write_bag_report

        try:
            report_dir = write_bag_report(out_dir, out_dir / "report").markdown
        except Exception as err:  # the verdict stands without its report: say why
            print(f"launchdiv: run: report not written: {type(err).__name__}: {err}",
                  file=sys.stderr)
    document = _document(vehicle, final, out_dir, bag, wall, exits, failure, code)
    document["report"] = None if report_dir is None else str(report_dir)
    if args.json:
        print(json.dumps(document, indent=2))
    else:
        _print_report(vehicle, final, out_dir, bag, wall, failure)
        if report_dir is not None:
            print(f"report: {report_dir}")
    if failure and args.json:
        print(f"launchdiv: run: {failure.splitlines()[0]}", file=sys.stderr)
    return code


def _sample_path() -> str:
    from importlib.resources import files

    return str(files("launchdiv_ros") / "data" / "sample_vehicle.yaml")


def _finite(value: float) -> float | None:
    return value if isinstance(value, float) and math.isfinite(value) else None


def _document(vehicle: Any, final: messages.SweepVerdict | None, out_dir: Path, bag: Path,
              wall: float, exits: dict[str, int], failure: str, code: int) -> dict[str, Any]:
    runs = [] if final is None else [
        {
            "lambda_N": r.lambda_N, "phi_nose_rad": _finite(r.phi_nose_rad),
            "phi_tail_rad": _finite(r.phi_tail_rad),
            "phi_average_rad": _finite(r.phi_average_rad),
            "phi_initial_rad": r.phi_initial_rad, "delta_phi_rad": _finite(r.delta_phi_rad),
            "state": r.state, "samples": r.samples, "lost_samples": r.lost_samples,
        }
        for r in final.runs
    ]  # fmt: skip
    return {
        "vehicle": vehicle.name,
        "alpha_deg": None if final is None else final.alpha_deg,
        "compare_time_s": final.runs[0].compare_time_s if final and final.runs else None,
        "runs": runs,
        "lambda_div_N": None if final is None else _finite(final.lambda_div_N),
        "bracketed": bool(final and final.bracketed),
        "reference_lambda_N": None if final is None else _finite(final.reference_lambda_N),
        "margin_percent": None if final is None else _finite(final.margin_percent),
        "state": None if final is None else final.state,
        "bag_dir": str(out_dir),
        "bag_file": str(bag),
        "bag_written": bag.exists(),
        "wall_time_s": wall,
        "node_exit_codes": exits,
        "error": failure or None,
        "exit_code": code,
    }


def _print_report(vehicle: Any, final: messages.SweepVerdict | None, out_dir: Path, bag: Path,
                  wall: float, failure: str) -> None:
    out = sys.stdout
    if final is not None and final.runs:
        compare = final.runs[0].compare_time_s
        print(f"Table 1 — {vehicle.name}, α0 = {final.alpha_deg:g}°, Δφ at t = {compare:g} s",
              file=out)
        header = ("λ (N)", "φ_nose (rad)", "φ_tail (rad)", "φ_average (rad)", "φ_initial (rad)",
                  "Δφ (rad)", "verdict")  # fmt: skip
        print("  ".join(f"{h:>15}" for h in header), file=out)
        for r in final.runs:
            cells = [f"{r.lambda_N:15.6g}"] + [
                f"{v:15.6f}" if math.isfinite(v) else f"{'—':>15}"
                for v in (r.phi_nose_rad, r.phi_tail_rad, r.phi_average_rad, r.phi_initial_rad)
            ]
            delta = f"{r.delta_phi_rad:+15.6f}" if math.isfinite(r.delta_phi_rad) else f"{'—':>15}"
            print("  ".join([*cells, delta, f"{r.state:>15}"]), file=out)
        if final.bracketed:
            print(f"λ_div = {final.lambda_div_N:.1f} N", file=out)
            if math.isfinite(final.margin_percent):
                print(f"margin = {final.margin_percent:+.2f} % over λ_ref = "
                      f"{final.reference_lambda_N:g} N", file=out)
        else:
            print("λ_div: not bracketed by the sweep (every run has the same verdict)", file=out)
        lost = sum(r.lost_samples for r in final.runs)
        samples = sum(r.samples for r in final.runs)
        print(f"monitor: {samples} samples judged, {lost} lost", file=out)
    else:
        print("no verdict received", file=out)
    print(f"bag: {bag if bag.exists() else out_dir} ({wall:.2f} s wall)", file=out)
    if failure:
        print(f"launchdiv: run: {failure}", file=sys.stderr)
