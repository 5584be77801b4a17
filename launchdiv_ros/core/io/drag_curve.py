"""Reading a drag curve, C_D against Mach number, for ``launchdiv trajectory --drag-curve``."""

from __future__ import annotations

import math
from pathlib import Path

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.io.files import read_input_text


def read_drag_curve(path: str | Path) -> tuple[tuple[float, float], ...]:
    """A drag curve CSV: ``#`` comments, a header ``mach,cd``, then rows of the Mach number
    (≥ 0, increasing) and C_D on the reference area (> 0), at least 2; InputError naming the
    line and the column. At most 1 MiB."""
    text = read_input_text(path, limits.MAX_DRAG_CURVE_BYTES, "drag curve file")
    shown = printable(str(path), 200)
    rows: list[tuple[float, float]] = []
    header = False
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        names = [part.strip() for part in line.split(",")]
        if not header:
            if names != ["mach", "cd"]:
                raise InputError(f"{shown}: line {number}: the header must be mach,cd")
            header = True
            continue
        if len(names) != 2:
            raise InputError(f"{shown}: line {number}: 2 values (mach, cd), got {len(names)}")
        values = []
        for column, text_value in zip(("mach", "cd"), names, strict=True):
            try:
                value = float(text_value)
            except ValueError:
                raise InputError(f"{shown}: line {number}, column {column} = "
                                 f"{printable(repr(text_value))}: must be a number") from None
            if not math.isfinite(value):
                raise InputError(f"{shown}: line {number}, column {column}: must be finite")
            values.append(value)
        mach, cd = values
        if mach < 0.0 or (rows and mach <= rows[-1][0]):
            raise InputError(f"{shown}: line {number}, column mach = {mach:g}: must be ≥ 0 and "
                             "increasing")
        if not cd > 0.0:
            raise InputError(f"{shown}: line {number}, column cd = {cd:g}: must be > 0")
        rows.append((mach, cd))
    if len(rows) < 2:
        raise InputError(f"{shown}: {len(rows)} rows; a drag curve needs at least 2")
    return tuple(rows)
