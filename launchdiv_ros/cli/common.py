"""Helpers shared by the ``launchdiv`` subcommands: vehicle loading, JSON output, warnings."""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from pathlib import Path
from typing import Any

from launchdiv_ros.core.errors import ConfigError, InputError, printable
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.vehicle import Vehicle

SAMPLE_VEHICLE = Path(__file__).resolve().parent.parent / "data" / "sample_vehicle.yaml"


def add_config_argument(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    """The CONFIG positional: a vehicle YAML file (the sample vehicle when optional and absent)."""
    if optional:
        parser.add_argument("config", nargs="?", default=None, metavar="CONFIG",
                            help="vehicle YAML file (default: the embedded sample vehicle)")
    else:
        parser.add_argument("config", metavar="CONFIG", help="vehicle YAML file")


def load_config(path: str | None) -> Vehicle:
    """Load a vehicle, printing each configuration warning on one line of stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vehicle = load_vehicle(str(path) if path is not None else str(SAMPLE_VEHICLE))
    for warning in caught:
        print(f"launchdiv: warning: {warning.message}", file=sys.stderr)
    return vehicle


def add_mach_option(parser: argparse.ArgumentParser) -> None:
    """--mach M: the flight Mach number instead of flight.mach (any method's range)."""
    parser.add_argument("--mach", type=float, default=None, metavar="M",
                        help="free-stream Mach number (default: flight.mach); the margin's λ_ref "
                             "stays flight.reference_lambda")


def vehicle_at_mach(vehicle: Vehicle, mach: float | None) -> Vehicle:
    """``vehicle`` at --mach when given, checked against the aerodynamic methods' ranges."""
    if mach is None:
        return vehicle
    from launchdiv_ros.core.aero.methods import check_mach

    check_mach(mach, "--mach")
    try:
        return vehicle.at_mach(mach)
    except ConfigError as err:
        raise InputError(f"--mach: {err}") from None


def json_text(document: Any, indent: int | None = 2) -> str:
    """``document`` as JSON text. NaN and inf are not JSON: a result holding one (an overflowing
    response, say) is an InputError. A command builds this text before it writes any file, so
    that a refusal leaves nothing half-written."""
    try:
        return json.dumps(document, indent=indent, allow_nan=False)
    except ValueError:
        raise InputError("the result holds a non-finite number (NaN or inf): the inputs drive "
                         "the response out of floating-point range; reduce λ or end_time") from None


def print_json(document: Any) -> None:
    """Print one JSON document on stdout, whole or not at all (see :func:`json_text`)."""
    sys.stdout.write(json_text(document) + "\n")


def check_runs(vehicle: Vehicle, *, lambda_values: list[float] | None, alpha_deg: float | None,
               method: str, options: dict[str, str]) -> None:
    """The graph's sweep rules (core.limits.check_sweep: λ in N, α in deg, the time steps, the
    size of the response history) on what a command is about to run, before it runs: λ values
    (N) and the gust angle (deg) from the command line where given, else the vehicle's.
    ``options`` maps a sweep parameter to the option that gave it, for the message."""
    from launchdiv_ros.core import limits
    from launchdiv_ros.core.preflight import SWEEP_FIELDS, sweep_values

    values = sweep_values(vehicle, lambda_values, alpha_deg, method)
    try:
        limits.check_sweep(values, vehicle.structure.station_count)
    except ConfigError as err:
        name, _, index = err.field.partition("[")
        if name in options:
            raise InputError(f"{options[name]}: {err}") from None
        field = SWEEP_FIELDS.get(name, name) + (f"[{index}" if index else "")
        raise ConfigError(field, err.value, err.rule) from None


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def output_file(value: str) -> Path:
    """argparse type of an output file: its folder must exist and be writable, checked before
    any work so that a bad path never leaves a half-done job."""
    return _output_file(value, suffix=None)


def output_png(value: str) -> Path:
    """argparse type of a PNG figure to write: ``output_file`` ending in ``.png``."""
    return _output_file(value, suffix=".png")


def _output_file(value: str, suffix: str | None) -> Path:
    if "\0" in value:
        raise argparse.ArgumentTypeError(f"{printable(repr(value))}: holds a NUL character")
    path = Path(value)
    if suffix is not None and path.suffix.lower() != suffix:
        raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must end in {suffix}")
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{value!r}: is a directory, not a file")
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{value!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise argparse.ArgumentTypeError(f"{value!r}: folder {str(folder)!r} is not writable")
    return path


def output_dir(value: str) -> Path:
    """argparse type of an output folder, created later: it may exist (as a folder) or not, but
    its parent must exist and be writable."""
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{value!r}: exists and is not a directory")
    parent = path.parent if str(path.parent) else Path(".")
    if not path.exists() and not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{value!r}: folder {str(parent)!r} does not exist")
    target = path if path.exists() else parent
    if not os.access(target, os.W_OK):
        raise argparse.ArgumentTypeError(f"{value!r}: folder {str(target)!r} is not writable")
    return path


def gust_alpha_deg(value: str) -> float:
    """argparse type of a gust angle α0 in degrees: the vehicle file's rule (≠ 0, |α| ≤ 20°,
    a warning above 10°, given once by the analysis that uses it)."""
    from launchdiv_ros.core.errors import ConfigError
    from launchdiv_ros.core.vehicle import check_alpha_deg

    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{printable(repr(value))}: must be a number (deg)"
                                         ) from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check_alpha_deg("--alpha-deg", number)
    except ConfigError as err:
        raise argparse.ArgumentTypeError(f"{value!r}: {err.rule}") from None
    return number


def show_warning_on_one_line(message: Warning | str, category: type[Warning], filename: str,
                             lineno: int, file: Any = None, line: str | None = None) -> None:
    """``warnings.showwarning`` for the CLI: a user-facing warning is one line, no source."""
    print(f"launchdiv: warning: {message}", file=sys.stderr if file is None else file)
