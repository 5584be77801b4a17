"""Reading a motor's thrust curve from a RASP ``.eng`` file.

The RASP format (the one RocketPy, OpenRocket and RockSim read):

- lines starting with ``;`` are comments;
- the header line: ``NAME DIAMETER_MM LENGTH_MM DELAYS PROPELLANT_KG TOTAL_KG MANUFACTURER``
  (the delays a dash-separated list, ``0`` or ``P`` for a motor without an ejection charge);
- then one ``TIME_S THRUST_N`` pair a line, time increasing, the last thrust 0 (burn-out).

A curve whose first point is after t = 0 starts from (0 s, 0 N), as RASP readers assume. One
motor is read; a file holding a second header after the curve is refused. Every broken rule is
one line naming the file, the line and the rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.io.files import read_input_text

FloatArray = NDArray[np.float64]


class MotorFileError(InputError):
    """A motor file that breaks a rule of the RASP format."""

    kind = "motor file error"


@dataclass(frozen=True, eq=False)
class ThrustCurve:
    """A solid motor from its RASP file.

    Attributes:
        name, manufacturer, delays: as the header gives them.
        diameter_m, length_m: the motor case, m (the header's mm).
        propellant_mass_kg, total_mass_kg: kg, as the header gives them.
        time: s from ignition, from 0, increasing (n,). thrust: N ≥ 0, 0 at the end (n,).
        comments: the file's comment lines. source: the file.
    """

    name: str
    diameter_m: float
    length_m: float
    delays: str
    propellant_mass_kg: float
    total_mass_kg: float
    manufacturer: str
    time: FloatArray
    thrust: FloatArray
    comments: tuple[str, ...] = ()
    source: str = ""

    @property
    def burn_time(self) -> float:
        """The last point's time, s: where the thrust has fallen to 0."""
        return float(self.time[-1])

    @property
    def total_impulse(self) -> float:
        """∫ F dt, N·s (the curve linear between points)."""
        return float(np.trapezoid(self.thrust, self.time))

    @property
    def specific_impulse(self) -> float:
        """Total impulse / (propellant mass × g0), s."""
        return self.total_impulse / (self.propellant_mass_kg * 9.80665)

    def propellant_fraction(self, time: ArrayLike) -> FloatArray:
        """The propellant left (1 at ignition, 0 at burn-out) when the mass flow follows the
        thrust (a constant exhaust velocity, RocketPy's rule for a solid motor): 1 minus the
        impulse delivered by ``time`` (s) over the total."""
        t = np.asarray(time, dtype=float)
        cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (self.thrust[1:] + self.thrust[:-1])
                                                      * np.diff(self.time))])
        delivered = np.interp(t, self.time, cumulative, left=0.0, right=cumulative[-1])
        return np.clip(1.0 - delivered / cumulative[-1], 0.0, 1.0)


def _number(text: str, where: str, what: str, bound: limits.Bound | None = None,
            positive: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MotorFileError(f"{where}: {what} = {printable(repr(text))}: must be a number"
                             ) from None
    if not math.isfinite(value):
        raise MotorFileError(f"{where}: {what} = {printable(text)}: must be finite")
    if positive and not value > 0.0:
        raise MotorFileError(f"{where}: {what} = {value:g}: must be > 0")
    if bound is not None and not bound.contains(value):
        raise MotorFileError(f"{where}: {what} = {value:g}: {bound.rule}")
    return value


def parse_eng(text: str, source: str = "<string>") -> ThrustCurve:
    """A :class:`ThrustCurve` from the text of a RASP .eng file (see the module docstring)."""
    shown = printable(source, 200)
    comments: list[str] = []
    header: list[str] | None = None
    header_line = 0
    points: list[tuple[float, float]] = []
    lines = text.splitlines()
    if len(lines) > limits.MAX_THRUST_POINTS + 1000:
        raise MotorFileError(f"{shown}: {len(lines)} lines; a thrust curve has at most "
                             f"{limits.MAX_THRUST_POINTS} points")
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith(";"):
            comments.append(line[1:].strip())
            continue
        where = f"{shown}: line {number}"
        fields = line.split()
        if header is None:
            if len(fields) != 7:
                raise MotorFileError(f"{where}: the header must be NAME DIAMETER_MM LENGTH_MM "
                                     f"DELAYS PROPELLANT_KG TOTAL_KG MANUFACTURER (7 fields, got "
                                     f"{len(fields)})")
            header, header_line = fields, number
            continue
        if len(fields) != 2:
            raise MotorFileError(f"{where}: a thrust point is TIME_S THRUST_N (2 numbers, got "
                                 f"{len(fields)} fields; one motor a file)")
        if len(points) >= limits.MAX_THRUST_POINTS:
            raise MotorFileError(f"{where}: more than {limits.MAX_THRUST_POINTS} points")
        t = _number(fields[0], where, "time", limits.BURN_TIME_S if points else None)
        force = _number(fields[1], where, "thrust", limits.THRUST_N)
        if t < 0.0:
            raise MotorFileError(f"{where}: time = {t:g}: must be ≥ 0 s")
        if points and t <= points[-1][0]:
            raise MotorFileError(f"{where}: time = {t:g}: must be greater than the previous "
                                 f"point's {points[-1][0]:g} s")
        points.append((t, force))
    if header is None:
        raise MotorFileError(f"{shown}: no header line (NAME DIAMETER_MM LENGTH_MM DELAYS "
                             "PROPELLANT_KG TOTAL_KG MANUFACTURER)")
    where = f"{shown}: line {header_line}"
    diameter = _number(header[1], where, "diameter (mm)", positive=True)
    length = _number(header[2], where, "length (mm)", positive=True)
    propellant = _number(header[4], where, "propellant mass (kg)", limits.STATION_MASS_KG,
                         positive=True)
    total = _number(header[5], where, "total mass (kg)", limits.STATION_MASS_KG, positive=True)
    if total < propellant:
        raise MotorFileError(f"{where}: total mass = {total:g} kg: must be ≥ the propellant "
                             f"mass {propellant:g} kg")
    if len(points) < 2:
        raise MotorFileError(f"{shown}: {len(points)} thrust points; a curve needs at least 2")
    if points[-1][1] != 0.0:
        raise MotorFileError(f"{shown}: the last thrust point = {points[-1][1]:g} N: must be 0 "
                             "(burn-out)")
    if points[0][0] > 0.0:
        points.insert(0, (0.0, 0.0))
    curve = np.array(points, dtype=float)
    if not np.trapezoid(curve[:, 1], curve[:, 0]) > 0.0:
        raise MotorFileError(f"{shown}: the thrust curve delivers no impulse")
    for array in (curve,):
        array.setflags(write=False)
    return ThrustCurve(name=header[0], diameter_m=diameter / 1000.0, length_m=length / 1000.0,
                       delays=header[3], propellant_mass_kg=propellant, total_mass_kg=total,
                       manufacturer=header[6], time=curve[:, 0], thrust=curve[:, 1],
                       comments=tuple(comments), source=source)


def read_eng(path: str | Path) -> ThrustCurve:
    """Read and validate a RASP .eng file (regular, UTF-8, at most
    limits.MAX_MOTOR_FILE_BYTES)."""
    return parse_eng(read_input_text(path, limits.MAX_MOTOR_FILE_BYTES, "motor file"), str(path))
