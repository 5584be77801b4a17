"""The compiled assembly of the subsonic panel method's influence matrices, in one module.

Why compiled: the numpy assembly (:mod:`.influence` driven by ``solver._assemble``) makes about
twenty passes over (rows × panels) arrays for the far field, gathers the near pairs into new
arrays for the exact formulas, evaluates the wake strips and the base stream tube as further
broadcast arrays and then folds the mirror columns: it is memory-bound and costs several times
the LU of the system it feeds. Here every panel pair is visited once, in one pass per row,
with the far-field / near-field choice made per pair and the wake, tube and mirror folds done
on a row that stays in cache; rows are independent, so they run in parallel (``prange``).

The arithmetic is that of :mod:`.influence` in the same order (the far-field test
``r² < (FAR_FIELD_FACTOR · diameter)²`` on the same r², the point formulas, the exact solid
angles and Hess & Smith edge sums of ``_near_exact`` and ``source_exact``), so the two paths
agree to round-off; ``test/test_aero_solver.py`` compares them to 1e-12. No fastmath: a
reassociated sum could move a pair across the far-field threshold.

Kept in one module because numba caches each compiled function against its own source file
only (an inlined helper from another module would go stale in this cache after an edit).
Compiled with ``cache=True``: a fresh process loads the machine code from ``__pycache__``
instead of compiling (the compile is paid once per installation and source edit).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_FOUR_PI = 4.0 * math.pi


@numba.njit(cache=True, inline="always")
def _solid(ax: float, ay: float, az: float, la: float, bx: float, by: float, bz: float,
           lb: float, cx: float, cy: float, cz: float, lc: float) -> float:
    """Signed solid angle of the triangle a, b, c (offsets from the point, lengths l):
    Van Oosterom & Strackee, as ``influence._triangle_solid_angle``."""
    triple = (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx))
    den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc
           + (ax * cx + ay * cy + az * cz) * lb + (bx * cx + by * cy + bz * cz) * la)
    return -2.0 * math.atan2(triple, den)


@numba.njit(cache=True, inline="always")
def _corner(corners: FloatArray, j: int, c: int, px: float, py: float, pz: float
            ) -> tuple[float, float, float, float]:
    """Corner c of panel j relative to P, and its length (a tuple: no heap array per pair)."""
    x = corners[j, c, 0] - px
    y = corners[j, c, 1] - py
    z = corners[j, c, 2] - pz
    return x, y, z, math.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True, inline="always")
def _quad_solid(a: tuple[float, float, float, float], b: tuple[float, float, float, float],
                c: tuple[float, float, float, float], d: tuple[float, float, float, float]
                ) -> float:
    """Solid angle of the quadrilateral a b c d split along its a–c diagonal."""
    return (_solid(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], c[0], c[1], c[2], c[3])
            + _solid(a[0], a[1], a[2], a[3], c[0], c[1], c[2], c[3], d[0], d[1], d[2], d[3]))


@numba.njit(cache=True, inline="always")
def _doublet(px: float, py: float, pz: float, corners: FloatArray, j: int) -> float:
    """Exact doublet Ω/4π of quadrilateral ``corners[j]`` at P (``influence.doublet_exact``)."""
    return _quad_solid(_corner(corners, j, 0, px, py, pz), _corner(corners, j, 1, px, py, pz),
                       _corner(corners, j, 2, px, py, pz),
                       _corner(corners, j, 3, px, py, pz)) / _FOUR_PI


@numba.njit(cache=True, inline="always")
def _foot(r: tuple[float, float, float, float], ox: float, oy: float, oz: float, h: float,
          nx: float, ny: float, nz: float) -> tuple[float, float, float, float]:
    """A corner (relative to P) projected on the mean plane, relative to P's foot there, and
    its distance to P (``influence._near_exact``'s q and dist)."""
    off = (r[0] + ox) * nx + (r[1] + oy) * ny + (r[2] + oz) * nz  # the corner's height
    qx = r[0] - off * nx + h * nx
    qy = r[1] - off * ny + h * ny
    qz = r[2] - off * nz + h * nz
    return qx, qy, qz, math.sqrt(qx * qx + qy * qy + qz * qz + h * h)


@numba.njit(cache=True, inline="always")
def _lifted(q: tuple[float, float, float, float], h: float, nx: float, ny: float, nz: float
            ) -> tuple[float, float, float, float]:
    """A projected corner relative to P itself (foot offset minus h n), and its length."""
    x = q[0] - h * nx
    y = q[1] - h * ny
    z = q[2] - h * nz
    return x, y, z, math.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True, inline="always")
def _edge(a: tuple[float, float, float, float], b: tuple[float, float, float, float],
          nx: float, ny: float, nz: float) -> float:
    """Hess & Smith edge term d·ln((r_a + r_b + l)/(r_a + r_b − l)) of the edge a → b."""
    ex = b[0] - a[0]
    ey = b[1] - a[1]
    ez = b[2] - a[2]
    length = math.sqrt(ex * ex + ey * ey + ez * ez)
    s_sum = a[3] + b[3]
    if not length > 1e-14 * s_sum:  # a degenerate edge (a triangle's repeated corner) adds 0
        return 0.0
    # Signed distance of the foot to the edge line (positive inside): (e × (−q_a))·n / l.
    cross_n = ((ey * -a[2] - ez * -a[1]) * nx + (ez * -a[0] - ex * -a[2]) * ny
               + (ex * -a[1] - ey * -a[0]) * nz)
    return cross_n / length * math.log((s_sum + length)
                                       / max(s_sum - length, 1e-15 * s_sum + 1e-300))


@numba.njit(cache=True, inline="always")
def _exact(px: float, py: float, pz: float, corners: FloatArray, j: int, cx: float, cy: float,
           cz: float, nx: float, ny: float, nz: float, projected_omega: bool
           ) -> tuple[float, float]:
    """Exact (doublet, source) of panel ``corners[j]`` (centroid c, unit normal n) at P.

    The doublet from the true corners (watertight); the source by Hess & Smith on the corners
    projected on the mean plane, its h·Ω term from the true corners' solid angle
    (``influence._near_exact``) or, with ``projected_omega``, from the projected corners'
    (``influence.source_exact``, used for the base stream tube's strips)."""
    ox = px - cx
    oy = py - cy
    oz = pz - cz
    h = ox * nx + oy * ny + oz * nz
    r0 = _corner(corners, j, 0, px, py, pz)
    r1 = _corner(corners, j, 1, px, py, pz)
    r2 = _corner(corners, j, 2, px, py, pz)
    r3 = _corner(corners, j, 3, px, py, pz)
    omega = _quad_solid(r0, r1, r2, r3)
    doublet = omega / _FOUR_PI
    q0 = _foot(r0, ox, oy, oz, h, nx, ny, nz)
    q1 = _foot(r1, ox, oy, oz, h, nx, ny, nz)
    q2 = _foot(r2, ox, oy, oz, h, nx, ny, nz)
    q3 = _foot(r3, ox, oy, oz, h, nx, ny, nz)
    if projected_omega:
        omega = _quad_solid(_lifted(q0, h, nx, ny, nz), _lifted(q1, h, nx, ny, nz),
                            _lifted(q2, h, nx, ny, nz), _lifted(q3, h, nx, ny, nz))
    total = -h * omega
    total += _edge(q0, q1, nx, ny, nz)
    total += _edge(q1, q2, nx, ny, nz)
    total += _edge(q2, q3, nx, ny, nz)
    total += _edge(q3, q0, nx, ny, nz)
    return doublet, -total / _FOUR_PI


@numba.njit(cache=True, error_model="numpy")
def _row(px: float, py: float, pz: float, own: int, panels: FloatArray, corners: FloatArray,
         wake_corners: FloatArray, wake_upper: IntArray, wake_lower: IntArray,
         full_d: FloatArray, full_s: FloatArray, distance2: FloatArray, near: IntArray) -> None:
    """The full doublet and source rows (P,) at P, the centroid of panel ``own`` (``distance2``
    and ``near``: work arrays of P squared distances and P indices).

    A function of its own rather than the body of the parallel loop: compiled outside the
    parfor transformation, its far-field loop is vectorised (several times faster)."""
    n = panels.shape[1]
    cx, cy, cz = panels[0], panels[1], panels[2]
    nx, ny, nz = panels[3], panels[4], panels[5]
    scaled, near2 = panels[6], panels[7]
    # The point formulas for every panel first: a branch-free loop the compiler vectorises
    # (a near pair's 1/r may be inf here, hence error_model "numpy"; it is overwritten below).
    for j in range(n):
        dx = px - cx[j]
        dy = py - cy[j]
        dz = pz - cz[j]
        r2 = dx * dx
        r2 += dy * dy
        r2 += dz * dz
        inv_r = 1.0 / math.sqrt(r2)
        d = dx * nx[j] + dy * ny[j] + dz * nz[j]
        full_d[j] = d * scaled[j] * inv_r * inv_r * inv_r
        full_s[j] = inv_r * -scaled[j]
        distance2[j] = r2
    count = 0
    for j in range(n):
        if distance2[j] < near2[j]:
            near[count] = j
            count += 1
    for k in range(count):
        j = near[k]
        full_d[j], full_s[j] = _exact(px, py, pz, corners, j, cx[j], cy[j], cz[j], nx[j], ny[j],
                                      nz[j], False)
    full_d[own] = -0.5
    for w in range(wake_corners.shape[0]):
        dw = _doublet(px, py, pz, wake_corners, w)
        full_d[wake_upper[w]] += dw
        full_d[wake_lower[w]] -= dw


@numba.njit(cache=True, parallel=True)
def assemble(points: FloatArray, point_panel: IntArray, columns: IntArray, images: IntArray,
             panels: FloatArray, corners: FloatArray, wake_corners: FloatArray,
             wake_upper: IntArray, wake_lower: IntArray, tube_corners: FloatArray,
             tube_centroids: FloatArray, tube_normals: FloatArray, doublet: FloatArray,
             source: FloatArray, tube_source: FloatArray) -> None:
    """Fill ``doublet`` and ``source`` (R, C) and ``tube_source`` (R, T) in place.

    Row r is the control point ``points[r]``, the centroid of panel ``point_panel[r]`` (whose
    own doublet entry is −1/2: the point is just inside it). ``panels`` (8, P) holds per panel,
    as rows (contiguous for the vectorised far field), the centroid x, y, z, the unit normal x,
    y, z, area / 4π and (FAR_FIELD_FACTOR · diameter)². Per row the full rows over all P panels
    are built (point formulas everywhere, then the exact ones where r² < that bound), the wake
    strips added by Kutta (+ on ``wake_upper``, − on ``wake_lower``), then column k of the
    output is the full row at ``columns[k]`` plus, where ``images[k]`` ≥ 0, at ``images[k]``
    (the pitch-plane fold; −1: no image column).
    """
    rows = points.shape[0]
    n = panels.shape[1]
    tubes = tube_corners.shape[0]
    width = columns.shape[0]
    for r in prange(rows):
        px = points[r, 0]
        py = points[r, 1]
        pz = points[r, 2]
        full_d = np.empty(n)
        full_s = np.empty(n)
        distance2 = np.empty(n)
        near = np.empty(n, dtype=np.int64)
        _row(px, py, pz, point_panel[r], panels, corners, wake_corners, wake_upper, wake_lower,
             full_d, full_s, distance2, near)
        for t in range(tubes):
            tube_source[r, t] = _exact(px, py, pz, tube_corners, t, tube_centroids[t, 0],
                                       tube_centroids[t, 1], tube_centroids[t, 2],
                                       tube_normals[t, 0], tube_normals[t, 1],
                                       tube_normals[t, 2], True)[1]
        for k in range(width):
            a = columns[k]
            b = images[k]
            if b >= 0:
                doublet[r, k] = full_d[a] + full_d[b]
                source[r, k] = full_s[a] + full_s[b]
            else:
                doublet[r, k] = full_d[a]
                source[r, k] = full_s[a]
