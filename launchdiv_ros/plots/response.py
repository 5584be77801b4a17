"""Plots of the gust response and of the divergence sweep (the paper's Fig. 5, 6a and 6b)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from launchdiv_ros.core.divergence import DivergenceSweep
from launchdiv_ros.core.response import GustResponse
from launchdiv_ros.core.stability import StabilityBoundary


def plot_response(responses: GustResponse | Sequence[GustResponse], path: str | Path) -> Path:
    """Nose and tail local incidence (rad) against time (s), one pair of curves per response
    (the paper's Fig. 5 / 6a); the gust incidence α0 is drawn dashed. Writes a PNG."""
    runs = [responses] if isinstance(responses, GustResponse) else list(responses)
    figure, axes = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, response in enumerate(runs):
        colour = colours[i % len(colours)]
        label = f"λ = {response.lambda_N:g} N, α0 = {math.degrees(response.alpha0_rad):g}°"
        axes.plot(response.time, response.nose_incidence, "-o", ms=3, color=colour,
                  label=f"nose, {label}")
        axes.plot(response.time, response.tail_incidence, "--s", ms=3, color=colour,
                  label=f"tail, {label}")
        axes.axhline(response.alpha0_rad, color=colour, lw=0.8, ls=":")
    axes.set_xlabel("time t [s]")
    axes.set_ylabel("local incidence φ = α0 − ψ [rad]")
    axes.set_title("Sharp-edged gust response: nose and tail slopes")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    target = Path(path)
    figure.savefig(target, dpi=120)
    plt.close(figure)
    return target


def plot_divergence(
    sweep: DivergenceSweep, path: str | Path, boundary: StabilityBoundary | None = None
) -> Path:
    """Left: Δφ (rad) against λ (N) with λ_div (and the exact boundary) marked. Right: φ_average
    (rad) against time (s) for every λ, with t_compare and φ_initial (the paper's Fig. 6b).
    Writes a PNG."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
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
        left.text(0.05, 0.9, "not bracketed", transform=left.transAxes, color="tab:red")
    left.axvline(sweep.reference_lambda, color="tab:orange", ls=":",
                 label=f"λ_ref = {sweep.reference_lambda:.0f} N")
    if boundary is not None and boundary.lambda_N is not None:
        text = f"exact {boundary.kind} {boundary.lambda_N:.0f} N"
        if lambdas.min() <= boundary.lambda_N <= lambdas.max():
            left.axvline(boundary.lambda_N, color="tab:purple", ls="-.", label=text)
        else:
            left.text(0.02, 0.02, f"{text} (outside the sweep)", transform=left.transAxes,
                      color="tab:purple", fontsize=8)
    elif boundary is not None:
        left.text(0.02, 0.02, "exact boundary: none found", transform=left.transAxes,
                  color="tab:purple", fontsize=8)
    left.set_xlabel("divergence parameter λ = q∞·A_ref [N]")
    left.set_ylabel(f"Δφ at t = {sweep.compare_time:g} s [rad]")
    left.set_title(f"Slope criterion, α0 = {math.degrees(sweep.alpha0_rad):g}°")
    left.grid(True, alpha=0.3)
    left.legend(fontsize=8)
    for run in sweep.runs:
        if run.response is None:
            continue
        average = 0.5 * (run.response.nose_incidence + run.response.tail_incidence)
        right.plot(run.response.time, average, "-", label=f"λ = {run.lambda_N:g} N")
    right.axhline(sweep.alpha0_rad, color="k", lw=0.8, ls=":", label="φ_initial = α0")
    right.axvline(sweep.compare_time, color="0.4", lw=0.8, ls="--", label="t_compare")
    right.set_xlabel("time t [s]")
    right.set_ylabel("average slope φ_average [rad]")
    right.set_title("Average of nose and tail slopes")
    right.grid(True, alpha=0.3)
    right.legend(fontsize=7, ncol=2)
    target = Path(path)
    figure.savefig(target, dpi=120)
    plt.close(figure)
    return target
