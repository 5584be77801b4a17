"""A flight as a table of time, altitude, Mach number, dynamic pressure and propellant fraction.

The trajectory CSV (docs/vehicle-config.md, "Trajectory files") is what ``launchdiv trajectory``
writes from RocketPy and what a user may bring instead:

- lines starting with ``#`` are comments (the assumptions of the run that wrote the file), blank
  lines are skipped;
- the first other line is the header: the column names, comma-separated, in any order;
  ``time_s``, ``altitude_m``, ``mach`` and ``dynamic_pressure_pa`` are required,
  ``propellant_fraction`` and ``speed_m_s`` optional, any other name is refused (a misspelt
  optional column must not be dropped in silence);
- every other line is one row of numbers in SI units: time since ignition (lift-off) in s,
  strictly increasing; altitude above mean sea level in m; Mach number ≥ 0; dynamic pressure
  q = ½ρV² ≥ 0 in Pa; the propellant fraction (1 full, 0 burnt out) never rising; the flight
  speed in m/s.

A row that breaks a rule is refused with one line naming the file, the line, the column, the
value and the rule. Between rows every quantity is linear in time.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable

FloatArray = NDArray[np.float64]

REQUIRED_COLUMNS = ("time_s", "altitude_m", "mach", "dynamic_pressure_pa")
OPTIONAL_COLUMNS = ("propellant_fraction", "speed_m_s")
COLUMNS = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
# The rule of each column's values (the time's order and the fraction's fall are checked row to
# row besides).
_BOUNDS = {"time_s": limits.TRAJECTORY_TIME_S, "altitude_m": limits.ALTITUDE_M,
           "mach": limits.MACH, "dynamic_pressure_pa": limits.DYNAMIC_PRESSURE_PA,
           "propellant_fraction": limits.PROPELLANT_FRACTION,
           "speed_m_s": limits.FLIGHT_SPEED_M_S}
FRACTION_RISE_TOLERANCE = limits.FRACTION_RISE_TOLERANCE


class TrajectoryError(InputError):
    """A trajectory file or table that breaks a rule (one line: file, line, column, value)."""

    kind = "trajectory error"


def _frozen(values: ArrayLike) -> FloatArray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class FlightCondition:
    """The flight condition at one instant.

    Attributes:
        time_s: flight time since ignition, s (None for a condition given directly).
        mach: free-stream Mach number. dynamic_pressure_pa: q∞ = ½ρV², Pa.
        propellant_fraction: 1 full, 0 burnt out (1 for a vehicle without propellant).
        altitude_m: above mean sea level, m, or None. speed_m_s: U∞, m/s, or None.
    """

    time_s: float | None
    mach: float
    dynamic_pressure_pa: float
    propellant_fraction: float
    altitude_m: float | None = None
    speed_m_s: float | None = None


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A flight: one row per sample, every column linear in time between rows.

    Attributes:
        time: s since ignition (lift-off), strictly increasing (n,).
        altitude: above mean sea level, m (n,). mach: Mach number (n,).
        dynamic_pressure: q∞ = ½ρV², Pa, ≥ 0 (n,).
        propellant_fraction: 1 full … 0 burnt out, never rising (n,), or None when the
            trajectory does not carry it (the vehicle file's propulsion schedule is used then).
        speed: flight speed U∞, m/s (n,), or None.
        notes: the comment lines of the file (the assumptions of the run that wrote it).
        source: the file it was read from ("" when built in memory).
    """

    time: FloatArray
    altitude: FloatArray
    mach: FloatArray
    dynamic_pressure: FloatArray
    propellant_fraction: FloatArray | None = None
    speed: FloatArray | None = None
    notes: tuple[str, ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        columns = {"time_s": self.time, "altitude_m": self.altitude, "mach": self.mach,
                   "dynamic_pressure_pa": self.dynamic_pressure,
                   "propellant_fraction": self.propellant_fraction, "speed_m_s": self.speed}
        rows = None
        for name, values in columns.items():
            if values is None:
                continue
            array = _frozen(values)
            if array.ndim != 1:
                raise TrajectoryError(f"trajectory column {name}: must be one value per row")
            if rows is None:
                rows = array.size
            elif array.size != rows:
                raise TrajectoryError(f"trajectory column {name}: {array.size} values, the time "
                                      f"column has {rows}")
            attribute = _ATTRIBUTES[name]
            object.__setattr__(self, attribute, array)
        assert rows is not None
        if rows < 2:
            raise TrajectoryError(f"trajectory: {rows} rows; needs at least 2")
        if rows > limits.MAX_TRAJECTORY_ROWS:
            raise TrajectoryError(f"trajectory: {rows} rows; at most "
                                  f"{limits.MAX_TRAJECTORY_ROWS}")
        for name in self.columns:
            values = getattr(self, _ATTRIBUTES[name])
            bound = _BOUNDS[name]
            bad = ~np.isfinite(values) | (values < bound.low) | (values > bound.high)
            if name == "time_s":
                bad[1:] |= np.diff(values) <= 0.0
            elif name == "propellant_fraction":
                bad[1:] |= np.diff(values) > FRACTION_RISE_TOLERANCE
            if np.any(bad):  # the first offending row, with the rule it breaks
                i = int(np.flatnonzero(bad)[0])
                rule = check_value(name, float(values[i]),
                                   None if i == 0 else float(values[i - 1]))
                raise TrajectoryError(f"trajectory row {i}, column {name} = "
                                      f"{float(values[i]):g}: {rule}")

    @property
    def columns(self) -> tuple[str, ...]:
        """The columns this trajectory carries, in the file's canonical order."""
        return tuple(name for name in COLUMNS if getattr(self, _ATTRIBUTES[name]) is not None)

    @property
    def row_count(self) -> int:
        return int(self.time.size)

    @property
    def start(self) -> float:
        """The first time, s."""
        return float(self.time[0])

    @property
    def end(self) -> float:
        """The last time, s."""
        return float(self.time[-1])

    def _check_time(self, time: float) -> float:
        t = float(time)
        if not (math.isfinite(t) and self.start <= t <= self.end):
            raise InputError(f"time = {time!r} s: must lie within the trajectory "
                             f"[{self.start:g}, {self.end:g}] s")
        return t

    def column_at(self, name: str, time: ArrayLike) -> FloatArray:
        """Column ``name`` linearly interpolated at time(s) ``time`` (s)."""
        values = getattr(self, _ATTRIBUTES[name])
        if values is None:
            raise InputError(f"the trajectory has no {name} column")
        return np.interp(np.asarray(time, dtype=float), self.time, values)

    def condition(self, time: float, propellant_fraction: float | None = None
                  ) -> FlightCondition:
        """The flight condition at ``time`` (s, inside the trajectory), every column linear
        between rows. ``propellant_fraction`` overrides the trajectory's column (or stands in
        for it when there is none; 1 when neither)."""
        t = self._check_time(time)
        if propellant_fraction is None:
            fraction = (1.0 if self.propellant_fraction is None
                        else float(self.column_at("propellant_fraction", t)))
        else:
            fraction = float(propellant_fraction)
        return FlightCondition(
            time_s=t, mach=float(self.column_at("mach", t)),
            dynamic_pressure_pa=float(self.column_at("dynamic_pressure_pa", t)),
            propellant_fraction=fraction, altitude_m=float(self.column_at("altitude_m", t)),
            speed_m_s=None if self.speed is None else float(self.column_at("speed_m_s", t)))


_ATTRIBUTES = {"time_s": "time", "altitude_m": "altitude", "mach": "mach",
               "dynamic_pressure_pa": "dynamic_pressure",
               "propellant_fraction": "propellant_fraction", "speed_m_s": "speed"}


def check_value(name: str, value: float, previous: float | None) -> str | None:
    """The rule column ``name``'s ``value`` breaks (``previous``: the same column one row up),
    or None."""
    if not math.isfinite(value):
        return "must be a finite number"
    bound = _BOUNDS[name]
    if not bound.contains(value):
        return bound.rule
    if previous is not None and name == "time_s" and value <= previous:
        return f"must be greater than the previous row's {previous:g} s (time strictly increasing)"
    if (previous is not None and name == "propellant_fraction"
            and value > previous + FRACTION_RISE_TOLERANCE):
        return f"must not rise above the previous row's {previous:g} (propellant only burns)"
    return None


def _header(line: str, where: str) -> list[str]:
    names = [part.strip() for part in line.split(",")]
    for name in names:
        if name in COLUMNS:
            continue
        try:
            float(name)
        except ValueError:
            near = difflib.get_close_matches(name[:100], COLUMNS, n=1, cutoff=0.6)
            hint = (f"; did you mean {near[0]!r}?" if near
                    else f"; valid: {', '.join(COLUMNS)}")
            raise TrajectoryError(f"{where}: header column {printable(repr(name))} is not a "
                                  f"trajectory column{hint}") from None
        raise TrajectoryError(f"{where}: the first row must be the header naming the columns "
                              f"({', '.join(REQUIRED_COLUMNS)}[, {', '.join(OPTIONAL_COLUMNS)}]),"
                              f" not numbers")
    for name in names:
        if names.count(name) > 1:
            raise TrajectoryError(f"{where}: header column {name!r} appears twice")
    missing = [name for name in REQUIRED_COLUMNS if name not in names]
    if missing:
        raise TrajectoryError(f"{where}: the header lacks the column {missing[0]!r} (required: "
                              f"{', '.join(REQUIRED_COLUMNS)})")
    return names


def parse_trajectory(text: str, source: str = "<string>") -> Trajectory:
    """A :class:`Trajectory` from the text of a trajectory CSV (see the module docstring);
    TrajectoryError naming the line, the column and the rule at the first broken one."""
    shown = printable(source, 200)
    lines = text.splitlines()
    if len(lines) > limits.MAX_TRAJECTORY_ROWS + 10_000:  # counted before any row is read
        raise TrajectoryError(f"{shown}: {len(lines)} lines; a trajectory has at most "
                              f"{limits.MAX_TRAJECTORY_ROWS} rows")
    notes: list[str] = []
    names: list[str] | None = None
    rows: list[list[float]] = []
    previous: list[float] | None = None
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if names is None:
                notes.append(line[1:].strip())
            continue
        where = f"{shown}: line {number}" + ("" if names is None else f" (row {len(rows) + 1})")
        if names is None:
            names = _header(line, where)
            continue
        fields = [part.strip() for part in line.split(",")]
        if len(fields) != len(names):
            raise TrajectoryError(f"{where}: {len(fields)} values; the header names "
                                  f"{len(names)} columns ({', '.join(names)})")
        if len(rows) >= limits.MAX_TRAJECTORY_ROWS:
            raise TrajectoryError(f"{where}: more than {limits.MAX_TRAJECTORY_ROWS} rows")
        row = []
        for k, (name, field) in enumerate(zip(names, fields, strict=True)):
            try:
                value = float(field)
            except ValueError:
                raise TrajectoryError(f"{where}, column {name} = {printable(repr(field))}: "
                                      "must be a number") from None
            rule = check_value(name, value, None if previous is None else previous[k])
            if rule is not None:
                raise TrajectoryError(f"{where}, column {name} = {printable(field)}: {rule}")
            row.append(value)
        rows.append(row)
        previous = row
    if names is None:
        raise TrajectoryError(f"{shown}: no header row (the file holds only comments or "
                              "nothing)")
    if len(rows) < 2:
        raise TrajectoryError(f"{shown}: {len(rows)} data rows; a trajectory needs at least 2")
    table = np.array(rows, dtype=float)
    columns = {name: table[:, k] for k, name in enumerate(names)}
    return Trajectory(
        time=columns["time_s"], altitude=columns["altitude_m"], mach=columns["mach"],
        dynamic_pressure=columns["dynamic_pressure_pa"],
        propellant_fraction=columns.get("propellant_fraction"), speed=columns.get("speed_m_s"),
        notes=tuple(notes), source=source)


def read_trajectory(path: str | Path) -> Trajectory:
    """Read and validate a trajectory CSV file (regular, UTF-8, at most
    limits.MAX_TRAJECTORY_FILE_BYTES)."""
    return read_trajectory_bytes(path)[0]


def read_trajectory_bytes(path: str | Path) -> tuple[Trajectory, bytes]:
    """:func:`read_trajectory`, and the very bytes the trajectory was parsed from (a study
    records them beside its results)."""
    from launchdiv_ros.core.io.files import read_input_bytes

    data = read_input_bytes(path, limits.MAX_TRAJECTORY_FILE_BYTES, "trajectory file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{printable(str(path), 200)}: not UTF-8 text (byte {err.start} is "
                         f"{data[err.start]:#04x}); a trajectory file is UTF-8 text") from None
    return parse_trajectory(text, str(path)), data


def trajectory_csv_text(trajectory: Trajectory, notes: Sequence[str] = ()) -> str:
    """The trajectory as CSV text: ``notes`` (and the trajectory's own) as ``#`` comment
    lines, the header, one row per sample (9 significant digits, which a reader gets back
    exactly enough for every check above)."""
    lines = [f"# {printable(note, 400)}" for note in (*notes, *trajectory.notes)]
    names = trajectory.columns
    lines.append(",".join(names))
    arrays = [getattr(trajectory, _ATTRIBUTES[name]) for name in names]
    for i in range(trajectory.row_count):
        lines.append(",".join(f"{float(a[i]):.9g}" for a in arrays))
    return "\n".join(lines) + "\n"
