"""``launchdiv import CONFIG_OUT --from DESIGN.ork [--stations N] [--materials FILE]
[--name NAME] [--mach M] [--alpha-deg A] [--reference-lambda L] [--lambda L1,L2,...] [--force]
[--json]``: write a vehicle file from an OpenRocket design.

The reader is :func:`launchdiv_ros.core.io.openrocket.read_openrocket`; docs/vehicle-config.md
("Importing from OpenRocket / RocketPy") says what is mapped and how. The output path is checked
before the design is read, and the file is written whole or not at all, after it was read back
and found to be the very vehicle that was validated.
"""

from __future__ import annotations

import argparse
import sys

from launchdiv_ros.cli.common import add_json_flag, gust_alpha_deg, output_file, print_json
from launchdiv_ros.cli.divergence import parse_lambda_list
from launchdiv_ros.cli.respond import parse_number
from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable


def _stations(value: str) -> int:
    try:
        count = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must be an integer"
                                         ) from None
    if not 2 <= count <= limits.MAX_STATIONS:
        raise argparse.ArgumentTypeError(f"{count}: must be in [2, {limits.MAX_STATIONS}] "
                                         "(docs/vehicle-config.md, structure)")
    return count


def register(subparsers: argparse._SubParsersAction) -> None:
    from launchdiv_ros.core.io.airframe import DEFAULT_STATIONS

    p = subparsers.add_parser(
        "import", help="write a vehicle file from an OpenRocket design (.ork)",
        description="Read an OpenRocket design (.ork: a zip holding rocket.ork, or the XML "
                    "itself) and write a vehicle file: the outline and fins exactly, every "
                    "component's mass and rotary inertia lumped on N stations, each span's EI "
                    "from the shells' walls and the elastic moduli of a materials table. The "
                    "file's header says which numbers were assumed. A component the vehicle "
                    "file cannot hold is refused by name (exit 2).")
    p.add_argument("config", metavar="CONFIG_OUT", type=output_file,
                   help="the vehicle YAML file to write")
    p.add_argument("--from", dest="design", metavar="DESIGN.ork", required=True,
                   help="the OpenRocket design")
    p.add_argument("--stations", type=_stations, default=DEFAULT_STATIONS, metavar="N",
                   help=f"lumped stations (default {DEFAULT_STATIONS})")
    p.add_argument("--materials", metavar="MATERIALS.yaml", default=None,
                   help="a materials table whose entries add to or replace the default "
                        "elastic moduli (layout of launchdiv_ros/data/materials.yaml)")
    p.add_argument("--name", default=None, help="vehicle name (default: the design's)")
    p.add_argument("--mach", type=float, default=None,
                   help="flight Mach number (default: the highest of the design's saved "
                        "simulations)")
    p.add_argument("--alpha-deg", type=gust_alpha_deg, default=None, metavar="A",
                   help="gust incidence α0, deg (default 5, the paper's)")
    p.add_argument("--reference-lambda", default=None, metavar="L",
                   help="operating λ_ref = q∞·A_ref, N (default: at the Mach number in ISA "
                        "sea-level air)")
    p.add_argument("--lambda", dest="lambda_list", metavar="L1,L2,...", default=None,
                   help="the λ sweep, N (default: 0.8 to 1.2 times the exact stability "
                        "boundary on the coarse panel mesh)")
    p.add_argument("--force", action="store_true", help="replace CONFIG_OUT if it exists")
    add_json_flag(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.io.airframe import FlightChoice
    from launchdiv_ros.core.io.openrocket import read_openrocket
    from launchdiv_ros.core.vehicle import check_name

    if args.config.exists() and not args.force:
        raise InputError(f"{printable(str(args.config), 200)}: exists already (give --force "
                         "to replace it)")
    if args.name is not None:
        check_name("--name", args.name)
    reference = (None if args.reference_lambda is None else
                 parse_number("--reference-lambda", args.reference_lambda, positive=True))
    if args.mach is not None:
        limits.MACH.check("--mach", args.mach)
    sweep = "auto" if args.lambda_list is None else parse_lambda_list(args.lambda_list)
    imported = read_openrocket(
        args.design, stations=args.stations, materials=args.materials,
        flight=FlightChoice(args.mach, args.alpha_deg, reference), lambda_sweep=sweep,
        name=args.name)
    written = imported.write(args.config, overwrite=args.force)
    for warning in imported.warnings:
        print(f"launchdiv: warning: {warning}", file=sys.stderr)
    vehicle = imported.vehicle
    check = imported.check
    if args.json:
        print_json({"config": str(written), "source": imported.source, "name": vehicle.name,
                    "stations": vehicle.structure.station_count,
                    "mass_kg": check.mass_kg, "lumped_mass_kg": check.lumped_mass_kg,
                    "centre_of_mass_m": check.centre_of_mass_m,
                    "lumped_centre_of_mass_m": check.lumped_centre_of_mass_m,
                    "pitch_inertia_kg_m2": check.pitch_inertia_kg_m2,
                    "lumped_pitch_inertia_kg_m2": check.lumped_pitch_inertia_kg_m2,
                    "lambda_sweep_N": list(vehicle.analysis.lambda_values),
                    "notes": list(imported.notes), "warnings": list(imported.warnings)})
        return 0
    print(f"{written}: {vehicle.name}, {vehicle.geometry.length:.4g} m, "
          f"{vehicle.structure.station_count} stations, from {imported.source}")
    print(f"  mass {check.mass_kg:.6g} kg (lumped {check.lumped_mass_kg:.6g}), centre of mass "
          f"{check.centre_of_mass_m:.6g} m, pitch inertia {check.pitch_inertia_kg_m2:.6g} kg·m²")
    values = vehicle.analysis.lambda_values
    print(f"  λ sweep {values[0]:g} … {values[-1]:g} N ({len(values)} values), λ_ref "
          f"{vehicle.flight.reference_lambda:.6g} N at Mach {vehicle.flight.mach:g}")
    assumed = sum(n.startswith("assumed: ") for n in imported.notes)
    left = sum(n.startswith("left out: ") for n in imported.notes)
    print(f"  {assumed} assumed numbers and {left} left-out items, listed in the file's header")
    return 0
