"""The vehicle model: typed, immutable, validated objects built from a YAML file (SI units).

Conventions (docs/conventions.md §1): x runs along the axis from the nose tip (x = 0) aft, metres.
Every
length is in m, mass in kg, rotary inertia in kg·m² (about a diameter, through the station),
flexural rigidity in N·m², λ (reference_lambda) in N, angles in degrees where the field name
says ``_deg``. ``docs/vehicle-config.md`` documents every field.

Every object validates itself on construction and raises :class:`ConfigError` naming the field
(dotted path), the value and the rule; the YAML loader only maps keys to these objects.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from launchdiv_ros.core import limits, timing
from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.core.geometry import BASE_KINDS, NOSE_SHAPES, nose_radius
from launchdiv_ros.core.loads import AERO_COUPLINGS

if TYPE_CHECKING:
    from launchdiv_ros.core.uncertainty import UncertaintyModel

FloatArray = NDArray[np.float64]

# The vehicle file's rule for a number lives with the bounds; readers import it from here too.
checked_number = limits.checked_number


class ConfigWarning(UserWarning):
    """A configuration value that is legal but outside the method's comfortable range."""


def _positive(path: str, value: object) -> float:
    number = checked_number(path, value)
    if number <= 0.0:
        raise ConfigError(path, value, "must be > 0")
    return number


def _length(path: str, value: object, bound: limits.Bound = limits.LENGTH_M) -> float:
    """A length in m: > 0 and inside ``bound`` (limits.LENGTH_M by default)."""
    return bound.check(path, _positive(path, value))


def _array(path: str, values: object, *, length: int | None = None,
           most: int | None = None) -> FloatArray:
    """A read-only float64 array of the numbers in the list ``values``: exactly ``length`` or at
    most ``most`` of them, counted before any element is converted."""
    if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
        raise ConfigError(path, values, "must be a list of numbers")
    if length is not None and len(values) != length:
        raise ConfigError(path, f"<list of {len(values)}>", f"must have {length} values")
    if most is not None:
        limits.check_count(path, values, most)
    array = np.array([checked_number(f"{path}[{i}]", v) for i, v in enumerate(values)], dtype=float)
    array.setflags(write=False)
    return array


def _check_range(path: str, values: FloatArray, bound: limits.Bound) -> None:
    """The first element of ``values`` outside ``bound``, as a ConfigError naming it."""
    inside = (values >= bound.low) & (values <= bound.high)
    if not np.all(inside):
        i = int(np.flatnonzero(~inside)[0])
        raise ConfigError(f"{path}[{i}]", float(values[i]), bound.rule)


_NAME = re.compile(limits.NAME_PATTERN)
NAME_RULE = (f"must be a non-empty name of at most {limits.MAX_NAME_CHARS} ASCII letters, digits, "
             "'_', '-' or '.', starting with a letter or a digit (it becomes part of the run "
             "folder's name)")


def check_name(path: str, value: object) -> str:
    """A vehicle name safe as part of a file name (limits.NAME_PATTERN, MAX_NAME_CHARS)."""
    if (not isinstance(value, str) or len(value) > limits.MAX_NAME_CHARS
            or not _NAME.fullmatch(value)):
        long = isinstance(value, str) and len(value) > limits.MAX_NAME_CHARS
        raise ConfigError(path, f"<name of {len(value)} characters>" if long else value,
                          NAME_RULE)
    return value


def _choice(path: str, value: object, choices: Sequence[str]) -> str:
    if value not in choices:
        raise ConfigError(path, value, f"must be one of {', '.join(choices)}")
    return str(value)


@dataclass(frozen=True)
class Reference:
    """Reference quantities: ``diameter`` d_ref (m) and ``area`` A_ref (m², default π d²/4)."""

    diameter: float
    area: float | None = None

    def __post_init__(self) -> None:
        _length("reference.diameter", self.diameter)
        if self.area is None:
            object.__setattr__(self, "area", math.pi * self.diameter**2 / 4.0)
        _length("reference.area", self.area, limits.AREA_M2)


@dataclass(frozen=True)
class Nose:
    """Nose of the given ``shape`` and ``length`` (m); ``diameter`` is its base (default d_ref)."""

    shape: str
    length: float
    diameter: float

    def __post_init__(self) -> None:
        _choice("geometry.nose.shape", self.shape, NOSE_SHAPES)
        _length("geometry.nose.length", self.length)
        _length("geometry.nose.diameter", self.diameter)


@dataclass(frozen=True)
class Section:
    """A conical frustum (or cylinder) of ``length`` m ending at ``aft_diameter`` m."""

    length: float
    aft_diameter: float
    index: int = 0

    def __post_init__(self) -> None:
        _length(f"geometry.sections[{self.index}].length", self.length)
        path = f"geometry.sections[{self.index}].aft_diameter"
        aft = checked_number(path, self.aft_diameter)
        if aft < 0.0:
            raise ConfigError(path, aft, "must be ≥ 0")
        if aft > 0.0:  # 0 closes the body on the axis
            limits.LENGTH_M.check(path, aft)


@dataclass(frozen=True)
class Fins:
    """A set of ``count`` identical trapezoidal fins spaced evenly in roll.

    Lengths in m. ``span`` is the exposed semispan from the body surface; ``sweep_length`` is the
    axial offset of the tip leading edge aft of the root leading edge; ``root_leading_edge_x`` is
    measured from the nose tip; ``thickness`` is the maximum thickness of the symmetric section;
    ``roll_deg`` = 0 puts a fin in the pitch plane (pointing +z).
    """

    count: int
    root_chord: float
    tip_chord: float
    span: float
    sweep_length: float
    root_leading_edge_x: float
    thickness: float
    roll_deg: float = 0.0

    def __post_init__(self) -> None:
        count = checked_number("geometry.fins.count", self.count, integer=True)
        if count < 1:
            raise ConfigError("geometry.fins.count", self.count, "must be ≥ 1")
        limits.FIN_COUNT.check("geometry.fins.count", count)
        object.__setattr__(self, "count", int(count))
        _length("geometry.fins.root_chord", self.root_chord)
        tip = checked_number("geometry.fins.tip_chord", self.tip_chord)
        if tip < 0.0:
            raise ConfigError("geometry.fins.tip_chord", self.tip_chord, "must be ≥ 0")
        if tip > 0.0:  # 0 is a pointed tip
            limits.LENGTH_M.check("geometry.fins.tip_chord", tip)
        _length("geometry.fins.span", self.span)
        limits.SWEEP_LENGTH_M.check("geometry.fins.sweep_length",
                                    checked_number("geometry.fins.sweep_length", self.sweep_length))
        checked_number("geometry.fins.root_leading_edge_x", self.root_leading_edge_x)
        _length("geometry.fins.thickness", self.thickness)
        if self.thickness >= self.root_chord:
            raise ConfigError(
                "geometry.fins.thickness", self.thickness, "must be < root_chord (a thin section)"
            )
        limits.ROLL_DEG.check("geometry.fins.roll_deg",
                              checked_number("geometry.fins.roll_deg", self.roll_deg))

    @property
    def trailing_edge_x(self) -> float:
        """Axial position of the root trailing edge, m from the nose tip."""
        return self.root_leading_edge_x + self.root_chord

    @property
    def mid_chord_length(self) -> float:
        """Length of the mid-chord line from root to tip, m (Barrowman's l_f)."""
        dx = self.sweep_length + 0.5 * (self.tip_chord - self.root_chord)
        return math.hypot(dx, self.span)


@dataclass(frozen=True, eq=False)
class Geometry:
    """The axisymmetric body and its optional fins.

    Either a ``nose`` plus ``sections`` (built outline) or an explicit ``profile_x`` /
    ``profile_radius`` outline (m) is given. ``base`` is ``flat`` (a base face, with a wake
    shed from its edge) or ``closed`` (the outline returns to the axis).
    """

    nose: Nose | None = None
    sections: tuple[Section, ...] = ()
    profile_x: FloatArray | None = None
    profile_radius: FloatArray | None = None
    base: str = "flat"
    fins: Fins | None = None

    def __post_init__(self) -> None:
        built = self.nose is not None
        explicit = self.profile_x is not None or self.profile_radius is not None
        if built == explicit:
            raise ConfigError("geometry", "<nose and profile>" if built else "<neither>",
                              "give either nose (+ sections) or profile, not both")
        base_path = "geometry.profile.base" if explicit else "geometry.base"
        _choice(base_path, self.base, BASE_KINDS)
        if explicit:
            self._check_profile()
        else:
            limits.check_count("geometry.sections", self.sections, limits.MAX_SECTIONS,
                               "sections")
            self._check_sections()
        if self.length > limits.LENGTH_M.high:
            raise ConfigError("geometry", f"<body {self.length:g} m long>",
                              f"the body must be at most {limits.LENGTH_M.high:g} m long")
        if self.fins is not None:
            self._check_fins(self.fins)

    def _check_profile(self) -> None:
        if self.profile_x is None or self.profile_radius is None:
            raise ConfigError("geometry.profile", "<incomplete>", "needs both x and radius")
        x = _array("geometry.profile.x", self.profile_x, most=limits.MAX_PROFILE_POINTS)
        r = _array("geometry.profile.radius", self.profile_radius, length=x.size)
        object.__setattr__(self, "profile_x", x)
        object.__setattr__(self, "profile_radius", r)
        if x.size < 3:
            raise ConfigError("geometry.profile.x", f"<list of {x.size}>", "needs ≥ 3 points")
        if x[0] != 0.0:
            raise ConfigError("geometry.profile.x[0]", x[0], "must be 0 (the nose tip)")
        for i in range(1, x.size):
            if x[i] <= x[i - 1]:
                raise ConfigError(f"geometry.profile.x[{i}]", x[i], "must be strictly increasing")
        for i, value in enumerate(r):
            if value < 0.0:
                raise ConfigError(f"geometry.profile.radius[{i}]", value, "must be ≥ 0")
        # Every outline point is a mesh station: one closer than LENGTH_M.low to the previous
        # makes a degenerate ring of panels, a radius past LENGTH_M.high no launcher has.
        steps = np.diff(x)
        if np.any(steps < limits.LENGTH_M.low):
            i = int(np.flatnonzero(steps < limits.LENGTH_M.low)[0]) + 1
            raise ConfigError(f"geometry.profile.x[{i}]", x[i],
                              f"must be ≥ {limits.LENGTH_M.low:g} m past the previous point")
        _check_range("geometry.profile.radius", r, limits.Bound(0.0, limits.LENGTH_M.high, "m"))
        if r[0] != 0.0:
            raise ConfigError("geometry.profile.radius[0]", r[0],
                              "must be 0 (a pointed or round tip)")
        if np.any(r[1:-1] <= 0.0):
            i = int(np.flatnonzero(r[1:-1] <= 0.0)[0]) + 1
            raise ConfigError(f"geometry.profile.radius[{i}]", r[i], "must be > 0 inside the body")
        last = x.size - 1
        if self.base == "closed" and r[-1] != 0.0:
            raise ConfigError(f"geometry.profile.radius[{last}]", r[-1],
                              "must be 0 for base: closed")
        if self.base == "flat" and r[-1] <= 0.0:
            raise ConfigError(f"geometry.profile.radius[{last}]", r[-1],
                              "must be > 0 for base: flat")

    def _check_sections(self) -> None:
        last = len(self.sections) - 1
        for section in self.sections[:-1]:
            if section.aft_diameter <= 0.0:
                raise ConfigError(f"geometry.sections[{section.index}].aft_diameter",
                                  section.aft_diameter, "must be > 0 (only the last may close)")
        end = self.sections[-1].aft_diameter if self.sections else self.nose.diameter  # type: ignore[union-attr]
        path = f"geometry.sections[{last}].aft_diameter" if self.sections else "geometry.base"
        if self.base == "closed" and end != 0.0:
            raise ConfigError(path, end, "must be 0 for base: closed (the body ends on the axis)")
        if self.base == "flat" and end <= 0.0:
            raise ConfigError(path, end, "must be > 0 for base: flat")

    def _check_fins(self, fins: Fins) -> None:
        if fins.root_leading_edge_x < 0.0 or fins.trailing_edge_x > self.length + 1e-12:
            raise ConfigError(
                "geometry.fins.root_leading_edge_x", fins.root_leading_edge_x,
                f"fin root [{fins.root_leading_edge_x:g}, {fins.trailing_edge_x:g}] m must lie on "
                f"the body [0, {self.length:g}] m",
            )
        root = self.radius(np.array([fins.root_leading_edge_x, fins.trailing_edge_x]))
        if np.any(root <= 0.0):
            raise ConfigError("geometry.fins.root_leading_edge_x", fins.root_leading_edge_x,
                              "fin root must sit where the body radius is > 0")

    @cached_property
    def outline(self) -> tuple[FloatArray, FloatArray]:
        """Breakpoints (x, r) of the outline, m; r is linear between them except in the nose."""
        if self.profile_x is not None and self.profile_radius is not None:
            return self.profile_x, self.profile_radius
        assert self.nose is not None
        xs = [0.0, self.nose.length]
        rs = [0.0, self.nose.diameter / 2.0]
        for section in self.sections:
            xs.append(xs[-1] + section.length)
            rs.append(section.aft_diameter / 2.0)
        return np.array(xs), np.array(rs)

    @property
    def length(self) -> float:
        """Overall body length, m."""
        return float(self.outline[0][-1])

    @property
    def base_radius(self) -> float:
        """Radius of the base face, m (0 for a closed body)."""
        return float(self.outline[1][-1])

    @property
    def max_diameter(self) -> float:
        """Largest body diameter, m."""
        return float(2.0 * np.max(self.radius(np.linspace(0.0, self.length, 2001))))

    @property
    def shoulders(self) -> FloatArray:
        """Axial positions (m) where the outline slope jumps: mesh clustering targets."""
        return self.outline[0][1:-1].copy()

    def radius(self, x: ArrayLike) -> FloatArray:
        """Body radius r(x), m, at axial stations x (m from the nose tip); 0 outside the body."""
        xs = np.asarray(x, dtype=float)
        px, pr = self.outline
        r = np.interp(xs, px, pr, left=0.0, right=0.0)
        if self.nose is not None:
            in_nose = (xs >= 0.0) & (xs <= self.nose.length)
            r = np.where(in_nose, nose_radius(self.nose.shape, self.nose.length,
                                              self.nose.diameter / 2.0, xs), r)
        return r


@dataclass(frozen=True, eq=False)
class Structure:
    """The lumped structural model (docs/conventions.md §2).

    ``x`` (m, strictly increasing, on the body): station positions; ``mass`` (kg, > 0) and
    ``rotary_inertia`` (kg·m², ≥ 0, about a diameter through the station) are lumped there;
    ``flexural_rigidity`` (N·m², > 0) is EI of each massless span, len(x) − 1 of them.
    Arrays are read-only float64.

    A burning vehicle also gives ``propellant_mass`` (kg, ≥ 0 per station) and
    ``propellant_rotary_inertia`` (kg·m², ≥ 0, default 0): the part of ``mass`` and
    ``rotary_inertia`` that burns away. ``mass`` is the loaded vehicle (propellant fraction 1);
    :meth:`at_propellant_fraction` gives the structure at any fraction, every station's
    propellant burning in proportion (a radially burning grain: docs/vehicle-config.md).
    """

    x: FloatArray
    mass: FloatArray
    rotary_inertia: FloatArray
    flexural_rigidity: FloatArray
    propellant_mass: FloatArray | None = None
    propellant_rotary_inertia: FloatArray | None = None

    def __post_init__(self) -> None:
        x = _array("structure.stations.x", self.x, most=limits.MAX_STATIONS)
        if x.size < 2:
            raise ConfigError("structure.stations.x", f"<list of {x.size}>", "needs ≥ 2 stations")
        n = x.size
        mass = _array("structure.stations.mass", self.mass, length=n)
        inertia = _array("structure.stations.rotary_inertia", self.rotary_inertia, length=n)
        rigidity = _array("structure.flexural_rigidity", self.flexural_rigidity, length=n - 1)
        for i in range(1, n):
            if x[i] <= x[i - 1]:
                raise ConfigError(f"structure.stations.x[{i}]", x[i], "must be strictly increasing")
        for name, values, rule in (("stations.mass", mass, "> 0"),
                                   ("stations.rotary_inertia", inertia, ">= 0"),
                                   ("flexural_rigidity", rigidity, "> 0")):
            bad = values < 0.0 if rule == ">= 0" else values <= 0.0
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise ConfigError(f"structure.{name}[{i}]", values[i], f"must be {rule}")
        _check_range("structure.stations.mass", mass, limits.STATION_MASS_KG)
        _check_range("structure.stations.rotary_inertia", inertia, limits.ROTARY_INERTIA_KG_M2)
        _check_range("structure.flexural_rigidity", rigidity, limits.FLEXURAL_RIGIDITY_N_M2)
        limits.check_span_stiffness(x, rigidity)
        for attr, values in (("x", x), ("mass", mass), ("rotary_inertia", inertia),
                             ("flexural_rigidity", rigidity)):
            object.__setattr__(self, attr, values)
        self._check_propellant(n)

    def _check_propellant(self, n: int) -> None:
        """The propellant per station: ≥ 0, and what burns leaves a station its dry mass
        (≥ limits.STATION_MASS_KG.low) and a rotary inertia ≥ 0."""
        if self.propellant_mass is None:
            if self.propellant_rotary_inertia is not None:
                raise ConfigError("structure.stations.propellant_rotary_inertia",
                                  "<given alone>", "needs structure.stations.propellant_mass")
            return
        path = "structure.stations.propellant_mass"
        propellant = _array(path, self.propellant_mass, length=n)
        floor = limits.STATION_MASS_KG.low
        for i, value in enumerate(propellant):
            if value < 0.0:
                raise ConfigError(f"{path}[{i}]", value, "must be ≥ 0")
            if self.mass[i] - value < floor:
                raise ConfigError(f"{path}[{i}]", value,
                                  f"must leave a burnt-out mass ≥ {floor:g} kg (mass[{i}] = "
                                  f"{self.mass[i]:g} kg includes the propellant)")
        ipath = "structure.stations.propellant_rotary_inertia"
        if self.propellant_rotary_inertia is None:
            spin = np.zeros(n)
            spin.setflags(write=False)
        else:
            spin = _array(ipath, self.propellant_rotary_inertia, length=n)
        for i, value in enumerate(spin):
            if value < 0.0:
                raise ConfigError(f"{ipath}[{i}]", value, "must be ≥ 0")
            if value > self.rotary_inertia[i]:
                raise ConfigError(f"{ipath}[{i}]", value,
                                  f"must be ≤ rotary_inertia[{i}] = {self.rotary_inertia[i]:g} "
                                  "kg·m² (which includes the propellant's)")
        object.__setattr__(self, "propellant_mass", propellant)
        object.__setattr__(self, "propellant_rotary_inertia", spin)

    @property
    def has_propellant(self) -> bool:
        """True when some station carries propellant that burns away."""
        return self.propellant_mass is not None and bool(np.any(self.propellant_mass > 0.0))

    @property
    def propellant_total(self) -> float:
        """Σ propellant_mass, kg (0 without propellant)."""
        return 0.0 if self.propellant_mass is None else float(np.sum(self.propellant_mass))

    def at_propellant_fraction(self, fraction: float,
                               field: str = "propellant_fraction") -> Structure:
        """The structure with ``fraction`` of its propellant left (1 full: this structure's
        masses; 0 burnt out): m_j − (1 − f)·p_j and J_j − (1 − f)·p_J,j, every station's
        propellant burning in the same proportion. The result keeps f·p_j as its own
        propellant. ConfigError naming ``field`` outside [0, 1]."""
        f = limits.PROPELLANT_FRACTION.check(field, fraction)
        if self.propellant_mass is None or self.propellant_rotary_inertia is None:
            return self
        # m − (1 − f)p rather than dry + f·p: exact at f = 1 (the file's masses) and at f = 0.
        burnt = 1.0 - f
        inertia = np.maximum(self.rotary_inertia - burnt * self.propellant_rotary_inertia, 0.0)
        return Structure(
            x=self.x, mass=self.mass - burnt * self.propellant_mass, rotary_inertia=inertia,
            flexural_rigidity=self.flexural_rigidity,
            propellant_mass=f * self.propellant_mass,
            # never above the station's own J, which round-off could otherwise pass by an ulp
            propellant_rotary_inertia=np.minimum(f * self.propellant_rotary_inertia, inertia))

    @property
    def burnt_out(self) -> Structure:
        """The structure with every propellant mass burnt (fraction 0)."""
        return self.at_propellant_fraction(0.0)

    @property
    def station_count(self) -> int:
        return int(self.x.size)

    @property
    def total_mass(self) -> float:
        """Σ m_j, kg."""
        return float(np.sum(self.mass))

    @property
    def centre_of_mass(self) -> float:
        """x_cg = Σ m_j x_j / Σ m_j, m from the nose tip."""
        return float(np.dot(self.mass, self.x) / self.total_mass)

    @property
    def pitch_inertia(self) -> float:
        """Pitch moment of inertia about the centre of mass, kg·m²: Σ m (x − x_cg)² + Σ J."""
        arm = self.x - self.centre_of_mass
        return float(np.dot(self.mass, arm * arm) + np.sum(self.rotary_inertia))

    @property
    def degrees_of_freedom(self) -> int:
        """2 per station with rotary inertia > 0, 1 where it is 0 (docs/conventions.md §2)."""
        return int(self.x.size + np.count_nonzero(self.rotary_inertia > 0.0))


@dataclass(frozen=True, eq=False)
class Propulsion:
    """How the propellant burns: ``burn_time`` (s, from ignition at t = 0, lift-off, to
    burn-out) and an optional schedule of the propellant fraction (1 full, 0 burnt out)
    against time: ``schedule_time`` (s, from 0 to burn_time, increasing) and
    ``schedule_fraction`` (from 1 to 0, never rising), linear between points. Without a
    schedule the fraction falls linearly (a constant mass flow). A trajectory's own
    propellant_fraction column, when it has one, is used instead (core.flight.trajectory)."""

    burn_time: float
    schedule_time: FloatArray | None = None
    schedule_fraction: FloatArray | None = None

    def __post_init__(self) -> None:
        burn = limits.BURN_TIME_S.check("propulsion.burn_time",
                                        checked_number("propulsion.burn_time", self.burn_time))
        object.__setattr__(self, "burn_time", burn)
        given = (self.schedule_time is not None, self.schedule_fraction is not None)
        if given == (False, False):
            return
        if not all(given):
            raise ConfigError("propulsion.schedule", "<incomplete>",
                              "needs both time and propellant_fraction")
        tpath, fpath = "propulsion.schedule.time", "propulsion.schedule.propellant_fraction"
        t = _array(tpath, self.schedule_time, most=limits.MAX_BURN_SCHEDULE_POINTS)
        f = _array(fpath, self.schedule_fraction, length=t.size)
        if t.size < 2:
            raise ConfigError(tpath, f"<list of {t.size}>", "needs ≥ 2 points")
        if t[0] != 0.0:
            raise ConfigError(f"{tpath}[0]", t[0], "must be 0 (ignition)")
        for i in range(1, t.size):
            if t[i] <= t[i - 1]:
                raise ConfigError(f"{tpath}[{i}]", t[i], "must be strictly increasing")
        last = t.size - 1
        if abs(t[last] - burn) > 1e-9 * burn:
            raise ConfigError(f"{tpath}[{last}]", t[last],
                              f"must end at propulsion.burn_time = {burn:g} s")
        _check_range(fpath, f, limits.Bound(0.0, 1.0))
        if f[0] != 1.0:
            raise ConfigError(f"{fpath}[0]", f[0], "must be 1 (full at ignition)")
        if f[last] != 0.0:
            raise ConfigError(f"{fpath}[{last}]", f[last], "must be 0 (burnt out at burn_time)")
        for i in range(1, f.size):
            if f[i] > f[i - 1]:
                raise ConfigError(f"{fpath}[{i}]", f[i],
                                  f"must not rise (propellant only burns; [{i - 1}] = "
                                  f"{f[i - 1]:g})")
        object.__setattr__(self, "schedule_time", t)
        object.__setattr__(self, "schedule_fraction", f)

    def propellant_fraction(self, time: ArrayLike) -> FloatArray:
        """The propellant fraction at flight time(s) ``time`` (s from ignition): 1 before
        ignition, 0 from burn_time on, the schedule (or a linear fall) between."""
        t = np.asarray(time, dtype=float)
        if self.schedule_time is None or self.schedule_fraction is None:
            return np.clip(1.0 - t / self.burn_time, 0.0, 1.0)
        return np.interp(t, self.schedule_time, self.schedule_fraction, left=1.0, right=0.0)

    @property
    def schedule_rule(self) -> str:
        """How the fraction falls, one line."""
        if self.schedule_time is None:
            return f"linear over the burn time {self.burn_time:g} s (constant mass flow)"
        return (f"the vehicle file's schedule ({self.schedule_time.size} points over "
                f"{self.burn_time:g} s)")


#: ISA sea-level speed of sound, m/s: √(1.4 × 287.053 J/(kg·K) × 288.15 K).
DEFAULT_SPEED_OF_SOUND_M_S = 340.294


@dataclass(frozen=True)
class Flight:
    """Flight condition: ``mach`` (free-stream Mach number, ≥ 0), ``alpha_deg`` (gust incidence
    α0, deg), ``reference_lambda`` (operating λ = q∞·A_ref, N, the margin's reference) and
    ``speed_of_sound`` (m/s, default ISA sea level), which with the Mach number gives the flight
    speed U∞ of the aerodynamic damping.

    The Mach number is only bounded here by :data:`launchdiv_ros.core.limits.MACH`: whether an
    aerodynamic method covers it is the methods' rule (core.aero.methods), applied where loads
    are computed and by ``launchdiv validate``."""

    mach: float
    alpha_deg: float
    reference_lambda: float
    speed_of_sound: float = DEFAULT_SPEED_OF_SOUND_M_S

    def __post_init__(self) -> None:
        checked_number("flight.mach", self.mach)
        limits.MACH.check("flight.mach", self.mach)
        check_alpha_deg("flight.alpha_deg", self.alpha_deg)
        checked_number("flight.reference_lambda", self.reference_lambda)
        limits.REFERENCE_LAMBDA_N.check("flight.reference_lambda", self.reference_lambda)
        checked_number("flight.speed_of_sound", self.speed_of_sound)
        limits.SPEED_OF_SOUND_M_S.check("flight.speed_of_sound", self.speed_of_sound)

    @property
    def speed(self) -> float:
        """Flight speed U∞ = M·a, m/s."""
        return float(self.mach) * float(self.speed_of_sound)


def check_alpha_deg(path: str, value: object) -> float:
    """Check a gust angle α0 (deg) named ``path``: finite, ≠ 0 and in limits.ALPHA_DEG
    (ConfigError); a ConfigWarning above limits.ALPHA_WARN_DEG, outside the small-angle range of
    the linear theory."""
    alpha = checked_number(path, value)
    if not limits.ALPHA_DEG.contains(alpha):
        raise ConfigError(path, value, f"|α| must be ≤ {limits.ALPHA_DEG.high:g}° (small-angle "
                                       "theory)")
    if abs(alpha) > limits.ALPHA_WARN_DEG:
        warnings.warn(f"{path} = {alpha:g}: above {limits.ALPHA_WARN_DEG:g}°, outside the "
                      "small-angle range of the linear theory", ConfigWarning, stacklevel=3)
    if alpha == 0.0:
        raise ConfigError(path, value, "must be ≠ 0 (the gust incidence drives the response)")
    return alpha


def _time_setting(path: str, value: object, bound: limits.Bound) -> float | str:
    """A time in s inside ``bound``, or ``auto`` (core.timing)."""
    if value == timing.AUTO:
        return timing.AUTO
    if isinstance(value, str):
        raise ConfigError(path, value, f"must be a number (s) or {timing.AUTO}")
    return bound.check(path, _positive(path, value))


@dataclass(frozen=True)
class Analysis:
    """Time stepping and sweep settings.

    ``time_step`` Δt (s); ``end_time`` (s, or ``auto``: 1.2 × compare_time) and
    ``compare_time`` t_compare (s ≤ end_time, or ``auto``: 1.105 first elastic periods, the
    paper's 15 ms on the paper's vehicle; core.timing), where Δφ is read; ``modes`` retained
    (rigid two included); ``lambda_values`` (N, increasing, > 0); ``alpha_study_deg`` (deg);
    ``aero_damping``: the plunge term −ẏ/U∞ in the local incidence (default false: the paper's
    model); ``aero_coupling``: ``strip`` (the paper's station loads, the default) or ``panel``
    (the panel solution of each mode's deformed shape, core.aero.coupling). A :class:`Vehicle`
    replaces ``auto`` by the numbers (its structure gives the first elastic period) and says
    why in ``compare_time_rule`` and ``end_time_rule``.
    """

    time_step: float = 0.001
    end_time: float | str = timing.AUTO
    compare_time: float | str = timing.AUTO
    modes: int = 9
    lambda_values: tuple[float, ...] = (8000.0, 8500.0, 9000.0)
    alpha_study_deg: tuple[float, ...] = (1.0, 2.0, 5.0)
    aero_damping: bool = False
    aero_coupling: str = AERO_COUPLINGS[0]
    compare_time_rule: str = ""
    end_time_rule: str = ""

    def __post_init__(self) -> None:
        step = _positive("analysis.time_step", self.time_step)
        limits.TIME_STEP_S.check("analysis.time_step", step)
        end = _time_setting("analysis.end_time", self.end_time, limits.END_TIME_S)
        compare = _time_setting("analysis.compare_time", self.compare_time,
                                limits.COMPARE_TIME_S)
        if isinstance(end, float):
            if step > end:
                raise ConfigError("analysis.time_step", self.time_step,
                                  f"must be ≤ end_time ({end:g} s)")
            limits.check_step_count(step, end)
            if isinstance(compare, float) and compare > end:
                raise ConfigError("analysis.compare_time", self.compare_time,
                                  f"must be ≤ end_time ({end:g} s)")
        object.__setattr__(self, "end_time", end)
        object.__setattr__(self, "compare_time", compare)
        for name, value in (("compare_time_rule", compare), ("end_time_rule", end)):
            if not getattr(self, name) and isinstance(value, float):
                object.__setattr__(self, name, timing.FIXED_RULE)
        if not isinstance(self.aero_damping, bool):
            raise ConfigError("analysis.aero_damping", self.aero_damping, "must be true or false")
        _choice("analysis.aero_coupling", self.aero_coupling, AERO_COUPLINGS)
        modes = checked_number("analysis.modes", self.modes, integer=True)
        if modes < 2:
            raise ConfigError("analysis.modes", self.modes, "must be ≥ 2 (the two rigid modes)")
        object.__setattr__(self, "modes", int(modes))
        lambdas = tuple(float(v) for v in _array("analysis.lambda_sweep", self.lambda_values,
                                                 most=limits.MAX_LAMBDA_VALUES))
        if not lambdas:
            raise ConfigError("analysis.lambda_sweep", "<empty>", "needs at least one λ")
        for i, value in enumerate(lambdas):
            if value <= 0.0:
                raise ConfigError(f"analysis.lambda_sweep[{i}]", value, "must be > 0")
            limits.LAMBDA_N.check(f"analysis.lambda_sweep[{i}]", value)
            if i and value <= lambdas[i - 1]:
                raise ConfigError(f"analysis.lambda_sweep[{i}]", value, "must be increasing")
        object.__setattr__(self, "lambda_values", lambdas)
        alphas = _array("analysis.alpha_study_deg", self.alpha_study_deg,
                        most=limits.MAX_ALPHA_STUDY_VALUES)
        for i, value in enumerate(alphas):
            check_alpha_deg(f"analysis.alpha_study_deg[{i}]", value)
        object.__setattr__(self, "alpha_study_deg", tuple(float(v) for v in alphas))

    @property
    def compare_time_auto(self) -> bool:
        """True when compare_time is (or was resolved from) ``auto``: it then follows the first
        elastic period of whatever structure is analysed (a burning vehicle's changes)."""
        return self.compare_time == timing.AUTO or self.compare_time_rule not in (
            "", timing.FIXED_RULE)

    @property
    def end_time_auto(self) -> bool:
        """True when end_time is (or was resolved from) ``auto`` (1.2 × compare_time)."""
        return self.end_time == timing.AUTO or self.end_time_rule not in ("", timing.FIXED_RULE)

    def settings(self) -> Analysis:
        """This analysis with ``auto`` put back where the file (or the caller) gave it, so
        that :meth:`resolve` can derive the times again for another structure."""
        return replace(self,
                       compare_time=timing.AUTO if self.compare_time_auto else self.compare_time,
                       end_time=timing.AUTO if self.end_time_auto else self.end_time,
                       compare_time_rule="" if self.compare_time_auto
                       else self.compare_time_rule,
                       end_time_rule="" if self.end_time_auto else self.end_time_rule)

    @property
    def resolved(self) -> bool:
        """True when both times are numbers (no ``auto`` left)."""
        return isinstance(self.compare_time, float) and isinstance(self.end_time, float)

    def resolve(self, structure: Structure) -> Analysis:
        """This analysis with ``auto`` times replaced by numbers from ``structure``'s first
        elastic period (core.timing); itself when nothing is auto."""
        if self.resolved:
            return self
        omega = (timing.first_elastic_frequency(structure)
                 if self.compare_time == timing.AUTO else None)
        found = timing.resolve_timing(self.compare_time, self.end_time, self.time_step, omega)
        return replace(self, compare_time=found.compare_time, end_time=found.end_time,
                       compare_time_rule=found.compare_time_rule,
                       end_time_rule=found.end_time_rule)


@dataclass(frozen=True, eq=False)
class Vehicle:
    """A complete, validated vehicle description (see ``docs/vehicle-config.md``).

    ``uncertainty``: the file's optional ``uncertainty`` section (core.uncertainty), what a
    Monte Carlo study draws; every other analysis ignores it."""

    name: str
    reference: Reference
    geometry: Geometry
    structure: Structure
    flight: Flight
    analysis: Analysis = field(default_factory=Analysis)
    source: str = ""
    propulsion: Propulsion | None = None
    uncertainty: UncertaintyModel | None = None

    def __post_init__(self) -> None:
        check_name("name", self.name)
        if self.propulsion is not None and not self.structure.has_propellant:
            raise ConfigError("propulsion", "<given>",
                              "needs structure.stations.propellant_mass > 0 somewhere (nothing "
                              "to burn)")
        length = self.geometry.length
        x = self.structure.x
        for i in (0, x.size - 1):
            if x[i] < 0.0 or x[i] > length + 1e-12:
                raise ConfigError(f"structure.stations.x[{i}]", x[i],
                                  f"must lie on the body [0, {length:g}] m")
        if self.analysis.modes > self.structure.degrees_of_freedom:
            raise ConfigError("analysis.modes", self.analysis.modes,
                              f"must be ≤ the {self.structure.degrees_of_freedom} degrees of "
                              "freedom of the structure")
        if self.analysis.aero_damping and self.flight.mach <= 0.0:
            raise ConfigError("analysis.aero_damping", True,
                              "needs flight.mach > 0 (the plunge term ẏ/U∞ divides by the "
                              "flight speed)")
        # `auto` times need the structure's first elastic period: solved here, once, so that
        # every reader of the analysis (commands, nodes, validate) sees the same numbers.
        object.__setattr__(self, "analysis", self.analysis.resolve(self.structure))

    @property
    def damping_speed(self) -> float | None:
        """U∞ (m/s) of the aerodynamic damping when analysis.aero_damping is on, else None."""
        return self.damping_speed_at(self.flight.mach)

    def damping_speed_at(self, mach: float) -> float | None:
        """U∞ = M·a (m/s) of the aerodynamic damping at the Mach number the loads were computed
        at, when analysis.aero_damping is on; else None."""
        if not self.analysis.aero_damping:
            return None
        return float(mach) * float(self.flight.speed_of_sound)

    def at_mach(self, mach: float) -> Vehicle:
        """This vehicle flying at ``mach`` (a command's --mach): the rest of the file unchanged,
        the margin's reference λ included; checked like flight.mach."""
        return replace(self, flight=replace(self.flight, mach=float(mach)))

    @property
    def slenderness(self) -> float:
        """Fineness ratio L/d_ref."""
        return self.geometry.length / self.reference.diameter

    def summary(self) -> dict[str, object]:
        """A JSON-ready summary (SI units, keys carry the unit)."""
        s = self.structure
        return {
            "name": self.name,
            "length_m": self.geometry.length,
            "reference_diameter_m": self.reference.diameter,
            "reference_area_m2": self.reference.area,
            "length_to_diameter": self.slenderness,
            "total_mass_kg": s.total_mass,
            "centre_of_mass_m": s.centre_of_mass,
            "pitch_inertia_kg_m2": s.pitch_inertia,
            "station_count": s.station_count,
            "degrees_of_freedom": s.degrees_of_freedom,
            "fins": 0 if self.geometry.fins is None else self.geometry.fins.count,
            "mach": self.flight.mach,
            "reference_lambda_N": self.flight.reference_lambda,
            "propellant_mass_kg": s.propellant_total,
            "burnt_out_mass_kg": s.burnt_out.total_mass,
            "burnt_out_centre_of_mass_m": s.burnt_out.centre_of_mass,
            "burn_time_s": None if self.propulsion is None else self.propulsion.burn_time,
            "stations": [
                {"x_m": float(s.x[i]), "mass_kg": float(s.mass[i]),
                 "rotary_inertia_kg_m2": float(s.rotary_inertia[i]),
                 "propellant_mass_kg": (0.0 if s.propellant_mass is None
                                        else float(s.propellant_mass[i])),
                 "flexural_rigidity_aft_N_m2": (float(s.flexural_rigidity[i])
                                                if i < s.x.size - 1 else None)}
                for i in range(s.station_count)
            ],
        }
