"""The paper's Fig. 1: structural properties along the vehicle (lumped masses, rotary inertia,
flexural rigidity), drawn from plain arrays so a bag or a vehicle file can feed it."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import ArrayLike


def plot_structure(x: ArrayLike, mass: ArrayLike, rotary_inertia: ArrayLike,
                   flexural_rigidity: ArrayLike, path: str | Path, *,
                   title: str = "") -> Path:
    """Three stacked panels against x (m from the nose tip): (a) lumped mass m_j (kg) and
    (b) rotary inertia J_j (kg·m²) as stems at the stations, (c) flexural rigidity EI (N·m²) of
    each span x_j … x_{j+1} as a step. ``flexural_rigidity`` has N − 1 values. Writes a PNG."""
    stations = np.asarray(x, dtype=float)
    masses = np.asarray(mass, dtype=float)
    inertia = np.asarray(rotary_inertia, dtype=float)
    rigidity = np.asarray(flexural_rigidity, dtype=float)
    n = stations.size
    if masses.shape != (n,) or inertia.shape != (n,) or rigidity.shape != (max(n - 1, 0),):
        raise ValueError("need N stations, N masses, N rotary inertias and N − 1 rigidities")
    # a fixed layout: three stacked axes with known labels need no layout engine's text passes
    top_margin = 0.75 if title else 0.45
    figure, (top, middle, bottom) = plt.subplots(
        3, 1, figsize=(7.5, 8.0), sharex=True,
        gridspec_kw={"left": 0.9 / 7.5, "right": 1.0 - 0.2 / 7.5, "bottom": 0.55 / 8.0,
                     "top": 1.0 - top_margin / 8.0, "hspace": 0.3})
    top.stem(stations, masses, basefmt=" ")
    top.set_ylabel("lumped mass m [kg]")
    top.set_title(f"(a) lumped masses, total {masses.sum():.1f} kg")
    middle.stem(stations, inertia, basefmt=" ", linefmt="C1-", markerfmt="C1o")
    middle.set_ylabel("rotary inertia J [kg·m²]")
    middle.set_title("(b) rotary inertia about a diameter")
    if n > 1:
        edges = np.append(stations[:-1], stations[-1])
        bottom.stairs(rigidity, edges, color="C2", lw=2, baseline=None)
        bottom.plot(stations, np.zeros(n), "|", color="0.4", ms=10, label="stations")
        bottom.set_ylim(0.0, 1.15 * rigidity.max())
        bottom.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
        bottom.legend(fontsize=8, loc="lower right")
    bottom.set_ylabel("flexural rigidity EI [N·m²]")
    bottom.set_xlabel("x from the nose tip [m]")
    bottom.set_title("(c) flexural rigidity of each span")
    for axes in (top, middle, bottom):
        axes.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    target = Path(path)
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target
