"""The live margin: λ_div of a computed flight envelope at a telemetered flight condition.

A flight-margin monitor receives (flight time t, Mach number M, dynamic pressure q) and holds an
envelope table computed before flight (:func:`envelope_table` of a
:class:`launchdiv_ros.core.envelope.Envelope`). It answers with :func:`live_margin`:

- λ = q·A_ref from the **telemetered** q (the quantity that moves fastest and that the vehicle
  actually flies at);
- λ_div interpolated linearly **in flight time** between the two envelope points around t.

Why time and not (Mach, propellant fraction): λ_div is a function of M, the propellant fraction
f and, with the aerodynamic damping, the speed. Telemetry carries no propellant fraction; on the
plan f is known only as a function of time (the burn schedule). The envelope points lie on one
curve through (M, f) space (the planned ascent), not on a grid, so they can be interpolated along
that curve, whose parameter is t, and in no two-variable sense. The monitor reports the plan's
Mach number at t beside the telemetered one, so a flight that leaves its plan shows it, and a
telemetered Mach number no aerodynamic method covers is never given a margin, whatever the plan
says there.

Not a number, said why: a bracket holding a point the envelope did not compute (the transonic
band), a telemetered Mach number in the transonic band, a time outside the envelope's points,
q = 0 (λ = 0), no instability found up to the envelope's search limit. Units SI; λ in N;
margins as fractions, λ_div/λ − 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError

if TYPE_CHECKING:
    from launchdiv_ros.core.envelope import Envelope

FloatArray = NDArray[np.float64]

#: The columns of an envelope table, in order (the message layout's second dim label).
TABLE_FIELDS: tuple[str, ...] = (
    "time_s", "mach", "dynamic_pressure_pa", "propellant_fraction", "lambda_N",
    "lambda_boundary_N", "lambda_div_criterion_N", "transonic", "reference_area_m2")
#: λ_div value of a point where none is known (not computed, or no instability found up to the
#: envelope's search limit): a finite marker, every λ_div being ≥ 0.
NONE_MARKER = -1.0

# The states of a live margin (the status's "state" key).
STATE_MARGIN = "margin"  # a margin was computed
STATE_TRANSONIC = "transonic"  # no aerodynamic method at the plan's bracket or the telemetry's M
STATE_OUTSIDE = "outside_envelope"  # t before the first or after the last envelope point
STATE_UNLOADED = "unloaded"  # q = 0: λ = 0, the margin is unbounded
STATE_NO_DIVERGENCE = "no_divergence_found"  # no boundary up to the envelope's search limit


@dataclass(frozen=True, eq=False)
class EnvelopeTable:
    """The envelope as the monitor needs it: one row per evaluated flight time, time increasing.

    Attributes (all (n,)): time_s (s), mach, dynamic_pressure_pa (Pa), propellant_fraction
    (1 full … 0 burnt out), lambda_N (N, q·A_ref on the plan), lambda_boundary_N and
    lambda_criterion_N (N; NaN where none is known), transonic (bool: not computed);
    reference_area_m2: A_ref (m²).
    """

    time_s: FloatArray
    mach: FloatArray
    dynamic_pressure_pa: FloatArray
    propellant_fraction: FloatArray
    lambda_N: FloatArray  # noqa: N815
    lambda_boundary_N: FloatArray  # noqa: N815
    lambda_criterion_N: FloatArray  # noqa: N815
    transonic: NDArray[np.bool_]
    reference_area_m2: float

    @property
    def size(self) -> int:
        return int(self.time_s.size)

    def to_array(self) -> FloatArray:
        """(n, len(TABLE_FIELDS)) row-major, NaN λ_div as NONE_MARKER (finite throughout)."""
        def marked(values: FloatArray) -> FloatArray:
            return np.where(np.isnan(values), NONE_MARKER, values)

        return np.column_stack((
            self.time_s, self.mach, self.dynamic_pressure_pa, self.propellant_fraction,
            self.lambda_N, marked(self.lambda_boundary_N), marked(self.lambda_criterion_N),
            self.transonic.astype(float), np.full(self.size, self.reference_area_m2)))

    @classmethod
    def from_array(cls, table: Any, where: str = "envelope") -> EnvelopeTable:
        """The inverse of :meth:`to_array`; InputError naming the column and row on a rule
        broken (time strictly increasing, M ≥ 0, q ≥ 0, f in [0, 1], λ_div ≥ 0 or the marker,
        transonic 0 or 1, one positive A_ref)."""
        data = np.asarray(table, dtype=float)
        if data.ndim != 2 or data.shape[1] != len(TABLE_FIELDS) or data.shape[0] < 2:
            raise InputError(f"{where}: shape {data.shape}: must be (n ≥ 2, "
                             f"{len(TABLE_FIELDS)}) ({','.join(TABLE_FIELDS)})")
        if not np.all(np.isfinite(data)):
            raise InputError(f"{where}: every value must be finite")
        columns = dict(zip(TABLE_FIELDS, data.T, strict=True))

        def refuse(name: str, rows: NDArray[np.bool_], rule: str) -> None:
            if np.any(rows):
                i = int(np.flatnonzero(rows)[0])
                raise InputError(f"{where} row {i}, {name} = {columns[name][i]:g}: {rule}")

        refuse("time_s", np.r_[False, np.diff(columns["time_s"]) <= 0.0],
               "must be strictly increasing")
        refuse("mach", columns["mach"] < 0.0, "must be >= 0")
        refuse("dynamic_pressure_pa", columns["dynamic_pressure_pa"] < 0.0, "must be >= 0 Pa")
        fraction = columns["propellant_fraction"]
        refuse("propellant_fraction", (fraction < 0.0) | (fraction > 1.0), "must be in [0, 1]")
        for name in ("lambda_boundary_N", "lambda_div_criterion_N"):
            value = columns[name]
            refuse(name, (value < 0.0) & (value != NONE_MARKER),
                   f"must be >= 0 N or {NONE_MARKER:g} (none)")
        flag = columns["transonic"]
        refuse("transonic", (flag != 0.0) & (flag != 1.0), "must be 0 or 1")
        area = columns["reference_area_m2"]
        refuse("reference_area_m2", (area <= 0.0) | (area != area[0]),
               "must be > 0 m² and the same on every row")

        def unmarked(values: FloatArray) -> FloatArray:
            return np.where(values == NONE_MARKER, np.nan, values)

        return cls(columns["time_s"], columns["mach"], columns["dynamic_pressure_pa"],
                   fraction, columns["lambda_N"], unmarked(columns["lambda_boundary_N"]),
                   unmarked(columns["lambda_div_criterion_N"]), flag == 1.0, float(area[0]))


def envelope_table(envelope: Envelope) -> EnvelopeTable:
    """The table of an envelope's evaluated points (those with a flight time, in time order)."""
    points = sorted((p for p in envelope.points if p.time_s is not None),
                    key=lambda p: p.time_s)  # type: ignore[arg-type,return-value]

    def known(values: Sequence[float | None]) -> FloatArray:
        return np.array([math.nan if v is None else float(v) for v in values])

    return EnvelopeTable(
        time_s=np.array([p.time_s for p in points], dtype=float),
        mach=np.array([p.mach for p in points]),
        dynamic_pressure_pa=np.array([p.dynamic_pressure_pa for p in points]),
        propellant_fraction=np.array([p.propellant_fraction for p in points]),
        lambda_N=np.array([p.lambda_N for p in points]),
        lambda_boundary_N=known([p.result.lambda_boundary_N for p in points]),
        lambda_criterion_N=known([p.result.lambda_criterion_N for p in points]),
        transonic=np.array([p.transonic for p in points], dtype=bool),
        reference_area_m2=float(envelope.vehicle.reference.area))


def check_condition(time_s: float, mach: float, dynamic_pressure_pa: float) -> None:
    """A telemetered flight condition against its rules (finite; t ≥ 0 s; M and q as a
    trajectory row: limits.MACH, q ≥ 0 Pa); InputError naming the field, value and rule."""
    for name, value, bound in (("flight_time_s", time_s, limits.TRAJECTORY_TIME_S),
                               ("mach", mach, limits.MACH),
                               ("dynamic_pressure_pa", dynamic_pressure_pa,
                                limits.DYNAMIC_PRESSURE_PA)):
        number = float(value)
        if not bound.contains(number):
            raise InputError(f"{name} = {number!r}: {bound.rule}")


@dataclass(frozen=True)
class LiveMargin:
    """The margin at one telemetered condition.

    Attributes:
        time_s (s), mach, dynamic_pressure_pa (Pa): the telemetry. lambda_N: q·A_ref, N.
        state: STATE_MARGIN or why there is no margin (the STATE_* constants); reason: one line.
        lambda_div_N: the exact boundary's λ_div interpolated at t (N), or None.
        lambda_div_criterion_N: the slope criterion's (N), or None.
        margin: λ_div/λ − 1 on the boundary (a fraction), or None; margin_criterion likewise.
        mach_planned: the plan's Mach number at t (None outside the envelope).
        propellant_fraction: the plan's at t (None outside).
    """

    time_s: float
    mach: float
    dynamic_pressure_pa: float
    lambda_N: float  # noqa: N815
    state: str
    reason: str
    lambda_div_N: float | None = None  # noqa: N815
    lambda_div_criterion_N: float | None = None  # noqa: N815
    margin: float | None = None
    margin_criterion: float | None = None
    mach_planned: float | None = None
    propellant_fraction: float | None = None

    def below(self, threshold: float) -> bool:
        """True when there is a margin and it is below ``threshold`` (a fraction)."""
        return self.margin is not None and self.margin < threshold


def _at(values: FloatArray, k: int, w: float) -> float:
    """values linear between rows k and k + 1 with weight w on k + 1 (w = 0: row k exactly)."""
    if w == 0.0:
        return float(values[k])
    return float((1.0 - w) * values[k] + w * values[k + 1])


def _margin(lambda_div: float | None, lam: float) -> float | None:
    return None if lambda_div is None or not lam > 0.0 else lambda_div / lam - 1.0


def live_margin(table: EnvelopeTable, time_s: float, mach: float,
                dynamic_pressure_pa: float) -> LiveMargin:
    """λ_div of ``table`` at flight time ``time_s`` (s) and the margin at the telemetered
    dynamic pressure ``dynamic_pressure_pa`` (Pa); ``mach`` is checked against the aerodynamic
    methods (see the module docstring). InputError when the condition breaks a rule
    (:func:`check_condition`)."""
    from launchdiv_ros.core.aero import methods

    check_condition(time_s, mach, dynamic_pressure_pa)
    t, m, q = float(time_s), float(mach), float(dynamic_pressure_pa)
    lam = q * table.reference_area_m2
    base: dict[str, Any] = {"time_s": t, "mach": m, "dynamic_pressure_pa": q, "lambda_N": lam}
    times = table.time_s
    if not times[0] <= t <= times[-1]:
        return LiveMargin(**base, state=STATE_OUTSIDE,
                          reason=f"t = {t:g} s is outside the envelope's points "
                                 f"[{times[0]:g}, {times[-1]:g}] s: no λ_div")
    k = int(np.searchsorted(times, t, side="right")) - 1
    k = min(k, table.size - 1)
    w = 0.0 if times[k] == t else (t - times[k]) / (times[k + 1] - times[k])
    rows = [k] if w == 0.0 else [k, k + 1]
    planned = {"mach_planned": _at(table.mach, k, w),
               "propellant_fraction": _at(table.propellant_fraction, k, w)}
    covered = any(low <= m <= high for low, high in methods.mach_ranges())
    if any(bool(table.transonic[j]) for j in rows) or not covered:
        where = ("the telemetered Mach number" if not covered
                 else f"the envelope at t = {', '.join(f'{times[j]:g}' for j in rows)} s")
        return LiveMargin(**base, **planned, state=STATE_TRANSONIC,
                          reason=f"M = {m:g}: no aerodynamic method covers {where} "
                                 "(transonic band): λ_div not computed")

    def interpolated(values: FloatArray) -> float | None:
        if any(math.isnan(values[j]) for j in rows):
            return None
        return _at(values, k, w)

    boundary = interpolated(table.lambda_boundary_N)
    criterion = interpolated(table.lambda_criterion_N)
    found = {"lambda_div_N": boundary, "lambda_div_criterion_N": criterion}
    if not lam > 0.0:
        return LiveMargin(**base, **planned, **found, state=STATE_UNLOADED,
                          reason="q = 0 Pa: λ = 0, the margin is unbounded")
    margins = {"margin": _margin(boundary, lam), "margin_criterion": _margin(criterion, lam)}
    if boundary is None:
        return LiveMargin(**base, **planned, **found, **margins, state=STATE_NO_DIVERGENCE,
                          reason="the exact boundary found no divergence up to the envelope's "
                                 "search limit here")
    return LiveMargin(**base, **planned, **found, **margins, state=STATE_MARGIN,
                      reason=f"margin {margins['margin']:.6g} (λ_div {boundary:.6g} N, "
                             f"λ {lam:.6g} N)")
