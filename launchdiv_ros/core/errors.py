"""The small, explicit error hierarchy of launchdiv_ros.

Every error a user can cause is an :class:`InputError`: the CLI prints it on one line and exits
with code 2, without a traceback. Anything else escaping the core is a bug (exit code 1).
"""

from __future__ import annotations


class LaunchdivError(Exception):
    """Base class of every error raised on purpose by launchdiv_ros."""

    kind = "error"


class InputError(LaunchdivError):
    """Bad input from the user: a file, an option or a value that breaks a stated rule."""

    kind = "input error"


class ConfigError(InputError):
    """A vehicle configuration breaks a rule.

    The message names the field (dotted path, list index in brackets), the offending value and
    the rule, e.g. ``structure.flexural_rigidity[3] = -2e5: must be > 0``.
    """

    kind = "config error"

    def __init__(self, field: str, value: object, rule: str) -> None:
        self.field = field
        self.value = value
        self.rule = rule
        shown = value if isinstance(value, str) and value.startswith("<") else repr(value)
        if isinstance(value, float | int) and not isinstance(value, bool):
            shown = f"{value:g}"
        super().__init__(f"{field} = {shown}: {rule}")


class UnsupportedError(InputError):
    """A valid request outside what the solvers support (e.g. supersonic Mach)."""

    kind = "not supported"


class MeshError(InputError):
    """A surface mesh that cannot be solved (degenerate, open where it must be closed)."""

    kind = "mesh error"


class BagError(InputError):
    """A recorded bag that cannot be read or does not hold a launchdiv run."""

    kind = "bag error"
