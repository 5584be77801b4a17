"""The compiled per-station loops of the transfer matrix method (core/tmm.py), in one module.

Why compiled: every TMM kernel is a recursion along the stations, so numpy can vectorise it only
across trial frequencies, and then each of the N steps is a dozen small array operations whose
interpreter and dispatch overhead (a few µs each) exceeds the arithmetic (tens of flops per
frequency). Here the recursion runs as scalar code, one frequency at a time, with the arithmetic
of the numpy formulation it replaces (the same operations in the same order up to the grouping
of the second compound of the point matrix, so results agree to round-off). Kept in one module
because numba caches each compiled function against its own source file only. Compiled with
error_model "numpy": a division by zero gives inf or NaN, which the callers test for, as with
numpy, instead of raising.

All quantities are dimensionless (the scales of :class:`launchdiv_ros.core.tmm.TransferModel`):
s̃ = ω² / s_ref, μ = m / m_ref, ι = J / (m_ref L_ref²); state Z̃ = [y/L, ψ, M L/EI, V L²/EI]_ref.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, error_model="numpy")
def _plucker_once(g: FloatArray, mu: FloatArray, iota: FloatArray, s: float, derivative: bool,
                  every: int) -> tuple[float, float]:
    """(M, V) Plücker coordinate of the free-end plane and its s̃-derivative, one s̃.

    The plane starts as e_y ∧ e_ψ at Z_1⁻; step j applies C(F_j) (``g[j]``) then C(P_{j+1}(s̃)).
    C(P) is applied in closed form: with a = ι s̃, b = μ s̃ it changes only
    p₀₂ −= a p₀₁, p₁₃ −= b p₀₁, p₂₃ += −b p₀₂ − a p₁₃ + a b p₀₁ (old values on the right).
    Both vectors are divided by the value's norm every ``every`` steps and at the end.
    """
    a, b = iota[0] * s, mu[0] * s
    p0, p1, p2, p3, p4, p5 = 1.0, -a, 0.0, 0.0, -b, a * b
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    if derivative:
        d1, d4, d5 = -iota[0], -mu[0], 2.0 * mu[0] * iota[0] * s
    norm = math.sqrt(p0 * p0 + p1 * p1 + p4 * p4 + p5 * p5)
    p0, p1, p2, p3, p4, p5 = p0 / norm, p1 / norm, p2 / norm, p3 / norm, p4 / norm, p5 / norm
    d0, d1, d2, d3, d4, d5 = d0 / norm, d1 / norm, d2 / norm, d3 / norm, d4 / norm, d5 / norm
    for j in range(g.shape[0]):
        h = g[j]  # C(F_j) is upper triangular (F_j is)
        q0 = (h[0, 0] * p0 + h[0, 1] * p1 + h[0, 2] * p2 + h[0, 3] * p3 + h[0, 4] * p4
              + h[0, 5] * p5)
        q1 = h[1, 1] * p1 + h[1, 2] * p2 + h[1, 3] * p3 + h[1, 4] * p4 + h[1, 5] * p5
        q2 = h[2, 2] * p2 + h[2, 3] * p3 + h[2, 4] * p4 + h[2, 5] * p5
        q3 = h[3, 3] * p3 + h[3, 4] * p4 + h[3, 5] * p5
        q4 = h[4, 4] * p4 + h[4, 5] * p5
        q5 = h[5, 5] * p5
        mj, ij = mu[j + 1], iota[j + 1]
        a, b = ij * s, mj * s
        if derivative:
            e0 = (h[0, 0] * d0 + h[0, 1] * d1 + h[0, 2] * d2 + h[0, 3] * d3 + h[0, 4] * d4
                  + h[0, 5] * d5)
            e1 = h[1, 1] * d1 + h[1, 2] * d2 + h[1, 3] * d3 + h[1, 4] * d4 + h[1, 5] * d5
            e2 = h[2, 2] * d2 + h[2, 3] * d3 + h[2, 4] * d4 + h[2, 5] * d5
            e3 = h[3, 3] * d3 + h[3, 4] * d4 + h[3, 5] * d5
            e4 = h[4, 4] * d4 + h[4, 5] * d5
            e5 = h[5, 5] * d5
            d0, d1, d2, d3 = e0, e1 - a * e0 - ij * q0, e2, e3
            d4 = e4 - b * e0 - mj * q0
            d5 = (e5 - b * e1 - a * e4 + a * b * e0
                  - mj * q1 - ij * q4 + 2.0 * mj * ij * s * q0)
        p0, p1, p2, p3 = q0, q1 - a * q0, q2, q3
        p4 = q4 - b * q0
        p5 = q5 - b * q1 - a * q4 + a * b * q0
        if j % every == every - 1:
            norm = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3 + p4 * p4 + p5 * p5)
            p0, p1, p2, p3, p4, p5 = (p0 / norm, p1 / norm, p2 / norm, p3 / norm, p4 / norm,
                                      p5 / norm)
            d0, d1, d2, d3, d4, d5 = (d0 / norm, d1 / norm, d2 / norm, d3 / norm, d4 / norm,
                                      d5 / norm)
    norm = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3 + p4 * p4 + p5 * p5)
    return p5 / norm, d5 / norm


@numba.njit(cache=True, error_model="numpy")
def plucker_determinant(g: FloatArray, mu: FloatArray, iota: FloatArray, s: FloatArray,
                        derivative: bool) -> tuple[FloatArray, FloatArray]:
    """Scaled Δ(s̃) and dΔ/ds̃ (same positive factor) for each s̃; ``g`` is C(F_j), (N−1, 6, 6).

    The arithmetic of :func:`_plucker_once` (renormalised every 4 steps), with the stations
    outer and the frequencies inner: one frequency's recursion is a chain of dependent
    operations, so running many side by side hides their latency (and lets them share SIMD
    lanes). A frequency whose result overflowed anyway (extreme growth per step) is redone
    renormalising at every station.
    """
    m = s.size
    p = np.zeros((6, m))
    d = np.zeros((6, m))
    for k in range(m):
        a, b = iota[0] * s[k], mu[0] * s[k]
        p[0, k], p[1, k], p[4, k], p[5, k] = 1.0, -a, -b, a * b
        if derivative:
            d[1, k], d[4, k], d[5, k] = -iota[0], -mu[0], 2.0 * mu[0] * iota[0] * s[k]
        norm = math.sqrt(p[0, k] ** 2 + p[1, k] ** 2 + p[4, k] ** 2 + p[5, k] ** 2)
        for i in range(6):
            p[i, k] /= norm
            d[i, k] /= norm
    p0, p1, p2, p3, p4, p5 = p[0], p[1], p[2], p[3], p[4], p[5]
    d0, d1, d2, d3, d4, d5 = d[0], d[1], d[2], d[3], d[4], d[5]
    for j in range(g.shape[0]):
        h = g[j]  # C(F_j) is upper triangular (F_j is)
        h00, h01, h02, h03, h04, h05 = h[0, 0], h[0, 1], h[0, 2], h[0, 3], h[0, 4], h[0, 5]
        h11, h12, h13, h14, h15 = h[1, 1], h[1, 2], h[1, 3], h[1, 4], h[1, 5]
        h22, h23, h24, h25 = h[2, 2], h[2, 3], h[2, 4], h[2, 5]
        h33, h34, h35 = h[3, 3], h[3, 4], h[3, 5]
        h44, h45, h55 = h[4, 4], h[4, 5], h[5, 5]
        mj, ij = mu[j + 1], iota[j + 1]
        renormalise = j % 4 == 3
        for k in range(m):
            sk = s[k]
            q0 = (h00 * p0[k] + h01 * p1[k] + h02 * p2[k] + h03 * p3[k] + h04 * p4[k]
                  + h05 * p5[k])
            q1 = h11 * p1[k] + h12 * p2[k] + h13 * p3[k] + h14 * p4[k] + h15 * p5[k]
            q2 = h22 * p2[k] + h23 * p3[k] + h24 * p4[k] + h25 * p5[k]
            q3 = h33 * p3[k] + h34 * p4[k] + h35 * p5[k]
            q4 = h44 * p4[k] + h45 * p5[k]
            q5 = h55 * p5[k]
            a, b = ij * sk, mj * sk
            if derivative:
                e0 = (h00 * d0[k] + h01 * d1[k] + h02 * d2[k] + h03 * d3[k] + h04 * d4[k]
                      + h05 * d5[k])
                e1 = h11 * d1[k] + h12 * d2[k] + h13 * d3[k] + h14 * d4[k] + h15 * d5[k]
                e2 = h22 * d2[k] + h23 * d3[k] + h24 * d4[k] + h25 * d5[k]
                e3 = h33 * d3[k] + h34 * d4[k] + h35 * d5[k]
                e4 = h44 * d4[k] + h45 * d5[k]
                e5 = h55 * d5[k]
                d0[k], d1[k], d2[k], d3[k] = e0, e1 - a * e0 - ij * q0, e2, e3
                d4[k] = e4 - b * e0 - mj * q0
                d5[k] = (e5 - b * e1 - a * e4 + a * b * e0
                         - mj * q1 - ij * q4 + 2.0 * mj * ij * sk * q0)
            n1, n4 = q1 - a * q0, q4 - b * q0
            n5 = q5 - b * q1 - a * q4 + a * b * q0
            if renormalise:
                norm = math.sqrt(q0 * q0 + n1 * n1 + q2 * q2 + q3 * q3 + n4 * n4 + n5 * n5)
                p0[k], p1[k], p2[k] = q0 / norm, n1 / norm, q2 / norm
                p3[k], p4[k], p5[k] = q3 / norm, n4 / norm, n5 / norm
                if derivative:
                    d0[k], d1[k], d2[k] = d0[k] / norm, d1[k] / norm, d2[k] / norm
                    d3[k], d4[k], d5[k] = d3[k] / norm, d4[k] / norm, d5[k] / norm
            else:
                p0[k], p1[k], p2[k], p3[k], p4[k], p5[k] = q0, n1, q2, q3, n4, n5
    value = np.empty(m)
    slope = np.empty(m)
    for k in range(m):
        norm = math.sqrt(p0[k] ** 2 + p1[k] ** 2 + p2[k] ** 2 + p3[k] ** 2 + p4[k] ** 2
                         + p5[k] ** 2)
        v, sl = p5[k] / norm, d5[k] / norm
        if not (math.isfinite(v) and math.isfinite(sl)):
            v, sl = _plucker_once(g, mu, iota, s[k], derivative, 1)
        value[k] = v
        slope[k] = sl
    return value, slope


@numba.njit(cache=True, error_model="numpy")
def _count_once(base: FloatArray, mass: FloatArray, schur: FloatArray, s: float,
                nudge: float) -> tuple[int, bool]:
    """Negative eigenvalues of K̃ − s̃M̃ by block LDLᵀ, and whether every pivot was usable."""
    n = base.shape[0]
    t0 = t1 = t2 = 0.0  # the Schur complement term carried to the next station
    negatives = 0
    clean = True
    for j in range(n):
        a = base[j, 0] - mass[j, 0] * s - t0
        b = base[j, 1] - mass[j, 1] * s - t1
        c = base[j, 2] - mass[j, 2] * s - t2
        det = a * c - b * b
        if nudge != 0.0 and det == 0.0:
            det = nudge
        if not (math.isfinite(det) and det != 0.0):
            clean = False
        if det < 0.0:
            negatives += 1
        elif det > 0.0 and a < 0.0:
            negatives += 2
        if j < n - 1:
            t0 = (schur[j, 0, 0] * a + schur[j, 0, 1] * b + schur[j, 0, 2] * c) / det
            t1 = (schur[j, 1, 0] * a + schur[j, 1, 1] * b + schur[j, 1, 2] * c) / det
            t2 = (schur[j, 2, 0] * a + schur[j, 2, 1] * b + schur[j, 2, 2] * c) / det
    return negatives, clean


@numba.njit(cache=True, error_model="numpy")
def eigenvalue_count(base: FloatArray, mass: FloatArray, schur: FloatArray,
                     s: FloatArray) -> NDArray[np.int64]:
    """Sylvester inertia count at each s̃ (the arithmetic of :func:`_count_once`, stations
    outer and frequencies inner to overlap their serial chains); an exactly singular pivot is
    nudged to the smallest normal number (as in a Sturm sequence) by redoing that frequency."""
    tiny = np.finfo(np.float64).tiny
    n, m = base.shape[0], s.size
    out = np.zeros(m, dtype=np.int64)
    clean = np.ones(m, dtype=np.bool_)
    t0, t1, t2 = np.zeros(m), np.zeros(m), np.zeros(m)
    for j in range(n):
        base0, base1, base2 = base[j, 0], base[j, 1], base[j, 2]
        mass0, mass1, mass2 = mass[j, 0], mass[j, 1], mass[j, 2]
        last = j == n - 1
        if not last:
            s00, s01, s02 = schur[j, 0, 0], schur[j, 0, 1], schur[j, 0, 2]
            s10, s11, s12 = schur[j, 1, 0], schur[j, 1, 1], schur[j, 1, 2]
            s20, s21, s22 = schur[j, 2, 0], schur[j, 2, 1], schur[j, 2, 2]
        for k in range(m):
            a = base0 - mass0 * s[k] - t0[k]
            b = base1 - mass1 * s[k] - t1[k]
            c = base2 - mass2 * s[k] - t2[k]
            det = a * c - b * b
            if not (math.isfinite(det) and det != 0.0):
                clean[k] = False
            if det < 0.0:
                out[k] += 1
            elif det > 0.0 and a < 0.0:
                out[k] += 2
            if not last:
                t0[k] = (s00 * a + s01 * b + s02 * c) / det
                t1[k] = (s10 * a + s11 * b + s12 * c) / det
                t2[k] = (s20 * a + s21 * b + s22 * c) / det
    for k in range(m):
        if not clean[k]:
            out[k] = _count_once(base, mass, schur, s[k], tiny)[0]
    return out


@numba.njit(cache=True, error_model="numpy", inline="always")
def _meeting_value(a: FloatArray, b: FloatArray, k: int) -> float:
    """|det W| / σ₃² of W = [A, B] for orthonormal 4×2 bases ``a[:, :, k]``, ``b[:, :, k]``
    (see :func:`shooting_meet`)."""
    a00, a10, a20, a30 = a[0, 0, k], a[1, 0, k], a[2, 0, k], a[3, 0, k]
    a01, a11, a21, a31 = a[0, 1, k], a[1, 1, k], a[2, 1, k], a[3, 1, k]
    b00, b10, b20, b30 = b[0, 0, k], b[1, 0, k], b[2, 0, k], b[3, 0, k]
    b01, b11, b21, b31 = b[0, 1, k], b[1, 1, k], b[2, 1, k], b[3, 1, k]
    n01, n02, n03 = a00 * a11 - a10 * a01, a00 * a21 - a20 * a01, a00 * a31 - a30 * a01
    n12, n13, n23 = a10 * a21 - a20 * a11, a10 * a31 - a30 * a11, a20 * a31 - a30 * a21
    t01, t02, t03 = b00 * b11 - b10 * b01, b00 * b21 - b20 * b01, b00 * b31 - b30 * b01
    t12, t13, t23 = b10 * b21 - b20 * b11, b10 * b31 - b30 * b11, b20 * b31 - b30 * b21
    det_w = abs(n01 * t23 - n02 * t13 + n03 * t12 + n12 * t03 - n13 * t02 + n23 * t01)
    c00 = a00 * b00 + a10 * b10 + a20 * b20 + a30 * b30
    c01 = a00 * b01 + a10 * b11 + a20 * b21 + a30 * b31
    c10 = a01 * b00 + a11 * b10 + a21 * b20 + a31 * b30
    c11 = a01 * b01 + a11 * b11 + a21 * b21 + a31 * b31
    frob = c00 * c00 + c01 * c01 + c10 * c10 + c11 * c11
    det_c = abs(c00 * c11 - c01 * c10)
    c1 = math.sqrt(0.5 * (frob + math.sqrt(max(frob * frob - 4.0 * det_c * det_c, 0.0))))
    c2 = det_c / c1 if c1 > 0.0 else 0.0
    return det_w / max(1.0 - c2, 2.2250738585072014e-308)  # the smallest normal double


#: Frequencies swept side by side in the shooting kernels: enough to hide the latency of one
#: frequency's chain of dependent operations, few enough for the scratch planes of both sides
#: (N × 11 × 2 × block doubles, 0.7 MB at 400 stations) to stay in cache.
_BLOCK = 16


@numba.njit(cache=True, error_model="numpy")
def _sweep_block(fields: FloatArray, mu: FloatArray, iota: FloatArray, s: FloatArray,
                 from_nose: bool, q: FloatArray, r: FloatArray) -> None:
    """Gram–Schmidt shooting of the free-end 2-plane for a few s̃ side by side into Q (N, 4, 2, B)
    and R (N, 3, B) (the numpy formulation is ``TransferModel._sweep``).

    From the nose ``fields`` are F_j and the plane starts as [e_y, e_ψ] at Z_1⁻; from the tail
    they are F_j⁻¹, the plane starts at Z_N⁺ and the point matrices are inverted by
    P(s)⁻¹ = P(−s). R holds (r00, r01, r11) of Z = Q R at each station, r00, r11 > 0.
    """
    n, m = mu.size, s.size
    z = np.zeros((8, m))  # column 0 then column 1 of the 4×2 basis, per frequency
    z[0] = 1.0
    z[5] = 1.0
    y0, v0, w0, u0, y1, v1, w1, u1 = z[0], z[1], z[2], z[3], z[4], z[5], z[6], z[7]
    for step in range(n):
        j = step if from_nose else n - 1 - step
        if from_nose:
            station = j
            f = fields[j - 1] if j else fields[0]
        else:
            station = j + 1
            f = fields[j] if j < n - 1 else fields[0]
        propagate = j > 0 if from_nose else j < n - 1
        f00, f01, f02, f03 = f[0, 0], f[0, 1], f[0, 2], f[0, 3]
        f10, f11, f12, f13 = f[1, 0], f[1, 1], f[1, 2], f[1, 3]
        f20, f21, f22, f23 = f[2, 0], f[2, 1], f[2, 2], f[2, 3]
        f30, f31, f32, f33 = f[3, 0], f[3, 1], f[3, 2], f[3, 3]
        mj = mu[station] if propagate or from_nose else 0.0
        ij = iota[station] if propagate or from_nose else 0.0
        for k in range(m):
            a0, b0, c0, e0 = y0[k], v0[k], w0[k], u0[k]
            a1, b1, c1, e1 = y1[k], v1[k], w1[k], u1[k]
            if from_nose:
                if propagate:
                    a0, b0, c0, e0 = (f00 * a0 + f01 * b0 + f02 * c0 + f03 * e0,
                                      f10 * a0 + f11 * b0 + f12 * c0 + f13 * e0,
                                      f20 * a0 + f21 * b0 + f22 * c0 + f23 * e0,
                                      f30 * a0 + f31 * b0 + f32 * c0 + f33 * e0)
                    a1, b1, c1, e1 = (f00 * a1 + f01 * b1 + f02 * c1 + f03 * e1,
                                      f10 * a1 + f11 * b1 + f12 * c1 + f13 * e1,
                                      f20 * a1 + f21 * b1 + f22 * c1 + f23 * e1,
                                      f30 * a1 + f31 * b1 + f32 * c1 + f33 * e1)
                ms, js = mj * s[k], ij * s[k]
                e0 += ms * a0
                c0 -= js * b0
                e1 += ms * a1
                c1 -= js * b1
            elif propagate:
                ms, js = mj * s[k], ij * s[k]
                e0 -= ms * a0
                c0 += js * b0
                e1 -= ms * a1
                c1 += js * b1
                a0, b0, c0, e0 = (f00 * a0 + f01 * b0 + f02 * c0 + f03 * e0,
                                  f10 * a0 + f11 * b0 + f12 * c0 + f13 * e0,
                                  f20 * a0 + f21 * b0 + f22 * c0 + f23 * e0,
                                  f30 * a0 + f31 * b0 + f32 * c0 + f33 * e0)
                a1, b1, c1, e1 = (f00 * a1 + f01 * b1 + f02 * c1 + f03 * e1,
                                  f10 * a1 + f11 * b1 + f12 * c1 + f13 * e1,
                                  f20 * a1 + f21 * b1 + f22 * c1 + f23 * e1,
                                  f30 * a1 + f31 * b1 + f32 * c1 + f33 * e1)
            # One division per column (not four: division throughput bounds this loop); the
            # result differs from dividing each entry by at most an ulp.
            r00 = math.sqrt(a0 * a0 + b0 * b0 + c0 * c0 + e0 * e0)
            inv = 1.0 / r00
            a0, b0, c0, e0 = a0 * inv, b0 * inv, c0 * inv, e0 * inv
            r01 = a0 * a1 + b0 * b1 + c0 * c1 + e0 * e1
            a1, b1, c1, e1 = a1 - r01 * a0, b1 - r01 * b0, c1 - r01 * c0, e1 - r01 * e0
            r11 = math.sqrt(a1 * a1 + b1 * b1 + c1 * c1 + e1 * e1)
            inv = 1.0 / r11
            a1, b1, c1, e1 = a1 * inv, b1 * inv, c1 * inv, e1 * inv
            y0[k], v0[k], w0[k], u0[k] = a0, b0, c0, e0
            y1[k], v1[k], w1[k], u1[k] = a1, b1, c1, e1
            q[j, 0, 0, k], q[j, 1, 0, k], q[j, 2, 0, k], q[j, 3, 0, k] = a0, b0, c0, e0
            q[j, 0, 1, k], q[j, 1, 1, k], q[j, 2, 1, k], q[j, 3, 1, k] = a1, b1, c1, e1
            r[j, 0, k], r[j, 1, k], r[j, 2, k] = r00, r01, r11


@numba.njit(cache=True, error_model="numpy")
def _usable(q: FloatArray, r: FloatArray, k: int) -> bool:
    """Frequency k's basis entries all finite and both triangular diagonals positive."""
    for j in range(q.shape[0]):
        if not (r[j, 0, k] > 0.0 and r[j, 2, k] > 0.0):
            return False
        for i in range(4):
            if not (math.isfinite(q[j, i, 0, k]) and math.isfinite(q[j, i, 1, k])):
                return False
    return True


@numba.njit(cache=True, error_model="numpy")
def shooting_meet(fields: FloatArray, inverse: FloatArray, mu: FloatArray, iota: FloatArray,
                  s: FloatArray) -> tuple[NDArray[np.int64], FloatArray, NDArray[np.bool_]]:
    """Per s̃: the best meeting station of the two sweeps, W = [Q_nose, Q_tail] there (K, 4, 4)
    and whether both sweeps stayed usable (finite, independent columns).

    W has singular values √(1 ± c_i), c_i those of C = Q_noseᵀ Q_tail; the null vector is
    accurate to about σ₄/σ₃. σ₄ follows from |det W| (the Laplace expansion in the Plücker
    coordinates of the two planes), σ₃² = 1 − c₂: the station minimising |det W| / σ₃² is
    taken (the first one on a tie).

    A block of frequencies is swept at a time in cache-sized scratch; :func:`shooting_states`
    sweeps again rather than keep two (N, 4, 2, K) planes in memory, whose traffic costs more.
    """
    n, m = mu.size, s.size
    station = np.zeros(m, dtype=np.int64)
    block = np.empty((m, 4, 4))
    usable = np.empty(m, dtype=np.bool_)
    qn, qt = np.empty((n, 4, 2, _BLOCK)), np.empty((n, 4, 2, _BLOCK))
    rn, rt = np.empty((n, 3, _BLOCK)), np.empty((n, 3, _BLOCK))
    best = np.zeros(_BLOCK, dtype=np.int64)
    best_value = np.empty(_BLOCK)
    for start in range(0, m, _BLOCK):
        stop = min(start + _BLOCK, m)
        sb = s[start:stop]
        width = stop - start
        _sweep_block(fields, mu, iota, sb, True, qn, rn)
        _sweep_block(inverse, mu, iota, sb, False, qt, rt)
        for k in range(width):
            usable[start + k] = _usable(qn, rn, k) and _usable(qt, rt, k)
            best_value[k] = np.inf
            best[k] = 0
        for j in range(n):
            for k in range(width):
                value = _meeting_value(qn[j], qt[j], k)
                if value < best_value[k]:
                    best[k], best_value[k] = j, value
        for k in range(width):
            station[start + k] = best[k]
            for i in range(4):
                block[start + k, i, 0] = qn[best[k], i, 0, k]
                block[start + k, i, 1] = qn[best[k], i, 1, k]
                block[start + k, i, 2] = qt[best[k], i, 0, k]
                block[start + k, i, 3] = qt[best[k], i, 1, k]
    return station, block, usable


@numba.njit(cache=True, error_model="numpy")
def shooting_states(fields: FloatArray, inverse: FloatArray, mu: FloatArray, iota: FloatArray,
                    s: FloatArray, station: NDArray[np.int64], a_meet: FloatArray,
                    b_meet: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mode states (K, 4, N), dimensionless, scaled so the largest station scale is 1, and the
    log of the scale divided out (K,).

    Nose side, stations j ≤ meet: a_{j−1} = R_j⁻¹ a_j from a_meet; tail side, stations j > meet:
    b_{j+1} = R_j⁻¹ b_j from b_meet (the factor taken at j). The coefficients are renormalised
    at every station with the factor kept in log form, so no station overflows.
    """
    n, m = mu.size, s.size
    states = np.empty((m, 4, n))
    log_max = np.empty(m)
    qn, qt = np.empty((n, 4, 2, _BLOCK)), np.empty((n, 4, 2, _BLOCK))
    rn, rt = np.empty((n, 3, _BLOCK)), np.empty((n, 3, _BLOCK))
    logs = np.empty((n, _BLOCK))
    a0, a1, log_a = np.empty(_BLOCK), np.empty(_BLOCK), np.empty(_BLOCK)
    b0, b1, log_b = np.empty(_BLOCK), np.empty(_BLOCK), np.empty(_BLOCK)
    for start in range(0, m, _BLOCK):
        stop = min(start + _BLOCK, m)
        sb = s[start:stop]
        _sweep_block(fields, mu, iota, sb, True, qn, rn)
        _sweep_block(inverse, mu, iota, sb, False, qt, rt)
        width = stop - start
        # Both sides across the block at once (each frequency's chain of divisions is serial):
        # a frequency joins its nose-side recursion at its meeting station.
        for k in range(width):
            a0[k], a1[k], log_a[k] = 0.0, 0.0, 0.0
            b0[k], b1[k], log_b[k] = b_meet[0, start + k], b_meet[1, start + k], 0.0
        for j in range(n - 1, -1, -1):
            for k in range(width):
                kk = start + k
                meet = station[kk]
                if j > meet:
                    continue
                if j == meet:
                    a0[k], a1[k], log_a[k] = a_meet[0, kk], a_meet[1, kk], 0.0
                for r in range(4):
                    states[kk, r, j] = qn[j, r, 0, k] * a0[k] + qn[j, r, 1, k] * a1[k]
                logs[j, k] = log_a[k]
                if j:
                    c1 = a1[k] / rn[j, 2, k]
                    c0 = (a0[k] - rn[j, 1, k] * c1) / rn[j, 0, k]
                    norm = math.sqrt(c0 * c0 + c1 * c1)
                    if norm == 0.0:
                        norm = 1.0
                    a0[k], a1[k] = c0 / norm, c1 / norm
                    log_a[k] += math.log(norm)
        for j in range(1, n):
            for k in range(width):
                kk = start + k
                if j <= station[kk]:
                    continue
                c1 = b1[k] / rt[j - 1, 2, k]
                c0 = (b0[k] - rt[j - 1, 1, k] * c1) / rt[j - 1, 0, k]
                norm = math.sqrt(c0 * c0 + c1 * c1)
                if norm == 0.0:
                    norm = 1.0
                b0[k], b1[k] = c0 / norm, c1 / norm
                log_b[k] += math.log(norm)
                for r in range(4):
                    states[kk, r, j] = qt[j, r, 0, k] * b0[k] + qt[j, r, 1, k] * b1[k]
                logs[j, k] = log_b[k]
        for k in range(width):
            kk = start + k
            top = logs[0, k]
            for j in range(1, n):
                top = max(top, logs[j, k])
            for j in range(n):
                scale = math.exp(logs[j, k] - top)
                for r in range(4):
                    states[kk, r, j] *= scale
            log_max[kk] = top
    return states, log_max
