"""The data behind the report (what it shows) and how it is gathered from in-process results.

:func:`report_data_from_pipeline` takes the results of ``core.pipeline.run_divergence`` (plus the
vehicle, and optionally the surface Cp of the panel solution). A bag is the other source
(:mod:`.from_bag`). Units: SI (λ in N, angles in rad unless the name says deg, x in m).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.aero.surface import SurfaceCp
from launchdiv_ros.core.divergence import (
    DivergenceSweep,
)
from launchdiv_ros.core.loads import StationLoads
from launchdiv_ros.core.response import GustResponse
from launchdiv_ros.interfaces.arrays import StructureTable

FloatArray = NDArray[np.float64]
ProgressCallback = Callable[[int, int], None]


# --- the data behind the report ---------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ReportData:
    """Everything the report shows; None where the source does not hold it (see ``notes``).

    sweep: the λ study at α0 (Table 1, Fig. 6a/6b) with response histories. alpha_runs: the α
    study at one λ (Fig. 5). boundary: the exact stability boundary (core.stability) or None.
    absent: why an item is None or empty, by field name ("structure", "basis", "loads",
    "surface", "sweep", "responses", "alpha_runs", "boundary"), in the source's words (e.g. "the
    bag holds no /launchdiv/viz/surface message"); the report says it under the figure.
    flight: the live flight margin of a run along a trajectory (report.flight.FlightRecord), or
    None when the source holds none.
    """

    title: str
    source: str
    structure: StructureTable | None
    basis: Any | None  # stations_x, frequencies, deflection (K, N), slope (K, N)
    loads: StationLoads | None
    surface: SurfaceCp | None
    sweep: DivergenceSweep | None
    alpha_runs: tuple[GustResponse, ...] = ()
    boundary: Any | None = None
    notes: tuple[str, ...] = ()
    absent: dict[str, str] = field(default_factory=dict)
    flight: Any | None = None


# --- from in-process results ------------------------------------------------------------------
def structure_of(vehicle: Any) -> StructureTable:
    """The vehicle's lumped structure (copies of its arrays)."""
    s = vehicle.structure
    return StructureTable(np.array(s.x, dtype=float), np.array(s.mass, dtype=float),
                          np.array(s.rotary_inertia, dtype=float),
                          np.array(s.flexural_rigidity, dtype=float))


def alpha_study_lambda(report: Any) -> float | None:
    """The one λ (N) of the sweep at which Fig. 5 shows the α study: the swept λ nearest λ_ref."""
    lambdas = [run.lambda_N for run in report.sweep.runs]
    if not lambdas:
        return None
    return min(lambdas, key=lambda lam: abs(lam - report.reference_lambda))


def _alpha_study_runs(vehicle: Any, report: Any) -> tuple[GustResponse, ...]:
    """The gust responses of the α study at :func:`alpha_study_lambda` (one per α0, in deg
    order), from the study when it kept them, else re-stepped by ``core.pipeline``."""
    from launchdiv_ros.core.pipeline import run_response

    study = report.alpha_study
    lam = alpha_study_lambda(report)
    if study is None or not study.sweeps or lam is None:
        return ()
    found = []
    for sweep in study.sweeps:
        run = next((r for r in sweep.runs if r.lambda_N == lam), None)
        if run is not None and run.response is not None:
            found.append(run.response)
        else:
            found.append(run_response(vehicle, lam, math.degrees(sweep.alpha0_rad),
                                      prepared=report.prepared))
    return tuple(sorted(found, key=lambda r: r.alpha0_rad))


def report_data_from_pipeline(vehicle: Any, report: Any, *, surface: SurfaceCp | None = None,
                              title: str | None = None) -> ReportData:
    """ReportData from ``core.pipeline.run_divergence`` (its ``prepared`` loads and basis)."""
    notes = []
    absent = {}
    if surface is None:
        notes.append("surface Cp not computed (no panel-mesh figure)")
        absent["surface"] = "the surface Cp was not computed in this run"
    if report.alpha_study is None:
        notes.append("no α study (analysis.alpha_study_deg is empty)")
        absent["alpha_runs"] = "no α study (analysis.alpha_study_deg is empty)"
    return ReportData(
        title=title or f"Aeroelastic divergence of {vehicle.name}",
        source=f"in-process run of {vehicle.source or vehicle.name}",
        structure=structure_of(vehicle),
        basis=report.prepared.basis,
        loads=report.prepared.loads,
        surface=surface,
        sweep=report.sweep,
        alpha_runs=_alpha_study_runs(vehicle, report),
        boundary=report.boundary,
        notes=tuple(notes),
        absent=absent,
    )
