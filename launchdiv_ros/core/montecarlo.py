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

The flight point is the vehicle file's (flight.mach, flight.reference_lambda). A flight envelope
(a trajectory's points) plugs in at :func:`analyse_sample`: the loads at each point's Mach are
shared inputs like the one point's today, and a sample's margin is the smallest over the points.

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
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from launchdiv_ros.core import statistics
from launchdiv_ros.core.errors import ConfigError, InputError, printable
from launchdiv_ros.core.perturbation import AERO, STRUCTURE, perturbed_loads, perturbed_mapping
from launchdiv_ros.core.response import DEFAULT_METHOD

if TYPE_CHECKING:
    from launchdiv_ros.core.loads import StationLoads
    from launchdiv_ros.core.modal import ModalBasis
    from launchdiv_ros.core.uncertainty import UncertaintyModel
    from launchdiv_ros.core.vehicle import Vehicle

FloatArray = NDArray[np.float64]

OK, FAILED = "ok", "failed"
MARGIN_BASIS = "stability_boundary"
#: The failed samples a summary lists one by one (every one is in the sample table).
LISTED_FAILURES = 1000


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
    """

    vehicle: Vehicle
    seed: int
    resolution: str = "default"
    method: str = DEFAULT_METHOD
    aero_damping: bool | None = None
    loads: StationLoads | None = None
    basis: ModalBasis | None = None

    @property
    def model(self) -> UncertaintyModel:
        assert self.vehicle.uncertainty is not None
        return self.vehicle.uncertainty

    @property
    def panel_solve_per_sample(self) -> bool:
        """True when every sample solves its own panels (a geometry or Mach input)."""
        return self.loads is None


def make_plan(vehicle: Vehicle, seed: int, *, resolution: str = "default",
              method: str = DEFAULT_METHOD, aero_damping: bool | None = None,
              progress: Callable[[int, int], None] | None = None) -> StudyPlan:
    """The :class:`StudyPlan` of ``vehicle`` (which must carry an uncertainty section): the
    shared panel loads (``progress(done, total)``: their influence rows) and modal basis
    computed here, once, with one BLAS thread as every sample is."""
    from launchdiv_ros.core.aero import station_loads
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.pipeline import flight_speed_of

    if vehicle.uncertainty is None:
        raise InputError(f"{printable(vehicle.source or vehicle.name, 200)}: has no uncertainty "
                         "section; a Monte Carlo study draws the inputs it lists "
                         "(docs/vehicle-config.md)")
    flight_speed_of(vehicle, aero_damping)  # refuses the damping at Mach 0 before any work
    for drawn in vehicle.uncertainty.inputs:
        if drawn.name in COLUMNS:
            raise ConfigError(f"uncertainty.parameters[{drawn.parameter}].name", drawn.name,
                              "is a column of the sample table already; choose another name")
    stages = vehicle.uncertainty.stages
    with threadpool_limits(1):
        loads = None if AERO in stages else station_loads(vehicle, resolution=resolution,
                                                          progress=progress)
        basis = None if STRUCTURE in stages else modal_basis(vehicle.structure,
                                                             count=vehicle.analysis.modes)
    return StudyPlan(vehicle, int(seed), resolution, method, aero_damping, loads, basis)


#: The outputs of a sample, in the sample table's column order (NaN or None where not found).
OUTPUTS = ("lambda_boundary_N", "boundary_kind", "margin_percent", "lambda_div_criterion_N",
           "criterion_margin_percent", "lambda_max_N", "reference_lambda_N",
           "first_elastic_rad_s", "cn_alpha_per_rad", "x_cp_m", "x_cg_m", "compare_time_s")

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
    nose tip), compare_time_s (the criterion's t_compare).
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
    }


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
                       **self.margin.document()},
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
            "reference_lambda_N": plan.vehicle.flight.reference_lambda}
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
    )
