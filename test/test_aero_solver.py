"""Panel solver against closed forms (docs/conventions.md §6): sphere, 6:1 spheroid, Göthert rule.

Coarse meshes only (each solve well under a second). Tolerances are stated per check and were
set from the measured discretisation error with a margin of about 1.5–2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from launchdiv_ros.core.aero import solve_flow, unit_solution
from launchdiv_ros.core.aero.influence import (
    FAR_FIELD_FACTOR,
    doublet_exact,
    influence_block,
    source_exact,
)
from launchdiv_ros.core.aero.mesh import mesh_body_of_revolution
from launchdiv_ros.core.aero.solver import (
    cache_info,
    clear_cache,
    pressure_coefficient_isentropic,
)
from launchdiv_ros.core.errors import InputError, MeshError, UnsupportedError


def spheroid_constants(a: float, b: float) -> tuple[float, float]:
    """k₁, k₂ of the prolate spheroid x²/a² + r²/b² = 1 (docs/conventions.md §6)."""
    e = math.sqrt(1.0 - (b / a) ** 2)
    log = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (log / 2.0 - e)
    beta0 = 1.0 / (e * e) - (1.0 - e * e) * log / (2.0 * e**3)
    return alpha0 / (2.0 - alpha0), beta0 / (2.0 - beta0)


def spheroid_mesh(a: float, b: float, rings: int, circumferential: int):
    """A closed spheroid from the nose tip (x = 0) to x = 2a, stations clustered at the poles."""
    t = np.linspace(0.0, math.pi, rings + 1)
    x = a * (1.0 - np.cos(t))
    r = b * np.sin(t)
    r[0] = r[-1] = 0.0
    return mesh_body_of_revolution(x, r, "closed", circumferential)


def polar_angle(mesh, centre: float) -> np.ndarray:
    c = mesh.centroids - np.array([centre, 0.0, 0.0])
    return np.arccos(np.clip(c[:, 0] / np.linalg.norm(c, axis=1), -1.0, 1.0))


def test_spheroid_constants_match_the_closed_forms():
    k1, k2 = spheroid_constants(6.0, 1.0)
    assert k1 == pytest.approx(0.045183, abs=2e-6)
    assert k2 == pytest.approx(0.917123, abs=2e-6)


def test_influence_kernels_against_quadrature():
    """Exact source/doublet panel integrals vs a 400×400 midpoint quadrature (off the panel)."""
    corners = np.array([[0, 0, 0], [1, 0, 0.0], [1.2, 0.9, 0], [0.1, 1.0, 0]], dtype=float)
    centroid, normal = corners.mean(axis=0), np.array([0.0, 0.0, 1.0])
    n = 400
    s = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(s, s)
    w = [(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v]
    pts = sum(wk[..., None] * ck for wk, ck in zip(w, corners, strict=True))
    du = (1 - v)[..., None] * (corners[1] - corners[0]) + v[..., None] * (corners[2] - corners[3])
    dv = (1 - u)[..., None] * (corners[3] - corners[0]) + u[..., None] * (corners[2] - corners[1])
    jac = np.linalg.norm(np.cross(du, dv), axis=-1) / n**2
    for p in ([0.5, 0.5, 0.3], [2.0, 1.0, -0.4], [-0.5, 0.3, 0.05]):
        p = np.array(p)
        rel = p - pts
        r = np.linalg.norm(rel, axis=-1)
        src = -(jac / r).sum() / (4 * math.pi)
        dbl = (jac * rel[..., 2] / r**3).sum() / (4 * math.pi)
        assert source_exact(p[None], corners[None], centroid[None], normal[None])[0] == \
            pytest.approx(src, rel=2e-5)
        assert doublet_exact(p[None], corners[None])[0] == pytest.approx(dbl, rel=2e-5, abs=1e-8)
    # The assembled block: far pairs use the point formulas, error O((d/r)²) there.
    far = np.array([[FAR_FIELD_FACTOR * 1.6 + 0.5, 0.4, 0.7]])
    d, s_ = influence_block(far, corners[None], centroid[None], normal[None], np.array([1.02]),
                            np.array([1.6]))
    assert d[0, 0] == pytest.approx(doublet_exact(far, corners[None])[0], rel=0.03)
    assert s_[0, 0] == pytest.approx(
        source_exact(far, corners[None], centroid[None], normal[None])[0], rel=0.01)


def test_closed_mesh_doublet_sums_to_minus_one_inside():
    """Gauss: a closed mesh subtends −4π from inside, 0 from outside (watertight doublets)."""
    mesh = spheroid_mesh(1.0, 0.5, 12, 12)
    inside = np.array([[1.0, 0.1, -0.05], [0.3, 0.0, 0.1]])
    outside = np.array([[3.0, 0.2, 0.1], [1.0, 0.0, 0.7]])
    total_in = doublet_exact(np.repeat(inside, mesh.panel_count, 0),
                             np.tile(mesh.corners, (2, 1, 1))).reshape(2, -1).sum(axis=1)
    total_out = doublet_exact(np.repeat(outside, mesh.panel_count, 0),
                              np.tile(mesh.corners, (2, 1, 1))).reshape(2, -1).sum(axis=1)
    np.testing.assert_allclose(total_in, -1.0, atol=1e-12)
    np.testing.assert_allclose(total_out, 0.0, atol=1e-12)


def sphere_cp_error(rings: int, circumferential: int) -> tuple[float, float]:
    """RMS and max |Cp − (1 − 9/4 sin²θ)| over the panels of a unit sphere."""
    mesh = spheroid_mesh(1.0, 1.0, rings, circumferential)
    flow = solve_flow(mesh, 0.0, 0.0)
    error = flow.cp - (1.0 - 2.25 * np.sin(polar_angle(mesh, 1.0)) ** 2)
    return float(np.sqrt(np.mean(error**2))), float(np.max(np.abs(error)))


def test_sphere_pressure_and_grid_convergence():
    """Cp = 1 − (9/4) sin²θ; the RMS error falls ≈ 3.3× per halving of the panel size."""
    coarse_rms, coarse_max = sphere_cp_error(12, 16)
    fine_rms, fine_max = sphere_cp_error(24, 32)
    assert coarse_max < 0.015 and fine_max < 0.006  # measured 0.0084, 0.0035
    assert coarse_rms / fine_rms > 2.8  # measured 3.28 (and 3.31 on the next halving)
    assert coarse_max / fine_max > 2.0  # measured 2.4


def test_sphere_pressure_range_and_zero_force():
    mesh = spheroid_mesh(1.0, 1.0, 24, 32)
    flow = solve_flow(mesh, 0.0, math.radians(7.0))
    # At incidence the stagnation point moves; the centroids sample Cp from ≈ +1 to ≈ −1.25.
    assert flow.cp.max() == pytest.approx(1.0, abs=0.02)
    assert flow.cp.min() == pytest.approx(-1.25, abs=0.02)
    assert np.linalg.norm(flow.force_on_q) < 1e-3 * math.pi  # d'Alembert, vs the frontal area


@pytest.fixture(scope="module")
def spheroid_flow():
    a, b = 3.0, 0.5
    mesh = spheroid_mesh(a, b, 40, 24)
    alpha = math.radians(6.0)
    return a, b, mesh, solve_flow(mesh, 0.0, alpha, moment_reference=(a, 0.0, 0.0)), alpha


def test_spheroid_surface_potential(spheroid_flow):
    """μ = k₁U_x(x − a) + k₂U_z z on the surface (the Dirichlet unknown is the potential)."""
    a, b, mesh, flow, alpha = spheroid_flow
    k1, k2 = spheroid_constants(a, b)
    c = mesh.centroids
    exact = k1 * math.cos(alpha) * (c[:, 0] - a) + k2 * math.sin(alpha) * c[:, 2]
    error = np.max(np.abs(flow.mu - exact))
    assert error < 0.006 * b  # measured 0.21 % of b


def test_spheroid_surface_velocity(spheroid_flow):
    """V_s = G − (G·n)n, G = ((1+k₁)U_x, 0, (1+k₂)U_z), n the exact normal at the centroid."""
    a, b, mesh, flow, alpha = spheroid_flow
    k1, k2 = spheroid_constants(a, b)
    c = mesh.centroids
    n = np.column_stack([(c[:, 0] - a) / a**2, c[:, 1] / b**2, c[:, 2] / b**2])
    n /= np.linalg.norm(n, axis=1)[:, None]
    g = np.array([(1 + k1) * math.cos(alpha), 0.0, (1 + k2) * math.sin(alpha)])
    exact = g - (n @ g)[:, None] * n
    error = np.linalg.norm(flow.velocity - exact, axis=1)
    # Away from the poles (where the ring of triangles is one-sided) the fit is central.
    body = np.abs(c[:, 0] - a) < 0.9 * a
    assert np.max(error[body]) < 0.01  # measured 0.44 %
    assert np.sqrt(np.mean(error**2)) < 0.025  # measured 1.5 % (the pole triangles dominate)


def test_spheroid_zero_force_and_munk_moment(spheroid_flow):
    """Closed body: no net force; M = q·Vol·(k₂ − k₁) sin 2α about the centre, nose-up."""
    a, b, _, flow, alpha = spheroid_flow
    k1, k2 = spheroid_constants(a, b)
    volume = 4.0 * math.pi * a * b * b / 3.0
    frontal = math.pi * b * b
    assert abs(flow.force_on_q[2]) < 0.01 * 2.0 * frontal * alpha
    assert abs(flow.normal_force_slope_on_q) < 0.01 * 2.0 * frontal
    munk = volume * (k2 - k1) * math.sin(2.0 * alpha)
    assert flow.pitching_moment_on_q == pytest.approx(munk, rel=0.01)  # measured 0.17 %
    assert flow.pitching_moment_slope_on_q == pytest.approx(2.0 * volume * (k2 - k1), rel=0.01)


def test_goethert_sphere_is_the_stretched_spheroid():
    """At M = 0.5 the sphere's linear Cp is −2u′/β² of the incompressible 1/β-spheroid."""
    mach = 0.5
    beta = math.sqrt(1.0 - mach**2)
    k1, _ = spheroid_constants(1.0 / beta, 1.0)
    assert -2.0 * k1 / beta**2 == pytest.approx(-1.1203, abs=1e-4)
    mesh = spheroid_mesh(1.0, 1.0, 24, 32)
    flow = solve_flow(mesh, mach, 0.0)
    a = 1.0 / beta
    c = mesh.centroids * np.array([1.0 / beta, 1.0, 1.0])  # the stretched points
    n = np.column_stack([(c[:, 0] - a) / a**2, c[:, 1], c[:, 2]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    g = np.array([1.0 + k1, 0.0, 0.0])
    u_stretched = (g - (n @ g)[:, None] * n)[:, 0] - 1.0
    exact = -2.0 * u_stretched / beta**2
    assert np.max(np.abs(flow.cp_linear - exact)) < 0.02  # measured 0.009
    equator = np.argmin(np.abs(mesh.centroids[:, 0] - 1.0))
    assert flow.cp_linear[equator] == pytest.approx(-1.1203, abs=0.03)
    # The rule is not Cp_inc/β: the incompressible sphere's −1.25 over β would be −1.443.
    assert flow.cp_linear.min() > -1.25 / beta + 0.2


def test_isentropic_pressure_rule():
    """Eq. 2: stagnation Cp = ((1 + 0.2M²)^3.5 − 1)/(0.7M²); M → 0 is Bernoulli."""
    m = 0.6
    assert pressure_coefficient_isentropic(np.array([0.0]), m)[0] == pytest.approx(
        ((1 + 0.2 * m * m) ** 3.5 - 1) / (0.7 * m * m), rel=1e-12)
    q2 = np.array([0.3, 1.0, 1.7])
    np.testing.assert_allclose(pressure_coefficient_isentropic(q2, 1e-6), 1.0 - q2, atol=1e-6)
    np.testing.assert_allclose(pressure_coefficient_isentropic(q2, 0.0), 1.0 - q2)


def test_symmetry_half_system_equals_full_system_and_cache():
    mesh = spheroid_mesh(2.0, 0.5, 16, 12)
    clear_cache()
    half = solve_flow(mesh, 0.3, 0.1)
    assert half.unit.symmetric and half.unit.unknowns == mesh.panel_count // 2
    full = solve_flow(mesh, 0.3, 0.1, use_symmetry=False)
    assert not full.unit.symmetric
    np.testing.assert_allclose(half.mu, full.mu, atol=1e-12)
    assert cache_info()["size"] == 2
    again = unit_solution(mesh, 0.3)
    assert again is half.unit  # a second request never solves again
    solve_flow(mesh, 0.3, 0.2)
    assert cache_info()["size"] == 2


def test_bad_requests_raise_input_errors():
    mesh = spheroid_mesh(1.0, 1.0, 6, 8)
    with pytest.raises(UnsupportedError, match=r"mach = 1\b"):
        solve_flow(mesh, 1.0, 0.0)
    with pytest.raises(InputError, match="mach"):
        solve_flow(mesh, -0.1, 0.0)
    with pytest.raises(InputError, match="alpha"):
        solve_flow(mesh, 0.0, float("nan"))
    with pytest.raises(InputError, match="base_model"):
        solve_flow(mesh, 0.0, 0.0, base_model="open")
    bad = type("Flat", (), {})()
    bad.panels = np.zeros((2, 4), dtype=int)
    bad.areas = np.ones(2)
    bad.vertices = np.zeros((3, 3))
    bad.mirror_index = bad.wake_edges = bad.wake_upper = bad.wake_lower = np.zeros(0, dtype=int)
    with pytest.raises(MeshError, match="panel count"):
        solve_flow(bad, 0.0, 0.0)


def _both_assemblies(mesh, mach: float, symmetric: bool):
    from launchdiv_ros.core.aero import solver

    stretched = mesh.stretched(1.0 / math.sqrt(1.0 - mach * mach))
    reps = solver._symmetry_representatives(stretched) if symmetric else None
    rows = np.arange(stretched.panel_count) if reps is None else reps
    images = None if reps is None else np.asarray(stretched.mirror_index)[reps]
    return [solver._assemble(stretched, rows, solver.BASE_STREAM_TUBE, images, compiled=flag)
            for flag in (False, True)]


@pytest.mark.parametrize("case", ["spheroid", "sample_coarse"])
def test_compiled_assembly_matches_numpy(case, monkeypatch):
    """The numba kernel and the numpy blocks build the same matrices and the same solution.

    Entries to 1e-12 of the matrix's largest (a folded entry that nearly cancels carries the
    round-off of its larger parts); the solution (μ, velocities, loads) to 1e-12 relative."""
    from samples import SAMPLE

    from launchdiv_ros.core.aero import sections, solver
    from launchdiv_ros.core.io import load_vehicle

    if case == "spheroid":
        mesh, mach = spheroid_mesh(2.0, 0.5, 16, 12), 0.3
    else:
        vehicle = load_vehicle(str(SAMPLE))
        mesh, mach = sections.loads_mesh(vehicle, "coarse"), vehicle.flight.mach
    for symmetric in (True, False):
        reference, compiled = _both_assemblies(mesh, mach, symmetric)
        for name in ("doublet", "source", "tube_source"):
            a, b = getattr(reference, name), getattr(compiled, name)
            assert a.shape == b.shape
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max(initial=0.0))
    flows = []
    for threshold in (10**18, 0):  # numpy everywhere, then compiled everywhere
        monkeypatch.setattr(solver, "COMPILED_PAIRS", threshold)
        clear_cache()
        flows.append(solve_flow(mesh, mach, 0.05))
    clear_cache()
    reference, compiled = flows
    for name in ("mu", "velocity", "cp", "dcp_dalpha"):
        a, b = getattr(reference, name), getattr(compiled, name)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max(initial=0.0))
    assert compiled.normal_force_slope_on_q == pytest.approx(
        reference.normal_force_slope_on_q, rel=1e-12)
    assert compiled.pitching_moment_slope_on_q == pytest.approx(
        reference.pitching_moment_slope_on_q, rel=1e-12)
