"""The speed of sound of the U.S. Standard Atmosphere 1976 (the ISO 2533 standard atmosphere
below 86 km), for the flight speed U∞ = M·a of the aerodynamic damping when a trajectory gives
no speed of its own.

Temperatures are linear in the geopotential altitude H = r0·z/(r0 + z) (r0 = 6,356,766 m) on
seven layers from 0 to 84.852 km geopotential (86 km geometric); above it the temperature is
held at that value, 186.95 K (a sounding rocket above 86 km flies in air too thin for any
aerodynamic load to matter). a = √(γ R T), γ = 1.4, R = 287.053 J/(kg·K). Below sea level the
lowest layer's lapse rate is extended. Altitudes in m, temperatures in K, speeds in m/s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

GAMMA = 1.4
GAS_CONSTANT_J_KG_K = 287.053
EARTH_RADIUS_M = 6_356_766.0
# (base geopotential altitude m, base temperature K, lapse rate K/m) of the 1976 layers.
_LAYERS = ((0.0, 288.15, -0.0065), (11_000.0, 216.65, 0.0), (20_000.0, 216.65, 0.001),
           (32_000.0, 228.65, 0.0028), (47_000.0, 270.65, 0.0), (51_000.0, 270.65, -0.0028),
           (71_000.0, 214.65, -0.002))
_TOP_GEOPOTENTIAL_M = 84_852.0


def temperature(altitude_m: ArrayLike) -> FloatArray:
    """Air temperature (K) at geometric altitude(s) above mean sea level (m)."""
    z = np.asarray(altitude_m, dtype=float)
    h = np.minimum(EARTH_RADIUS_M * z / (EARTH_RADIUS_M + z), _TOP_GEOPOTENTIAL_M)
    result = np.empty_like(h)
    bases = np.array([layer[0] for layer in _LAYERS])
    index = np.clip(np.searchsorted(bases, h, side="right") - 1, 0, len(_LAYERS) - 1)
    for k, (base, t0, lapse) in enumerate(_LAYERS):
        where = index == k
        result[where] = t0 + lapse * (h[where] - base)
    return result


def speed_of_sound(altitude_m: ArrayLike) -> FloatArray:
    """a = √(γ R T(z)), m/s, at geometric altitude(s) above mean sea level (m): 340.294 m/s at
    sea level, 295.07 m/s from 11 to 20 km."""
    return np.sqrt(GAMMA * GAS_CONSTANT_J_KG_K * temperature(altitude_m))
