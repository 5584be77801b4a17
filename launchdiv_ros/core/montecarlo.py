"""One Monte Carlo sample from start to verdict, and the summary of a study (ROS-free, no Dask).

A study is a :class:`StudyPlan` (the nominal vehicle, its uncertainty, the seed, the options, and
the expensive inputs no sample changes, computed once: the panel loads at the flight Mach when
no geometry or Mach is drawn, the modal basis when no structure is) and sample indices
0 … N − 1. :func:`analyse_sample` draws sample k's inputs (core.uncertainty: they depend on the
seed and k only), rebuilds its vehicle from the perturbed file by the reader every command uses,
and runs the divergence analysis of ``launchdiv divergence`` on it: the exact stability boundary
(the verdict's λ and margin, docs/method.md §4) and the slope criterion's λ_div over the file's
λ sweep at the flight point. A sample that raises is kept, with its inputs and the one-line
error, never dropped. Whoever runs the samples (the Dask engine in launchdiv_ros.study, or a
loop) gets bit-identical results for a given seed: each sample runs with one BLAS thread
(a threaded LU splits its sums differently with the thread count) and depends on nothing but
the plan and its index.

The flight point is the vehicle file's (flight.mach, flight.reference_lambda). With a trajectory
(:class:`EnvelopePlan`) a sample runs the whole flight envelope of core.envelope on its own
vehicle instead: the same flight times for every sample (the envelope's characteristic times
and a few fill times, chosen once from the trajectory), a golden-section refinement of the
smallest margin between its neighbours, and the sample's margin is the smallest exact-boundary
margin over the computed points (a point no aerodynamic method covers is not computed), with
the time, the Mach number and the propellant fraction where it lies. The station loads of the
Mach grid are shared inputs, solved once for the study, when no input changes the outline; a
sample's ``loads.*`` draws are applied to every interpolated loads, as to the flight point's.
Along a trajectory q(t) comes from the trajectory, not from flight.reference_lambda: a *scale*
drawn on flight.reference_lambda scales q(t) over the whole flight (one factor: a trajectory
prediction's errors of density and speed are systematic over an ascent, and λ_div does not
depend on q, so the factor moves every margin and never where the minimum lies); a shift, and
any draw of flight.mach or flight.speed_of_sound (the trajectory gives both), is refused. The
slope criterion is computed at the sample's minimum only: at every point it would double a
sample's cost for a number the margin does not use.

:class:`StudySummary` is the study's result with a JSON-ready ``document()``: the distribution
of the boundary, of the criterion's λ_div and of the margin, the probability that the margin is
below zero (and below a threshold) with its confidence interval, and the inputs ranked by their
rank correlation with the margin (core.statistics says why those methods).
"""

from __future__ import annotations

import math
import struct
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from launchdiv_ros.core import limits, statistics
from launchdiv_ros.core.errors import ConfigError, InputError, printable
from launchdiv_ros.core.perturbation import (
    AERO,
    SCALE,
    STRUCTURE,
    Target,
    perturbed_loads,
    perturbed_mapping,
)
from launchdiv_ros.core.response import DEFAULT_METHOD

if TYPE_CHECKING:
    from launchdiv_ros.core.flight.trajectory import Trajectory
    from launchdiv_ros.core.loads import StationLoads
    from launchdiv_ros.core.modal import ModalBasis
    from launchdiv_ros.core.uncertainty import UncertaintyModel
    from launchdiv_ros.core.vehicle import Vehicle

FloatArray = NDArray[np.float64]

OK, FAILED = "ok", "failed"
MARGIN_BASIS = "stability_boundary"
#: The failed samples a summary lists one by one (every one is in the sample table).
LISTED_FAILURES = 1000


#: Flight times of a sample's envelope unless told (the characteristic times of the sample's
#: trajectory are nine, kept past this count) and the refinement's evaluations: on the sample
#: the minimum margin lands within 4e-6 of the 50-point envelope's (9.368578 against 9.368574),
#: at a third of its cost; with 6 evaluations the search, between neighbours 2.3 s apart, stops
#: short of the minimum and keeps a fill time 2e-3 above it (docs/method.md §7).
DEFAULT_ENVELOPE_POINTS = limits.MONTE_CARLO_ENVELOPE_POINTS
DEFAULT_ENVELOPE_REFINE = limits.MONTE_CARLO_ENVELOPE_REFINE
#: Fields a trajectory gives, which a sample along it therefore cannot draw.
ALONG_TRAJECTORY_REFUSED = {
    "flight.mach": "the Mach number along a trajectory is the trajectory's",
    "flight.speed_of_sound": "the flight speed along a trajectory is the trajectory's (its "
                             "speed, else the standard atmosphere at its altitude)",
}
Q_SCALE_FIELD = "flight.reference_lambda"


@dataclass(frozen=True, eq=False)
class EnvelopePlan:
    """The flight a study's samples run along, and what every sample shares on it.

    Attributes:
        trajectory: the flight (q(t), M(t), …; core.flight.trajectory).
        points: the flight times asked for (core.flight.flight_times keeps every
            characteristic time past it). times: the flight times every sample evaluates, s.
            reasons: why each was chosen.
        refine: golden-section evaluations of each sample's smallest margin.
        lambda_max: the boundary's search limit, N, the same for every sample (the nominal
            envelope's: 10 × the largest λ of the flight, the sweep and the reference λ).
        mach_step: the Mach grid's spacing.
        nodes: the node solutions of the Mach grid over the flight's Mach range (None when
            an input changes the outline: each sample solves its own grid then).
        source, sha256: the trajectory file's name and digest (recorded in the summary).
    """

    trajectory: Trajectory
    points: int
    times: tuple[float, ...]
    reasons: tuple[str, ...]
    refine: int
    lambda_max: float
    mach_step: float
    nodes: dict[float, StationLoads] | None
    source: str = ""
    sha256: str | None = None

    def document(self) -> dict[str, Any]:
        return {"trajectory": self.source, "trajectory_sha256": self.sha256,
                "points_requested": self.points, "times_s": list(self.times),
                "reasons": list(self.reasons),
                "refine_evaluations": self.refine, "lambda_max_N": self.lambda_max,
                "mach_step": self.mach_step,
                "shared_mach_nodes": None if self.nodes is None else sorted(self.nodes),
                "margin_over": "the computed envelope points (a Mach number no aerodynamic "
                               "method covers is not computed)",
                "q_scale": f"a scale drawn on {Q_SCALE_FIELD} scales q(t) over the whole "
                           "flight"}


@dataclass(frozen=True, eq=False)
class StudyPlan:
    """Everything a sample needs, built once and shared by every worker.

    Attributes:
        vehicle: the nominal vehicle, with its ``uncertainty`` section. seed: the study's seed.
        resolution: the panel mesh preset. method: the gust response's stepping.
        aero_damping: the plunge term (None: the vehicle file's analysis.aero_damping).
        loads: the nominal station loads when no input changes the geometry or the Mach
            number (else None: each sample solves its own panels).
        basis: the nominal modal basis when no input changes the structure (else None).
        envelope: the flight every sample runs along (None: the file's flight point).
    """

    vehicle: Vehicle
    seed: int
    resolution: str = "default"
    method: str = DEFAULT_METHOD
    aero_damping: bool | None = None
    loads: StationLoads | None = None
    basis: ModalBasis | None = None
    envelope: EnvelopePlan | None = None

    @property
    def model(self) -> UncertaintyModel:
        assert self.vehicle.uncertainty is not None
        return self.vehicle.uncertainty

    @property
    def panel_solve_per_sample(self) -> bool:
        """True when every sample solves its own panels (a geometry or Mach input)."""
        if self.envelope is not None:
            return self.envelope.nodes is None
        return self.loads is None


def make_plan(vehicle: Vehicle, seed: int, *, resolution: str = "default",
              method: str = DEFAULT_METHOD, aero_damping: bool | None = None,
              progress: Callable[[int, int], None] | None = None,
              trajectory: Trajectory | None = None, points: int = DEFAULT_ENVELOPE_POINTS,
              refine: int = DEFAULT_ENVELOPE_REFINE, mach_step: float | None = None,
              trajectory_sha256: str | None = None) -> StudyPlan:
    """The :class:`StudyPlan` of ``vehicle`` (which must carry an uncertainty section): the
    shared panel loads (``progress(done, total)``: their influence rows, or with a trajectory
    the Mach grid's node solves) and modal basis computed here, once, with one BLAS thread as
    every sample is. With ``trajectory`` every sample runs the envelope along it at about
    ``points`` flight times with ``refine`` refinement evaluations (see the module
    docstring); ``mach_step``: the Mach grid's spacing (default core.aero.mach_grid's)."""
    from launchdiv_ros.core.aero import station_loads
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.pipeline import flight_speed_of

    if vehicle.uncertainty is None:
        raise InputError(f"{printable(vehicle.source or vehicle.name, 200)}: has no uncertainty "
                         "section; a Monte Carlo study draws the inputs it lists "
                         "(docs/vehicle-config.md)")
    for drawn in vehicle.uncertainty.inputs:
        if drawn.name in COLUMNS:
            raise ConfigError(f"uncertainty.parameters[{drawn.parameter}].name", drawn.name,
                              "is a column of the sample table already; choose another name")
    if trajectory is not None:
        envelope = _envelope_plan(vehicle, trajectory, points, refine, resolution, mach_step,
                                  trajectory_sha256, progress)
        return StudyPlan(vehicle, int(seed), resolution, method, aero_damping, None, None,
                         envelope)
    flight_speed_of(vehicle, aero_damping)  # refuses the damping at Mach 0 before any work
    stages = vehicle.uncertainty.stages
    with threadpool_limits(1):
        loads = None if AERO in stages else station_loads(vehicle, resolution=resolution,
                                                          progress=progress)
        basis = None if STRUCTURE in stages else modal_basis(vehicle.structure,
                                                             count=vehicle.analysis.modes)
    return StudyPlan(vehicle, int(seed), resolution, method, aero_damping, loads, basis)


def _envelope_plan(vehicle: Vehicle, trajectory: Trajectory, points: int, refine: int,
                   resolution: str, mach_step: float | None, sha256: str | None,
                   progress: Callable[[int, int], None] | None) -> EnvelopePlan:
    """The flight times, the search limit and (no outline drawn) the Mach grid's node solves
    over every Mach number the flight passes between its first and last evaluated time."""
    from launchdiv_ros.core.aero.mach_grid import DEFAULT_MACH_STEP, MachLoadsTable
    from launchdiv_ros.core.envelope import fraction_source, mach_edges, search_limit, snap_mach
    from launchdiv_ros.core.flight.flight_times import flight_times

    assert vehicle.uncertainty is not None
    for drawn in vehicle.uncertainty.inputs:
        where = f"uncertainty.parameters[{drawn.parameter}].field"
        if drawn.field in ALONG_TRAJECTORY_REFUSED:
            raise ConfigError(where, drawn.field, "cannot be drawn along a trajectory "
                              f"(--trajectory): {ALONG_TRAJECTORY_REFUSED[drawn.field]}")
        if drawn.field == Q_SCALE_FIELD and drawn.target.mode != SCALE:
            raise ConfigError(where, drawn.field, "takes only scale along a trajectory "
                              "(--trajectory): the drawn factor scales q(t) over the flight, "
                              "and a shift in N has no meaning where λ changes by orders of "
                              "magnitude")
    count = int(points)
    if not 2 <= count <= limits.MAX_ENVELOPE_POINTS:
        raise InputError(f"--points = {points}: must be in [2, {limits.MAX_ENVELOPE_POINTS}]")
    evaluations = int(refine)
    if not 0 <= evaluations <= limits.MAX_MONTE_CARLO_ENVELOPE_REFINE:
        raise InputError(f"--refine = {refine}: must be in "
                         f"[0, {limits.MAX_MONTE_CARLO_ENVELOPE_REFINE}]")
    step = DEFAULT_MACH_STEP if mach_step is None else float(mach_step)
    fractions = fraction_source(vehicle, trajectory)  # refuses a burning vehicle with no schedule
    chosen = flight_times(trajectory, fractions.at_rows, count, mach_edges())
    times = tuple(c.time_s for c in chosen)
    nodes = None
    if AERO not in vehicle.uncertainty.stages:
        table = MachLoadsTable(vehicle, resolution, step)
        # Every row between the first and the last evaluated time: a refinement may land
        # anywhere between two evaluated times, whichever point is a sample's minimum.
        inside = (trajectory.time >= times[0]) & (trajectory.time <= times[-1])
        machs = [snap_mach(float(np.interp(t, trajectory.time, trajectory.mach)))
                 for t in times] + [snap_mach(float(m)) for m in trajectory.mach[inside]]
        with threadpool_limits(1):
            table.prefetch(machs, progress)
        nodes = table.solved
    return EnvelopePlan(trajectory, count, times, tuple(c.reason for c in chosen), evaluations,
                        search_limit(vehicle, trajectory), step, nodes,
                        Path(trajectory.source).name if trajectory.source else "", sha256)


#: The outputs of a sample, in the sample table's column order (NaN or None where not found).
OUTPUTS = ("lambda_boundary_N", "boundary_kind", "margin_percent", "lambda_div_criterion_N",
           "criterion_margin_percent", "lambda_max_N", "reference_lambda_N",
           "first_elastic_rad_s", "cn_alpha_per_rad", "x_cp_m", "x_cg_m", "compare_time_s",
           "minimum_time_s", "minimum_mach", "minimum_propellant_fraction", "points_computed")

#: Every column of the sample table but the inputs (which follow "error").
COLUMNS = ("sample", "status", "error", *OUTPUTS)


@dataclass(frozen=True)
class SampleResult:
    """One sample: its ``index``, drawn ``inputs`` (in the model's input order), ``status``
    (ok or failed, with the one-line ``error``) and outputs (NaN where none was found):

    lambda_boundary_N (the exact boundary, N; NaN: none up to lambda_max_N), boundary_kind,
    margin_percent ((λ_boundary − λ_ref)/λ_ref, percent: the verdict's), lambda_div_criterion_N
    (the slope criterion over the file's λ sweep; NaN: not bracketed), criterion_margin_percent,
    lambda_max_N (the boundary's search limit), reference_lambda_N (λ_ref, N),
    first_elastic_rad_s, cn_alpha_per_rad (the vehicle's C_Nα), x_cp_m, x_cg_m (m from the
    nose tip), compare_time_s (the criterion's t_compare); minimum_time_s (s),
    minimum_mach, minimum_propellant_fraction: where the margin was taken (at the flight
    point: NaN, flight.mach, NaN), points_computed: the flight times with a result (1 at the
    flight point).

    Along a trajectory every output but lambda_max_N and points_computed is the sample's at
    its minimum: the boundary, the criterion and the modes of that flight time, its λ = q·A_ref
    as reference_lambda_N (with no boundary at any point: NaN, and reference_lambda_N the
    largest λ of the computed points, which a censored sample's margin is counted against).
    """

    index: int
    inputs: tuple[float, ...]
    status: str
    error: str | None = None
    lambda_boundary_N: float = math.nan  # noqa: N815 (λ in N)
    boundary_kind: str | None = None
    margin_percent: float = math.nan
    lambda_div_criterion_N: float = math.nan  # noqa: N815
    criterion_margin_percent: float = math.nan
    lambda_max_N: float = math.nan  # noqa: N815
    reference_lambda_N: float = math.nan  # noqa: N815
    first_elastic_rad_s: float = math.nan
    cn_alpha_per_rad: float = math.nan
    x_cp_m: float = math.nan
    x_cg_m: float = math.nan
    compare_time_s: float = math.nan
    minimum_time_s: float = math.nan
    minimum_mach: float = math.nan
    minimum_propellant_fraction: float = math.nan
    points_computed: float = math.nan

    @property
    def ok(self) -> bool:
        return self.status == OK

    @property
    def censored(self) -> bool:
        """An ok sample whose boundary lies beyond its search limit (stable up to λ_max)."""
        return self.ok and not math.isfinite(self.lambda_boundary_N)

    def fingerprint(self) -> bytes:
        """Every field of the sample, the floats by their bits (NaN included): two results are
        the same result bit for bit when their fingerprints are equal."""
        parts = []
        for name in ("index", "inputs", "status", "error", *OUTPUTS):
            value = getattr(self, name)
            if isinstance(value, float):
                parts.append(struct.pack("<d", value))
            elif isinstance(value, tuple):
                parts.append(struct.pack(f"<{len(value)}d", *value))
            else:
                parts.append(repr(value).encode())
        return b"\x1f".join(parts)

    def row(self) -> dict[str, Any]:
        """The sample's columns of the sample table but the inputs, by name."""
        return {"sample": self.index, "status": self.status, "error": self.error,
                **{name: getattr(self, name) for name in OUTPUTS}}


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _analyse(plan: StudyPlan, values: FloatArray, index: int) -> dict[str, Any]:
    from launchdiv_ros.core.aero import station_loads
    from launchdiv_ros.core.io import vehicle_from_mapping
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.pipeline import Prepared, margin_percent, run_divergence
    from launchdiv_ros.core.response import check_inputs

    model = plan.model
    changes = model.changes(values)
    with warnings.catch_warnings():
        # The nominal file's warnings were shown once when it was read; a sample repeats them.
        warnings.simplefilter("ignore")
        vehicle = vehicle_from_mapping(perturbed_mapping(model.nominal, changes),
                                       source=f"{plan.vehicle.source}#sample{index}")
    if plan.envelope is not None:
        return _analyse_envelope(plan, plan.envelope, vehicle, changes)
    loads = plan.loads if plan.loads is not None else station_loads(
        vehicle, resolution=plan.resolution)
    loads = perturbed_loads(loads, changes)
    basis = plan.basis if plan.basis is not None else modal_basis(
        vehicle.structure, count=vehicle.analysis.modes)
    check_inputs(basis, loads)
    report = run_divergence(vehicle, prepared=Prepared(loads, basis), method=plan.method,
                            with_alpha_study=False, aero_damping=plan.aero_damping)
    boundary = report.boundary
    reference = report.reference_lambda
    lam = boundary.lambda_N
    return {
        "lambda_boundary_N": _nan(lam),
        "boundary_kind": boundary.kind,
        "margin_percent": math.nan if lam is None else float(margin_percent(lam, reference)),
        "lambda_div_criterion_N": _nan(report.sweep.lambda_div),
        "criterion_margin_percent": _nan(report.sweep.margin_percent),
        "lambda_max_N": float(boundary.lambda_max),
        "reference_lambda_N": float(reference),
        "first_elastic_rad_s": float(basis.frequencies[2]) if basis.count > 2 else math.nan,
        "cn_alpha_per_rad": loads.total_cn_alpha,
        "x_cp_m": loads.x_cp,
        "x_cg_m": vehicle.structure.centre_of_mass,
        "compare_time_s": float(report.compare_time),
        "minimum_mach": float(vehicle.flight.mach),
        "points_computed": 1.0,
    }


def q_scale(changes: Sequence[tuple[Target, float]]) -> float:
    """The product of the factors drawn on flight.reference_lambda: q(t)'s along a
    trajectory (1 when none is drawn)."""
    factor = 1.0
    for where, drawn in changes:
        if where.path == Q_SCALE_FIELD:
            factor *= drawn
    return factor


def _analyse_envelope(plan: StudyPlan, flight: EnvelopePlan, vehicle: Vehicle,
                      changes: Sequence[tuple[Target, float]]) -> dict[str, Any]:
    from dataclasses import replace

    from launchdiv_ros.core.aero.mach_grid import MachLoadsTable
    from launchdiv_ros.core.envelope import boundary_minimum, flight_envelope, margin

    table = MachLoadsTable(vehicle, plan.resolution, flight.mach_step, nodes=flight.nodes,
                           transform=lambda loads: perturbed_loads(loads, changes))
    trajectory = flight.trajectory
    factor = q_scale(changes)
    if factor != 1.0:
        trajectory = replace(trajectory, dynamic_pressure=trajectory.dynamic_pressure * factor)
    envelope = flight_envelope(vehicle, trajectory, times=flight.times, refine=flight.refine,
                               lambda_max=flight.lambda_max, resolution=plan.resolution,
                               mach_step=flight.mach_step, method=plan.method,
                               aero_damping=plan.aero_damping, criterion=False,
                               loads_table=table)
    computed = [p for p in envelope.points if not p.transonic]
    if not computed:
        raise InputError("no evaluated flight time has a Mach number an aerodynamic method "
                         "covers: nothing to assess")
    outputs: dict[str, Any] = {"lambda_max_N": float(flight.lambda_max),
                               "points_computed": float(len(computed))}
    lowest = boundary_minimum(envelope.points)
    if lowest.margin is None:  # no boundary up to λ_max anywhere: a censored sample
        outputs["reference_lambda_N"] = max(p.lambda_N for p in computed)
        return outputs
    point = next(p for p in envelope.points
                 if p.time_s == lowest.time_s and p.margin_boundary == lowest.margin)
    result = envelope.solver.with_criterion(point.result)
    state = envelope.solver.modes(point.propellant_fraction)
    loads = table.loads_at(point.mach)
    outputs.update({
        "lambda_boundary_N": _nan(result.lambda_boundary_N),
        "boundary_kind": result.boundary_kind,
        "margin_percent": 100.0 * lowest.margin,
        "lambda_div_criterion_N": _nan(result.lambda_criterion_N),
        "criterion_margin_percent": math.nan if result.lambda_criterion_N is None
        else 100.0 * _nan(margin(result.lambda_criterion_N, point.lambda_N)),
        "reference_lambda_N": float(point.lambda_N),
        "first_elastic_rad_s": _nan(result.first_elastic_rad_s),
        "cn_alpha_per_rad": loads.total_cn_alpha,
        "x_cp_m": loads.x_cp,
        "x_cg_m": state.structure.centre_of_mass,
        "compare_time_s": _nan(result.compare_time_s),
        "minimum_time_s": _nan(point.time_s),
        "minimum_mach": float(point.mach),
        "minimum_propellant_fraction": float(point.propellant_fraction),
    })
    return outputs


def _sample(plan: StudyPlan, index: int) -> SampleResult:
    values = plan.model.draw(plan.seed, index)
    inputs = tuple(float(v) for v in values)
    try:
        outputs = _analyse(plan, values, index)
    except Exception as err:
        text = printable(f"{type(err).__name__}: {err}", 400)
        return SampleResult(index, inputs, FAILED, text)
    return SampleResult(index, inputs, OK, None, **outputs)


def analyse_sample(plan: StudyPlan, index: int) -> SampleResult:
    """Sample ``index`` of the study: its inputs, its vehicle, its boundary, criterion and
    margin. Whatever a sample raises is recorded as ``failed`` with its inputs and the error on
    one line, never raised: one bad draw does not stop a study."""
    with threadpool_limits(1):
        return _sample(plan, index)


def analyse_batch(plan: StudyPlan, start: int, stop: int) -> list[SampleResult]:
    """Samples start … stop − 1, in order (one task of the engine), each as
    :func:`analyse_sample` gives it (one BLAS thread, set once for the batch)."""
    with threadpool_limits(1):
        return [_sample(plan, index) for index in range(int(start), int(stop))]


def lost_sample(plan: StudyPlan, index: int, reason: str) -> SampleResult:
    """Sample ``index`` as failed with ``reason`` (a worker lost with its batch): its inputs
    are drawn again, since they depend on the seed and the index only."""
    inputs = tuple(float(v) for v in plan.model.draw(plan.seed, index))
    return SampleResult(index, inputs, FAILED, printable(reason, 400))


@dataclass(frozen=True)
class FailedSample:
    """A sample that raised: its index, the one-line error and its inputs by name."""

    index: int
    error: str
    inputs: dict[str, float]

    def document(self) -> dict[str, Any]:
        return {"index": self.index, "error": self.error, "inputs": dict(self.inputs)}


@dataclass(frozen=True)
class StudySummary:
    """The result of a Monte Carlo study, independent of how and where it ran.

    Attributes:
        vehicle: the vehicle's name. samples: N drawn. seed: the study's seed.
        completed: samples that ran to a result. failed: those that raised (listed up to
        LISTED_FAILURES; ``failed_count`` all of them).
        lambda_boundary: the exact boundary, N. lambda_div_criterion: the slope criterion's
        λ_div, N (over the samples whose sweep brackets it). margin: the verdict's margin,
        percent, on ``margin_basis``. censored: completed samples with no boundary up to their
        λ_max (not in the λ and margin statistics; counted as not below a threshold that their
        margin at λ_max exceeds, else as below). criterion_unbracketed: samples whose sweep
        does not bracket λ_div.
        below_zero, below_threshold: P(margin < 0) and P(margin < threshold_percent), with
        Clopper–Pearson intervals (below_threshold None without a threshold).
        sensitivity: (input name, Spearman ρ with the margin), by |ρ| descending;
        sensitivity_noise: the |ρ| that independent inputs stay below at 95 %.
        inputs: the inputs' documents. settings: the analysis options and the source.
        minimum_at: along a trajectory, the distributions of the time (s), the Mach number and
            the propellant fraction of each sample's minimum (None at the flight point).
    """

    vehicle: str
    samples: int
    seed: int
    completed: int
    lambda_boundary: statistics.Summary
    lambda_div_criterion: statistics.Summary
    margin: statistics.Summary
    below_zero: statistics.Probability
    below_threshold: statistics.Probability | None
    threshold_percent: float | None
    sensitivity: tuple[tuple[str, float | None], ...]
    sensitivity_noise: float | None
    censored: int
    criterion_unbracketed: int
    failed: tuple[FailedSample, ...]
    failed_count: int
    inputs: tuple[dict[str, Any], ...] = ()
    settings: dict[str, Any] = field(default_factory=dict)
    margin_basis: str = MARGIN_BASIS
    minimum_at: dict[str, statistics.Summary] | None = None

    def document(self) -> dict[str, Any]:
        """The JSON document of ``launchdiv montecarlo --json`` (SI units; margins in percent).
        Nothing in it depends on the number of workers, the scheduler or the wall time."""
        threshold = None if self.below_threshold is None else {
            "threshold_percent": self.threshold_percent, **self.below_threshold.document()}
        return {
            "vehicle": self.vehicle,
            "samples": self.samples,
            "seed": self.seed,
            "completed": self.completed,
            "lambda_boundary_N": self.lambda_boundary.document(),
            "lambda_div_criterion_N": {**self.lambda_div_criterion.document(),
                                       "unbracketed": self.criterion_unbracketed},
            "margin": {"basis": self.margin_basis, "unit": "percent",
                       "over": "flight point" if self.minimum_at is None
                       else "envelope minimum", **self.margin.document()},
            "minimum_at": None if self.minimum_at is None else {
                key: value.document() for key, value in self.minimum_at.items()},
            "censored": self.censored,
            "probability_margin_below_zero": self.below_zero.document(),
            "probability_margin_below_threshold": threshold,
            "sensitivity": [{"field": name, "index": value} for name, value in self.sensitivity],
            "sensitivity_method": "Spearman rank correlation of each input with the margin",
            "sensitivity_noise_level": self.sensitivity_noise,
            "percentile_method": statistics.PERCENTILE_METHOD,
            "failed": {"count": self.failed_count,
                       "samples": [f.document() for f in self.failed]},
            "inputs": list(self.inputs),
            "settings": dict(self.settings),
        }


def summarise_study(plan: StudyPlan, results: Sequence[SampleResult], *,
                    threshold_percent: float | None = None,
                    settings: dict[str, Any] | None = None) -> StudySummary:
    """The :class:`StudySummary` of ``results`` (any order: sorted by index here)."""
    ordered = sorted(results, key=lambda r: r.index)
    names = plan.model.names
    done = [r for r in ordered if r.ok]
    broken = [r for r in ordered if not r.ok]
    found = [r for r in done if not r.censored]
    margin = np.array([r.margin_percent for r in done])
    # A censored sample's margin is above its λ_max's: +inf ranks it above every found one.
    ranked_margin = np.where(np.isfinite(margin), margin, math.inf)
    below_zero = statistics.clopper_pearson(int(np.sum(ranked_margin < 0.0)), len(done))
    below = None
    if threshold_percent is not None:
        limit = float(threshold_percent)
        at_max = np.array([100.0 * (r.lambda_max_N - r.reference_lambda_N)
                           / r.reference_lambda_N for r in done])
        # A censored sample counts as below unless its margin at λ_max already clears the
        # threshold (the conservative reading of an unknown).
        hits = np.where(np.isfinite(margin), margin < limit, at_max <= limit)
        below = statistics.clopper_pearson(int(np.sum(hits)), len(done))
    inputs = np.array([r.inputs for r in done]).reshape(len(done), len(names))
    rho = statistics.spearman(inputs, ranked_margin) if done else np.full(len(names), np.nan)
    base = {"resolution": plan.resolution, "method": plan.method,
            "aero_damping": plan.aero_damping if plan.aero_damping is not None
            else plan.vehicle.analysis.aero_damping,
            "panel_solve_per_sample": plan.panel_solve_per_sample,
            "modes": plan.vehicle.analysis.modes,
            "compare_time_rule": plan.vehicle.analysis.compare_time_rule,
            "lambda_sweep_N": list(plan.vehicle.analysis.lambda_values),
            "reference_lambda_N": plan.vehicle.flight.reference_lambda,
            "envelope": None}
    minimum_at = None
    if plan.envelope is not None:
        base.update(reference_lambda_N=None, envelope=plan.envelope.document())
        minimum_at = {key: statistics.summarise([getattr(r, f"minimum_{key}") for r in found])
                      for key in ("time_s", "mach", "propellant_fraction")}
    return StudySummary(
        vehicle=plan.vehicle.name,
        samples=len(ordered),
        seed=plan.seed,
        completed=len(done),
        lambda_boundary=statistics.summarise([r.lambda_boundary_N for r in found]),
        lambda_div_criterion=statistics.summarise([r.lambda_div_criterion_N for r in done]),
        margin=statistics.summarise([r.margin_percent for r in found]),
        below_zero=below_zero,
        below_threshold=below,
        threshold_percent=None if threshold_percent is None else float(threshold_percent),
        sensitivity=tuple(statistics.ranked(names, rho)),
        sensitivity_noise=statistics.noise_level(len(done)),
        censored=len(done) - len(found),
        criterion_unbracketed=sum(1 for r in done if not math.isfinite(r.lambda_div_criterion_N)),
        failed=tuple(FailedSample(r.index, r.error or "", dict(zip(names, r.inputs, strict=True)))
                     for r in broken[:LISTED_FAILURES]),
        failed_count=len(broken),
        inputs=tuple(plan.model.document()),
        settings={**base, **(settings or {})},
        minimum_at=minimum_at,
    )
