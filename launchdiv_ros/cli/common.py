"""Helpers shared by the ``launchdiv`` subcommands: vehicle loading, JSON output, warnings."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any

from launchdiv_ros.core.vehicle import Vehicle, load_vehicle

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


def print_json(document: Any) -> None:
    """Print one JSON document on stdout (NaN/inf refused: they are not JSON)."""
    json.dump(document, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout")
