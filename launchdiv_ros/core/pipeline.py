"""From a vehicle to its divergence report: the one path the CLI and the ROS nodes both take.

``prepare`` computes the two expensive inputs once (the panel-method station loads and the TMM
modal basis); ``run_response`` and ``run_divergence`` then only step the modal system. The
``*_document`` functions give the JSON documents of ``launchdiv respond`` and
``launchdiv divergence`` (SI units, the unit in every key).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from launchdiv_ros.core.divergence import (
    AlphaStudy,
    DivergenceSweep,
    alpha_study,
    divergence_sweep,
    margin_percent,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import AERO_COUPLINGS, ModalAeroMatrices, StationLoads
from launchdiv_ros.core.response import (
    DEFAULT_METHOD,
    GustResponse,
    Method,
    check_inputs,
    simulate_gust,
)
from launchdiv_ros.core.stability import StabilityBoundary, stability_boundary

if TYPE_CHECKING:
    from launchdiv_ros.core.modal import ModalBasisLike
    from launchdiv_ros.core.vehicle import Vehicle

# The stability boundary is searched up to this multiple of the largest λ of interest (N).
BOUNDARY_SEARCH_FACTOR = 10.0
# The slope criterion's λ_div and the exact boundary are called in agreement within this
# relative difference. With compare_time auto the criterion lands within 3.2 % of the boundary
# on three vehicles of first elastic periods 14 ms to 211 ms (docs/method.md §4); past 5 % the
# criterion was read at an instant that does not track the boundary, and a warning says so.
AGREEMENT_TOLERANCE = 0.05


@dataclass(frozen=True, eq=False)
class Prepared:
    """The station load slopes and the modal basis of one vehicle at one Mach number, and with
    the panel coupling its generalised aerodynamic matrices (None: the strip coupling)."""

    loads: StationLoads
    basis: ModalBasisLike  # launchdiv_ros.core.modal.ModalBasis
    matrices: ModalAeroMatrices | None = None

    @property
    def aero_coupling(self) -> str:
        """"strip" or "panel": how the modal loads see the deformed vehicle."""
        return "strip" if self.matrices is None else self.matrices.coupling


def aero_coupling_of(vehicle: Vehicle, aero_coupling: str | None,
                     option: str = "--aero-coupling") -> str:
    """``aero_coupling`` (strip or panel; InputError naming ``option`` otherwise), or the
    vehicle file's analysis.aero_coupling when None."""
    if aero_coupling is None:
        return vehicle.analysis.aero_coupling
    if aero_coupling not in AERO_COUPLINGS:
        raise InputError(f"{option} = {aero_coupling!r}: must be one of "
                         f"{', '.join(AERO_COUPLINGS)}")
    return aero_coupling


def prepare(vehicle: Vehicle, resolution: str = "default", mach: float | None = None,
            progress: Callable[[int, int], None] | None = None,
            aero_coupling: str | None = None) -> Prepared:
    """Panel-method station loads (at ``mach``, default the flight Mach) and the modal basis
    (``vehicle.analysis.modes`` modes, rigid two first) of a vehicle; checks they share stations.
    With ``aero_coupling`` "panel" (None: the vehicle file's analysis.aero_coupling) also the
    panel coupling's matrices, from the same factorisation as the loads.
    ``progress(done, total)``: the panel solve's influence rows assembled.
    """
    # Imported here: the aerodynamics and the TMM are separate packages, and the response core
    # must stay importable (and testable on analytic bases) without them.
    from launchdiv_ros.core.aero import station_loads
    from launchdiv_ros.core.aero.methods import check_panel_coupling, modal_matrices
    from launchdiv_ros.core.modal import modal_basis

    coupling = aero_coupling_of(vehicle, aero_coupling)
    m = float(vehicle.flight.mach if mach is None else mach)
    field = "analysis.aero_coupling" if aero_coupling is None else "--aero-coupling"
    if coupling == "panel":  # refused before the solve, not after it
        check_panel_coupling(m, field)
    loads = station_loads(vehicle, mach=m, resolution=resolution, progress=progress)
    basis = modal_basis(vehicle.structure, count=vehicle.analysis.modes)
    check_inputs(basis, loads)
    matrices = None
    if coupling == "panel":
        matrices = modal_matrices(vehicle, basis, m, resolution, field)
    return Prepared(loads=loads, basis=basis, matrices=matrices)


def _ready(vehicle: Vehicle, prepared: Prepared | None, resolution: str,
           aero_coupling: str | None) -> Prepared:
    """``prepared`` when it carries the coupling asked for, else prepared anew (the loads and the
    basis reused when given)."""
    coupling = aero_coupling_of(vehicle, aero_coupling)
    if prepared is None:
        return prepare(vehicle, resolution, aero_coupling=coupling)
    if prepared.aero_coupling == coupling:
        return prepared
    if coupling == "strip":
        return Prepared(loads=prepared.loads, basis=prepared.basis)
    from launchdiv_ros.core.aero.methods import modal_matrices

    field = "analysis.aero_coupling" if aero_coupling is None else "--aero-coupling"
    matrices = modal_matrices(vehicle, prepared.basis, prepared.loads.mach, resolution, field)
    return Prepared(loads=prepared.loads, basis=prepared.basis, matrices=matrices)


def flight_speed_of(vehicle: Vehicle, aero_damping: bool | None) -> float | None:
    """U∞ (m/s) when the aerodynamic damping is on (``aero_damping``, or the vehicle file's
    analysis.aero_damping when None), else None. InputError when the vehicle flies at Mach 0."""
    wanted = vehicle.analysis.aero_damping if aero_damping is None else bool(aero_damping)
    if not wanted:
        return None
    if not vehicle.flight.speed > 0.0:
        raise InputError(f"--aero-damping: needs flight.mach > 0 (flight.mach = "
                         f"{vehicle.flight.mach:g}; the plunge term ẏ/U∞ divides by the speed)")
    return float(vehicle.flight.speed)


def _alpha_rad(vehicle: Vehicle, alpha_deg: float | None) -> tuple[float, float]:
    from launchdiv_ros.core.vehicle import check_alpha_deg

    if alpha_deg is None:
        degrees = float(vehicle.flight.alpha_deg)
    else:
        degrees = check_alpha_deg("alpha_deg", alpha_deg)
    return degrees, math.radians(degrees)


def run_response(
    vehicle: Vehicle,
    lambda_N: float,
    alpha_deg: float | None = None,
    resolution: str = "default",
    *,
    prepared: Prepared | None = None,
    method: Method = DEFAULT_METHOD,
    aero_damping: bool | None = None,
    aero_coupling: str | None = None,
) -> GustResponse:
    """Gust response of a vehicle at λ (N) and α0 (deg; default flight.alpha_deg), over the
    analysis time grid (analysis.time_step, analysis.end_time, s); ``aero_damping`` and
    ``aero_coupling`` None take the vehicle file's analysis.aero_damping and
    analysis.aero_coupling."""
    speed = flight_speed_of(vehicle, aero_damping)
    ready = _ready(vehicle, prepared, resolution, aero_coupling)
    _, alpha0 = _alpha_rad(vehicle, alpha_deg)
    analysis = vehicle.analysis
    return simulate_gust(
        ready.basis, ready.loads, lambda_N, alpha0, analysis.time_step, analysis.end_time, method,
        flight_speed=speed, matrices=ready.matrices,
    )


@dataclass(frozen=True)
class Verdict:
    """The headline of a divergence result: which λ the verdict and the margin use, and why.

    Attributes:
        source: "stability_boundary" (the exact boundary of the linear model, whenever it finds
            one), "criterion" (the slope criterion's λ_div, when the boundary finds nothing up
            to its λ_max but the criterion brackets a change) or None (neither finds one).
        lambda_N: the headline λ, N (None when neither finds one). kind: the boundary's kind,
            or None. margin_percent: (λ − λ_ref)/λ_ref, percent, or None.
        reason: one line.
    """

    source: str | None
    lambda_N: float | None  # noqa: N815 (the paper's symbol λ, in N)
    kind: str | None
    margin_percent: float | None
    reason: str


@dataclass(frozen=True)
class Agreement:
    """How the slope criterion's λ_div compares with the exact boundary.

    Attributes:
        relative_difference: (λ_div − λ_boundary)/λ_boundary, or None when not comparable.
        tolerance: AGREEMENT_TOLERANCE. agree: |difference| ≤ tolerance (None when not
        comparable). warning: one line when they disagree (or one finds what the other does not
        where it looked), else None.
    """

    relative_difference: float | None
    tolerance: float
    agree: bool | None
    warning: str | None


def headline(lambda_div: float | None, boundary: StabilityBoundary, reference: float) -> Verdict:
    """The headline verdict (docs/method.md §4): the exact boundary when it finds one; the
    slope criterion's ``lambda_div`` (None when the sweep does not bracket it) when only it does;
    else none. λ in N; the margin against ``reference`` (λ_ref, N)."""
    if boundary.lambda_N is not None:
        return Verdict("stability_boundary", boundary.lambda_N, boundary.kind,
                       margin_percent(boundary.lambda_N, reference),
                       f"exact boundary of the linear model ({boundary.kind})")
    if lambda_div is not None:
        return Verdict("criterion", lambda_div, None, margin_percent(lambda_div, reference),
                       f"slope criterion: the exact boundary finds none up to "
                       f"{boundary.lambda_max:g} N")
    return Verdict(None, None, None, None,
                   f"neither the criterion (not bracketed) nor the exact boundary (none up to "
                   f"{boundary.lambda_max:g} N) finds a λ")


def agreement(lambda_div: float | None, swept: Sequence[float], boundary: StabilityBoundary,
              compare_time: float, tolerance: float = AGREEMENT_TOLERANCE) -> Agreement:
    """Compare the criterion's ``lambda_div`` (None: not bracketed by the ``swept`` λ values)
    with the exact boundary (λ in N, compare time in s)."""
    div, lam_b = lambda_div, boundary.lambda_N
    values = list(swept)
    where = f"t_compare = {compare_time:.4g} s"
    if div is not None and lam_b is not None and lam_b > 0.0:
        difference = (div - lam_b) / lam_b
        agree = abs(difference) <= tolerance
        warning = None if agree else (
            f"the slope criterion's λ_div = {div:.5g} N ({where}) differs from the exact "
            f"{boundary.kind} boundary λ = {lam_b:.5g} N by {100 * difference:+.1f} % (more "
            f"than {100 * tolerance:g} %): the verdict uses the boundary")
        return Agreement(difference, tolerance, agree, warning)
    if div is not None and lam_b == 0.0:
        return Agreement(None, tolerance, False,
                         f"the slope criterion finds λ_div = {div:.5g} N ({where}) but the exact "
                         "boundary is unstable for every λ > 0 (statically unstable)")
    if div is not None:
        return Agreement(None, tolerance, False,
                         f"the slope criterion finds λ_div = {div:.5g} N ({where}) but the exact "
                         f"boundary finds no instability up to {boundary.lambda_max:g} N")
    if lam_b is not None and values and min(values) <= lam_b <= max(values):
        return Agreement(None, tolerance, False,
                         f"the exact {boundary.kind} boundary λ = {lam_b:.5g} N lies inside the "
                         f"sweep but the slope criterion ({where}) changes sign nowhere in it")
    return Agreement(None, tolerance, None, None)


@dataclass(frozen=True, eq=False)
class DivergenceReport:
    """The paper's Table 1 sweep, its λ_div and margin, the exact boundary and the α study.

    Attributes:
        alpha_deg: α0 of the sweep, deg. compare_time: t_compare, s, and compare_time_rule:
        the rule that chose it. end_time, time_step: s. reference_lambda: λ_ref, N.
        method: the stepping. flight_speed: U∞ of the aerodynamic damping, m/s, or None.
        aero_coupling: "strip" or "panel", how the loads see the deformed vehicle.
        sweep: the λ sweep at α0. boundary: the exact stability boundary (up to
        ``BOUNDARY_SEARCH_FACTOR`` times the largest λ of interest). alpha_study: the same sweep
        at every analysis.alpha_study_deg (None when that list is empty). verdict: the headline;
        agreement: the criterion against the boundary.
    """

    alpha_deg: float
    compare_time: float
    reference_lambda: float
    sweep: DivergenceSweep
    boundary: StabilityBoundary
    alpha_study: AlphaStudy | None
    prepared: Prepared
    compare_time_rule: str = ""
    end_time: float = math.nan
    time_step: float = math.nan
    method: str = DEFAULT_METHOD
    flight_speed: float | None = None
    verdict: Verdict | None = None
    agreement: Agreement | None = None
    aero_coupling: str = "strip"


def run_divergence(
    vehicle: Vehicle,
    lambda_values: Sequence[float] | None = None,
    alpha_deg: float | None = None,
    resolution: str = "default",
    *,
    prepared: Prepared | None = None,
    method: Method = DEFAULT_METHOD,
    with_alpha_study: bool = True,
    progress: Callable[[int, int], None] | None = None,
    aero_damping: bool | None = None,
    aero_coupling: str | None = None,
) -> DivergenceReport:
    """Sweep λ (N; default analysis.lambda_values) at α0 (deg; default flight.alpha_deg), then
    the exact boundary and the α study. Times from vehicle.analysis (s); ``aero_damping`` and
    ``aero_coupling`` None take the vehicle file's analysis.aero_damping and
    analysis.aero_coupling."""
    speed = flight_speed_of(vehicle, aero_damping)
    ready = _ready(vehicle, prepared, resolution, aero_coupling)
    matrices = ready.matrices
    degrees, alpha0 = _alpha_rad(vehicle, alpha_deg)
    analysis = vehicle.analysis
    values = tuple(analysis.lambda_values if lambda_values is None else lambda_values)
    reference = float(vehicle.flight.reference_lambda)
    timing = (analysis.time_step, analysis.end_time, analysis.compare_time, reference)
    study_count = len(analysis.alpha_study_deg) if with_alpha_study else 0
    total = len(values) * (1 + study_count)  # progress(done, total) counts gust responses

    def part(offset: int) -> Callable[[int, int], None] | None:
        return None if progress is None else (lambda done, _n: progress(offset + done, total))

    sweep = divergence_sweep(ready.basis, ready.loads, values, alpha0, *timing, method,
                             progress=part(0), flight_speed=speed, matrices=matrices)
    lambda_max = BOUNDARY_SEARCH_FACTOR * max(reference, max(values))
    boundary = stability_boundary(ready.basis, ready.loads, lambda_max, flight_speed=speed,
                                  matrices=matrices)
    study = None
    if with_alpha_study and analysis.alpha_study_deg:
        alphas = [math.radians(a) for a in analysis.alpha_study_deg]
        study = alpha_study(ready.basis, ready.loads, values, alphas, *timing, method,
                            progress=part(len(values)), flight_speed=speed, matrices=matrices)
    return DivergenceReport(
        alpha_deg=degrees,
        compare_time=float(analysis.compare_time),
        reference_lambda=reference,
        sweep=sweep,
        boundary=boundary,
        alpha_study=study,
        prepared=ready,
        compare_time_rule=analysis.compare_time_rule,
        end_time=float(analysis.end_time),
        time_step=float(analysis.time_step),
        method=method,
        flight_speed=speed,
        verdict=headline(sweep.lambda_div, boundary, reference),
        agreement=agreement(sweep.lambda_div, values, boundary, float(analysis.compare_time)),
        aero_coupling=ready.aero_coupling,
    )


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def response_document(response: GustResponse) -> dict[str, Any]:
    """The JSON document of ``launchdiv respond`` (keys exact, SI units)."""
    return {
        "lambda_N": response.lambda_N,
        "alpha_deg": math.degrees(response.alpha0_rad),
        "time_s": response.time.tolist(),
        "stations_x_m": np.asarray(response.stations_x).tolist(),
        "deflection_m": response.deflection.tolist(),
        "local_incidence_rad": response.local_incidence.tolist(),
    }


def divergence_document(report: DivergenceReport) -> dict[str, Any]:
    """The JSON document of ``launchdiv divergence`` (keys exact, SI units).

    ``lambda_div_N`` and ``margin_percent`` are the slope criterion's (the paper's Table 1);
    ``stability_boundary`` the exact boundary; ``verdict`` the headline (which of the two the
    verdict and its margin use); ``criterion_vs_boundary`` how far apart they are.
    """
    sweep = report.sweep
    boundary = report.boundary
    verdict = report.verdict or headline(sweep.lambda_div, boundary, report.reference_lambda)
    agreed = report.agreement or agreement(sweep.lambda_div, [r.lambda_N for r in sweep.runs],
                                           boundary, report.compare_time)
    boundary_margin = (None if boundary.lambda_N is None
                       else margin_percent(boundary.lambda_N, report.reference_lambda))
    from launchdiv_ros.core.aero.methods import method_for_mach

    mach = float(report.prepared.loads.mach)
    return {
        "mach": mach,
        "aero_method": method_for_mach(mach).name,
        "alpha_deg": report.alpha_deg,
        "compare_time_s": report.compare_time,
        "compare_time_rule": report.compare_time_rule or "given by the caller",
        "end_time_s": _finite_or_none(report.end_time),
        "time_step_s": _finite_or_none(report.time_step),
        "method": report.method,
        "aero_damping": report.flight_speed is not None,
        "aero_coupling": report.aero_coupling,
        "flight_speed_m_s": report.flight_speed,
        "runs": [
            {"lambda_N": run.lambda_N,
             **{k: v for k, v in run.criterion.document().items() if k != "compare_time_s"}}
            for run in sweep.runs
        ],
        "lambda_div_N": _finite_or_none(sweep.lambda_div),
        "reference_lambda_N": report.reference_lambda,
        "margin_percent": _finite_or_none(sweep.margin_percent),
        "bracketed": sweep.bracketed,
        "stability_boundary": {
            "lambda_N": _finite_or_none(boundary.lambda_N),
            "kind": boundary.kind,
            "margin_percent": _finite_or_none(boundary_margin),
            "frequency_rad_s": _finite_or_none(boundary.frequency_rad_s),
        },
        "verdict": {
            "source": verdict.source,
            "lambda_N": _finite_or_none(verdict.lambda_N),
            "kind": verdict.kind,
            "margin_percent": _finite_or_none(verdict.margin_percent),
        },
        "criterion_vs_boundary": {
            "relative_difference": _finite_or_none(agreed.relative_difference),
            "tolerance": agreed.tolerance,
            "agree": agreed.agree,
        },
    }
