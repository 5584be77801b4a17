"""Writing a vehicle file: a mapping of the vehicle schema as YAML text that reads back exactly.

Every float is written as Python's ``repr``, the shortest text that parses back to the same
double, so the file reloads to the same :class:`~launchdiv_ros.core.vehicle.Vehicle` bit for
bit (:func:`vehicle_differences` is how that is checked). The name is quoted (a name such as
``1e5`` or ``true`` would otherwise read as a number or a boolean). Comments go in a header and
beside the sections; they never change what the file means.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.geometry import BASE_KINDS, NOSE_SHAPES
from launchdiv_ros.core.vehicle import Vehicle

# Values on one line of a long list; a line of ~100 characters.
PER_LINE = 5
# The words a vehicle file holds unquoted; any other text is quoted (so that a name such as
# "true" or "1e5" stays text).
_WORDS = frozenset((*NOSE_SHAPES, *BASE_KINDS, "auto"))


def _comment(text: str) -> str:
    return printable(str(text), 10_000)


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"a vehicle file holds finite numbers only, not {number!r}")
        return repr(number)
    if isinstance(value, str):
        if value in _WORDS:
            return value
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {type(value).__name__} in a vehicle file")


def _flow_list(values: Sequence[Any], indent: int) -> str:
    items = [_scalar(v) for v in values]
    if len(items) <= PER_LINE:
        return "[" + ", ".join(items) + "]"
    lines = [", ".join(items[i:i + PER_LINE]) for i in range(0, len(items), PER_LINE)]
    pad = " " * (indent + 2)
    return "[" + (",\n" + pad).join(lines) + "]"


def _block(mapping: Mapping[str, Any], indent: int, comments: Mapping[str, str],
           path: str, out: list[str]) -> None:
    pad = " " * indent
    for key, value in mapping.items():
        where = f"{path}.{key}" if path else key
        note = comments.get(where)
        tail = f"   # {_comment(note)}" if note else ""
        if isinstance(value, Mapping):
            out.append(f"{pad}{key}:{tail}")
            _block(value, indent + 2, comments, where, out)
        elif isinstance(value, list | tuple) and value and isinstance(value[0], Mapping):
            out.append(f"{pad}{key}:{tail}")
            for i, item in enumerate(value):
                inner = ", ".join(f"{k}: {_scalar(v)}" for k, v in item.items())
                item_note = comments.get(f"{where}[{i}]")
                item_tail = f"   # {_comment(item_note)}" if item_note else ""
                out.append(f"{pad}  - {{{inner}}}{item_tail}")
        elif isinstance(value, list | tuple):
            out.append(f"{pad}{key}: {_flow_list(value, indent + len(key) + 1)}{tail}")
        else:
            out.append(f"{pad}{key}: {_scalar(value)}{tail}")


def vehicle_yaml(mapping: Mapping[str, Any], header: Sequence[str] = (),
                 comments: Mapping[str, str] | None = None,
                 blocks: Mapping[str, Sequence[str]] | None = None) -> str:
    """The YAML text of a vehicle ``mapping`` (docs/vehicle-config.md): ``header`` lines as
    comments first, then each top-level section after a blank line, preceded by its comment
    lines in ``blocks`` (by section name); ``comments`` beside a field, by dotted path
    (``geometry.sections[0]``)."""
    out = [f"# {_comment(line)}".rstrip() if line else "#" for line in header]
    for key, value in mapping.items():
        if out:
            out.append("")
        out.extend(f"# {_comment(line)}".rstrip() for line in (blocks or {}).get(key, ()))
        _block({key: value}, 0, comments or {}, "", out)
    return "\n".join(out) + "\n"


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (a is None) == (b is None) and np.array_equal(np.asarray(a), np.asarray(b))
    return bool(a == b)


def vehicle_differences(a: Vehicle, b: Vehicle) -> list[str]:
    """The fields in which two vehicles differ (an empty list: the same vehicle), every array
    compared exactly."""
    pairs: list[tuple[str, Any, Any]] = [("name", a.name, b.name),
                                         ("reference.diameter", a.reference.diameter,
                                          b.reference.diameter),
                                         ("reference.area", a.reference.area, b.reference.area)]
    g, h = a.geometry, b.geometry
    pairs += [("geometry.nose", g.nose, h.nose), ("geometry.sections", g.sections, h.sections),
              ("geometry.base", g.base, h.base), ("geometry.fins", g.fins, h.fins),
              ("geometry.profile.x", g.profile_x, h.profile_x),
              ("geometry.profile.radius", g.profile_radius, h.profile_radius)]
    for name in ("x", "mass", "rotary_inertia", "flexural_rigidity"):
        pairs.append((f"structure.{name}", getattr(a.structure, name),
                      getattr(b.structure, name)))
    pairs += [("flight", a.flight, b.flight), ("analysis", a.analysis, b.analysis)]
    return [name for name, x, y in pairs if not _same(x, y)]


def write_text_atomically(path: str | Path, text: str, *, overwrite: bool = False) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename, so
    that the file is either the whole text or not there (nothing half-written). InputError when
    the file exists and ``overwrite`` is false, or the folder cannot be written."""
    target = Path(path)
    shown = printable(str(target), 200)
    size = len(text.encode("utf-8"))
    if size > limits.MAX_VEHICLE_FILE_BYTES:
        raise InputError(f"{shown}: the vehicle file would be {size} bytes, more than a vehicle "
                         f"file may be ({limits.MAX_VEHICLE_FILE_BYTES}); use fewer stations")
    if target.is_dir():
        raise InputError(f"{shown}: is a directory")
    if target.exists() and not overwrite:
        raise InputError(f"{shown}: exists already (give --force to replace it)")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{shown}: folder {printable(str(folder), 200)} does not exist")
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=folder)
    except OSError as err:
        raise InputError(f"{shown}: cannot write in its folder ({err.strerror})") from None
    try:
        os.fchmod(handle, 0o644)  # mkstemp makes it private; a vehicle file is an ordinary file
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target
