"""Plots of the gust response and of the divergence sweep (the paper's Fig. 5, 6a and 6b)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from launchdiv_ros.core.divergence import DivergenceSweep
from launchdiv_ros.core.response import GustResponse
from launchdiv_ros.core.stability import StabilityBoundary


def _run_colours(count: int) -> list:
    """One colour per run: the default cycle for a few, an ordered colormap for many (so the
    colour order follows the swept value and neighbouring runs stay distinguishable)."""
    if count <= 6:
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        return [cycle[i % len(cycle)] for i in range(count)]
    return list(plt.get_cmap("viridis")(np.linspace(0.0, 0.9, count)))


def plot_response(responses: GustResponse | Sequence[GustResponse], path: str | Path, *,
                  title: str = "", varied: str = "") -> Path:
    """Nose and tail local incidence (rad) against time (s), one pair of curves per response
    (the paper's Fig. 5 / 6a); each run's gust incidence α0 is drawn dotted. Writes a PNG.

    ``varied`` ("lambda" or "alpha") names the quantity that differs between the runs: the
    legend then lists only it (the common one goes in the title); empty lists both. The legend
    sits outside the axes so it never covers a curve."""
    runs = [responses] if isinstance(responses, GustResponse) else list(responses)
    # a fixed layout (margins in inches), the legend in the right margin: no layout engine
    # measuring every text, and the legend can never cover a curve
    width, height, legend_in = 8.8, 4.6, 1.9
    right = 1.0 - (legend_in + 0.1) / width
    figure, axes = plt.subplots(figsize=(width, height), gridspec_kw={
        "left": 0.8 / width, "right": right, "bottom": 0.55 / height, "top": 1.0 - 0.35 / height})
    colours = _run_colours(len(runs))
    handles = []
    for colour, response in zip(colours, runs, strict=True):
        degrees = math.degrees(response.alpha0_rad)
        if varied == "lambda":
            label = f"λ = {response.lambda_N:g} N"
        elif varied == "alpha":
            label = f"α0 = {degrees:g}°"
        else:
            label = f"λ = {response.lambda_N:g} N, α0 = {degrees:g}°"
        (line,) = axes.plot(response.time, response.nose_incidence, "-o", ms=2.5, lw=1.2,
                            color=colour, label=label)
        axes.plot(response.time, response.tail_incidence, "--s", ms=2.5, lw=1.2, color=colour)
        axes.axhline(response.alpha0_rad, color=colour, lw=0.8, ls=":")
        handles.append(line)
    style = [Line2D([], [], color="0.3", ls="-", marker="o", ms=2.5, label="nose φ_nose"),
             Line2D([], [], color="0.3", ls="--", marker="s", ms=2.5, label="tail φ_tail"),
             Line2D([], [], color="0.3", ls=":", lw=0.8, label="gust incidence α0")]
    axes.set_xlabel("time after the gust t [s]")
    axes.set_ylabel("local incidence φ = α0 − ψ [rad]")
    axes.set_title(title or "Sharp-edged gust response: nose and tail slopes", fontsize=10)
    axes.grid(True, alpha=0.3)
    figure.legend(handles=handles + style, loc="upper left", fontsize=8, frameon=False,
                  bbox_to_anchor=(right + 0.01, 1.0 - 0.3 / height))
    target = Path(path)
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target


def plot_divergence(
    sweep: DivergenceSweep, path: str | Path, boundary: StabilityBoundary | None = None
) -> Path:
    """Left: Δφ (rad) against λ (N) with λ_div (and the exact boundary) marked. Right: φ_average
    (rad) against time (s) for every λ, with t_compare and φ_initial (the paper's Fig. 6b).
    Writes a PNG."""
    # a fixed layout (margins in inches; the right panel's legend in the right margin)
    width, height = 12.6, 4.8
    figure, (left, right) = plt.subplots(1, 2, figsize=(width, height), gridspec_kw={
        "left": 0.85 / width, "right": 1.0 - 1.45 / width, "bottom": 0.55 / height,
        "top": 1.0 - 0.35 / height, "wspace": 0.22})
    lambdas = np.array([run.lambda_N for run in sweep.runs])
    deltas = np.array([run.delta_phi for run in sweep.runs])
    stable = np.array([run.stable for run in sweep.runs])
    left.plot(lambdas, deltas, "-", color="0.5")
    left.plot(lambdas[stable], deltas[stable], "o", color="tab:green", label="stable")
    left.plot(lambdas[~stable], deltas[~stable], "s", color="tab:red", label="unstable")
    left.axhline(0.0, color="k", lw=0.8)
    if sweep.lambda_div is not None:
        left.axvline(sweep.lambda_div, color="tab:blue", ls="--",
                     label=f"λ_div = {sweep.lambda_div:.0f} N")
    else:
        left.plot([], [], " ", label="λ_div not bracketed")
    # λ_ref far below the sweep would squeeze the swept points into a corner: mark it on the
    # axis only when it lies within the sweep's neighbourhood, else say where it is.
    span = float(lambdas.max() - lambdas.min()) or abs(float(lambdas.max())) or 1.0
    near = lambdas.min() - 0.5 * span <= sweep.reference_lambda <= lambdas.max() + 0.5 * span
    if near:
        left.axvline(sweep.reference_lambda, color="tab:orange", ls=":",
                     label=f"λ_ref = {sweep.reference_lambda:.0f} N")
    else:
        side = "left" if sweep.reference_lambda < lambdas.min() else "right"
        left.plot([], [], " ", label=f"λ_ref = {sweep.reference_lambda:.0f} N (off the {side})")
    if boundary is not None and boundary.lambda_N is not None:
        text = f"exact {boundary.kind} {boundary.lambda_N:.0f} N"
        if lambdas.min() <= boundary.lambda_N <= lambdas.max():
            left.axvline(boundary.lambda_N, color="tab:purple", ls="-.", label=text)
        else:
            left.plot([], [], " ", label=f"{text} (outside the sweep)")
    elif boundary is not None:
        left.plot([], [], " ", label="exact boundary: none found")
    left.set_xlabel("divergence parameter λ = q∞·A_ref [N]")
    left.set_ylabel(f"Δφ at t = {sweep.compare_time:g} s [rad]")
    left.set_title(f"Slope criterion, α0 = {math.degrees(sweep.alpha0_rad):g}°")
    left.grid(True, alpha=0.3)
    left.legend(fontsize=8, loc="upper left")
    colours = _run_colours(sum(run.response is not None for run in sweep.runs))
    for run in sweep.runs:
        if run.response is None:
            continue
        average = 0.5 * (run.response.nose_incidence + run.response.tail_incidence)
        right.plot(run.response.time, average, "-", color=colours[len(right.lines)],
                   label=f"λ = {run.lambda_N:g} N")
    right.axhline(sweep.alpha0_rad, color="k", lw=0.8, ls=":", label="φ_initial = α0")
    right.axvline(sweep.compare_time, color="0.4", lw=0.8, ls="--", label="t_compare")
    right.set_xlabel("time after the gust t [s]")
    right.set_ylabel("average slope φ_average = (φ_nose + φ_tail)/2 [rad]")
    right.set_title("Average of nose and tail slopes")
    right.grid(True, alpha=0.3)
    right.legend(fontsize=7, loc="center left",
                 bbox_to_anchor=(1.01, 0.5), frameon=False)
    target = Path(path)
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target
