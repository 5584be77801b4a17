"""Axisymmetric outline of the vehicle: radius r(x) along the axis from the nose tip.

x is measured from the nose tip (x = 0) aft, metres; r is the body radius, metres. The nose
shapes are the classical ones (base radius R, length L_n, 0 ≤ x ≤ L_n):

- cone: r = R·x/L_n
- tangent ogive: ρ = (R² + L_n²)/(2R), r = √(ρ² − (L_n − x)²) + R − ρ
- von Kármán (LD-Haack): θ = arccos(1 − 2x/L_n), r = R/√π · √(θ − sin 2θ / 2)
- ellipsoid: r = R·√(1 − (1 − x/L_n)²)

Sections are conical frustums (a cylinder when fore and aft diameters agree). An explicit
profile is interpolated linearly between its points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

NOSE_SHAPES = ("cone", "tangent_ogive", "von_karman", "ellipsoid")
BASE_KINDS = ("flat", "closed")


def nose_radius(shape: str, length: float, base_radius: float, x: ArrayLike) -> NDArray[np.float64]:
    """Radius (m) of a nose of the given shape at axial stations x (m from the tip)."""
    xs = np.clip(np.asarray(x, dtype=float), 0.0, length)
    R, L = base_radius, length
    if shape == "cone":
        return R * xs / L
    if shape == "tangent_ogive":
        rho = (R * R + L * L) / (2.0 * R)
        return np.sqrt(np.maximum(rho * rho - (L - xs) ** 2, 0.0)) + R - rho
    if shape == "von_karman":
        theta = np.arccos(np.clip(1.0 - 2.0 * xs / L, -1.0, 1.0))
        return R / np.sqrt(np.pi) * np.sqrt(np.maximum(theta - np.sin(2.0 * theta) / 2.0, 0.0))
    if shape == "ellipsoid":
        return R * np.sqrt(np.maximum(1.0 - (1.0 - xs / L) ** 2, 0.0))
    raise ValueError(f"unknown nose shape {shape!r}")


def nose_volume(shape: str, length: float, base_radius: float, samples: int = 4001) -> float:
    """Volume of the nose, m³ (Simpson quadrature of π r²; exact for the cone to round-off)."""
    from scipy.integrate import simpson

    x = np.linspace(0.0, length, samples)
    return float(simpson(np.pi * nose_radius(shape, length, base_radius, x) ** 2, x=x))
