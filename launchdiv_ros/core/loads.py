"""Station load slopes: the hand-over from the aerodynamics to the structure.

The panel solution is linear in incidence, so each structural station j carries a normal-force
slope and a pitching-moment slope (docs/conventions.md §3). At run time, for a local incidence α_j
(rad)
and λ = q∞·A_ref (N):

    F_j = λ · C_Nα,j · α_j          (N, positive up, +y)
    M_j = λ · d_ref · C_mα,j · α_j   (N·m, positive nose-up, about x_j)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def frozen_array(values: object) -> FloatArray:
    """A read-only float64 copy of ``values``: the core's results are immutable."""
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class StationLoads:
    """Per-station aerodynamic load slopes, per radian of local incidence.

    Attributes:
        stations_x: station positions x_j from the nose tip, m (strictly increasing).
        cn_alpha: C_Nα,j, normal-force slope of station j's segment, per rad, on λ = q∞·A_ref.
            The segments sum to the vehicle's C_Nα.
        cm_alpha: C_mα,j, pitching-moment slope of the segment's load about x_j, per rad, on
            λ·d_ref; nose-up positive.
        reference_area: A_ref, m².
        reference_length: d_ref, m (the reference diameter).
        mach: free-stream Mach number the slopes were computed at.
        segment_edges: ξ_0 … ξ_N, the segment boundaries (midpoints between stations, the nose
            tip and the vehicle length), m.
    """

    stations_x: FloatArray
    cn_alpha: FloatArray
    cm_alpha: FloatArray
    reference_area: float
    reference_length: float
    mach: float = 0.0
    segment_edges: FloatArray = field(default_factory=lambda: frozen_array([]))

    def __post_init__(self) -> None:
        for name in ("stations_x", "cn_alpha", "cm_alpha", "segment_edges"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        n = self.stations_x.size
        if self.cn_alpha.shape != (n,) or self.cm_alpha.shape != (n,):
            raise ValueError("cn_alpha and cm_alpha need one value per station")

    @property
    def total_cn_alpha(self) -> float:
        """Vehicle normal-force slope C_Nα, per rad (sum of the segments)."""
        return float(np.sum(self.cn_alpha))

    @property
    def cm_alpha_nose(self) -> float:
        """Vehicle pitching-moment slope about the nose tip, per rad on λ·d_ref, nose-up +.

        A segment's force at x_j acts aft of the nose, so it adds −x_j·C_Nα,j/d_ref.
        """
        d = self.reference_length
        return float(np.sum(self.cm_alpha - self.stations_x * self.cn_alpha / d))

    @property
    def x_cp(self) -> float:
        """Centre of pressure from the nose tip, m: −C_mα,nose·d_ref / C_Nα."""
        return float(-self.cm_alpha_nose * self.reference_length / self.total_cn_alpha)

    def forces(self, lambda_N: float, local_incidence: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Station forces F_j (N, +y up) and moments M_j (N·m, nose-up +) at λ (N)."""
        alpha = np.asarray(local_incidence, dtype=float)
        force = lambda_N * self.cn_alpha * alpha
        moment = lambda_N * self.reference_length * self.cm_alpha * alpha
        return force, moment


#: How the modal loads see the deformed vehicle: ``strip``, the paper's station loads (each
#: station's slopes times its own local incidence), or ``panel``, the panel solution of the
#: deformed shape's normal wash (core.aero.coupling). The first is the default.
AERO_COUPLINGS: tuple[str, ...] = ("strip", "panel")


@dataclass(frozen=True, eq=False)
class ModalAeroMatrices:
    """The generalised aerodynamic matrices of a modal basis, per unit λ = q∞·A_ref (N).

    With the local incidence α(x) = α0 − ψ(x) − ẏ(x)/U∞ of the deformed, moving vehicle the
    modal loads are Q = λ (b α0 − A q − (H/U∞) q̇) (docs/method.md §8; the gust forcing b is
    the strip model's G·1 in both couplings: a uniform incidence deforms nothing). Each column is
    generalised force (the station forces and moments of docs/conventions.md §3 worked through
    the modes: Q_k = Σ_j (F_j y_jk − M_j ψ_jk)) of one incidence distribution along the body:

    Attributes:
        stations_x: x_j of the basis, m (N,).
        stiffness: A (K, K), kg⁻¹·m⁻¹ per N of λ (λA in s⁻²): column l is the incidence
            ψ_l(x), mode l's slope per unit modal coordinate.
        plunge: H (K, K), kg⁻¹ per N of λ: column l is the incidence y_l(x), mode l's
            deflection; the aerodynamic damping is C = H/U∞.
        coupling: "strip" (each station's slopes times the incidence at the station) or
            "panel" (the panel solution of the distribution, core.aero.coupling).
    """

    stations_x: FloatArray
    stiffness: FloatArray
    plunge: FloatArray
    coupling: str = "strip"

    def __post_init__(self) -> None:
        for name in ("stations_x", "stiffness", "plunge"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        k = self.stiffness.shape[0] if self.stiffness.ndim == 2 else -1
        if self.stiffness.shape != (k, k) or self.plunge.shape != (k, k):
            raise ValueError("stiffness and plunge must be square (modes, modes) and alike")
        if self.coupling not in AERO_COUPLINGS:
            raise ValueError(f"coupling = {self.coupling!r}: must be one of "
                             f"{', '.join(AERO_COUPLINGS)}")

    @property
    def mode_count(self) -> int:
        return int(self.stiffness.shape[0])


def generalised_forces(deflection: FloatArray, slope: FloatArray, normal: FloatArray,
                       moment: FloatArray, reference_length: float) -> FloatArray:
    """Σ_j (n_j y_jk − d_ref m_j ψ_jk) for station load columns: ``normal`` (N, L) the normal
    force per λ (up +), ``moment`` (N, L) the nose-up moment about x_j per λ·d_ref, of L load
    cases; ``deflection``, ``slope`` (K, N) the modes at the stations. Returns (K, L)."""
    return (np.asarray(deflection) @ np.asarray(normal)
            - reference_length * np.asarray(slope) @ np.asarray(moment))


def strip_matrices(deflection: FloatArray, slope: FloatArray, loads: StationLoads
                   ) -> ModalAeroMatrices:
    """The paper's strip coupling: the station slopes C_Nα,j, C_mα,j times the incidence at
    each station, A = G ψᵀ, H = G yᵀ with G_kj = C_Nα,j y_jk − d_ref C_mα,j ψ_jk (the gust
    forcing is G·1). ``deflection``, ``slope``: the modes at the stations (K, N)."""
    y, psi = np.asarray(deflection, dtype=float), np.asarray(slope, dtype=float)
    d = loads.reference_length
    load_shape = y * loads.cn_alpha[None, :] - d * psi * loads.cm_alpha[None, :]
    return ModalAeroMatrices(stations_x=loads.stations_x, stiffness=load_shape @ psi.T,
                             plunge=load_shape @ y.T, coupling="strip")
