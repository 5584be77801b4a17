"""``launchdiv run``: bring up the ROS 2 graph, run the λ sweep, record it, print the verdict.

The graph is the four computing nodes and the recorder (launchdiv_ros.runtime.graph), each its own
process by default or all in this one with ``--single-process``. This command is a supervisor:
it subscribes to /launchdiv/divergence/status, waits for the sweep's final status (complete, or
stale when the response stopped), stops the graph (the recorder last, so the bag is finished) and
prints the paper's Table 1, λ_div, the margin, the exact stability boundary and the bag path.

Every option is checked (with the nodes' own ranges) before anything starts or is written. The run
refuses a ROS domain (``--domain-id``, default $ROS_DOMAIN_ID or 0, inherited by every node) where
another launchdiv graph is up: discovering one takes seconds, so the graph starts at once and the
domain is watched while it comes up (:class:`GraphWatch`); on a conflict every node is stopped,
the --out folder is taken back (nothing of the run remains) and the command exits 2. The sweeps
are tagged with a uuid4 so its supervisor and monitor never take another graph's runs. With
``--namespace /a`` the whole graph runs under /a (every launchdiv name is relative), so graphs in
different namespaces share a domain; the refusal is per namespace. ``--sim-time``: the response
node publishes the simulated time on /clock and every other node follows it (``use_sim_time``).
<out>/ holds the bag, the nodes' logs (<out>/logs/<node>.log) and the report (<out>/report/).

Exit codes: 0 the sweep completed; 1 a node died (named, with its exit code) or the sweep went
stale; 2 bad input; 130 interrupted (Ctrl-C: the graph is stopped and the bag finished).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import uuid
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from launchdiv_ros.cli.common import gust_alpha_deg, output_dir
from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import ConfigError, InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import auth, messages, rosenv, topics
from launchdiv_ros.runtime import graph

if TYPE_CHECKING:
    import threading

    from launchdiv_ros.core.vehicle import Vehicle

COMMAND_START = time.time()  # this module's imports are done (the timeline's second stage)
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
DOMAIN_ID_RANGE = (0, 232)  # the ROS 2 domain ids usable on Linux (DDS port arithmetic)
LOGS_DIR = "logs"  # <out>/logs/<node>.log


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run the ROS 2 graph on a vehicle, record an MCAP bag, print the verdict",
        description=__doc__.splitlines()[0],
    )
    p.add_argument("config", nargs="?", default=None,
                   help="vehicle YAML (default: the sample vehicle)")
    p.add_argument("--out", default=None, type=output_dir,
                   help="bag directory, new or empty; its parent must exist (default "
                        "runs/<UTC timestamp>_<vehicle name>/); the nodes' logs go to <out>/logs/")
    p.add_argument("--single-process", action="store_true",
                   help="all nodes in this process (MultiThreadedExecutor)")
    p.add_argument("--real-time-factor", type=float, default=0.0, metavar="R",
                   help="0 = as fast as possible (default), 1 = wall-clock pace")
    p.add_argument("--lambda", dest="lambda_values", nargs="+", default=None, metavar="L",
                   help="λ values, N, comma- or space-separated: 30000,35000 or 30000 35000 "
                        "(default: the vehicle's analysis.lambda_sweep)")
    p.add_argument("--alpha-deg", type=gust_alpha_deg, default=None, metavar="A",
                   help="gust angle α0, deg (default: flight.alpha_deg)")
    p.add_argument("--resolution", default=None, help="panel mesh resolution")
    p.add_argument("--mach", type=float, default=None, metavar="M",
                   help="free-stream Mach number (default: flight.mach); the margin's λ_ref "
                        "stays flight.reference_lambda")
    p.add_argument("--namespace", default="", metavar="NS",
                   help="ROS namespace of the whole graph, e.g. /vehicle_a (default: the root)")
    p.add_argument("--sim-time", action="store_true",
                   help="run the graph on simulated time: /clock from the response node, "
                        "use_sim_time on every other node")
    from launchdiv_ros.cli.respond import add_aero_coupling_option

    add_aero_coupling_option(p)
    p.add_argument("--stale-timeout", type=float, default=None, metavar="S",
                   help="monitor: seconds without samples before a run is STALE")
    p.add_argument("--domain-id", type=_domain_id, default=None, metavar="N",
                   help=f"ROS domain of the graph, {DOMAIN_ID_RANGE[0]}…{DOMAIN_ID_RANGE[1]} "
                        "(default: $ROS_DOMAIN_ID, else 0)")
    p.add_argument("--timeout", type=float, default=600.0, metavar="S",
                   help="give up after this many seconds (default 600)")
    p.add_argument("--trajectory", metavar="FLIGHT.csv", default=None,
                   help="also the flight margin: compute the envelope along this trajectory, "
                        "publish it latched, play its rows as telemetry at --real-time-factor "
                        "(0: as fast as possible) to flight_margin_node, record it all")
    p.add_argument("--points", type=int, default=None, metavar="N",
                   help="with --trajectory: about N envelope flight times (default 12; "
                        "launchdiv envelope's is 50)")
    p.add_argument("--mach-step", type=float, default=None, metavar="DM",
                   help="with --trajectory: the envelope's Mach grid spacing (default 0.1); its "
                        "mesh is --resolution, coarse unless given")
    p.add_argument("--alarm-threshold", type=float, default=None, metavar="M",
                   help="with --trajectory: the alarm turns on below this margin λ_div/λ − 1 "
                        "(default 0.5)")
    p.add_argument("--telemetry-timeout", type=float, default=None, metavar="S",
                   help="with --trajectory: seconds without telemetry before the margin is "
                        "STALE (default 1)")
    p.add_argument("--montecarlo", type=_samples, default=None, metavar="N",
                   help="also run a Monte Carlo study of N samples over the vehicle file's "
                        "uncertainty section beside the graph (as launchdiv montecarlo at the "
                        "flight point) and publish its summary, latched, on "
                        f"{topics.MONTECARLO_SUMMARY} (recorded in the bag)")
    p.add_argument("--montecarlo-seed", type=_seed, default=0, metavar="S",
                   help="the study's seed (default: %(default)s)")
    p.add_argument("--montecarlo-workers", type=_workers, default=None, metavar="K",
                   help="worker processes of the study's embedded Dask cluster (default: the "
                        "cores this process may use; 0: in this process, without Dask)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--no-report", action="store_true",
                   help="do not write <out>/report/ (report.md and the figures) from the bag")
    from launchdiv_ros.runtime.foxglove import add_arguments as add_foxglove_arguments

    add_foxglove_arguments(p)
    p.set_defaults(handler=run)


def _bounded_integer(value: str, low: int, high: int) -> int:
    try:
        number = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r}: must be an integer") from None
    if not low <= number <= high:
        raise argparse.ArgumentTypeError(f"{value!r}: must be in [{low}, {high}]")
    return number


def _samples(value: str) -> int:
    return _bounded_integer(value, 1, limits.MAX_MONTE_CARLO_SAMPLES)


def _seed(value: str) -> int:
    return _bounded_integer(value, 0, limits.MAX_SEED)


def _workers(value: str) -> int:
    from launchdiv_ros.study.engine import MAX_LOCAL_WORKERS

    return _bounded_integer(value, 0, MAX_LOCAL_WORKERS)


def _domain_id(value: str) -> int:
    """argparse type of --domain-id: an integer in DOMAIN_ID_RANGE."""
    low, high = DOMAIN_ID_RANGE
    try:
        number = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r}: must be an integer") from None
    if not low <= number <= high:
        raise argparse.ArgumentTypeError(f"{value!r}: must be in {low}…{high}")
    return number


def domain_id_of(args: argparse.Namespace) -> int:
    """--domain-id, else $ROS_DOMAIN_ID, else 0 (the ROS default)."""
    if args.domain_id is not None:
        return int(args.domain_id)
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        return _domain_id(text)
    except argparse.ArgumentTypeError as err:
        raise InputError(f"ROS_DOMAIN_ID = {err}; or give --domain-id") from None


def lambda_values_of(tokens: list[str] | None) -> list[float] | None:
    """--lambda 30000,35000 or --lambda 30000 35000 (or both mixed): λ values, N.

    The tokens are joined with commas and read by ``launchdiv divergence``'s own parser."""
    if tokens is None:
        return None
    from launchdiv_ros.cli.divergence import parse_lambda_list

    return parse_lambda_list(",".join(token.strip(",") for token in tokens))


def _in_range(option: str, value: float, bound: limits.Bound) -> None:
    if not bound.contains(value):
        raise InputError(f"{option} = {value:g}: {bound.rule}")


# The response node's parameter behind each option, for the one-line message.
_OPTION_OF_PARAMETER = {"lambda_values": "--lambda", "alpha_deg": "--alpha-deg",
                        "real_time_factor": "--real-time-factor"}


def check_arguments(args: argparse.Namespace, vehicle: Vehicle) -> None:
    """Every option and the vehicle file's values against the rules the nodes apply
    (core.limits, core.aero.methods), so that a value a node would refuse never starts a graph
    or leaves a half-written bag. Imports no ROS package."""
    from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS
    from launchdiv_ros.core.aero.methods import check_mach

    _in_range("--real-time-factor", args.real_time_factor, limits.REAL_TIME_FACTOR)
    if args.stale_timeout is not None:
        _in_range("--stale-timeout", args.stale_timeout, limits.STALE_TIMEOUT_S)
    if args.resolution is not None and args.resolution not in RESOLUTION_PRESETS:
        raise InputError(f"--resolution = {args.resolution!r}: must be one of "
                         f"{', '.join(RESOLUTION_PRESETS)}")
    if not (math.isfinite(args.timeout) and args.timeout > 0.0):
        raise InputError(f"--timeout = {args.timeout:g}: must be > 0 s")
    check_mach(vehicle.flight.mach, "flight.mach")
    flight_options = {"--points": args.points, "--mach-step": args.mach_step,
                      "--alarm-threshold": args.alarm_threshold,
                      "--telemetry-timeout": args.telemetry_timeout}
    if args.trajectory is None:
        given = [option for option, value in flight_options.items() if value is not None]
        if given:
            raise InputError(f"{given[0]}: needs --trajectory")
    else:
        if args.points is not None and not 2 <= args.points <= limits.MAX_ENVELOPE_POINTS:
            raise InputError(f"--points = {args.points}: must be between 2 and "
                             f"{limits.MAX_ENVELOPE_POINTS}")
        for option, value, bound in (("--mach-step", args.mach_step, limits.MACH_GRID_STEP),
                                     ("--alarm-threshold", args.alarm_threshold,
                                      limits.MARGIN_THRESHOLD),
                                     ("--telemetry-timeout", args.telemetry_timeout,
                                      limits.STALE_TIMEOUT_S)):
            if value is not None:
                _in_range(option, value, bound)
    if coupling_of(args, vehicle) == "panel":
        from launchdiv_ros.core.aero.methods import check_panel_coupling

        check_panel_coupling(vehicle.flight.mach, "--aero-coupling" if args.aero_coupling
                             else "analysis.aero_coupling")
    # the modes and the meshes the nodes will build (validate's checks): a graph never starts
    # to fail in a node
    from launchdiv_ros.core.preflight import check_meshes, check_modes

    check_modes(vehicle)
    check_meshes(vehicle)
    analysis = vehicle.analysis
    sweep = {
        "lambda_values": (list(analysis.lambda_values) if args.lambda_values is None
                          else args.lambda_values),
        "alpha_deg": vehicle.flight.alpha_deg if args.alpha_deg is None else args.alpha_deg,
        "time_step": analysis.time_step, "end_time": analysis.end_time,
        "compare_time": analysis.compare_time, "method": "averaged",
        "reference_lambda": vehicle.flight.reference_lambda,
        "real_time_factor": args.real_time_factor,
    }
    try:
        limits.check_sweep(sweep, vehicle.structure.station_count)
    except ConfigError as err:
        option = _OPTION_OF_PARAMETER.get(err.field.split("[")[0])
        explicit = option is not None and getattr(args, err.field.split("[")[0], None) is not None
        raise InputError(f"{option}: {err}" if explicit else str(err)) from None


def coupling_of(args: argparse.Namespace, vehicle: Vehicle) -> str:
    """The run's aero coupling: --aero-coupling, else the vehicle file's."""
    return args.aero_coupling or vehicle.analysis.aero_coupling


def _check_out(out_dir: Path) -> None:
    """An existing --out must be an empty folder: the recorder never mixes two runs."""
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise InputError(f"--out = '{out_dir}': exists and is not empty; the recorder needs a "
                         f"new or empty directory")


def default_out_dir(vehicle_name: str, root: str = "runs") -> Path:
    """runs/<UTC timestamp>_<vehicle name>/ under the current directory."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    return Path(root) / f"{stamp}_{vehicle_name}"


def bag_file(out_dir: Path) -> Path:
    """The MCAP file the recorder writes: <out>/<dir name>_0.mcap."""
    return out_dir / f"{out_dir.name}_0.mcap"


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.cli.common import vehicle_at_mach

    config = str(Path(args.config).resolve()) if args.config else ""
    vehicle = vehicle_at_mach(load_vehicle(config or _sample_path()), args.mach)
    namespace = topics.check_namespace(args.namespace)
    args.lambda_values = lambda_values_of(args.lambda_values)
    flight_rows = 0
    if args.trajectory is not None:
        from launchdiv_ros.core.envelope import fraction_source
        from launchdiv_ros.core.flight.trajectory import read_trajectory

        args.trajectory = str(Path(args.trajectory).resolve())
        planned = read_trajectory(args.trajectory)
        fraction_source(vehicle, planned)  # a burning vehicle needs a propellant schedule
        flight_rows = planned.row_count
    domain_id = domain_id_of(args)
    rosenv.prepare()
    from launchdiv_ros.runtime.supervisor import Domain, run_graph

    sweep_tag = uuid.uuid4().hex  # in every sweep id of this run: sweep<NN>_<HHMMSS>_<tag>
    graph_key = auth.new_key()  # this run's nodes sign and verify with it (interfaces.auth)
    # The supervisor joins the domain first: discovering what already runs there takes the
    # longest, so the checks below, the figure pool's and the graph's start-up all overlap it.
    domain = Domain(domain_id, sweep_tag, graph_key, namespace)
    pool = None
    live = None
    try:
        check_arguments(args, vehicle)
        if args.montecarlo is None and (args.montecarlo_workers is not None
                                        or args.montecarlo_seed != 0):
            raise InputError("--montecarlo-seed and --montecarlo-workers: apply to a study; "
                             "give --montecarlo N")
        if args.montecarlo is not None and args.mach is not None:
            raise InputError(f"--mach = {args.mach:g}: a study (--montecarlo) draws its samples "
                             "from the vehicle file, at its own flight.mach; give no --mach "
                             "with --montecarlo")
        if args.montecarlo is not None and vehicle.uncertainty is None:
            raise InputError(f"--montecarlo = {args.montecarlo}: the vehicle file "
                             f"{Path(config or _sample_path()).name} has no uncertainty "
                             "section; a study draws the inputs it lists "
                             "(docs/vehicle-config.md)")
        if args.out is not None:
            out_dir = Path(args.out)
            _check_out(out_dir)
        else:
            out_dir = default_out_dir(vehicle.name)
            if out_dir.exists():
                raise InputError(f"--out {out_dir}: already exists; the recorder needs a new "
                                 f"directory")
        parameters = graph.graph_parameters(
            config, str(out_dir.resolve()),
            lambda_values=args.lambda_values, alpha_deg=args.alpha_deg,
            real_time_factor=args.real_time_factor, resolution=args.resolution,
            stale_timeout=args.stale_timeout, sweep_tag=sweep_tag,
            live_bridge=args.foxglove is not None, mach=args.mach, sim_time=args.sim_time,
            trajectory=args.trajectory, envelope_points=args.points, mach_step=args.mach_step,
            alarm_threshold=args.alarm_threshold, telemetry_timeout=args.telemetry_timeout,
            aero_coupling=args.aero_coupling)
        # The server binds before anything is written: a port in use is bad input like any.
        if args.foxglove is not None:
            from launchdiv_ros.runtime.foxglove.live import LiveBridgeThread

            live = LiveBridgeThread(host=args.host, port=args.foxglove, domain_id=domain_id,
                                    namespace=namespace)
            print(f"launchdiv: run: foxglove on ws://{args.host}:{live.start()}",
                  file=sys.stderr)
        # The report's figure workers import matplotlib while the graph runs, not after it.
        if not args.no_report:
            from launchdiv_ros.report import figure_pool

            pool = figure_pool()
    except BaseException:
        if live is not None:
            live.stop()
        domain.close()
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        raise
    # What this run creates, so that a refusal (another graph found) can take it back.
    created = [d for d in (out_dir.parent, out_dir) if not d.exists()]
    out_dir.parent.mkdir(exist_ok=True)  # only the default runs/ folder can be missing here
    log_dir = out_dir / LOGS_DIR
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    if args.single_process:
        nodes: Any = graph.InProcessGraph(parameters, domain.context, env, log_dir=log_dir,
                                          graph_key=graph_key, namespace=namespace)
    else:
        nodes = graph.ProcessGraph(parameters, env, log_dir=log_dir, graph_key=graph_key,
                                   namespace=namespace)
    from launchdiv_ros.cli.progress import Progress, progress_enabled

    bar = Progress("λ sweep", enabled=progress_enabled(json_output=args.json), unit="run")
    # The study runs beside the graph; the nodes' environment was taken above, before the
    # study's cluster starts (its nanny writes one-BLAS-thread settings into this process's).
    import threading

    studies = None
    study = None
    cancel = threading.Event()
    if args.montecarlo is not None:
        from concurrent.futures import ThreadPoolExecutor

        studies = ThreadPoolExecutor(1, thread_name_prefix="launchdiv-montecarlo")
        study = studies.submit(montecarlo_summary_text, vehicle,
                               Path(config or _sample_path()), args.montecarlo,
                               args.montecarlo_seed, args.montecarlo_workers,
                               args.resolution or "default", cancel)
    try:
        outcome = run_graph(domain, nodes, parameters, timeout_s=args.timeout, progress=bar,
                            on_stop=[bar.close, *([live.stop] if live is not None else [])],
                            flight_rows=flight_rows,
                            aero_coupling=coupling_of(args, vehicle), study=study)
    finally:
        domain.close()
        if studies is not None:
            # A run that ends without its study (refused, failed, interrupted) stops it at its
            # next finished batch rather than waiting for every sample.
            cancel.set()
            studies.shutdown(wait=True, cancel_futures=True)
    if outcome.outcome == "interrupted" and pool is not None:
        pool.shutdown(cancel_futures=True)
        pool = None
    if outcome.outcome == "refused":
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        _take_back(out_dir, created)
        where = f"namespace {namespace}" if namespace else "the root namespace"
        raise InputError(f"another launchdiv graph is running in ROS domain {domain_id}, "
                         f"{where} ({', '.join(outcome.foreign)}); set ROS_DOMAIN_ID or "
                         "--domain-id, or --namespace")
    code = {"complete": EXIT_OK, "failed": EXIT_FAILED,
            "interrupted": EXIT_INTERRUPTED}[outcome.outcome]
    final, failure = outcome.final, outcome.failure
    judged = _judgement(vehicle, final, outcome.inputs, coupling_of(args, vehicle))
    boundary = judged["stability_boundary"]
    bag = bag_file(out_dir)
    if code == EXIT_OK:
        problems = bag_problems(out_dir, parameters, final, coupling_of(args, vehicle),
                                study=args.montecarlo is not None)
        if problems:
            code = EXIT_FAILED
            failure = "the recorded run is incomplete: " + "; ".join(problems)
    timeline = dict(outcome.timeline)
    timeline["bag_checked"] = time.time()
    report_dir = None
    try:
        if pool is not None and bag.exists() and code != EXIT_INTERRUPTED:
            from launchdiv_ros.report import write_bag_report

            try:
                report_dir = write_bag_report(out_dir, out_dir / "report", pool=pool).markdown
            except Exception as err:  # the verdict stands without its report: say why
                print(f"launchdiv: run: report not written: {type(err).__name__}: {err}",
                      file=sys.stderr)
    finally:
        if pool is not None:
            pool.shutdown()
    timeline["report_done"] = time.time()
    document = _document(vehicle, final, out_dir, bag, outcome.wall_s, outcome.exits, failure,
                         code)
    document["sweep_id"] = None if final is None else final.sweep_id
    document.update(judged)
    document["aero_coupling"] = coupling_of(args, vehicle)
    from launchdiv_ros.core.aero.methods import method_for_mach

    document.update({
        "mach": float(vehicle.flight.mach),
        "aero_method": method_for_mach(vehicle.flight.mach).name,
        "compare_time_rule": vehicle.analysis.compare_time_rule,
        "aero_damping": vehicle.damping_speed is not None,
        "flight_speed_m_s": vehicle.damping_speed,
    })
    montecarlo = None
    if study is not None and study.done() and study.exception() is None:
        montecarlo = json.loads(study.result())
    document["montecarlo"] = montecarlo
    document["namespace"] = namespace or "/"
    document["sim_time"] = bool(args.sim_time)
    document["logs_dir"] = str(log_dir) if log_dir.is_dir() else None
    document["report"] = None if report_dir is None else str(report_dir)
    # When each stage was reached (epoch s), for bench/bench_run.py's breakdown.
    document["timeline"] = {"process_start": _finite(rosenv.process_start_time()),
                            "command_start": COMMAND_START, **timeline}
    if args.json:
        print(json.dumps(document, indent=2))
    else:
        _print_report(vehicle, final, out_dir, bag, outcome.wall_s, failure)
        if boundary is not None and boundary["lambda_N"] is not None:
            print(f"exact stability boundary: λ = {boundary['lambda_N']:.1f} N "
                  f"({boundary['kind']})")
        verdict = judged["verdict"]
        if verdict is not None and verdict["lambda_N"] is not None:
            margin = verdict["margin_percent"]
            print(f"verdict: λ = {verdict['lambda_N']:.1f} N"
                  + ("" if margin is None else f", margin {margin:+.1f} %")
                  + f" ({verdict['source'].replace('_', ' ')})")
        if montecarlo is not None:
            print(_montecarlo_line(montecarlo, namespace))
        if log_dir.is_dir():
            print(f"logs: {log_dir}/")
        if report_dir is not None:
            print(f"report: {report_dir}")
    warning = (judged["criterion_vs_boundary"] or {}).get("warning")
    if warning:
        print(f"launchdiv: warning: {warning}", file=sys.stderr)
    if failure and args.json:
        print(f"launchdiv: run: {failure.splitlines()[0]}", file=sys.stderr)
    return code


class StudyCancelledError(Exception):
    """The run ended before its Monte Carlo study did."""


def montecarlo_summary_text(vehicle: Vehicle, path: Path, samples: int, seed: int,
                            workers: int | None, resolution: str,
                            cancel: threading.Event | None = None) -> str:
    """The JSON text of the Monte Carlo study ``launchdiv montecarlo PATH --samples N --seed S
    --json`` prints (the same settings, the same document), run on the embedded cluster of
    ``workers`` processes (0: in this process). ``cancel`` set: StudyCancelledError at the next
    finished batch (the cluster is closed on the way out)."""
    import hashlib

    from launchdiv_ros.cli.common import json_text
    from launchdiv_ros.study.engine import run_montecarlo

    def progress(done: int, total: int) -> None:
        if cancel is not None and cancel.is_set():
            raise StudyCancelledError(f"stopped after {done} of {total} samples")

    settings = {"source": path.name, "source_sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    study = run_montecarlo(vehicle, samples, seed=seed, workers=workers, resolution=resolution,
                           settings=settings, progress=progress)
    return json_text(study.summary.document())


def _montecarlo_line(document: dict[str, Any], namespace: str) -> str:
    margin = document["margin"]
    below = document["probability_margin_below_zero"]
    parts = [f"Monte Carlo ({document['samples']} samples, seed {document['seed']}): margin"]
    if margin.get("count"):
        parts.append(f" p05 {margin['p05']:+.1f} %, p50 {margin['p50']:+.1f} %")
    else:
        parts.append(" none found")
    if below.get("estimate") is not None:
        parts.append(f", P(margin < 0) = {below['estimate']:.3g} [{below['ci_low']:.3g}, "
                     f"{below['ci_high']:.3g}]")
    parts.append(f"; on {topics.in_namespace(topics.MONTECARLO_SUMMARY, namespace)}")
    return "".join(parts)


def bag_problems(out_dir: Path, parameters: dict[str, dict[str, Any]],
                 final: messages.SweepVerdict | None, aero_coupling: str = "strip", *,
                 study: bool = False) -> list[str]:
    """What the bag of a finished run lacks, in words ([] when it holds the whole run): a topic
    of the contract that a node of this graph publishes with its ``aero_coupling`` (with
    ``study``, the Monte Carlo summary the supervisor published), a run's sample (the offline
    analysis finds gaps and disagreements), a sample the monitor lost."""
    from launchdiv_ros.bag import BagReader
    from launchdiv_ros.report.analyze import analyze_bag

    problems: list[str] = []
    try:
        reader = BagReader(out_dir)
        expected = [*topics.expected_topics(parameters, aero_coupling),
                    *([topics.MONTECARLO_SUMMARY] if study else [])]
        empty = [name for name in expected
                 if name not in reader.topics or reader.topics[name].message_count == 0]
        if empty:
            problems.append(f"no message on {', '.join(empty)}")
        analysis = analyze_bag(out_dir)
    except InputError as err:
        return [*problems, str(err)]
    for run in analysis.runs:
        if not run.agree:
            problems.append(f"{run.run_id}: {run.reason}")
    for sweep in analysis.sweeps:
        if not sweep.agree:
            problems.append(f"{sweep.sweep_id}: {sweep.reason}")
    lost = 0 if final is None else sum(r.lost_samples for r in final.runs)
    if lost:
        problems.append(f"the monitor lost {lost} sample(s)")
    return problems


def _take_back(out_dir: Path, created: list[Path]) -> None:
    """Remove what a refused run wrote: ``out_dir``'s contents (it was new or empty), and the
    folders of ``created`` (those that did not exist before the run), deepest first."""
    import shutil

    if out_dir.is_dir():
        for entry in out_dir.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    for folder in sorted(created, key=lambda d: len(d.parts), reverse=True):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()


def _judgement(vehicle: Vehicle, final: messages.SweepVerdict | None,
               inputs: dict[str, Any], aero_coupling: str = "strip") -> dict[str, Any]:
    """``stability_boundary``, ``verdict`` and ``criterion_vs_boundary`` of ``launchdiv
    divergence --json`` (same keys and rules, core.pipeline), from the loads and modal basis the
    graph published (the ones its runs used; with the panel coupling its matrices too) and the
    vehicle's aerodynamic damping, the boundary searched up to BOUNDARY_SEARCH_FACTOR × max(λ
    swept, λ_ref) as pipeline.run_divergence does; each None when the graph published neither
    or no run was judged."""
    from launchdiv_ros.core.pipeline import BOUNDARY_SEARCH_FACTOR, agreement, headline
    from launchdiv_ros.core.stability import stability_boundary

    none: dict[str, Any] = {"stability_boundary": None, "verdict": None,
                            "criterion_vs_boundary": None}
    needed = [topics.LOADS, topics.FREQUENCIES, topics.MODES]
    if aero_coupling == "panel":
        needed.append(topics.MODAL_STIFFNESS)
    if final is None or not final.runs or any(topic not in inputs for topic in needed):
        return none
    ref = vehicle.reference
    try:
        loads = messages.loads_from_message(inputs[topics.LOADS], ref.diameter, ref.area,
                                            vehicle.flight.mach)
        basis = messages.basis_from_messages(inputs[topics.FREQUENCIES], inputs[topics.MODES])
        matrices = None if aero_coupling != "panel" else messages.modal_matrices_from_message(
            inputs[topics.MODAL_STIFFNESS], basis.stations_x)
        top = max([r.lambda_N for r in final.runs] + [float(vehicle.flight.reference_lambda)])
        found = stability_boundary(basis, loads, BOUNDARY_SEARCH_FACTOR * top,
                                   flight_speed=vehicle.damping_speed, matrices=matrices)
    except InputError:
        return none
    reference = float(vehicle.flight.reference_lambda)
    swept = [r.lambda_N for r in final.runs]
    criterion = _finite(final.lambda_div_N) if final.bracketed else None
    verdict = headline(criterion, found, reference)
    agreed = agreement(criterion, swept, found, final.runs[0].compare_time_s)
    return {
        "stability_boundary": {"lambda_N": _finite(found.lambda_N), "kind": found.kind},
        "verdict": {"source": verdict.source, "lambda_N": _finite(verdict.lambda_N),
                    "kind": verdict.kind, "margin_percent": _finite(verdict.margin_percent)},
        "criterion_vs_boundary": {"relative_difference": _finite(agreed.relative_difference),
                                  "tolerance": agreed.tolerance, "agree": agreed.agree,
                                  "warning": agreed.warning},
    }


def _sample_path() -> str:
    from importlib.resources import files

    return str(files("launchdiv_ros") / "data" / "sample_vehicle.yaml")


def _finite(value: float) -> float | None:
    return value if isinstance(value, float) and math.isfinite(value) else None


def _document(vehicle: Vehicle, final: messages.SweepVerdict | None, out_dir: Path, bag: Path,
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
    ]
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


def _print_report(vehicle: Vehicle, final: messages.SweepVerdict | None, out_dir: Path, bag: Path,
                  wall: float, failure: str) -> None:
    out = sys.stdout
    if final is not None and final.runs:
        compare = final.runs[0].compare_time_s
        print(f"Table 1 — {vehicle.name}, α0 = {final.alpha_deg:g}°, Δφ at t = {compare:g} s",
              file=out)
        header = ("λ (N)", "φ_nose (rad)", "φ_tail (rad)", "φ_average (rad)", "φ_initial (rad)",
                  "Δφ (rad)", "verdict")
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
