"""The paper's Fig. 3: the surface panel mesh, coloured by a per-panel value (e.g. Cp)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from numpy.typing import ArrayLike

from launchdiv_ros.core.aero.mesh import BASE, BODY, FIN, PanelMesh

ROBUST_PERCENTILES = (2.0, 98.0)


def robust_range(values: ArrayLike, percentiles: tuple[float, float] = ROBUST_PERCENTILES
                 ) -> tuple[float, float, int]:
    """(low, high, clipped): the colour range of ``values`` between the two percentiles (NaN
    ignored; a constant field gets a unit range) and how many values fall outside it."""
    data = np.asarray(values, dtype=float).ravel()
    finite = data[np.isfinite(data)]
    if finite.size == 0:
        return 0.0, 1.0, 0
    low, high = (float(v) for v in np.percentile(finite, percentiles))
    if not high > low:
        low, high = float(finite.min()), float(finite.max())
    if not high > low:
        return low, low + 1.0, 0
    clipped = int(np.count_nonzero((finite < low) | (finite > high)))
    return low, high, clipped


def _unwrapped_body(mesh: PanelMesh) -> tuple[list[np.ndarray], np.ndarray]:
    """Body-side panels as (x [m], roll angle φ [deg]) polygons; φ = 0 on top, 90 starboard."""
    index = np.flatnonzero(mesh.component == BODY)
    corners = mesh.corners[index]
    radius = np.hypot(corners[..., 1], corners[..., 2])
    phi = np.degrees(np.arctan2(corners[..., 1], corners[..., 2]))
    polygons: list[np.ndarray] = []
    owner: list[int] = []
    for k in range(index.size):
        angles = phi[k].copy()
        on_axis = radius[k] < 1e-9 * max(float(radius.max()), 1e-300)
        if np.any(~on_axis):  # a tip corner has no angle: take its neighbours'
            angles[on_axis] = np.mean(angles[~on_axis])
        if angles.max() - angles.min() > 180.0:  # across the seam at the bottom, φ = ±180°
            below = angles < 0.0
            polygons.append(np.column_stack([corners[k, :, 0], angles + 360.0 * below]))
            owner.append(index[k])
            angles = angles - 360.0 * ~below  # and its copy at the other edge
        polygons.append(np.column_stack([corners[k, :, 0], angles]))
        owner.append(index[k])
    return polygons, np.array(owner, dtype=int)


def plot_mesh(mesh: PanelMesh, values: ArrayLike | None = None, path: str | Path = "mesh.png",
              *, value_label: str = "C_p", title: str = "") -> Path:
    """Draw ``mesh`` and write a PNG to ``path``.

    (a) a 3D view of every panel (radial scale exaggerated against the length so a slender
    vehicle is visible); (b) the body side unwrapped, x (m from the nose tip) against the roll
    angle φ (deg, 0 = top, +90 = starboard). Panels are coloured by ``values`` (one per panel,
    e.g. the pressure coefficient, labelled ``value_label``), or by component when None.
    """
    n = mesh.panel_count
    if values is None:
        colours = np.minimum(mesh.component, FIN).astype(float)
        norm = Normalize(vmin=BODY, vmax=FIN)
        cmap = plt.get_cmap("Set2")
        label = "component (0 body, 1 base, 2 fins)"
    else:
        colours = np.asarray(values, dtype=float).ravel()
        if colours.shape != (n,):
            raise ValueError(f"values: {colours.size} given, the mesh has {n} panels")
        low, high, clipped = robust_range(colours, ROBUST_PERCENTILES)
        norm = Normalize(vmin=low, vmax=high)
        cmap = plt.get_cmap("coolwarm")
        lo_pct, hi_pct = ROBUST_PERCENTILES
        # a few extreme panels (a stagnation point, the base edge) would otherwise set the
        # range and leave the rest of the body one colour: say how the range was chosen
        label = (f"{value_label}\n(colours span the {lo_pct:g}–{hi_pct:g} percentiles of the "
                 f"panels; {clipped} beyond: end colours)")
    face = cmap(norm(colours))

    figure = plt.figure(figsize=(11.0, 8.0))
    view = figure.add_axes((0.0, 0.41, 0.86, 0.54), projection="3d")
    view.add_collection3d(Poly3DCollection(mesh.corners, facecolors=face, edgecolors="0.25",
                                           linewidths=0.15))
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    span = float(max(hi[1] - lo[1], hi[2] - lo[2], 1e-12))
    centre = 0.5 * (lo + hi)
    view.set_xlim(lo[0], hi[0])
    view.set_ylim(centre[1] - span / 2, centre[1] + span / 2)
    view.set_zlim(centre[2] - span / 2, centre[2] + span / 2)
    view.set_box_aspect((4.0, 1.0, 1.0), zoom=1.25)
    view.view_init(elev=22.0, azim=-60.0)
    view.set_xlabel("x [m]", labelpad=14)  # clear of the tick labels
    view.set_ylabel("y [m]")
    view.set_zlabel("z [m]")
    fins = int(np.count_nonzero(np.unique(mesh.component) >= FIN))
    base = "flat base" if np.any(mesh.component == BASE) else "closed"
    view.set_title(f"(a) {n} panels ({fins} fins, {base}); radial scale exaggerated")

    flat = figure.add_axes((0.08, 0.07, 0.76, 0.33))
    polygons, index = _unwrapped_body(mesh)
    flat.add_collection(PolyCollection(polygons, facecolors=face[index], edgecolors="0.3",
                                       linewidths=0.15))
    if polygons:
        points = np.concatenate(polygons)
        flat.set_xlim(points[:, 0].min(), points[:, 0].max())
        flat.set_ylim(-180.0, 180.0)
        flat.set_yticks(np.arange(-180.0, 181.0, 90.0))
    flat.set_xlabel("x from the nose tip [m]")
    flat.set_ylabel("roll angle φ [deg] (0 top, 90 starboard)")
    flat.set_title("(b) body side, unwrapped (white slivers: the fin roots)"
                   if fins else "(b) body side, unwrapped")
    mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    extend = "neither" if values is None else "both"
    figure.colorbar(mappable, cax=figure.add_axes((0.88, 0.1, 0.02, 0.8)), label=label,
                    extend=extend)
    if title:
        figure.suptitle(title)
    target = Path(path)
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target
