"""``launchdiv analyze BAG [--json]``: recompute a recorded run's verdicts offline and compare.

Exit codes: 0 the recomputed Δφ and λ_div agree with the monitor's recorded verdicts and the bag
holds every sample of every run (t = i·Δt, i = 0..n, once each) and every run of every sweep,
1 they disagree or something is missing (EXIT_DISAGREE; the run and its missing or extra indices
are named; with the flight margin recorded, a live margin that its recomputation from the
recorded envelope and telemetry does not reproduce, or a telemetry message without its status),
2 a missing, corrupt or non-launchdiv bag (one line on stderr).
"""

from __future__ import annotations

import argparse
import math

from launchdiv_ros.cli.common import add_json_flag, output_dir, print_json

EXIT_AGREE = 0
EXIT_DISAGREE = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "analyze",
        help="recompute Δφ and λ_div from a bag offline and check the recorded verdicts",
        description="Read a recorded bag with no ROS runtime, recompute every run's Δφ and "
        "every sweep's λ_div from /launchdiv/response/state and /launchdiv/response/run_info "
        "with the core criterion, and compare with the monitor's verdicts on "
        "/launchdiv/divergence/status; check that every run's samples t = i·Δt, i = 0..n, are "
        "all there, once each. Exit 0 when they agree, 1 when they disagree or a sample or run "
        "is missing or extra (named), 2 on a bad bag.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or .mcap")
    p.add_argument("--atol", type=float, default=None, metavar="RAD",
                   help="absolute tolerance on Δφ, φ_nose, φ_tail (rad; default 1e-12)")
    p.add_argument("--rtol", type=float, default=None,
                   help="relative tolerance on the angles and λ_div (default 1e-9)")
    p.add_argument("--report", metavar="DIR", default=None, type=output_dir,
                   help="also write DIR/report.md and the paper's figures, from the bag alone")
    add_json_flag(p)
    p.set_defaults(handler=run)


def _fmt(value: float | None, spec: str = ".6g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, spec)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.report.analyze import DEFAULT_ATOL_RAD, DEFAULT_RTOL, analyze_bag

    report = analyze_bag(
        args.bag,
        atol_rad=DEFAULT_ATOL_RAD if args.atol is None else args.atol,
        rtol=DEFAULT_RTOL if args.rtol is None else args.rtol,
    )
    written = None
    if args.report is not None:
        from launchdiv_ros.report import write_bag_report

        written = write_bag_report(args.bag, args.report)
    if args.json:
        document = report.to_dict()
        if written is not None:
            document["report"] = {"markdown": str(written.markdown),
                                  "figures": {k: str(v) for k, v in written.figures.items()},
                                  "missing": written.missing}
        print_json(document)
        return EXIT_AGREE if report.agree else EXIT_DISAGREE
    if written is not None:
        from launchdiv_ros.report import figure_list

        print(f"report: {written.markdown}")
        for line in figure_list(written):
            print(f"  {line}")
    print(f"bag {report.bag}: {report.message_count} messages"
          + ("" if report.complete_bag else " (not closed cleanly; read to its last flush)"))
    width = max([24, *(len(r.run_id) for r in report.runs)])
    print(f"  {'run':<{width}} {'λ [N]':>10} {'Δφ recomputed [rad]':>21} {'Δφ monitor [rad]':>18} "
          f"{'verdicts':>21}  agree")
    for r in report.runs:
        mine = r.recomputed.delta_phi if r.recomputed is not None else None
        verdicts = f"{r.recomputed.state if r.recomputed else '-'}/{r.recorded_state or '-'}"
        print(f"  {r.run_id:<{width}} {_fmt(r.lambda_N):>10} {_fmt(mine, '+.10e'):>21} "
              f"{_fmt(r.recorded_delta_phi_rad, '+.10e'):>18} {verdicts:>21}  "
              f"{'yes' if r.agree else 'NO: ' + r.reason}")
    for s in report.sweeps:
        label = s.sweep_id or "(sweep)"
        verdict = "agree" if s.agree else "NO: " + s.reason
        print(f"  sweep {label}: λ_div recomputed {_fmt(s.lambda_div_N, '.8g')} N, monitor "
              f"{_fmt(s.recorded_lambda_div_N, '.8g')} N: {verdict}")
    flight = report.flight
    if flight is not None:
        low = ("no margin" if flight.minimum_margin is None else
               f"minimum {flight.minimum_margin:.6g} at t = {flight.minimum_time_s:.6g} s")
        verdict = "agree" if flight.agree else "NO: " + "; ".join(flight.disagreements)
        print(f"  flight margin: {flight.answered}/{flight.telemetry} telemetry messages "
              f"answered, {flight.margins} margins recomputed (largest relative difference "
              f"{flight.max_relative_difference:.3g}), {flight.stale} stale, "
              f"{flight.bad_telemetry} bad; {low}; alarm {flight.alarm}: {verdict}")
    if report.montecarlo is not None:
        study = report.montecarlo
        margin, below = study["margin"], study.get("probability_margin_below_zero") or {}
        print(f"  Monte Carlo (as recorded): {study['samples']} samples, seed {study['seed']}, "
              f"margin p05 {_fmt(margin.get('p05'), '+.4g')} % p50 "
              f"{_fmt(margin.get('p50'), '+.4g')} %, P(margin < 0) = "
              f"{_fmt(below.get('estimate'), '.3g')} [{_fmt(below.get('ci_low'), '.3g')}, "
              f"{_fmt(below.get('ci_high'), '.3g')}]")
    for note in report.notes:
        print(f"  note: {note}")
    if report.judged_runs == 0:
        print("DISAGREE: no run was judged")
        return EXIT_DISAGREE
    print("AGREE" if report.agree else "DISAGREE")
    return EXIT_AGREE if report.agree else EXIT_DISAGREE
