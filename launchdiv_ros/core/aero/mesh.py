"""Surface panel mesh of the vehicle for the 3D low-order panel method (docs/conventions.md §6).

Axes (docs/conventions.md §1): x aft from the nose tip (m), y starboard (m), z up (m); the x–z
plane is the
pitch plane and a plane of symmetry. A surface point at axial station x, radius r and roll angle
φ is (x, r sin φ, r cos φ): φ = 0 is the top (+z), φ = 90° is starboard (+y).

The mesh is a closed polyhedron of planar-ish quadrilaterals (a triangle repeats its last vertex)
whose right-hand-rule normals point out of the body:

- the body of revolution: rings of nodes at axial stations (clustered at the nose tip, the
  shoulders, the fin root leading/trailing edges and the base), triangles where a ring collapses
  onto the axis (a pointed or round tip, a closed tail);
- a flat base: a disc of quadrilateral rings with triangles at its centre; its rim sheds a wake;
- fins: thick panels of a symmetric NACA 00xx-type section with a closed (sharp) trailing edge,
  welded to the body: in the fin region the body rings carry two nodes at the fin-root surface
  points, so the fin-root airfoil edges are body panel edges, and the body strip under the fin
  is left out; a flat tip cap (split on the fin mid-plane) closes the fin.

Every circumferential node set is symmetric about y = 0 with nodes at the top and the bottom, so
no panel straddles the pitch plane and each panel has a mirror partner (``mirror_index``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from launchdiv_ros.core.errors import InputError, MeshError, UnsupportedError

if TYPE_CHECKING:
    from launchdiv_ros.core.vehicle import Fins, Geometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Component codes of ``PanelMesh.component``: body side, flat base face, fin k is FIN + k.
BODY, BASE, FIN = 0, 1, 2

#: Vertices closer than this fraction of the mesh size are one vertex (welding shared edges).
_WELD_FRACTION = 1e-9

#: A pointed fin tip (tip_chord = 0) tapers the section so that t/c never exceeds this (or the
#: root's t/c if larger), closing the tip to a point.
_MAX_TIP_THICKNESS_RATIO = 0.10


# --------------------------------------------------------------------------------------------
# resolution


#: The names Resolution.preset accepts, coarsest first: every CLI option and node parameter uses
#: this list.
RESOLUTION_PRESETS = ("coarse", "default", "fine")


@dataclass(frozen=True)
class Resolution:
    """Mesh resolution, as interval counts.

    ``axial``: body axial intervals outside the fin-root region (split among the segments between
    shoulders, in proportion to length, the nose weighted 3×); ``circumferential``: body nodes
    around a ring (even, ≥ 4; split among the gaps between the top, the bottom and the fin roots,
    so the actual count can differ by a node or two); ``chordwise``: fin chordwise intervals
    (these are also the body's axial intervals under the fin root); ``spanwise``: fin spanwise
    intervals.
    """

    axial: int
    circumferential: int
    chordwise: int
    spanwise: int
    cluster_roots: bool = False

    def __post_init__(self) -> None:
        minimum = {"axial": 2, "circumferential": 4, "chordwise": 2, "spanwise": 1}
        for name, low in minimum.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise MeshError(f"resolution.{name} = {value!r}: must be an integer")
            if value < low:
                raise MeshError(f"resolution.{name} = {value}: must be ≥ {low}")
        if self.circumferential % 2:
            raise MeshError(f"resolution.circumferential = {self.circumferential}: must be even "
                            "(nodes at the top and the bottom, symmetric about the pitch plane)")

    @classmethod
    def preset(cls, name: str) -> Resolution:
        """``coarse`` (480 panels on the sample vehicle, for unit tests), ``default`` (2,400)
        or ``fine`` (7,120); any other name raises :class:`InputError`."""
        presets = {
            "coarse": cls(axial=16, circumferential=12, chordwise=6, spanwise=3),
            "default": cls(axial=48, circumferential=24, chordwise=12, spanwise=8),
            "fine": cls(axial=100, circumferential=40, chordwise=20, spanwise=12),
        }
        if name not in presets:
            raise InputError(f"resolution = {name!r}: must be one of {', '.join(presets)}")
        return presets[name]


# --------------------------------------------------------------------------------------------
# the mesh


@dataclass(frozen=True, eq=False)
class PanelMesh:
    """A closed surface panel mesh (see the module docstring for axes and conventions).

    ``vertices`` (V, 3) m; ``panels`` (P, 4) vertex indices, right-hand-rule normal out of the
    body, a triangle repeats its last vertex; ``component`` (P,): 0 body side, 1 flat base,
    2 + k fin k; ``mirror_index`` (P,): the panel's image under y → −y (never itself).

    Wakes: ``wake_edges`` (W, 2) are the shedding edge segments (every fin trailing-edge
    segment, and the rim of a flat base), ordered as the ``wake_upper`` panel traverses them;
    ``wake_lower`` is the panel on the other side, which traverses the edge the other way.
    The Kutta condition is μ_wake = μ_upper − μ_lower. A wake panel shed from edge (a, b) and
    continued downstream to (a', b') with the loop (b, a, a', b') has its normal on the upper
    side (it continues the upper surface with a consistent orientation). For a fin the upper
    side is the one toward increasing roll angle φ; for the base rim the upper panel is the body
    side panel and the lower one the base panel.

    ``nominal_volume`` (m³) is the volume of the exact geometry the mesh discretises, if known
    (:func:`check_mesh` compares the enclosed volume with it).
    """

    vertices: FloatArray
    panels: IntArray
    component: IntArray
    mirror_index: IntArray
    wake_edges: IntArray
    wake_upper: IntArray
    wake_lower: IntArray
    nominal_volume: float | None = field(default=None)
    collocation: FloatArray | None = field(default=None)

    def __post_init__(self) -> None:
        for name in ("vertices", "panels", "component", "mirror_index", "wake_edges",
                     "wake_upper", "wake_lower"):
            array = np.array(getattr(self, name), dtype=float if name == "vertices" else np.int64)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        if self.collocation is not None:
            points = np.array(self.collocation, dtype=float)
            if points.shape != (self.panel_count, 3):
                raise MeshError(f"collocation: shape {points.shape}, must be "
                                f"({self.panel_count}, 3)")
            points.setflags(write=False)
            object.__setattr__(self, "collocation", points)

    @property
    def panel_count(self) -> int:
        return int(self.panels.shape[0])

    @cached_property
    def corners(self) -> FloatArray:
        """Corner coordinates (P, 4, 3), m (a triangle repeats its last corner)."""
        return self.vertices[self.panels]

    @cached_property
    def _area_vectors(self) -> FloatArray:
        # Half the cross product of the diagonals: the exact vector area of a (possibly
        # non-planar) quadrilateral, and of a triangle when the last corner repeats.
        c = self.corners
        return 0.5 * np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 1])

    @cached_property
    def areas(self) -> FloatArray:
        """Panel areas (P,), m² (magnitude of the vector area)."""
        return np.linalg.norm(self._area_vectors, axis=1)

    @cached_property
    def normals(self) -> FloatArray:
        """Unit outward normals (P, 3) (direction of the vector area)."""
        return self._area_vectors / np.maximum(self.areas, 1e-300)[:, None]

    @cached_property
    def centroids(self) -> FloatArray:
        """Area centroids (P, 3), m: for a quadrilateral, the mean of the area centroids of
        its two triangulations, (0, 1, 2) + (0, 2, 3) and (1, 2, 3) + (1, 3, 0), so the point
        does not depend on which corner the loop starts at (mirror images map exactly)."""
        c = self.corners

        def split(a: int, b: int, d: int, e: int) -> FloatArray:
            a1 = np.linalg.norm(np.cross(c[:, b] - c[:, a], c[:, d] - c[:, a]), axis=1)
            a2 = np.linalg.norm(np.cross(c[:, d] - c[:, a], c[:, e] - c[:, a]), axis=1)
            g1 = (c[:, a] + c[:, b] + c[:, d]) / 3.0
            g2 = (c[:, a] + c[:, d] + c[:, e]) / 3.0
            return (a1[:, None] * g1 + a2[:, None] * g2) / np.maximum(a1 + a2, 1e-300)[:, None]

        return 0.5 * (split(0, 1, 2, 3) + split(1, 2, 3, 0))

    @property
    def surface_area(self) -> float:
        """Total wetted area, m²."""
        return float(np.sum(self.areas))

    @cached_property
    def volume(self) -> float:
        """Signed enclosed volume, m³ (exact for the triangulated surface; > 0 when outward)."""
        c = self.corners
        det1 = np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 1], c[:, 2]))
        det2 = np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 2], c[:, 3]))
        return float(np.sum(det1 + det2) / 6.0)

    @property
    def starboard(self) -> NDArray[np.bool_]:
        """Mask of the panels on the starboard half (centroid y > 0): a half model."""
        return self.centroids[:, 1] > 0.0

    def mirrored(self) -> PanelMesh:
        """The image of the mesh in y → −y, panel i the image of panel i.

        The vertex loops are reversed so the normals still point out of the body; the wake
        edges are reversed too, so they stay ordered as their upper panel traverses them.
        For a symmetric mesh, ``mirrored().centroids[i] == centroids[mirror_index[i]]``.
        """
        vertices = self.vertices * np.array([1.0, -1.0, 1.0])
        panels = self.panels[:, ::-1].copy()
        triangles = self.panels[:, 3] == self.panels[:, 2]
        # A reversed triangle (c, c, b, a) must again repeat its last vertex: (c, b, a, a).
        panels[triangles] = self.panels[triangles][:, [2, 1, 0, 0]]
        collocation = (None if self.collocation is None
                       else self.collocation * np.array([1.0, -1.0, 1.0]))
        return PanelMesh(vertices, panels, self.component, self.mirror_index,
                         self.wake_edges[:, ::-1], self.wake_upper, self.wake_lower,
                         self.nominal_volume, collocation)

    def stretched(self, x_factor: float) -> PanelMesh:
        """The same topology with x scaled by ``x_factor`` about the nose tip (x = 0).

        The Göthert rule solves the incompressible problem on the geometry stretched by 1/β
        along the free stream (docs/conventions.md §6): ``mesh.stretched(1 / beta)``.
        """
        if not (math.isfinite(x_factor) and x_factor > 0.0):
            raise InputError(f"x_factor = {x_factor!r}: must be a finite number > 0")
        vertices = self.vertices * np.array([x_factor, 1.0, 1.0])
        volume = None if self.nominal_volume is None else self.nominal_volume * x_factor
        collocation = (None if self.collocation is None
                       else self.collocation * np.array([x_factor, 1.0, 1.0]))
        return PanelMesh(vertices, self.panels, self.component, self.mirror_index,
                         self.wake_edges, self.wake_upper, self.wake_lower, volume, collocation)


# --------------------------------------------------------------------------------------------
# checks


def _edges(panels: IntArray) -> tuple[IntArray, IntArray]:
    """Directed edges (E, 2) of every panel loop (a triangle's repeated vertex skipped) and the
    panel each comes from."""
    starts = panels
    ends = np.roll(panels, -1, axis=1)
    keep = starts != ends
    owner = np.broadcast_to(np.arange(panels.shape[0])[:, None], panels.shape)
    return np.stack([starts[keep], ends[keep]], axis=1), owner[keep]


def check_mesh(mesh: PanelMesh, *, volume_rtol: float = 0.4) -> None:
    """Raise :class:`MeshError` unless ``mesh`` is a solvable closed outward mesh.

    Checks: no degenerate panel (4 distinct vertices, or a triangle repeating its last one, and
    area > 1e-12 of the mesh size squared); closed and consistently oriented (every edge is
    traversed exactly once in each direction, i.e. shared by exactly two panels); the enclosed
    volume > 0 (outward normals) and within ``volume_rtol`` of ``nominal_volume`` if known (the
    coarsest legal ring, 4 nodes, holds 64 % of a circle); every wake edge is a mesh edge
    between its upper and lower panels, ordered as the upper panel traverses it; the mirror
    index is an involution without fixed points mapping centroids (x, y, z) → (x, −y, z).
    """
    v, p = mesh.vertices, mesh.panels
    if v.ndim != 2 or v.shape[1] != 3 or p.ndim != 2 or p.shape[1] != 4 or p.shape[0] < 4:
        raise MeshError(f"mesh shape = {v.shape}, {p.shape}: needs (V, 3) vertices and ≥ 4 "
                        "(P, 4) panels")
    if p.min() < 0 or p.max() >= v.shape[0]:
        raise MeshError("mesh.panels: vertex index out of range")
    n = p.shape[0]
    for name in ("component", "mirror_index"):
        if getattr(mesh, name).shape != (n,):
            raise MeshError(f"mesh.{name}: shape {getattr(mesh, name).shape} must be ({n},)")
    distinct = np.array([len(set(row)) for row in p.tolist()])
    triangle = p[:, 3] == p[:, 2]
    bad = ~(((distinct == 4) & ~triangle) | ((distinct == 3) & triangle))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(f"mesh.panels[{i}] = {p[i].tolist()}: degenerate (needs 4 distinct "
                        "vertices, or 3 with the last repeated)")
    size = float(np.ptp(v, axis=0).max())
    tiny = mesh.areas <= 1e-12 * size * size
    if np.any(tiny):
        i = int(np.flatnonzero(tiny)[0])
        raise MeshError(f"mesh.panels[{i}] area = {mesh.areas[i]:g} m²: degenerate panel")

    edges, owner = _edges(p)
    key = edges[:, 0] * v.shape[0] + edges[:, 1]
    rev = edges[:, 1] * v.shape[0] + edges[:, 0]
    unique, counts = np.unique(key, return_counts=True)
    if np.any(counts > 1):
        e = unique[counts > 1][0]
        raise MeshError(f"mesh edge {divmod(int(e), v.shape[0])}: traversed twice the same way "
                        "(non-manifold or inconsistently oriented normals)")
    open_edges = ~np.isin(rev, key)
    if np.any(open_edges):
        e = edges[open_edges][0]
        raise MeshError(f"mesh edge {e.tolist()}: open (shared by one panel only, "
                        f"{int(np.count_nonzero(open_edges))} such edges)")

    volume = mesh.volume
    if not volume > 0.0:
        raise MeshError(f"mesh volume = {volume:g} m³: must be > 0 (normals must point out)")
    if mesh.nominal_volume is not None:
        error = abs(volume / mesh.nominal_volume - 1.0)
        if error > volume_rtol:
            raise MeshError(f"mesh volume = {volume:g} m³: differs from the body's "
                            f"{mesh.nominal_volume:g} m³ by {100 * error:.1f} % "
                            f"(> {100 * volume_rtol:g} %)")

    w = mesh.wake_edges
    if w.size:
        owner_of = dict(zip(key.tolist(), owner.tolist(), strict=True))
        for j, (a, b) in enumerate(w.tolist()):
            upper = owner_of.get(a * v.shape[0] + b)
            lower = owner_of.get(b * v.shape[0] + a)
            if upper != mesh.wake_upper[j] or lower != mesh.wake_lower[j]:
                raise MeshError(f"mesh.wake_edges[{j}] = {[a, b]}: not the edge between its "
                                f"upper panel {mesh.wake_upper[j]} and lower panel "
                                f"{mesh.wake_lower[j]}")

    m = mesh.mirror_index
    if np.any(m < 0) or np.any(m >= n) or np.any(m[m] != np.arange(n)) or np.any(m == np.arange(n)):
        raise MeshError("mesh.mirror_index: must be an involution without fixed points")
    image = mesh.centroids[m] * np.array([1.0, -1.0, 1.0])
    if np.max(np.abs(image - mesh.centroids)) > 1e-7 * size:
        raise MeshError("mesh.mirror_index: a panel's partner is not its image in y → −y")


# --------------------------------------------------------------------------------------------
# assembly helpers


class _Builder:
    """Collects vertices and quads (as vertex index loops) with their component, then welds."""

    def __init__(self) -> None:
        self._points: list[FloatArray] = []
        self._count = 0
        self._quads: list[IntArray] = []
        self._components: list[IntArray] = []
        self._collocations: list[FloatArray] = []
        self._panel_count = 0
        self.wakes: list[tuple[int, int, int, int]] = []  # (a, b, upper, lower), raw ids

    def add_points(self, points: FloatArray) -> IntArray:
        """Add points (..., 3); returns their vertex ids with the same leading shape."""
        points = np.asarray(points, dtype=float)
        ids = self._count + np.arange(points.size // 3).reshape(points.shape[:-1])
        self._points.append(points.reshape(-1, 3))
        self._count += points.size // 3
        return ids

    def add_quads(self, loops: IntArray, component: int,
                  collocation: FloatArray | None = None) -> IntArray:
        """Add panels (..., 4) of vertex ids; returns their raw panel ids (leading shape).
        ``collocation`` (..., 3), m: where each panel's boundary condition goes (projected on
        the panel's plane at build); None: its centroid."""
        loops = np.asarray(loops, dtype=np.int64)
        count = loops.size // 4
        ids = self._panel_count + np.arange(count).reshape(loops.shape[:-1])
        self._quads.append(loops.reshape(-1, 4))
        self._components.append(np.full(count, component, dtype=np.int64))
        self._collocations.append(np.full((count, 3), np.nan) if collocation is None
                                  else np.asarray(collocation, dtype=float).reshape(-1, 3))
        self._panel_count += count
        return ids

    def build(self, nominal_volume: float | None) -> PanelMesh:
        points = np.concatenate(self._points)
        quads = np.concatenate(self._quads)
        component = np.concatenate(self._components)
        collocation = np.concatenate(self._collocations)

        # Weld coincident vertices: the collapsed rings at the tip, the fin roots on the body,
        # the closed leading and trailing edges.
        size = float(np.ptp(points, axis=0).max())
        pairs = cKDTree(points).query_pairs(_WELD_FRACTION * size, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1]) if len(pairs) else
                            ([], [])), shape=(len(points), len(points)))
        _, label = connected_components(graph, directed=False)
        _, first, label = np.unique(label, return_index=True, return_inverse=True)
        order = np.argsort(first)
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        vertex_of = rank[label]  # keep the vertices in the order they were added
        vertices = points[first[order]]
        loops = vertex_of[quads]

        # A loop that lost vertices to welding becomes a triangle (3 left) or vanishes.
        keep = loops != np.roll(loops, 1, axis=1)
        left = keep.sum(axis=1)
        panels = loops.copy()
        for i in np.flatnonzero(left == 3):
            tri = loops[i][keep[i]]
            panels[i] = (tri[0], tri[1], tri[2], tri[2])
        alive = left >= 3
        new_id = np.full(len(loops), -1, dtype=np.int64)
        new_id[alive] = np.arange(int(np.count_nonzero(alive)))
        panels, component, collocation = panels[alive], component[alive], collocation[alive]

        wake = np.array(self.wakes, dtype=np.int64).reshape(-1, 4)
        wake_edges = vertex_of[wake[:, :2]]
        upper, lower = new_id[wake[:, 2]], new_id[wake[:, 3]]
        if np.any(upper < 0) or np.any(lower < 0):
            raise MeshError("mesh: a wake edge lost its panel (degenerate trailing edge)")

        raw = PanelMesh(vertices, panels, component, np.zeros(len(panels)), wake_edges,
                        upper, lower)
        centroids = raw.centroids
        mirror = _mirror_index(centroids, size)
        unset = np.isnan(collocation[:, 0])
        if np.all(unset):
            points = None
        else:
            points = np.where(unset[:, None], centroids, collocation)
            lift = np.einsum("ij,ij->i", points - centroids, raw.normals)
            points = points - lift[:, None] * raw.normals
        mesh = PanelMesh(vertices, panels, component, mirror, wake_edges, upper, lower,
                         nominal_volume, points)
        check_mesh(mesh)
        return mesh


def _mirror_index(centroids: FloatArray, size: float) -> IntArray:
    image = centroids * np.array([1.0, -1.0, 1.0])
    distance, index = cKDTree(centroids).query(image)
    if np.any(distance > 1e-7 * size):
        raise MeshError("mesh: not symmetric about the pitch plane y = 0 (a panel has no mirror "
                        "image)")
    return index.astype(np.int64)


def tip_collocation(grid: FloatArray, i: IntArray, j: IntArray, angle: FloatArray
                    ) -> FloatArray:
    """Collocation points (…, 3), m, of the quads (i, j)–(i+1, j+1) of a node ``grid``
    (nξ, nη, 3) whose spanwise nodes lie at the angles ``angle`` (the parameter θ of cosine
    nodes, the span position an affine function of cos θ): at mid-chord, and across the span
    at the midpoint in θ, not at the midpoint between the nodes.

    Why: the loading of a free tip goes as sin θ, and a strip's condition at its midpoint in
    span misplaces each control point against the trailing vortices at the strip's edges by an
    amount that falls only slowly toward the tip, so the lift converges at first order in the
    strip count. At the midpoint in θ it converges as fast as the chordwise solution does (the
    semicircle rule of lifting-line and lifting-surface theory).
    """
    angle = np.asarray(angle, dtype=float)
    mid = 0.5 * (angle[j] + angle[j + 1])
    t = (np.cos(angle[j]) - np.cos(mid)) / (np.cos(angle[j]) - np.cos(angle[j + 1]))
    near = 0.5 * (grid[i, j] + grid[i + 1, j])
    far = 0.5 * (grid[i, j + 1] + grid[i + 1, j + 1])
    return near + t[..., None] * (far - near)


def cosine_nodes(count: int) -> FloatArray:
    """``count`` + 1 nodes on [0, 1] clustered at both ends: (1 − cos(πi/count))/2."""
    nodes = 0.5 * (1.0 - np.cos(np.pi * np.arange(count + 1) / count))
    nodes[0], nodes[-1] = 0.0, 1.0
    return nodes


#: A cut this close to an existing free node (as a fraction of the shorter spacing beside the
#: node) moves that node onto it; farther, a node is inserted. Moving by at most a quarter of a
#: spacing keeps neighbouring spacings within 3:5 of each other.
_SNAP_FRACTION = 0.25


def aligned_nodes(nodes: FloatArray, cuts: ArrayLike, fixed: NDArray[np.bool_] | None = None
                  ) -> FloatArray:
    """``nodes`` (increasing) with a node on every cut strictly inside (nodes[0], nodes[-1]).

    The nearest node moves onto a cut when it is free (not in ``fixed``: the ends, the
    shoulders and the fin edges stay where they are) and within _SNAP_FRACTION of the shorter
    spacing beside it; otherwise the cut is inserted. A node on a cut is fixed from then on.
    The structural segment edges are cut this way, so no body panel straddles one.
    """
    out = np.array(nodes, dtype=float)
    pinned = np.zeros(out.size, dtype=bool) if fixed is None else np.array(fixed, dtype=bool)
    pinned[0] = pinned[-1] = True
    scale = max(abs(float(out[-1] - out[0])), 1e-300)
    for cut in np.sort(np.asarray(cuts, dtype=float).ravel()):
        if not out[0] + 1e-12 * scale < cut < out[-1] - 1e-12 * scale:
            continue
        i = int(np.argmin(np.abs(out - cut)))
        distance = abs(out[i] - cut)
        if distance <= 1e-12 * scale:
            out[i], pinned[i] = cut, True
            continue
        # the ends are pinned, so a cut nearest to one is inserted beside it
        if not pinned[i] and distance <= _SNAP_FRACTION * min(out[i] - out[i - 1],
                                                             out[i + 1] - out[i]):
            out[i], pinned[i] = cut, True
            continue
        at = int(np.searchsorted(out, cut))
        out = np.insert(out, at, cut)
        pinned = np.insert(pinned, at, True)
    return out


#: How far the ring nodes beside a fin root lean toward it: the node fractions of a gap are this
#: blend of cosine and even spacing. Full cosine spacing would put the first node inside the fin's
#: thickness on fine rings; half of it halves the first spacing.
_ROOT_CLUSTERING = 0.5


def _gap_fractions(intervals: int, cluster_start: bool, cluster_end: bool) -> FloatArray:
    """Node fractions 0 … 1 across one gap of a ring: even, or clustered toward the ends that
    are fin roots (both: cosine; one: a half-cosine), blended with even by _ROOT_CLUSTERING."""
    j = np.arange(intervals + 1) / intervals
    if cluster_start and cluster_end:
        leaning = 0.5 * (1.0 - np.cos(np.pi * j))
    elif cluster_start:
        leaning = 1.0 - np.cos(0.5 * np.pi * j)
    elif cluster_end:
        leaning = np.sin(0.5 * np.pi * j)
    else:
        return j
    return _ROOT_CLUSTERING * leaning + (1.0 - _ROOT_CLUSTERING) * j


def _ring_angles(circumferential: int, anchors: FloatArray,
                 clustered: NDArray[np.bool_] | None = None) -> tuple[list[float], list[int]]:
    """Node angles around a ring (rad, [0, 2π)) and, per node, the anchor it sits on (−1 for a
    node between anchors). Each gap between consecutive anchors is split into about
    circumferential·gap/2π intervals, evenly, or clustered toward the anchors marked in
    ``clustered`` (the fin roots: the flow turns the corner between fin and body there); the
    anchor set and its marks are symmetric, so the nodes are."""
    angles: list[float] = []
    anchor_of: list[int] = []
    count = anchors.size
    marks = np.zeros(count, dtype=bool) if clustered is None else np.asarray(clustered, bool)
    for i in range(count):
        start = anchors[i]
        end = anchors[i + 1] if i + 1 < count else anchors[0] + 2.0 * math.pi
        gap = end - start
        # Round before flooring so that mirror-image gaps (equal up to round-off) get the
        # same count.
        intervals = max(1, math.floor(round(circumferential * gap / (2 * math.pi), 6) + 0.5))
        fractions = _gap_fractions(intervals, bool(marks[i]), bool(marks[(i + 1) % count]))
        angles.append(float(start))
        anchor_of.append(i)
        for j in range(1, intervals):
            angles.append(float(start + gap * fractions[j]))
            anchor_of.append(-1)
    return angles, anchor_of


def _frustum_volume(x: FloatArray, r: FloatArray) -> float:
    """Volume (m³) of the body of revolution with r linear between the stations."""
    dx = np.diff(x)
    return float(np.sum(np.pi * dx * (r[:-1] ** 2 + r[:-1] * r[1:] + r[1:] ** 2) / 3.0))


# --------------------------------------------------------------------------------------------
# fins


@dataclass(frozen=True)
class _FinLayout:
    """The fin planform and section in the fin's own frame (see :func:`_fin_points`)."""

    fins: Fins
    xi: FloatArray          # chordwise node fractions, 0 … 1
    eta: FloatArray         # spanwise node fractions, 0 (root) … 1 (tip)
    root_radius: FloatArray  # body radius at the root stations, m
    tip_radius: float       # radial position of the tip chord, m
    angles: FloatArray      # fin roll angles φ_f, rad
    section: str = "naca00xx"  # one of FIN_SECTIONS

    def thickness_shape(self) -> FloatArray:
        """Normalised half-thickness f(ξ) (max 1, 0 at both edges): NACA 00xx with a closed TE
        (round leading edge), or a biconvex parabolic arc 4ξ(1 − ξ) (sharp leading edge)."""
        xi = self.xi
        if self.section == "biconvex":
            return 4.0 * xi * (1.0 - xi)
        poly = (0.2969 * np.sqrt(xi) - 0.1260 * xi - 0.3516 * xi**2 + 0.2843 * xi**3
                - 0.1036 * xi**4)
        fine = np.linspace(0.0, 1.0, 20001)
        peak = np.max(0.2969 * np.sqrt(fine) - 0.1260 * fine - 0.3516 * fine**2
                      + 0.2843 * fine**3 - 0.1036 * fine**4)
        shape = poly / peak
        shape[0] = shape[-1] = 0.0
        return shape

    def half_thickness(self) -> FloatArray:
        """h(ξ, η), m: half of the local thickness t_loc(η) times f(ξ), shape (nξ, nη)."""
        f = self.fins
        chord = f.root_chord + self.eta * (f.tip_chord - f.root_chord)
        ratio = max(f.thickness / f.root_chord, _MAX_TIP_THICKNESS_RATIO)
        t_local = np.minimum(f.thickness, chord * ratio)
        return 0.5 * np.outer(self.thickness_shape(), t_local)


def _fin_points(layout: _FinLayout, angle: float, side: float, eta_index: slice | int
                ) -> FloatArray:
    """Surface points (nξ, nη', 3), m, of one side (+1: toward increasing φ, −1) of the fin at
    roll angle ``angle``. The fin plane holds e_x and e_s = (0, sin φ, cos φ); the thickness is
    along e_t = (0, cos φ, −sin φ). The root row lies on the body: ρ = √(r² − h²)."""
    f = layout.fins
    eta = layout.eta[eta_index]
    eta = np.atleast_1d(eta)
    h_all = layout.half_thickness()
    h = h_all[:, eta_index].reshape(len(layout.xi), -1) * side
    x_root = f.root_leading_edge_x + layout.xi * f.root_chord
    x_tip = f.root_leading_edge_x + f.sweep_length + layout.xi * f.tip_chord
    rho_root = np.sqrt(layout.root_radius**2 - h_all[:, 0] ** 2)
    x = np.outer(x_root, 1.0 - eta) + np.outer(x_tip, eta)
    rho = np.outer(rho_root, 1.0 - eta) + layout.tip_radius * eta[None, :]
    e_s = np.array([0.0, math.sin(angle), math.cos(angle)])
    e_t = np.array([0.0, math.cos(angle), -math.sin(angle)])
    points = rho[..., None] * e_s + h[..., None] * e_t
    points[..., 0] = x
    return points


#: Fin sections the mesh can build. ``naca00xx`` (the default) has a round leading edge, right
#: for subsonic flow; ``biconvex`` has sharp edges, the section supersonic fins have: a round
#: leading edge is a blunt body to a supersonic stream (its first panels face the flow more
#: steeply than the Mach angle, outside linear theory). Both have the same maximum thickness,
#: and to first order the lift does not depend on the section.
FIN_SECTIONS = ("naca00xx", "biconvex")


def _fin_layout(geometry: Geometry, fins: Fins, resolution: Resolution,
                shoulders: FloatArray, section: str = "naca00xx",
                cuts: ArrayLike = ()) -> _FinLayout:
    xi = cosine_nodes(resolution.chordwise)
    inside = (shoulders > fins.root_leading_edge_x) & (shoulders < fins.trailing_edge_x)
    extra = (shoulders[inside] - fins.root_leading_edge_x) / fins.root_chord
    xi = np.unique(np.concatenate([xi, extra]))
    # The body rings under the root are the fin's chordwise nodes: a cut there is one of them.
    fixed = np.isin(xi, extra)
    xi = aligned_nodes(xi, (np.asarray(cuts, dtype=float) - fins.root_leading_edge_x)
                       / fins.root_chord, fixed)
    eta = cosine_nodes(resolution.spanwise)
    root_radius = geometry.radius(fins.root_leading_edge_x + xi * fins.root_chord)
    mid_radius = float(geometry.radius(fins.root_leading_edge_x + 0.5 * fins.root_chord))
    angles = np.mod(np.radians(fins.roll_deg + 360.0 * np.arange(fins.count) / fins.count),
                    2 * math.pi)
    image = np.mod(-angles, 2 * math.pi)
    gap = np.abs(((image[:, None] - angles[None, :]) + math.pi) % (2 * math.pi) - math.pi)
    if np.any(gap.min(axis=1) > 1e-9):
        raise UnsupportedError(
            f"geometry.fins.roll_deg = {fins.roll_deg:g}: the {fins.count} fins must be "
            "symmetric about the pitch plane (x–z) for the half-model solver")
    if fins.thickness / 2.0 >= float(np.min(root_radius)):
        raise MeshError(f"geometry.fins.thickness = {fins.thickness:g}: thicker than the body "
                        "diameter at the fin root")
    if section not in FIN_SECTIONS:
        raise InputError(f"fin_section = {section!r}: must be one of {', '.join(FIN_SECTIONS)}")
    return _FinLayout(fins, xi, eta, root_radius, mid_radius + fins.span, angles, section)


# --------------------------------------------------------------------------------------------
# public builders


def _mesh_revolution(x: FloatArray, r: FloatArray, base: str, circumferential: int,
                     base_rings: int, layout: _FinLayout | None, fin_station: int,
                     nominal_volume: float, cluster_roots: bool = False) -> PanelMesh:
    """Body rings at stations x (radius r), the flat base disc, and the fins of ``layout`` whose
    root nodes are stations fin_station … fin_station + len(layout.xi) − 1."""
    builder = _Builder()
    fin_angles = np.array([]) if layout is None else layout.angles
    anchors = np.unique(np.round(np.concatenate([[0.0, math.pi], fin_angles]), 12))
    anchors = anchors[anchors < 2 * math.pi - 1e-12]
    fin_of_anchor = {}
    for k, a in enumerate(anchors):
        hit = np.flatnonzero(np.abs(fin_angles - a) < 1e-9)
        if hit.size:
            fin_of_anchor[k] = int(hit[0])
    roots = np.array([cluster_roots and k in fin_of_anchor for k in range(anchors.size)])
    angles, anchor_of = _ring_angles(circumferential, anchors, roots)

    # Slots around the ring: a fin anchor becomes two slots, its − side (end of the gap before
    # it) and its + side (start of the gap after it); the interval between them is never
    # panelled (zero width ahead of and behind the fin, covered by the fin root under it).
    ordered: list[tuple[float, int, float]] = []  # (angle, fin or −1, side)
    for angle, k in zip(angles, anchor_of, strict=True):
        fin = fin_of_anchor.get(k, -1) if k >= 0 else -1
        if fin < 0:
            ordered.append((angle, -1, 0.0))
            continue
        if angle > 0.0:
            ordered.append((angle, fin, -1.0))
        ordered.append((angle, fin, +1.0))
    if ordered[0][1] >= 0:  # a fin on top: its − side closes the ring
        ordered.append((2 * math.pi, ordered[0][1], -1.0))
    slot_angle = np.array([s[0] for s in ordered])
    slot_fin = np.array([s[1] for s in ordered])
    slot_side = np.array([s[2] for s in ordered])
    n_slots = len(ordered)
    nxt = (np.arange(n_slots) + 1) % n_slots
    skip = (slot_fin >= 0) & (slot_side < 0) & (slot_fin[nxt] == slot_fin) & (slot_side[nxt] > 0)

    ring = np.empty((x.size, n_slots, 3))
    ring[:, :, 0] = x[:, None]
    ring[:, :, 1] = r[:, None] * np.sin(slot_angle)[None, :]
    ring[:, :, 2] = r[:, None] * np.cos(slot_angle)[None, :]
    if layout is not None:
        rows = slice(fin_station, fin_station + layout.xi.size)
        for fin in range(layout.fins.count):
            for side in (-1.0, 1.0):
                root = _fin_points(layout, float(layout.angles[fin]), side, 0)[:, 0, :]
                columns = np.flatnonzero((slot_fin == fin) & (slot_side == side))
                ring[rows, columns[0], :] = root
        # The root nodes must stay between their neighbours around the ring.
        phi = np.unwrap(np.arctan2(ring[rows, :, 1], ring[rows, :, 2]), axis=1)
        if np.any(np.diff(phi, axis=1) < -1e-12):
            raise MeshError(f"resolution.circumferential = {circumferential}: too coarse for "
                            f"fins {layout.fins.thickness:g} m thick (root nodes overlap)")

    ring_ids = builder.add_points(ring)
    i, k = np.meshgrid(np.arange(x.size - 1), np.flatnonzero(~skip), indexing="ij")
    body_loops = np.stack([ring_ids[i, k], ring_ids[i + 1, k], ring_ids[i + 1, nxt[k]],
                           ring_ids[i, nxt[k]]], axis=-1)
    body_panels = builder.add_quads(body_loops, BODY)

    if base == "flat":
        radii = np.sin(0.5 * math.pi * np.arange(base_rings + 1) / base_rings)
        disc = ring[-1][None, :, :] * np.array([0.0, 1.0, 1.0]) * radii[:-1, None, None]
        disc[..., 0] = x[-1]
        disc_ids = np.concatenate([builder.add_points(disc), ring_ids[-1][None, :]], axis=0)
        m, k = np.meshgrid(np.arange(base_rings), np.flatnonzero(~skip), indexing="ij")
        base_loops = np.stack([disc_ids[m, k], disc_ids[m, nxt[k]], disc_ids[m + 1, nxt[k]],
                               disc_ids[m + 1, k]], axis=-1)
        base_panels = builder.add_quads(base_loops, BASE)
        for col, k in enumerate(np.flatnonzero(~skip)):
            builder.wakes.append((int(ring_ids[-1, k]), int(ring_ids[-1, nxt[k]]),
                                  int(body_panels[-1, col]), int(base_panels[-1, col])))

    if layout is not None:
        _add_fins(builder, layout)
    return builder.build(nominal_volume)


def _add_fins(builder: _Builder, layout: _FinLayout) -> None:
    n_xi, n_eta = layout.xi.size, layout.eta.size
    i, j = np.meshgrid(np.arange(n_xi - 1), np.arange(n_eta - 1), indexing="ij")
    # The span nodes' angle θ, η = (1 − cos θ)/2, root and tip alike. Treating the root as a
    # reflection plane instead (θ-midpoints crowding the tip strips only) converges more slowly
    # on the sample: its default mesh's fin circulation lies 3 % below the limit against 1.9 %.
    span_angle = np.arccos(np.clip(1.0 - 2.0 * layout.eta, -1.0, 1.0))
    for fin in range(layout.fins.count):
        angle = float(layout.angles[fin])
        upper_points = _fin_points(layout, angle, +1.0, slice(None))
        lower_points = _fin_points(layout, angle, -1.0, slice(None))
        upper = builder.add_points(upper_points)
        lower = builder.add_points(lower_points)
        middle = builder.add_points(_fin_points(layout, angle, 0.0, slice(n_eta - 1, n_eta))
                                    )[:, 0]
        # + side: loop η then ξ (normal e_s × e_x = +e_t); − side: ξ then η (normal −e_t).
        up = builder.add_quads(np.stack([upper[i, j], upper[i, j + 1], upper[i + 1, j + 1],
                                         upper[i + 1, j]], axis=-1), FIN + fin,
                               tip_collocation(upper_points, i, j, span_angle))
        low = builder.add_quads(np.stack([lower[i, j], lower[i + 1, j], lower[i + 1, j + 1],
                                          lower[i, j + 1]], axis=-1), FIN + fin,
                                tip_collocation(lower_points, i, j, span_angle))
        # Tip cap, split on the mid-plane; normal e_s (outward along the span).
        c = np.arange(n_xi - 1)
        tip = n_eta - 1
        builder.add_quads(np.stack([upper[c, tip], middle[c], middle[c + 1], upper[c + 1, tip]],
                                   axis=-1), FIN + fin)
        builder.add_quads(np.stack([lower[c, tip], lower[c + 1, tip], middle[c + 1], middle[c]],
                                   axis=-1), FIN + fin)
        # Trailing edge: the upper panel of the last chordwise row traverses (η_{j+1}, η_j).
        te = n_xi - 1
        for jj in range(n_eta - 1):
            builder.wakes.append((int(upper[te, jj + 1]), int(upper[te, jj]),
                                  int(up[te - 1, jj]), int(low[te - 1, jj])))


def mesh_body_of_revolution(x: ArrayLike, radius: ArrayLike, base: str, circumferential: int,
                            *, base_rings: int | None = None, cuts: ArrayLike = ()
                            ) -> PanelMesh:
    """Panel an explicit outline: rings of ``circumferential`` nodes at every station.

    ``x`` (m, from the nose tip, strictly increasing) and ``radius`` (m) are the mesh stations
    themselves (cluster them as needed): radius[0] = 0 (a pointed or round tip: triangles there);
    ``base`` = ``"closed"`` needs radius[-1] = 0 (triangles at the tail), ``"flat"`` needs
    radius[-1] > 0 and adds a base disc of ``base_rings`` rings (default circumferential // 8,
    at least 1) whose rim sheds a wake. ``nominal_volume`` is the volume of the outline with r
    linear between stations. ``cuts`` (m): axial positions that get a ring too, its radius
    interpolated linearly between the stations around it (the faceted surface is unchanged: a
    band of panels is split in two). Raises :class:`MeshError` for a degenerate request.
    """
    xs = np.asarray(x, dtype=float).ravel()
    rs = np.asarray(radius, dtype=float).ravel()
    if xs.size < 3 or rs.shape != xs.shape:
        raise MeshError(f"outline: {xs.size} x and {rs.size} radius values: need ≥ 3 of each, "
                        "as many radii as stations")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(rs))):
        raise MeshError("outline: x and radius must be finite")
    if np.any(np.diff(xs) <= 0.0):
        raise MeshError("outline.x: must be strictly increasing")
    wanted = np.asarray(cuts, dtype=float).ravel()
    wanted = wanted[(wanted > xs[0]) & (wanted < xs[-1]) & ~np.isin(wanted, xs)]
    if wanted.size:
        rs = np.interp(np.r_[xs, wanted], xs, rs)
        xs = np.r_[xs, wanted]
        order = np.argsort(xs)
        xs, rs = xs[order], rs[order]
    # A tip or tail computed as R·sin(π) is on the axis: snap round-off to exactly 0.
    rs = np.where(np.abs(rs) <= 1e-12 * np.max(np.abs(rs)), 0.0, rs)
    if rs[0] != 0.0 or np.any(rs[1:-1] <= 0.0):
        raise MeshError("outline.radius: must start at 0 (the tip) and be > 0 inside the body")
    if base not in ("flat", "closed"):
        raise MeshError(f"base = {base!r}: must be flat or closed")
    if (base == "closed") != (rs[-1] == 0.0) or rs[-1] < 0.0:
        raise MeshError(f"outline.radius[-1] = {rs[-1]:g}: must be 0 for a closed base, > 0 for "
                        "a flat one")
    if isinstance(circumferential, bool) or not isinstance(circumferential, int | np.integer):
        raise MeshError(f"circumferential = {circumferential!r}: must be an integer")
    if circumferential < 4 or circumferential % 2:
        raise MeshError(f"circumferential = {circumferential}: must be even and ≥ 4")
    rings = max(1, circumferential // 8) if base_rings is None else base_rings
    if rings < 1:
        raise MeshError(f"base_rings = {rings}: must be ≥ 1")
    return _mesh_revolution(xs, rs, base, int(circumferential), int(rings), None, 0,
                            _frustum_volume(xs, rs))


def _axial_stations(geometry: Geometry, resolution: Resolution, layout: _FinLayout | None,
                    cuts: ArrayLike = ()) -> tuple[FloatArray, int]:
    """Body stations (m) and the index of the fin root leading edge among them (or −1); a
    ring on every cut (m), see :func:`aligned_nodes` (the fin root's are in ``layout``)."""
    length = geometry.length
    breaks = {0.0, length}
    breaks.update(float(s) for s in geometry.shoulders)
    fin_span = None
    if layout is not None:
        f = layout.fins
        fin_span = (f.root_leading_edge_x, f.trailing_edge_x)
        breaks = {b for b in breaks if not fin_span[0] < b < fin_span[1]}
        breaks.update(fin_span)
    points = np.array(sorted(breaks))
    points = points[np.concatenate([[True], np.diff(points) > 1e-9 * length])]
    points[-1] = length
    if fin_span is not None:  # a shoulder within round-off of a fin edge is that edge
        for edge in fin_span:
            points[np.argmin(np.abs(points - edge))] = edge
    segments = list(itertools.pairwise(points.tolist()))
    wanted = np.sort(np.asarray(cuts, dtype=float).ravel())
    free = [(a, b) for a, b in segments if fin_span is None or (a, b) != fin_span]
    weight = np.array([(b - a) * (3.0 if a == 0.0 else 1.0) for a, b in free])
    share = resolution.axial * weight / max(weight.sum(), 1e-300)
    stations = [np.array([0.0])]
    fin_station = -1
    for a, b in segments:
        if fin_span is not None and (a, b) == fin_span:
            assert layout is not None
            fin_station = sum(s.size for s in stations) - 1
            nodes = a + layout.xi * layout.fins.root_chord
        else:
            count = max(1, round(float(share[free.index((a, b))])))
            nodes = aligned_nodes(a + (b - a) * cosine_nodes(count), wanted)
        nodes[-1] = b
        stations.append(nodes[1:])
    x = np.concatenate(stations)
    for cut in wanted:  # the fin root's nodes were placed as chord fractions: exactly on it
        i = int(np.argmin(np.abs(x - cut)))
        if abs(x[i] - cut) <= 1e-9 * length:
            x[i] = cut
    return x, fin_station


def _vehicle_volume(geometry: Geometry, layout: _FinLayout | None) -> float:
    """Exact body volume (Simpson per outline segment) plus the exposed fin volume, m³."""
    from scipy.integrate import simpson

    px = geometry.outline[0]
    volume = 0.0
    for a, b in itertools.pairwise(px.tolist()):
        xs = np.linspace(a, b, 2001)
        volume += float(simpson(np.pi * geometry.radius(xs) ** 2, x=xs))
    if layout is not None:
        f = layout.fins
        fine = _FinLayout(f, np.linspace(0.0, 1.0, 4001), np.linspace(0.0, 1.0, 401),
                          layout.root_radius, layout.tip_radius, layout.angles, layout.section)
        chord = f.root_chord + fine.eta * (f.tip_chord - f.root_chord)
        section = 2.0 * np.array([simpson(h, x=fine.xi) for h in fine.half_thickness().T])
        volume += f.count * f.span * float(simpson(section * chord, x=fine.eta))
    return volume


def mesh_vehicle(geometry: Geometry, resolution: Resolution, *,
                 fin_section: str = "naca00xx", cuts: ArrayLike = ()) -> PanelMesh:
    """Panel mesh of the vehicle's body (and fins, if any) at the given resolution.

    Axial stations cluster (cosine) at the nose tip, every shoulder, the fin root leading and
    trailing edges and the base; the fin region of the body uses the fin's chordwise nodes so
    the fin roots are welded to the body. See :class:`Resolution` for the counts and the module
    docstring for the layout. Raises :class:`MeshError` (or UnsupportedError for a fin set not
    symmetric about the pitch plane). ``fin_section``: one of FIN_SECTIONS. ``cuts`` (m): axial
    positions that get a ring of panel edges (the structural segment edges, so that no body
    panel straddles one; :func:`aligned_nodes`).
    """
    layout = None
    if geometry.fins is not None:
        layout = _fin_layout(geometry, geometry.fins, resolution, np.asarray(geometry.shoulders),
                             fin_section, cuts)
    x, fin_station = _axial_stations(geometry, resolution, layout, cuts)
    r = geometry.radius(x)
    r[0] = 0.0
    r[-1] = geometry.base_radius
    if geometry.base == "closed":
        r[-1] = 0.0
    rings = max(1, resolution.circumferential // 8)
    return _mesh_revolution(x, r, geometry.base, resolution.circumferential, rings, layout,
                            fin_station, _vehicle_volume(geometry, layout),
                            resolution.cluster_roots)
