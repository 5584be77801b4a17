"""``launchdiv envelope CONFIG --trajectory FLIGHT.csv [--points N] [--threshold M] [--json]
[--plot F.png]``: how far below divergence the vehicle flies along a whole flight.

At each flight time: the modes of the vehicle then (TMM, once per propellant state), the station
loads at its Mach number (a Mach grid, interpolated), λ_div from the exact stability boundary and
from the paper's Δφ criterion, λ = q·A_ref and the margins λ_div/λ − 1. Prints the minimum margin
and where it occurs, the first time the margin falls below the threshold, and the paper's Table 1
at that critical time (docs/method.md §6).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

from launchdiv_ros.cli.common import (
    add_config_argument,
    add_json_flag,
    json_text,
    load_config,
    output_png,
)
from launchdiv_ros.core import limits
from launchdiv_ros.core.aero.mach_grid import DEFAULT_MACH_STEP
from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS
from launchdiv_ros.core.envelope import DEFAULT_POINTS, DEFAULT_THRESHOLD
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.response import DEFAULT_METHOD, METHODS

if TYPE_CHECKING:
    from launchdiv_ros.core.envelope import Envelope, EnvelopePoint


def _integer(name: str, low: int, high: int) -> Callable[[str], int]:
    def parse(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must be an integer"
                                             ) from None
        if not low <= number <= high:
            raise argparse.ArgumentTypeError(f"{number}: must be between {low} and {high}")
        return number

    parse.__name__ = name
    return parse


def _bounded(name: str, bound: limits.Bound) -> Callable[[str], float]:
    def parse(value: str) -> float:
        try:
            number = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must be a number"
                                             ) from None
        if not bound.contains(number):
            raise argparse.ArgumentTypeError(f"{printable(value)}: {bound.rule}")
        return number

    parse.__name__ = name
    return parse


def add_trajectory_argument(parser: argparse.ArgumentParser, *, required: bool) -> None:
    parser.add_argument("--trajectory", metavar="FLIGHT.csv", required=required, default=None,
                        help="trajectory CSV: time_s, altitude_m, mach, dynamic_pressure_pa "
                             "[, propellant_fraction][, speed_m_s] (launchdiv trajectory "
                             "writes one; docs/vehicle-config.md)")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "envelope", help="λ_div, λ and the margin along a whole flight",
        description="Along the flight of a trajectory file: the modes of the vehicle at each "
                    "flight time (its propellant burning), the station loads at its Mach "
                    "number, λ_div from the exact stability boundary and from the paper's Δφ "
                    "criterion, λ = q·A_ref and the margin λ_div/λ − 1. Prints the minimum "
                    "margin, its time and Mach number, the first time the margin falls below "
                    "the threshold, and the paper's Table 1 at the critical time. Points whose "
                    "Mach number no aerodynamic method covers are flagged transonic and not "
                    "computed.")
    add_config_argument(p)
    add_trajectory_argument(p, required=True)
    p.add_argument("--points", type=_integer("points", 2, limits.MAX_ENVELOPE_POINTS),
                   default=DEFAULT_POINTS,
                   help="about this many flight times; the first with q ≥ 0.1 %% of its "
                        "maximum, maximum q, burn-out, maximum Mach, every edge of an "
                        "aerodynamic method's range and the last sample always among them "
                        "(default: %(default)s)")
    p.add_argument("--threshold", type=_bounded("threshold", limits.MARGIN_THRESHOLD),
                   default=DEFAULT_THRESHOLD,
                   help="report the first time the margin λ_div/λ − 1 falls below this "
                        "fraction (default: %(default)s, λ_div = 1.5 λ)")
    p.add_argument("--resolution", default="default", choices=RESOLUTION_PRESETS,
                   help="panel mesh resolution for the loads (default: %(default)s)")
    p.add_argument("--mach-step", type=_bounded("mach step", limits.MACH_GRID_STEP),
                   default=DEFAULT_MACH_STEP,
                   help="spacing of the Mach grid the loads are solved on (default: "
                        "%(default)s)")
    p.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                   help="stepping of the criterion's gust responses (default: %(default)s)")
    p.add_argument("--aero-damping", action="store_true", default=None,
                   help="add the plunge term −ẏ/U∞ (U∞ from the trajectory's speed, else the "
                        "standard atmosphere at its altitude); default: the vehicle file's")
    p.add_argument("--no-table", action="store_true",
                   help="do not print the paper's Table 1 at the critical time")
    add_json_flag(p)
    p.add_argument("--plot", metavar="FILE.png", default=None, type=output_png,
                   help="write λ(t), both λ_div(t), the margin and the Mach number (PNG)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.cli.progress import Progress, progress_enabled
    from launchdiv_ros.core.envelope import flight_envelope
    from launchdiv_ros.core.flight.trajectory import read_trajectory

    vehicle = load_config(args.config)
    trajectory = read_trajectory(args.trajectory)
    shown = progress_enabled(json_output=args.json)
    with Progress("panel solves (Mach grid)", enabled=shown, unit="Mach") as aero, \
            Progress("flight times", enabled=shown, unit="point") as bar:
        envelope = flight_envelope(vehicle, trajectory, args.points, threshold=args.threshold,
                                   resolution=args.resolution, mach_step=args.mach_step,
                                   method=args.method, aero_damping=args.aero_damping,
                                   progress=bar.callback, aero_progress=aero.callback)
    # The JSON is built (and a non-finite number refused) before the plot is written.
    text = json_text(envelope.document()) if args.json else None
    if args.plot:
        from launchdiv_ros.plots.envelope import plot_envelope

        plot_envelope(envelope, args.plot)
    if text is not None:
        sys.stdout.write(text + "\n")
        return 0
    _print_envelope(envelope, args)
    if args.plot:
        print(f"plot: {args.plot}")
    if not args.no_table:
        _print_critical_table(envelope, args)
    return 0


def _number(value: float | None, form: str) -> str:
    return "—" if value is None else format(value, form)


def _row(p: EnvelopePoint) -> str:
    if p.transonic:
        tail = "  not computed (no aerodynamic method covers this Mach number)"
    else:
        tail = (f"  {_number(p.result.lambda_boundary_N, '10.4g')} "
                f"{_number(p.result.lambda_criterion_N, '10.4g')} "
                f"{_number(p.margin_boundary, '10.4g')} {_number(p.margin_criterion, '10.4g')}")
    mark = " *" if p.refinement else (f"  {p.reason}" if p.reason else "")
    return (f"  {p.time_s:8.3f} {p.mach:6.3f} {p.dynamic_pressure_pa / 1e3:9.3f} "
            f"{p.propellant_fraction:6.3f} {p.lambda_N:10.4g}{tail}{mark}")


def _print_envelope(envelope: Envelope, args: argparse.Namespace) -> None:
    trajectory = envelope.trajectory
    settings = envelope.settings
    print(f"{envelope.vehicle.name}: flight envelope over {trajectory.source or 'the trajectory'}"
          f" (t = {trajectory.start:g} … {trajectory.end:g} s, {len(envelope.points)} points, "
          f"α0 = {settings['alpha_deg']:g}°, method {settings['method']}"
          f"{', aerodynamic damping' if settings['aero_damping'] else ''})")
    print(f"  propellant fraction: {envelope.fraction_rule}")
    print(f"  criterion compare time: {settings['compare_time_rule']}")
    ranges = "; ".join(f"{low:g} ≤ M ≤ {high:g}" for low, high in settings["mach_ranges"])
    print(f"  aerodynamic methods cover {ranges}; loads on a Mach grid of {args.mach_step:g} "
          f"({envelope.solver.loads.aero_solves} panel solves), modes at "
          f"{sum(envelope.mode_solves.values())} propellant states (TMM)")
    # the columns of _row: λ_b, λ_Δφ are λ_div of the exact boundary and of the criterion, the
    # margins λ_div/λ − 1 of each
    print(f"  {'t [s]':>8} {'Mach':>6} {'q [kPa]':>9} {'f':>6} {'λ [N]':>10}  {'λ_b [N]':>10} "
          f"{'λ_Δφ [N]':>10} {'margin_b':>10} {'margin_Δφ':>10}")
    for p in envelope.points:
        print(_row(p))
    minimum = envelope.minimum
    if minimum.margin is None:
        print("minimum margin: none computed (no point has a λ_div)")
    else:
        basis = ("exact stability boundary" if minimum.basis == "stability_boundary"
                 else "slope criterion (the boundary finds none)")
        print(f"minimum margin: {minimum.margin:.4g} (λ_div/λ − 1; λ_div = "
              f"{minimum.lambda_div_N:.5g} N against λ = {minimum.lambda_N:.5g} N) at "
              f"t = {minimum.time_s:.4g} s, M = {minimum.mach:.4g}, propellant fraction "
              f"{minimum.propellant_fraction:.3g} ({basis})")
    if minimum.borders_not_computed:
        print("  it borders flight times no aerodynamic method covers: the margin may fall "
              "further inside that band")
    crit = envelope.minimum_criterion
    if crit.margin is not None:
        print(f"  the slope criterion's minimum: {crit.margin:.4g} at t = {crit.time_s:.4g} s, "
              f"M = {crit.mach:.4g}")
    crossing = envelope.threshold
    if crossing.time_s is None:
        print(f"threshold {crossing.threshold:g}: the margin stays above it at every computed "
              "point")
    else:
        after = ("" if crossing.after_s is None
                 else f", after {crossing.after_s:.4g} s above it")
        print(f"threshold {crossing.threshold:g}: first below it at t = {crossing.time_s:.4g} s"
              f" (M = {crossing.mach:.4g}, margin {crossing.margin:.4g}{after})")
    skipped = envelope.not_computed
    if skipped:
        document = envelope.document()["not_computed"]
        spans = ", ".join(f"{a:.4g} … {b:.4g} s" for a, b in document["time_ranges_s"])
        print(f"not computed: {len(skipped)} of {len(envelope.points)} points ({spans}), "
              f"Mach numbers no registered aerodynamic method covers; the largest q among them "
              f"{document['largest_dynamic_pressure_pa'] / 1e3:.4g} kPa at t = "
              f"{document['at_time_s']:.4g} s (M = {document['at_mach']:.3g}). The minimum "
              "holds over the computed points only.")
    warnings = [p for p in envelope.points if not p.transonic
                and p.result.lambda_boundary_N is None]
    if warnings:
        print(f"launchdiv: warning: at {len(warnings)} points the exact boundary finds no "
              f"instability up to {envelope.solver.lambda_max:g} N", file=sys.stderr)


def _print_critical_table(envelope: Envelope, args: argparse.Namespace) -> None:
    from launchdiv_ros.cli.divergence import print_state
    from launchdiv_ros.cli.progress import Progress, progress_enabled
    from launchdiv_ros.core.envelope import divergence_at_time

    minimum = envelope.minimum
    if minimum.time_s is None:
        return
    print()
    print(f"The paper's Table 1 at the critical time t = {minimum.time_s:.6g} s (launchdiv "
          f"divergence {envelope.vehicle.source or 'CONFIG'} --trajectory "
          f"{envelope.trajectory.source or 'FLIGHT.csv'} --time {minimum.time_s:.6g}):")
    shown = progress_enabled()
    try:
        with Progress("gust responses", enabled=shown, unit="run") as bar:
            state = divergence_at_time(envelope.vehicle, envelope.trajectory, minimum.time_s,
                                       resolution=args.resolution, method=args.method,
                                       aero_damping=args.aero_damping, progress=bar.callback)
    except InputError as err:
        print(f"  not computed: {err}")
        return
    print_state(state, args.method)
