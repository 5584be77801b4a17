"""From distributed masses and a bending stiffness along the axis to the lumped structure.

Conventions (docs/conventions.md §1–2): x from the nose tip aft, m; masses kg, rotary inertias
kg·m² about a transverse axis (a diameter), rigidities N·m².

**How a mass is split between stations.** The body [0, L] is cut into N segments of equal
length (the first and the last reach past the ends when a mass lies outside the body, a fin tip
swept behind the base say). Station j takes exactly the mass of every piece that lies in its
segment (each piece's mass split by the overlap of its length with each segment, its line
density integrated over the overlap), and sits at the centre of mass of that segment's mass.
Its rotary inertia is that segment's: the pieces' own section inertia (a ring's ∫ ρπ(r_o⁴ −
r_i⁴)/4 dx) plus m (x − x_j)² of everything in it. So the lumped model has the continuous
total mass, centre of mass and pitch inertia about the centre of mass (the cross terms vanish
because each station is at its segment's centroid); :class:`MassCheck` compares both.

**Spans.** The massless span between stations j and j + 1 has the stiffness of the airframe
between them in series: 1/EI_j = (1/l_j) ∫ dx / EI(x), the harmonic mean, which keeps the span's
rotation under a uniform moment (a stiff tube beside a soft one bends as the soft one allows).

The integrals are composite Gauss–Legendre rules split at every piece's breakpoints: exact for
the uniform pieces (tubes, rings, masses), converged to round-off on the curved ones (a shell's
breakpoints include where its wall fills the section, so no rule straddles a kink).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError

FloatArray = NDArray[np.float64]
Profile = Callable[[FloatArray], FloatArray]

# Gauss–Legendre nodes and weights on [-1, 1] and the panels each interval is cut into.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(16)
PANELS = 8
# Two positions closer than this (m) are one: OpenRocket itself snaps offsets below 1 µm to 0.
POSITION_TOLERANCE_M = 1e-6


def _uniform(value: float) -> Profile:
    return lambda x: np.full(np.shape(x), float(value))


@dataclass(frozen=True)
class Distributed:
    """A mass spread along [x0, x1] (m, x1 > x0): ``line_density(x)`` kg/m and
    ``section_inertia(x)`` kg·m²/m (the inertia of a thin slice about a transverse axis through
    the vehicle axis, per unit length), both of the absolute x before ``shift``; ``breaks``
    where they are not smooth. ``scale`` multiplies both (a mass override), ``shift`` moves the
    whole piece aft (a centre-of-mass override). ``name`` says which component it is."""

    name: str
    x0: float
    x1: float
    line_density: Profile
    section_inertia: Profile
    breaks: tuple[float, ...] = ()
    scale: float = 1.0
    shift: float = 0.0

    @property
    def start(self) -> float:
        return self.x0 + self.shift

    @property
    def end(self) -> float:
        return self.x1 + self.shift

    def points(self) -> tuple[float, ...]:
        """Where the piece starts, ends and is not smooth (absolute, m)."""
        inner = tuple(b + self.shift for b in self.breaks if self.x0 < b < self.x1)
        return (self.start, *inner, self.end)

    def density(self, x: FloatArray) -> FloatArray:
        return self.scale * self.line_density(x - self.shift)

    def inertia(self, x: FloatArray) -> FloatArray:
        return self.scale * self.section_inertia(x - self.shift)

    def scaled(self, factor: float) -> Distributed:
        return replace(self, scale=self.scale * factor)

    def shifted(self, dx: float) -> Distributed:
        return replace(self, shift=self.shift + dx)


@dataclass(frozen=True)
class PointMass:
    """A mass (kg) at x (m) with its own rotary inertia about its centre (kg·m²)."""

    name: str
    x: float
    mass: float
    own_inertia: float = 0.0
    scale: float = 1.0

    @property
    def start(self) -> float:
        return self.x

    @property
    def end(self) -> float:
        return self.x

    def scaled(self, factor: float) -> PointMass:
        return replace(self, scale=self.scale * factor)

    def shifted(self, dx: float) -> PointMass:
        return replace(self, x=self.x + dx)


Piece = Distributed | PointMass


def uniform(name: str, x0: float, length: float, mass_per_length: float,
            inertia_per_length: float) -> Piece:
    """A uniform piece: ``mass_per_length`` kg/m and ``inertia_per_length`` kg·m²/m over
    [x0, x0 + length]; a point mass (its own inertia 0) when the length is 0."""
    if length <= 0.0:
        return PointMass(name, x0, mass_per_length * max(length, 0.0), 0.0)
    return Distributed(name, x0, x0 + length, _uniform(mass_per_length),
                       _uniform(inertia_per_length))


def quadrature(points: Sequence[float]) -> tuple[FloatArray, FloatArray]:
    """Nodes and weights of the composite rule over [points[0], points[-1]], split at every
    point."""
    edges = np.unique(np.asarray(points, dtype=float))
    xs, ws = [], []
    for a, b in itertools.pairwise(edges):
        if b <= a:
            continue
        cuts = np.linspace(a, b, PANELS + 1)
        half = 0.5 * np.diff(cuts)
        mid = 0.5 * (cuts[:-1] + cuts[1:])
        xs.append((mid[:, None] + half[:, None] * _NODES[None, :]).ravel())
        ws.append((half[:, None] * _WEIGHTS[None, :]).ravel())
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ws)


@dataclass(frozen=True)
class Moments:
    """Mass (kg), first moment Σ m x (kg·m), second moment Σ m x² (kg·m²) about x = 0 and the
    pieces' own section inertia (kg·m²) of a set of masses."""

    mass: float = 0.0
    first: float = 0.0
    second: float = 0.0
    own: float = 0.0

    def __add__(self, other: Moments) -> Moments:
        return Moments(self.mass + other.mass, self.first + other.first,
                       self.second + other.second, self.own + other.own)

    @property
    def centre(self) -> float:
        """Centre of mass, m (nan for no mass)."""
        return self.first / self.mass if self.mass > 0.0 else math.nan

    @property
    def inertia_about_centre(self) -> float:
        """Σ m (x − x_cg)² + own, kg·m²."""
        if self.mass <= 0.0:
            return 0.0
        return self.second - self.first**2 / self.mass + self.own


def moments(piece: Piece, lo: float = -math.inf, hi: float = math.inf) -> Moments:
    """The moments of the part of ``piece`` in [lo, hi) (m); a point mass counts where
    lo ≤ x < hi."""
    if isinstance(piece, PointMass):
        if not lo <= piece.x < hi:
            return Moments()
        m = piece.mass * piece.scale
        return Moments(m, m * piece.x, m * piece.x**2, piece.own_inertia * piece.scale)
    a, b = max(lo, piece.start), min(hi, piece.end)
    if b <= a:
        return Moments()
    points = [a, *(p for p in piece.points() if a < p < b), b]
    x, w = quadrature(points)
    mu = piece.density(x)
    return Moments(float(w @ mu), float(w @ (mu * x)), float(w @ (mu * x * x)),
                   float(w @ piece.inertia(x)))


def total(pieces: Sequence[Piece]) -> Moments:
    """The moments of every piece, each integrated over its whole extent."""
    out = Moments()
    for piece in pieces:
        out = out + moments(piece)
    return out


@dataclass(frozen=True)
class MassCheck:
    """The continuous model against the lumped one: mass (kg), centre of mass (m) and pitch
    inertia about it (kg·m²) of each, and the largest relative difference."""

    mass_kg: float
    lumped_mass_kg: float
    centre_of_mass_m: float
    lumped_centre_of_mass_m: float
    pitch_inertia_kg_m2: float
    lumped_pitch_inertia_kg_m2: float

    @property
    def worst_relative_difference(self) -> float:
        pairs = ((self.mass_kg, self.lumped_mass_kg),
                 (self.centre_of_mass_m, self.lumped_centre_of_mass_m),
                 (self.pitch_inertia_kg_m2, self.lumped_pitch_inertia_kg_m2))
        return max(abs(a - b) / max(abs(a), 1e-300) for a, b in pairs)


#: The lumped and continuous totals must agree to this (relative): only quadrature round-off
#: may separate them; more is a bug in the split, and the import stops.
TOTALS_RTOL = 1e-8


@dataclass(frozen=True, eq=False)
class Lumped:
    """The lumped stations: ``x`` (m), ``mass`` (kg), ``rotary_inertia`` (kg·m²), the segment
    ``edges`` (m, N + 1 values; the first and last may reach past the body) and the check."""

    x: FloatArray
    mass: FloatArray
    rotary_inertia: FloatArray
    edges: FloatArray
    check: MassCheck
    names: tuple[tuple[str, ...], ...] = field(default=())  # the pieces in each segment


def lump(pieces: Sequence[Piece], length: float, stations: int) -> Lumped:
    """Lump ``pieces`` on ``stations`` stations over a body of ``length`` m (see the module
    docstring). InputError when a segment holds no mass, when a station would fall off the body
    [0, L] (mass far outside it) or when the totals disagree."""
    if stations < 2:
        raise InputError(f"stations = {stations}: needs at least 2")
    if not pieces:
        raise InputError("the vehicle has no mass")
    edges = np.linspace(0.0, length, stations + 1)
    lo = np.concatenate([[-math.inf], edges[1:-1]])
    hi = np.concatenate([edges[1:-1], [math.inf]])
    x = np.zeros(stations)
    mass = np.zeros(stations)
    inertia = np.zeros(stations)
    names: list[tuple[str, ...]] = []
    for j in range(stations):
        parts = [(piece, moments(piece, lo[j], hi[j])) for piece in pieces]
        held = Moments()
        for _, m in parts:
            held = held + m
        if not held.mass > 0.0:
            raise InputError(f"station segment {j} ([{edges[j]:.6g}, {edges[j + 1]:.6g}] m) "
                             f"holds no mass: use fewer stations")
        x[j] = held.centre
        mass[j] = held.mass
        inertia[j] = max(held.inertia_about_centre, 0.0)
        names.append(tuple(dict.fromkeys(p.name for p, m in parts if m.mass > 0.0)))
    for j in (0, stations - 1):
        if x[j] < -POSITION_TOLERANCE_M or x[j] > length + POSITION_TOLERANCE_M:
            raise InputError(f"station {j} would sit at x = {x[j]:.6g} m, off the body [0, "
                             f"{length:.6g}] m: too much mass lies outside the body "
                             f"({', '.join(names[j])})")
    x = np.clip(x, 0.0, length)
    whole = total(pieces)
    lumped_first = float(mass @ x)
    lumped_cg = lumped_first / float(mass.sum())
    lumped_pitch = float(mass @ (x - lumped_cg) ** 2 + inertia.sum())
    check = MassCheck(whole.mass, float(mass.sum()), whole.centre, lumped_cg,
                      whole.inertia_about_centre, lumped_pitch)
    if check.worst_relative_difference > TOTALS_RTOL:
        raise InputError(f"the lumped stations do not keep the totals (mass {check.mass_kg:.9g}"
                         f" vs {check.lumped_mass_kg:.9g} kg, centre of mass "
                         f"{check.centre_of_mass_m:.9g} vs {check.lumped_centre_of_mass_m:.9g} m,"
                         f" pitch inertia {check.pitch_inertia_kg_m2:.9g} vs "
                         f"{check.lumped_pitch_inertia_kg_m2:.9g} kg·m²)")
    return Lumped(x, mass, inertia, edges, check, tuple(names))


@dataclass(frozen=True)
class Stiffness:
    """EI(x) (N·m²) along the axis: ``rigidity(x)`` and the points where it is not smooth."""

    rigidity: Profile
    breaks: tuple[float, ...]


def span_rigidities(stiffness: Stiffness, x: FloatArray) -> FloatArray:
    """EI (N·m²) of each span x_j … x_{j+1}: the harmonic mean of EI(x) over it. InputError
    when some stretch of a span carries no bending (EI = 0)."""
    out = np.zeros(x.size - 1)
    for j in range(x.size - 1):
        a, b = float(x[j]), float(x[j + 1])
        nodes, weights = quadrature([a, *(p for p in stiffness.breaks if a < p < b), b])
        ei = stiffness.rigidity(nodes)
        if np.any(ei <= 0.0):
            where = float(nodes[np.argmax(ei <= 0.0)])
            raise InputError(f"no airframe shell carries bending at x = {where:.6g} m (between "
                             f"stations {j} and {j + 1}): the outer shell must be continuous "
                             "with a wall > 0")
        out[j] = (b - a) / float(weights @ (1.0 / ei))
    return out
