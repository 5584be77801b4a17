"""Influence coefficients of constant-strength source and doublet panels (vectorised).

Conventions (all lengths in m, potentials per unit singularity strength):

- A panel is a quadrilateral of corners c0..c3 (a triangle repeats its last corner); its unit
  normal n follows the right-hand rule c0 → c1 → c2 and points into the fluid.
- Doublet: ``D[i, j] = Ω_ij / 4π``, Ω the solid angle panel j subtends at point i, positive on
  the side n points to. A unit doublet panel is a unit jump of potential across the panel
  (outer minus inner), so a point just inside its own panel sees −1/2.
- Source: ``S[i, j] = −(1/4π) ∫_j dS / r``; a unit source panel is a unit jump of ∂φ/∂n.

Exact formulas are used near a panel (solid angle of the corner triangles, Van Oosterom &
Strackee; the source integral over the panel projected on its mean plane, Hess & Smith /
Newman); beyond ``FAR_FIELD_FACTOR`` panel diameters the point source / point doublet is used,
whose relative error there is O((diameter / r)²), a few 1e-3 of an already small term.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Distance (in panel diameters) beyond which the point approximations are used. On the sample
#: vehicle (default mesh) 3 instead of 6 changes C_Nα by 0.13 % and x_cp by 0.02 %, and saves
#: half the assembly time.
FAR_FIELD_FACTOR = 3.0
_FOUR_PI = 4.0 * np.pi


def _triangle_solid_angle(r1: FloatArray, r2: FloatArray, r3: FloatArray) -> FloatArray:
    """Signed solid angle of triangles seen from the origin of r1, r2, r3 (…, 3).

    r_k = corner_k − P. Positive when P is on the side the right-hand-rule normal points to.
    Degenerate (zero-area) triangles give 0.
    """
    l1 = np.sqrt(np.einsum("...k,...k->...", r1, r1))
    l2 = np.sqrt(np.einsum("...k,...k->...", r2, r2))
    l3 = np.sqrt(np.einsum("...k,...k->...", r3, r3))
    triple = np.einsum("...k,...k->...", r1, np.cross(r2, r3))
    den = (l1 * l2 * l3 + np.einsum("...k,...k->...", r1, r2) * l3
           + np.einsum("...k,...k->...", r1, r3) * l2 + np.einsum("...k,...k->...", r2, r3) * l1)
    # The triple product is positive when P lies behind the triangle, hence the minus sign.
    return -2.0 * np.arctan2(triple, den)


def doublet_exact(points: FloatArray, corners: FloatArray) -> FloatArray:
    """Exact doublet influence Ω/4π for paired points (K, 3) and panels (K, 4, 3).

    The quadrilateral is split along its 0–2 diagonal; both triangles share every edge with
    the neighbours, so a closed mesh subtends exactly −4π from inside (a vortex-ring identity).
    """
    r = corners - points[:, None, :]
    omega = (_triangle_solid_angle(r[:, 0], r[:, 1], r[:, 2])
             + _triangle_solid_angle(r[:, 0], r[:, 2], r[:, 3]))
    return omega / _FOUR_PI


def source_exact(points: FloatArray, corners: FloatArray, centroids: FloatArray,
                 normals: FloatArray) -> FloatArray:
    """Exact source influence −(1/4π)∫dS/r for paired points (K, 3) and panels (K, 4, 3).

    The panel is projected on the plane through its centroid normal to n; then
    ∫dS/r = Σ_k d_k ln((r_k + r_k+1 + l_k)/(r_k + r_k+1 − l_k)) − h·Ω, d_k the in-plane
    distance of P's projection to edge k (positive inside), h the height of P above the plane
    and Ω the signed solid angle of the projected panel.
    """
    rel = points - centroids
    h = np.einsum("kj,kj->k", rel, normals)
    offsets = corners - centroids[:, None, :]
    along = np.einsum("kcj,kj->kc", offsets, normals)
    flat = corners - along[:, :, None] * normals[:, None, :]
    foot = points - h[:, None] * normals
    v = flat - foot[:, None, :]  # projected corners relative to P's foot (in the plane)
    dist = np.sqrt(np.einsum("kcj,kcj->kc", v, v) + (h * h)[:, None])
    total = np.zeros(points.shape[0])
    for k in range(4):
        a, b = v[:, k], v[:, (k + 1) % 4]
        edge = b - a
        length = np.sqrt(np.einsum("kj,kj->k", edge, edge))
        ok = length > 1e-14 * (dist[:, k] + dist[:, (k + 1) % 4])
        safe = np.where(ok, length, 1.0)
        # Signed distance of the foot to the edge line, positive on the interior (left) side.
        d_in = np.einsum("kj,kj->k", np.cross(edge, -a), normals) / safe
        s = dist[:, k] + dist[:, (k + 1) % 4]
        log_term = np.log((s + length) / np.maximum(s - length, 1e-300 + 1e-15 * s))
        total += np.where(ok, d_in * log_term, 0.0)
    r_up = flat - points[:, None, :]
    omega = (_triangle_solid_angle(r_up[:, 0], r_up[:, 1], r_up[:, 2])
             + _triangle_solid_angle(r_up[:, 0], r_up[:, 2], r_up[:, 3]))
    total -= h * omega
    return -total / _FOUR_PI


def _near_exact(points: FloatArray, corners: FloatArray, centroids: FloatArray,
                normals: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact doublet and source influence of paired points (K, 3) and panels (K, 4, 3).

    One pass on component arrays (the hot loop of the assembly). The doublet uses the true
    corners (watertight); the source the corners projected on the mean plane (Hess & Smith),
    with the h·Ω term taken from the true corners' solid angle (they differ by the panel's
    non-planarity, a second-order amount).
    """
    nx, ny, nz = normals[:, 0], normals[:, 1], normals[:, 2]
    px, py, pz = points[:, 0] - centroids[:, 0], points[:, 1] - centroids[:, 1], \
        points[:, 2] - centroids[:, 2]
    h = px * nx + py * ny + pz * nz
    # Corners relative to P: true (for the solid angle) and projected (for the edge terms).
    rx = [corners[:, c, 0] - points[:, 0] for c in range(4)]
    ry = [corners[:, c, 1] - points[:, 1] for c in range(4)]
    rz = [corners[:, c, 2] - points[:, 2] for c in range(4)]
    lengths = [np.sqrt(rx[c] ** 2 + ry[c] ** 2 + rz[c] ** 2) for c in range(4)]

    def solid(a: int, b: int, c: int) -> FloatArray:
        triple = (rx[a] * (ry[b] * rz[c] - rz[b] * ry[c]) + ry[a] * (rz[b] * rx[c] - rx[b] * rz[c])
                  + rz[a] * (rx[b] * ry[c] - ry[b] * rx[c]))
        den = (lengths[a] * lengths[b] * lengths[c]
               + (rx[a] * rx[b] + ry[a] * ry[b] + rz[a] * rz[b]) * lengths[c]
               + (rx[a] * rx[c] + ry[a] * ry[c] + rz[a] * rz[c]) * lengths[b]
               + (rx[b] * rx[c] + ry[b] * ry[c] + rz[b] * rz[c]) * lengths[a])
        return -2.0 * np.arctan2(triple, den)

    omega = solid(0, 1, 2) + solid(0, 2, 3)
    # Projected corners relative to P's foot on the mean plane: subtract the normal offsets.
    qx, qy, qz, dist = [], [], [], []
    for c in range(4):
        off = (rx[c] + px) * nx + (ry[c] + py) * ny + (rz[c] + pz) * nz  # corner height
        qx.append(rx[c] - off * nx + h * nx)
        qy.append(ry[c] - off * ny + h * ny)
        qz.append(rz[c] - off * nz + h * nz)
        dist.append(np.sqrt(qx[c] ** 2 + qy[c] ** 2 + qz[c] ** 2 + h * h))
    total = -h * omega
    for c in range(4):
        d = (c + 1) % 4
        ex, ey, ez = qx[d] - qx[c], qy[d] - qy[c], qz[d] - qz[c]
        length = np.sqrt(ex * ex + ey * ey + ez * ez)
        s = dist[c] + dist[d]
        ok = length > 1e-14 * s
        safe = np.where(ok, length, 1.0)
        # Signed distance of the foot to the edge line (positive inside): (e × (−q_c))·n / l.
        cross_n = ((ey * -qz[c] - ez * -qy[c]) * nx + (ez * -qx[c] - ex * -qz[c]) * ny
                   + (ex * -qy[c] - ey * -qx[c]) * nz)
        log_term = np.log((s + length) / np.maximum(s - length, 1e-15 * s + 1e-300))
        total += np.where(ok, cross_n / safe * log_term, 0.0)
    return omega / _FOUR_PI, -total / _FOUR_PI


def influence_block(points: FloatArray, corners: FloatArray, centroids: FloatArray,
                    normals: FloatArray, areas: FloatArray, diameters: FloatArray,
                    *, want_source: bool = True) -> tuple[FloatArray, FloatArray | None]:
    """Doublet and source influence matrices (M, P) of P panels at M points.

    Point (far-field) formulas everywhere, then the exact ones overwrite the near pairs
    (distance < FAR_FIELD_FACTOR · panel diameter). No Python loop over pairs.
    """
    # In-place arithmetic on (M, P) arrays: the far field is memory-bound, so every pass counts.
    dx = np.subtract.outer(points[:, 0], centroids[:, 0])
    dy = np.subtract.outer(points[:, 1], centroids[:, 1])
    dz = np.subtract.outer(points[:, 2], centroids[:, 2])
    r2 = dx * dx
    r2 += dy * dy
    r2 += dz * dz
    near = r2 < (FAR_FIELD_FACTOR * diameters) ** 2
    # A point on a centroid (the panel's own control point) is near; the caller sets it.
    inv_r = np.sqrt(r2, out=r2)
    np.divide(1.0, inv_r, out=inv_r, where=~near)
    inv_r[near] = 0.0
    scaled = areas / _FOUR_PI
    dx *= normals[:, 0]
    dy *= normals[:, 1]
    dz *= normals[:, 2]
    doublet = dx
    doublet += dy
    doublet += dz
    doublet *= scaled
    doublet *= inv_r
    doublet *= inv_r
    doublet *= inv_r
    source = None
    if want_source:
        source = inv_r
        source *= -scaled
    i, j = np.nonzero(near)
    if i.size:
        d_near, s_near = _near_exact(points[i], corners[j], centroids[j], normals[j])
        doublet[i, j] = d_near
        if source is not None:
            source[i, j] = s_near
    return doublet, source
