"""The figure of a Monte Carlo study: the margin's histogram with its percentiles, and the inputs'
rank correlations with the margin."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from launchdiv_ros.core.montecarlo import StudySummary

#: The sensitivity panel shows at most this many inputs (the largest |ρ|).
SHOWN_INPUTS = 15


def plot_study(summary: StudySummary, margins_percent: Sequence[float],
               path: str | Path | BinaryIO) -> str | Path | BinaryIO:
    """Left: the histogram of the margin (percent, the finite ones) with the 1st, 5th, 50th and
    95th percentiles, 0 and the threshold; right: Spearman's ρ of the inputs with the margin
    (at most SHOWN_INPUTS), the noise level shaded. Writes a PNG at ``path`` (a file name, or
    a binary file object: the command renders to memory and writes once all is ready)."""
    values = np.asarray(margins_percent, dtype=float)
    values = values[np.isfinite(values)]
    shown = list(summary.sensitivity[:SHOWN_INPUTS])
    width, height = 12.0, max(4.2, 0.9 + 0.28 * len(shown))
    figure, (hist, bars) = plt.subplots(1, 2, figsize=(width, height), gridspec_kw={
        "left": 0.6 / width, "right": 1.0 - 0.25 / width, "bottom": 0.6 / height,
        "top": 1.0 - 0.45 / height, "wspace": 0.55, "width_ratios": (1.15, 1.0)})
    if values.size:
        hist.hist(values, bins=min(60, max(10, int(np.sqrt(values.size)))), color="0.65",
                  edgecolor="0.45", linewidth=0.4)
    margin = summary.margin
    marks = [("p01", margin.p01, "tab:red"), ("p05", margin.p05, "tab:orange"),
             ("p50", margin.p50, "tab:blue"), ("p95", margin.p95, "tab:green")]
    for label, value, colour in marks:
        if value is not None:
            hist.axvline(value, color=colour, linewidth=1.3, label=f"{label} = {value:.4g} %")
    threshold = summary.threshold_percent
    if threshold is not None and values.size:  # the reader asked about it: keep it in view
        low, high = hist.get_xlim()
        hist.set_xlim(min(low, threshold - 0.02 * (high - low)),
                      max(high, threshold + 0.02 * (high - low)))
    low, high = hist.get_xlim()
    if low <= 0.0 <= high:
        hist.axvline(0.0, color="black", linewidth=1.0, linestyle="--", label="0 (divergence)")
    if threshold is not None:
        hist.axvline(threshold, color="purple", linewidth=1.2, linestyle=":",
                     label=f"threshold {threshold:g} %")
    hist.set_xlabel("margin (λ_boundary − λ_ref)/λ_ref  [%]")
    hist.set_ylabel("samples")
    p = summary.below_zero
    hist.set_title(f"{summary.vehicle}: {summary.completed} of {summary.samples} samples; "
                   f"P(margin < 0) = {p.estimate or 0:.3g} [{p.ci_low or 0:.2g}, "
                   f"{p.ci_high or 0:.2g}]", fontsize=9)
    hist.legend(fontsize=7, loc="upper right")
    names = [name for name, _ in shown][::-1]
    rho = [0.0 if value is None else value for _, value in shown][::-1]
    colours = ["tab:blue" if value >= 0.0 else "tab:red" for value in rho]
    bars.barh(range(len(names)), rho, color=colours)
    bars.set_yticks(range(len(names)), [name if len(name) <= 40 else name[:39] + "…"
                                        for name in names], fontsize=7)
    bars.set_xlim(-1.0, 1.0)
    bars.axvline(0.0, color="black", linewidth=0.8)
    if summary.sensitivity_noise is not None:
        bars.axvspan(-summary.sensitivity_noise, summary.sensitivity_noise, color="0.9",
                     zorder=0, label=f"|ρ| < {summary.sensitivity_noise:.2g}: noise (95 %)")
        bars.legend(fontsize=7, loc="lower right")
    bars.set_xlabel("Spearman ρ with the margin")
    bars.set_title("sensitivity", fontsize=9)
    target = path if hasattr(path, "write") else Path(path)  # type: ignore[arg-type]
    figure.savefig(target, dpi=110, format="png")
    plt.close(figure)
    return target
