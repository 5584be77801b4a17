"""Mode-shape figure in the style of the paper's Fig. 2: one small panel per mode."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from launchdiv_ros.core.modal import ModalBasis


def plot_modes(basis: ModalBasis, path: str | Path, title: str | None = None) -> Path:
    """Draw the deflection y_jk (kg^-½) of every mode along x (m) and save a PNG at ``path``.

    One panel per mode on a grid of three columns, each titled with its ω (rad/s) and f (Hz).
    """
    columns = min(3, basis.count)
    rows = math.ceil(basis.count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 2.4 * rows), squeeze=False,
                             sharex=True)
    for k, ax in enumerate(axes.flat):
        if k >= basis.count:
            ax.set_visible(False)
            continue
        ax.axhline(0.0, color="0.7", linewidth=0.8)
        ax.plot(basis.stations_x, basis.deflection[k], "o-", markersize=3, linewidth=1.2)
        label = "rigid" if k < 2 else "elastic"
        ax.set_title(f"({chr(ord('a') + k) if k < 26 else k + 1}) ω{k + 1} = "
                     f"{basis.frequencies[k]:.1f} rad/s, {basis.frequencies_hz[k]:.1f} Hz "
                     f"[{label}]", fontsize=8)
        ax.tick_params(labelsize=7)
        if k % columns == 0:
            ax.set_ylabel("y (kg$^{-1/2}$)", fontsize=8)
        if k >= basis.count - columns:
            ax.set_xlabel("x from nose (m)", fontsize=8)
            ax.xaxis.set_tick_params(labelbottom=True)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120, format="png")
    plt.close(fig)
    return out
