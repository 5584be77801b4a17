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


def _shade_not_computed(axes: plt.Axes, times: np.ndarray, transonic: np.ndarray) -> None:
    """Grey bands over the flight times no aerodynamic method covers."""
    for k, t in enumerate(times):
        if not transonic[k]:
            continue
        left = times[k - 1] if k > 0 else t
        right = times[k + 1] if k + 1 < len(times) else t
        axes.axvspan(0.5 * (left + t), 0.5 * (t + right), color="0.85", lw=0, zorder=0)


def plot_envelope(envelope: Envelope, path: str | Path, *, title: str = "") -> Path:
    """Two panels against flight time (s): λ = q·A_ref and λ_div of the exact boundary and of
    the slope criterion (N, log scale); below, the margins λ_div/λ − 1 (symmetric log scale)
    with the threshold, and the Mach number on the right axis. Flight times no aerodynamic
    method covers are shaded grey (nothing is computed there). Writes a PNG."""
    points = [p for p in envelope.points if p.time_s is not None]
    t = np.array([p.time_s for p in points], dtype=float)
    rows = envelope.trajectory
    span = (rows.time >= t.min()) & (rows.time <= t.max())
    minimum = envelope.minimum
    return plot_envelope_arrays(
        t, _nan([p.result.lambda_boundary_N for p in points]),
        _nan([p.result.lambda_criterion_N for p in points]),
        _nan([p.margin_boundary for p in points]), _nan([p.margin_criterion for p in points]),
        np.array([p.transonic for p in points], dtype=bool), rows.time[span],
        rows.dynamic_pressure[span] * envelope.vehicle.reference.area, rows.mach[span],
        envelope.threshold.threshold,
        None if minimum.margin is None or minimum.time_s is None
        else (minimum.time_s, minimum.margin),
        title or f"{envelope.vehicle.name}: flight envelope (grey: no aerodynamic method "
                 "covers the Mach number)", path)


def plot_envelope_arrays(t: np.ndarray, boundary: np.ndarray, criterion: np.ndarray,
                         m_boundary: np.ndarray, m_criterion: np.ndarray,
                         transonic: np.ndarray, row_time: np.ndarray, row_lambda: np.ndarray,
                         row_mach: np.ndarray, threshold: float,
                         minimum: tuple[float, float] | None, title: str,
                         path: str | Path, *, row_label: str = "λ = q·A_ref") -> Path:
    """The figure of :func:`plot_envelope` from arrays: at the envelope's times ``t`` (s) both
    λ_div (N, NaN where none) and both margins, ``transonic`` flags; at the rows (of the
    trajectory, or the telemetry a bag recorded) λ (N) and the Mach number; ``minimum`` (t s,
    margin) marked. Writes a PNG."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8.8, 7.0), sharex=True,
                                         gridspec_kw={"hspace": 0.08, "left": 0.1,
                                                      "right": 0.89, "top": 0.94,
                                                      "bottom": 0.08})
    for axes in (top, bottom):
        _shade_not_computed(axes, t, transonic)
    # λ and the Mach number are known at every row, computed or not
    top.plot(row_time, row_lambda, "-", color="black", lw=1.4, label=row_label)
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
    bottom.axhline(threshold, color="tab:orange", lw=1.0, ls=":",
                   label=f"threshold {threshold:g}")
    if minimum is not None:
        bottom.plot([minimum[0]], [minimum[1]], "v", ms=8, color="tab:red",
                    label=f"minimum {minimum[1]:.3g} at t = {minimum[0]:.3g} s")
    bottom.set_yscale("symlog", linthresh=1.0)
    bottom.set_ylabel("margin λ_div/λ − 1")
    bottom.set_xlabel("flight time t [s]")
    bottom.grid(True, which="both", alpha=0.3)
    right = bottom.twinx()
    right.plot(row_time, row_mach, "-", color="0.4", lw=1.0, label="Mach")
    right.set_ylabel("Mach number")
    lines, labels = bottom.get_legend_handles_labels()
    more, more_labels = right.get_legend_handles_labels()
    bottom.legend(lines + more, labels + more_labels, loc="best", fontsize=8)
    top.set_title(title, fontsize=10)
    target = Path(path)
    figure.savefig(target, dpi=120)
    plt.close(figure)
    return target
