"""The flight envelope: how far below aeroelastic divergence the vehicle flies along its ascent.

The paper's analysis holds "only for a specific time in the vehicle flight where structural
characteristics and aerodynamics are constant". Along a flight three things change: λ = q·A_ref
(the dynamic pressure), the Mach number (the aerodynamic load slopes) and, while the motor
burns, the mass distribution (the modes). At each evaluated flight time t this module takes

- the flight condition from the trajectory (linear between its rows): M(t), q(t), the
  propellant fraction f(t) (the trajectory's column, else the vehicle file's propulsion
  schedule), the altitude and the speed;
- the structure at f(t) (:meth:`Structure.at_propellant_fraction`) and its modes by the TMM,
  solved once per propellant state (every coasting point shares the burnt-out one);
- the station loads at M(t) from the Mach grid (:mod:`launchdiv_ros.core.aero.mach_grid`: one
  panel solve per node, cubic interpolation between nodes inside one method's range). A Mach
  number no registered method covers is **not computed**: the point is flagged
  ``transonic: true`` and its λ_div and margins are None, never filled in;
- λ_div twice: the exact stability boundary of the coupled linear system (the verdict's, as
  in ``launchdiv divergence``) and the paper's Δφ criterion, read at the compare time of
  :mod:`launchdiv_ros.core.timing` for that state's structure (``auto`` follows the first
  elastic period as the propellant burns; a fixed time stays fixed), its first stable →
  unstable change found by a scan of λ and refined by Brent's method;
- λ(t) = q(t)·A_ref and the margins λ_div/λ − 1 (fractions: 0.5 is λ_div = 1.5 λ).

λ_div does not depend on q (only λ does): it is a function of the Mach number, the propellant
fraction and, with the aerodynamic damping, the flight speed; :meth:`Envelope.lambda_div_at`
looks it up at any flight time or condition with the same caches. Units SI; λ in N.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core import limits, timing
from launchdiv_ros.core.aero import methods
from launchdiv_ros.core.aero.mach_grid import DEFAULT_MACH_STEP, MachLoadsTable
from launchdiv_ros.core.divergence import criterion_root
from launchdiv_ros.core.errors import ConfigError, InputError, UnsupportedError
from launchdiv_ros.core.flight import atmosphere
from launchdiv_ros.core.flight.flight_times import FlightTime, flight_times
from launchdiv_ros.core.flight.trajectory import FlightCondition, Trajectory
from launchdiv_ros.core.loads import StationLoads
from launchdiv_ros.core.modal import ModalBasis, modal_basis
from launchdiv_ros.core.pipeline import BOUNDARY_SEARCH_FACTOR
from launchdiv_ros.core.response import DEFAULT_METHOD, Method, check_inputs
from launchdiv_ros.core.stability import stability_boundary
from launchdiv_ros.core.vehicle import Flight, Structure, Vehicle

FloatArray = NDArray[np.float64]

#: Flight times of an envelope unless told: enough to put about 40 fill times besides the
#: characteristic ones (the first with q ≥ 0.1 % of its maximum, maximum q, burn-out, maximum
#: Mach, the edges of the methods' ranges, the last sample).
DEFAULT_POINTS = 50
#: The margin below which the envelope reports the first crossing: λ_div = 1.5 λ, the factor
#: 1.5 on the dynamic pressure that structural design codes apply to a limit load.
DEFAULT_THRESHOLD = 0.5
#: The slope criterion's scan: from this fraction of the boundary to this multiple of it, on
#: this many geometric points (10.4 % apart), then Brent's method. The criterion lands within
#: a few per cent of the boundary with compare_time auto and within a factor of about 2 at a
#: fixed time on the vehicles of docs/method.md §4.
CRITERION_SCAN_LOW = 0.02
CRITERION_SCAN_HIGH = 50.0
CRITERION_SCAN_POINTS = 80
#: The criterion's reason at a point whose solver leaves the criterion out.
CRITERION_LEFT_OUT = "not computed (the criterion was left out of this envelope)"
#: The basis of the headline minimum: the exact boundary, as the verdict of launchdiv divergence.
BASIS_BOUNDARY = "stability_boundary"
BASIS_CRITERION = "criterion"
# Mach numbers and fractions are cache keys after rounding: the same state from two routes (a
# trajectory row and a direct call) must hit the same entry.
_DECIMALS = 12
# A Mach number within this of the end of a method's range is put on it: an edge crossing of
# the trajectory, interpolated, must not miss the range by an ulp.
_EDGE_SNAP = 1e-9


def _key(value: float | None) -> float | None:
    return None if value is None else round(float(value), _DECIMALS)


def mach_edges() -> list[float]:
    """The ends of every registered method's Mach range (except 0)."""
    return sorted({edge for low, high in methods.mach_ranges() for edge in (low, high)
                   if edge > 0.0})


def snap_mach(mach: float) -> float:
    """``mach`` put on the end of a method's range when within 1e-9 of it."""
    for edge in mach_edges():
        if abs(mach - edge) <= _EDGE_SNAP:
            return edge
    return float(mach)


@dataclass(frozen=True, eq=False)
class StateModes:
    """The modes of the vehicle at one propellant fraction and the times its criterion uses.

    Attributes:
        propellant_fraction: 1 full … 0 burnt out. structure: the lumped structure then.
        basis: its ``analysis.modes`` modes (TMM). compare_time, end_time: s, and the rules
            that chose them (core.timing). first_elastic_rad_s: ω of the first elastic mode
            (None when only the two rigid modes are retained).
    """

    propellant_fraction: float
    structure: Structure
    basis: ModalBasis
    compare_time: float
    end_time: float
    compare_time_rule: str
    first_elastic_rad_s: float | None


@dataclass(frozen=True)
class LambdaDiv:
    """λ_div at one flight condition (it does not depend on q, only λ does).

    Attributes:
        mach: the Mach number. propellant_fraction: 1 full … 0 burnt out.
        flight_speed_m_s: U∞ of the aerodynamic damping, m/s, or None without it.
        transonic: True when no registered aerodynamic method covers the Mach number; then
            nothing below is computed (None).
        not_computed: why nothing was computed (one line), or None.
        lambda_boundary_N: the exact stability boundary, N (0: statically unstable), or None
            (not computed, or no instability up to lambda_max_N). boundary_kind: its kind.
        lambda_criterion_N: the slope criterion's λ_div (first stable → unstable change of Δφ),
            N, or None. criterion_reason: how it was found, or why not.
        compare_time_s: t_compare of the criterion at this state, s (None when not computed).
        first_elastic_rad_s: ω₁ of this state's structure, rad/s (None when not computed).
        aero_method: the aerodynamic method whose loads were used, or None.
        lambda_max_N: the upper end of the boundary's search, N.
    """

    mach: float
    propellant_fraction: float
    flight_speed_m_s: float | None
    transonic: bool
    not_computed: str | None
    lambda_boundary_N: float | None  # noqa: N815 (the paper's symbol λ, in N)
    boundary_kind: str | None
    lambda_criterion_N: float | None  # noqa: N815
    criterion_reason: str | None
    compare_time_s: float | None
    first_elastic_rad_s: float | None
    aero_method: str | None
    lambda_max_N: float  # noqa: N815


def margin(lambda_div: float | None, lambda_N: float) -> float | None:
    """λ_div/λ − 1 (a fraction; N both), None when λ_div is None or λ = 0."""
    if lambda_div is None or not lambda_N > 0.0:
        return None
    return lambda_div / lambda_N - 1.0


@dataclass(frozen=True)
class EnvelopePoint:
    """One evaluated flight time.

    Attributes:
        time_s: s since ignition (None for a condition given without a time).
        mach, dynamic_pressure_pa (Pa), propellant_fraction, altitude_m (m, or None).
        lambda_N: λ = q·A_ref, N. result: λ_div at this condition.
        margin_boundary, margin_criterion: λ_div/λ − 1 of each (None when not computed).
        reason: why this time was chosen ("" for a fill time); refinement: added to refine the
            minimum or the threshold crossing.
    """

    time_s: float | None
    mach: float
    dynamic_pressure_pa: float
    propellant_fraction: float
    altitude_m: float | None
    lambda_N: float  # noqa: N815
    result: LambdaDiv
    margin_boundary: float | None
    margin_criterion: float | None
    reason: str = ""
    refinement: bool = False

    @property
    def transonic(self) -> bool:
        return self.result.transonic

    def document(self) -> dict[str, Any]:
        """The JSON form of the point (exact keys of docs/method.md §6, SI units)."""
        r = self.result
        return {
            "time_s": self.time_s,
            "mach": self.mach,
            "dynamic_pressure_pa": self.dynamic_pressure_pa,
            "altitude_m": self.altitude_m,
            "propellant_fraction": self.propellant_fraction,
            "lambda_N": self.lambda_N,
            "lambda_boundary_N": r.lambda_boundary_N,
            "boundary_kind": r.boundary_kind,
            "lambda_div_criterion_N": r.lambda_criterion_N,
            "margin_boundary": self.margin_boundary,
            "margin_criterion": self.margin_criterion,
            "transonic": r.transonic,
            "not_computed": r.not_computed,
            "compare_time_s": r.compare_time_s,
            "first_elastic_rad_s": r.first_elastic_rad_s,
            "flight_speed_m_s": r.flight_speed_m_s,
            "aero_method": r.aero_method,
            "reason": self.reason,
            "refinement": self.refinement,
        }


@dataclass(frozen=True)
class EnvelopeMinimum:
    """The smallest margin over the computed points: λ_div/λ − 1, where and on which basis
    ("stability_boundary" or "criterion"); every field None when no point has a margin.
    ``borders_not_computed``: a neighbouring flight time is one no aerodynamic method covers,
    so the margin may fall further inside that band (the flight's own minimum may lie there)."""

    margin: float | None
    time_s: float | None
    mach: float | None
    basis: str | None
    propellant_fraction: float | None = None
    dynamic_pressure_pa: float | None = None
    lambda_N: float | None = None  # noqa: N815
    lambda_div_N: float | None = None  # noqa: N815
    borders_not_computed: bool = False

    def document(self) -> dict[str, Any]:
        return {"margin": self.margin, "time_s": self.time_s, "mach": self.mach,
                "basis": self.basis, "propellant_fraction": self.propellant_fraction,
                "dynamic_pressure_pa": self.dynamic_pressure_pa, "lambda_N": self.lambda_N,
                "lambda_div_N": self.lambda_div_N,
                "borders_not_computed": self.borders_not_computed}


@dataclass(frozen=True)
class ThresholdCrossing:
    """The first time the headline margin falls below ``threshold`` (a fraction), or None
    times when it never does over the computed points. ``time_s`` is the first evaluated
    point below it; ``after_s`` the last computed point above it before (None if the first
    computed point is already below)."""

    threshold: float
    time_s: float | None
    mach: float | None
    margin: float | None
    after_s: float | None

    def document(self) -> dict[str, Any]:
        return {"threshold": self.threshold, "first_time_s": self.time_s, "mach": self.mach,
                "margin": self.margin, "last_time_above_s": self.after_s}


class EnvelopeSolver:
    """λ_div at any flight condition of one vehicle, with every expensive step cached:

    - ``loads``: the station loads on the Mach grid (``loads.solve_counts``: panel solves per
      node Mach number);
    - the modes per propellant state (``mode_solves``: TMM solves per fraction, one each);
    - λ_div per (Mach, propellant fraction, flight speed) (``lookups`` counts the calls).

    ``lambda_max`` (N) is the upper end of the boundary's search, fixed for the solver so that
    λ_div at a condition does not depend on which λ asked for it.

    ``criterion`` False leaves the slope criterion out of :meth:`lambda_div` (its λ None, its
    reason saying so): it costs as much as the boundary at every point, and a Monte Carlo
    sample, whose margin is the boundary's, needs it at its minimum only
    (:meth:`with_criterion`). ``loads_table`` replaces the solver's own Mach grid (one seeded
    with shared node solutions, or transforming the loads).
    """

    def __init__(self, vehicle: Vehicle, *, lambda_max: float, resolution: str = "default",
                 mach_step: float = DEFAULT_MACH_STEP, method: Method = DEFAULT_METHOD,
                 aero_damping: bool | None = None,
                 loads_solver: Callable[..., StationLoads] | None = None,
                 criterion: bool = True, loads_table: MachLoadsTable | None = None) -> None:
        self.vehicle = vehicle
        self.lambda_max = limits.LAMBDA_N.check("lambda_max", float(lambda_max))
        self.method = method
        self.aero_damping = (vehicle.analysis.aero_damping if aero_damping is None
                             else bool(aero_damping))
        self.criterion = bool(criterion)
        self.loads = loads_table if loads_table is not None else MachLoadsTable(
            vehicle, resolution, mach_step, solver=loads_solver)
        self._modes: dict[float, StateModes] = {}
        self.mode_solves: dict[float, int] = {}
        self._results: dict[tuple[float | None, ...], LambdaDiv] = {}
        self.lookups = 0

    def modes(self, fraction: float) -> StateModes:
        """The modes and compare time of the structure at propellant ``fraction`` (cached)."""
        f = limits.PROPELLANT_FRACTION.check("propellant_fraction", fraction)
        key = _key(f)
        assert key is not None
        if key not in self._modes:
            vehicle = self.vehicle
            structure = vehicle.structure.at_propellant_fraction(f)
            basis = modal_basis(structure, count=vehicle.analysis.modes)
            self.mode_solves[key] = self.mode_solves.get(key, 0) + 1
            omega = float(basis.frequencies[2]) if basis.count > 2 else None
            if f == 1.0 or not vehicle.structure.has_propellant:
                analysis = vehicle.analysis  # the file's own times, as launchdiv divergence
            else:
                settings = vehicle.analysis.settings()
                try:
                    found = timing.resolve_timing(
                        settings.compare_time, settings.end_time, settings.time_step,
                        omega if settings.compare_time == timing.AUTO else None)
                except ConfigError as err:
                    raise ConfigError(err.field, err.value, f"{err.rule} (the structure at "
                                      f"propellant fraction {f:g})") from None
                analysis = replace(vehicle.analysis, compare_time=found.compare_time,
                                   end_time=found.end_time,
                                   compare_time_rule=found.compare_time_rule,
                                   end_time_rule=found.end_time_rule)
            self._modes[key] = StateModes(
                f, structure, basis, float(analysis.compare_time), float(analysis.end_time),
                analysis.compare_time_rule, omega)
        return self._modes[key]

    def flight_speed(self, condition: FlightCondition) -> float | None:
        """U∞ (m/s) of the aerodynamic damping at ``condition`` (None without damping): the
        trajectory's speed, else M·a with a from the 1976 standard atmosphere at its altitude,
        else M times the vehicle file's flight.speed_of_sound."""
        if not self.aero_damping:
            return None
        if condition.speed_m_s is not None:
            speed = condition.speed_m_s
        elif condition.altitude_m is not None:
            speed = condition.mach * float(atmosphere.speed_of_sound(condition.altitude_m))
        else:
            speed = condition.mach * self.vehicle.flight.speed_of_sound
        if not speed > 0.0:
            when = "" if condition.time_s is None else f" at t = {condition.time_s:g} s"
            raise InputError(f"aero_damping: needs a flight speed > 0 (M = {condition.mach:g}"
                             f"{when}; the plunge term ẏ/U∞ divides by it)")
        return float(speed)

    def lambda_div(self, mach: float, propellant_fraction: float,
                   flight_speed: float | None = None) -> LambdaDiv:
        """λ_div at Mach ``mach``, propellant ``propellant_fraction`` and (with the damping)
        flight speed ``flight_speed`` (m/s): the exact boundary and the slope criterion."""
        self.lookups += 1
        m = snap_mach(limits.MACH.check("mach", float(mach)))
        f = limits.PROPELLANT_FRACTION.check("propellant_fraction", propellant_fraction)
        speed = flight_speed if self.aero_damping else None
        if self.aero_damping and speed is None:
            raise InputError("lambda_div: the aerodynamic damping needs the flight speed (m/s)")
        key = (_key(m), _key(f), _key(speed))
        if key in self._results:
            return self._results[key]
        method = self.loads.method_at(m)
        if method is None:
            try:
                methods.method_for_mach(m)
                why = f"mach = {m:g}: no aerodynamic method covers it"
            except UnsupportedError as err:
                why = str(err)
            result = LambdaDiv(m, f, speed, True, why, None, None, None, None, None, None, None,
                               self.lambda_max)
            self._results[key] = result
            return result
        loads = self.loads.loads_at(m)
        state = self.modes(f)
        check_inputs(state.basis, loads)
        boundary = stability_boundary(state.basis, loads, self.lambda_max, flight_speed=speed)
        b = boundary.lambda_N
        result = LambdaDiv(m, f, speed, False, None, b, boundary.kind, None,
                           CRITERION_LEFT_OUT, state.compare_time, state.first_elastic_rad_s,
                           method.name, self.lambda_max)
        if self.criterion:
            result = self._with_criterion(result, loads, state)
        self._results[key] = result
        return result

    def with_criterion(self, result: LambdaDiv) -> LambdaDiv:
        """``result`` (one of :meth:`lambda_div`'s) with the slope criterion's λ_div, computed
        now when the solver left it out (from the same cached loads and modes)."""
        if result.transonic or result.criterion_reason != CRITERION_LEFT_OUT:
            return result
        return self._with_criterion(result, self.loads.loads_at(result.mach),
                                    self.modes(result.propellant_fraction))

    def _with_criterion(self, result: LambdaDiv, loads: StationLoads,
                        state: StateModes) -> LambdaDiv:
        b = result.lambda_boundary_N
        scale = b if b is not None and b > 0.0 else self.lambda_max / 10.0
        root = criterion_root(
            state.basis, loads, math.radians(self.vehicle.flight.alpha_deg),
            self.vehicle.analysis.time_step, state.end_time, state.compare_time, self.method,
            lambda_low=CRITERION_SCAN_LOW * scale, lambda_high=CRITERION_SCAN_HIGH * scale,
            points=CRITERION_SCAN_POINTS, flight_speed=result.flight_speed_m_s)
        return replace(result, lambda_criterion_N=root.lambda_div,
                       criterion_reason=root.reason)

    @property
    def propellant_states(self) -> int:
        """Propellant states whose modes were solved."""
        return len(self._modes)


@dataclass(frozen=True)
class FractionSource:
    """Where the propellant fraction along the flight comes from: ``rule`` (one line) and the
    fraction at every row of the trajectory."""

    rule: str
    at_rows: FloatArray


def fraction_source(vehicle: Vehicle, trajectory: Trajectory) -> FractionSource:
    """The propellant fraction along ``trajectory``: its own propellant_fraction column when it
    has one, else the vehicle file's propulsion schedule at its times; 1 throughout for a
    vehicle without propellant. ConfigError naming ``propulsion`` when a burning vehicle has
    neither."""
    if not vehicle.structure.has_propellant:
        return FractionSource("no propellant in the vehicle file (a constant structure)",
                              np.ones(trajectory.row_count))
    if trajectory.propellant_fraction is not None:
        return FractionSource("the trajectory's propellant_fraction column",
                              np.asarray(trajectory.propellant_fraction))
    if vehicle.propulsion is not None:
        return FractionSource(vehicle.propulsion.schedule_rule,
                              vehicle.propulsion.propellant_fraction(trajectory.time))
    raise ConfigError("propulsion", "<missing>",
                      "the vehicle burns propellant (structure.stations.propellant_mass) but "
                      "the trajectory has no propellant_fraction column: give "
                      "propulsion.burn_time in the vehicle file or the column in the trajectory")


@dataclass(eq=False)
class Envelope:
    """λ_div, λ and the margin along a flight.

    Attributes:
        vehicle, trajectory: what was assessed. points: every evaluated flight time, in time.
        minimum: the smallest headline margin (the exact boundary's; the criterion's only when
            no point has a boundary). minimum_criterion: the smallest criterion margin.
        threshold: the first crossing below the margin threshold.
        fraction_rule: where the propellant fraction came from. solver: the caches, for
            :meth:`lambda_div_at`. settings: the options used (JSON-ready).
    """

    vehicle: Vehicle
    trajectory: Trajectory
    points: tuple[EnvelopePoint, ...]
    minimum: EnvelopeMinimum
    minimum_criterion: EnvelopeMinimum
    threshold: ThresholdCrossing
    fraction_rule: str
    solver: EnvelopeSolver
    fractions: FractionSource
    settings: dict[str, Any] = field(default_factory=dict)

    def condition(self, time: float) -> FlightCondition:
        """The flight condition at ``time`` (s): the trajectory's, with the propellant fraction
        from the fraction source."""
        t = float(time)
        fraction = float(np.interp(t, self.trajectory.time, self.fractions.at_rows))
        return self.trajectory.condition(t, propellant_fraction=fraction)

    def lambda_div_at(self, time: float | None = None, *, mach: float | None = None,
                      dynamic_pressure: float | None = None,
                      propellant_fraction: float | None = None,
                      altitude: float | None = None,
                      speed: float | None = None) -> EnvelopePoint:
        """λ_div and the margins at a flight time (s, inside the trajectory) or at a condition
        given directly: ``mach``, ``dynamic_pressure`` (Pa) and ``propellant_fraction`` (1
        full … 0 burnt out; default 1), with ``altitude`` (m) or ``speed`` (m/s) for the
        aerodynamic damping. Uses (and fills) the envelope's caches; a live node calls this."""
        if time is not None:
            if mach is not None or dynamic_pressure is not None or propellant_fraction is not None:
                raise InputError("lambda_div_at: give a time or a condition, not both")
            return evaluate(self.solver, self.condition(time), self.vehicle.reference.area)
        if mach is None or dynamic_pressure is None:
            raise InputError("lambda_div_at: needs a time (s) or mach and dynamic_pressure (Pa)")
        q = limits.DYNAMIC_PRESSURE_PA.check("dynamic_pressure", dynamic_pressure)
        fraction = 1.0 if propellant_fraction is None else propellant_fraction
        condition = FlightCondition(None, float(mach), q, float(fraction), altitude, speed)
        return evaluate(self.solver, condition, self.vehicle.reference.area)

    @property
    def aero_solves(self) -> dict[float, int]:
        """Panel solves per node Mach number."""
        return dict(self.solver.loads.solve_counts)

    @property
    def mode_solves(self) -> dict[float, int]:
        """TMM solves per propellant fraction."""
        return dict(self.solver.mode_solves)

    @property
    def not_computed(self) -> tuple[EnvelopePoint, ...]:
        return tuple(p for p in self.points if p.transonic)

    def document(self) -> dict[str, Any]:
        """The JSON document of ``launchdiv envelope --json`` (docs/method.md §6)."""
        skipped = self.not_computed
        worst = max(skipped, key=lambda p: p.dynamic_pressure_pa) if skipped else None
        return {
            "vehicle": self.vehicle.name,
            "trajectory": self.trajectory.source,
            "reference_area_m2": self.vehicle.reference.area,
            "propellant_fraction_source": self.fraction_rule,
            "points": [p.document() for p in self.points],
            "minimum": self.minimum.document(),
            "minimum_criterion": self.minimum_criterion.document(),
            "threshold": self.threshold.document(),
            "not_computed": {
                "count": len(skipped),
                "time_ranges_s": _time_ranges(self.points),
                "largest_dynamic_pressure_pa": None if worst is None
                else worst.dynamic_pressure_pa,
                "at_time_s": None if worst is None else worst.time_s,
                "at_mach": None if worst is None else worst.mach,
            },
            "caches": {
                "aero_solves_per_mach": [{"mach": m, "solves": n}
                                         for m, n in sorted(self.aero_solves.items())],
                "tmm_solves_per_propellant_state": [
                    {"propellant_fraction": f, "solves": n}
                    for f, n in sorted(self.mode_solves.items())],
                "aero_solves": self.solver.loads.aero_solves,
                "tmm_solves": sum(self.mode_solves.values()),
                "lookups": self.solver.lookups,
            },
            "settings": self.settings,
        }


def _time_ranges(points: Sequence[EnvelopePoint]) -> list[list[float]]:
    """[first, last] time of every run of consecutive not-computed points, s."""
    ranges: list[list[float]] = []
    run: list[float] = []
    for p in points:
        if p.transonic and p.time_s is not None:
            run.append(p.time_s)
        elif run:
            ranges.append([run[0], run[-1]])
            run = []
    if run:
        ranges.append([run[0], run[-1]])
    return ranges


def evaluate(solver: EnvelopeSolver, condition: FlightCondition, reference_area: float,
             reason: str = "", refinement: bool = False) -> EnvelopePoint:
    """One envelope point at ``condition`` (λ = q·A_ref with A_ref in m²)."""
    mach = snap_mach(condition.mach)
    fraction = (condition.propellant_fraction if solver.vehicle.structure.has_propellant
                else 1.0)
    speed = None
    if solver.aero_damping and solver.loads.method_at(mach) is not None:
        speed = solver.flight_speed(replace(condition, mach=mach))
    result = solver.lambda_div(mach, fraction, speed)
    lam = condition.dynamic_pressure_pa * reference_area
    return EnvelopePoint(
        time_s=condition.time_s, mach=mach, dynamic_pressure_pa=condition.dynamic_pressure_pa,
        propellant_fraction=fraction, altitude_m=condition.altitude_m, lambda_N=lam,
        result=result, margin_boundary=margin(result.lambda_boundary_N, lam),
        margin_criterion=margin(result.lambda_criterion_N, lam), reason=reason,
        refinement=refinement)


def _minimum(points: Sequence[EnvelopePoint], basis: str) -> EnvelopeMinimum:
    attribute = "margin_boundary" if basis == BASIS_BOUNDARY else "margin_criterion"
    known = [p for p in points if getattr(p, attribute) is not None]
    if not known:
        return EnvelopeMinimum(None, None, None, None)
    best = min(known, key=lambda p: getattr(p, attribute))
    div = (best.result.lambda_boundary_N if basis == BASIS_BOUNDARY
           else best.result.lambda_criterion_N)
    ordered = sorted((p for p in points if p.time_s is not None), key=lambda p: p.time_s)
    borders = False
    if best in ordered:
        k = ordered.index(best)
        borders = any(0 <= j < len(ordered) and ordered[j].transonic for j in (k - 1, k + 1))
    return EnvelopeMinimum(getattr(best, attribute), best.time_s, best.mach, basis,
                           best.propellant_fraction, best.dynamic_pressure_pa, best.lambda_N,
                           div, borders)


def boundary_minimum(points: Sequence[EnvelopePoint]) -> EnvelopeMinimum:
    """The exact boundary's smallest margin over the computed points (every field None when
    no point has a boundary)."""
    return _minimum(points, BASIS_BOUNDARY)


def headline_minimum(points: Sequence[EnvelopePoint]) -> EnvelopeMinimum:
    """The exact boundary's smallest margin; the criterion's when no point has a boundary."""
    found = _minimum(points, BASIS_BOUNDARY)
    return found if found.margin is not None else _minimum(points, BASIS_CRITERION)


def _headline_margin(point: EnvelopePoint, basis: str | None) -> float | None:
    return point.margin_boundary if basis == BASIS_BOUNDARY else point.margin_criterion


def threshold_crossing(points: Sequence[EnvelopePoint], threshold: float,
                       basis: str | None) -> ThresholdCrossing:
    """The first computed point whose headline margin is below ``threshold``."""
    last_above = None
    for p in points:
        value = _headline_margin(p, basis)
        if value is None:
            continue
        if value < threshold:
            return ThresholdCrossing(threshold, p.time_s, p.mach, value, last_above)
        last_above = p.time_s
    return ThresholdCrossing(threshold, None, None, None, None)


def search_limit(vehicle: Vehicle, trajectory: Trajectory) -> float:
    """The boundary's search limit ``flight_envelope`` takes by default along ``trajectory``
    (N)."""
    return _lambda_max(vehicle, trajectory)


def _lambda_max(vehicle: Vehicle, trajectory: Trajectory) -> float:
    """The boundary's search limit for a whole flight: BOUNDARY_SEARCH_FACTOR times the largest
    λ of the flight, of the vehicle file's sweep and of its reference λ (N)."""
    top = max(float(np.max(trajectory.dynamic_pressure)) * vehicle.reference.area,
              max(vehicle.analysis.lambda_values), float(vehicle.flight.reference_lambda))
    return min(BOUNDARY_SEARCH_FACTOR * top, limits.LAMBDA_N.high)


def _refine(solver: EnvelopeSolver, envelope_condition: Callable[[float], FlightCondition],
            points: list[EnvelopePoint], area: float, basis: str | None,
            iterations: int) -> list[EnvelopePoint]:
    """Points added by a golden-section search of the headline margin in time between the
    neighbours of the smallest one (both computed: a bracket that holds a not-computed point
    is left alone)."""
    if basis is None or iterations <= 0:
        return []
    computed = [p for p in points if _headline_margin(p, basis) is not None
                and p.time_s is not None]
    if len(computed) < 3:
        return []
    ordered = sorted(points, key=lambda p: p.time_s if p.time_s is not None else -math.inf)
    best = min(computed, key=lambda p: _headline_margin(p, basis))  # type: ignore[arg-type,return-value]
    index = ordered.index(best)
    if index == 0 or index == len(ordered) - 1:
        return []
    left, right = ordered[index - 1], ordered[index + 1]
    if left.transonic or right.transonic or left.time_s is None or right.time_s is None:
        return []
    added: list[EnvelopePoint] = []

    def value(t: float) -> float:
        p = evaluate(solver, envelope_condition(t), area, "refinement of the minimum", True)
        added.append(p)
        found = _headline_margin(p, basis)
        return math.inf if found is None else found

    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = left.time_s, right.time_s
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = value(c), value(d)
    for _ in range(iterations - 2):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = value(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = value(d)
    return added


def flight_envelope(
    vehicle: Vehicle,
    trajectory: Trajectory,
    points: int = DEFAULT_POINTS,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    resolution: str = "default",
    mach_step: float = DEFAULT_MACH_STEP,
    method: Method = DEFAULT_METHOD,
    aero_damping: bool | None = None,
    refine: int = 8,
    times: Sequence[float] | None = None,
    lambda_max: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    aero_progress: Callable[[int, int], None] | None = None,
    loads_solver: Callable[..., StationLoads] | None = None,
    criterion: bool = True,
    loads_table: MachLoadsTable | None = None,
) -> Envelope:
    """The envelope of ``vehicle`` along ``trajectory``.

    ``points``: about this many flight times (the characteristic times of
    :mod:`launchdiv_ros.core.flight.flight_times` always among them), or exactly ``times`` (s)
    when given. ``threshold``: the margin (fraction, λ_div/λ − 1) whose first crossing is
    reported. ``resolution``, ``mach_step``: the mesh preset and the Mach grid of the loads.
    ``method``: the stepping of the criterion's gust responses; ``aero_damping`` None takes the
    vehicle file's. ``refine``: evaluations of a golden-section search of the smallest margin
    between its neighbours (0: none). ``lambda_max`` (N): the boundary's search limit (default
    10 times the largest λ of the flight, the file's sweep and its reference λ).
    ``progress(done, total)`` counts evaluated points; ``aero_progress`` the panel solves of the
    Mach grid, all made before the first point. ``loads_solver`` replaces the panel method
    (tests). ``criterion`` False and ``loads_table``: see :class:`EnvelopeSolver` (without the
    criterion, a flight on which no point has a boundary has no minimum to refine). Raises
    InputError (ConfigError) on a rule broken.
    """
    count = int(points)
    if not 2 <= count <= limits.MAX_ENVELOPE_POINTS:
        raise InputError(f"points = {points}: must be between 2 and "
                         f"{limits.MAX_ENVELOPE_POINTS}")
    limit = limits.MARGIN_THRESHOLD.check("threshold", threshold)
    fractions = fraction_source(vehicle, trajectory)
    search = _lambda_max(vehicle, trajectory) if lambda_max is None else float(lambda_max)
    solver = EnvelopeSolver(vehicle, lambda_max=search, resolution=resolution,
                            mach_step=mach_step, method=method, aero_damping=aero_damping,
                            loads_solver=loads_solver, criterion=criterion,
                            loads_table=loads_table)
    if times is None:
        chosen = flight_times(trajectory, fractions.at_rows, count, mach_edges())
    else:
        if not times:
            raise InputError("times = []: needs at least one flight time")
        if len(times) > limits.MAX_ENVELOPE_POINTS:
            raise InputError(f"times: {len(times)} values; at most {limits.MAX_ENVELOPE_POINTS}")
        chosen = tuple(FlightTime(float(t), "requested") for t in sorted(times))

    def condition(t: float) -> FlightCondition:
        fraction = float(np.interp(t, trajectory.time, fractions.at_rows))
        return trajectory.condition(t, propellant_fraction=fraction)

    conditions = [condition(c.time_s) for c in chosen]
    solver.loads.prefetch([snap_mach(c.mach) for c in conditions], aero_progress)
    evaluated: list[EnvelopePoint] = []
    for done, (item, state) in enumerate(zip(chosen, conditions, strict=True), start=1):
        evaluated.append(evaluate(solver, state, vehicle.reference.area, item.reason))
        if progress is not None:
            progress(done, len(chosen))
    basis = headline_minimum(evaluated).basis
    evaluated += _refine(solver, condition, evaluated, vehicle.reference.area, basis,
                         int(refine))
    ordered = tuple(sorted(evaluated, key=lambda p: p.time_s if p.time_s is not None else 0.0))
    minimum = headline_minimum(ordered)
    settings = {"points_requested": count if times is None else len(chosen),
                "points_evaluated": len(ordered), "threshold": limit,
                "resolution": resolution, "mach_step": solver.loads.mach_step,
                "method": method, "aero_damping": solver.aero_damping,
                "lambda_max_N": search, "refine_evaluations": int(refine),
                "alpha_deg": float(vehicle.flight.alpha_deg),
                "compare_time_rule": ("auto: 1.105 first elastic periods of each propellant "
                                      "state" if vehicle.analysis.compare_time_auto
                                      else "fixed in the vehicle file"),
                "criterion_scan": {"low_times_boundary": CRITERION_SCAN_LOW,
                                   "high_times_boundary": CRITERION_SCAN_HIGH,
                                   "points": CRITERION_SCAN_POINTS},
                "mach_ranges": [list(r) for r in methods.mach_ranges()]}
    return Envelope(
        vehicle=vehicle, trajectory=trajectory, points=ordered, minimum=minimum,
        minimum_criterion=_minimum(ordered, BASIS_CRITERION),
        threshold=threshold_crossing(ordered, limit, minimum.basis),
        fraction_rule=fractions.rule, solver=solver, fractions=fractions, settings=settings)


def vehicle_at(vehicle: Vehicle, condition: FlightCondition) -> Vehicle:
    """The vehicle at one flight condition, as a vehicle file would describe it: flight.mach
    the condition's, flight.reference_lambda = q·A_ref, the structure at its propellant
    fraction (its propellant scaled, so it can burn on), the speed of sound that gives the
    condition's speed (or the standard atmosphere's at its altitude), and the analysis times
    derived again for that structure where the file says auto. ConfigError when q = 0 (λ_ref
    must be > 0)."""
    area = vehicle.reference.area
    lam = condition.dynamic_pressure_pa * area
    if not lam > 0.0:
        where = "" if condition.time_s is None else f" at t = {condition.time_s:g} s"
        raise ConfigError("flight.reference_lambda", lam,
                          f"q·A_ref{where} must be > 0 (the margin divides by it)")
    sound = vehicle.flight.speed_of_sound
    if condition.speed_m_s is not None and condition.mach > 0.0:
        sound = condition.speed_m_s / condition.mach
    elif condition.altitude_m is not None:
        sound = float(atmosphere.speed_of_sound(condition.altitude_m))
    sound = min(max(sound, limits.SPEED_OF_SOUND_M_S.low), limits.SPEED_OF_SOUND_M_S.high)
    structure = vehicle.structure.at_propellant_fraction(condition.propellant_fraction)
    flight = Flight(mach=snap_mach(condition.mach), alpha_deg=vehicle.flight.alpha_deg,
                    reference_lambda=lam, speed_of_sound=sound)
    return Vehicle(name=vehicle.name, reference=vehicle.reference, geometry=vehicle.geometry,
                   structure=structure, flight=flight, analysis=vehicle.analysis.settings()
                   if condition.propellant_fraction != 1.0 else vehicle.analysis,
                   source=vehicle.source)


#: Table 1 at a flight time, when no λ values are given: these multiples of the criterion's
#: λ_div, so that the table brackets its stable → unstable change (between 0.98 and 1.02).
TABLE_MULTIPLES = (0.90, 0.95, 0.98, 1.02, 1.05, 1.10)


@dataclass(frozen=True, eq=False)
class StateDivergence:
    """``launchdiv divergence`` at one flight time: the condition, the vehicle at it (the
    structure at its propellant fraction, λ_ref = q·A_ref) and the report."""

    condition: FlightCondition
    vehicle: Vehicle
    report: Any  # launchdiv_ros.core.pipeline.DivergenceReport
    fraction_rule: str
    lambda_rule: str


def divergence_at_time(vehicle: Vehicle, trajectory: Trajectory, time: float,
                       lambda_values: Sequence[float] | None = None, *,
                       resolution: str = "default", method: Method = DEFAULT_METHOD,
                       aero_damping: bool | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       aero_progress: Callable[[int, int], None] | None = None
                       ) -> StateDivergence:
    """The paper's Table 1, the criterion's λ_div, the exact boundary and the verdict at flight
    time ``time`` (s) of ``trajectory``: the vehicle at that condition (:func:`vehicle_at`), its
    loads solved by the panel method at that Mach number (not interpolated), its modes at that
    propellant fraction. Without ``lambda_values`` (N) the sweep is TABLE_MULTIPLES of the
    criterion's λ_div there (found as the envelope finds it), or the vehicle file's sweep when
    the criterion finds none. UnsupportedError when no method covers the Mach number then."""
    from launchdiv_ros.core.pipeline import prepare, run_divergence

    fractions = fraction_source(vehicle, trajectory)
    t = float(time)
    if not (math.isfinite(t) and trajectory.start <= t <= trajectory.end):
        raise InputError(f"--time = {time!r} s: must lie within the trajectory "
                         f"[{trajectory.start:g}, {trajectory.end:g}] s")
    fraction = float(np.interp(t, trajectory.time, fractions.at_rows))
    condition = trajectory.condition(t, propellant_fraction=fraction)
    condition = replace(condition, mach=snap_mach(condition.mach))
    try:
        methods.method_for_mach(condition.mach, "mach")
    except UnsupportedError as err:
        raise UnsupportedError(f"at t = {t:g} s: {err}") from None
    state = vehicle_at(vehicle, condition)
    prepared = prepare(state, resolution, progress=aero_progress)
    speed = None
    wanted = vehicle.analysis.aero_damping if aero_damping is None else bool(aero_damping)
    if wanted:
        speed = state.flight.speed
    rule = "given"
    values = None if lambda_values is None else list(lambda_values)
    if values is None:
        from launchdiv_ros.core.stability import stability_boundary as boundary_of

        lam_max = max(BOUNDARY_SEARCH_FACTOR * max(state.flight.reference_lambda,
                                                   max(vehicle.analysis.lambda_values)),
                      1e-3)
        found = boundary_of(prepared.basis, prepared.loads, lam_max, flight_speed=speed).lambda_N
        scale = found if found is not None and found > 0.0 else lam_max / 10.0
        analysis = state.analysis
        root = criterion_root(
            prepared.basis, prepared.loads, math.radians(vehicle.flight.alpha_deg),
            analysis.time_step, analysis.end_time, analysis.compare_time, method,
            lambda_low=CRITERION_SCAN_LOW * scale, lambda_high=CRITERION_SCAN_HIGH * scale,
            points=CRITERION_SCAN_POINTS, flight_speed=speed)
        if root.lambda_div is not None:
            values = [root.lambda_div * k for k in TABLE_MULTIPLES]
            rule = (f"{', '.join(f'{k:g}' for k in TABLE_MULTIPLES)} × the criterion's "
                    f"λ_div ({root.lambda_div:.6g} N)")
        else:
            values = list(vehicle.analysis.lambda_values)
            rule = f"the vehicle file's sweep (the criterion: {root.reason})"
    report = run_divergence(state, values, resolution=resolution, prepared=prepared,
                            method=method, progress=progress, aero_damping=wanted)
    return StateDivergence(condition, state, report, fractions.rule, rule)
