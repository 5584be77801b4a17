"""From per-panel pressure slopes to the loads of the structural segments, exactly.

A panel's pressure is constant over it; a structural segment is the slab ξ_j ≤ x ≤ ξ_{j+1}
(docs/conventions.md §3). A panel that lies in one segment hands it its whole load, at its
centroid. A panel that a segment edge cuts (a swept fin panel, a body panel of a mesh whose rings
are not aligned with the edges) is split along the plane x = ξ: each of its two triangles,
(0, 1, 2) and (0, 2, 3), is clipped to every slab it reaches, and each piece hands its own
segment the force −Cp·(its vector area) at its own centroid. The pieces of a triangle tile it,
so the segments still sum to the panel's load: the split moves load between segments, never
creates or loses any.

Units: x in m from the nose tip, z up; the transfer gives the normal force on q (m², +z) and the
nose-up moment on q about each station x_j (m³) per unit Cp.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse
from numpy.typing import NDArray

if TYPE_CHECKING:
    from launchdiv_ros.core.aero.mesh import PanelMesh

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def segment_edges(stations_x: FloatArray, length: float) -> FloatArray:
    """ξ_0 … ξ_N (m): 0, the midpoints between stations, the vehicle length."""
    x = np.asarray(stations_x, dtype=float)
    return np.concatenate([[0.0], 0.5 * (x[1:] + x[:-1]), [length]])


def _clip_polygon(points: list[FloatArray], x: float, keep_above: bool) -> list[FloatArray]:
    """The part of a planar convex polygon on one side of the plane through x (m), normal e_x
    (Sutherland–Hodgman against one plane)."""
    out: list[FloatArray] = []
    count = len(points)
    for i in range(count):
        a, b = points[i], points[(i + 1) % count]
        da, db = a[0] - x, b[0] - x
        inside_a = da >= 0.0 if keep_above else da <= 0.0
        inside_b = db >= 0.0 if keep_above else db <= 0.0
        if inside_a:
            out.append(a)
        if inside_a != inside_b and da != db:
            out.append(a + (b - a) * (da / (da - db)))
    return out


def _polygon_area_centroid(points: list[FloatArray]) -> tuple[FloatArray, FloatArray]:
    """Vector area (m², right-hand rule) and area centroid (m) of a planar polygon, by a fan of
    triangles from its first vertex."""
    area = np.zeros(3)
    moment = np.zeros(3)
    weight = 0.0
    for i in range(1, len(points) - 1):
        a, b, c = points[0], points[i], points[i + 1]
        vector = 0.5 * np.cross(b - a, c - a)
        size = float(np.linalg.norm(vector))
        area += vector
        moment += size * (a + b + c) / 3.0
        weight += size
    centroid = moment / weight if weight > 0.0 else np.mean(points, axis=0)
    return area, centroid


def _triangle_pieces(corners: FloatArray, edges: FloatArray
                     ) -> list[tuple[int, FloatArray, FloatArray]]:
    """(slab index, vector area, centroid) of the pieces of one triangle (3, 3) between
    consecutive ``edges`` (the slab of index s is edges[s] ≤ x ≤ edges[s + 1])."""
    low, high = float(corners[:, 0].min()), float(corners[:, 0].max())
    first = max(int(np.searchsorted(edges, low, side="right")) - 1, 0)
    last = min(int(np.searchsorted(edges, high, side="left")), edges.size - 1)
    pieces = []
    for slab in range(first, last):
        polygon = [corners[0], corners[1], corners[2]]
        if slab > 0:
            polygon = _clip_polygon(polygon, float(edges[slab]), keep_above=True)
        if slab + 1 < edges.size - 1 and len(polygon) >= 3:
            polygon = _clip_polygon(polygon, float(edges[slab + 1]), keep_above=False)
        if len(polygon) >= 3:
            area, centroid = _polygon_area_centroid(polygon)
            if np.any(area != 0.0):
                pieces.append((slab, area, centroid))
    return pieces


@dataclass(frozen=True, eq=False)
class SegmentTransfer:
    """The linear map from per-panel pressure coefficients to segment loads (module docstring).

    ``normal`` (N, P): normal force on q of each segment per unit Cp of each panel, m² (+z);
    ``moment`` (N, P): nose-up moment on q about x_j, m³. ``segment_of_panel`` (P,): the segment
    holding each panel's centroid; ``split`` (P,): True for a panel a segment edge cuts.
    """

    stations_x: FloatArray
    edges: FloatArray
    normal: scipy.sparse.csr_matrix
    moment: scipy.sparse.csr_matrix
    segment_of_panel: IntArray
    split: NDArray[np.bool_]

    def normal_force(self, cp: FloatArray) -> FloatArray:
        """Segment normal forces on q (m², +z) of per-panel Cp (P,) or (P, L)."""
        return np.asarray(self.normal @ cp)

    def pitching_moment(self, cp: FloatArray) -> FloatArray:
        """Segment nose-up moments on q about x_j (m³) of per-panel Cp (P,) or (P, L)."""
        return np.asarray(self.moment @ cp)


def segment_transfer(mesh: PanelMesh, stations_x: FloatArray, length: float) -> SegmentTransfer:
    """The exact transfer of ``mesh``'s panel loads onto the segments of stations x_j (m) of a
    body ``length`` (m) long (module docstring)."""
    x = np.asarray(stations_x, dtype=float)
    edges = segment_edges(x, length)
    count = x.size
    centre = mesh.centroids
    vector = -np.asarray(mesh.normals) * np.asarray(mesh.areas)[:, None]  # force per unit Cp
    segment = np.clip(np.searchsorted(edges, centre[:, 0], side="right") - 1, 0, count - 1)
    corners = mesh.corners
    inner = edges[1:-1]
    low, high = corners[..., 0].min(axis=1), corners[..., 0].max(axis=1)
    # Cut by an interior edge: some edge strictly between the panel's extreme x (a panel whose
    # corner only touches an edge lies in one segment).
    tolerance = 1e-12 * max(length, 1.0)
    split = np.zeros(mesh.panel_count, dtype=bool)
    if inner.size:
        first_above = np.searchsorted(inner, low + tolerance, side="right")
        inside = first_above < inner.size
        split[inside] = inner[first_above[inside]] < high[inside] - tolerance
    whole = np.flatnonzero(~split)
    rows = [segment[whole]]
    columns = [whole]
    normal_values = [vector[whole, 2]]
    moment_values = [-(centre[whole, 0] - x[segment[whole]]) * vector[whole, 2]
                     + centre[whole, 2] * vector[whole, 0]]
    extra_rows, extra_columns, extra_normal, extra_moment = [], [], [], []
    for p in np.flatnonzero(split):
        c = corners[p]
        for triangle in (c[[0, 1, 2]], c[[0, 2, 3]]):
            for slab, area, piece_centre in _triangle_pieces(triangle, edges):
                force = -area  # per unit Cp: −Cp·(vector area)
                extra_rows.append(slab)
                extra_columns.append(p)
                extra_normal.append(force[2])
                extra_moment.append(-(piece_centre[0] - x[slab]) * force[2]
                                    + piece_centre[2] * force[0])
    if extra_rows:
        rows.append(np.asarray(extra_rows, dtype=np.int64))
        columns.append(np.asarray(extra_columns, dtype=np.int64))
        normal_values.append(np.asarray(extra_normal))
        moment_values.append(np.asarray(extra_moment))
    r, c = np.concatenate(rows), np.concatenate(columns)
    shape = (count, mesh.panel_count)
    normal = scipy.sparse.csr_matrix((np.concatenate(normal_values), (r, c)), shape=shape)
    moment = scipy.sparse.csr_matrix((np.concatenate(moment_values), (r, c)), shape=shape)
    return SegmentTransfer(x, edges, normal, moment, segment.astype(np.int64), split)
