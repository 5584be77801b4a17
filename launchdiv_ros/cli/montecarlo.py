"""``launchdiv montecarlo CONFIG --samples N [--seed S] [--trajectory FLIGHT.csv [--points P]
[--refine R]] [--scheduler ADDRESS] [--workers K] [--threshold M] [--out DIR] [--json]
[--plot F.png]`` and ``launchdiv montecarlo --replay-sample K --out DIR``.

Draws N vehicles from the vehicle file's ``uncertainty`` section, runs each (the exact stability
boundary, the verdict's, and the slope criterion over the file's λ sweep, at the flight point;
with ``--trajectory``, the whole flight envelope, the margin the smallest over its computed
points) on Dask (an embedded local cluster, or ``--scheduler``'s), and reports the distribution
of λ and of the margin, P(margin < 0) and P(margin < threshold) with Clopper–Pearson intervals,
and the inputs ranked by their rank correlation with the margin. ``--out`` records every sample
(``samples.parquet``), the summary, the vehicle file and the trajectory; ``--replay-sample``
recomputes one sample from such a folder and checks it bit for bit.

Exit codes: 0; 2 for bad input (one line, nothing written); 1 when any sample failed (every
file is still written, the failed samples listed with their inputs: statistics over the rest
are conditional on success, which a review must not take for the whole answer).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import math
import os
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from launchdiv_ros.cli.common import add_config_argument, json_text, output_dir, output_png
from launchdiv_ros.core import limits
from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.response import DEFAULT_METHOD, METHODS

if TYPE_CHECKING:
    from launchdiv_ros.core.flight.trajectory import Trajectory
    from launchdiv_ros.core.montecarlo import StudySummary
    from launchdiv_ros.core.vehicle import Vehicle
    from launchdiv_ros.study.engine import RunInfo

#: Inputs the text report lists (the JSON has every one).
LISTED_INPUTS = 10


def _integer(low: int, high: int, what: str) -> object:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{printable(repr(text))}: must be an integer "
                                             f"({what})") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value}: must be in [{low}, {high}] ({what})")
        return value

    return parse


def _percent(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{printable(repr(text))}: must be a number (percent)"
                                         ) from None
    if not math.isfinite(value) or value < -100.0:
        raise argparse.ArgumentTypeError(f"{printable(text)}: must be a finite margin ≥ -100 %")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "montecarlo", help="Monte Carlo study of the margin over the file's uncertainty",
        description="Draw N vehicles from the vehicle file's uncertainty section, run each "
                    "(exact stability boundary and slope criterion at the flight point) on Dask "
                    "distributed, and report the distribution of λ and of the margin, "
                    "P(margin < 0) and P(margin < threshold) with Clopper–Pearson 95 % "
                    "intervals, and the inputs the margin is most sensitive to (Spearman).")
    add_config_argument(p, optional=True)
    p.add_argument("--samples", type=_integer(1, limits.MAX_MONTE_CARLO_SAMPLES, "samples"),
                   default=None, metavar="N", help="vehicles to draw")
    p.add_argument("--seed", type=_integer(0, limits.MAX_SEED, "seed"), default=0,
                   metavar="S", help="seed of numpy's SeedSequence (default: %(default)s); the "
                                     "results depend on it alone, never on the workers")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the existing Dask cluster at ADDRESS (tcp://host:8786); default: "
                        "an embedded local cluster of this machine's cores")
    p.add_argument("--workers", type=_integer(0, 256, "workers"), default=None, metavar="K",
                   help="worker processes of the local cluster (default: the cores this process "
                        "may use); 0 runs every sample in this process, without Dask")
    p.add_argument("--trajectory", default=None, metavar="FLIGHT.csv",
                   help="run each sample's whole flight envelope along this trajectory (launchdiv "
                        "trajectory's CSV); the margin is the smallest over its computed points")
    p.add_argument("--points", type=_integer(2, limits.MAX_ENVELOPE_POINTS, "flight times"),
                   default=None, metavar="P",
                   help="about P flight times a sample (the characteristic times always among "
                        f"them; default {limits.MONTE_CARLO_ENVELOPE_POINTS}); with --trajectory")
    p.add_argument("--refine", type=_integer(0, limits.MAX_MONTE_CARLO_ENVELOPE_REFINE,
                                             "refinement evaluations"), default=None,
                   metavar="R",
                   help="golden-section evaluations of each sample's smallest margin (default "
                        f"{limits.MONTE_CARLO_ENVELOPE_REFINE}); with --trajectory")
    p.add_argument("--threshold", type=_percent, default=None, metavar="M",
                   help="also report P(margin < M), M in percent")
    p.add_argument("--out", type=output_dir, default=None, metavar="DIR",
                   help="write samples.parquet, summary.json and vehicle.yaml into DIR")
    p.add_argument("--replay-sample", type=_integer(0, limits.MAX_MONTE_CARLO_SAMPLES - 1,
                                                    "sample index"),
                   default=None, metavar="K",
                   help="recompute sample K of the study in --out DIR and compare it bit for bit")
    p.add_argument("--resolution", default="default", choices=RESOLUTION_PRESETS,
                   help="panel mesh resolution for the loads (default: %(default)s)")
    p.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                   help="the gust response's stepping for the criterion (default: %(default)s)")
    p.add_argument("--aero-damping", action="store_true", default=None,
                   help="the plunge term −ẏ/U∞ in the local incidence (default: the file's "
                        "analysis.aero_damping)")
    p.add_argument("--batch-size", type=_integer(1, 100_000, "samples a task"), default=None,
                   metavar="B", help="samples a Dask task (default: about samples/(8 × workers), "
                                     "1 when each sample solves its panels); the results do not "
                                     "depend on it")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON document")
    p.add_argument("--plot", metavar="FILE.png", default=None, type=output_png,
                   help="write the margin's histogram and the sensitivity bars")
    p.set_defaults(handler=run)


def _read(path: str) -> tuple[Vehicle, bytes]:
    """The vehicle and the very bytes it was built from (recorded as vehicle.yaml)."""
    from launchdiv_ros.cli.common import load_config
    from launchdiv_ros.core.io.yaml_vehicle import (
        parse_yaml_text,
        read_vehicle_bytes,
        vehicle_from_mapping,
    )

    data = read_vehicle_bytes(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        load_config(path)  # raises the reader's own one-line error
        raise
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vehicle = vehicle_from_mapping(parse_yaml_text(text, path), source=str(Path(path)))
    for warning in caught:
        print(f"launchdiv: warning: {warning.message}", file=sys.stderr)
    return vehicle, data


def run(args: argparse.Namespace) -> int:
    if args.replay_sample is not None:
        return _replay(args)
    if args.config is None:
        raise InputError("montecarlo: give CONFIG, a vehicle file with an uncertainty section")
    if args.samples is None:
        raise InputError("montecarlo: --samples N is required")
    from launchdiv_ros.cli.progress import Progress, progress_enabled
    from launchdiv_ros.study.engine import check_address, run_montecarlo

    if args.scheduler is not None:
        check_address(args.scheduler)
    if args.scheduler is not None and args.workers is not None and args.workers != 0:
        raise InputError("--workers sizes the local cluster; an existing cluster (--scheduler) "
                         "has its own workers")
    if args.trajectory is None and (args.points is not None or args.refine is not None):
        raise InputError(f"{'--points' if args.points is not None else '--refine'}: applies "
                         "to a study along a flight; give --trajectory FLIGHT.csv")
    vehicle, data = _read(args.config)
    if vehicle.uncertainty is None:
        raise InputError(f"{printable(args.config, 200)}: has no uncertainty section; a Monte "
                         "Carlo study draws the inputs it lists (docs/vehicle-config.md)")
    trajectory, flight_bytes = (None, None) if args.trajectory is None \
        else _read_trajectory(args.trajectory)
    flight_digest = None if flight_bytes is None else hashlib.sha256(flight_bytes).hexdigest()
    shown = progress_enabled(json_output=args.json)
    with Progress("panel solve" if trajectory is None else "panel solves (Mach grid)",
                  enabled=shown, unit="row" if trajectory is None else "Mach") as solve, \
            Progress("Monte Carlo", enabled=shown, unit="sample") as bar:
        study = run_montecarlo(
            vehicle, args.samples, seed=args.seed, scheduler=args.scheduler,
            workers=args.workers, resolution=args.resolution, method=args.method,
            aero_damping=args.aero_damping, threshold_percent=args.threshold,
            batch_size=args.batch_size, progress=bar.callback, solve_progress=solve.callback,
            settings={"source": Path(args.config).name,
                      "source_sha256": hashlib.sha256(data).hexdigest()},
            trajectory=trajectory, points=args.points, refine=args.refine,
            trajectory_sha256=flight_digest)
    plan, summary = study.plan, study.summary
    # Everything is built, and checked for non-finite numbers, before any file is written.
    text = json_text(summary.document())
    figure = None
    if args.plot:
        from launchdiv_ros.plots.montecarlo import plot_study

        buffer = io.BytesIO()
        plot_study(summary, [r.margin_percent for r in study.run.results if r.ok], buffer)
        figure = buffer.getvalue()
    written = []
    if args.out is not None:
        from launchdiv_ros.study.records import sample_table, write_study

        written = write_study(args.out, table=sample_table(plan, study.run.results),
                              summary_text=text + "\n", vehicle_bytes=data,
                              trajectory_bytes=flight_bytes)
    if figure is not None:
        _write_file(args.plot, figure)
    _report_timing(study.run.info)
    if args.json:
        sys.stdout.write(text + "\n")
    else:
        _print_summary(summary)
        for path in [*written, *([args.plot] if args.plot else [])]:
            print(f"file: {path}")
    if summary.failed_count:
        first = summary.failed[0]
        print(f"launchdiv: {summary.failed_count} of {summary.samples} samples failed (first: "
              f"sample {first.index}, {first.error}); the statistics cover the "
              f"{summary.completed} others; every failed sample is listed with its inputs",
              file=sys.stderr)
        return 1
    return 0


def _read_trajectory(path: str) -> tuple[Trajectory, bytes]:
    """The trajectory and the very bytes it was parsed from (recorded as trajectory.csv)."""
    from launchdiv_ros.core.flight.trajectory import read_trajectory_bytes

    return read_trajectory_bytes(path)


def _write_file(path: Path, data: bytes) -> None:
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        temporary.write_bytes(data)
        os.replace(temporary, path)
    except OSError as err:
        temporary.unlink(missing_ok=True)
        raise InputError(f"--plot {printable(str(path), 200)}: cannot write "
                         f"({err.strerror or type(err).__name__})") from None


def _report_timing(info: RunInfo) -> None:
    """Timings go to stderr: nothing in the results depends on them."""
    for note in info.mismatches:
        print(f"launchdiv: warning: {note}: results reproduce to round-off, not bit for bit",
              file=sys.stderr)
    print(f"launchdiv: montecarlo: {info.samples} samples in {info.compute_s:.3g} s on "
          f"{info.workers} worker{'s' if info.workers != 1 else ''} ({info.engine}; "
          f"{info.batches} tasks of {info.batch_size}; {info.samples_per_second:.3g} samples/s; "
          f"setup {info.setup_s:.2g} s)", file=sys.stderr)


def _stats(label: str, doc: dict[str, object], unit: str) -> str:
    if not doc.get("count"):
        return f"{label}: none found"
    parts = [f"{key} {doc[key]:.6g}" for key in ("mean", "std", "p01", "p05", "p50", "p95")
             if doc.get(key) is not None]
    return f"{label} [{unit}] ({doc['count']} samples): " + ", ".join(parts)


def _print_summary(summary: StudySummary) -> None:
    doc = summary.document()
    print(f"{summary.vehicle}: Monte Carlo, {summary.samples} samples (seed {summary.seed}), "
          f"{len(summary.inputs)} inputs; {summary.completed} completed, {summary.failed_count} "
          f"failed, {summary.censored} with no boundary up to λ_max")
    print(_stats("exact boundary λ", doc["lambda_boundary_N"], "N"))
    criterion = doc["lambda_div_criterion_N"]
    print(_stats("slope criterion λ_div", criterion, "N")
          + (f"; not bracketed in {criterion['unbracketed']}" if criterion["unbracketed"] else ""))
    where = doc["minimum_at"]
    print(_stats("margin, exact boundary" + ("" if where is None else
                                             ", smallest over the envelope"), doc["margin"], "%"))
    if where is not None:
        print(_stats("  at flight time", where["time_s"], "s"))
        print(_stats("  at Mach", where["mach"], "-"))
    for key, label in (("probability_margin_below_zero", "P(margin < 0)"),
                       ("probability_margin_below_threshold", None)):
        p = doc[key]
        if p is None or p["estimate"] is None:
            continue
        name = label or f"P(margin < {p['threshold_percent']:g} %)"
        print(f"{name} = {p['estimate']:.4g} ({p['events']} of {p['samples']}), 95 % CI "
              f"[{p['ci_low']:.3g}, {p['ci_high']:.3g}] (Clopper–Pearson)")
    noise = summary.sensitivity_noise
    print("most sensitive inputs (Spearman ρ with the margin"
          + (f"; |ρ| < {noise:.2g} is noise)" if noise is not None else ")") + ":")
    for name, value in summary.sensitivity[:LISTED_INPUTS]:
        shown = "  n/a" if value is None else f"{value:+.3f}"
        print(f"  {shown}  {name}")


def _replay(args: argparse.Namespace) -> int:
    from launchdiv_ros.study.records import replay_sample

    if args.out is None:
        raise InputError("--replay-sample K: give --out DIR, the folder of the study")
    if args.config is not None:
        raise InputError("--replay-sample reads the vehicle from DIR/vehicle.yaml: give no "
                         "CONFIG")
    replay = replay_sample(args.out, args.replay_sample)
    result = replay.recomputed
    if args.json:
        document = {"sample": replay.index, "identical": replay.identical,
                    "differences": list(replay.differences),
                    "recomputed": {k: (None if isinstance(v, float) and not math.isfinite(v)
                                       else v) for k, v in result.row().items()}}
        sys.stdout.write(json_text(document) + "\n")
    elif replay.identical:
        print(f"sample {replay.index}: reproduced bit for bit ({len(replay.recorded)} columns); "
              f"λ_boundary = {result.lambda_boundary_N:.10g} N, margin "
              f"{result.margin_percent:.10g} %")
    else:
        print(f"sample {replay.index}: DIFFERS from the table in {len(replay.differences)} "
              f"columns: {', '.join(replay.differences)}")
    return 0 if replay.identical else 1
