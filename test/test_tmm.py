"""Transfer matrix method of the lumped free-free beam, checked against closed forms and the
independent lumped finite-element eigen-solve (docs/conventions.md §2)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from launchdiv_ros.core import fe_beam, tmm
from launchdiv_ros.core.modal import compare_bases, modal_basis
from launchdiv_ros.core.vehicle import Structure


def random_structure(rng: np.random.Generator, n: int, inertia: str = "positive") -> Structure:
    """A non-uniform model: spans 0.2–1 m, masses 5–50 kg, EI 1e5–1e7 N·m²."""
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, n - 1))]) + 0.1
    mass = rng.uniform(5.0, 50.0, n)
    if inertia == "positive":
        rotary = rng.uniform(0.05, 2.0, n)
    elif inertia == "zero":
        rotary = np.zeros(n)
    else:  # mixed
        rotary = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(0.05, 2.0, n))
    return Structure(x=x, mass=mass, rotary_inertia=rotary,
                     flexural_rigidity=rng.uniform(1e5, 1e7, n - 1))


def uniform_structure(n: int, length: float = 3.0, mass_per_length: float = 20.0,
                      rigidity: float = 4e5) -> Structure:
    """N equal lumps at segment centres: m = m̄L/N, J = m (L/N)²/12 (docs/conventions.md §2)."""
    seg = length / n
    x = (np.arange(n) + 0.5) * seg
    m = mass_per_length * seg
    return Structure(x=x, mass=np.full(n, m), rotary_inertia=np.full(n, m * seg**2 / 12.0),
                     flexural_rigidity=np.full(n - 1, rigidity))


def aligned_shape_error(tmm_shape: np.ndarray, fe_shape: np.ndarray) -> float:
    sign = 1.0 if np.dot(tmm_shape, fe_shape) >= 0.0 else -1.0
    return float(np.max(np.abs(tmm_shape - sign * fe_shape)) / np.max(np.abs(fe_shape)))


# --- the matrices ------------------------------------------------------------------------------


def test_field_matrix_is_the_static_beam_solution_and_composes() -> None:
    L, EI = 0.7, 3.3e5
    F = tmm.field_matrix(L, EI)
    # Cantilever tip under a tip load: deflection P L³/(3EI) when M(0) = −P L, V = P.
    P = 120.0
    tip = F @ np.array([0.0, 0.0, -P * L, P])
    assert tip[0] == pytest.approx(-P * L**3 / (3 * EI), rel=1e-14)
    assert tip[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(tmm.field_matrix(0.3, EI) @ tmm.field_matrix(0.4, EI), F,
                               rtol=1e-14, atol=1e-18)
    assert np.linalg.det(F) == pytest.approx(1.0, rel=1e-14)


def test_point_matrix_carries_the_inertia_loads() -> None:
    P = tmm.point_matrix(mass=2.0, rotary_inertia=0.5, omega=3.0)
    after = P @ np.array([0.1, 0.2, 0.0, 0.0])
    assert after[3] == pytest.approx(2.0 * 9.0 * 0.1)
    assert after[2] == pytest.approx(-0.5 * 9.0 * 0.2)
    np.testing.assert_allclose(after[:2], [0.1, 0.2])


def test_determinant_vanishes_at_the_fe_frequencies_and_signs_agree() -> None:
    rng = np.random.default_rng(7)
    s = random_structure(rng, 6)
    fe = fe_beam.fe_modes(s)
    model = tmm.TransferModel(s)
    roots = np.sqrt(fe.omega_squared[2:])
    # Δ changes sign across every FE frequency (to 1e-9 relative): the two models agree.
    for w in roots:
        left = tmm.frequency_determinant(s, w * (1.0 - 1e-9))
        right = tmm.frequency_determinant(s, w * (1.0 + 1e-9))
        assert left * right < 0.0
    # The scaled determinant has the sign of the physical one everywhere else.
    probe = np.geomspace(roots[0] * 0.5, roots[-1] * 1.5, 60)
    physical = np.sign([tmm.frequency_determinant(s, w) for w in probe])
    scaled = np.sign(model.scaled_determinant_nd(probe**2 / model.s_ref))
    np.testing.assert_array_equal(physical, scaled)
    # Exactly one sign change between consecutive roots: the roots are simple.
    mids = np.sqrt(roots[:-1] * roots[1:])
    assert np.all(np.diff(np.sign(model.scaled_determinant_nd(mids**2 / model.s_ref))) != 0)


def test_eigenvalue_count_matches_eigh() -> None:
    rng = np.random.default_rng(11)
    s = random_structure(rng, 15, inertia="mixed")
    fe = fe_beam.fe_modes(s)
    model = tmm.TransferModel(s)
    w2 = fe.omega_squared
    probes = np.concatenate([0.5 * (w2[2:-1] + w2[3:]), [w2[2] * 0.5, w2[-1] * 2.0]])
    expected = np.searchsorted(w2, probes)
    np.testing.assert_array_equal(model.count_below_nd(probes / model.s_ref), expected)
    assert model.count_below_nd(np.array([w2[-1] * 10 / model.s_ref]))[0] == s.degrees_of_freedom


# --- against the finite-element solve ------------------------------------------------------------


@pytest.mark.parametrize(("seed", "n", "inertia"), [
    (1, 4, "positive"), (2, 9, "positive"), (3, 17, "positive"), (4, 30, "positive"),
    (5, 12, "zero"), (6, 25, "zero"), (7, 14, "mixed"), (8, 22, "mixed"),
])
def test_tmm_matches_fe_every_mode(seed: int, n: int, inertia: str) -> None:
    rng = np.random.default_rng(seed)
    s = random_structure(rng, n, inertia)
    t = modal_basis(s, method="tmm")
    f = modal_basis(s, method="fe")
    assert t.count == f.count == s.degrees_of_freedom
    np.testing.assert_allclose(t.frequencies[2:], f.frequencies[2:], rtol=1e-8, atol=0)
    L = float(np.mean(np.diff(s.x)))
    for k in range(2, t.count):
        shape_t = np.concatenate([t.deflection[k], t.slope[k] * L])
        shape_f = np.concatenate([f.deflection[k], f.slope[k] * L])
        assert aligned_shape_error(shape_t, shape_f) < 1e-6, k
        # Internal forces from the TMM state against those of the FE element interpolation.
        scale = np.max(np.abs(f.moment[k]))
        np.testing.assert_allclose(t.moment[k], f.moment[k], atol=1e-6 * scale)
        scale = np.max(np.abs(f.shear[k]))
        np.testing.assert_allclose(t.shear[k], f.shear[k], atol=1e-6 * scale)


def test_orthogonality_with_the_fe_matrices() -> None:
    rng = np.random.default_rng(21)
    s = random_structure(rng, 20)
    basis = modal_basis(s)
    phi = np.zeros((basis.count, 2 * s.x.size))
    phi[:, 0::2], phi[:, 1::2] = basis.deflection, basis.slope
    K, M = fe_beam.stiffness_matrix(s), fe_beam.mass_matrix(s)
    np.testing.assert_allclose(phi @ M @ phi.T, np.eye(basis.count), atol=1e-9)
    stiffness = phi @ K @ phi.T
    w2 = basis.frequencies**2
    np.testing.assert_allclose(stiffness, np.diag(w2), atol=1e-9 * w2.max())


# --- closed forms ----------------------------------------------------------------------------


def free_free_beta_l(count: int) -> np.ndarray:
    """Roots of cos β cosh β = 1 (β > 0), to full precision."""
    roots = []
    for n in range(1, count + 1):
        guess = (n + 0.5) * math.pi
        roots.append(brentq(lambda b: math.cos(b) * math.cosh(b) - 1.0, guess - 0.4, guess + 0.4,
                            xtol=1e-15))
    return np.array(roots)


def test_uniform_beam_converges_to_the_continuous_free_free_beam() -> None:
    length, mbar, EI = 3.0, 20.0, 4e5
    beta_l = free_free_beta_l(3)
    assert beta_l[0] == pytest.approx(4.730041, abs=1e-6)
    exact = beta_l**2 * math.sqrt(EI / (mbar * length**4))
    errors = {}
    for n in (25, 50, 100, 200):
        basis = modal_basis(uniform_structure(n, length, mbar, EI), count=5)
        errors[n] = np.abs(basis.frequencies[2:5] / exact - 1.0)
    # O(1/N²): halving the lump size divides the error by 4.
    for n in (25, 50, 100):
        ratio = errors[n] / errors[2 * n]
        np.testing.assert_allclose(ratio, 4.0, rtol=0.05)
    assert np.all(errors[200] < 1e-3)
    assert errors[200][0] < 1e-4


def test_rigid_modes_are_exact() -> None:
    rng = np.random.default_rng(3)
    s = random_structure(rng, 8)
    basis = modal_basis(s, count=4)
    assert basis.frequencies[0] == 0.0 and basis.frequencies[1] == 0.0
    total = float(np.sum(s.mass))
    np.testing.assert_allclose(basis.deflection[0], 1.0 / math.sqrt(total), rtol=1e-15)
    np.testing.assert_array_equal(basis.slope[0], 0.0)
    x_cg = float(np.dot(s.mass, s.x) / total)
    pitch = 1.0 / math.sqrt(float(np.dot(s.mass, (s.x - x_cg) ** 2) + np.sum(s.rotary_inertia)))
    np.testing.assert_allclose(basis.deflection[1], -(s.x - x_cg) * pitch, rtol=1e-14)
    np.testing.assert_allclose(basis.slope[1], -pitch, rtol=1e-15)
    # Both are in the null space of K (no strain energy).
    K = fe_beam.stiffness_matrix(s)
    for k in (0, 1):
        phi = np.zeros(2 * s.x.size)
        phi[0::2], phi[1::2] = basis.deflection[k], basis.slope[k]
        assert np.max(np.abs(K @ phi)) < 1e-9 * np.max(np.abs(K)) * np.max(np.abs(phi))


def test_zero_rotary_inertia_has_n_degrees_of_freedom() -> None:
    rng = np.random.default_rng(9)
    s = random_structure(rng, 40, inertia="zero")
    assert tmm.degrees_of_freedom(s) == 40
    basis = modal_basis(s)
    assert basis.count == 40
    fe = fe_beam.fe_modes(s)
    np.testing.assert_allclose(basis.frequencies[2:] ** 2, fe.omega_squared[2:], rtol=1e-8)
    with pytest.raises(Exception, match="between 2"):
        modal_basis(s, count=41)


# --- hard cases --------------------------------------------------------------------------------


def symmetric_four(inertia: float) -> Structure:
    n = 4
    return Structure(x=np.arange(n) * 1.0, mass=np.ones(n), rotary_inertia=np.full(n, inertia),
                     flexural_rigidity=np.ones(n - 1))


def crossing_inertia() -> float:
    """J at which the two highest modes of the symmetric 4-lump beam (one symmetric, one
    antisymmetric) cross: an exact double root up to the last bit of J."""

    def signed_gap(j: float) -> float:
        fe = fe_beam.fe_modes(symmetric_four(j))
        values, shapes = fe.omega_squared[-2:], fe.shapes[-2:, 0::2]
        symmetric = [float(np.dot(v, v[::-1])) > 0.0 for v in shapes]
        sym = values[0] if symmetric[0] else values[1]
        anti = values[1] if symmetric[0] else values[0]
        return float(sym - anti)

    return brentq(signed_gap, 0.24, 0.25, xtol=1e-17, rtol=8.9e-16)


def test_double_root_gives_two_mass_orthonormal_shapes() -> None:
    s = symmetric_four(crossing_inertia())
    fe = fe_beam.fe_modes(s)
    assert (fe.omega_squared[-1] - fe.omega_squared[-2]) / fe.omega_squared[-1] < 1e-13
    basis = modal_basis(s)
    assert basis.count == 8
    np.testing.assert_allclose(basis.frequencies[2:] ** 2, fe.omega_squared[2:], rtol=1e-9)
    np.testing.assert_allclose(basis.generalised_mass(s), np.eye(8), atol=1e-9)
    # The pair spans the FE pair's plane (their shapes are not unique individually).
    phi = np.zeros((2, 8))
    phi[:, 0::2], phi[:, 1::2] = basis.deflection[-2:], basis.slope[-2:]
    plane = fe.shapes[-2:]
    projector = plane.T @ np.linalg.pinv(plane.T)
    np.testing.assert_allclose(projector @ phi.T, phi.T, atol=1e-8)
    # Asking for 7 modes cuts through the double root: exactly 7, still orthonormal.
    cut = modal_basis(s, count=7)
    assert cut.count == 7
    np.testing.assert_allclose(cut.generalised_mass(s), np.eye(7), atol=1e-9)


@pytest.mark.parametrize("offset", [1e-12, 1e-9, 1e-6])
def test_near_degenerate_pair_both_found(offset: float) -> None:
    s = symmetric_four(crossing_inertia() * (1.0 + offset))
    fe = fe_beam.fe_modes(s)
    gap = (fe.omega_squared[-1] - fe.omega_squared[-2]) / fe.omega_squared[-1]
    assert 0.0 < gap < 1e-5
    basis = modal_basis(s)
    np.testing.assert_allclose(basis.frequencies[2:] ** 2, fe.omega_squared[2:], rtol=1e-9)
    assert basis.frequencies[-1] > basis.frequencies[-2]
    # Alone, each shape of a close pair is only good to about eps/gap; the Rayleigh–Ritz
    # rotation of the pair's plane restores orthogonality in both M and K.
    np.testing.assert_allclose(basis.generalised_mass(s), np.eye(8), atol=1e-9)
    phi = np.zeros((8, 8))
    phi[:, 0::2], phi[:, 1::2] = basis.deflection, basis.slope
    stiffness = phi @ fe_beam.stiffness_matrix(s) @ phi.T
    w2 = basis.frequencies**2
    np.testing.assert_allclose(stiffness, np.diag(w2), atol=1e-9 * w2.max())


def test_400_stations_keep_every_root() -> None:
    rng = np.random.default_rng(400)
    s = random_structure(rng, 400)
    basis = modal_basis(s)
    assert basis.count == 800 == s.degrees_of_freedom
    w2 = basis.frequencies[2:] ** 2
    assert np.all(np.diff(w2) > 0.0)
    fe = fe_beam.fe_modes(s)
    # eigh's error is absolute, ~eps·ω²_max: the tolerance of the comparison says so.
    np.testing.assert_allclose(w2, fe.omega_squared[2:], rtol=1e-8,
                               atol=1e3 * np.finfo(float).eps * fe.omega_squared[-1])
    # Between consecutive roots the independent eigenvalue count steps by exactly one.
    model = tmm.TransferModel(s)
    probes = np.concatenate([[w2[0] / 2], np.sqrt(w2[:-1] * w2[1:]), [w2[-1] * 2]])
    np.testing.assert_array_equal(model.count_below_nd(probes / model.s_ref), np.arange(2, 801))
    np.testing.assert_allclose(basis.generalised_mass(s), np.eye(800), atol=1e-9)


def test_400_stations_zero_inertia() -> None:
    rng = np.random.default_rng(401)
    s = random_structure(rng, 400, inertia="zero")
    basis = modal_basis(s)
    assert basis.count == 400
    fe = fe_beam.fe_modes(s)
    np.testing.assert_allclose(basis.frequencies[2:] ** 2, fe.omega_squared[2:], rtol=1e-8,
                               atol=1e3 * np.finfo(float).eps * fe.omega_squared[-1])


def test_a_lost_root_is_an_error_not_fewer_modes(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    s = random_structure(rng, 10)
    fe = fe_beam.fe_modes(s)
    model = tmm.TransferModel(s)
    hide_above = fe.omega_squared[6] / model.s_ref
    honest = tmm.TransferModel.count_below_nd

    def lossy(self: tmm.TransferModel, s_nd: np.ndarray) -> np.ndarray:
        counts = honest(self, s_nd)
        return counts - (np.asarray(s_nd) > hide_above)

    monkeypatch.setattr(tmm.TransferModel, "count_below_nd", lossy)
    with pytest.raises(tmm.RootCountError):
        modal_basis(s)


def test_a_missing_sign_change_falls_back_to_the_count(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(6)
    s = random_structure(rng, 8)
    reference = modal_basis(s)

    def no_sign(model: tmm.TransferModel, lo: np.ndarray, hi: np.ndarray,
                others: np.ndarray | None = None) -> np.ndarray:
        return np.full(lo.size, np.nan)

    monkeypatch.setattr(tmm, "_refine_roots", no_sign)
    fallback = modal_basis(s)
    np.testing.assert_allclose(fallback.frequencies, reference.frequencies, rtol=1e-12)


def test_fe_matches_dense_eigh_of_the_assembled_matrices() -> None:
    rng = np.random.default_rng(12)
    s = random_structure(rng, 7)
    K, M = fe_beam.stiffness_matrix(s), fe_beam.mass_matrix(s)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=0)
    values = scipy.linalg.eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(fe_beam.fe_modes(s).omega_squared[2:], values[2:], rtol=1e-12)


def test_structure_like_protocol_accepts_plain_arrays() -> None:
    plain = SimpleNamespace(x=np.array([0.0, 1.0, 2.5]), mass=np.array([1.0, 2.0, 1.5]),
                            rotary_inertia=np.array([0.1, 0.2, 0.1]),
                            flexural_rigidity=np.array([1e4, 2e4]))
    basis = modal_basis(plain)
    np.testing.assert_allclose(basis.frequencies[2:] ** 2,
                               fe_beam.fe_modes(plain).omega_squared[2:], rtol=1e-10)


# --- beyond eigh: an extended-precision reference ------------------------------------------------

LONG = np.longdouble


def extended_count(s: Structure, shift: np.ndarray) -> np.ndarray:
    """Eigenvalues of (K, M) below each shift, by block LDLᵀ in long double (an independent,
    test-only Sturm count: eigh's low modes lose ~eps·ω²_max/ω² of relative accuracy)."""
    n = s.x.size
    L, e = np.diff(np.asarray(s.x, LONG)), np.asarray(s.flexural_rigidity, LONG)
    kyy, kyp, kpp, kpf = 12 * e / L**3, 6 * e / L**2, 4 * e / L, 2 * e / L
    base = np.zeros((n, 3), LONG)
    base[:-1] += np.stack([kyy, kyp, kpp], -1)
    base[1:] += np.stack([kyy, -kyp, kpp], -1)
    m, j, sh = (np.asarray(v, LONG) for v in (s.mass, s.rotary_inertia, shift))
    negatives = np.zeros(sh.size, dtype=int)
    schur = np.zeros((3, sh.size), LONG)
    for i in range(n):
        a, b, c = base[i, 0] - m[i] * sh - schur[0], base[i, 1] - schur[1], \
            base[i, 2] - j[i] * sh - schur[2]
        det = a * c - b * b
        negatives += (det < 0) + 2 * ((det > 0) & (a < 0))
        if i < n - 1:
            c00, c01, c10, c11 = -kyy[i], kyp[i], -kyp[i], kpf[i]
            schur = np.stack([(c10 * c10 * a - 2 * c00 * c10 * b + c00 * c00 * c) / det,
                              (c10 * c11 * a - (c00 * c11 + c10 * c01) * b + c00 * c01 * c) / det,
                              (c11 * c11 * a - 2 * c01 * c11 * b + c01 * c01 * c) / det])
    return negatives


def extended_eigenvalues(s: Structure, guess: np.ndarray) -> np.ndarray:
    numbers = np.arange(2, guess.size + 2)
    lo, hi = np.asarray(guess * (1 - 1e-6), LONG), np.asarray(guess * (1 + 1e-6), LONG)
    assert np.all(extended_count(s, lo) <= numbers) and np.all(extended_count(s, hi) > numbers)
    for _ in range(70):
        mid = (lo + hi) / 2
        above = extended_count(s, mid) > numbers
        hi, lo = np.where(above, mid, hi), np.where(above, lo, mid)
    return ((lo + hi) / 2).astype(float)


def test_tmm_beats_eigh_on_a_stiff_spectrum() -> None:
    """ω² spread ~1e12: eigh's lowest modes are off by ~1e-6; the TMM stays near round-off."""
    rng = np.random.default_rng(42)
    n = 60
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 1.0, n - 1))])
    mass = 10 ** rng.uniform(0, 2, n)
    s = Structure(x=x, mass=mass, rotary_inertia=mass * 1e-4,
                  flexural_rigidity=10 ** rng.uniform(4, 7, n - 1))
    basis = modal_basis(s)
    w2 = basis.frequencies[2:] ** 2
    spread = w2[-1] / w2[0]
    assert spread > 1e10
    reference = extended_eigenvalues(s, w2)
    long_eps = float(np.finfo(LONG).eps)
    tol = max(1e-10, 1e3 * long_eps * spread)
    np.testing.assert_allclose(w2, reference, rtol=tol)
    fe = fe_beam.fe_modes(s).omega_squared[2:]
    assert np.max(np.abs(fe / reference - 1)) > 10 * np.max(np.abs(w2 / reference - 1))


def test_tiny_rotary_inertia_all_modes() -> None:
    """J = 1e-14 kg·m² (ω² spread ~1e19): every mode is still found, to round-off."""
    x = np.linspace(0.2, 3.5, 10)
    mass = np.linspace(3.0, 15.0, 10)
    s = Structure(x=x, mass=mass, rotary_inertia=np.full(10, 1e-14),
                  flexural_rigidity=np.full(9, 2.5e5))
    basis = modal_basis(s)
    assert basis.count == 20
    w2 = basis.frequencies[2:] ** 2
    np.testing.assert_allclose(w2, extended_eigenvalues(s, w2), rtol=1e-12)
    # Nine modes of a practically massless-rotation model match the J = 0 model.
    zero = modal_basis(Structure(x=x, mass=mass, rotary_inertia=np.zeros(10),
                                 flexural_rigidity=np.full(9, 2.5e5)), count=9)
    np.testing.assert_allclose(basis.frequencies[2:9], zero.frequencies[2:9], rtol=1e-9)


def test_hopeless_rotary_inertia_is_a_clear_error() -> None:
    x = np.linspace(0.2, 3.5, 10)
    s = Structure(x=x, mass=np.full(10, 5.0), rotary_inertia=np.full(10, 1e-20),
                  flexural_rigidity=np.full(9, 2.5e5))
    assert modal_basis(s, count=9).count == 9  # the useful modes are fine
    with pytest.raises(tmm.RootCountError, match="set them to 0"):
        modal_basis(s)


# --- the compiled kernels against the vectorised numpy formulation ---------------------------


@pytest.mark.parametrize(("n", "inertia"), [(12, "positive"), (60, "mixed"), (200, "zero")])
def test_compiled_kernels_match_the_numpy_formulation(n: int, inertia: str) -> None:
    """Δ, Δ/Δ', the count and the mode states of both paths agree to round-off."""
    rng = np.random.default_rng(n)
    s = random_structure(rng, n, inertia)
    model = tmm.TransferModel(s)
    kernels = tmm._kernels()
    fe = fe_beam.fe_modes(s).omega_squared[2:] / model.s_ref
    # Trial points between and near the roots (beyond the round-off of the low ones, where the
    # count itself is ambiguous), over the whole spectrum and beyond it.
    trial = np.concatenate([np.geomspace(1e-6 * fe[0], 10 * fe[-1], 300),
                            fe * (1 + 1e-6), fe * (1 - 1e-6)])
    value, slope = kernels.plucker_determinant(model._field_compounds, model._mu, model._iota,
                                               trial, True)
    ref_value, ref_slope = model._propagate_numpy(trial, derivative=True)
    # Near a root Δ is a difference of much larger terms; what matters is how far round-off
    # moves the root, |δΔ| / |Δ' s̃|, and the Newton correction Δ/Δ' relative to s̃.
    assert np.max(np.abs(value - ref_value) / np.abs(ref_slope * trial)) < 1e-12
    assert np.max(np.abs(value / slope - ref_value / ref_slope) / trial) < 1e-11
    assert np.array_equal(np.sign(value), np.sign(ref_value))
    counts = kernels.eigenvalue_count(model._block_base_flat, model._block_mass_flat,
                                      model._schur, trial)
    assert np.array_equal(counts, model._count_below_numpy(trial))
    roots = tmm.elastic_modes(s, fe.size).omega ** 2 / model.s_ref
    compiled = model._mode_states(roots, pair=False, stored=False)
    reference = model._mode_states(roots, pair=False, stored=True)
    # Shapes come unnormalised (the null vector's scale and sign are arbitrary): fit the scale.
    y, y_ref = compiled.deflection, reference.deflection
    scale = (np.sum(y * y_ref, axis=1) / np.sum(y * y, axis=1))[:, None]
    for field, field_ref in zip(compiled.arrays()[:4], reference.arrays()[:4], strict=True):
        peak = np.max(np.abs(field_ref), axis=1, keepdims=True)
        assert np.max(np.abs(scale * field - field_ref) / peak) < 1e-10
    assert np.all(compiled.residual < 1e-9) and np.all(reference.residual < 1e-9)


def test_compiled_meeting_station_minimises_its_criterion() -> None:
    """The compiled meeting station minimises |det W| / σ₃² as the numpy formula gives it
    (det W by the Laplace expansion in Plücker coordinates), to round-off."""
    rng = np.random.default_rng(3)
    s = random_structure(rng, 40)
    model = tmm.TransferModel(s)
    roots = tmm.elastic_modes(s, 78).omega ** 2 / model.s_ref
    station, _, usable = tmm._kernels().shooting_meet(model._fields, model._inverse_fields,
                                                      model._mu, model._iota, roots)
    assert np.all(usable)
    q_nose, _ = model._sweep(roots, from_nose=True)
    q_tail, _ = model._sweep(roots, from_nose=False)
    nose, tail = tmm._compound2_columns(q_nose), tmm._compound2_columns(q_tail)
    det_w = np.abs(nose[0] * tail[5] - nose[1] * tail[4] + nose[2] * tail[3]
                   + nose[3] * tail[2] - nose[4] * tail[1] + nose[5] * tail[0])
    c = np.einsum("naik,nabk->nibk", q_nose, q_tail)
    c2 = np.linalg.svd(np.moveaxis(c, -1, 1), compute_uv=False)[..., 1]  # (N, K)
    criterion = det_w / np.maximum(1.0 - c2, np.finfo(float).tiny)
    chosen = criterion[station, np.arange(roots.size)]
    # At the best stations |det W| (≤ 1, orthonormal columns) is round-off: the two paths'
    # planes differ by ulps, so the choice is optimal to that round-off.
    assert np.all(chosen <= criterion.min(axis=0) + 1e-14)
    assert np.mean(criterion.min(axis=0)) < 1e-12 < np.mean(criterion)


@pytest.mark.parametrize("compiled_stations", [0, 10**6])
def test_either_path_gives_every_mode(monkeypatch: pytest.MonkeyPatch,
                                      compiled_stations: int) -> None:
    """Compiled (threshold 0) or numpy: the same modes as the FE model."""
    monkeypatch.setattr(tmm, "COMPILED_STATIONS", compiled_stations)
    rng = np.random.default_rng(8)
    s = random_structure(rng, 30, "mixed")
    check = compare_bases(modal_basis(s), modal_basis(s, method="fe"))
    assert check.frequency_ok and check.shape_ok
