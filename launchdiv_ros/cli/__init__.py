"""The ``launchdiv`` command: one CLI for every job a person runs.

Each subcommand lives in its own module of this package (named as the command, or as
:data:`MODULES` says) and exposes ``register(subparsers)``, which adds its parser and sets
``handler`` to a function ``(args) -> int``.
Exit codes: 0 ok, 2 bad input (one line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from launchdiv_ros import __version__
from launchdiv_ros.core.errors import InputError

# Order is the order of --help. Each name is a module launchdiv_ros.cli.<name> (or MODULES[name]).
SUBCOMMANDS = ("validate", "modes", "aero", "respond", "divergence", "trajectory", "envelope",
               "montecarlo", "run", "replay", "analyze", "bridge", "import", "export")
# A command whose name is a Python keyword lives in a module named otherwise.
MODULES = {"import": "import_vehicle"}

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse exits 2 on bad options already; keep its message on one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        from launchdiv_ros.core.errors import printable

        # Every refusal starts "launchdiv: " (the subcommand follows the kind); the message
        # quotes the value given: one line, and short, whatever it was.
        command = self.prog.removeprefix("launchdiv").strip()
        where = f"{command}: " if command else ""
        self.exit(EXIT_BAD_INPUT,
                  f"launchdiv: usage error: {where}{printable(message, 300)}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="launchdiv", description="Aeroelastic divergence of slender unguided "
                     "launch vehicles: panel loads, TMM modes, gust response, λ_div.")
    parser.add_argument("--version", action="version", version=f"launchdiv {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"launchdiv_ros.cli.{MODULES.get(name, name)}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    from launchdiv_ros.cli.common import show_warning_on_one_line
    from launchdiv_ros.core.vehicle import ConfigWarning
    from launchdiv_ros.interfaces import rosenv

    rosenv.prepare()
    warnings.showwarning = show_warning_on_one_line
    warnings.simplefilter("always", ConfigWarning)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version and usage errors: return, do not exit
        return int(stop.code or 0)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args.handler(args) or EXIT_OK)
    except InputError as err:
        from launchdiv_ros.core.errors import printable

        # One line whatever the error holds (a newline in a file name is shown as \n).
        print(f"launchdiv: {err.kind}: {printable(str(err), 1000)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ArithmeticError as err:
        from launchdiv_ros.core.tmm import RootCountError

        if not isinstance(err, RootCountError):
            raise
        # The TMM accounts for every eigenvalue by an exact count; when it cannot, the lumped
        # model's spectrum is beyond floating-point resolution: the input's, not a crash.
        print(f"launchdiv: config error: structure: the TMM cannot find the modes: {err}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("launchdiv: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
