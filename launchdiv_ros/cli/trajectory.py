"""``launchdiv trajectory CONFIG --motor MOTOR.eng -o FLIGHT.csv [--drag-curve CD.csv]
[--elevation M] [--rail-length M] [--inclination DEG] [--heading DEG] [--latitude DEG]
[--json]``.

Builds the rocket in RocketPy from the vehicle file and the motor's thrust curve (RASP .eng),
flies it to apogee and writes the trajectory CSV (time, altitude, Mach, dynamic pressure,
propellant fraction, speed) that ``launchdiv envelope --trajectory`` reads. Every assumption
the vehicle file does not settle (drag, launch site, atmosphere) is a comment line at the top of
the CSV. Needs the ``trajectory`` extra (RocketPy).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from launchdiv_ros.cli.common import (
    add_config_argument,
    add_json_flag,
    load_config,
    output_file,
    print_json,
)
from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import printable


def _float(value: str) -> float:
    try:
        return float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must be a number") from None


def register(subparsers: argparse._SubParsersAction) -> None:
    from launchdiv_ros.core.flight.rocketpy_flight import FlightAssumptions

    defaults = FlightAssumptions()
    p = subparsers.add_parser(
        "trajectory", help="fly the vehicle in RocketPy and write its trajectory CSV",
        description="Build the rocket in RocketPy (6-DOF) from the vehicle file (shape, dry "
                    "masses, propellant) and a RASP .eng thrust curve, fly it to apogee, and "
                    "write time, altitude, Mach number, dynamic pressure, propellant fraction "
                    "and speed to a CSV for launchdiv envelope. Drag, launch site and atmosphere "
                    "are assumptions stated in the CSV's header. Needs RocketPy (pip install -e "
                    "\".[trajectory]\").")
    add_config_argument(p)
    p.add_argument("--motor", metavar="MOTOR.eng", required=True,
                   help="the motor's thrust curve, RASP .eng format")
    p.add_argument("-o", "--output", metavar="FLIGHT.csv", required=True, type=output_file,
                   help="the trajectory CSV to write")
    p.add_argument("--drag-curve", metavar="CD.csv", default=None,
                   help="drag coefficient on the reference area against Mach number, CSV with "
                        "the header mach,cd (default: a representative curve for a slender "
                        "finned rocket, docs/vehicle-config.md)")
    p.add_argument("--elevation", type=_float, default=defaults.elevation_m, metavar="M",
                   help="launch site above mean sea level, m (default: %(default)s)")
    p.add_argument("--rail-length", type=_float, default=defaults.rail_length_m, metavar="M",
                   help="launch rail length, m (default: %(default)s)")
    p.add_argument("--inclination", type=_float, default=defaults.inclination_deg,
                   metavar="DEG", help="rail inclination from the horizontal, deg (default: "
                                       "%(default)s)")
    p.add_argument("--heading", type=_float, default=defaults.heading_deg, metavar="DEG",
                   help="launch heading from north, deg (default: %(default)s)")
    p.add_argument("--latitude", type=_float, default=defaults.latitude_deg, metavar="DEG",
                   help="launch site latitude, deg, for gravity (default: %(default)s)")
    add_json_flag(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.flight.rocketpy_flight import FlightAssumptions, fly
    from launchdiv_ros.core.flight.trajectory import trajectory_csv_text
    from launchdiv_ros.core.io.rasp_motor import read_eng

    vehicle = load_config(args.config)
    motor = read_eng(args.motor)
    options = {"elevation_m": args.elevation, "rail_length_m": args.rail_length,
               "inclination_deg": args.inclination, "heading_deg": args.heading,
               "latitude_deg": args.latitude}
    if args.drag_curve is not None:
        from launchdiv_ros.core.io.drag_curve import read_drag_curve

        options["drag_curve"] = read_drag_curve(args.drag_curve)  # type: ignore[assignment]
        options["drag_source"] = f"the drag curve file {args.drag_curve}"  # type: ignore[assignment]
    assumptions = FlightAssumptions(**options)  # type: ignore[arg-type]
    carried = vehicle.structure.propellant_total
    mismatch = abs(motor.propellant_mass_kg - carried)
    if carried > 0.0 and mismatch > limits.PROPELLANT_MISMATCH * carried:
        print(f"launchdiv: warning: {args.motor}: the motor file's propellant "
              f"{motor.propellant_mass_kg:g} kg differs from the vehicle file's {carried:.4g} kg "
              f"by more than {100 * limits.PROPELLANT_MISMATCH:g} %; the vehicle file's is flown",
              file=sys.stderr)
    burn = vehicle.propulsion
    if burn is not None and abs(burn.burn_time - motor.burn_time) > 0.01 * motor.burn_time:
        print(f"launchdiv: warning: propulsion.burn_time = {burn.burn_time:g} s but the motor "
              f"file burns for {motor.burn_time:g} s; the trajectory's propellant_fraction "
              "column follows the motor file", file=sys.stderr)
    flown = fly(vehicle, motor, assumptions)
    text = trajectory_csv_text(flown.trajectory, flown.notes)
    _write_whole(Path(args.output), text)
    summary = {"output": str(args.output), "rows": flown.trajectory.row_count,
               "apogee_m": flown.apogee_m, "apogee_time_s": flown.apogee_time_s,
               "max_mach": flown.max_mach, "max_dynamic_pressure_pa": flown.max_q_pa,
               "burnout_time_s": flown.burnout_time_s, "rocketpy_seconds": flown.wall_seconds,
               "notes": list(flown.notes)}
    if args.json:
        print_json(summary)
        return 0
    print(f"{vehicle.name} on {motor.name}: apogee {flown.apogee_m:.6g} m at "
          f"{flown.apogee_time_s:.4g} s, max Mach {flown.max_mach:.4g}, max q "
          f"{flown.max_q_pa / 1e3:.5g} kPa, burn-out {flown.burnout_time_s:.4g} s "
          f"(RocketPy {flown.wall_seconds:.1f} s)")
    for note in flown.notes[1:-1]:
        print(f"  {note}")
    print(f"trajectory: {args.output} ({flown.trajectory.row_count} rows)")
    return 0


def _write_whole(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, renamed over it:
    a failure leaves no half-written trajectory."""
    folder = path.parent if str(path.parent) else Path(".")
    handle, temporary = tempfile.mkstemp(prefix=".trajectory-", suffix=".csv", dir=folder)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # what open() would have made, not mkstemp's 0600
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
