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

    Renormalised every 4 steps; a frequency whose result overflowed anyway (extreme growth per
    step) is redone renormalising at every station.
    """
    value = np.empty(s.size)
    slope = np.empty(s.size)
    for k in range(s.size):
        v, sl = _plucker_once(g, mu, iota, s[k], derivative, 4)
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
    """Sylvester inertia count at each s̃; an exactly singular pivot is nudged to the smallest
    normal number (as in a Sturm sequence) by redoing that frequency."""
    tiny = np.finfo(np.float64).tiny
    out = np.empty(s.size, dtype=np.int64)
    for k in range(s.size):
        negatives, clean = _count_once(base, mass, schur, s[k], 0.0)
        if not clean:
            negatives, clean = _count_once(base, mass, schur, s[k], tiny)
        out[k] = negatives
    return out


@numba.njit(cache=True, error_model="numpy")
def orthonormal_sweep(fields: FloatArray, mu: FloatArray, iota: FloatArray, s: FloatArray,
                      from_nose: bool) -> tuple[FloatArray, FloatArray]:
    """Gram–Schmidt shooting of the free-end 2-plane: Q (N, 4, 2, K) and R (N, 3, K).

    From the nose ``fields`` are F_j; from the tail they are F_j⁻¹ and the point matrices are
    inverted by P(s)⁻¹ = P(−s). Stations outer, frequencies inner: the output is written in
    the order it is laid out.
    """
    n, m = mu.size, s.size
    q_all = np.empty((n, 4, 2, m))
    r_all = np.empty((n, 3, m))
    z = np.zeros((m, 8))  # per frequency: column 0 then column 1 of the 4×2 plane basis
    z[:, 0] = 1.0
    z[:, 5] = 1.0
    for step in range(n):
        j = step if from_nose else n - 1 - step
        for k in range(m):
            y0, v0, w0, u0 = z[k, 0], z[k, 1], z[k, 2], z[k, 3]
            y1, v1, w1, u1 = z[k, 4], z[k, 5], z[k, 6], z[k, 7]
            if from_nose:
                if j:
                    f = fields[j - 1]
                    y0, v0, w0, u0 = (
                        f[0, 0] * y0 + f[0, 1] * v0 + f[0, 2] * w0 + f[0, 3] * u0,
                        f[1, 0] * y0 + f[1, 1] * v0 + f[1, 2] * w0 + f[1, 3] * u0,
                        f[2, 0] * y0 + f[2, 1] * v0 + f[2, 2] * w0 + f[2, 3] * u0,
                        f[3, 0] * y0 + f[3, 1] * v0 + f[3, 2] * w0 + f[3, 3] * u0)
                    y1, v1, w1, u1 = (
                        f[0, 0] * y1 + f[0, 1] * v1 + f[0, 2] * w1 + f[0, 3] * u1,
                        f[1, 0] * y1 + f[1, 1] * v1 + f[1, 2] * w1 + f[1, 3] * u1,
                        f[2, 0] * y1 + f[2, 1] * v1 + f[2, 2] * w1 + f[2, 3] * u1,
                        f[3, 0] * y1 + f[3, 1] * v1 + f[3, 2] * w1 + f[3, 3] * u1)
                ms, js = mu[j] * s[k], iota[j] * s[k]
                u0 += ms * y0
                w0 -= js * v0
                u1 += ms * y1
                w1 -= js * v1
            elif j < n - 1:
                ms, js = mu[j + 1] * s[k], iota[j + 1] * s[k]
                u0 -= ms * y0
                w0 += js * v0
                u1 -= ms * y1
                w1 += js * v1
                f = fields[j]
                y0, v0, w0, u0 = (
                    f[0, 0] * y0 + f[0, 1] * v0 + f[0, 2] * w0 + f[0, 3] * u0,
                    f[1, 0] * y0 + f[1, 1] * v0 + f[1, 2] * w0 + f[1, 3] * u0,
                    f[2, 0] * y0 + f[2, 1] * v0 + f[2, 2] * w0 + f[2, 3] * u0,
                    f[3, 0] * y0 + f[3, 1] * v0 + f[3, 2] * w0 + f[3, 3] * u0)
                y1, v1, w1, u1 = (
                    f[0, 0] * y1 + f[0, 1] * v1 + f[0, 2] * w1 + f[0, 3] * u1,
                    f[1, 0] * y1 + f[1, 1] * v1 + f[1, 2] * w1 + f[1, 3] * u1,
                    f[2, 0] * y1 + f[2, 1] * v1 + f[2, 2] * w1 + f[2, 3] * u1,
                    f[3, 0] * y1 + f[3, 1] * v1 + f[3, 2] * w1 + f[3, 3] * u1)
            # Gram–Schmidt of the two columns: Z = Q R with r00, r11 > 0.
            r00 = math.sqrt(y0 * y0 + v0 * v0 + w0 * w0 + u0 * u0)
            y0, v0, w0, u0 = y0 / r00, v0 / r00, w0 / r00, u0 / r00
            r01 = y0 * y1 + v0 * v1 + w0 * w1 + u0 * u1
            y1, v1, w1, u1 = y1 - r01 * y0, v1 - r01 * v0, w1 - r01 * w0, u1 - r01 * u0
            r11 = math.sqrt(y1 * y1 + v1 * v1 + w1 * w1 + u1 * u1)
            y1, v1, w1, u1 = y1 / r11, v1 / r11, w1 / r11, u1 / r11
            z[k, 0], z[k, 1], z[k, 2], z[k, 3] = y0, v0, w0, u0
            z[k, 4], z[k, 5], z[k, 6], z[k, 7] = y1, v1, w1, u1
            q_all[j, 0, 0, k], q_all[j, 1, 0, k], q_all[j, 2, 0, k], q_all[j, 3, 0, k] = (
                y0, v0, w0, u0)
            q_all[j, 0, 1, k], q_all[j, 1, 1, k], q_all[j, 2, 1, k], q_all[j, 3, 1, k] = (
                y1, v1, w1, u1)
            r_all[j, 0, k], r_all[j, 1, k], r_all[j, 2, k] = r00, r01, r11
    return q_all, r_all


@numba.njit(cache=True, error_model="numpy")
def back_substitute(q_nose: FloatArray, r_nose: FloatArray, q_tail: FloatArray,
                    r_tail: FloatArray, station: NDArray[np.int64], a_meet: FloatArray,
                    b_meet: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The mode's states from each side of its meeting station, with their log scales.

    Nose side, stations j ≤ meet: a_{j−1} = R_j⁻¹ a_j; tail side, stations j > meet:
    b_{j+1} = R_j⁻¹ b_j. Each side's coefficients are zero before its meeting station is reached,
    renormalised at every station with the factor kept in log form (no overflow).
    Returns nose states, tail states (N, 4, K) and their logs (N, K). Stations outer,
    frequencies inner, in the arrays' memory order.
    """
    n, m = q_nose.shape[0], station.size
    nose_states = np.empty((n, 4, m))
    tail_states = np.empty((n, 4, m))
    nose_log = np.empty((n, m))
    tail_log = np.empty((n, m))
    a0 = np.zeros(m)
    a1 = np.zeros(m)
    log_a = np.zeros(m)
    for j in range(n - 1, -1, -1):
        for k in range(m):
            if station[k] == j:
                a0[k], a1[k], log_a[k] = a_meet[0, k], a_meet[1, k], 0.0
            for r in range(4):
                nose_states[j, r, k] = q_nose[j, r, 0, k] * a0[k] + q_nose[j, r, 1, k] * a1[k]
            nose_log[j, k] = log_a[k]
            if j:
                c1 = a1[k] / r_nose[j, 2, k]
                c0 = (a0[k] - r_nose[j, 1, k] * c1) / r_nose[j, 0, k]
                norm = math.sqrt(c0 * c0 + c1 * c1)
                if norm == 0.0:
                    norm = 1.0
                a0[k], a1[k] = c0 / norm, c1 / norm
                log_a[k] += math.log(norm)
    b0 = np.zeros(m)
    b1 = np.zeros(m)
    log_b = np.zeros(m)
    for j in range(n):
        for k in range(m):
            if j:
                c1 = b1[k] / r_tail[j - 1, 2, k]
                c0 = (b0[k] - r_tail[j - 1, 1, k] * c1) / r_tail[j - 1, 0, k]
                norm = math.sqrt(c0 * c0 + c1 * c1)
                if norm == 0.0:
                    norm = 1.0
                b0[k], b1[k] = c0 / norm, c1 / norm
                log_b[k] += math.log(norm)
            for r in range(4):
                tail_states[j, r, k] = q_tail[j, r, 0, k] * b0[k] + q_tail[j, r, 1, k] * b1[k]
            tail_log[j, k] = log_b[k]
            if station[k] == j:
                b0[k], b1[k], log_b[k] = b_meet[0, k], b_meet[1, k], 0.0
    return nose_states, tail_states, nose_log, tail_log


@numba.njit(cache=True, error_model="numpy")
def meeting_station(q_nose: FloatArray, q_tail: FloatArray) -> NDArray[np.int64]:
    """Per frequency, the station where the nose and tail planes (N, 4, 2, K) meet best.

    W = [Q_nose, Q_tail] has singular values √(1 ± c_i), c_i those of C = Q_noseᵀ Q_tail; the
    null vector is accurate to about σ₄/σ₃. σ₄ follows from |det W| (the Laplace expansion in
    the Plücker coordinates of the two planes), σ₃² = 1 − c₂: the station minimising
    |det W| / σ₃² is taken (the first one on a tie).
    """
    n, m = q_nose.shape[0], q_nose.shape[3]
    tiny = np.finfo(np.float64).tiny
    best = np.zeros(m, dtype=np.int64)
    best_value = np.full(m, np.inf)
    pn = np.empty(6)
    pt = np.empty(6)
    for j in range(n):
        for k in range(m):
            a = q_nose[j, :, :, k]
            b = q_tail[j, :, :, k]
            idx = 0
            for i in range(3):
                for kk in range(i + 1, 4):
                    pn[idx] = a[i, 0] * a[kk, 1] - a[kk, 0] * a[i, 1]
                    pt[idx] = b[i, 0] * b[kk, 1] - b[kk, 0] * b[i, 1]
                    idx += 1
            det_w = abs(pn[0] * pt[5] - pn[1] * pt[4] + pn[2] * pt[3] + pn[3] * pt[2]
                        - pn[4] * pt[1] + pn[5] * pt[0])
            c00 = c01 = c10 = c11 = 0.0
            for r in range(4):
                c00 += a[r, 0] * b[r, 0]
                c01 += a[r, 0] * b[r, 1]
                c10 += a[r, 1] * b[r, 0]
                c11 += a[r, 1] * b[r, 1]
            frob = c00 * c00 + c01 * c01 + c10 * c10 + c11 * c11
            det_c = abs(c00 * c11 - c01 * c10)
            c1 = math.sqrt(0.5 * (frob + math.sqrt(max(frob * frob - 4.0 * det_c * det_c, 0.0))))
            c2 = det_c / c1 if c1 > 0.0 else 0.0
            value = det_w / max(1.0 - c2, tiny)
            if value < best_value[k]:
                best_value[k] = value
                best[k] = j
    return best
