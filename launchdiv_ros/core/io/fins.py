"""The mass of a trapezoidal fin set along the axis, for the lumping (core/io/lumping.py).

A fin is a flat plate of ``thickness`` t and density ρ. At axial position x its planform spans
the heights y (from the root, 0 … span) where the leading edge is fore of x and the trailing
edge aft of it, an interval [y_lo(x), y_hi(x)] since both edges are straight. So the fin set's
line density is μ(x) = N ρ t (y_hi − y_lo), and its section inertia about the pitch axis
Σ_k cos²θ_k ρ t ∫ (r_b + y)² dy (fin k at roll θ_k from the pitch plane's +z, r_b the body
radius at the root): a fin in the pitch plane swings its whole mass about the pitch axis, one
at 90° none of it. Units: m, kg, kg/m³, deg.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.io.airframe import FinSpec
from launchdiv_ros.core.io.lumping import Distributed, Piece, uniform

FloatArray = NDArray[np.float64]


def pitch_share(spec: FinSpec) -> float:
    """Σ_k cos²θ_k over the fins (N/2 for N ≥ 3 evenly spaced fins)."""
    return float(sum(math.cos(math.radians(spec.roll_deg + 360.0 * k / spec.count)) ** 2
                     for k in range(spec.count)))


def planform_interval(spec: FinSpec, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(y_lo, y_hi), m from the root, of the planform at axial positions x (m); y_hi ≤ y_lo
    where the fin is not."""
    xs = np.asarray(x, dtype=float) - spec.root_leading_edge_x
    s, c_r = spec.span, spec.root_chord
    lo = np.zeros_like(xs)
    hi = np.full_like(xs, s)
    # leading edge x_le(y) = sweep·y/s must be ≤ x
    k = spec.sweep_length / s
    if k > 0.0:
        hi = np.minimum(hi, xs / k)
    elif k < 0.0:
        lo = np.maximum(lo, xs / k)
    else:
        hi = np.where(xs >= 0.0, hi, -np.inf)
    # trailing edge x_te(y) = c_r + (sweep + c_t − c_r)·y/s must be ≥ x
    m = (spec.sweep_length + spec.tip_chord - c_r) / s
    if m > 0.0:
        lo = np.maximum(lo, (xs - c_r) / m)
    elif m < 0.0:
        hi = np.minimum(hi, (xs - c_r) / m)
    else:
        hi = np.where(xs <= c_r, hi, -np.inf)
    return lo, hi


def fin_pieces(spec: FinSpec, density: float, body_radius: float, *,
               tab: tuple[float, float, float] | None = None, fillet_radius: float = 0.0,
               fillet_density: float = 0.0) -> list[Piece]:
    """The fin set's mass pieces: the planform (see the module docstring), the tabs inside the
    body (``tab`` = fore end, length, height, m) and the root fillets (two of radius
    ``fillet_radius`` m per fin, cross-section 2 r²(1 − π/4), along the root chord)."""
    rho_t = density * spec.thickness
    share = pitch_share(spec)
    r_b = body_radius

    def mu(x: FloatArray) -> FloatArray:
        lo, hi = planform_interval(spec, x)
        return spec.count * rho_t * np.maximum(hi - lo, 0.0)

    def inertia(x: FloatArray) -> FloatArray:
        lo, hi = planform_interval(spec, x)
        top = np.maximum(hi, lo)
        return share * rho_t * ((r_b + top) ** 3 - (r_b + lo) ** 3) / 3.0

    a = spec.root_leading_edge_x
    ends = (a, a + spec.root_chord, a + spec.sweep_length,
            a + spec.sweep_length + spec.tip_chord)
    pieces: list[Piece] = [Distributed(spec.name, min(ends), max(ends), mu, inertia,
                                       tuple(sorted(set(ends))))]
    if tab is not None:
        start, length, height = tab
        per_length = spec.count * rho_t * height
        inner = max(r_b - height, 0.0)
        pieces.append(uniform(f"{spec.name} (tabs)", start, length, per_length,
                              share * rho_t * (r_b**3 - inner**3) / 3.0))
    if fillet_radius > 0.0 and fillet_density > 0.0:
        area = 2.0 * fillet_radius**2 * (1.0 - math.pi / 4.0)
        per_fin = fillet_density * area
        pieces.append(uniform(f"{spec.name} (fillets)", a, spec.root_chord,
                              spec.count * per_fin, share * per_fin * r_b * r_b))
    return pieces
