"""An airframe read from another tool, before it is a vehicle: what every importer builds.

An importer (:mod:`.openrocket`, :mod:`.rocketpy_rocket`) reads its format into an
:class:`Airframe`: the outer shells nose first (the nose, then tubes and conical transitions,
each with its wall, density and elastic modulus), at most one trapezoidal fin set, every mass
as a distributed or point piece (:mod:`.lumping`) and the notes on what it assumed or left
out. :func:`vehicle_mapping` turns it into the mapping of a vehicle file (the schema of
docs/vehicle-config.md), the masses lumped on N stations and the spans' EI from the shells.

Units: SI (m, kg, kg/m³, Pa, N·m²); angles in degrees where a name ends in ``_deg``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.geometry import nose_radius
from launchdiv_ros.core.io.lumping import (
    POSITION_TOLERANCE_M,
    Distributed,
    MassCheck,
    Piece,
    Stiffness,
    lump,
    span_rigidities,
)
from launchdiv_ros.core.vehicle import DEFAULT_SPEED_OF_SOUND_M_S

FloatArray = NDArray[np.float64]

#: ISA sea-level air density, kg/m³: with the speed of sound, the default λ_ref = q∞·A_ref.
SEA_LEVEL_DENSITY_KG_M3 = 1.225
#: The paper's gust incidence, deg: the default α0 of an imported vehicle (the verdict does not
#: depend on it: the response is linear in α0).
DEFAULT_ALPHA_DEG = 5.0
#: Stations of an imported vehicle unless told otherwise: twice the paper's ten, so that each
#: component of a model rocket (a nose, two tubes, a fin can) spans several.
DEFAULT_STATIONS = 20
#: The modes an imported vehicle retains (the default of the vehicle file), fewer when the
#: structure has fewer degrees of freedom.
DEFAULT_MODES = 9


@dataclass(frozen=True)
class Shell:
    """One piece of the outer airframe: the nose (``kind`` "nose", ``shape`` a nose shape of
    core.geometry) or a tube or conical transition ("section", linear radius). Fore end at
    ``x0`` (m from the nose tip), ``length`` m, radii m; ``wall`` the wall thickness normal to
    the surface (m), None for a solid part; ``density`` kg/m³; ``modulus`` E, Pa, of
    ``material``; ``modulus_source`` says where E comes from; ``rigidity`` an EI (N·m²) given
    instead (then the wall only gives the mass)."""

    name: str
    kind: str
    x0: float
    length: float
    fore_radius: float
    aft_radius: float
    wall: float | None
    density: float
    material: str
    modulus: float
    modulus_source: str = ""
    shape: str = "cone"
    rigidity: float | None = None  # EI given (N·m²) instead of E × the wall's second moment

    @property
    def x1(self) -> float:
        return self.x0 + self.length

    def radius(self, x: FloatArray) -> FloatArray:
        """Outer radius r_o(x), m (x absolute, clipped to the shell)."""
        local = np.clip(np.asarray(x, dtype=float) - self.x0, 0.0, self.length)
        if self.kind == "nose":
            return nose_radius(self.shape, self.length, self.aft_radius, local)
        return self.fore_radius + (self.aft_radius - self.fore_radius) * local / self.length

    def inner_radius(self, x: FloatArray) -> FloatArray:
        """r_i(x), m: the wall measured normal to the surface is t·√(1 + r_o′²) radially
        (OpenRocket's convention), and the section is solid where that fills it."""
        r = self.radius(x)
        if self.wall is None:
            return np.zeros_like(r)
        # a central difference: 1e-5 of the length keeps its round-off noise (≈ 1e-16 r/step)
        # far below the quadrature's resolution, and its truncation error (≈ step² r‴) smooth
        step = 1e-5 * self.length
        xs = np.asarray(x, dtype=float)
        lo = np.clip(xs - step, self.x0, self.x1)
        hi = np.clip(xs + step, self.x0, self.x1)
        slope = (self.radius(hi) - self.radius(lo)) / np.maximum(hi - lo, 1e-300)
        return np.maximum(r - self.wall * np.sqrt(1.0 + slope * slope), 0.0)

    def _section(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        r, ri = self.radius(x), self.inner_radius(x)
        inside = (np.asarray(x) >= self.x0) & (np.asarray(x) <= self.x1)
        return np.where(inside, r, 0.0), np.where(inside, ri, 0.0)

    def area(self, x: FloatArray) -> FloatArray:
        """Wall cross-section π(r_o² − r_i²), m²."""
        r, ri = self._section(x)
        return math.pi * (r * r - ri * ri)

    def second_moment(self, x: FloatArray) -> FloatArray:
        """Second moment of area about a diameter, π(r_o⁴ − r_i⁴)/4, m⁴."""
        r, ri = self._section(x)
        return math.pi * (r**4 - ri**4) / 4.0

    def bending_rigidity(self, x: FloatArray) -> FloatArray:
        """EI(x), N·m²: the given rigidity, else E × the wall's second moment (0 outside)."""
        if self.rigidity is None:
            return self.modulus * self.second_moment(x)
        inside = (np.asarray(x) >= self.x0) & (np.asarray(x) <= self.x1)
        return np.where(inside, self.rigidity, 0.0)

    def filling_points(self) -> tuple[float, ...]:
        """Where the wall starts or stops filling the section (a kink of the profiles)."""
        if self.wall is None:
            return ()
        xs = np.linspace(self.x0, self.x1, 257)
        solid = self.inner_radius(xs) <= 0.0
        found = []
        for k in np.flatnonzero(solid[:-1] != solid[1:]):
            a, b = float(xs[k]), float(xs[k + 1])
            for _ in range(80):  # bisection on "the section is solid"
                mid = 0.5 * (a + b)
                if (self.inner_radius(np.array([mid]))[0] <= 0.0) == solid[k]:
                    a = mid
                else:
                    b = mid
            found.append(0.5 * (a + b))
        return tuple(found)

    def mass_piece(self) -> Distributed:
        """The shell's own mass: ρ·area per length, ρ·second moment as section inertia."""
        rho = self.density
        return Distributed(self.name, self.x0, self.x1, lambda x: rho * self.area(x),
                           lambda x: rho * self.second_moment(x), self.filling_points())

    def mass(self) -> float:
        from launchdiv_ros.core.io.lumping import moments

        return moments(self.mass_piece()).mass


@dataclass(frozen=True)
class FinSpec:
    """A trapezoidal fin set in the vehicle file's terms (m, deg; docs/vehicle-config.md)."""

    name: str
    count: int
    root_chord: float
    tip_chord: float
    span: float
    sweep_length: float
    root_leading_edge_x: float
    thickness: float
    roll_deg: float = 0.0


@dataclass(frozen=True)
class Airframe:
    """Everything a vehicle file needs from an imported design but the flight condition.

    ``shells`` nose first and contiguous; ``masses`` every mass of the design (the shells' own
    included, overrides applied); ``reference_diameter`` d_ref, m; ``notes`` one line each on
    what was assumed or left out; ``source`` names the design for the file's header."""

    name: str
    source: str
    shells: tuple[Shell, ...]
    masses: tuple[Piece, ...]
    reference_diameter: float
    fins: FinSpec | None = None
    notes: tuple[str, ...] = ()

    @property
    def length(self) -> float:
        return self.shells[-1].x1

    def stiffness(self) -> Stiffness:
        """EI(x) of the outer shells, N·m² (each shell on [x0, x1); the last includes its end)."""
        shells = self.shells
        end = self.length

        def rigidity(x: FloatArray) -> FloatArray:
            xs = np.asarray(x, dtype=float)
            out = np.zeros_like(xs)
            for shell in shells:
                inside = (xs >= shell.x0) & ((xs < shell.x1) | (shell.x1 >= end))
                out = out + np.where(inside, shell.bending_rigidity(xs), 0.0)
            return out

        breaks = sorted({p for s in shells for p in (s.x0, s.x1, *s.filling_points())})
        return Stiffness(rigidity, tuple(breaks))


@dataclass(frozen=True)
class FlightChoice:
    """The flight condition of an imported vehicle: ``mach``, ``alpha_deg`` (deg) and
    ``reference_lambda`` (N); a None is filled by :func:`resolve_flight` and noted."""

    mach: float | None = None
    alpha_deg: float | None = None
    reference_lambda: float | None = None


def sea_level_lambda(mach: float, reference_area: float) -> float:
    """λ = q∞·A_ref (N) at ``mach`` in ISA sea-level air (ρ = 1.225 kg/m³, a = 340.294 m/s)
    on ``reference_area`` m²."""
    speed = mach * DEFAULT_SPEED_OF_SOUND_M_S
    return 0.5 * SEA_LEVEL_DENSITY_KG_M3 * speed * speed * reference_area


def resolve_flight(choice: FlightChoice, reference_area: float, mach_default: float | None,
                   mach_origin: str) -> tuple[dict[str, float], list[str]]:
    """The vehicle file's ``flight`` mapping and a note for each number that was not given:
    the Mach number ``mach_default`` (from ``mach_origin``), α0 = DEFAULT_ALPHA_DEG, λ_ref at
    sea level."""
    notes = []
    mach = choice.mach
    if mach is None:
        if mach_default is None:
            raise InputError("flight.mach: the design gives no Mach number; give --mach (the "
                             "Mach number of the flight condition to study)")
        mach = mach_default
        notes.append(f"flight.mach = {mach:g}: {mach_origin}")
    alpha = choice.alpha_deg
    if alpha is None:
        alpha = DEFAULT_ALPHA_DEG
        notes.append(f"flight.alpha_deg = {alpha:g}: the paper's gust incidence (the verdict "
                     "does not depend on it)")
    reference = choice.reference_lambda
    if reference is None:
        if not mach > 0.0:
            raise InputError("flight.reference_lambda: at Mach 0 there is no dynamic pressure; "
                             "give --reference-lambda (N)")
        reference = sea_level_lambda(mach, reference_area)
        notes.append(f"flight.reference_lambda = {reference:.6g} N: q∞·A_ref at Mach {mach:g} "
                     f"in ISA sea-level air (ρ = {SEA_LEVEL_DENSITY_KG_M3} kg/m³, a = "
                     f"{DEFAULT_SPEED_OF_SOUND_M_S} m/s)")
    return {"mach": float(mach), "alpha_deg": float(alpha),
            "reference_lambda": float(reference)}, notes


@dataclass(frozen=True)
class Mapped:
    """A vehicle file's mapping built from an airframe, the notes behind it and the check of
    the lumped masses against the continuous ones."""

    mapping: dict[str, Any]
    notes: tuple[str, ...]
    check: MassCheck
    segments: tuple[tuple[str, ...], ...] = field(default=())


def _geometry(airframe: Airframe) -> dict[str, Any]:
    nose, *sections = airframe.shells
    geometry: dict[str, Any] = {
        "nose": {"shape": nose.shape, "length": nose.length,
                 "diameter": 2.0 * nose.aft_radius},
        "sections": [{"length": s.length, "aft_diameter": 2.0 * s.aft_radius}
                     for s in sections],
        "base": "closed" if airframe.shells[-1].aft_radius == 0.0 else "flat",
    }
    if airframe.fins is not None:
        f = airframe.fins
        geometry["fins"] = {"count": f.count, "root_chord": f.root_chord,
                            "tip_chord": f.tip_chord, "span": f.span,
                            "sweep_length": f.sweep_length,
                            "root_leading_edge_x": f.root_leading_edge_x,
                            "thickness": f.thickness, "roll_deg": f.roll_deg}
    return geometry


def check_shells(shells: tuple[Shell, ...]) -> None:
    """The outline the vehicle file can hold: a nose at x = 0, then sections end to end, each
    starting at the radius the previous one ends (InputError naming both components)."""
    if not shells or shells[0].kind != "nose":
        raise InputError("the airframe must start with a nose cone at the tip")
    if abs(shells[0].x0) > POSITION_TOLERANCE_M:
        raise InputError(f"nose cone {shells[0].name!r} starts at x = {shells[0].x0:g} m, not at "
                         "the tip (x = 0)")
    for before, after in itertools.pairwise(shells):
        if after.kind == "nose":
            raise InputError(f"nose cone {after.name!r}: only the first body component may be "
                             "a nose cone")
        if abs(after.x0 - before.x1) > POSITION_TOLERANCE_M:
            kind = "a gap" if after.x0 > before.x1 else "an overlap"
            raise InputError(f"{after.name!r} starts at x = {after.x0:.6g} m but {before.name!r} "
                             f"ends at {before.x1:.6g} m: {kind} in the outer airframe")
        if abs(after.fore_radius - before.aft_radius) > POSITION_TOLERANCE_M:
            raise InputError(f"{after.name!r} starts at radius {after.fore_radius:.6g} m but "
                             f"{before.name!r} ends at {before.aft_radius:.6g} m: a step in the "
                             "outline cannot be mapped (join them with a transition)")
        if before.aft_radius == 0.0:
            raise InputError(f"{after.name!r} follows {before.name!r}, which closes the body "
                             "on the axis")


def vehicle_mapping(airframe: Airframe, stations: int, flight: dict[str, float],
                    lambda_values: list[float], notes: list[str] | None = None,
                    time_step: float | None = None) -> Mapped:
    """The vehicle file's mapping of ``airframe``: geometry from the shells and the fins, the
    masses lumped on ``stations`` stations (:func:`.lumping.lump`), each span's EI from the
    shells (:func:`.lumping.span_rigidities`), ``flight`` (see :func:`resolve_flight`), the
    λ sweep ``lambda_values`` (N) and ``time_step`` (s, None: the file's default); compare and
    end times ``auto``. InputError on any rule."""
    if not 2 <= stations <= limits.MAX_STATIONS:
        raise InputError(f"--stations = {stations}: must be in [2, {limits.MAX_STATIONS}]")
    check_shells(airframe.shells)
    lumped = lump(airframe.masses, airframe.length, stations)
    rigidity = span_rigidities(airframe.stiffness(), lumped.x)
    structure = {
        "stations": {"x": lumped.x.tolist(), "mass": lumped.mass.tolist(),
                     "rotary_inertia": lumped.rotary_inertia.tolist()},
        "flexural_rigidity": rigidity.tolist(),
    }
    dof = stations + int(np.count_nonzero(lumped.rotary_inertia > 0.0))
    mapping: dict[str, Any] = {
        "name": airframe.name,
        "reference": {"diameter": airframe.reference_diameter},
        "geometry": _geometry(airframe),
        "structure": structure,
        "flight": dict(flight),
        "analysis": {"modes": min(DEFAULT_MODES, dof), "lambda_sweep": list(lambda_values)},
    }
    if time_step is not None:
        mapping["analysis"] = {"time_step": time_step, **mapping["analysis"]}
    return Mapped(mapping, (*airframe.notes, *(notes or [])), lumped.check, lumped.names)
