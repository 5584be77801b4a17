"""Closed thin-wing panel meshes (rectangular and delta planforms), isolated, for validation.

Axes as in :mod:`launchdiv_ros.core.aero.mesh`: x aft from the apex / leading edge, y starboard,
z up (m); the wing lies in the x–y plane, lift is +z, and it is symmetric about y = 0 (the
pitch plane). The section is a biconvex parabolic arc of thickness ratio ``thickness_ratio``
(sharp leading and trailing edges): half-thickness h = 2τ (x − x_le)(x_te − x)/c. The rows of
nodes are at constant x (the marching direction of the supersonic solver) and the spanwise nodes
at uniform fractions η of the local semispan, with one at η = 0 so no panel
straddles the pitch plane. Every trailing-edge segment sheds a wake (upper side +z).

- ``rectangular``: chord c, semispan s; the thickness also tapers as √(1 − (y/s)²) so the tips
  close without a cap (a sharp side edge; the lifting problem does not see the thickness to
  first order);
- ``delta``: root chord c, semi-apex angle ε (leading edge y = x tan ε, unswept trailing edge at
  x = c), semispan s = c tan ε, aspect ratio A = 4 tan ε.
"""

from __future__ import annotations

import math

import numpy as np

from launchdiv_ros.core.aero.mesh import PanelMesh, _Builder, cosine_nodes, tip_collocation
from launchdiv_ros.core.errors import MeshError

PLANFORMS = ("rectangular", "delta")


def thin_wing_mesh(planform: str, chord: float, *, semispan: float | None = None,
                   semi_apex_angle_rad: float | None = None, thickness_ratio: float = 0.01,
                   chordwise: int = 12, spanwise: int = 16,
                   spanwise_spacing: str = "cosine") -> PanelMesh:
    """A closed thin wing: ``planform`` one of PLANFORMS, ``chord`` (root) chord in m,
    ``semispan`` (m, rectangular) or ``semi_apex_angle_rad`` (delta), ``chordwise`` intervals
    (uniform rows in x), ``spanwise`` intervals across the whole span (even; cosine-clustered
    at the tips / leading edges). Raises MeshError for a degenerate request."""
    if planform not in PLANFORMS:
        raise MeshError(f"planform = {planform!r}: must be one of {', '.join(PLANFORMS)}")
    if not (chord > 0.0 and 0.0 < thickness_ratio < 0.2 and chordwise >= 2
            and spanwise >= 2 and spanwise % 2 == 0):
        raise MeshError("thin wing: needs chord > 0, 0 < thickness_ratio < 0.2, chordwise ≥ 2 "
                        "and an even spanwise ≥ 2")
    if planform == "rectangular":
        if semispan is None or not semispan > 0.0:
            raise MeshError("rectangular wing: needs semispan > 0")
        x = chord * np.linspace(0.0, 1.0, chordwise + 1)
        half = np.full(x.size, float(semispan))
        span_scale = float(semispan)
    else:
        if semi_apex_angle_rad is None or not 0.0 < semi_apex_angle_rad < 0.5 * math.pi:
            raise MeshError("delta wing: needs 0 < semi_apex_angle_rad < π/2")
        x = chord * np.linspace(0.0, 1.0, chordwise + 1)
        half = x * math.tan(semi_apex_angle_rad)
        span_scale = chord * math.tan(semi_apex_angle_rad)
    # Cosine clustering resolves a subsonic leading edge's singular loading; a supersonic
    # leading edge's loading has no such edge, and uniform nodes converge faster there.
    if spanwise_spacing == "cosine":
        eta = 2.0 * cosine_nodes(spanwise) - 1.0  # symmetric, 0 in the middle
    elif spanwise_spacing == "uniform":
        eta = np.linspace(-1.0, 1.0, spanwise + 1)
    else:
        raise MeshError(f"spanwise_spacing = {spanwise_spacing!r}: must be cosine or uniform")
    y = half[:, None] * eta[None, :]
    if planform == "rectangular":
        x_le = np.zeros_like(y)
        taper = np.sqrt(np.clip(1.0 - (y / span_scale) ** 2, 0.0, None))
    else:
        x_le = np.abs(y) / math.tan(semi_apex_angle_rad)
        taper = np.ones_like(y)
    xx = np.broadcast_to(x[:, None], y.shape)
    local_chord = np.maximum(chord - x_le, 1e-300)
    h = 2.0 * thickness_ratio * np.clip(xx - x_le, 0.0, None) * np.clip(chord - xx, 0.0, None) \
        / local_chord * taper
    builder = _Builder()
    grids = (np.stack([xx, y, h], axis=-1), np.stack([xx, y, -h], axis=-1))
    upper = builder.add_points(grids[0])
    lower = builder.add_points(grids[1])
    k, j = np.meshgrid(np.arange(x.size - 1), np.arange(eta.size - 1), indexing="ij")
    # Both tips are free: each strip's condition at its midpoint in θ, η = −cos θ.
    angle = np.arccos(np.clip(-eta, -1.0, 1.0))
    up = builder.add_quads(np.stack([upper[k, j], upper[k + 1, j], upper[k + 1, j + 1],
                                     upper[k, j + 1]], axis=-1), 0,
                           tip_collocation(grids[0], k, j, angle))
    low = builder.add_quads(np.stack([lower[k, j], lower[k, j + 1], lower[k + 1, j + 1],
                                      lower[k + 1, j]], axis=-1), 0,
                            tip_collocation(grids[1], k, j, angle))
    te = x.size - 1
    for jj in range(eta.size - 1):
        builder.wakes.append((int(upper[te, jj]), int(upper[te, jj + 1]),
                              int(up[te - 1, jj]), int(low[te - 1, jj])))
    return builder.build(None)


def wing_area(planform: str, chord: float, *, semispan: float | None = None,
              semi_apex_angle_rad: float | None = None) -> float:
    """Planform area (m²) of the wing thin_wing_mesh builds with the same arguments."""
    if planform == "rectangular":
        return 2.0 * chord * float(semispan)
    return chord * chord * math.tan(float(semi_apex_angle_rad))
