"""The exact stability boundary of the coupled aeroelastic system (docs/conventions.md §5, beyond
the paper).

The modal system q̈ + λC q̇ + (Ω² + λA) q = λ b α0 (λ in N; A, C per unit λ; C = 0 without the
aerodynamic damping, the paper's model) is linear time-invariant, with the state matrix
S(λ) = [[0, I], [−(Ω² + λA), −λC]] on x = [q, q̇].

Without damping the eigenvalues of S are s = ±√(−κ) for every eigenvalue κ of the aeroelastic
stiffness K(λ) = Ω² + λA, and the vehicle is at best neutrally stable: every κ real and positive
(s on the imaginary axis). An eigenvalue s with a positive real part appears when

- a κ crosses zero and turns negative (s real: static divergence), or
- two real κ meet and leave the real axis as a complex pair (s complex: flutter-like coalescence;
  A is not symmetric, the aerodynamic loads are not conservative).

The rigid translation does not feed back (its slope is zero, so its column of A is zero) and is
dropped: it only adds a double root s = 0 for every λ.

The boundary is the smallest λ > 0 with an unstable s. Divergence points are found exactly as the
real positive roots of det(Ω² + λA) = 0 (a generalised eigenproblem); coalescences by a scan in λ,
refined near every close approach of two κ, then bisection to a relative tolerance.

With the aerodynamic damping (C = G yᵀ/U∞ ≠ 0) the eigenvalues of S leave the imaginary axis:
below the boundary they lie in the left half-plane, and the boundary is where the largest real
part crosses zero. A real root crosses at s = 0, where det(Ω² + λA) = 0 whatever C is, so the
divergence points are unchanged; a complex pair crossing Re s = 0 at s = ±iω is flutter. The
rigid translation keeps only its velocity (its position still feeds nothing back, one root
s = 0 that is dropped): the heave velocity changes the incidence of every station.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import ModalAeroMatrices, StationLoads
from launchdiv_ros.core.response import ModalOperators, modal_operators

if TYPE_CHECKING:
    from launchdiv_ros.core.modal import ModalBasisLike

FloatArray = NDArray[np.float64]
Kind = Literal["divergence", "flutter"]

# Round-off allowances on the eigenvalues κ of Ω² + λA (rad²/s²), relative to the largest |κ|.
_ABS_RTOL = 1e3 * np.finfo(float).eps
# A computed complex pair counts as complex only beyond this relative imaginary part: at an exact
# coalescence (a defective double root) round-off splits κ by about √eps·|κ|.
_IMAG_RTOL = 1e-6


@dataclass(frozen=True)
class StabilityBoundary:
    """The smallest λ > 0 at which the coupled system becomes unstable, or why none was found.

    Attributes:
        lambda_N: the boundary λ, N, or None when stable up to lambda_max (0.0 when unstable for
            every λ > 0, i.e. statically unstable in rigid pitch).
        kind: "divergence" (a real root s > 0) or "flutter" (a complex pair), or None.
        reason: one line saying how the boundary was found, or why there is none.
        frequency_rad_s: at the boundary, √κ of the root that goes unstable, rad/s (0 for
            divergence, the coalescence frequency for flutter); None without a boundary.
        lambda_max: the upper end of the search, N.
        tolerance: relative tolerance on lambda_N.
    """

    lambda_N: float | None  # noqa: N815 (the paper's symbol λ, in N)
    kind: Kind | None
    reason: str
    frequency_rad_s: float | None
    lambda_max: float
    tolerance: float


def retained_modes(operators: ModalOperators) -> NDArray[np.bool_]:
    """Modes that feed back on the loads: all but rigid modes whose column of A is zero."""
    stiffness = np.asarray(operators.stiffness)
    scale = float(np.max(np.abs(stiffness))) if stiffness.size else 0.0
    column = np.max(np.abs(stiffness), axis=0) if stiffness.size else np.zeros(0)
    rigid = np.asarray(operators.frequencies) == 0.0
    return ~(rigid & (column <= 1e-12 * scale))


def stiffness_eigenvalues(
    operators: ModalOperators, lambda_N: float, keep: NDArray[np.bool_] | None = None
) -> NDArray[np.complex128]:
    """Eigenvalues κ of Ω² + λA on the retained modes, rad²/s² (λ in N)."""
    mask = retained_modes(operators) if keep is None else keep
    omega2 = np.asarray(operators.frequencies)[mask] ** 2
    matrix = np.diag(omega2) + lambda_N * np.asarray(operators.stiffness)[np.ix_(mask, mask)]
    return np.linalg.eigvals(matrix).astype(complex)


def state_matrix(operators: ModalOperators, lambda_N: float) -> FloatArray:
    """The state matrix S(λ) (1/s) of the retained system, λ in N.

    Without damping: [[0, I], [−(Ω² + λA), 0]] on the retained modes. With the aerodynamic
    damping: on z = [q_r, q̇] (q_r the retained positions, every velocity kept),
    ż = [[0, P], [−(Ω² + λA)[:, r], −λC]] z, P picking q̇_r out of q̇.
    """
    keep = retained_modes(operators)
    stiffness = np.diag(np.asarray(operators.frequencies) ** 2) + lambda_N * np.asarray(
        operators.stiffness)
    index = np.flatnonzero(keep)
    if not operators.damped:
        sub = stiffness[np.ix_(index, index)]
        m = index.size
        matrix = np.zeros((2 * m, 2 * m))
        matrix[:m, m:] = np.eye(m)
        matrix[m:, :m] = -sub
        return matrix
    n, m = keep.size, index.size
    matrix = np.zeros((m + n, m + n))
    matrix[np.arange(m), m + index] = 1.0
    matrix[m:, :m] = -stiffness[:, index]
    matrix[m:, m:] = -lambda_N * operators.damping_matrix()
    return matrix


def state_eigenvalues(operators: ModalOperators, lambda_N: float) -> NDArray[np.complex128]:
    """Eigenvalues s (1/s) of the state matrix on the retained modes (λ in N).

    Without damping ±√(−κ) for every eigenvalue κ of Ω² + λA (exact pairs); with the
    aerodynamic damping the eigenvalues of :func:`state_matrix`.
    """
    if operators.damped:
        return np.linalg.eigvals(state_matrix(operators, lambda_N)).astype(complex)
    kappa = stiffness_eigenvalues(operators, lambda_N)
    root = np.sqrt(-kappa)
    return np.concatenate((root, -root))


def _classify(kappa: NDArray[np.complex128], scale: float) -> tuple[Kind | None, float]:
    """(kind of instability or None, √κ of the offending root in rad/s) for one set of κ."""
    tol = _ABS_RTOL * scale
    complex_pair = np.abs(kappa.imag) > _IMAG_RTOL * np.abs(kappa) + tol
    negative = (~complex_pair) & (kappa.real < -tol)
    if np.any(complex_pair):
        worst = kappa[complex_pair][np.argmax(np.abs(kappa[complex_pair].imag))]
        return "flutter", math.sqrt(max(worst.real, 0.0))
    if np.any(negative):
        return "divergence", 0.0
    return None, 0.0


def _relative_gap(kappa: NDArray[np.complex128]) -> float:
    """Smallest relative distance between two real κ (inf with fewer than two)."""
    values = np.sort(kappa.real)
    if values.size < 2:
        return math.inf
    gaps = np.diff(values) / np.maximum(np.abs(values[1:]) + np.abs(values[:-1]), 1e-300)
    return float(np.min(gaps))


def _divergence_roots(operators: ModalOperators, keep: NDArray[np.bool_]) -> FloatArray:
    """Real λ > 0 (N) with det(Ω² + λA) = 0: the generalised eigenvalues of (Ω², −A)."""
    omega2 = np.diag(np.asarray(operators.frequencies)[keep] ** 2)
    stiffness = np.asarray(operators.stiffness)[np.ix_(keep, keep)]
    with np.errstate(all="ignore"):
        roots = scipy.linalg.eigvals(omega2, -stiffness)
    finite = np.isfinite(roots)
    real = finite & (np.abs(roots.imag) <= 1e-9 * np.abs(roots))
    values = roots.real[real]
    return np.sort(values[values > 0.0])


def boundary_of_operators(
    operators: ModalOperators,
    lambda_max: float,
    *,
    scan_points: int = 2000,
    rtol: float = 1e-10,
) -> StabilityBoundary:
    """Stability boundary of the modal system (see module docstring); λ_max in N.

    scan_points: uniform λ samples on (0, λ_max], refined near close approaches of two κ;
    rtol: relative tolerance on the boundary λ.
    """
    lam_max = float(lambda_max)
    if not math.isfinite(lam_max) or lam_max <= 0.0:
        raise InputError(f"lambda_max = {lambda_max!r}: must be finite and > 0 N")
    if scan_points < 2:
        raise InputError(f"scan_points = {scan_points}: must be >= 2")
    keep = retained_modes(operators)
    if not np.any(keep):
        return StabilityBoundary(
            None, None, "no mode feeds back on the loads", None, lam_max, rtol
        )
    if operators.damped:
        return _damped_boundary(operators, lam_max, scan_points, rtol)
    omega2_max = float(np.max(np.asarray(operators.frequencies)[keep] ** 2))
    a_norm = float(np.max(np.abs(np.asarray(operators.stiffness)[np.ix_(keep, keep)])))
    # Ω² and A on the retained modes, formed once: assess runs a few hundred times a boundary
    # (a Monte Carlo study runs thousands of boundaries), and the same sum diag(Ω²) + λA gives
    # the same eigenvalues as stiffness_eigenvalues, bit for bit.
    omega2_diag = np.diag(np.asarray(operators.frequencies)[keep] ** 2)
    a_kept = np.asarray(operators.stiffness)[np.ix_(keep, keep)]

    def assess(lam: float) -> tuple[Kind | None, float, NDArray[np.complex128]]:
        kappa = np.linalg.eigvals(omega2_diag + lam * a_kept).astype(complex)
        scale = max(omega2_max, lam * a_norm, float(np.max(np.abs(kappa))), 1e-300)
        kind, freq = _classify(kappa, scale)
        return kind, freq, kappa

    found = "scan"
    roots = _divergence_roots(operators, keep)
    roots = roots[roots <= lam_max]
    tiny = lam_max * 1e-9
    grid = np.unique(
        np.concatenate(
            (
                np.linspace(lam_max / scan_points, lam_max, scan_points),
                roots * (1.0 + 1e-7),
                roots * (1.0 - 1e-7),
                [tiny],
            )
        )
    )
    grid = grid[(grid > 0.0) & (grid <= lam_max)]
    if assess(float(grid[0]))[0] is not None:
        kind, freq, _ = assess(float(grid[0]))
        return StabilityBoundary(
            0.0,
            kind,
            f"unstable for every λ > 0 (already at λ = {grid[0]:.3g} N): statically unstable",
            freq,
            lam_max,
            rtol,
        )

    lower = float(grid[0])
    upper: float | None = None
    gaps = [_relative_gap(assess(lower)[2])]
    for index in range(1, grid.size):
        lam = float(grid[index])
        kind, _, kappa = assess(lam)
        if kind is not None:
            upper = lam
            break
        gaps.append(_relative_gap(kappa))
        # Every local minimum of the gap between two κ may hide a coalescence narrower than the
        # grid: probe it with a bounded minimisation of the gap (a few dozen eigenvalue calls).
        if index >= 2 and math.isfinite(gaps[-2]) and gaps[-3] > gaps[-2] <= gaps[-1]:
            probe = _probe_coalescence(assess, float(grid[index - 2]), lam)
            if probe is not None:
                lower, upper = float(grid[index - 2]), probe
                found = "gap probe"
                break
        lower = lam
    if upper is None:
        return StabilityBoundary(
            None,
            None,
            f"neutrally stable for 0 < λ <= {lam_max:g} N (scan of {grid.size} λ, exact "
            "divergence roots included)",
            None,
            lam_max,
            rtol,
        )
    # Bisect on the verdict: [lower, upper] holds a stable and an unstable λ.
    while upper - lower > rtol * upper:
        middle = 0.5 * (lower + upper)
        if assess(middle)[0] is None:
            lower = middle
        else:
            upper = middle
    kind, _, kappa = assess(upper)
    if kind == "divergence":
        exact = roots[(roots >= lower * (1 - 1e-6)) & (roots <= upper * (1 + 1e-6))]
        boundary = float(exact[0]) if exact.size else upper
        frequency = 0.0
        how = "det(Ω² + λA) = 0, exact root"
    else:
        boundary = 0.5 * (lower + upper)
        # The coalescence frequency: where the pair meets, just below the boundary.
        kappa_below = assess(lower)[2]
        pair = np.sort(kappa_below.real)
        gaps_below = np.diff(pair)
        meet = int(np.argmin(gaps_below)) if gaps_below.size else 0
        frequency = math.sqrt(max(0.5 * (pair[meet] + pair[min(meet + 1, pair.size - 1)]), 0.0))
        how = "coalescence of two real κ, bisection"
    return StabilityBoundary(
        boundary,
        kind,
        f"{kind} at λ = {boundary:.6g} N ({how}; found by {found})",
        frequency,
        lam_max,
        rtol,
    )


def _probe_coalescence(assess: Any, left: float, right: float) -> float | None:
    """Minimise the κ gap on [left, right] (N); an unstable λ met on the way, or None."""
    hit: list[float] = []

    def gap(lam: float) -> float:
        kind, _, kappa = assess(lam)
        if kind is not None:
            hit.append(lam)
            return -1.0
        return _relative_gap(kappa)

    scipy.optimize.minimize_scalar(
        gap, bounds=(left, right), method="bounded", options={"xatol": 1e-9 * right}
    )
    return min(hit) if hit else None


# With the aerodynamic damping, an eigenvalue s counts as unstable when Re s exceeds this fraction
# of the largest |s|: the neutral roots (the flight-path mode, rigid heave and pitch together,
# has s = 0 for every λ) sit at round-off, ~1e-16 of it.
_GROWTH_RTOL = 1e-9


def _growth(operators: ModalOperators, lam: float) -> tuple[float, complex, float]:
    """(largest Re s, the eigenvalue with it, the threshold of instability) at λ (N)."""
    eig = state_eigenvalues(operators, lam)
    worst = eig[int(np.argmax(eig.real))]
    threshold = _GROWTH_RTOL * max(float(np.max(np.abs(eig))), 1e-300)
    return float(worst.real), complex(worst), threshold


def _damped_boundary(
    operators: ModalOperators, lam_max: float, scan_points: int, rtol: float
) -> StabilityBoundary:
    """The boundary with the aerodynamic damping: the smallest λ where the largest real part of
    the state eigenvalues crosses zero (a scan, a probe at every local maximum below zero, then
    bisection on the verdict); "divergence" when the crossing root is real, else "flutter"."""

    def unstable(lam: float) -> bool:
        real, _, threshold = _growth(operators, lam)
        return real > threshold

    grid = np.unique(np.concatenate((np.linspace(lam_max / scan_points, lam_max, scan_points),
                                     [lam_max * 1e-9])))
    if unstable(float(grid[0])):
        _, root, _ = _growth(operators, float(grid[0]))
        kind: Kind = "divergence" if root.imag == 0.0 else "flutter"
        return StabilityBoundary(
            0.0, kind,
            f"unstable for every λ > 0 (already at λ = {grid[0]:.3g} N): statically unstable",
            abs(root.imag), lam_max, rtol)
    lower, upper, found = float(grid[0]), None, "scan"
    history = [_growth(operators, lower)[0]]
    for index in range(1, grid.size):
        lam = float(grid[index])
        real, _, threshold = _growth(operators, lam)
        if real > threshold:
            upper = lam
            break
        history.append(real)
        # A local maximum of the largest real part may hide an instability window narrower
        # than the grid: probe it with a bounded maximisation.
        if index >= 2 and history[-3] < history[-2] >= history[-1]:
            left, right = float(grid[index - 2]), lam
            hit: list[float] = []

            def negative_growth(x: float, hit: list[float] = hit) -> float:
                real, _, threshold = _growth(operators, x)
                if real > threshold:
                    hit.append(x)
                return -real

            scipy.optimize.minimize_scalar(negative_growth, bounds=(left, right),
                                           method="bounded", options={"xatol": 1e-9 * right})
            if hit:
                lower, upper, found = left, min(hit), "probe of a local maximum"
                break
        lower = lam
    if upper is None:
        return StabilityBoundary(
            None, None,
            f"asymptotically stable for 0 < λ <= {lam_max:g} N with aerodynamic damping (scan "
            f"of {grid.size} λ)", None, lam_max, rtol)
    while upper - lower > rtol * upper:
        middle = 0.5 * (lower + upper)
        if unstable(middle):
            upper = middle
        else:
            lower = middle
    _, root, threshold = _growth(operators, upper)
    kind = "divergence" if abs(root.imag) <= threshold else "flutter"
    frequency = 0.0 if kind == "divergence" else abs(root.imag)
    boundary = 0.5 * (lower + upper)
    how = "a real root through s = 0" if kind == "divergence" else "a complex pair through Re s = 0"
    return StabilityBoundary(
        boundary, kind,
        f"{kind} at λ = {boundary:.6g} N with aerodynamic damping ({how}, bisection; found by "
        f"{found})", frequency, lam_max, rtol)


def stability_boundary(
    basis: ModalBasisLike,
    loads: StationLoads,
    lambda_max: float,
    *,
    scan_points: int = 2000,
    rtol: float = 1e-10,
    flight_speed: float | None = None,
    matrices: ModalAeroMatrices | None = None,
) -> StabilityBoundary:
    """The exact stability boundary for a modal basis and station load slopes.

    The smallest λ in (0, λ_max] (N) at which q̈ + λC q̇ + (Ω² + λA) q = 0, rigid translation
    dropped, has an eigenvalue with a positive real part: ``kind`` "divergence" when a real
    eigenvalue crosses zero, "flutter" when a complex pair crosses (without damping: two
    eigenvalues of Ω² + λA coalesce); ``lambda_N`` None (with ``reason``) when none is found up
    to λ_max. ``rtol``: relative tolerance on λ. ``flight_speed`` U∞ (m/s): with the aerodynamic
    damping C = G yᵀ/U∞; None: without (C = 0, the paper's model). ``matrices``: the
    coupling's generalised aerodynamic matrices for A and C (None: the strip loads).
    """
    return boundary_of_operators(
        modal_operators(basis, loads, flight_speed, matrices), lambda_max,
        scan_points=scan_points,
        rtol=rtol,
    )
