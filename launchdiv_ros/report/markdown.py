"""Writing the report: the figures drawn, ``report.md`` written beside them.

A figure that cannot be drawn keeps its heading and says why under it (the data the source
lacks, or the plot's error).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.divergence import (
    slope_criterion,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.report.data import ReportData
from launchdiv_ros.report.figures import (
    _COST_ORDER,
    FIGURES,
    ReportFiles,
    _draw,
    _draw_on,
    figure_pool,
    figure_tasks,
)
from launchdiv_ros.report.from_bag import report_data_from_bag

FloatArray = NDArray[np.float64]
ProgressCallback = Callable[[int, int], None]


def write_report(data: ReportData, out_dir: str | Path, *,
                 progress: ProgressCallback | None = None, workers: int | None = None,
                 pool: Executor | None = None) -> ReportFiles:
    """Draw every figure the data allows and write ``report.md`` in ``out_dir`` (created).

    The figures are drawn on ``pool`` when given (see :func:`figure_pool`), else on a pool of
    ``workers`` processes (default :func:`default_workers`; 1 draws them here, one after the
    other). Either way the same files are written; ``progress(done, total)`` is called as each
    figure is finished (or found missing), in completion order.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures: dict[str, Path] = {}
    missing: dict[str, str] = {}
    tasks = figure_tasks(data)
    total = len(FIGURES)
    done = 0

    def finished(name: str, reason: str | None) -> None:
        nonlocal done
        if reason is None:
            figures[name] = out / name
        else:
            missing[name] = reason
        done += 1
        if progress is not None:
            progress(done, total)

    # the slowest first (figures _COST_ORDER does not know go last)
    order = [name for name in _COST_ORDER if name in tasks] + \
        [name for name, _ in FIGURES if name not in _COST_ORDER]
    drawable = [name for name in order if not isinstance(tasks[name], str)]
    for name, _caption in FIGURES:
        task = tasks[name]
        if isinstance(task, str):
            finished(name, task)
    own_pool = None
    if pool is None and len(drawable) > 1 and (workers is None or workers > 1):
        pool = own_pool = figure_pool(workers)
    try:
        if pool is None:
            for name in drawable:
                function, args = tasks[name]  # type: ignore[misc]
                finished(name, _draw(function, args, out / name))
        else:
            _draw_on(pool, {name: tasks[name] for name in drawable}, out,  # type: ignore[misc]
                     finished)
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    # the markdown lists the figures in the paper's order whatever order they were drawn in
    figures = {name: figures[name] for name, _ in FIGURES if name in figures}
    missing = {name: missing[name] for name, _ in FIGURES if name in missing}
    text = render_markdown(data, figures, missing)
    if data.flight is not None:
        from launchdiv_ros.report.flight import flight_section

        # the flight margin of a run along a trajectory: its figure and table after the paper's
        lines, figure = flight_section(data.flight, out)
        text += "\n" + "\n".join(lines)
        if figure is not None:
            figures[figure] = out / figure
    markdown = out / "report.md"
    markdown.write_text(text, encoding="utf-8")
    return ReportFiles(markdown, figures, missing)


def _g_text(err: BaseException) -> str:
    return " ".join(str(err).split()).replace("|", "/")


def _boundary_absent(data: ReportData) -> str:
    """Why the report has no stability boundary, in the source's words when it gave them."""
    if "boundary" in data.absent:
        return data.absent["boundary"]
    for key, needed in (("basis", "the modal basis"), ("loads", "the station loads"),
                        ("sweep", "a λ sweep")):
        if key in data.absent:
            return f"{needed} is missing: {data.absent[key]}"
    return "not computed for this source"


def _g(value: float | None, spec: str = ".6g") -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return format(value, spec)


def render_markdown(data: ReportData, figures: dict[str, Path],
                    missing: dict[str, str]) -> str:
    """The report's markdown text (figures referenced by file name, relative)."""
    lines = [f"# {data.title}", "", f"Source: {data.source}.", "",
             "Method (the reference paper's): the panel method gives each structural station's "
             "normal-force and pitching-moment slopes; the transfer-matrix method gives the "
             "free-free modes; a sharp-edged gust at incidence α0 starts the modal response, "
             "and the local incidence φ = α0 − ψ at the nose and the tail is compared with α0 "
             "at t_compare: the average falling below α0 (Δφ < 0) is stable, rising above it "
             "unstable. λ = q∞·A_ref (N) is swept; λ_div is interpolated where Δφ changes "
             "sign.", ""]
    sweep = data.sweep
    lines += ["## Verdict", ""]
    if sweep is None:
        lines += [f"No λ sweep: no verdict ({data.absent.get('sweep', 'no runs')}).", ""]
    else:
        lines += [
            f"- Gust incidence α0 = {math.degrees(sweep.alpha0_rad):.6g}° "
            f"(φ_initial = {sweep.alpha0_rad:.4f} rad); slopes compared at "
            f"t = {sweep.compare_time:g} s after the gust.",
            f"- Reference (operating) λ_ref = q∞·A_ref = {_g(sweep.reference_lambda)} N.",
        ]
        if sweep.bracketed and sweep.lambda_div is not None:
            lines.append(f"- **Divergence parameter λ_div = {sweep.lambda_div:.6g} N**, "
                         f"margin (λ_div − λ_ref)/λ_ref = **{_g(sweep.margin_percent, '+.3g')} %**"
                         " (the paper's linear interpolation between the last stable and the "
                         "first unstable λ).")
        else:
            hint = (f"; rerun over λ = {sweep.suggested_range[0]:.6g} … "
                    f"{sweep.suggested_range[1]:.6g} N" if sweep.suggested_range else "")
            lines.append(f"- λ_div not bracketed by the sweep{hint}.")
        lines.append("")
    boundary = data.boundary
    lines += ["## Stability boundary (exact, linear system)", ""]
    if boundary is None:
        lines += [f"Not available: {_boundary_absent(data)}.", ""]
    elif boundary.lambda_N is None:
        lines += [f"Stable up to λ = {boundary.lambda_max:.6g} N ({boundary.reason}).", ""]
    else:
        freq = (f", at ω = {boundary.frequency_rad_s:.6g} rad/s"
                if boundary.frequency_rad_s else "")
        lines += [f"- **λ = {boundary.lambda_N:.6g} N** ({boundary.kind}{freq}): the smallest λ "
                  "at which an eigenvalue of the coupled modal system gets a positive real part.",
                  f"- How it was found: {boundary.reason}.",
                  "- This eigenvalue boundary and the paper's 15 ms slope criterion are different "
                  "tests and need not agree.", ""]
    if sweep is not None and sweep.runs:
        lines += ["## Table 1 — slope criterion at t_compare", "",
                  "| λ [N] | φ_nose [rad] | φ_tail [rad] | φ_average [rad] | φ_initial [rad] "
                  "| Δφ [rad] | state |",
                  "|---:|---:|---:|---:|---:|---:|:---|"]
        for run in sweep.runs:
            c = run.criterion
            lines.append(f"| {run.lambda_N:g} | {c.phi_nose:.4f} | {c.phi_tail:.4f} | "
                         f"{c.phi_average:.4f} | {c.phi_initial:.4f} | {c.delta_phi:+.4f} | "
                         f"{'stable' if c.stable else 'unstable'} |")
        lines.append("")
    if data.alpha_runs:
        lines += ["## α study (Fig. 5)", "", "| α0 [deg] | λ [N] | Δφ [rad] | Δφ/α0 | state |",
                  "|---:|---:|---:|---:|:---|"]
        for response in data.alpha_runs:
            compare = sweep.compare_time if sweep else response.time[-1]
            try:
                c = slope_criterion(response.time, response.local_incidence,
                                    response.alpha0_rad, compare)
            except InputError as err:  # a recorded history that stops before t_compare
                lines.append(f"| {math.degrees(response.alpha0_rad):g} | {response.lambda_N:g} "
                             f"| — | — | no verdict ({_g_text(err)}) |")
                continue
            lines.append(f"| {math.degrees(response.alpha0_rad):g} | {response.lambda_N:g} | "
                         f"{c.delta_phi:+.3e} | {c.delta_phi / response.alpha0_rad:+.5f} | "
                         f"{c.state} |")
        lines += ["", "The response is linear in α0: Δφ/α0 and the verdict do not depend on the "
                  "gust strength (the paper's Fig. 5 finding).", ""]
    if data.basis is not None:
        omega = np.asarray(data.basis.frequencies, dtype=float)
        lines += ["## Natural frequencies (free-free, TMM)", "",
                  "| mode | ω [rad/s] | f [Hz] | kind |", "|---:|---:|---:|:---|"]
        for k, w in enumerate(omega, start=1):
            kind = "rigid" if w < 1e-6 * max(float(omega.max()), 1.0) else "elastic"
            lines.append(f"| {k} | {w:.5g} | {w / (2 * math.pi):.5g} | {kind} |")
        lines.append("")
    if data.loads is not None:
        loads = data.loads
        lines += ["## Aerodynamic loads", "",
                  f"Vehicle C_Nα = {loads.total_cn_alpha:.4f} per rad over "
                  f"{loads.stations_x.size} structural stations"
                  + (f"; centre of pressure x_cp = {loads.x_cp:.4f} m from the nose tip."
                     if math.isfinite(loads.reference_length) else "."), ""]
    if data.structure is not None:
        s = data.structure
        lines += ["## Structure", "",
                  f"{s.x.size} lumped stations, total mass {s.mass.sum():.4g} kg, EI "
                  f"{s.flexural_rigidity.min():.3g} … {s.flexural_rigidity.max():.3g} N·m².", ""]
    lines += ["## Figures", ""]
    for name, caption in FIGURES:
        if name in figures:
            lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
        else:
            lines += [f"### {caption}", "", f"Not drawn: {missing.get(name, 'no data')}.", ""]
    if data.notes:
        lines += ["## Notes", ""] + [f"- {note}" for note in data.notes] + [""]
    return "\n".join(lines)


def figure_list(files: ReportFiles) -> list[str]:
    """One line per figure: name and size, or why it is missing (for notes and the CLI)."""
    out = [f"{name}: {path.stat().st_size} bytes" for name, path in files.figures.items()]
    out += [f"{name}: not drawn ({reason})" for name, reason in files.missing.items()]
    return out


def write_bag_report(bag: str | Path, out_dir: str | Path, *,
                     progress: ProgressCallback | None = None, workers: int | None = None,
                     pool: Executor | None = None) -> ReportFiles:
    """:func:`report_data_from_bag` then :func:`write_report` (the bag is read once).

    Without ``pool`` a figure pool is started first, so its workers import matplotlib while
    this process reads the bag, and shut down at the end. A caller that knows a report will
    follow (``launchdiv run``) may start :func:`figure_pool` earlier and pass it; the caller
    then shuts it down."""
    own_pool = figure_pool(workers) if pool is None else None
    try:
        data = report_data_from_bag(bag)
        return write_report(data, out_dir, progress=progress, workers=workers,
                            pool=pool or own_pool)
    finally:
        if own_pool is not None:
            own_pool.shutdown()
