"""``launchdiv respond CONFIG --lambda L [--alpha-deg A] [--aero-coupling strip|panel] [--json]
[--plot FILE.png]``.

The time history of the response to a sharp-edged gust at one λ: nose and tail local incidence
against time (the paper's Fig. 5 and 6a).
"""

from __future__ import annotations

import argparse
import math
import sys

from launchdiv_ros.cli.common import (
    add_config_argument,
    add_json_flag,
    add_mach_option,
    gust_alpha_deg,
    json_text,
    load_config,
    output_png,
    vehicle_at_mach,
)
from launchdiv_ros.core import limits
from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.loads import AERO_COUPLINGS
from launchdiv_ros.core.response import DEFAULT_METHOD, METHODS

#: Longer held-load responses than this gain visible spurious energy (docs/method.md §1).
HELD_LOADS_WINDOW_S = 0.1


def parse_number(option: str, text: str, *, positive: bool = False) -> float:
    """A finite float from a command-line option, or InputError naming the option."""
    shown = printable(repr(text))  # the text as typed, one line and short
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{option} = {shown}: must be a number") from None
    if not math.isfinite(value):
        raise InputError(f"{option} = {shown}: must be finite")
    if positive and value <= 0.0:
        raise InputError(f"{option} = {printable(text)}: must be > 0")
    return value


def add_aero_coupling_option(parser: argparse.ArgumentParser) -> None:
    """--aero-coupling strip|panel (shared with ``divergence`` and ``run``)."""
    parser.add_argument("--aero-coupling", default=None, choices=AERO_COUPLINGS,
                        help="strip: each station's load slopes times its own local incidence "
                             "(the paper's); panel: the panel solution of every mode's deformed "
                             "shape (subsonic); default: analysis.aero_coupling of the vehicle "
                             "file")


def add_common_options(parser: argparse.ArgumentParser) -> None:
    """--alpha-deg, --mach, --resolution, --method, --aero-damping, --aero-coupling, --json,
    --plot (shared with ``divergence``)."""
    add_mach_option(parser)
    parser.add_argument("--alpha-deg", metavar="A", default=None, type=gust_alpha_deg,
                        help="gust angle of attack α0, deg (default: flight.alpha_deg)")
    parser.add_argument("--resolution", default="default", choices=RESOLUTION_PRESETS,
                        help="panel mesh resolution for the loads (default: %(default)s)")
    parser.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                        help="averaged: each mode advanced exactly under the mean of the start- "
                             "and end-of-step loads, second order (default); held: the paper's "
                             "loads held from the step start, first order; exact: matrix "
                             "exponential of the coupled linear system")
    parser.add_argument("--aero-damping", action="store_true", default=None,
                        help="add the plunge term −ẏ/U∞ to the local incidence (aerodynamic "
                             "damping; U∞ = flight.mach × flight.speed_of_sound); default: "
                             "analysis.aero_damping of the vehicle file")
    add_aero_coupling_option(parser)
    add_json_flag(parser)
    parser.add_argument("--plot", metavar="FILE.png", default=None, type=output_png,
                        help="write a PNG plot")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "respond", help="gust response time history at one λ",
        description="Response of the vehicle to a sharp-edged gust α0 at t = 0 at one "
                    "divergence parameter λ = q∞·A_ref (N): modal superposition with the loads "
                    "averaged over each step (--method); nose and tail local incidence against "
                    "time.")
    add_config_argument(p)
    p.add_argument("--lambda", dest="lambda_N", metavar="L", required=True,
                   help="divergence parameter λ = q∞·A_ref, N")
    add_common_options(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.pipeline import response_document, run_response

    lambda_N = parse_number("--lambda", args.lambda_N)
    if lambda_N < 0.0:
        raise InputError(f"--lambda = {printable(args.lambda_N)}: must be >= 0 N")
    if lambda_N > limits.LAMBDA_N.high:  # the sweep's own ceiling; 0 (no air load) is allowed
        raise InputError(f"--lambda = {printable(args.lambda_N)}: must be ≤ "
                         f"{limits.LAMBDA_N.high:g} N")
    alpha = args.alpha_deg  # checked by its argparse type (the vehicle file's α rule)
    vehicle = vehicle_at_mach(load_config(args.config), args.mach)
    # The response keeps its whole (steps × stations) history: the graph's stream limit.
    steps = limits.check_step_count(vehicle.analysis.time_step, vehicle.analysis.end_time,
                                    "analysis.time_step")
    limits.check_streamed_values(steps, 1, vehicle.structure.station_count)
    if args.method == "held" and vehicle.analysis.end_time > HELD_LOADS_WINDOW_S:
        print(f"launchdiv: warning: analysis.end_time = {vehicle.analysis.end_time:g} s with "
              "held loads: they gain spurious energy over long runs (docs/method.md §1); use "
              "--method exact", file=sys.stderr)
    response = run_response(vehicle, lambda_N, alpha, args.resolution, method=args.method,
                            aero_damping=args.aero_damping, aero_coupling=args.aero_coupling)
    # The JSON is built (and a non-finite result refused) before the plot is written.
    text = json_text(response_document(response)) if args.json else None
    if args.plot:
        from launchdiv_ros.plots.response import plot_response

        plot_response(response, args.plot)
    if text is not None:
        sys.stdout.write(text + "\n")
        return 0
    damping = ("" if response.flight_speed is None
               else f", aerodynamic damping (U∞ = {response.flight_speed:.4g} m/s)")
    coupling = args.aero_coupling or vehicle.analysis.aero_coupling
    print(f"{vehicle.name}: gust response, λ = {lambda_N:g} N, "
          f"α0 = {math.degrees(response.alpha0_rad):g}°, method {args.method}{damping}, "
          f"{coupling} coupling")
    print("    t [s]   φ_nose [rad]   φ_tail [rad]   y_nose [m]    y_tail [m]")
    for i, t in enumerate(response.time):
        nose, tail = response.nose_incidence[i], response.tail_incidence[i]
        print(f"  {t:7.4f}   {nose:12.6f}   {tail:12.6f}"
              f"   {response.deflection[i, 0]:11.4e}   {response.deflection[i, -1]:11.4e}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0
