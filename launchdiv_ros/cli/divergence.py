"""``launchdiv divergence CONFIG [--alpha-deg A] [--lambda L1,L2,... | --lambda-range
START:STOP:STEP] [--method M] [--aero-damping] [--aero-coupling strip|panel] [--json]
[--plot FILE.png]``.

The paper's Table 1 (λ, φ_nose, φ_tail, φ_average, φ_initial, Δφ, state), λ_div by linear
interpolation, the margin against flight.reference_lambda, the exact stability boundary, and the
verdict: the boundary when it finds one (docs/method.md §4), with a one-line warning when the
criterion's λ_div is more than core.pipeline.AGREEMENT_TOLERANCE away from it.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from launchdiv_ros.cli.common import (
    add_config_argument,
    check_runs,
    json_text,
    load_config,
    vehicle_at_mach,
)
from launchdiv_ros.cli.respond import add_common_options, parse_number
from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable

if TYPE_CHECKING:
    from launchdiv_ros.core.envelope import StateDivergence
    from launchdiv_ros.core.pipeline import DivergenceReport
    from launchdiv_ros.core.vehicle import Vehicle

# Each λ is one gust response: the graph's limit on a sweep (core.limits) holds here too.
MAX_RANGE_POINTS = limits.MAX_LAMBDA_VALUES


def parse_lambda_list(text: str) -> list[float]:
    """``--lambda 8000,8500,9000``: comma-separated λ values, N (> 0); counted before any is
    read."""
    count = text.count(",") + 1
    if count > limits.MAX_LAMBDA_VALUES:
        raise InputError(f"--lambda = <{count} values>: at most {limits.MAX_LAMBDA_VALUES} λ "
                         "values")
    parts = [part.strip() for part in text.split(",")]
    if not parts or any(not part for part in parts):
        raise InputError(f"--lambda = {printable(repr(text))}: must be comma-separated numbers, "
                         "e.g. 8000,8500")
    return [parse_number("--lambda", part, positive=True) for part in parts]


def parse_lambda_range(text: str) -> list[float]:
    """``--lambda-range START:STOP:STEP``: START, START+STEP, ... up to STOP inclusive, N."""
    shown = printable(repr(text))
    parts = text.split(":")
    if len(parts) != 3:
        raise InputError(f"--lambda-range = {shown}: must be START:STOP:STEP, e.g. "
                         "6000:12000:500")
    start, stop, step = (parse_number("--lambda-range", part) for part in parts)
    if start <= 0.0:
        raise InputError(f"--lambda-range = {shown}: START must be > 0 N")
    if step <= 0.0:
        raise InputError(f"--lambda-range = {shown}: STEP must be > 0 N")
    if stop < start:
        raise InputError(f"--lambda-range = {shown}: STOP must be >= START")
    spans = (stop - start) / step  # inf for a tiny STEP: compared before it becomes an integer
    if not spans < MAX_RANGE_POINTS:
        raise InputError(f"--lambda-range = {shown}: {spans + 1:.3g} points, must be <= "
                         f"{MAX_RANGE_POINTS}")
    count = math.floor(spans * (1.0 + 1e-12) + 1e-9) + 1
    if count > MAX_RANGE_POINTS:
        raise InputError(
            f"--lambda-range = {shown}: {count} points, must be <= {MAX_RANGE_POINTS}"
        )
    return [start + i * step for i in range(count)]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "divergence", help="λ sweep, the paper's Table 1, λ_div, margin and stability boundary",
        description="Sweep the divergence parameter λ = q∞·A_ref at one gust angle, read the "
                    "nose/tail slope criterion Δφ at analysis.compare_time, interpolate λ_div "
                    "between the last stable and the first unstable λ, and compute the exact "
                    "stability boundary of the coupled linear system beside it; the verdict "
                    "and its margin use the boundary.")
    add_config_argument(p)
    values = p.add_mutually_exclusive_group()
    values.add_argument("--lambda", dest="lambda_list", metavar="L1,L2,...", default=None,
                        help="λ values, N, comma-separated (default: analysis.lambda_sweep)")
    values.add_argument("--lambda-range", dest="lambda_range", metavar="START:STOP:STEP",
                        default=None, help="λ from START to STOP (inclusive) by STEP, N")
    add_common_options(p)
    p.add_argument("--trajectory", metavar="FLIGHT.csv", default=None,
                   help="with --time: analyse the vehicle at that flight time of this "
                        "trajectory (its Mach number, λ_ref = q·A_ref, its propellant state)")
    p.add_argument("--time", metavar="T", default=None,
                   help="flight time, s (needs --trajectory); without --lambda the sweep "
                        "brackets the criterion's λ_div there")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.pipeline import divergence_document, run_divergence

    lambdas = None
    if args.lambda_list is not None:
        lambdas = parse_lambda_list(args.lambda_list)
    elif args.lambda_range is not None:
        lambdas = parse_lambda_range(args.lambda_range)
    alpha = args.alpha_deg  # checked by its argparse type (the vehicle file's α rule)
    if (args.trajectory is None) != (args.time is None):
        raise InputError("--trajectory and --time: give both (the flight time of that "
                         "trajectory) or neither")
    if args.time is not None and args.mach is not None:
        raise InputError("--mach and --time: the trajectory gives the Mach number at that time; "
                         "give one of them")
    vehicle = vehicle_at_mach(load_config(args.config), args.mach)
    if args.time is not None:
        return _run_at_time(args, vehicle, lambdas)
    # The rules the graph applies to a sweep, on this one, before any response is computed.
    given = {"lambda_values": "--lambda" if args.lambda_list is not None else "--lambda-range",
             "alpha_deg": "--alpha-deg"}
    check_runs(vehicle, lambda_values=lambdas, alpha_deg=alpha, method=args.method,
               options={k: v for k, v in given.items()
                        if (lambdas if k == "lambda_values" else alpha) is not None})
    from launchdiv_ros.cli.progress import Progress, progress_enabled
    from launchdiv_ros.core.pipeline import prepare

    shown = progress_enabled(json_output=args.json)
    with Progress("panel solve", enabled=shown, unit="row") as bar:
        prepared = prepare(vehicle, args.resolution, progress=bar.callback,
                           aero_coupling=args.aero_coupling)
    with Progress("gust responses", enabled=shown, unit="run") as bar:
        report = run_divergence(vehicle, lambdas, alpha, args.resolution, method=args.method,
                                prepared=prepared, progress=bar.callback,
                                aero_damping=args.aero_damping,
                                aero_coupling=args.aero_coupling)
    # The JSON is built (and a non-finite result refused) before the plot is written.
    text = json_text(divergence_document(report)) if args.json else None
    if _emit(args, report, text):
        return 0
    print_report(vehicle.name, report, args.method)
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def print_report(name: str, report: DivergenceReport, method: str) -> None:
    """The paper's Table 1, λ_div, the boundary, the verdict and the α study, as text."""
    sweep = report.sweep
    damping = ("" if report.flight_speed is None
               else f", aerodynamic damping (U∞ = {report.flight_speed:.4g} m/s)")
    print(f"{name}: divergence, α0 = {report.alpha_deg:g}°, t_compare = {report.compare_time:.4g} s"
          f" ({report.compare_time_rule or 'given by the caller'}), method {method}{damping}, "
          f"{report.aero_coupling} coupling")
    print("     λ [N]   φ_nose [rad]  φ_tail [rad]  φ_average [rad]  φ_initial [rad]"
          "   Δφ [rad]   state")
    for run in sweep.runs:
        c = run.criterion
        print(f"  {run.lambda_N:8.1f}   {c.phi_nose:11.5f}   {c.phi_tail:11.5f}   "
              f"{c.phi_average:14.5f}   {c.phi_initial:14.5f}   {c.delta_phi:+9.5f}   {c.state}")
    if sweep.bracketed:
        print(f"λ_div = {sweep.lambda_div:.1f} N (slope criterion, linear interpolation, Δφ = 0)")
        print(f"margin = {sweep.margin_percent:+.1f} % against λ_ref = "
              f"{report.reference_lambda:g} N (slope criterion)")
    else:
        low, high = sweep.suggested_range if sweep.suggested_range else (math.nan, math.nan)
        print("λ_div: not bracketed (no stable → unstable change in this sweep); "
              f"try --lambda-range {low:.0f}:{high:.0f}:{max((high - low) / 12, 1):.0f}")
    boundary = report.boundary
    if boundary.lambda_N is None:
        print(f"exact stability boundary: none ({boundary.reason})")
    elif boundary.lambda_N == 0.0:
        print(f"exact stability boundary: {boundary.reason}")
    else:
        print(f"exact stability boundary: λ = {boundary.lambda_N:.1f} N ({boundary.kind}); "
              f"λ_ref/λ = {report.reference_lambda / boundary.lambda_N:.3f}")
    agreement = report.agreement
    if agreement is not None and agreement.relative_difference is not None:
        state = "within" if agreement.agree else "OUTSIDE"
        print(f"criterion vs boundary: {100 * agreement.relative_difference:+.1f} % ({state} "
              f"±{100 * agreement.tolerance:g} %)")
    verdict = report.verdict
    if verdict is not None:
        if verdict.lambda_N is None:
            print(f"verdict: no divergence λ found ({verdict.reason})")
        else:
            print(f"verdict: λ = {verdict.lambda_N:.1f} N, margin {verdict.margin_percent:+.1f} % "
                  f"against λ_ref = {report.reference_lambda:g} N ({verdict.reason})")
    study = report.alpha_study
    if study is not None:
        alphas = ", ".join(f"{math.degrees(a):g}°" for a in study.alphas_rad)
        verdict_text = "same verdicts" if study.verdicts_agree else "DIFFERENT verdicts"
        spread = ("" if study.lambda_div_spread is None
                  else f", λ_div spread {study.lambda_div_spread:.2g} N")
        print(f"α study ({alphas}): {verdict_text}, Δφ/α0 spread "
              f"{study.normalised_spread:.2g}{spread}")


def _run_at_time(args: argparse.Namespace, vehicle: Vehicle, lambdas: list[float] | None) -> int:
    """``--trajectory F --time T``: the vehicle at that flight time (core.envelope)."""
    from launchdiv_ros.cli.progress import Progress, progress_enabled
    from launchdiv_ros.core.envelope import divergence_at_time
    from launchdiv_ros.core.flight.trajectory import read_trajectory
    from launchdiv_ros.core.pipeline import divergence_document

    time = parse_number("--time", args.time)
    if args.alpha_deg is not None:
        raise InputError("--alpha-deg: not with --time (the flight's gust angle is the vehicle "
                         "file's flight.alpha_deg)")
    trajectory = read_trajectory(args.trajectory)
    if lambdas is not None:
        check_runs(vehicle, lambda_values=lambdas, alpha_deg=None, method=args.method,
                   options={"lambda_values": "--lambda" if args.lambda_list is not None
                            else "--lambda-range"})
    shown = progress_enabled(json_output=args.json)
    with Progress("panel solve", enabled=shown, unit="row") as aero, \
            Progress("gust responses", enabled=shown, unit="run") as bar:
        state = divergence_at_time(vehicle, trajectory, time, lambdas,
                                   resolution=args.resolution, method=args.method,
                                   aero_damping=args.aero_damping, progress=bar.callback,
                                   aero_progress=aero.callback)
    report = state.report
    document = divergence_document(report)
    c = state.condition
    document["flight_condition"] = {
        "time_s": c.time_s, "mach": c.mach, "dynamic_pressure_pa": c.dynamic_pressure_pa,
        "propellant_fraction": c.propellant_fraction, "altitude_m": c.altitude_m,
        "propellant_fraction_source": state.fraction_rule, "lambda_sweep_rule": state.lambda_rule,
        "total_mass_kg": state.vehicle.structure.total_mass}
    text = json_text(document) if args.json else None
    if _emit(args, report, text):
        return 0
    print_state(state, args.method)
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def print_state(state: StateDivergence, method: str) -> None:
    """The flight condition of a StateDivergence and its divergence report, as text."""
    c = state.condition
    print(f"  flight condition: t = {c.time_s:.6g} s, M = {c.mach:.5g}, q = "
          f"{c.dynamic_pressure_pa:.6g} Pa (λ_ref = {state.vehicle.flight.reference_lambda:.6g} "
          f"N), propellant fraction {c.propellant_fraction:.4g} ({state.fraction_rule}), mass "
          f"{state.vehicle.structure.total_mass:.4g} kg")
    print(f"  λ sweep: {state.lambda_rule}")
    print_report(state.vehicle.name, state.report, method)


def _emit(args: argparse.Namespace, report: DivergenceReport, text: str | None) -> bool:
    """Write the plot (``--plot``), the criterion-vs-boundary warning and, with ``--json``, the
    document ``text``; True when the JSON was printed (nothing else is)."""
    if args.plot:
        from launchdiv_ros.plots.response import plot_divergence

        plot_divergence(report.sweep, args.plot, report.boundary)
    if report.agreement is not None and report.agreement.warning:
        print(f"launchdiv: warning: {report.agreement.warning}", file=sys.stderr)
    if text is None:
        return False
    sys.stdout.write(text + "\n")
    return True
