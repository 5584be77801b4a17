"""Low-order source + doublet panel solver (Morino / VSAERO type, Dirichlet internal condition).

Conventions: x aft from the nose tip, y starboard, z up (m). The free stream is
V∞ = U (cos α, 0, sin α): α > 0 is nose-up incidence, the air moves aft. Normal force is +z
(up), pitching moment nose-up positive. Velocities are in units of U, potentials in m (per unit
U), Cp is dimensionless, forces are reported on q (m²) and moments on q (m³).

Formulation (docs/conventions.md §6): constant source σ = −V∞·n and constant doublet μ on every
panel;
the perturbation potential inside the body is zero, so μ is the outer perturbation potential.
Doublet-only wakes leave every shedding edge (fin trailing edges, flat-base rim) along +x with
μ_wake = μ_upper − μ_lower (Kutta). The surface velocity is V∞ − (V∞·n)n + ∇_s μ.

Subsonic compressibility (Göthert): the incompressible problem is solved for the mesh stretched
by 1/β along x. The axial free stream keeps U; the cross-flow drives the stretched body at
β U_z, which is the body-axis form of "stretch along the free stream" for small α (the stretched
body's incidence is tan α′ = β tan α). The perturbation velocities map back as
u = u′/β², v = v′/β, w = w′/β, then the pressure rule is applied on the physical panels.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import NDArray

from launchdiv_ros.core.aero.influence import (
    FAR_FIELD_FACTOR,
    doublet_exact,
    influence_block,
    source_exact,
)
from launchdiv_ros.core.aero.iterative import BlockJacobi, gmres
from launchdiv_ros.core.aero.mesh import FIN
from launchdiv_ros.core.errors import InputError, MeshError, UnsupportedError

if TYPE_CHECKING:
    from launchdiv_ros.core.aero.mesh import PanelMesh

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

GAMMA = 1.4
#: Wake length in body lengths: far enough that its far end has no influence (≈ 1e-7).
WAKE_LENGTH_FACTOR = 1000.0
#: Rows of the influence matrix assembled at once (bounds the memory of one block).
_BLOCK_ENTRIES = 1_500_000
_CACHE_SIZE = 32
#: Panel pairs (rows × panels) from which the influence matrices are assembled by the compiled
#: kernel (:mod:`.influence_kernels`), about ten times faster than numpy per pair. Below it the
#: numpy blocks stay: the first compiled call in a process pays the numba import and the load of
#: the cached machine code, about 0.5 s, which numpy's ~0.12 µs per pair only exceeds from a
#: few million pairs. The sample's coarse mesh (1.2e5 pairs) stays in numpy; its default mesh
#: (2.9e6) and anything finer are compiled (every later solve in the process gains ~0.3 s).
COMPILED_PAIRS = 1_000_000
_COMPILED_BLOCK_ROWS = 512  # the compiled assembly's smallest block of rows (progress only)
#: ``PanelMesh.component`` code of the flat base face.
BASE_COMPONENT = 1
#: Base models: the rim wake as a stream tube (Kutta doublet + the sources that make it the
#: body's cylindrical dead-air continuation; the default) or a doublet-only sheet.
BASE_STREAM_TUBE = "stream_tube"
BASE_DOUBLET_ONLY = "doublet_only"
BASE_MODELS = (BASE_STREAM_TUBE, BASE_DOUBLET_ONLY)
LINEAR_SOLVERS = ("auto", "lu", "gmres")
#: Unknowns (of the half system) from which ``auto`` solves by GMRES: measured on the sample,
#: LU and GMRES cost about the same near 6,000 unknowns, and from there LU grows as N³ while
#: GMRES grows as N² (the iterations stay at 26–28).
ITERATIVE_UNKNOWNS = 8000


def pressure_coefficient_isentropic(speed_squared: FloatArray, mach: float) -> FloatArray:
    """Cp by the paper's Eq. 2 (isentropic), from |V|²/U²; at M = 0 it is 1 − |V|²/U²."""
    q2 = np.asarray(speed_squared, dtype=float)
    if mach == 0.0:
        return 1.0 - q2
    m2 = mach * mach
    # base^k − 1 via expm1/log1p: exact to round-off even as M → 0 (no cancellation).
    # Beyond the vacuum speed (base ≤ 0) Cp is the vacuum value −2/(γM²).
    delta = np.maximum(0.5 * (GAMMA - 1.0) * m2 * (1.0 - q2), -1.0)
    with np.errstate(divide="ignore"):
        return 2.0 / (GAMMA * m2) * np.expm1(GAMMA / (GAMMA - 1.0) * np.log1p(delta))


def isentropic_slope(speed_squared: FloatArray, mach: float) -> FloatArray:
    """dCp/d(|V|²/U²) of Eq. 2 (−1 at M = 0)."""
    q2 = np.asarray(speed_squared, dtype=float)
    if mach == 0.0:
        return -np.ones_like(q2)
    base = 1.0 + 0.5 * (GAMMA - 1.0) * mach * mach * (1.0 - q2)
    return -(np.maximum(base, 0.0) ** (1.0 / (GAMMA - 1.0)))


def _mesh_key(mesh: PanelMesh) -> str:
    digest = hashlib.sha1()
    for name in ("vertices", "panels", "mirror_index", "wake_edges", "wake_upper", "wake_lower",
                 "collocation"):
        if getattr(mesh, name, None) is None:
            continue
        array = np.ascontiguousarray(getattr(mesh, name))
        digest.update(name.encode())
        digest.update(str(array.dtype).encode() + str(array.shape).encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


@dataclass(frozen=True, eq=False)
class UnitSolution:
    """The two unit solutions of one mesh at one Mach number (the flow is linear in them).

    ``*_axial`` answer a unit free stream along +x, ``*_normal`` one along +z, both on the
    physical mesh: perturbation potential μ (m per unit U) and perturbation velocity (P, 3) in
    units of U, Göthert-mapped. ``sigma_*`` are the physical source strengths −V∞·n.
    """

    mach: float
    mu_axial: FloatArray
    mu_normal: FloatArray
    perturbation_axial: FloatArray
    perturbation_normal: FloatArray
    sigma_axial: FloatArray
    sigma_normal: FloatArray
    unknowns: int
    symmetric: bool
    assembly_seconds: float
    solve_seconds: float

    def total_velocity(self, alpha_rad: float) -> FloatArray:
        """Surface velocity (P, 3) in units of U at incidence α (rad)."""
        ca, sa = np.cos(alpha_rad), np.sin(alpha_rad)
        free = np.array([ca, 0.0, sa])
        return free + ca * self.perturbation_axial + sa * self.perturbation_normal


@dataclass(frozen=True, eq=False)
class FlowSolution:
    """The panel solution at one Mach number and incidence.

    Per panel (physical mesh order): ``mu`` perturbation potential (m per unit U), ``sigma``
    source strength (per unit U), ``velocity`` surface velocity (units of U), ``cp`` by Eq. 2
    (isentropic), ``cp_linear`` = −2u/U. ``force_on_q`` = F/q∞ (m², x aft, z up) by pressure
    integration −Σ Cp n A on the physical panels; ``pitching_moment_on_q`` = M/q∞ (m³) about
    ``moment_reference`` (m), nose-up +. ``dcp_dalpha`` / ``dcp_dalpha_linear`` are the exact
    slopes ∂Cp/∂α at α = 0 (per rad) of the two pressure rules; ``normal_force_slope_on_q``
    (m²/rad) and ``pitching_moment_slope_on_q`` (m³/rad) are their integrals.
    """

    mesh: PanelMesh
    mach: float
    alpha_rad: float
    mu: FloatArray
    sigma: FloatArray
    velocity: FloatArray
    cp: FloatArray
    cp_linear: FloatArray
    dcp_dalpha: FloatArray
    dcp_dalpha_linear: FloatArray
    force_on_q: FloatArray
    pitching_moment_on_q: float
    normal_force_slope_on_q: float
    pitching_moment_slope_on_q: float
    moment_reference: FloatArray
    unit: UnitSolution = field(repr=False)

    @property
    def panel_count(self) -> int:
        return int(self.mu.size)


def _validate_mach(mach: float) -> float:
    if not np.isfinite(mach) or mach < 0.0:
        raise InputError(f"mach = {mach!r}: must be a finite number ≥ 0")
    if mach >= 1.0:
        raise UnsupportedError(f"mach = {mach:g}: not supported, the panel solver is subsonic "
                               "(M < 1)")
    return float(mach)


def _panel_diameters(corners: FloatArray) -> FloatArray:
    diffs = corners[:, :, None, :] - corners[:, None, :, :]
    return np.sqrt(np.max(np.einsum("pabk,pabk->pab", diffs, diffs), axis=(1, 2)))


def _control_points(mesh: PanelMesh) -> FloatArray:
    """Where the Dirichlet condition is imposed: the mesh's collocation points if it sets any
    (:class:`PanelMesh`), else the centroids (any mesh-like object with the PanelMesh arrays)."""
    points = getattr(mesh, "collocation", None)
    return np.asarray(mesh.centroids if points is None else points)


def _symmetry_representatives(mesh: PanelMesh) -> IntArray | None:
    """Panels kept by the y → −y symmetry (one of each mirror pair), or None if unusable."""
    mirror = np.asarray(getattr(mesh, "mirror_index", np.empty(0)), dtype=np.int64)
    n = mesh.centroids.shape[0]
    if mirror.shape != (n,) or np.any(mirror < 0) or np.any(mirror >= n):
        return None
    if np.any(mirror[mirror] != np.arange(n)):
        return None
    flipped = mesh.centroids[mirror] * np.array([1.0, -1.0, 1.0])
    scale = np.max(np.abs(mesh.vertices)) + 1e-300
    if np.max(np.abs(flipped - mesh.centroids)) > 1e-6 * scale:
        return None
    points = _control_points(mesh)
    if np.max(np.abs(points[mirror] * np.array([1.0, -1.0, 1.0]) - points)) > 1e-6 * scale:
        return None
    return np.flatnonzero(np.arange(n) <= mirror)


def _wake_corners(mesh: PanelMesh) -> FloatArray:
    """Wake strips (W, 4, 3): each shedding edge swept along +x, normal on the upper side."""
    edges = np.asarray(mesh.wake_edges, dtype=np.int64).reshape(-1, 2)
    if edges.size == 0:
        return np.zeros((0, 4, 3))
    a = mesh.vertices[edges[:, 0]]
    b = mesh.vertices[edges[:, 1]]
    extent = np.ptp(mesh.vertices[:, 0]) + np.ptp(mesh.vertices[:, 2])
    sweep = np.array([WAKE_LENGTH_FACTOR * extent, 0.0, 0.0])
    normal = np.cross(b - a, np.broadcast_to(sweep, a.shape))
    upper_normal = mesh.normals[np.asarray(mesh.wake_upper, dtype=np.int64)]
    flip = np.einsum("wk,wk->w", normal, upper_normal) < 0.0
    a2 = np.where(flip[:, None], b, a)
    b2 = np.where(flip[:, None], a, b)
    return np.stack([a2, b2, b2 + sweep, a2 + sweep], axis=1)


@dataclass(frozen=True, eq=False)
class _Wake:
    """The wake strips, their Kutta map onto the panels and the base stream tube's sources."""

    corners: FloatArray  # (W, 4, 3)
    kutta: scipy.sparse.csr_matrix  # (W, P): μ_wake = kutta @ μ
    tube: IntArray  # strips shed from the flat-base rim
    tube_sigma: FloatArray  # (T, 2) their sources for unit free streams along x and z


def _wakes(mesh: PanelMesh, base_model: str) -> _Wake:
    n = mesh.centroids.shape[0]
    corners = _wake_corners(mesh)
    upper = np.asarray(mesh.wake_upper, dtype=np.int64)
    lower = np.asarray(mesh.wake_lower, dtype=np.int64)
    w = upper.size
    kutta = scipy.sparse.csr_matrix(
        (np.r_[np.ones(w), -np.ones(w)], (np.r_[np.arange(w), np.arange(w)], np.r_[upper, lower])),
        shape=(w, n))
    tube = np.zeros(0, dtype=np.int64)
    if base_model == BASE_STREAM_TUBE and w:
        tube = np.flatnonzero(np.asarray(mesh.component)[lower] == BASE_COMPONENT)
    c = corners[tube]
    area_vector = np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]) if tube.size else np.zeros((0, 3))
    unit_normal = area_vector / np.maximum(np.linalg.norm(area_vector, axis=1), 1e-300)[:, None]
    return _Wake(corners, kutta, tube, -unit_normal[:, [0, 2]])


def _panel_sigma(mesh: PanelMesh, base_model: str) -> FloatArray:
    """Source strengths (P, 2) for unit free streams along x and z: σ = −V∞·n.

    With the stream-tube base model the base face is transparent to the axial stream: the
    region aft of it is the body's dead-air continuation, whose perturbation potential is zero
    like the body's interior, so no flow is forced round the rim.
    """
    sigma = -np.asarray(mesh.normals)[:, [0, 2]].copy()
    if base_model == BASE_STREAM_TUBE:
        sigma[np.asarray(mesh.component) == BASE_COMPONENT, 0] = 0.0
    return sigma


@dataclass(frozen=True, eq=False)
class _Assembly:
    """The Dirichlet system of one (stretched) mesh: the doublet matrix with the wakes folded in
    by Kutta, the source influence of the panels and of the base stream tube's strips (rows ×
    columns; with symmetry both folded onto the kept half, so only symmetric source
    distributions can be solved, which every pitch-plane problem is)."""

    doublet: FloatArray  # (rows, columns)
    source: FloatArray  # (rows, columns)
    tube_source: FloatArray  # (rows, T)
    tube_normals: FloatArray  # (T, 3) the tube strips' unit normals


def _assemble(mesh: PanelMesh, rows: IntArray, base_model: str,
              images: IntArray | None = None,
              progress: Callable[[int, int], None] | None = None,
              *, compiled: bool | None = None) -> _Assembly:
    """The doublet and source influence matrices at the control points of ``rows``.

    With ``images`` (the mirror panel of every row panel, rows being the kept half) each block
    is folded as it is built: column j of the half system is A[:, j] + A[:, image(j)], so only
    the half matrices (rows × rows) are ever stored.

    ``compiled`` chooses the numba kernel (:mod:`.influence_kernels`) or the numpy blocks
    (:mod:`.influence`); they agree to round-off. None: the kernel from COMPILED_PAIRS panel
    pairs on (see there), numpy below.
    """
    if compiled is None:
        compiled = rows.size * mesh.panel_count >= COMPILED_PAIRS
    if compiled:
        return _assemble_compiled(mesh, rows, base_model, images, progress)
    centroids, normals, areas = mesh.centroids, mesh.normals, mesh.areas
    control = _control_points(mesh)
    corners = mesh.corners
    diameters = _panel_diameters(corners)
    n = centroids.shape[0]
    wake = _wakes(mesh, base_model)
    strips = wake.corners.shape[0]
    tube = wake.corners[wake.tube]
    tube_normals = np.cross(tube[:, 2] - tube[:, 0], tube[:, 3] - tube[:, 1])
    tube_normals /= np.maximum(np.linalg.norm(tube_normals, axis=1), 1e-300)[:, None]
    tube_centroids = tube.mean(axis=1)
    columns = n if images is None else rows.size
    matrix = np.empty((rows.size, columns))
    sources = np.empty((rows.size, columns))
    tube_sources = np.zeros((rows.size, wake.tube.size))
    block = max(1, _BLOCK_ENTRIES // max(n, 1))
    for start in range(0, rows.size, block):
        chunk = rows[start:start + block]
        m = chunk.size
        points = control[chunk]
        doublet, source = influence_block(points, corners, centroids, normals, areas, diameters)
        assert source is not None
        doublet[np.arange(m), chunk] = -0.5  # the control point is just inside its panel
        if strips:
            pts = np.repeat(points, strips, axis=0)
            wake_doublet = doublet_exact(pts, np.tile(wake.corners, (m, 1, 1))).reshape(m, strips)
            doublet += (wake.kutta.T @ wake_doublet.T).T
        if wake.tube.size:
            t = wake.tube.size
            tube_sources[start:start + m] = source_exact(
                np.repeat(points, t, axis=0), np.tile(tube, (m, 1, 1)),
                np.tile(tube_centroids, (m, 1)), np.tile(tube_normals, (m, 1))).reshape(m, t)
        for full, out in ((doublet, matrix), (source, sources)):
            if images is None:
                out[start:start + m] = full
            else:
                folded = out[start:start + m]
                np.take(full, rows, axis=1, out=folded)
                distinct = images != rows
                folded[:, distinct] += full[:, images[distinct]]
        if progress is not None:  # rows assembled so far: the slow part of a fine mesh
            progress(start + m, rows.size)
    return _Assembly(matrix, sources, tube_sources, tube_normals)


def _assemble_compiled(mesh: PanelMesh, rows: IntArray, base_model: str,
                       images: IntArray | None,
                       progress: Callable[[int, int], None] | None) -> _Assembly:
    """:func:`_assemble` by the compiled kernel, all rows in one parallel pass."""
    from launchdiv_ros.core.aero import influence_kernels

    centroids = np.asarray(mesh.centroids)
    corners = np.ascontiguousarray(mesh.corners)
    n = centroids.shape[0]
    panels = np.empty((8, n))
    panels[0:3] = centroids.T
    panels[3:6] = np.asarray(mesh.normals).T
    panels[6] = np.asarray(mesh.areas) / (4.0 * np.pi)
    panels[7] = (FAR_FIELD_FACTOR * _panel_diameters(corners)) ** 2
    wake = _wakes(mesh, base_model)
    tube = np.ascontiguousarray(wake.corners[wake.tube])
    tube_normals = np.cross(tube[:, 2] - tube[:, 0], tube[:, 3] - tube[:, 1])
    tube_normals /= np.maximum(np.linalg.norm(tube_normals, axis=1), 1e-300)[:, None]
    tube_centroids = tube.mean(axis=1)
    if images is None:
        columns = np.arange(n, dtype=np.int64)
        image_columns = np.full(n, -1, dtype=np.int64)
    else:
        columns = np.asarray(rows, dtype=np.int64)
        image_columns = np.where(images != rows, images, -1).astype(np.int64)
    matrix = np.empty((rows.size, columns.size))
    sources = np.empty((rows.size, columns.size))
    tube_sources = np.empty((rows.size, wake.tube.size))
    points = np.ascontiguousarray(_control_points(mesh)[rows])
    owners = np.asarray(rows, dtype=np.int64)
    wake_corners = np.ascontiguousarray(wake.corners)
    upper = np.asarray(mesh.wake_upper, dtype=np.int64)
    lower = np.asarray(mesh.wake_lower, dtype=np.int64)
    tube_centroids = np.ascontiguousarray(tube_centroids)
    tube_normals = np.ascontiguousarray(tube_normals)
    # Blocks of rows only so that ``progress`` moves on a large mesh; each is one parallel pass.
    block = max(_COMPILED_BLOCK_ROWS, -(-rows.size // 16))
    for start in range(0, rows.size, block):
        part = slice(start, start + block)
        influence_kernels.assemble(
            points[part], owners[part], columns, image_columns, panels, corners, wake_corners,
            upper, lower, tube, tube_centroids, tube_normals, matrix[part], sources[part],
            tube_sources[part])
        if progress is not None:
            progress(min(start + block, rows.size), rows.size)
    return _Assembly(matrix, sources, tube_sources, tube_normals)


@dataclass(frozen=True, eq=False)
class Neighbours:
    """Edge neighbours for the surface gradient: pairs (i, j) and the in-surface offset
    ``offset`` (K, 3) from centroid i to centroid j, unfolded across the shared edge into the
    tangent plane of panel i (so a fin's rounded leading edge gets a central difference)."""

    i: IntArray
    j: IntArray
    offset: FloatArray


def edge_neighbours(mesh: PanelMesh) -> Neighbours:
    """Panels sharing an edge, except across a shedding edge (fin trailing edge, base rim),
    across a change of component (fin–body junction, body–base) and across a fold sharper
    than 150° (a cusp; the unfolded distance means nothing there)."""
    v = np.asarray(mesh.vertices)
    scale = np.max(np.abs(v)) + 1e-300
    _, welded = np.unique(np.round(v / (1e-9 * scale)).astype(np.int64), axis=0,
                          return_inverse=True)
    welded = welded.ravel()
    panels = np.asarray(mesh.panels, dtype=np.int64)
    start = welded[panels]
    end = np.roll(start, -1, axis=1)
    raw_start, raw_end = panels, np.roll(panels, -1, axis=1)
    real = start != end
    owner = np.broadcast_to(np.arange(panels.shape[0])[:, None], panels.shape)[real]
    lo = np.minimum(start, end)[real]
    hi = np.maximum(start, end)[real]
    pa, pb = raw_start[real], raw_end[real]
    count = int(welded.max()) + 1
    key = lo * count + hi
    order = np.argsort(key, kind="stable")
    key, owner, pa, pb = key[order], owner[order], pa[order], pb[order]
    pair = np.flatnonzero(key[1:] == key[:-1])
    first, second = owner[pair], owner[pair + 1]
    va, vb = v[pa[pair]], v[pb[pair]]
    component = np.asarray(mesh.component)
    keep = component[first] == component[second]
    wake_edges = np.asarray(mesh.wake_edges, dtype=np.int64).reshape(-1, 2)
    if wake_edges.size:
        w = welded[wake_edges]
        wake_keys = np.minimum(w[:, 0], w[:, 1]) * count + np.maximum(w[:, 0], w[:, 1])
        keep &= ~np.isin(key[pair], wake_keys)
    normals = np.asarray(mesh.normals)
    keep &= np.einsum("pk,pk->p", normals[first], normals[second]) > -0.866
    first, second, va, vb = first[keep], second[keep], va[keep], vb[keep]
    i = np.r_[first, second]
    j = np.r_[second, first]
    va, vb = np.r_[va, va], np.r_[vb, vb]
    centroids = np.asarray(mesh.centroids)
    mid = 0.5 * (va + vb)
    edge = vb - va
    edge /= np.maximum(np.linalg.norm(edge, axis=1), 1e-300)[:, None]
    to_edge = mid - centroids[i]
    to_edge -= np.einsum("pk,pk->p", to_edge, normals[i])[:, None] * normals[i]
    beyond = centroids[j] - mid
    along = np.einsum("pk,pk->p", beyond, edge)
    across = np.linalg.norm(beyond - along[:, None] * edge, axis=1)
    outward = np.cross(normals[i], edge)
    outward *= np.sign(np.einsum("pk,pk->p", outward, to_edge) + 1e-300)[:, None]
    offset = to_edge + along[:, None] * edge + across[:, None] * outward
    return Neighbours(i.astype(np.int64), j.astype(np.int64), offset)


def surface_gradient(mesh: PanelMesh, values: FloatArray,
                     neighbours: Neighbours | None = None) -> FloatArray:
    """Tangential gradient (P, 3) of a panel-constant field by weighted least squares.

    Fits Δvalue ≈ g·offset over the edge neighbours (weights 1/|offset|²) in each panel's
    tangent plane: a central difference on a regular grid, one-sided at a trailing edge.
    """
    nb = edge_neighbours(mesh) if neighbours is None else neighbours
    i, j, d = nb.i, nb.j, nb.offset
    n = np.asarray(mesh.normals)
    w = 1.0 / np.maximum(np.einsum("pk,pk->p", d, d), 1e-300)
    count = values.shape[0]
    outer = (w[:, None, None] * d[:, :, None] * d[:, None, :]).reshape(-1, 9)
    normal_matrix = np.stack([np.bincount(i, weights=outer[:, k], minlength=count)
                              for k in range(9)], axis=1).reshape(count, 3, 3)
    weighted = (w * (values[j] - values[i]))[:, None] * d
    rhs = np.stack([np.bincount(i, weights=weighted[:, k], minlength=count) for k in range(3)],
                   axis=1)
    # The normal direction is pinned to zero slope so the 3×3 system is regular; a panel with
    # a single neighbour keeps the component along it only (the rest is 0).
    weight = np.trace(normal_matrix, axis1=1, axis2=2)[:, None, None] + 1e-300
    normal_matrix += weight * n[:, :, None] * n[:, None, :]
    normal_matrix += 1e-9 * weight * np.eye(3)
    gradient = np.linalg.solve(normal_matrix, rhs[:, :, None])[:, :, 0]
    # A shared edge of a non-planar panel is not quite in its tangent plane: project.
    return gradient - np.einsum("pk,pk->p", gradient, n)[:, None] * n


_CACHE: OrderedDict[tuple[str, float, bool, str], UnitSolution] = OrderedDict()
#: The factorised systems kept for further right-hand sides (the modal normal-wash problems of
#: core.aero.coupling): only the last few, each holds two dense matrices of the half model.
_SYSTEMS: OrderedDict[tuple[str, float, bool, str], FactoredSystem] = OrderedDict()
_SYSTEM_CACHE_SIZE = 1


def clear_cache() -> None:
    """Forget every cached solution and factorisation."""
    _CACHE.clear()
    _SYSTEMS.clear()


def cache_info() -> dict[str, int]:
    return {"size": len(_CACHE), "maxsize": _CACHE_SIZE}


def _check_mesh(mesh: PanelMesh) -> None:
    if mesh.panels.shape[0] < 4:
        raise MeshError(f"panel count = {mesh.panels.shape[0]}: a mesh needs ≥ 4 panels")
    if np.any(~np.isfinite(mesh.areas)) or np.any(mesh.areas <= 0.0):
        k = int(np.flatnonzero(~(mesh.areas > 0.0))[0])
        raise MeshError(f"panel[{k}] area = {mesh.areas[k]!r}: must be > 0 (degenerate panel)")


@dataclass(frozen=True, eq=False)
class FactoredSystem:
    """The LU-factorised Dirichlet system of one mesh at one Mach number, kept for more
    right-hand sides.

    ``solved_mesh`` is the mesh stretched by 1/β (Göthert); ``rows`` the panels solved for (one
    of each mirror pair with symmetry), ``images`` their mirror panels (None without symmetry).
    ``source`` and ``tube_source`` are the influence of the panels' and of the base stream
    tube's sources at the rows' control points (m per unit source), ``tube_normals`` (T, 3) the
    tube strips' normals in the stretched frame; ``pinned`` the rows held at μ = 0 (the base
    face, stream-tube model). Only sources symmetric about the pitch plane can be solved.
    """

    mesh: PanelMesh
    solved_mesh: PanelMesh
    mach: float
    beta: float
    base_model: str
    rows: IntArray
    images: IntArray | None
    factors: tuple[FloatArray, NDArray[np.int32]] | None
    source: FloatArray
    tube_source: FloatArray
    tube_normals: FloatArray
    pinned: IntArray
    neighbours: Neighbours
    assembly_seconds: float
    factor_seconds: float
    #: The iterative path (:mod:`.iterative`): the system matrix and its preconditioner, with
    #: ``factors`` None; None on the LU path.
    iterative: tuple[FloatArray, BlockJacobi] | None = None

    @property
    def linear_solver(self) -> str:
        """``lu`` or ``gmres``: how :meth:`solve_sources` solves."""
        return "lu" if self.iterative is None else "gmres"

    def solve_sources(self, sigma: FloatArray, tube_sigma: FloatArray) -> FloatArray:
        """μ (P, L), m per unit U, of the stretched problem driven by panel sources ``sigma``
        (P, L) and tube-strip sources ``tube_sigma`` (T, L), per unit U (stretched frame)."""
        sigma = np.asarray(sigma, dtype=float).reshape(self.solved_mesh.panel_count, -1)
        kept = sigma[self.rows] if self.images is not None else sigma
        rhs = -(self.source @ kept)
        if self.tube_normals.shape[0]:
            tube = np.asarray(tube_sigma, dtype=float).reshape(self.tube_normals.shape[0], -1)
            rhs -= self.tube_source @ tube
        rhs[self.pinned] = 0.0
        if self.iterative is not None:
            matrix, preconditioner = self.iterative
            reduced = gmres(matrix, rhs, preconditioner).solution
        else:
            assert self.factors is not None
            reduced = scipy.linalg.lu_solve(self.factors, rhs, check_finite=False)
        if self.images is None:
            return reduced
        mu = np.empty((self.solved_mesh.panel_count, reduced.shape[1]))
        mu[self.rows] = reduced
        mu[self.images] = reduced
        return mu

    def perturbation(self, mu: FloatArray, sigma: FloatArray) -> FloatArray:
        """The stretched frame's surface perturbation velocities (P, 3, L) of the solutions μ
        (P, L) with their panel sources σ (P, L): ∇_s μ + σ n (units of U)."""
        mesh = self.solved_mesh
        out = np.empty((mesh.panel_count, 3, mu.shape[1]))
        for k in range(mu.shape[1]):
            out[:, :, k] = (surface_gradient(mesh, mu[:, k], self.neighbours)
                            + sigma[:, k, None] * mesh.normals)
        return out


def _key(mesh: PanelMesh, mach: float, use_symmetry: bool, base_model: str,
         linear_solver: str) -> tuple[str, float, bool, str]:
    if linear_solver not in LINEAR_SOLVERS:
        raise InputError(f"linear_solver = {linear_solver!r}: must be one of "
                         f"{', '.join(LINEAR_SOLVERS)}")
    # The automatic choice depends on the mesh alone, so it shares the key of its result.
    method = base_model if linear_solver == "auto" else f"{base_model}/{linear_solver}"
    return (_mesh_key(mesh), round(mach, 12), bool(use_symmetry), method)


def factored_system(mesh: PanelMesh, mach: float, *, use_symmetry: bool = True,
                    base_model: str = BASE_STREAM_TUBE,
                    progress: Callable[[int, int], None] | None = None,
                    linear_solver: str = "auto") -> FactoredSystem:
    """The factorised system of ``mesh`` at Mach ``mach`` (0 ≤ M < 1): assembled and LU
    factorised once, kept for the last _SYSTEM_CACHE_SIZE meshes (see :class:`FactoredSystem`).
    ``progress(done, total)``: influence-matrix rows assembled (not called on a cache hit).
    ``linear_solver``: ``lu``, ``gmres`` (block-Jacobi preconditioned, :mod:`.iterative`) or
    ``auto``: GMRES from ITERATIVE_UNKNOWNS unknowns on."""
    mach = _validate_mach(mach)
    if base_model not in BASE_MODELS:
        raise InputError(f"base_model = {base_model!r}: must be one of {', '.join(BASE_MODELS)}")
    key = _key(mesh, mach, use_symmetry, base_model, linear_solver)
    found = _SYSTEMS.get(key)
    if found is not None:
        _SYSTEMS.move_to_end(key)
        return found
    _check_mesh(mesh)
    beta = float(np.sqrt(1.0 - mach * mach))
    solved_mesh = mesh if beta == 1.0 else mesh.stretched(1.0 / beta)
    n = solved_mesh.centroids.shape[0]
    reps = _symmetry_representatives(solved_mesh) if use_symmetry else None
    rows = np.arange(n) if reps is None else reps
    t0 = time.perf_counter()
    images = None if reps is None else np.asarray(solved_mesh.mirror_index, dtype=np.int64)[reps]
    assembly = _assemble(solved_mesh, rows, base_model, images, progress)
    matrix = assembly.doublet
    pinned = np.zeros(0, dtype=np.int64)
    if base_model == BASE_STREAM_TUBE:
        # The dead-air region aft of the base continues the body's interior: μ_base = 0, so
        # the rim wake carries μ_side (Kutta with μ_lower = 0). Left free, a constant μ on the
        # base plus −μ on the tube is a null mode of the Dirichlet system (it induces nothing
        # inside the body), and the solve is ill-conditioned.
        pinned = np.flatnonzero(np.asarray(solved_mesh.component)[rows] == BASE_COMPONENT)
        matrix[pinned, :] = 0.0
        matrix[pinned, pinned] = 1.0
    t1 = time.perf_counter()
    iterative = None
    factors = None
    if linear_solver == "gmres" or (linear_solver == "auto" and rows.size >= ITERATIVE_UNKNOWNS):
        component = np.asarray(solved_mesh.component)[rows]
        groups = np.where(component >= FIN, component, -1)
        preconditioner = BlockJacobi.of(matrix, _control_points(solved_mesh)[rows],
                                        groups=groups)
        iterative = (matrix, preconditioner)
    else:
        try:
            factors = scipy.linalg.lu_factor(matrix, overwrite_a=True, check_finite=False)
        except (np.linalg.LinAlgError, ValueError) as err:
            raise MeshError(f"influence matrix of {n} panels: singular ({err})") from err
        if (not np.all(np.isfinite(factors[0].diagonal()))
                or np.any(factors[0].diagonal() == 0.0)):
            raise MeshError(f"influence matrix of {n} panels: singular (a zero pivot)")
    t2 = time.perf_counter()
    system = FactoredSystem(
        mesh=mesh, solved_mesh=solved_mesh, mach=mach, beta=beta, base_model=base_model,
        rows=rows, images=images, factors=factors, source=assembly.source,
        tube_source=assembly.tube_source, tube_normals=assembly.tube_normals, pinned=pinned,
        neighbours=edge_neighbours(solved_mesh), assembly_seconds=t1 - t0,
        factor_seconds=t2 - t1, iterative=iterative)
    _SYSTEMS[key] = system
    while len(_SYSTEMS) > _SYSTEM_CACHE_SIZE:
        _SYSTEMS.popitem(last=False)
    return system


#: A folder where unit solutions are also kept as files, named by their cache key: set (by
#: runtime.graph.ProcessGraph, in its nodes' environment) when several processes of one graph
#: solve the same mesh at the same Mach number (the panel-loads node for the loads, the viz node
#: for the surface's Cp): the second one reads the first one's solution instead of solving again.
SOLUTION_DIR_ENV = "LAUNCHDIV_SOLUTION_DIR"
_STORED = ("mu_axial", "mu_normal", "perturbation_axial", "perturbation_normal", "sigma_axial",
           "sigma_normal")


def _stored_path(key: tuple[str, float, bool, str]) -> Path | None:
    folder = os.environ.get(SOLUTION_DIR_ENV)
    if not folder:
        return None
    name = hashlib.sha1(repr(key).encode()).hexdigest()
    return Path(folder) / f"unit_{name}.npz"


def _load_stored(key: tuple[str, float, bool, str]) -> UnitSolution | None:
    """The unit solution of ``key`` from $LAUNCHDIV_SOLUTION_DIR, or None (none there, or not
    readable: then it is solved)."""
    path = _stored_path(key)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.array(data[name], dtype=float) for name in _STORED}
            meta = np.array(data["meta"], dtype=float)
    except (OSError, KeyError, ValueError):
        return None
    return UnitSolution(mach=float(meta[0]), unknowns=int(meta[1]), symmetric=bool(meta[2]),
                        assembly_seconds=0.0, solve_seconds=0.0, **arrays)


def _store(key: tuple[str, float, bool, str], solution: UnitSolution) -> None:
    """Write ``solution`` to $LAUNCHDIV_SOLUTION_DIR (if set): complete or not at all (a
    temporary file renamed), so a reader never sees half of it."""
    path = _stored_path(key)
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.partial")
        with open(partial, "wb") as f:
            np.savez(f, meta=np.array([solution.mach, solution.unknowns, solution.symmetric]),
                     **{name: getattr(solution, name) for name in _STORED})
        os.replace(partial, path)
    except OSError:
        pass  # a folder that cannot be written: the others solve for themselves


def unit_solution(mesh: PanelMesh, mach: float, *, use_symmetry: bool = True,
                  base_model: str = BASE_STREAM_TUBE,
                  progress: Callable[[int, int], None] | None = None,
                  linear_solver: str = "auto") -> UnitSolution:
    """Solve (or fetch from the cache) the axial and normal unit problems of ``mesh`` at M.

    ``use_symmetry`` solves the half system (one panel of each y → −y mirror pair) when the
    mesh's ``mirror_index`` is a valid image map; ``base_model`` is one of BASE_MODELS.
    ``progress(done, total)``: influence-matrix rows assembled (not called on a cache hit).
    ``linear_solver``: as in :func:`factored_system`.
    """
    mach = _validate_mach(mach)
    if base_model not in BASE_MODELS:
        raise InputError(f"base_model = {base_model!r}: must be one of {', '.join(BASE_MODELS)}")
    key = _key(mesh, mach, use_symmetry, base_model, linear_solver)
    cached = _CACHE.get(key)
    if cached is not None:
        _CACHE.move_to_end(key)
        return cached
    stored = _load_stored(key)
    if stored is not None:
        _CACHE[key] = stored
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
        return stored
    system = factored_system(mesh, mach, use_symmetry=use_symmetry, base_model=base_model,
                             progress=progress, linear_solver=linear_solver)
    beta = system.beta
    solved_mesh = system.solved_mesh
    t0 = time.perf_counter()
    sigma_prime = _panel_sigma(solved_mesh, base_model)
    wake = _wakes(solved_mesh, base_model)
    mu = system.solve_sources(sigma_prime, wake.tube_sigma)
    solve_seconds = system.factor_seconds + time.perf_counter() - t0
    pert = system.perturbation(mu, sigma_prime)
    to_physical = np.array([1.0 / beta**2, 1.0 / beta, 1.0 / beta])
    physical_sigma = _panel_sigma(mesh, base_model)
    # The stretched cross-flow problem is driven by β·U_z (see the module docstring).
    solution = UnitSolution(
        mach=mach,
        mu_axial=mu[:, 0] / beta,
        mu_normal=mu[:, 1],
        perturbation_axial=pert[:, :, 0] * to_physical,
        perturbation_normal=beta * pert[:, :, 1] * to_physical,
        sigma_axial=physical_sigma[:, 0],
        sigma_normal=physical_sigma[:, 1],
        unknowns=int(system.rows.size),
        symmetric=system.images is not None,
        assembly_seconds=system.assembly_seconds,
        solve_seconds=solve_seconds,
    )
    _CACHE[key] = solution
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    _store(key, solution)
    return solution


def _pitching_moment(force: FloatArray, points: FloatArray, reference: FloatArray) -> FloatArray:
    """Nose-up moment of forces (…, 3) at points (…, 3) about ``reference``: −Δx·F_z + Δz·F_x."""
    arm = points - reference
    return -arm[..., 0] * force[..., 2] + arm[..., 2] * force[..., 0]


def solve_flow(mesh: PanelMesh, mach: float, alpha_rad: float,
               moment_reference: tuple[float, float, float] = (0.0, 0.0, 0.0),
               *, use_symmetry: bool = True, base_model: str = BASE_STREAM_TUBE,
               progress: Callable[[int, int], None] | None = None) -> FlowSolution:
    """The flow about ``mesh`` at Mach ``mach`` (0 ≤ M < 1) and incidence ``alpha_rad`` (rad).

    Raises UnsupportedError for M ≥ 1 and MeshError for a degenerate mesh. Cached by mesh
    arrays and Mach, so sweeps in α are free. See :class:`FlowSolution` for units and signs.
    """
    if not np.isfinite(alpha_rad):
        raise InputError(f"alpha_rad = {alpha_rad!r}: must be finite")
    unit = unit_solution(mesh, mach, use_symmetry=use_symmetry, base_model=base_model,
                         progress=progress)
    velocity = unit.total_velocity(alpha_rad)
    speed2 = np.einsum("pk,pk->p", velocity, velocity)
    cp = pressure_coefficient_isentropic(speed2, unit.mach)
    ca, sa = np.cos(alpha_rad), np.sin(alpha_rad)
    u = ca * unit.perturbation_axial[:, 0] + sa * unit.perturbation_normal[:, 0]
    cp_linear = -2.0 * u
    # Slopes at α = 0: d|V|²/dα = 2 V(0)·dV/dα with dV/dα = ẑ + perturbation_normal.
    v0 = unit.total_velocity(0.0)
    dv = np.array([0.0, 0.0, 1.0]) + unit.perturbation_normal
    dcp = isentropic_slope(np.einsum("pk,pk->p", v0, v0), unit.mach) * 2.0 * np.einsum(
        "pk,pk->p", v0, dv)
    dcp_linear = -2.0 * unit.perturbation_normal[:, 0]
    ref = np.asarray(moment_reference, dtype=float)
    panel_force = -(cp * mesh.areas)[:, None] * mesh.normals
    panel_force_slope = -(dcp * mesh.areas)[:, None] * mesh.normals
    return FlowSolution(
        mesh=mesh,
        mach=unit.mach,
        alpha_rad=float(alpha_rad),
        mu=ca * unit.mu_axial + sa * unit.mu_normal,
        sigma=ca * unit.sigma_axial + sa * unit.sigma_normal,
        velocity=velocity,
        cp=cp,
        cp_linear=cp_linear,
        dcp_dalpha=dcp,
        dcp_dalpha_linear=dcp_linear,
        force_on_q=panel_force.sum(axis=0),
        pitching_moment_on_q=float(_pitching_moment(panel_force, mesh.centroids, ref).sum()),
        normal_force_slope_on_q=float(panel_force_slope[:, 2].sum()),
        pitching_moment_slope_on_q=float(
            _pitching_moment(panel_force_slope, mesh.centroids, ref).sum()),
        moment_reference=ref,
        unit=unit,
    )
