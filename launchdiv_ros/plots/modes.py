"""Mode-shape figure in the style of the paper's Fig. 2: one small panel per mode."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import MaxNLocator

from launchdiv_ros.core.modal import ModalBasis


def plot_modes(basis: ModalBasis, path: str | Path, title: str | None = None) -> Path:
    """Draw the deflection y_jk (kg^-½) of every mode along x (m) and save a PNG at ``path``.

    One panel per mode on a grid of three columns, each titled with its ω (rad/s) and f (Hz).
    """
    columns = min(3, basis.count)
    rows = math.ceil(basis.count / columns)
    width, height = 3.6 * columns, 2.1 * rows + 0.9
    # A fixed layout (margins in inches turned into figure fractions) instead of tight_layout:
    # the tick labels here have a known size, and measuring every text of nine axes twice was
    # half of this figure's drawing time.
    fig, axes = plt.subplots(
        rows, columns, figsize=(width, height), squeeze=False, sharex=True,
        gridspec_kw={"left": 0.62 / width, "right": 1.0 - 0.12 / width,
                     "bottom": 0.5 / height, "top": 1.0 - (0.55 if title else 0.3) / height,
                     "wspace": 0.28, "hspace": 0.42})
    for k, ax in enumerate(axes.flat):
        if k >= basis.count:
            ax.set_visible(False)
            continue
        ax.axhline(0.0, color="0.7", linewidth=0.8)
        ax.plot(basis.stations_x, basis.deflection[k], "o-", markersize=3, linewidth=1.2)
        label = "rigid" if k < 2 else "elastic"
        ax.set_title(f"({chr(ord('a') + k) if k < 26 else k + 1}) ω{k + 1} = "
                     f"{basis.frequencies[k]:.1f} rad/s, f = {basis.frequencies_hz[k]:.1f} Hz "
                     f"[{label}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.grid(True, alpha=0.25)
        if k % columns == 0:
            ax.set_ylabel("deflection y (kg$^{-1/2}$)", fontsize=8)
        if k >= basis.count - columns:
            ax.set_xlabel("x from the nose tip (m)", fontsize=8)
            ax.xaxis.set_tick_params(labelbottom=True)
    axes.flat[0].xaxis.set_major_locator(MaxNLocator(6))
    if title:
        fig.suptitle(title, fontsize=10)
    out = Path(path)
    fig.savefig(out, dpi=110, format="png")
    plt.close(fig)
    return out
