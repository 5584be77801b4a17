"""Transfer matrix method (TMM) for the lumped free-free beam (docs/conventions.md §2).

Model: stations j = 1..N at x_j (m) carrying a lumped mass m_j (kg) and rotary inertia J_j
(kg·m², may be 0), joined by massless Euler–Bernoulli spans of rigidity EI_j (N·m²). State
Z = [y, ψ, M, V] (m, rad, N·m, N) with ψ = y', EI·y'' = M, M' = V. Harmonic motion at circular
frequency ω (rad/s); every matrix depends on ω only through s = ω² (rad²/s²).

Numerics, and why:

* The state is made dimensionless (y/L_ref, ψ, M·L_ref/EI_ref, V·L_ref²/EI_ref) so that the
  four components have comparable size at any frequency.
* The frequency determinant Δ(ω) = U₃₁U₄₂ − U₃₂U₄₁ is the (M, V) Plücker coordinate of the
  2-plane spanned by the two free-end start vectors. Propagating the six 2×2 minors with the
  second compound of each transfer matrix (the compound-matrix method) and renormalising them
  never overflows and never forms the cancelling difference of two huge products, so the
  scaled Δ keeps its sign and its roots for 400+ stations. dΔ/dω² is propagated alongside.
* Roots are isolated with an exact eigenvalue count (Sylvester inertia of the dynamic stiffness
  K − ω²M by a block LDLᵀ: the Wittrick–Williams count with J₀ = 0, since a massless span has
  no clamped–clamped natural frequencies), so two roots however close are never merged. Each
  count interval holding one root is refined on Δ by safeguarded Newton with Maehly deflation
  (the Ehrlich–Aberth correction: Newton inside the bracket, bisection otherwise, the bracket
  kept by the sign of Δ). Roots with a neighbour closer than 1e-6 (relative), where Δ loses
  about eps/gap of accuracy, are re-located by bisection on the count; an interval where the
  count rises by two within round-off is a double root. The found roots are checked against
  the count numbering: a missing root, a count that does not reach the degrees of freedom
  (2N with every J > 0, N + #(J > 0) in general) or a non-monotonic count raises
  :class:`RootCountError`; no root is ever dropped quietly.
* Mode shapes: two-sided orthonormalised shooting (Conte's method from each free end). The
  planes of states satisfying the nose and the tail conditions meet at the best station, the
  null vector of [Q_nose, Q_tail] gives the mode there, and it is carried back to both ends
  through the stored triangular factors. Shapes of a cluster of close roots (gap < 1e-6) are
  rotated within their plane by Rayleigh–Ritz (mass and strain-energy products) so they are
  M- and K-orthogonal.
* Every kernel is a recursion along the stations, vectorised over the trial frequencies in
  numpy; for models of :data:`COMPILED_STATIONS` or more stations the same recursions run
  compiled (:mod:`.tmm_kernels`, numba), where numpy's per-station overhead would dominate.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Protocol

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Pairs (i, k) of state indices, in the order of the second-compound (Plücker) coordinates.
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
#: Index of the (M, V) minor: the free-end frequency determinant.
_MV = 5
#: Relative width below which an interval whose count rises by 2 is taken as a double root.
_CLUSTER_WIDTH = 64.0 * np.finfo(float).eps
#: Largest accepted mismatch of the nose and tail solutions of a mode shape, relative to its
#: largest state component (dimensionless state).
_RESIDUAL_LIMIT = 1e-6


class StructureLike(Protocol):
    """Anything with the four arrays of :class:`launchdiv_ros.core.vehicle.Structure`."""

    @property
    def x(self) -> FloatArray: ...  # station positions, m, strictly increasing (N,)

    @property
    def mass(self) -> FloatArray: ...  # lumped masses, kg, > 0 (N,)

    @property
    def rotary_inertia(self) -> FloatArray: ...  # kg·m², ≥ 0 (N,)

    @property
    def flexural_rigidity(self) -> FloatArray: ...  # N·m², > 0 (N − 1,)


class RootCountError(ArithmeticError):
    """The root search could not account for every eigenvalue (a numerical failure, not input)."""


def degrees_of_freedom(structure: StructureLike) -> int:
    """Number of finite natural frequencies: 2 per station with J > 0, 1 where J = 0."""
    return int(np.size(structure.x) + np.count_nonzero(np.asarray(structure.rotary_inertia) > 0))


#: Station count from which a model's kernels are the compiled ones (:mod:`.tmm_kernels`),
#: decided per model so that its results never depend on how many frequencies a call holds.
#: Below it the vectorised numpy formulation takes milliseconds (per-station interpreter
#: overhead, nearly independent of the frequency count), while the first compiled call in a
#: process costs the numba import and cache load, about 0.7 s: the sample vehicle's nodes never
#: pay it; long models pay it once per process and are 4–6× faster from then on.
COMPILED_STATIONS = 64


def _kernels() -> ModuleType:
    """:mod:`.tmm_kernels`, imported (with numba) on first use."""
    from launchdiv_ros.core import tmm_kernels

    return tmm_kernels


# --- the physical matrices (small models, tests, documentation) -------------------------------


def field_matrix(length: float, rigidity: float) -> FloatArray:
    """Field matrix F of a massless span: Z_aft = F · Z_fore, Z = [y, ψ, M, V] (SI units).

    ``length`` L in m, ``rigidity`` EI in N·m². Sign convention EI·y'' = M, M' = V.
    """
    L, EI = float(length), float(rigidity)
    return np.array([
        [1.0, L, L * L / (2.0 * EI), L**3 / (6.0 * EI)],
        [0.0, 1.0, L / EI, L * L / (2.0 * EI)],
        [0.0, 0.0, 1.0, L],
        [0.0, 0.0, 0.0, 1.0],
    ])


def point_matrix(mass: float, rotary_inertia: float, omega: float) -> FloatArray:
    """Point matrix P of a station at circular frequency ``omega`` (rad/s): Z⁺ = P · Z⁻.

    Inertia loads of harmonic motion: V⁺ = V⁻ + m ω² y, M⁺ = M⁻ − J ω² ψ (``mass`` m in kg,
    ``rotary_inertia`` J in kg·m²); y and ψ are continuous.
    """
    s = float(omega) ** 2
    point = np.eye(4)
    point[3, 0] = float(mass) * s
    point[2, 1] = -float(rotary_inertia) * s
    return point


def transfer_matrix(structure: StructureLike, omega: float) -> FloatArray:
    """Overall U(ω) = P_N F_{N−1} P_{N−1} … F_1 P_1 in SI units (Z_N⁺ = U · Z_1⁻).

    Unscaled: meant for small models and checks; use :class:`TransferModel` for long ones.
    """
    x = np.asarray(structure.x, dtype=float)
    mass = np.asarray(structure.mass, dtype=float)
    inertia = np.asarray(structure.rotary_inertia, dtype=float)
    rigidity = np.asarray(structure.flexural_rigidity, dtype=float)
    total = point_matrix(mass[0], inertia[0], omega)
    for j in range(x.size - 1):
        total = field_matrix(x[j + 1] - x[j], rigidity[j]) @ total
        total = point_matrix(mass[j + 1], inertia[j + 1], omega) @ total
    return total


def frequency_determinant(structure: StructureLike, omega: float) -> float:
    """Free-free frequency determinant Δ(ω) = U₃₁U₄₂ − U₃₂U₄₁ in SI units (N²): U₃₁ (N, y→M)
    times U₄₂ (N, ψ→V), less U₃₂ (N·m, ψ→M) times U₄₁ (N/m, y→V); ω in rad/s.

    Zero at every natural frequency (and doubly at ω = 0). Unscaled, so it overflows for long
    models at high ω: :meth:`TransferModel.scaled_determinant` has the same sign and roots.
    """
    u = transfer_matrix(structure, omega)
    return float(u[2, 0] * u[3, 1] - u[2, 1] * u[3, 0])


# --- the scaled model -------------------------------------------------------------------------


_ROW_I = np.array([i for i, _ in _PAIRS])
_ROW_J = np.array([j for _, j in _PAIRS])


def _compound2(matrix: FloatArray) -> FloatArray:
    """Second compound (6×6 matrices of 2×2 minors) of (…, 4, 4) matrices, ``_PAIRS`` order."""
    i, j = _ROW_I[:, None], _ROW_J[:, None]
    k, m = _ROW_I[None, :], _ROW_J[None, :]
    return matrix[..., i, k] * matrix[..., j, m] - matrix[..., i, m] * matrix[..., j, k]


@dataclass(frozen=True)
class ModeStates:
    """States of the modes at given frequencies, SI units, shape (K, N) each.

    ``moment`` and ``shear`` are taken just aft of each station (Z_j⁺, the fore end of span j);
    at the last station they are 0 (the free end, exact by construction). ``residual`` is the
    mismatch of the nose-side and tail-side solutions where they meet, relative to the largest
    dimensionless state component of the mode (round-off for a true mode).
    """

    deflection: FloatArray
    slope: FloatArray
    moment: FloatArray
    shear: FloatArray
    residual: FloatArray

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The five arrays in field order (to concatenate or reorder modes)."""
        return self.deflection, self.slope, self.moment, self.shear, self.residual


class TransferModel:
    """The lumped model, made dimensionless once, with vectorised TMM kernels.

    Reference scales: L_ref = mean span length, EI_ref = geometric mean rigidity, m_ref = mean
    station mass, s_ref = EI_ref / (m_ref L_ref³) (rad²/s²). Public methods take and return
    physical s = ω² in rad²/s² unless the name says ``_nd``.
    """

    def __init__(self, structure: StructureLike) -> None:
        x = np.asarray(structure.x, dtype=float)
        mass = np.asarray(structure.mass, dtype=float)
        inertia = np.asarray(structure.rotary_inertia, dtype=float)
        rigidity = np.asarray(structure.flexural_rigidity, dtype=float)
        spans = np.diff(x)
        self.station_count = int(x.size)
        self.degrees_of_freedom = degrees_of_freedom(structure)
        self._compiled = self.station_count >= COMPILED_STATIONS
        self.length_ref = float(np.mean(spans))
        self.rigidity_ref = float(np.exp(np.mean(np.log(rigidity))))
        self.mass_ref = float(np.mean(mass))
        self.s_ref = self.rigidity_ref / (self.mass_ref * self.length_ref**3)
        self._mu = mass / self.mass_ref
        self._iota = inertia / (self.mass_ref * self.length_ref**2)
        ell = spans / self.length_ref
        e = rigidity / self.rigidity_ref
        # Dimensionless field matrices, one per span (Z̃ = [y/L, ψ, M L/EI, V L²/EI]_ref).
        fields = np.zeros((ell.size, 4, 4))
        fields[:, [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
        fields[:, 0, 1] = ell
        fields[:, 0, 2] = ell**2 / (2 * e)
        fields[:, 0, 3] = ell**3 / (6 * e)
        fields[:, 1, 2] = ell / e
        fields[:, 1, 3] = ell**2 / (2 * e)
        fields[:, 2, 3] = ell
        self._fields = fields
        inverse = fields.copy()
        inverse[:, 0, 1] *= -1.0
        inverse[:, 0, 3] *= -1.0
        inverse[:, 1, 2] *= -1.0
        inverse[:, 2, 3] *= -1.0
        self._inverse_fields = inverse  # F(−L): odd powers of L change sign
        # Second compounds: step j (span j then station j+1) is C(P_{j+1}(s)) C(F_j), and
        # C(P(s)) = I + s B1 + s² B2 exactly (P is affine in s): stack [G, B1 G, B2 G].
        b1, b2 = self._point_compound_terms()
        g = _compound2(fields)
        self._field_compounds = np.ascontiguousarray(g)
        self._steps = np.concatenate([g, b1[1:] @ g, b2[1:] @ g], axis=1)  # (N−1, 18, 6)
        self._first_point = (b1[0], b2[0])
        # Block-tridiagonal dynamic stiffness of the spans (dimensionless DOFs ỹ, ψ): diagonal
        # blocks (a, b, c) = (K_yy, K_yψ, K_ψψ) − s̃ (μ, 0, ι) per station.
        k_yy = 12 * e / ell**3
        k_yp = 6 * e / ell**2
        k_pp = 4 * e / ell
        k_pp_far = 2 * e / ell
        n = self.station_count
        base = np.zeros((n, 3))
        base[:-1] += np.stack([k_yy, k_yp, k_pp], -1)
        base[1:] += np.stack([k_yy, -k_yp, k_pp], -1)
        self._block_base = base[:, :, None]
        #: Scale of K̃ / M̃ (dimensionless s) that bounds the count's round-off near s = 0.
        self.stiffness_scale_nd = float(np.max(np.abs(base)) / np.max(self._mu))
        self._block_mass = np.stack([self._mu, np.zeros(n), self._iota], -1)[:, :, None]
        self._block_base_flat = np.ascontiguousarray(base)
        self._block_mass_flat = np.ascontiguousarray(self._block_mass[:, :, 0])
        # Coupling C_j = K[(y_j, ψ_j), (y_{j+1}, ψ_{j+1})] = [[c00, c01], [c10, c11]]; the next
        # station's Schur term Cᵀ D⁻¹ C has numerators linear in (a, b, c) of D: this matrix.
        c00, c01, c10, c11 = -k_yy, k_yp, -k_yp, k_pp_far
        self._schur = np.stack([
            np.stack([c10 * c10, -2 * c00 * c10, c00 * c00], -1),
            np.stack([c10 * c11, -(c00 * c11 + c10 * c01), c00 * c01], -1),
            np.stack([c11 * c11, -2 * c01 * c11, c01 * c01], -1),
        ], -2)  # (N−1, 3, 3)
        self._schur = np.ascontiguousarray(self._schur)

    def _point_compound_terms(self) -> tuple[FloatArray, FloatArray]:
        """B1, B2 of C(P_j(s)) = I + s B1 + s² B2 for every station, (N, 6, 6) each."""

        def points(s: float) -> FloatArray:
            p = np.broadcast_to(np.eye(4), (self.station_count, 4, 4)).copy()
            p[:, 3, 0] = self._mu * s
            p[:, 2, 1] = -self._iota * s
            return p

        plus, minus = _compound2(points(1.0)), _compound2(points(-1.0))
        return 0.5 * (plus - minus), 0.5 * (plus + minus) - np.eye(6)

    # -- kernels, vectorised over an array of dimensionless s -----------------------------------

    def scaled_determinant_nd(self, s_nd: FloatArray) -> FloatArray:
        """Δ scaled by a positive factor, in [−1, 1], at dimensionless s̃ = s / s_ref.

        The unit-length Plücker vector of the propagated 2-plane; its (M, V) entry has the sign
        and the roots of the physical Δ. (Near high roots it behaves almost like a step, so it
        is for signs; :meth:`newton_step_nd` gives the smooth Δ/Δ'.)
        """
        s = np.asarray(s_nd, dtype=float)
        return self._propagate(s.reshape(-1), derivative=False)[0].reshape(s.shape)

    def newton_step_nd(self, s_nd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(scaled Δ, Δ/(dΔ/ds̃)) at s̃: the sign and the Newton correction of the determinant.

        dΔ/ds̃ is propagated with Δ and scaled by the same factors, so the ratio is that of the
        physical polynomial Δ(s), whose roots are all real and simple or double.
        """
        s = np.asarray(s_nd, dtype=float).reshape(-1)
        value, slope = self._propagate(s, derivative=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            return value, value / slope

    def _propagate(self, s: FloatArray, *, derivative: bool) -> tuple[FloatArray, FloatArray]:
        if not self._compiled:
            return self._propagate_numpy(s, derivative=derivative)
        return _kernels().plucker_determinant(self._field_compounds, self._mu, self._iota,
                                              np.ascontiguousarray(s, dtype=float), derivative)

    def _propagate_numpy(self, s: FloatArray, *, derivative: bool,
                         every: int = 4) -> tuple[FloatArray, FloatArray]:
        """:meth:`_propagate` in numpy, vectorised over s̃ (models below COMPILED_STATIONS, and
        the compiled kernel's reference)."""
        value, slope = self._propagate_once(s, derivative, every)
        bad = ~(np.isfinite(value) & np.isfinite(slope))
        if np.any(bad) and every > 1:  # extreme growth per step: renormalise at every station
            value[bad], slope[bad] = self._propagate_once(s[bad], derivative, 1)
        return value, slope

    def _propagate_once(self, s: FloatArray, derivative: bool,
                        every: int) -> tuple[FloatArray, FloatArray]:
        b1, b2 = self._first_point
        n = s.size
        # Start plane e_y ∧ e_ψ through C(P_1): column (0,1) of I + s B1 + s² B2; with its
        # s-derivative alongside (both scaled by the same factors, so their ratio is exact).
        p = np.empty((6, 2 if derivative else 1, n))
        p[:, 0] = b1[:, :1] * s + b2[:, :1] * (s * s)
        p[0, 0] += 1.0
        if derivative:
            p[:, 1] = b1[:, :1] + 2.0 * b2[:, :1] * s
        p /= np.sqrt(np.einsum("ik,ik->k", p[:, 0], p[:, 0]))
        cols = p.shape[1] * n
        for j, step in enumerate(self._steps):
            w = (step @ p.reshape(6, cols)).reshape(3, 6, -1, n)
            new = w[0] + s * (w[1] + s * w[2])
            if derivative:
                new[:, 1] += w[1][:, 0] + (2.0 * s) * w[2][:, 0]
            p = new
            # Renormalise every few steps: enough against overflow (a step grows the vector by
            # at most ~s̃² μ ι), and it keeps the loop cheap.
            if j % every == every - 1:
                p /= np.sqrt(np.einsum("ik,ik->k", p[:, 0], p[:, 0]))
        with np.errstate(over="ignore", invalid="ignore"):
            p /= np.sqrt(np.einsum("ik,ik->k", p[:, 0], p[:, 0]))
        return p[_MV, 0], p[_MV, -1]

    def count_below_nd(self, s_nd: FloatArray) -> NDArray[np.int64]:
        """Number of natural frequencies with ω² < s (rigid modes included) at s̃ = s / s_ref.

        Sylvester inertia of K − s̃M by block LDLᵀ over the 2×2 station blocks (a Sturm
        count; the Wittrick–Williams count with J₀ = 0). A pivot block that is exactly singular
        is nudged to the smallest normal number, as in a Sturm sequence.
        """
        s = np.asarray(s_nd, dtype=float)
        if not self._compiled:
            return self._count_below_numpy(s)
        flat = np.ascontiguousarray(s.reshape(-1))
        negatives = _kernels().eigenvalue_count(self._block_base_flat, self._block_mass_flat,
                                                 self._schur, flat)
        return negatives.reshape(s.shape)

    def _count_below_numpy(self, s_nd: FloatArray) -> NDArray[np.int64]:
        """:meth:`count_below_nd` in numpy, vectorised over s̃ (models below COMPILED_STATIONS,
        and the compiled kernel's reference)."""
        s = np.asarray(s_nd, dtype=float)
        flat = s.reshape(-1)
        negatives = self._count_pass(flat, nudge=False)
        if negatives is None:  # an exactly singular pivot somewhere: redo with the nudge
            negatives = self._count_pass(flat, nudge=True)
        return negatives.reshape(s.shape)  # type: ignore[union-attr]

    def _count_pass(self, flat: FloatArray, *, nudge: bool) -> NDArray[np.int64] | None:
        n = self.station_count
        dets = np.empty((n, flat.size))
        leads = np.empty((n, flat.size))
        schur = np.zeros((3, flat.size))
        tiny = np.finfo(float).tiny
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            self._count_loop(flat, dets, leads, schur, tiny if nudge else 0.0)
        if not nudge and not (np.all(np.isfinite(dets)) and np.all(dets != 0.0)):
            return None
        # Negative eigenvalues of each 2×2 pivot [[a, b], [b, c]]: one if det < 0, two if
        # det > 0 and a < 0.
        return (np.count_nonzero(dets < 0.0, axis=0)
                + 2 * np.count_nonzero((dets > 0.0) & (leads < 0.0), axis=0))

    def _count_loop(self, flat: FloatArray, dets: FloatArray, leads: FloatArray,
                    schur: FloatArray, nudge: float) -> None:
        n = self.station_count
        for j in range(n):
            block = self._block_base[j] - self._block_mass[j] * flat - schur
            det = block[0] * block[2] - block[1] * block[1]
            if nudge:
                det[det == 0.0] = nudge
            dets[j] = det
            leads[j] = block[0]
            if j < n - 1:
                schur = (self._schur[j] @ block) / det

    def _sweep(self, s: FloatArray, *, from_nose: bool) -> tuple[FloatArray, FloatArray]:
        """Orthonormalised propagation of the free-end 2-plane, vectorised over s̃.

        Returns Q (N, 4, 2, K), the orthonormal basis of the plane at each Z_j⁺, and R
        (N, 3, K), the triangular factor (r00, r01, r11) taken at each station. From the nose the
        plane starts as [e_y, e_ψ] at Z_1⁻; from the tail as [e_y, e_ψ] at Z_N⁺, stepped with the
        inverse matrices (F(L)⁻¹ = F(−L), P(s)⁻¹ = P(−s)).
        """
        n, k = self.station_count, s.size
        q_all = np.empty((n, 4, 2, k))
        r_all = np.empty((n, 3, k))
        z = np.zeros((4, 2, k))
        z[0, 0] = 1.0
        z[1, 1] = 1.0
        mu_s = self._mu[:, None] * s
        iota_s = self._iota[:, None] * s
        order = range(n) if from_nose else range(n - 1, -1, -1)
        for j in order:
            if from_nose:
                if j:
                    z = (self._fields[j - 1] @ z.reshape(4, -1)).reshape(4, 2, k)
                z[3] += mu_s[j] * z[0]
                z[2] -= iota_s[j] * z[1]
            elif j < n - 1:
                z[3] -= mu_s[j + 1] * z[0]
                z[2] += iota_s[j + 1] * z[1]
                z = (self._inverse_fields[j] @ z.reshape(4, -1)).reshape(4, 2, k)
            # Gram–Schmidt of the two columns: Z = Q R with r00, r11 > 0.
            r00 = np.sqrt(np.einsum("ik,ik->k", z[:, 0], z[:, 0]))
            q_all[j, :, 0] = z[:, 0] / r00
            r01 = np.einsum("ik,ik->k", q_all[j, :, 0], z[:, 1])
            rest = z[:, 1] - r01 * q_all[j, :, 0]
            r11 = np.sqrt(np.einsum("ik,ik->k", rest, rest))
            q_all[j, :, 1] = rest / r11
            z = q_all[j].copy()
            r_all[j, 0], r_all[j, 1], r_all[j, 2] = r00, r01, r11
        return q_all, r_all

    def mode_states_nd(self, s_nd: FloatArray, *, pair: bool = False) -> ModeStates:
        """Mode states at roots s̃ (dimensionless), returned in SI units.

        Two-sided orthonormalised shooting (Conte's method from each free end): the plane of
        states that satisfy the nose condition and the plane that satisfy the tail condition
        are propagated towards each other; at the station where they meet best, the null vector
        of [Q_nose, Q_tail] (4×4) gives the mode, which is carried back to each end through the
        stored triangular factors. One-sided shooting is not enough: at high modes the end
        condition is so sensitive to ω that a root known to one ulp leaves an O(1) end residual.
        With ``pair`` (a double root; two entries per root are returned, first shapes then
        second shapes) the two smallest singular vectors give the two shapes.
        """
        s = np.asarray(s_nd, dtype=float).reshape(-1)
        return self._mode_states(s, pair, stored=not self._compiled)

    def _mode_states(self, s: FloatArray, pair: bool, stored: bool) -> ModeStates:
        """:meth:`mode_states_nd`. Compiled (not ``stored``): each block of frequencies is
        swept in cache-sized scratch, twice (to choose the meeting station, then to build the
        shapes), which beats keeping both (N, 4, 2, K) planes in memory. ``stored``: the numpy
        formulation, which keeps them."""
        fields, inverse = self._fields, self._inverse_fields
        if stored:
            with np.errstate(divide="ignore", invalid="ignore"):
                q_nose, r_nose = self._sweep(s, from_nose=True)
                q_tail, r_tail = self._sweep(s, from_nose=False)
            usable = (np.all(np.isfinite(q_nose)) and np.all(np.isfinite(q_tail))
                      and np.all(r_nose[:, [0, 2]] > 0.0) and np.all(r_tail[:, [0, 2]] > 0.0))
            nose = _compound2_columns(q_nose)
            tail = _compound2_columns(q_tail)
            det_w = np.abs(nose[0] * tail[5] - nose[1] * tail[4] + nose[2] * tail[3]
                           + nose[3] * tail[2] - nose[4] * tail[1] + nose[5] * tail[0])
            c = np.einsum("naik,nabk->nibk", q_nose, q_tail)  # (N, 2, 2, K)
            frob = np.sum(c * c, axis=(1, 2))
            det_c = np.abs(c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] * c[:, 1, 0])
            c1 = np.sqrt(0.5 * (frob + np.sqrt(np.maximum(frob * frob - 4.0 * det_c**2, 0.0))))
            c2 = np.where(c1 > 0.0, det_c / np.where(c1 > 0.0, c1, 1.0), 0.0)
            sigma3_sq = np.maximum(1.0 - c2, np.finfo(float).tiny)
            station = np.argmin(det_w / sigma3_sq, axis=0)
            columns = np.arange(s.size)
            block = np.concatenate([q_nose[station, :, :, columns],
                                    q_tail[station, :, :, columns]], axis=2)  # (K, 4, 4)
        else:
            station, block, usable_each = _kernels().shooting_meet(
                fields, inverse, self._mu, self._iota, np.ascontiguousarray(s))
            usable = bool(np.all(usable_each))
        if not usable:
            raise RootCountError(
                "a mode shape could not be propagated: its two start states became parallel in "
                "floating point (rotary inertias many orders below m·L²? set them to 0)")
        # Best meeting station: W = [Q_nose, Q_tail] has singular
        # values √(1 ± c_i), c_i those of the 2×2 C = Q_noseᵀ Q_tail. The null vector is
        # accurate to about σ₄/σ₃ of W; σ₄ comes from det W (Laplace expansion in the Plücker
        # coordinates, no cancellation) and σ₃² = 1 − c₂. Minimising |det W| / σ₃² also avoids
        # stations where a close second root makes σ₃ small.
        _, sigma, vh = np.linalg.svd(block)
        picks = (-1, -2) if pair else (-1,)
        results = []
        for pick in picks:
            null = vh[:, pick, :]  # (K, 4): [a; −b] with Q_nose a = Q_tail b
            a_meet = np.ascontiguousarray(null[:, :2].T)
            b_meet = np.ascontiguousarray(-null[:, 2:].T)
            if stored:
                states, log_max = self._back_substitute(q_nose, r_nose, q_tail, r_tail,
                                                        station, a_meet, b_meet)
            else:
                states, log_max = _kernels().shooting_states(
                    fields, inverse, self._mu, self._iota, np.ascontiguousarray(s), station,
                    a_meet, b_meet)
            results.append(self._assemble(states, log_max, sigma[:, pick]))
        if pair:
            return ModeStates(*(np.concatenate(parts)
                                for parts in zip(*(r.arrays() for r in results), strict=True)))
        return results[0]

    def _back_substitute(self, q_nose: FloatArray, r_nose: FloatArray, q_tail: FloatArray,
                         r_tail: FloatArray, station: NDArray[np.int64], a_meet: FloatArray,
                         b_meet: FloatArray) -> tuple[FloatArray, FloatArray]:
        """States (K, 4, N) scaled to a largest station scale of 1, and that log scale (K,),
        from stored sweeps."""
        n, k = self.station_count, station.size
        nose_states = np.empty((n, 4, k))
        tail_states = np.empty((n, 4, k))
        nose_log = np.empty((n, k))
        tail_log = np.empty((n, k))
        # Nose side, stations j ≤ meet: a_{j−1} = R_j⁻¹ a_j. The coefficients are zero until
        # the meeting station is reached, so stations aft of it get nothing from this side.
        a = np.zeros((2, k))
        log_a = np.zeros(k)
        for j in range(n - 1, -1, -1):
            here = station == j
            a[:, here] = a_meet[:, here]
            log_a[here] = 0.0
            nose_states[j] = q_nose[j, :, 0] * a[0] + q_nose[j, :, 1] * a[1]
            nose_log[j] = log_a
            if j:
                r00, r01, r11 = r_nose[j]
                a[1] /= r11
                a[0] -= r01 * a[1]
                a[0] /= r00
                # Only the direction matters; renormalise and keep the factor in log form so
                # the stations stay mutually scaled without overflow.
                norm = np.sqrt(a[0] * a[0] + a[1] * a[1])
                norm[norm == 0.0] = 1.0
                a /= norm
                log_a += np.log(norm)
        # Tail side, stations j > meet: b_{j+1} = R_j⁻¹ b_j (the factor taken at j); zero up
        # to and including the meeting station, which the nose side owns.
        b = np.zeros((2, k))
        log_b = np.zeros(k)
        for j in range(n):
            if j:
                r00, r01, r11 = r_tail[j - 1]
                b[1] /= r11
                b[0] -= r01 * b[1]
                b[0] /= r00
                norm = np.sqrt(b[0] * b[0] + b[1] * b[1])
                norm[norm == 0.0] = 1.0
                b /= norm
                log_b += np.log(norm)
            tail_states[j] = q_tail[j, :, 0] * b[0] + q_tail[j, :, 1] * b[1]
            tail_log[j] = log_b
            here = station == j
            b[:, here] = b_meet[:, here]
            log_b[here] = 0.0
        fore = np.arange(n)[:, None] <= station[None, :]
        states = nose_states + tail_states
        log_scale = np.where(fore, nose_log, tail_log)
        states *= np.exp(log_scale - log_scale.max(axis=0))[:, None, :]
        return np.ascontiguousarray(states.transpose(2, 1, 0)), log_scale.max(axis=0)

    def _assemble(self, states: FloatArray, log_max: FloatArray,
                  mismatch: FloatArray) -> ModeStates:
        """SI mode states from dimensionless (K, 4, N) ones; the residual is the null vector's
        mismatch relative to the largest state component."""
        peak = np.max(np.abs(states), axis=(1, 2))
        states[:, 2:, -1] = 0.0  # free end: exact by construction of the tail plane
        residual = mismatch * np.exp(-log_max) / peak
        scale_m = self.rigidity_ref / self.length_ref
        scale_v = self.rigidity_ref / self.length_ref**2
        return ModeStates(
            deflection=states[:, 0] * self.length_ref,
            slope=states[:, 1].copy(),
            moment=states[:, 2] * scale_m,
            shear=states[:, 3] * scale_v,
            residual=residual,
        )


def _compound2_columns(q: FloatArray) -> FloatArray:
    """The six 2×2 minors of (…, 4, 2, K) column pairs, as (6, …, K), ``_PAIRS`` order."""
    return np.stack([q[..., i, 0, :] * q[..., j, 1, :] - q[..., j, 0, :] * q[..., i, 1, :]
                     for i, j in _PAIRS])


# --- the root search --------------------------------------------------------------------------


@dataclass(frozen=True)
class ElasticModes:
    """Elastic natural frequencies and their (unnormalised) states, ascending.

    ``omega`` in rad/s, (K,); ``states`` holds (K, N) arrays in SI units; ``double`` flags the
    members of a numerically double root (two independent shapes at one frequency, already
    mass-orthogonalised against each other).
    """

    omega: FloatArray
    states: ModeStates
    double: NDArray[np.bool_]


def _bisect_on_count(model: TransferModel, lo: FloatArray, hi: FloatArray,
                     below: NDArray[np.int64]) -> FloatArray:
    """Shrink [lo, hi] around the eigenvalue number ``below`` with the count alone."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(1100):  # ≥ the bisections from the largest to the smallest float
        open_ = hi - lo > 2.0 * np.finfo(float).eps * hi
        if not np.any(open_):
            break
        mid = 0.5 * (lo + hi)
        above = model.count_below_nd(mid) > below
        hi = np.where(open_ & above, mid, hi)
        lo = np.where(open_ & ~above, mid, lo)
    return 0.5 * (lo + hi)


#: A Newton–Maehly correction this small (relative) is applied and accepted without another
#: evaluation: the remaining error is of order its square times the root's conditioning.
_ACCEPT_STEP = 1e-10


def _refine_roots(model: TransferModel, lo: FloatArray, hi: FloatArray,
                  others: FloatArray | None = None) -> FloatArray:
    """Roots of Δ in brackets [lo, hi] (dimensionless s), each holding exactly one root.

    Safeguarded Newton on the determinant polynomial with Maehly's deflation of the other
    roots (the simultaneous Ehrlich–Aberth correction N / (1 − N Σ_{i≠k} 1/(x_k − x_i)), N =
    Δ/Δ', with the current iterates, the double zero root and ``others`` as the known roots):
    a step that leaves the current bracket is replaced by bisection, and the bracket shrinks on
    the sign of Δ at every iterate, so convergence is guaranteed. NaN where the ends show no
    sign change.
    """
    lo, hi = lo.astype(float), hi.astype(float)
    # Adjacent isolation intervals share an end: evaluate each distinct end once.
    edges, where = np.unique(np.concatenate([lo, hi]), return_inverse=True)
    ends = model.scaled_determinant_nd(edges)[where]
    sign_lo, sign_hi = np.sign(ends[:lo.size]), np.sign(ends[lo.size:])
    roots = np.full(lo.size, np.nan)
    active = np.flatnonzero(sign_lo * sign_hi < 0.0)
    x = 0.5 * (lo + hi)
    fixed = np.concatenate([[0.0, 0.0], np.asarray(others if others is not None else [])])
    eps = np.finfo(float).eps
    for _ in range(200):
        if active.size == 0:
            break
        xa = x[active]
        value, newton_step = model.newton_step_nd(xa)
        left = np.sign(value) == sign_lo[active]
        lo[active] = np.where(left, xa, lo[active])
        hi[active] = np.where(left, hi[active], xa)
        la, ha = lo[active], hi[active]
        # Deflation by every other root estimate (the iterates of all brackets, converged or
        # not, and the fixed roots).
        with np.errstate(divide="ignore", invalid="ignore"):
            diff = xa[:, None] - x[None, :]
            diff[np.arange(xa.size), active] = np.inf
            pull = np.sum(1.0 / diff, axis=1) + np.sum(1.0 / (xa[:, None] - fixed[None, :]),
                                                       axis=1)
            step = newton_step / (1.0 - newton_step * pull)
        step = np.where(np.isfinite(step), step, newton_step)
        candidate = xa - step
        inside = np.isfinite(candidate) & (candidate > la) & (candidate < ha)
        x_new = np.where(inside, candidate, 0.5 * (la + ha))
        small = inside & (np.abs(step) <= _ACCEPT_STEP * xa)
        # Converged when the correction is below round-off or accepted as tiny (tested before
        # the bracket: a correction that no longer moves x must not trigger a bisection).
        done = ((value == 0.0) | small | (np.abs(step) <= 2.0 * eps * xa)
                | (ha - la <= 4.0 * eps * ha))
        x_new = np.where(np.abs(step) <= 2.0 * eps * xa, candidate, x_new)
        x[active] = np.where(value == 0.0, xa, x_new)
        roots[active[done]] = x[active[done]]
        active = active[~done]
    return roots


#: Roots closer than this (relative) to a neighbour are polished with the count: Δ loses
#: about eps/gap of relative accuracy there, the symmetric eigenvalue count does not.
_CLOSE_GAP = 1e-6


def _polish_close_roots(model: TransferModel, roots: FloatArray, a: FloatArray, b: FloatArray,
                        ca: NDArray[np.int64], single: NDArray[np.bool_]) -> None:
    """Re-locate, in place, the single roots that have a close neighbour by count bisection."""
    order = np.argsort(roots)
    sorted_roots = roots[order]
    if sorted_roots.size < 2:
        return
    gap = np.diff(sorted_roots) / sorted_roots[1:]
    near = np.zeros(roots.size, dtype=bool)
    near[order[:-1]] |= gap < _CLOSE_GAP
    near[order[1:]] |= gap < _CLOSE_GAP
    near &= single
    if not np.any(near):
        return
    idx = np.flatnonzero(near)
    # Start from a tight bracket around the Δ root when the count confirms it, else the
    # isolation interval.
    lo = np.maximum(a[idx], roots[idx] * (1.0 - 1e-7))
    hi = np.minimum(b[idx], roots[idx] * (1.0 + 1e-7))
    counts = model.count_below_nd(np.concatenate([lo, hi]))
    good = (counts[:idx.size] == ca[idx]) & (counts[idx.size:] == ca[idx] + 1)
    lo = np.where(good, lo, a[idx])
    hi = np.where(good, hi, b[idx])
    roots[idx] = _bisect_on_count(model, lo, hi, ca[idx])


def _isolate(model: TransferModel, target: int) -> tuple[FloatArray, FloatArray, NDArray[np.int64],
                                                         NDArray[np.int64]]:
    """Intervals [a, b] (dimensionless s) each holding the eigenvalues number ca … cb − 1.

    Covers every eigenvalue number 2 … target − 1; each interval holds one root or a cluster
    narrower than the round-off limit.
    """
    trial = 4.0 ** np.arange(-40.0, 60.0)
    counts = model.count_below_nd(trial)
    reach = np.flatnonzero(counts >= target)
    if reach.size == 0:
        raise RootCountError(
            f"eigenvalue count reaches only {counts.max()} of the {target} modes requested "
            f"({model.degrees_of_freedom} degrees of freedom)")
    if counts[reach[0]] > model.degrees_of_freedom:
        raise RootCountError(
            f"eigenvalue count {counts[reach[0]]} exceeds the {model.degrees_of_freedom} degrees "
            "of freedom: the structure is numerically ill-conditioned")
    s_hi = trial[reach[0]]
    # Just above the double zero root the count is 2; take the largest such point that the
    # round-off of the singular stiffness cannot blur (≥ 1e-15 of the top).
    # The count there is exact once s·m dominates the round-off of the stiffness, whose scale is
    # K̃_max / μ_max (not the top of the spectrum, which tiny rotary inertias push up).
    # (The trial grid already holds the candidates.)
    floor = 1e-15 * model.stiffness_scale_nd
    rigid = np.flatnonzero((counts == 2) & (trial <= 1e-3 * s_hi) & (trial >= floor))
    if rigid.size == 0:
        raise RootCountError(
            "cannot separate the two rigid-body modes from the elastic ones: the lowest elastic "
            "frequency is below the floating-point resolution of the stiffness (a span or a "
            "rigidity many orders of magnitude from the others?)")
    s_lo = trial[rigid[-1]]
    n_geo = int(np.ceil(np.log(s_hi / s_lo) / np.log(1.2))) + 1
    grid = np.union1d(np.geomspace(s_lo, s_hi, n_geo),
                      np.linspace(s_lo, s_hi, max(16, 2 * target)))
    counts = model.count_below_nd(grid)
    if np.any(np.diff(counts) < 0) or counts[0] != 2:
        raise RootCountError("the eigenvalue count is not monotonic in ω²: the structure is "
                             "numerically ill-conditioned")
    a, b, ca, cb = grid[:-1], grid[1:], counts[:-1], counts[1:]
    for _ in range(4000):
        keep = (cb > ca) & (ca < target)
        a, b, ca, cb = a[keep], b[keep], ca[keep], cb[keep]
        split = (cb - ca >= 2) & (b - a > _CLUSTER_WIDTH * b)
        if not np.any(split):
            break
        # Cut each crowded interval into 2·(roots inside) pieces at once: one count call per
        # level (its cost is mostly per station, not per point) separates most at once.
        sa, sb, sca, scb = a[split], b[split], ca[split], cb[split]
        pieces = np.minimum(2 * (scb - sca), 64)
        owner = np.repeat(np.arange(sa.size), pieces - 1)
        rank = np.arange(owner.size) - np.repeat(np.cumsum(pieces - 1) - (pieces - 1), pieces - 1)
        frac = (rank + 1) / pieces[owner]
        wide = sb[owner] > 2.0 * sa[owner]
        cuts = np.where(wide, sa[owner] * (sb[owner] / sa[owner]) ** frac,
                        sa[owner] + (sb[owner] - sa[owner]) * frac)
        cut_counts = model.count_below_nd(cuts)
        # New intervals: per crowded interval, edges sa, cuts…, sb.
        starts = np.cumsum(pieces) - pieces  # first new interval of each owner
        edge_lo = np.empty(int(pieces.sum()))
        edge_hi = np.empty_like(edge_lo)
        count_lo = np.empty(edge_lo.size, dtype=np.int64)
        count_hi = np.empty_like(count_lo)
        edge_lo[starts], count_lo[starts] = sa, sca
        ends = starts + pieces - 1
        edge_hi[ends], count_hi[ends] = sb, scb
        inner_hi = np.flatnonzero(~np.isin(np.arange(edge_lo.size), ends))
        edge_hi[inner_hi], count_hi[inner_hi] = cuts, cut_counts
        edge_lo[inner_hi + 1], count_lo[inner_hi + 1] = cuts, cut_counts
        if np.any(count_hi < count_lo):
            raise RootCountError("the eigenvalue count is not monotonic in ω²")
        a = np.concatenate([a[~split], edge_lo])
        b = np.concatenate([b[~split], edge_hi])
        ca = np.concatenate([ca[~split], count_lo])
        cb = np.concatenate([cb[~split], count_hi])
    else:  # pragma: no cover - the halving above terminates long before
        raise RootCountError("root isolation did not terminate")
    order = np.argsort(a)
    return a[order], b[order], ca[order], cb[order]


def elastic_modes(structure: StructureLike, count: int,
                  model: TransferModel | None = None) -> ElasticModes:
    """The ``count`` lowest elastic modes by the TMM, every one accounted for.

    Frequencies are the roots of the scaled Δ(ω) (safeguarded Newton, to a few ulps), isolated by
    the exact eigenvalue count; the list is checked against that count, and a shortfall or a
    mode whose free-end residual is not round-off raises :class:`RootCountError`.
    Units: ω in rad/s; shapes y (m) and ψ (rad) per unit modal coordinate before normalisation,
    x aft from the nose tip, y up, ψ = ∂y/∂x (a nose-up rotation gives ψ < 0).
    """
    model = model or TransferModel(structure)
    elastic_max = model.degrees_of_freedom - 2
    if not 0 <= count <= elastic_max:
        raise ValueError(f"count must be in [0, {elastic_max}], got {count}")
    if count == 0:
        empty = np.zeros((0, model.station_count))
        return ElasticModes(np.zeros(0), ModeStates(empty, empty, empty, empty, np.zeros(0)),
                            np.zeros(0, dtype=bool))
    target = count + 2
    a, b, ca, cb = _isolate(model, target)
    single = cb - ca == 1
    if np.any(cb - ca > 2):
        raise RootCountError(f"a root of multiplicity {int(np.max(cb - ca))} > 2 found; the "
                             "free-free beam has at most two independent start states")
    roots = np.empty(a.size)
    # Single roots: refine on the sign change of the scaled determinant.
    refined = _refine_roots(model, a[single], b[single],
                            others=0.5 * (a[~single] + b[~single]))
    # No usable sign change (two roots closer than the determinant's round-off, or a failed
    # refinement): the count alone still pins the root down, by bisection.
    fallback = np.isnan(refined)
    if np.any(fallback):
        refined[fallback] = _bisect_on_count(model, a[single][fallback], b[single][fallback],
                                             ca[single][fallback])
    roots[single] = refined
    roots[~single] = 0.5 * (a[~single] + b[~single])
    _polish_close_roots(model, roots, a, b, ca, single)
    # The count interval is authoritative: every root must lie in its own.
    if not np.all((roots >= a) & (roots <= b)):
        raise RootCountError("a refined root left its count interval")
    # Expand to one entry per eigenvalue number and check the numbering is complete.
    numbers = np.concatenate([np.arange(lo, hi) for lo, hi in zip(ca, cb, strict=True)])
    owner = np.repeat(np.arange(a.size), cb - ca)
    wanted = (numbers >= 2) & (numbers < target)
    numbers, owner = numbers[wanted], owner[wanted]
    if not np.array_equal(numbers, np.arange(2, target)):
        raise RootCountError(f"found eigenvalue numbers {numbers.tolist()} but expected "
                             f"2 … {target - 1}: a root was lost")
    # States: singles directly, double roots as a pair of shapes.
    is_pair = ~single[owner]
    states_single = model.mode_states_nd(roots[owner[~is_pair]])
    pairs = np.unique(owner[is_pair])
    parts = [states_single]
    if pairs.size:
        parts.append(model.mode_states_nd(roots[pairs], pair=True))
    states = ModeStates(*(np.concatenate(group)
                          for group in zip(*(part.arrays() for part in parts), strict=True)))
    s_all = np.concatenate([roots[owner[~is_pair]], np.tile(roots[pairs], 2)])
    double = np.concatenate([np.zeros((~is_pair).sum(), dtype=bool),
                             np.ones(2 * pairs.size, dtype=bool)])
    order = np.argsort(s_all, kind="stable")
    # The pairs were stacked [first shapes…, second shapes…]: re-interleave by frequency.
    states = ModeStates(*(values[order] for values in states.arrays()))
    states = _separate_clusters(states, s_all[order], structure)
    # A double root straddling the requested count contributes one shape too many: keep
    # ``count`` (the last is then one of the two, equally valid, shapes of that root).
    keep = order[:count]
    states = ModeStates(*(values[:count] for values in states.arrays()))
    if np.any(~(states.residual < _RESIDUAL_LIMIT)):
        worst = float(np.nanmax(states.residual))
        raise RootCountError(f"a mode shape misses the matching condition (residual {worst:.2e})")
    if np.any(s_all <= 0.0):
        raise RootCountError("a non-positive elastic root was found")
    omega = np.sqrt(s_all[keep] * model.s_ref)
    return ElasticModes(omega, states, double[keep])


#: Roots closer than this (relative) are treated as one cluster: each shape alone is only
#: accurate to about eps/gap within the cluster's plane, so the plane is rotated by
#: Rayleigh–Ritz into mass- and stiffness-orthogonal shapes.
_CLUSTER_GAP = 1e-6


def _separate_clusters(states: ModeStates, s_sorted: FloatArray,
                       structure: StructureLike) -> ModeStates:
    """Rayleigh–Ritz within each cluster of close roots (ascending ``s_sorted``).

    Mass products Σ m y y + J ψ ψ; stiffness products are the strain energy ∫ M_a M_b / EI dx,
    exact from the TMM states since M is linear along each massless span (slope V).
    """
    if s_sorted.size < 2:
        return states
    gaps = np.diff(s_sorted) / s_sorted[1:]
    breaks = np.flatnonzero(gaps >= _CLUSTER_GAP) + 1
    groups = [g for g in np.split(np.arange(s_sorted.size), breaks) if g.size > 1]
    if not groups:
        return states
    mass = np.asarray(structure.mass, dtype=float)
    inertia = np.asarray(structure.rotary_inertia, dtype=float)
    spans = np.diff(np.asarray(structure.x, dtype=float))
    rigidity = np.asarray(structure.flexural_rigidity, dtype=float)
    fields = [f.copy() for f in states.arrays()]
    y, psi, moment, shear = fields[:4]
    for g in groups:
        b_mat = (y[g] * mass) @ y[g].T + (psi[g] * inertia) @ psi[g].T
        m0, v0 = moment[g][:, :-1], shear[g][:, :-1]
        weight = spans / rigidity
        a_mat = ((m0 * weight) @ m0.T + (m0 * weight * spans / 2) @ v0.T
                 + (v0 * weight * spans / 2) @ m0.T + (v0 * weight * spans**2 / 3) @ v0.T)
        a_mat = 0.5 * (a_mat + a_mat.T)
        b_mat = 0.5 * (b_mat + b_mat.T)
        _, rotation = scipy.linalg.eigh(a_mat, b_mat)
        for f in fields[:4]:
            f[g] = rotation.T @ f[g]
        fields[4][g] = np.max(fields[4][g])
    return ModeStates(*fields)
