"""The supersonic panel method against closed forms, its own quadrature and the exact cone flow.

Each case states its reference, tolerance and meshes. The refinement studies use three meshes,
each twice as fine as the last in both directions: the error must fall at every step, and
where the convergence is first order (a thin wing's tips and subsonic edges) the tolerance is
on the finest mesh and on the Richardson estimate from the three. Measured values are in the
comments and in docs/validation.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe

from launchdiv_ros.core.aero.mesh import mesh_body_of_revolution
from launchdiv_ros.core.aero.methods import method_for_mach, station_loads
from launchdiv_ros.core.aero.supersonic_influence import (
    local_coordinates,
    panel_frames,
    panel_integrals,
)
from launchdiv_ros.core.aero.supersonic_solver import solve_flow, system_matrix, unit_solution
from launchdiv_ros.core.aero.wing_mesh import thin_wing_mesh, wing_area
from launchdiv_ros.core.errors import UnsupportedError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.loads import StationLoads

SAMPLE = "test/data/legacy_sample_vehicle.yaml"  # the vehicle of docs/supersonic.md
GAMMA = 1.4


def _reference_source_integral(poly: np.ndarray, xp: float, yp: float, h: float,
                               weight: str = "one") -> float:
    """∫∫ w dξdη / R over a convex polygon ∩ DoD, w = 1, ξ − ξ_P or η − η_P: analytic in η
    (arcsin, or the square root for w = η − η_P), quadrature in ξ."""
    xs = poly[:, 0]
    lo, hi = xs.min(), min(xs.max(), xp - abs(h))
    if hi <= lo:
        return 0.0

    def span(x: float) -> tuple[float, float]:
        ys = []
        for k in range(len(poly)):
            a, b = poly[k], poly[(k + 1) % len(poly)]
            if (a[0] - x) * (b[0] - x) <= 0 and a[0] != b[0]:
                ys.append(a[1] + (x - a[0]) / (b[0] - a[0]) * (b[1] - a[1]))
        return min(ys), max(ys)

    def inner(x: float) -> float:
        w = math.sqrt(max((xp - x) ** 2 - h * h, 0.0))
        if w == 0.0:
            return 0.0
        y1, y2 = (min(max(y - yp, -w), w) for y in span(x))
        if weight == "eta":
            return math.sqrt(max(w * w - y1 * y1, 0.0)) - math.sqrt(max(w * w - y2 * y2, 0.0))
        value = math.asin(y2 / w) - math.asin(y1 / w)
        return value * (x - xp) if weight == "xi" else value

    pts = sorted(v for v in xs if lo < v < hi) or None
    return quad(inner, lo, hi, points=pts, limit=400, epsabs=1e-13, epsrel=1e-12)[0]


def _random_convex_quads(seed: int, count: int):
    rng = np.random.default_rng(seed)
    found = 0
    while found < count:
        ang = np.sort(rng.uniform(0, 2 * np.pi, 4))
        poly = np.c_[rng.uniform(0.3, 2) * np.cos(ang), rng.uniform(0.3, 2) * np.sin(ang)]
        edges = np.roll(poly, -1, axis=0) - poly
        turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(
            edges, -1, axis=0)[:, 0]
        if min(turns) <= 0:
            continue
        frames = panel_frames(np.c_[poly, np.zeros(4)][None])
        point = np.array([rng.uniform(0, 5), rng.uniform(-2, 2), rng.uniform(-1, 1)])
        found += 1
        yield frames, point


def test_edge_formulas_match_quadrature_of_the_hyperbolic_integrals():
    """H111 and hH113 = ∂H111/∂h (the finite part) of convex quads, against quadrature."""
    for frames, point in _random_convex_quads(11, 25):
        xi, eta, h = local_coordinates(point, frames, 0)
        h111, hh113, _, _ = panel_integrals(point, frames, 0)
        local = frames.local[0]
        step = 1e-5
        derivative = (_reference_source_integral(local, xi, eta, h + step)
                      - _reference_source_integral(local, xi, eta, h - step)) / (2 * step)
        assert h111 == pytest.approx(_reference_source_integral(local, xi, eta, h), abs=2e-6)
        assert hh113 == pytest.approx(derivative, abs=5e-4)


def test_linear_doublet_integrals_match_quadrature():
    """The linear doublet's parts h·H213 = h·FP∫∫(ξ − ξ_P)/R³ and h·H123 (η) are the
    h-derivatives of the convergent ∫∫(ξ − ξ_P)/R and ∫∫(η − η_P)/R, as hH113 is of H111."""
    for frames, point in _random_convex_quads(5, 20):
        xi, eta, h = local_coordinates(point, frames, 0)
        _, _, h213, h123 = panel_integrals(point, frames, 0)
        local = frames.local[0]
        step = 1e-5
        for value, weight in ((h213, "xi"), (h123, "eta")):
            derivative = (_reference_source_integral(local, xi, eta, h + step, weight)
                          - _reference_source_integral(local, xi, eta, h - step, weight)) / (
                              2 * step)
            assert h * value == pytest.approx(derivative, abs=5e-4)


def test_march_is_the_dense_solve_of_a_block_lower_triangular_system():
    """On the coarse sample (264 unknowns at M = 2): no coefficient above the diagonal blocks
    the march found, and its solution is numpy's dense solve of the same system (without the
    far field, which the march takes a mesh panel at a time and the dense assembly a triangle
    at a time)."""
    vehicle = load_vehicle(SAMPLE)
    from launchdiv_ros.core.aero.supersonic_loads import supersonic_mesh

    mesh = supersonic_mesh(vehicle, "coarse")
    matrix, rhs = system_matrix(mesh, 2.0, far_factor=1e9)
    unit = unit_solution(mesh, 2.0, far_factor=1e9)
    d = unit.discretization
    reps = d.representatives()
    order = np.argsort(d.control_points[reps, 0] / math.sqrt(3.0), kind="stable")
    marched = unit.vertex_mu[reps[order]]
    assert np.allclose(np.linalg.solve(matrix, rhs), marched, rtol=1e-9, atol=1e-12)
    # Everything above the block diagonal is zero: forward dependencies stay in the block.
    n = matrix.shape[0]
    upper = np.triu(np.abs(matrix) > 0.0, 1)
    reach = np.maximum.accumulate(np.where(upper.any(axis=1),
                                           n - 1 - np.argmax(upper[:, ::-1], axis=1),
                                           np.arange(n)))
    assert unit.marching.blocks == int(np.sum(reach == np.arange(n)))
    assert unit.marching.largest_component <= 12  # a body ring with the fin rows level with it
    # A delta wing whose leading edges lie along Mach lines (sonic, β tan ε = 1): every
    # leading-edge vertex on its neighbour's Mach cone.
    wing = thin_wing_mesh("delta", 1.0, semi_apex_angle_rad=math.atan(1.0 / math.sqrt(3.0)),
                          chordwise=8, spanwise=16, spanwise_spacing="uniform")
    matrix, rhs = system_matrix(wing, 2.0, far_factor=1e9)
    unit = unit_solution(wing, 2.0, far_factor=1e9)
    d = unit.discretization
    reps = d.representatives()
    order = np.argsort(d.control_points[reps, 0], kind="stable")
    assert np.allclose(np.linalg.solve(matrix, rhs), unit.vertex_mu[reps[order]], rtol=1e-9,
                       atol=1e-12)


def test_sonic_leading_edge_is_continuous():
    """C_Lα of a delta wing through β tan ε = 1 (M = 2, ε = 30° ± 0.1°): the sonic case is in
    line with its neighbours (measured 0.9184, 0.9183, 0.9205 of 4/β at 29.9°, 30°, 30.1° on
    16 × 32, within 1e-3 of their range), and the sample
    vehicle at M = 1.25, where its fins' leading edges are sonic, converges (measured 11.12 →
    14.74 → 15.79 on the coarse, default and fine meshes)."""
    values = []
    for eps in (math.radians(29.9), math.atan(1.0 / math.sqrt(3.0)), math.radians(30.1)):
        mesh = thin_wing_mesh("delta", 1.0, semi_apex_angle_rad=eps, chordwise=16,
                              spanwise=32, spanwise_spacing="uniform")
        values.append(solve_flow(mesh, 2.0, 0.0).normal_force_slope_on_q
                      / wing_area("delta", 1.0, semi_apex_angle_rad=eps))
    assert min(values[0], values[2]) - 1e-3 < values[1] < max(values[0], values[2]) + 1e-3
    vehicle = load_vehicle(SAMPLE)
    loads = [station_loads(vehicle, 1.25, r).total_cn_alpha for r in ("coarse", "default")]
    assert loads[0] < loads[1] < 1.1 * station_loads(vehicle, 1.3, "default").total_cn_alpha


def _richardson(values: list[float]) -> tuple[float, float]:
    """The Richardson estimate of three values on meshes refined by 2 each, and the order."""
    a, b, c = values
    ratio = (b - a) / (c - b)
    order = math.log2(ratio)
    return c + (c - b) / (ratio - 1.0), order


def test_rectangular_wing_ackeret_with_tip_loss():
    """βA ≥ 1: C_Lα = (4/β)(1 − 1/(2βA)); A = 4 at M = √2 (β = 1): 3.5. The 1 % thick wing's
    tip region converges at first order (the loading there has a square-root edge, and the
    equations that fix the jump between the two thin surfaces weigh O(t/Δx)): measured
    −23.8 % → −12.8 % → −6.6 % (uniform spans 12, 24, 48), Richardson estimate 3.567 (+1.9 %,
    order 0.80). Far from the tips the wing carries Ackeret's 4/β: measured +0.2 %."""
    mach = math.sqrt(2.0)
    values = []
    for chordwise, spanwise in ((6, 12), (12, 24), (24, 48)):
        mesh = thin_wing_mesh("rectangular", 1.0, semispan=2.0, chordwise=chordwise,
                              spanwise=spanwise, spanwise_spacing="uniform")
        flow = solve_flow(mesh, mach, 0.0)
        values.append(flow.normal_force_slope_on_q / wing_area("rectangular", 1.0,
                                                                semispan=2.0))
    reference = 4.0 * (1.0 - 1.0 / 8.0)
    errors = [abs(v / reference - 1.0) for v in values]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.07
    estimate, order = _richardson(values)
    assert 0.6 < order < 1.5
    assert estimate == pytest.approx(reference, rel=0.03)
    # Mid-span, outside both tip Mach cones (|y| < 2 − x): ΔCp = 4/β per rad.
    c = mesh.centroids
    middle = (np.abs(c[:, 1]) < 0.4) & (c[:, 0] < 0.9)
    upper, lower = middle & (mesh.normals[:, 2] > 0), middle & (mesh.normals[:, 2] < 0)
    load = np.mean(flow.dcp_dalpha_linear[lower]) - np.mean(flow.dcp_dalpha_linear[upper])
    assert load == pytest.approx(4.0, rel=0.01)


def test_high_aspect_ratio_rectangular_wing():
    """A = 16: (4/β)(1 − 1/32) = 3.875 (2D limit 4): measured −5.8 % (6 × 48) → −3.2 %
    (12 × 96): the tips' first-order error, a quarter as large as at A = 4."""
    mach = math.sqrt(2.0)
    values = []
    for chordwise, spanwise in ((6, 48), (12, 96)):
        mesh = thin_wing_mesh("rectangular", 1.0, semispan=8.0, chordwise=chordwise,
                              spanwise=spanwise, spanwise_spacing="uniform")
        values.append(solve_flow(mesh, mach, 0.0).normal_force_slope_on_q / 16.0)
    reference = 4.0 * (1.0 - 1.0 / 32.0)
    assert abs(values[1] - reference) < abs(values[0] - reference)
    assert values[1] == pytest.approx(reference, rel=0.04)


def test_delta_wing_subsonic_leading_edge():
    """β tan ε < 1 (ε the semi-apex angle, A = 4 tan ε): C_Lα = 2π tan ε / E(k),
    k² = 1 − (β tan ε)², E the complete elliptic integral of the second kind (scipy's
    ellipe takes the parameter m = k²). Limits: → πA/2 as β tan ε → 0 (slender wing) and
    → 4/β at β tan ε = 1 (E(0) = π/2). The subsonic leading edge's square-root loading
    converges at first order: measured −20.1 % → −8.4 % → −2.1 % (the three meshes are not
    yet in the asymptotic range: a Richardson estimate overshoots to +5 %)."""
    mach, eps = 1.5, math.radians(20.0)
    beta = math.sqrt(mach**2 - 1)
    m = beta * math.tan(eps)
    assert m < 1.0
    reference = 2.0 * math.pi * math.tan(eps) / ellipe(1.0 - m * m)
    assert 2.0 * math.pi * math.tan(1e-6) / ellipe(1.0) == pytest.approx(math.pi * 4e-6 / 2)
    errors = []
    for chordwise, spanwise in ((8, 16), (16, 32), (32, 64)):
        mesh = thin_wing_mesh("delta", 1.0, semi_apex_angle_rad=eps, chordwise=chordwise,
                              spanwise=spanwise)
        cla = solve_flow(mesh, mach, 0.0).normal_force_slope_on_q / wing_area(
            "delta", 1.0, semi_apex_angle_rad=eps)
        errors.append(abs(cla / reference - 1.0))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.05


def test_delta_wing_supersonic_leading_edge():
    """β tan ε > 1: C_Lα = 4/β (M = 2, ε = 35°, β tan ε = 1.21): measured −6.6 % → −2.4 %
    → −0.27 % (uniform spans)."""
    mach, eps = 2.0, math.radians(35.0)
    beta = math.sqrt(3.0)
    assert beta * math.tan(eps) > 1.0
    errors = []
    for chordwise, spanwise in ((8, 16), (16, 32), (32, 64)):
        mesh = thin_wing_mesh("delta", 1.0, semi_apex_angle_rad=eps, chordwise=chordwise,
                              spanwise=spanwise, spanwise_spacing="uniform")
        cla = solve_flow(mesh, mach, 0.0).normal_force_slope_on_q / wing_area(
            "delta", 1.0, semi_apex_angle_rad=eps)
        errors.append(abs(cla * beta / 4.0 - 1.0))
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] > 1.8
    assert errors[2] < 0.01


def taylor_maccoll_cone_cp(mach: float, cone_rad: float) -> float:
    """Surface Cp of a cone at zero incidence, exact inviscid conical flow (Taylor–Maccoll):
    oblique shock, then the conical ODE in V_r(θ), V_θ(θ) (units of V_max) to V_θ = 0."""
    g = GAMMA

    def cone_angle(shock: float) -> tuple[float, float, float]:
        mn1 = mach * math.sin(shock)
        mn2 = math.sqrt((1 + 0.5 * (g - 1) * mn1**2) / (g * mn1**2 - 0.5 * (g - 1)))
        deflection = math.atan(2 / math.tan(shock) * (mn1**2 - 1)
                               / (mach**2 * (g + math.cos(2 * shock)) + 2))
        m2 = mn2 / math.sin(shock - deflection)
        v2 = (2 / ((g - 1) * m2**2) + 1) ** -0.5
        state = [v2 * math.cos(shock - deflection), -v2 * math.sin(shock - deflection)]

        def rhs(theta: float, y: list[float]) -> list[float]:
            vr, vt = y
            a = 0.5 * (g - 1) * (1 - vr * vr - vt * vt)
            return [vt, (vt * vt * vr - a * (2 * vr + vt / math.tan(theta))) / (a - vt * vt)]

        def wall(theta: float, y: list[float]) -> float:
            return y[1]

        wall.terminal = True
        sol = solve_ivp(rhs, (shock, 1e-3), state, events=wall, rtol=1e-10, atol=1e-12)
        theta_c = float(sol.t_events[0][0])
        vc = float(sol.y_events[0][0][0])
        p2 = 1 + 2 * g / (g + 1) * (mn1**2 - 1)
        ratio = p2 * ((1 - vc * vc) / (1 - v2 * v2)) ** (g / (g - 1))
        return theta_c, ratio, v2

    mu = math.asin(1 / mach)
    shock = brentq(lambda s: cone_angle(s)[0] - cone_rad, mu + 1e-4, mu + 0.6)
    return 2 / (g * mach**2) * (cone_angle(shock)[1] - 1)


def test_slender_cone_pressure_against_linear_theory_and_taylor_maccoll():
    """10° cone at zero incidence: Cp on the surface against linear theory
    δ²(2 ln(2/(βδ)) − 1) and the exact conical flow, M = 1.5 and 2."""
    delta = math.radians(10.0)
    for mach, tm_tol in ((1.5, 0.06), (2.0, 0.04)):
        beta = math.sqrt(mach**2 - 1)
        d = math.tan(delta)
        linear = d * d * (2 * math.log(2 / (beta * d)) - 1)
        exact = taylor_maccoll_cone_cp(mach, delta)
        values = []
        for axial, around in ((12, 16), (24, 32)):
            x = np.linspace(0.0, 1.0, axial + 1)
            mesh = mesh_body_of_revolution(x, x * d, "flat", around)
            flow = solve_flow(mesh, mach, 0.0)
            side = (mesh.component == 0) & (mesh.centroids[:, 0] > 0.3)
            values.append(float(np.mean(flow.cp[side])))
        assert abs(values[1] - exact) < abs(values[0] - exact) + 0.002
        assert values[1] == pytest.approx(exact, rel=tm_tol)
        # Linear theory drops the δ⁴ and (βδ)² terms the panel method keeps: it lies below.
        assert linear < values[1]


def test_pointed_body_with_flat_base_normal_force_slope():
    """Cone–cylinder (3:1 cone, flat base) at incidence: slender-body C_Nα = 2 S_base/S_ref
    = 2, Mach-independent to first order; the supersonic afterbody lift adds to it with M.
    Second-order convergence: measured 1.998 → 2.106 → 2.136 (M = 1.5, order 1.9,
    Richardson 2.146) and 2.273 → 2.397 → 2.427 (M = 2.5, order 2.1, Richardson 2.436)."""
    results = {}
    for mach in (1.5, 2.5):
        values = []
        for axial, around in ((16, 12), (32, 24), (64, 48)):
            x = np.r_[np.linspace(0, 3.0, axial + 1), np.linspace(3.0, 8.0, axial // 2 + 1)[1:]]
            r = np.minimum(x / 3.0, 1.0) * 0.5
            mesh = mesh_body_of_revolution(x, r, "flat", around)
            values.append(solve_flow(mesh, mach, 0.0).normal_force_slope_on_q
                          / (math.pi * 0.25))
        estimate, order = _richardson(values)
        assert abs(values[2] - values[1]) < 0.5 * abs(values[1] - values[0])
        assert order > 1.5
        assert abs(values[2] - estimate) < 0.015
        results[mach] = estimate
    assert results[1.5] == pytest.approx(2.0, rel=0.08)
    assert 2.0 < results[1.5] < results[2.5] < 2.6


def test_station_loads_hand_off_and_transonic_band():
    vehicle = load_vehicle(SAMPLE)
    loads = station_loads(vehicle, 2.0, "coarse")
    assert isinstance(loads, StationLoads)
    assert loads.stations_x.shape == loads.cn_alpha.shape == loads.cm_alpha.shape
    assert loads.stations_x.size == vehicle.structure.x.size
    assert loads.mach == 2.0
    assert np.sum(loads.cn_alpha) == pytest.approx(loads.total_cn_alpha, rel=1e-12)
    assert loads.segment_edges.size == loads.stations_x.size + 1
    assert loads.cn_alpha[0] > 0 and loads.cn_alpha[-1] > 0  # nose and fins lift
    assert method_for_mach(2.0).name == "supersonic_panel"
    with pytest.raises(UnsupportedError,
                       match=r"band 0\.9 < M < 1\.2.*nearest valid: 0\.9 or 1\.2"):
        method_for_mach(1.05)
    with pytest.raises(UnsupportedError, match="above the highest"):
        method_for_mach(4.0)


def test_continuity_across_the_transonic_band():
    """C_Nα at the band's edges: no sign change, and the jump is of the size linear theory's
    1/β behaviour of the fins gives either side, not more."""
    vehicle = load_vehicle(SAMPLE)
    below = station_loads(vehicle, 0.9, "coarse").total_cn_alpha
    above = station_loads(vehicle, 1.2, "coarse").total_cn_alpha
    assert below > 0 and above > 0
    # Fins: 2π/√(1−M²)-like below, 4/√(M²−1)-like above; both bounded by ~1.6× the nose+fins.
    assert 0.6 < above / below < 1.6


def test_control_point_offsets_do_not_matter():
    """The Dirichlet condition holds everywhere inside: moving the control points ten times
    closer to their vertices, or the clones' half as deep, changes the coarse sample's C_Nα at
    M = 2 by −1.9e-4 and −3.8e-3 (default mesh: −3e-4, −7e-4), against a discretisation error
    of ≈ 20 % on this mesh."""
    from launchdiv_ros.core.aero import supersonic_mesh
    from launchdiv_ros.core.aero import supersonic_solver as solver

    vehicle = load_vehicle(SAMPLE)
    base = station_loads(vehicle, 2.0, "coarse").total_cn_alpha
    saved = supersonic_mesh.CONTROL_POINT_OFFSET, supersonic_mesh.CLONE_OFFSET
    try:
        for offsets in ((saved[0] / 10.0, saved[1]), (saved[0], saved[1] / 2.0)):
            supersonic_mesh.CONTROL_POINT_OFFSET, supersonic_mesh.CLONE_OFFSET = offsets
            solver.clear_cache()
            moved = station_loads(vehicle, 2.0, "coarse").total_cn_alpha
            assert moved == pytest.approx(base, rel=5e-3)
    finally:
        supersonic_mesh.CONTROL_POINT_OFFSET, supersonic_mesh.CLONE_OFFSET = saved
        solver.clear_cache()


def test_sample_vehicle_converges_under_refinement():
    """C_Nα of the sample at M = 2 on the coarse, default and fine meshes: monotone, each step
    a fraction of the last (measured 9.00 → 10.70 → 11.07; the finer study in
    docs/supersonic.md goes on to 11.20)."""
    vehicle = load_vehicle(SAMPLE)
    values = [station_loads(vehicle, 2.0, r).total_cn_alpha for r in ("coarse", "default",
                                                                       "fine")]
    assert values[0] < values[1] < values[2]
    assert values[2] - values[1] < 0.3 * (values[1] - values[0])


@pytest.mark.parametrize("mach", [1.5, 2.0, 3.0])
def test_sample_vehicle_against_slender_body_and_interference_factors(mach):
    """Fine mesh against core.aero.supersonic_reference (slender-body nose, linear-theory fins,
    Pitts–Nielsen–Kaattari K_W(B), K_B(W)): within 15 % in C_Nα and x_cp (required), measured
    C_Nα −13.8 %, −0.3 %, +4.0 % and x_cp −0.096, −0.070, −0.004 m at M = 1.5, 2, 3 (the
    estimate's tip model is crudest at M = 1.5, where β cot Λ_LE = 1.49)."""
    from launchdiv_ros.core.aero.supersonic_reference import vehicle_estimate

    vehicle = load_vehicle(SAMPLE)
    loads = station_loads(vehicle, mach, "fine")
    reference = vehicle_estimate(vehicle, mach)
    assert loads.total_cn_alpha == pytest.approx(reference.cn_alpha, rel=0.15)
    assert loads.x_cp == pytest.approx(reference.x_cp, rel=0.15)
    assert abs(loads.x_cp - reference.x_cp) < 0.12  # 0.75 calibre


def test_supersonic_reference_parts():
    from launchdiv_ros.core.aero import supersonic_reference as ref
    from launchdiv_ros.core.geometry import nose_volume

    # Slender-body interference: K_W(B) = 1 without a body, → 2 as the fins vanish, and
    # K_W(B) + K_B(W) = (1 + τ)²; Barrowman's 1 + τ is within 4 % at the sample's τ = 1/3.
    assert ref.k_wing_body(0.0) == 1.0
    assert ref.k_wing_body(0.999) == pytest.approx(2.0, rel=2e-3)
    for tau in (0.1, 1.0 / 3.0, 0.6):
        total = ref.k_wing_body(tau) + ref.k_body_wing_slender(tau)
        assert total == pytest.approx((1.0 + tau) ** 2, rel=1e-12)
    assert ref.k_wing_body(1.0 / 3.0) == pytest.approx(1.2844, abs=1e-4)
    assert ref.k_wing_body(1.0 / 3.0) == pytest.approx(4.0 / 3.0, rel=0.04)
    # Carry-over strip narrower than the Mach wedge at the trailing edge: closed forms
    # c²/(2πβ) and c³/(3πβ) per unit 4α/β.
    lift, moment = ref._carry_over(math.sqrt(3.0), 0.24, 0.16)
    assert lift == pytest.approx(0.24**2 / (2 * math.pi * math.sqrt(3.0)), rel=1e-10)
    assert moment == pytest.approx(0.24**3 / (3 * math.pi * math.sqrt(3.0)), rel=1e-10)
    # A wider strip at M = 1.5 carries less than the unbounded wedge would.
    wide, _ = ref._carry_over(math.sqrt(1.25), 0.24, 0.16)
    assert 0.0 < wide < 0.24**2 / (2 * math.pi * math.sqrt(1.25))
    vehicle = load_vehicle(SAMPLE)
    e = ref.vehicle_estimate(vehicle, 2.0)
    assert e.nose_cn_alpha == pytest.approx(2.0)
    assert e.nose_x_cp == pytest.approx(0.64 - nose_volume("tangent_ogive", 0.64, 0.08)
                                        / (math.pi * 0.08**2))
    assert e.cn_alpha == pytest.approx(e.nose_cn_alpha + e.fins_cn_alpha + e.body_cn_alpha)
    beta = math.sqrt(3.0)
    area = (0.24 + 0.12) * 0.16
    assert e.wing_cl_alpha == pytest.approx(4 / beta * (1 - 0.12**2 / (2 * beta * area)))
    assert e.k_bw < e.k_bw_slender  # no afterbody: less carry-over than slender-body theory
    assert e.cn_alpha == pytest.approx(11.100, abs=1e-3)
    assert e.x_cp == pytest.approx(2.976, abs=1e-3)
    with pytest.raises(UnsupportedError, match="subsonic"):
        ref.vehicle_estimate(vehicle, 1.2)  # β cot Λ = 0.88
    with pytest.raises(UnsupportedError, match="M > 1"):
        ref.vehicle_estimate(vehicle, 0.9)


def test_surface_flow_by_mach():
    """compute_surface (viz node, report) and the registry's surface entry: the method that
    covers the Mach number, on its own mesh (sharp-finned above M = 1.2), Cp per panel."""
    from launchdiv_ros.core.aero.methods import surface_flow
    from launchdiv_ros.core.aero.sections import loads_mesh
    from launchdiv_ros.core.aero.solver import BASE_COMPONENT
    from launchdiv_ros.core.aero.supersonic_loads import supersonic_mesh
    from launchdiv_ros.core.aero.surface import compute_surface

    vehicle = load_vehicle(SAMPLE)
    surface = compute_surface(vehicle, "coarse", 2.0, 5.0)
    mesh = supersonic_mesh(vehicle, "coarse")
    assert surface.panels.shape == mesh.panels.shape
    assert np.array_equal(surface.vertices, mesh.vertices)
    flow = solve_flow(mesh, 2.0, math.radians(5.0))
    assert np.array_equal(surface.cp, flow.cp)
    assert np.all(surface.cp[mesh.component == BASE_COMPONENT] == 0.0)
    assert np.all(np.isfinite(surface.cp))
    assert flow.force_on_q[2] > 0.0  # lift at +5°
    low = surface_flow(vehicle, 0.8, "coarse", math.radians(5.0))
    assert low.mesh is loads_mesh(vehicle, "coarse")
    assert compute_surface(vehicle, "coarse", 0.8, 5.0).cp.shape == low.cp.shape
    with pytest.raises(UnsupportedError, match="band"):
        compute_surface(vehicle, "coarse", 1.05, 5.0)
