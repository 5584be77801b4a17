"""Panel-method loads against slender-body theory, Barrowman and the Göthert rule.

Coarse meshes only. Tolerances are stated per check, from the measured values (quoted).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from launchdiv_ros.core.aero import sectional_slopes, solve_flow, station_loads, vehicle_mesh
from launchdiv_ros.core.aero.barrowman import fin_set
from launchdiv_ros.core.aero.mesh import (
    Resolution,
    cosine_nodes,
    mesh_body_of_revolution,
    mesh_vehicle,
)
from launchdiv_ros.core.aero.sections import integrate_slopes, structure_cuts
from launchdiv_ros.core.aero.wing_mesh import thin_wing_mesh
from launchdiv_ros.core.errors import InputError, UnsupportedError
from launchdiv_ros.core.geometry import nose_radius, nose_volume
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.vehicle import Fins, Geometry, Nose, Section

SAMPLE = str(Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml")
RADIUS = 0.08
S_REF = math.pi * RADIUS**2
NOSE = 0.64
LENGTH = 3.68
#: A mesh finer than the "coarse" preset but still < 0.3 s a solve (880 panels on the sample).
TEST_RESOLUTION = Resolution(axial=24, circumferential=16, chordwise=8, spanwise=4)


def nose_cylinder(shape: str, base: str = "flat", nose_rings: int = 16, rings: int = 16,
                  circumferential: int = 16):
    """Nose of ``shape`` (0.64 m, r = 0.08 m) + cylinder to 3.68 m; closed: a 0.32 m cone tail."""
    x_nose = NOSE * cosine_nodes(nose_rings)
    end = LENGTH if base == "flat" else LENGTH - 0.32
    x_cyl = NOSE + (end - NOSE) * cosine_nodes(rings)[1:]
    x = np.r_[x_nose, x_cyl]
    r = nose_radius(shape, NOSE, RADIUS, x)
    r[x > NOSE] = RADIUS
    if base == "closed":
        x_tail = end + 0.32 * cosine_nodes(8)[1:]
        x = np.r_[x, x_tail]
        r = np.r_[r, RADIUS * (LENGTH - x_tail) / 0.32]
        r[-1] = 0.0
    return mesh_body_of_revolution(x, r, base, circumferential)


def panel_normal_force(flow, mesh, select=None) -> float:
    """∂C_N/∂α (per rad, on S_REF) of the selected panels."""
    force = -(flow.dcp_dalpha * mesh.areas) * mesh.normals[:, 2] / S_REF
    return float(force.sum() if select is None else force[select].sum())


@pytest.mark.parametrize("shape", ["tangent_ogive", "cone"])
def test_pointed_nose_cylinder_flat_base_slender_body(shape):
    """C_Nα = 2 S_base/S_ref = 2; the nose carries it at the slender-body x_cp = L − V/S.

    In 3D the load spills about a calibre past the shoulder (most for the cone's slope jump),
    so the "nose" load is taken over the nose and the first calibre of the cylinder.
    """
    mesh = nose_cylinder(shape)
    flow = solve_flow(mesh, 0.0, 0.0)
    total = panel_normal_force(flow, mesh)
    assert total == pytest.approx(2.0, rel=0.02)  # measured 2.012 (ogive), 2.009 (cone)
    nose = mesh.centroids[:, 0] < NOSE + 2 * RADIUS
    assert panel_normal_force(flow, mesh, nose) == pytest.approx(2.0, rel=0.05)  # 1.97, 1.92
    force = -(flow.dcp_dalpha * mesh.areas) * mesh.normals[:, 2]
    x_cp = float(np.sum(force[nose] * mesh.centroids[nose, 0]) / np.sum(force[nose]))
    slender = NOSE - nose_volume(shape, NOSE, RADIUS) / S_REF  # 2L/3 for the cone
    assert x_cp == pytest.approx(slender, rel=0.08)  # measured +6.3 % (ogive), +1.8 % (cone)


def test_slender_body_distribution_along_the_vehicle():
    """dC_N/dx = (2/S_ref) dS/dx: segment loads against 2ΔS/S_ref, cylinder ≈ 0."""
    mesh = nose_cylinder("tangent_ogive", nose_rings=20, rings=20)
    stations = np.array([0.08, 0.24, 0.40, 0.56, 0.9, 1.6, 2.4, 3.2, 3.6])
    slopes = sectional_slopes(mesh, stations, LENGTH, 0.0, S_REF, 2 * RADIUS)
    edges = slopes.loads.segment_edges
    area = math.pi * nose_radius("tangent_ogive", NOSE, RADIUS, edges) ** 2
    area[edges > NOSE] = S_REF
    slender = 2.0 * np.diff(area) / S_REF
    # The 3D loading lags slender-body theory on the nose (it spills past the shoulder).
    np.testing.assert_allclose(slopes.loads.cn_alpha, slender, atol=0.15)  # measured ≤ 0.11
    cumulative = np.cumsum(slopes.loads.cn_alpha)
    np.testing.assert_allclose(cumulative, np.cumsum(slender), atol=0.2)  # measured ≤ 0.15
    assert np.all(np.abs(slopes.loads.cn_alpha[5:]) < 0.02)  # the cylinder beyond 1 calibre
    assert slopes.loads.total_cn_alpha == pytest.approx(2.0, rel=0.02)


def test_closed_body_carries_no_net_normal_force():
    """Without a base wake a body has no lift: the nose's +2 is cancelled by the tail."""
    mesh = nose_cylinder("tangent_ogive", base="closed")
    assert mesh.wake_edges.size == 0
    flow = solve_flow(mesh, 0.0, 0.0)
    nose = mesh.centroids[:, 0] < NOSE
    assert panel_normal_force(flow, mesh, nose) > 1.8
    assert abs(panel_normal_force(flow, mesh)) < 0.02  # vs 2: measured 0.008
    assert abs(flow.force_on_q[2]) < 0.02 * S_REF


def test_doublet_only_base_wake_loses_lift_near_the_base():
    """The literal doublet-only rim wake lets the stream round the rim: a spurious download
    near the base and C_Nα ≈ 1.7; the stream-tube base (default) removes it (module docs)."""
    mesh = nose_cylinder("tangent_ogive")
    plain = solve_flow(mesh, 0.0, 0.0, base_model="doublet_only")
    tube = solve_flow(mesh, 0.0, 0.0)
    near_base = mesh.centroids[:, 0] > LENGTH - 0.3
    assert panel_normal_force(plain, mesh) < 1.85
    assert panel_normal_force(plain, mesh, near_base) < -0.1
    assert abs(panel_normal_force(tube, mesh, near_base)) < 0.03


@pytest.fixture(scope="module")
def sample():
    return load_vehicle(SAMPLE)


@pytest.fixture(scope="module")
def sample_slopes(sample):
    mesh = mesh_vehicle(sample.geometry, TEST_RESOLUTION)
    return mesh, sectional_slopes(mesh, sample.structure.x, sample.geometry.length, 0.0,
                                  sample.reference.area, sample.reference.diameter)


def test_fins_against_barrowman_with_interference(sample):
    """The fin panels' load vs Barrowman's K·C_Nα (within 15 %) and its centre of pressure.

    Barrowman's K = 1 + r/(s + r) is the fin-in-presence-of-body factor; the lift the fins carry
    over onto the body (slender-body K_B(T)) is not in it, so the body panels are not compared.
    """
    # The default mesh: the test mesh's 8 × 4 fin panels lose a fifth of the fins' pressure
    # lift at the leading edge (their circulation lift is within 7 %), docs/validation.md.
    mesh = mesh_vehicle(sample.geometry, Resolution.preset("default"))
    flow = solve_flow(mesh, 0.0, 0.0)
    f = sample.geometry.fins
    estimate = fin_set(f.count, f.root_chord, f.tip_chord, f.span, f.sweep_length,
                       f.root_leading_edge_x, sample.reference.diameter, RADIUS)
    fins = mesh.component >= 2
    force = -(flow.dcp_dalpha * mesh.areas) * mesh.normals[:, 2]
    cn_fins = float(force[fins].sum() / sample.reference.area)
    assert cn_fins == pytest.approx(estimate.cn_alpha, rel=0.15)  # measured −6.4 %
    x_cp = float(np.sum(force[fins] * mesh.centroids[fins, 0]) / np.sum(force[fins]))
    assert x_cp == pytest.approx(estimate.x_cp, abs=0.1 * f.root_chord)  # measured 0.9 mm


def test_sample_station_slopes_sum_to_the_totals(sample, sample_slopes):
    _, slopes = sample_slopes
    loads, flow = slopes.loads, slopes.flow
    area, d = sample.reference.area, sample.reference.diameter
    assert loads.total_cn_alpha == pytest.approx(flow.normal_force_slope_on_q / area, rel=1e-12)
    assert loads.cm_alpha_nose == pytest.approx(flow.pitching_moment_slope_on_q / (area * d),
                                                rel=1e-12)
    # The nose and the fins carry the lift; the cylinder between them almost none.
    assert loads.cn_alpha[:2].sum() == pytest.approx(2.0, rel=0.06)
    assert loads.cn_alpha[-1] > 0.7 * loads.total_cn_alpha
    assert np.all(np.abs(loads.cn_alpha[2:8]) < 0.1)
    # Statically stable: the centre of pressure is behind the centre of mass.
    assert sample.structure.centre_of_mass < loads.x_cp < sample.geometry.length
    x = sample.structure.x
    np.testing.assert_allclose(loads.segment_edges,
                               np.r_[0.0, 0.5 * (x[1:] + x[:-1]), sample.geometry.length])
    # Moments about x_j: the fin segment's load acts aft of x_j, a nose-down moment.
    assert loads.cm_alpha[-1] < 0.0


def test_station_loads_public_api_and_cache(sample):
    loads = station_loads(sample, resolution="coarse")
    rows: list[int] = []  # influence rows assembled: none when the solution comes from the cache
    again = station_loads(sample, resolution="coarse", progress=lambda done, _n: rows.append(done))
    assert rows == []
    np.testing.assert_array_equal(loads.cn_alpha, again.cn_alpha)
    assert loads.mach == sample.flight.mach
    assert loads.stations_x.size == sample.structure.x.size
    assert vehicle_mesh(sample.geometry, "coarse") is vehicle_mesh(sample.geometry, "coarse")
    incompressible = station_loads(sample, mach=0.0, resolution="coarse")
    assert incompressible.mach == 0.0
    assert sample.flight.mach > 0.5  # the sample's operating point
    assert loads.total_cn_alpha > incompressible.total_cn_alpha
    # the transonic band no method covers (core.aero.methods), named with its neighbours
    with pytest.raises(UnsupportedError, match=r"mach = 1\.05.*band 0\.9 < M < 1\.2"):
        station_loads(sample, mach=1.05, resolution="coarse")
    with pytest.raises(InputError, match="resolution"):
        station_loads(sample, resolution="medium")


def cone_vehicle_geometry(stretch: float) -> Geometry:
    """The sample's outline with a cone nose, every axial length times ``stretch``."""
    return Geometry(
        nose=Nose("cone", NOSE * stretch, 2 * RADIUS),
        sections=(Section(3.04 * stretch, 2 * RADIUS),),
        base="flat",
        fins=Fins(4, 0.24 * stretch, 0.12 * stretch, 0.16, 0.12 * stretch, 3.42 * stretch,
                  0.006, 0.0),
    )


def test_compressibility_goethert_rule_for_the_normal_force():
    """C_Nα(M) rises with M as the rule predicts, and is not the Cp/β rule's 1/β.

    Linearised, C_Nα(M) of a body equals the incompressible C_Nα of the body stretched by
    1/β (same cross-sections): checked on an independently built stretched geometry. The size
    of the rise is checked against Barrowman's compressible fin form (nose: Mach-independent).
    """
    mach = 0.6
    beta = math.sqrt(1.0 - mach**2)
    mesh = mesh_vehicle(cone_vehicle_geometry(1.0), TEST_RESOLUTION)
    stretched = mesh_vehicle(cone_vehicle_geometry(1.0 / beta), TEST_RESOLUTION)
    low, high = solve_flow(mesh, 0.0, 0.0), solve_flow(mesh, mach, 0.0)
    reference = solve_flow(stretched, 0.0, 0.0)

    def cn(flow, m, linear=False):
        slope = flow.dcp_dalpha_linear if linear else flow.dcp_dalpha
        return float(np.sum(-(slope * m.areas) * m.normals[:, 2]) / S_REF)

    assert cn(high, mesh, linear=True) == pytest.approx(cn(reference, stretched, linear=True),
                                                        rel=1e-6)
    ratio = cn(high, mesh) / cn(low, mesh)
    f0 = fin_set(4, 0.24, 0.12, 0.16, 0.12, 3.42, 2 * RADIUS, RADIUS)
    f6 = fin_set(4, 0.24, 0.12, 0.16, 0.12, 3.42, 2 * RADIUS, RADIUS, mach=mach)
    predicted = (2.0 + f6.cn_alpha) / (2.0 + f0.cn_alpha)  # 1.045
    assert ratio > 1.0
    assert ratio == pytest.approx(predicted, abs=0.03)  # measured 1.049
    assert ratio < 1.0 + 0.5 * (1.0 / beta - 1.0)  # Cp/β would give 1.25


def test_slender_body_grid_convergence():
    """|C_Nα − 2| of the ogive–cylinder falls as the mesh is refined (≈ 1st order)."""
    errors = []
    for rings, circumferential in ((8, 12), (16, 16), (24, 24)):
        mesh = nose_cylinder("tangent_ogive", nose_rings=rings, rings=rings,
                             circumferential=circumferential)
        errors.append(abs(panel_normal_force(solve_flow(mesh, 0.0, 0.0), mesh) - 2.0))
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] / errors[2] > 2.5  # measured 0.0255, 0.0139, 0.0070
    assert errors[2] < 0.01


# --------------------------------------------------------------------------- segment loads

SPHEROID_A, SPHEROID_B = 3.0, 0.5  # 6:1


def spheroid_closed_form_segments(edges: np.ndarray) -> np.ndarray:
    """C_Nα of each segment of the 6:1 spheroid in potential flow, on A_ref = π b² per rad.

    The surface velocity V_s = G − (G·n)n (docs/conventions.md §6) gives ∂Cp/∂α =
    2(1 + k₁)(1 + k₂) n_x n_z at α = 0, so the load per length is
    dC_N/dx = (1 + k₁)(1 + k₂) S′(x) / (1 + r′²) / A_ref: slender-body theory's 2 S′/A_ref in the
    middle ((1 + k₁)(1 + k₂) = 2.0037), less near the poles, where the surface turns across the
    stream. Integrated by adaptive quadrature.
    """
    from scipy.integrate import quad

    a, b = SPHEROID_A, SPHEROID_B
    e = math.sqrt(1.0 - b * b / (a * a))
    log = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
    beta0 = 1.0 / e**2 - (1.0 - e * e) * log / (2.0 * e**3)
    factor = (1.0 + alpha0 / (2.0 - alpha0)) * (1.0 + beta0 / (2.0 - beta0))

    def per_length(x: float) -> float:
        u = (x - a) / a
        radius = b * math.sqrt(max(1.0 - u * u, 0.0))
        slope = -b * u / (a * math.sqrt(max(1.0 - u * u, 1e-300)))
        return factor * 2.0 * math.pi * radius * slope / (1.0 + slope * slope)

    area = math.pi * b * b
    return np.array([quad(per_length, lo, hi, limit=200)[0]
                     for lo, hi in itertools.pairwise(edges)]) / area


@pytest.mark.parametrize("rings_on_edges", [False, True], ids=["split", "aligned"])
def test_spheroid_segment_loads_against_the_closed_form(rings_on_edges):
    """Ten segments of the 6:1 spheroid on the default preset's ring counts (rings uniform in
    the polar angle): within 2 % of the largest segment load of the closed form, whether the
    panels an edge cuts are split (measured 0.29 %) or a ring lies on every edge (0.38 %).
    Binning each panel by its centroid gave up to 14 % on the finest mesh."""
    a, b = SPHEROID_A, SPHEROID_B
    preset = Resolution.preset("default")
    stations = (np.arange(10) + 0.5) * 2.0 * a / 10
    edges = np.r_[0.0, 0.5 * (stations[1:] + stations[:-1]), 2.0 * a]
    theta = np.linspace(0.0, math.pi, preset.axial + 1)
    x, radius = a * (1.0 - np.cos(theta)), b * np.sin(theta)
    if rings_on_edges:
        # rings at the edges too, on the spheroid itself (not the faceted outline)
        x = np.unique(np.r_[x, edges[1:-1]])
        radius = b * np.sqrt(np.maximum(1.0 - ((x - a) / a) ** 2, 0.0))
    mesh = mesh_body_of_revolution(x, radius, "closed", preset.circumferential)
    flow = solve_flow(mesh, 0.0, 0.0)
    loads, _ = integrate_slopes(mesh, flow.dcp_dalpha, stations, 2.0 * a, 0.0, math.pi * b * b,
                                2.0 * b)
    exact = spheroid_closed_form_segments(edges)
    error = np.max(np.abs(loads.cn_alpha - exact)) / np.max(np.abs(exact))
    assert error < 0.02
    assert abs(loads.total_cn_alpha) < 1e-9  # closed body: no net force, only the Munk moment
    # the end segments are where slender-body theory's 2ΔS/A_ref (0.72) is not the loading
    assert exact[0] == pytest.approx(0.5883, abs=1e-3)


def test_split_panels_share_their_load_by_area_and_keep_the_totals():
    """A flat panel an edge cuts hands each segment the load of its own part (area fraction and
    the part's centroid): the segments sum to the panel's force and moment."""
    from launchdiv_ros.core.aero.mesh import PanelMesh
    from launchdiv_ros.core.aero.segments import segment_transfer

    # one flat quad from x = 0 to 1 at z = 0.1, normal +z, cut by the edge at x = 0.25
    vertices = np.array([[0.0, -0.5, 0.1], [1.0, -0.5, 0.1], [1.0, 0.5, 0.1], [0.0, 0.5, 0.1]])
    panels = np.array([[0, 3, 2, 1]])  # loop with normal −z … reversed below to +z
    mesh = PanelMesh(vertices, panels[:, ::-1], np.zeros(1), np.zeros(1), np.zeros((0, 2)),
                     np.zeros(0), np.zeros(0))
    assert mesh.normals[0, 2] == pytest.approx(1.0)
    transfer = segment_transfer(mesh, np.array([0.1, 0.4]), 1.0)
    assert transfer.split.tolist() == [True]
    normal = transfer.normal_force(np.array([1.0]))  # Cp = 1: a download −A n
    np.testing.assert_allclose(normal, [-0.25, -0.75], atol=1e-15)
    moment = transfer.pitching_moment(np.array([1.0]))
    # nose-up moment of −F_z at the parts' centroids 0.125 and 0.625 about x_j = 0.1, 0.4
    np.testing.assert_allclose(moment, [0.25 * (0.125 - 0.1), 0.75 * (0.625 - 0.4)], atol=1e-15)


# ------------------------------------------------------------------------- mesh convergence


def richardson(h: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Observed order p and limit C∞ of C(h) = C∞ + a h^p through three (h, C), h decreasing
    (the ratios need not be equal: p is the root of the ratio of the two differences)."""
    from scipy.optimize import brentq

    ratio = (values[0] - values[1]) / (values[1] - values[2])

    def mismatch(p: float) -> float:
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio

    order = brentq(mismatch, 0.05, 6.0)
    scale = (values[1] - values[2]) / (h[1] ** order - h[2] ** order)
    return float(order), float(values[2] - scale * h[2] ** order)


def _vortex_lattice_lift_slope(aspect_ratio: float, rows: int, strips: int) -> float:
    """C_Lα (per rad) of a flat rectangular wing by an independent vortex lattice: ring vortices
    with the bound leg at the quarter point of each panel, control points at its three-quarter
    point and, across the span, cosine nodes with each strip's control point at its midpoint in
    θ; the last row's rings trail to x = 10⁴ chords. Lift = ρU Σ Γ_strip Δy (Kutta–Joukowski)."""
    semispan = 0.5 * aspect_ratio
    theta = np.linspace(0.0, math.pi, strips + 1)
    y = -semispan * np.cos(theta)
    y_control = -semispan * np.cos(0.5 * (theta[1:] + theta[:-1]))
    x = np.linspace(0.0, 1.0, rows + 1)
    dx = np.diff(x)
    lead = x[:-1] + 0.25 * dx
    trail = np.r_[lead[1:], 1e4]
    control = np.array([(x[i] + 0.75 * dx[i], y_control[j], 0.0)
                        for j in range(strips) for i in range(rows)])
    influence = np.zeros((control.shape[0], control.shape[0]))
    for k, (j, i) in enumerate(itertools.product(range(strips), range(rows))):
        ring = [np.array(c) for c in ((lead[i], y[j], 0.0), (lead[i], y[j + 1], 0.0),
                                      (trail[i], y[j + 1], 0.0), (trail[i], y[j], 0.0))]
        for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
            r1, r2 = control - a, control - b
            cross = np.cross(r1, r2)
            size = np.einsum("ij,ij->i", cross, cross)
            along = (np.einsum("j,ij->i", b - a, r1) / np.linalg.norm(r1, axis=1)
                     - np.einsum("j,ij->i", b - a, r2) / np.linalg.norm(r2, axis=1))
            influence[:, k] += cross[:, 2] * along / (4.0 * math.pi * size)
    gamma = np.linalg.solve(influence, -np.ones(control.shape[0])).reshape(strips, rows)
    return float(2.0 * np.sum(gamma[:, -1] * np.diff(y)) / aspect_ratio)


def circulation_lift(mesh, mu_normal: np.ndarray, mask: np.ndarray | None = None) -> float:
    """2 Σ |Γ| Δs (m² per rad, on q) of the wake strips shed by the panels in ``mask`` (all if
    None): the lift their circulation carries (Kutta–Joukowski), which needs no surface
    gradient."""
    upper, lower = np.asarray(mesh.wake_upper), np.asarray(mesh.wake_lower)
    ends = mesh.vertices[np.asarray(mesh.wake_edges)]
    width = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    shed = np.ones(upper.size, dtype=bool) if mask is None else mask[upper]
    return float(2.0 * np.sum(np.abs(mu_normal[upper] - mu_normal[lower])[shed] * width[shed]))


def test_a_thin_wing_converges_in_span_with_its_conditions_at_the_midpoint_in_theta():
    """Rectangular wing, aspect ratio 4, 1 % thick, 12 chordwise rows, M 0. With each strip's
    condition at its midpoint in θ (the mesh's collocation), 8 and 16 strips give the same lift
    within 0.3 % (measured 3.5999 and 3.5964), and 16 strips lie within 1 % of an independent
    vortex lattice on the same planform (measured −0.42 % of 3.6117; the 1 % thick section
    adds a little lift). At the strips' centroids the lift moves by 3.9 % (3.8989 → 3.7528):
    the first-order tip error the rule removes."""
    lift = {}
    for strips in (8, 16):
        mesh = thin_wing_mesh("rectangular", 1.0, semispan=2.0, chordwise=12, spanwise=strips)
        for rule, built in (("theta", mesh),
                            ("centroid", dataclasses.replace(mesh, collocation=None))):
            flow = solve_flow(built, 0.0, 0.0)
            lift[rule, strips] = circulation_lift(built, flow.unit.mu_normal) / 4.0
    assert abs(lift["theta", 16] / lift["theta", 8] - 1.0) < 3e-3
    assert lift["centroid", 8] / lift["centroid", 16] - 1.0 > 0.02
    lattice = _vortex_lattice_lift_slope(4.0, rows=12, strips=32)
    assert abs(lift["theta", 16] / lattice - 1.0) < 0.01


@pytest.mark.slow
def test_the_finned_sample_mesh_converges_and_the_default_lies_within_2_percent():
    """The current sample at its flight point, M 0.9: three meshes with every count ×√2 from
    (68, 34, 17, 17), fin span included. C_Nα and x_cp fall monotonically, the observed order
    of C_Nα lies between 1 and 2.5 (measured 1.37), and the default preset is within 2 % of
    the Richardson limit in both (measured C_Nα 14.907 against 14.686, +1.5 %; x_cp 3.3367 m
    against 3.3306 m, +0.18 %). docs/validation.md holds the whole study."""
    vehicle = load_vehicle(Path(__file__).resolve().parents[1] / "config" / "sample_vehicle.yaml")
    area, diameter = float(vehicle.reference.area), float(vehicle.reference.diameter)

    def slopes(resolution: Resolution) -> tuple[float, float]:
        mesh = vehicle_mesh(vehicle.geometry, resolution,
                            cuts=structure_cuts(vehicle.structure, vehicle.geometry.length))
        loads = sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length, 0.9, area,
                                 diameter).loads
        return loads.total_cn_alpha, loads.x_cp

    chords = np.array([17, 24, 34])
    family = np.array([slopes(Resolution(axial=4 * c, circumferential=2 * c, chordwise=c,
                                         spanwise=c)) for c in chords])
    default = slopes(Resolution.preset("default"))
    for column in range(2):
        values = family[:, column]
        assert np.all(np.diff(values) < 0)
        order, limit = richardson(1.0 / chords, values)
        if column == 0:
            assert 1.0 < order < 2.5
        assert abs(default[column] / limit - 1.0) < 0.02
