"""Warm-up for a figure worker: importing this module draws one tiny off-screen figure.

Matplotlib pays once per process for loading the font files, building the mathtext parser and
the Agg/PNG machinery (≈ 0.2 s). ``launchdiv_ros.report`` lists this module in the forkserver
preload, so the server pays it once and every forked figure worker starts warm.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt


def warm_up() -> None:
    """Draw a 1-inch figure with the text kinds the report uses (Greek, mathtext, a colourbar)
    into memory and discard it."""
    figure, axes = plt.subplots(figsize=(1.0, 1.0))
    axes.plot([0.0, 1.0], [0.0, 1.0], "o-")
    axes.set_xlabel("x [m] φ α λ ω")
    axes.set_ylabel("$C_p$ y (kg$^{-1/2}$)")
    figure.colorbar(plt.cm.ScalarMappable(), ax=axes, extend="both")
    figure.savefig(io.BytesIO(), format="png", dpi=30)
    plt.close(figure)


warm_up()
