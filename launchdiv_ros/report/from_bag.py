"""The report's data from a recorded bag alone.

Every figure then uses only what the bag holds (read by :func:`launchdiv_ros.bag.history
.read_bag`, through the trust rule): the structure from ``/launchdiv/vehicle/structure``, the
modes and frequencies, the station loads and their reference quantities
(``/launchdiv/vehicle/reference``), the surface Cp from ``/launchdiv/viz/surface``, the response
histories from ``/launchdiv/response/state`` and the verdicts, λ_div and margin the monitor
recorded on ``/launchdiv/divergence/status``. A quantity the bag lacks is reported as missing
(with the topic that would carry it), never filled in from a vehicle file.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.bag.history import UNREADABLE, why
from launchdiv_ros.core.aero.surface import SurfaceCp
from launchdiv_ros.core.divergence import (
    DivergenceSweep,
    SlopeCriterion,
    SweepRun,
    interpolate_lambda_div,
    margin_percent,
    slope_criterion,
    suggest_range,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.response import GustResponse
from launchdiv_ros.interfaces import topics
from launchdiv_ros.report.data import ReportData

FloatArray = NDArray[np.float64]
ProgressCallback = Callable[[int, int], None]


# --- from a bag -------------------------------------------------------------------------------
@dataclass
class _RunHistory:
    info: Any
    times: list[float] = field(default_factory=list)
    deflection: list[FloatArray] = field(default_factory=list)
    velocity: list[FloatArray] = field(default_factory=list)
    incidence: list[FloatArray] = field(default_factory=list)


def _response_of(history: _RunHistory) -> GustResponse | None:
    if not history.times:
        return None
    order = np.argsort(history.times, kind="stable")
    t = np.asarray(history.times)[order]
    alpha = np.asarray(history.incidence)[order]
    alpha0 = math.radians(history.info.alpha_deg)
    stations = alpha.shape[1]
    return GustResponse(
        time=t, stations_x=np.arange(stations, dtype=float),
        deflection=np.asarray(history.deflection)[order],
        velocity=np.asarray(history.velocity)[order],
        slope=alpha0 - alpha, local_incidence=alpha,
        modal_q=np.zeros((t.size, 0)), modal_qdot=np.zeros((t.size, 0)),
        lambda_N=float(history.info.lambda_N), alpha0_rad=alpha0,
        method=str(history.info.method or "held"),
    )


def _criterion_from_verdict(verdict: Any) -> SlopeCriterion | None:
    if verdict is None or verdict.state == topics.STATE_STALE:
        return None
    return SlopeCriterion(
        compare_time=verdict.compare_time_s, phi_nose=verdict.phi_nose_rad,
        phi_tail=verdict.phi_tail_rad, phi_average=verdict.phi_average_rad,
        phi_initial=verdict.phi_initial_rad, delta_phi=verdict.delta_phi_rad,
        stable=verdict.state == topics.STATE_STABLE,
    )


def _with_stations(response: GustResponse | None, x: FloatArray | None) -> GustResponse | None:
    if response is None or x is None or x.size != response.local_incidence.shape[1]:
        return response
    from dataclasses import replace

    return replace(response, stations_x=np.asarray(x, dtype=float))


def report_data_from_bag(bag: str | Path, *, title: str | None = None,
                         lambda_max_factor: float = 10.0) -> ReportData:
    """ReportData from a recorded bag alone (see the module docstring for what comes from where).

    The λ study is the sweep with the most runs; the α study is every run at the λ recorded with
    the most distinct α0 (at least two). λ_div and the margin are the monitor's recorded ones
    when its sweep status is in the bag, else recomputed from the recorded histories (noted).
    A topic recorded with another type than the contract's is not read (noted); a message that
    does not parse is skipped (noted); whatever is then missing is named in ``absent``. The
    order of the messages does not matter: samples recorded before their run_info count.
    BagError only when the bag itself cannot be read.
    """
    from launchdiv_ros.bag.history import read_bag
    from launchdiv_ros.interfaces import messages
    from launchdiv_ros.interfaces.markers import surface_from_markers
    from launchdiv_ros.interfaces.messages import structure_from_message

    recorded = read_bag(bag)
    reader = recorded.reader
    notes: list[str] = list(reader.notes)
    absent: dict[str, str] = {}
    if not reader.complete and not reader.notes:
        notes.append("the bag was not closed cleanly: read up to its last flush")
    notes.extend(recorded.notes)
    wrong, latest = recorded.wrong_types, recorded.latest
    sweeps, verdicts = recorded.sweeps, recorded.verdicts
    vehicle_name = recorded.vehicle
    runs = {run_id: _RunHistory(info) for run_id, info in recorded.infos.items()}
    for run_id, found_all in recorded.samples.items():
        history = runs.get(run_id)
        if history is None:
            continue  # noted by read_bag: never announced
        found = [s for s in found_all if s is not None]
        if not found:
            continue
        # one row per station (the monitor skips any other sample too)
        sizes = [s.local_incidence.size for s in found]
        width = history.info.station_count or max(set(sizes), key=sizes.count)
        fitting = [s for s in found if s.local_incidence.size == width]
        if len(fitting) < len(found):
            notes.append(f"run {run_id!r}: {len(found) - len(fitting)} samples without one "
                         f"value per station ({width}) not shown")
        # one sample per step, in time order, whatever order they were recorded in
        by_time = {round(s.t / history.info.time_step_s): s for s in reversed(fitting)}
        for _, sample in sorted(by_time.items()):
            history.times.append(sample.t)
            history.deflection.append(sample.deflection)
            history.velocity.append(sample.velocity)
            history.incidence.append(sample.local_incidence)

    def held(topic: str) -> str:
        return wrong.get(topic) or f"the bag holds no {topic} message"

    def parse(topic: str, key: str, reader_function: Callable[..., Any], *args: Any) -> Any:
        msg = latest.get(topic)
        if msg is None:
            absent.setdefault(key, held(topic))
            return None
        try:
            return reader_function(msg, *args)
        except UNREADABLE as err:
            absent.setdefault(key, f"the {topic} message does not parse ({why(err)})")
            notes.append(absent[key])
            return None

    structure = parse(topics.STRUCTURE, "structure", structure_from_message)
    basis = None
    if topics.FREQUENCIES in latest and topics.MODES in latest:
        try:
            basis = messages.basis_from_messages(latest[topics.FREQUENCIES], latest[topics.MODES])
        except UNREADABLE as err:
            absent["basis"] = (f"the {topics.FREQUENCIES} and {topics.MODES} messages do not "
                               f"parse ({why(err)})")
            notes.append(absent["basis"])
    else:
        lacking = [t for t in (topics.FREQUENCIES, topics.MODES) if t not in latest]
        absent["basis"] = "; ".join(held(t) for t in lacking)
        notes.append(f"no modal basis in the bag ({', '.join(lacking)})")
    surface = d_ref = a_ref = None
    reference = None
    if topics.REFERENCE in latest:
        reference = parse(topics.REFERENCE, "reference", messages.reference_from_message)
    if reference is not None:
        d_ref, a_ref = reference.reference_length, reference.reference_area
    read = parse(topics.VIZ_SURFACE, "surface", surface_from_markers)
    if read is not None:
        if reference is None:  # a bag of an older version: the legend carries them
            d_ref = read.legend.get("d_ref_m", math.nan)
            a_ref = read.legend.get("a_ref_m2", math.nan)
        surface = SurfaceCp(read.vertices, read.panels, read.component, read.cp,
                            read.legend.get("mach", math.nan),
                            read.legend.get("alpha_deg", math.nan), d_ref, a_ref)
    elif topics.VIZ_SURFACE not in latest:
        notes.append(f"no surface Cp in the bag ({topics.VIZ_SURFACE}): no Fig. 3")
    loads = None
    if d_ref is not None and a_ref is not None and math.isfinite(d_ref):
        mach = reference.mach if reference is not None else (surface.mach if surface else 0.0)
        loads = parse(topics.LOADS, "loads", messages.loads_from_message, d_ref, a_ref, mach)
    else:
        # the slopes are in the bag; only their C_mα normalisation length is not
        loads = parse(topics.LOADS, "loads", messages.loads_from_message, math.nan, math.nan)
        if loads is not None:
            notes.append(f"d_ref not in the bag ({topics.REFERENCE}): no stability boundary")
            absent["boundary"] = (f"the bag holds no reference length d_ref ({topics.REFERENCE}"
                                  f" carries it)")
    if topics.LOADS not in latest:
        notes.append(f"no station loads in the bag ({topics.LOADS}): no Fig. 4")
    if topics.STRUCTURE not in latest:
        notes.append(f"no structure in the bag ({topics.STRUCTURE}): no Fig. 1")
    x = basis.stations_x if basis is not None else (structure.x if structure else None)

    # group the runs: the λ study is the largest sweep; the α study is at one λ, many α
    by_sweep: dict[str, list[_RunHistory]] = {}
    for history in runs.values():
        by_sweep.setdefault(history.info.sweep_id, []).append(history)
    sweep_obj = None
    if by_sweep:
        main_id = max(by_sweep, key=lambda key: len(by_sweep[key]))
        sweep_obj = _sweep_from_histories(by_sweep[main_id], sweeps.get(main_id), verdicts, x,
                                          notes)
        if not sweep_obj.runs:
            absent["sweep"] = (f"no run of sweep {main_id!r} has a verdict: the monitor recorded "
                               "none and the recorded histories do not reach t_compare")
        if not any(r.response is not None for r in sweep_obj.runs):
            absent["responses"] = wrong.get(topics.STATE) or (
                f"the bag holds no {topics.STATE} samples of the runs of sweep {main_id!r} "
                "with a verdict")
    else:
        notes.append(f"no runs in the bag ({topics.RUN_INFO})")
        absent["sweep"] = absent["responses"] = held(topics.RUN_INFO)
    alpha_runs = _alpha_runs_from_histories(list(runs.values()), x)
    if not alpha_runs:
        absent["alpha_runs"] = ("the bag holds no α study (runs at one λ with two or more α0, "
                                "each with samples)")

    boundary = None
    if basis is not None and loads is not None and math.isfinite(loads.reference_length) \
            and sweep_obj is not None and sweep_obj.runs:
        from launchdiv_ros.core.stability import stability_boundary

        lam_top = max([r.lambda_N for r in sweep_obj.runs] + [sweep_obj.reference_lambda])
        try:
            # A bag of a panel-coupled run holds the matrices its response used.
            matrices = None if topics.MODAL_STIFFNESS not in latest else \
                messages.modal_matrices_from_message(latest[topics.MODAL_STIFFNESS],
                                                     basis.stations_x)
            boundary = stability_boundary(basis, loads, lambda_max_factor * lam_top,
                                          matrices=matrices)
        except (InputError, ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
            absent["boundary"] = f"the stability boundary could not be computed ({why(err)})"
            notes.append(absent["boundary"])
    from launchdiv_ros.report.flight import read_flight

    return ReportData(
        title=title or f"Aeroelastic divergence of {vehicle_name or 'the recorded vehicle'}",
        source=f"bag {Path(bag)} ({reader.message_count} messages)",
        structure=structure, basis=basis, loads=loads, surface=surface, sweep=sweep_obj,
        alpha_runs=alpha_runs, boundary=boundary, notes=tuple(notes), absent=absent,
        flight=read_flight(reader),
    )


def _sweep_from_histories(histories: list[_RunHistory], recorded: Any,
                          verdicts: dict[str, Any], x: FloatArray | None,
                          notes: list[str]) -> DivergenceSweep:
    histories = sorted(histories, key=lambda h: h.info.lambda_N)
    info0 = histories[0].info
    sweep_runs = []
    recomputed = False
    for history in histories:
        response = _with_stations(_response_of(history), x)
        criterion = _criterion_from_verdict(verdicts.get(history.info.run_id))
        if criterion is None and response is not None:
            try:
                criterion = slope_criterion(response.time, response.local_incidence,
                                            response.alpha0_rad, history.info.compare_time_s)
                recomputed = True
            except Exception as err:  # a history that stops before t_compare has no verdict
                notes.append(f"run {history.info.run_id}: no verdict ({err})")
        if criterion is not None:
            sweep_runs.append(SweepRun(history.info.lambda_N, criterion, response))
    reference = float(info0.reference_lambda_N)
    if recorded is not None and not recomputed:
        lambda_div = recorded.lambda_div_N if recorded.bracketed else None
        margin = recorded.margin_percent if recorded.bracketed else None
        bracketed = bool(recorded.bracketed)
    else:
        notes.append("λ_div recomputed from the recorded histories (no monitor verdict)")
        lambda_div = interpolate_lambda_div(sweep_runs)
        bracketed = lambda_div is not None
        margin = (margin_percent(lambda_div, reference)
                  if lambda_div is not None and math.isfinite(reference) else None)
    return DivergenceSweep(
        runs=tuple(sweep_runs), alpha0_rad=info0.alpha0_rad,
        compare_time=float(info0.compare_time_s), reference_lambda=reference,
        lambda_div=lambda_div, bracketed=bracketed, margin_percent=margin,
        suggested_range=None if bracketed else suggest_range(sweep_runs),
    )


def _alpha_runs_from_histories(histories: list[_RunHistory],
                               x: FloatArray | None) -> tuple[GustResponse, ...]:
    alphas_at: dict[float, dict[float, _RunHistory]] = {}
    for history in histories:
        alphas_at.setdefault(history.info.lambda_N, {})[history.info.alpha_deg] = history
    if not alphas_at:
        return ()
    lam = max(alphas_at, key=lambda key: len(alphas_at[key]))
    if len(alphas_at[lam]) < 2:
        return ()
    found = [_with_stations(_response_of(h), x) for _, h in sorted(alphas_at[lam].items())]
    return tuple(r for r in found if r is not None)
