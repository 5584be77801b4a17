"""The flight envelope: λ(t) and both λ_div(t) above, the margin and the Mach number below."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from launchdiv_ros.core.envelope import Envelope


def _nan(values: list[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values])


def _shade_not_computed(axes: plt.Axes, envelope: Envelope) -> None:
    """Grey bands over the flight times no aerodynamic method covers."""
    times = [p.time_s for p in envelope.points]
    for k, p in enumerate(envelope.points):
        if not p.transonic or p.time_s is None:
            continue
        left = times[k - 1] if k > 0 else p.time_s
        right = times[k + 1] if k + 1 < len(times) else p.time_s
        axes.axvspan(0.5 * (left + p.time_s), 0.5 * (p.time_s + right), color="0.85", lw=0,
                     zorder=0)


def plot_envelope(envelope: Envelope, path: str | Path, *, title: str = "") -> Path:
    """Two panels against flight time (s): λ = q·A_ref and λ_div of the exact boundary and of
    the slope criterion (N, log scale); below, the margins λ_div/λ − 1 (symmetric log scale)
    with the threshold, and the Mach number on the right axis. Flight times no aerodynamic
    method covers are shaded grey (nothing is computed there). Writes a PNG."""
    points = [p for p in envelope.points if p.time_s is not None]
    t = np.array([p.time_s for p in points], dtype=float)
    boundary = _nan([p.result.lambda_boundary_N for p in points])
    criterion = _nan([p.result.lambda_criterion_N for p in points])
    m_boundary = _nan([p.margin_boundary for p in points])
    m_criterion = _nan([p.margin_criterion for p in points])
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8.8, 7.0), sharex=True,
                                         gridspec_kw={"hspace": 0.08, "left": 0.1,
                                                      "right": 0.89, "top": 0.94,
                                                      "bottom": 0.08})
    for axes in (top, bottom):
        _shade_not_computed(axes, envelope)
    # λ and the Mach number are known at every row of the trajectory, computed or not
    rows = envelope.trajectory
    span = (rows.time >= t.min()) & (rows.time <= t.max())
    row_lambda = rows.dynamic_pressure[span] * envelope.vehicle.reference.area
    top.plot(rows.time[span], row_lambda, "-", color="black", lw=1.4, label="λ = q·A_ref")
    top.plot(t, boundary, "-o", ms=2.5, lw=1.2, color="tab:red",
             label="λ_div, exact stability boundary")
    top.plot(t, criterion, "--s", ms=2.5, lw=1.0, color="tab:blue",
             label="λ_div, slope criterion Δφ")
    top.set_yscale("log")
    top.set_ylabel("λ [N]")
    top.grid(True, which="both", alpha=0.3)
    top.legend(loc="best", fontsize=8)
    bottom.plot(t, m_boundary, "-o", ms=2.5, lw=1.2, color="tab:red",
                label="margin, exact boundary")
    bottom.plot(t, m_criterion, "--s", ms=2.5, lw=1.0, color="tab:blue",
                label="margin, slope criterion")
    threshold = envelope.threshold.threshold
    bottom.axhline(threshold, color="tab:orange", lw=1.0, ls=":",
                   label=f"threshold {threshold:g}")
    minimum = envelope.minimum
    if minimum.margin is not None and minimum.time_s is not None:
        bottom.plot([minimum.time_s], [minimum.margin], "v", ms=8, color="tab:red",
                    label=f"minimum {minimum.margin:.3g} at t = {minimum.time_s:.3g} s")
    bottom.set_yscale("symlog", linthresh=1.0)
    bottom.set_ylabel("margin λ_div/λ − 1")
    bottom.set_xlabel("flight time t [s]")
    bottom.grid(True, which="both", alpha=0.3)
    right = bottom.twinx()
    right.plot(rows.time[span], rows.mach[span], "-", color="0.4", lw=1.0, label="Mach")
    right.set_ylabel("Mach number")
    lines, labels = bottom.get_legend_handles_labels()
    more, more_labels = right.get_legend_handles_labels()
    bottom.legend(lines + more, labels + more_labels, loc="best", fontsize=8)
    top.set_title(title or f"{envelope.vehicle.name}: flight envelope (grey: no aerodynamic "
                           "method covers the Mach number)", fontsize=10)
    target = Path(path)
    figure.savefig(target, dpi=120)
    plt.close(figure)
    return target
