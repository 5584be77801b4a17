"""Surface panel mesh: closedness, orientation, symmetry, wakes and the closed-form areas and
volumes it must converge to (launchdiv_ros.core.aero.mesh)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from launchdiv_ros.core.aero.mesh import (
    BASE,
    BODY,
    FIN,
    PanelMesh,
    Resolution,
    check_mesh,
    cosine_nodes,
    mesh_body_of_revolution,
    mesh_vehicle,
)
from launchdiv_ros.core.errors import InputError, MeshError, UnsupportedError
from launchdiv_ros.core.geometry import NOSE_SHAPES, nose_volume
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.vehicle import Fins, Geometry, Nose, Section

SAMPLE = Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml"
COARSE = Resolution.preset("coarse")


def sphere(radius: float, rings: int, circumferential: int) -> PanelMesh:
    theta = np.linspace(0.0, math.pi, rings + 1)
    return mesh_body_of_revolution(radius * (1.0 - np.cos(theta)), radius * np.sin(theta),
                                   "closed", circumferential)


def spheroid(a: float, b: float, rings: int, circumferential: int) -> PanelMesh:
    theta = np.linspace(0.0, math.pi, rings + 1)
    return mesh_body_of_revolution(a * (1.0 - np.cos(theta)), b * np.sin(theta), "closed",
                                   circumferential)


@pytest.fixture(scope="module")
def sample_geometry() -> Geometry:
    return load_vehicle(str(SAMPLE)).geometry


@pytest.fixture(scope="module")
def sample_mesh(sample_geometry: Geometry) -> PanelMesh:
    return mesh_vehicle(sample_geometry, COARSE)


def assert_mirror(mesh: PanelMesh) -> None:
    m = mesh.mirror_index
    n = mesh.panel_count
    assert np.array_equal(m[m], np.arange(n))
    assert np.all(m != np.arange(n))
    image = mesh.centroids[m] * np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(image, mesh.centroids, atol=1e-9)
    np.testing.assert_allclose(mesh.areas[m], mesh.areas, rtol=1e-9)
    assert np.all(mesh.component[m] == mesh.component) or mesh.component.max() >= FIN


# ---------------------------------------------------------------------------- closed forms


def test_sphere_area_and_volume_converge_to_closed_forms() -> None:
    radius = 0.7
    area_errors, volume_errors = [], []
    for n in (8, 16, 32):
        mesh = sphere(radius, n, 2 * n)
        check_mesh(mesh)
        area_errors.append(abs(mesh.surface_area / (4 * math.pi * radius**2) - 1.0))
        volume_errors.append(abs(mesh.volume / (4 * math.pi * radius**3 / 3) - 1.0))
    # An inscribed polyhedron: second order, each doubling cuts the error ≈ 4×.
    assert area_errors[-1] < 0.003 and volume_errors[-1] < 0.006
    for coarse, fine in itertools.pairwise(area_errors):
        assert fine < coarse / 3.5
    for coarse, fine in itertools.pairwise(volume_errors):
        assert fine < coarse / 3.5


def test_spheroid_volume_converges_to_4_pi_a_b2_over_3() -> None:
    a, b = 3.0, 0.5
    exact = 4.0 * math.pi * a * b * b / 3.0
    errors = []
    for n in (12, 24, 48):
        mesh = spheroid(a, b, n, n)
        check_mesh(mesh)
        errors.append(abs(mesh.volume / exact - 1.0))
    assert errors[-1] < 0.005
    assert errors[1] < errors[0] / 3.5 and errors[2] < errors[1] / 3.5


def test_cone_cylinder_flat_base_area_and_volume() -> None:
    radius, nose, body = 0.1, 0.5, 1.0
    geometry = Geometry(nose=Nose("cone", nose, 2 * radius), sections=(Section(body, 2 * radius),),
                        base="flat")
    slant = math.hypot(nose, radius)
    area = math.pi * radius * slant + 2 * math.pi * radius * body + math.pi * radius**2
    volume = math.pi * radius**2 * (nose / 3.0 + body)
    errors = []
    for circumferential in (8, 16, 32):
        mesh = mesh_vehicle(geometry, Resolution(10, circumferential, 4, 2))
        check_mesh(mesh)
        # Straight generators: the only error is the polygonal ring, factor sin(2π/n)·n/2π for
        # the volume and sin(π/n)·n/π for the area (exact for this faceted body).
        ring_volume = math.sin(2 * math.pi / circumferential) * circumferential / (2 * math.pi)
        assert mesh.volume == pytest.approx(volume * ring_volume, rel=1e-9)
        errors.append(abs(mesh.surface_area / area - 1.0))
    assert errors[-1] < 0.007
    assert errors[1] < errors[0] / 3.5 and errors[2] < errors[1] / 3.5


# ---------------------------------------------------------------------------- closedness


@pytest.mark.parametrize("shape", NOSE_SHAPES)
@pytest.mark.parametrize("base", ["flat", "closed"])
def test_every_nose_shape_and_base_is_closed_outward_and_converges(shape: str, base: str) -> None:
    radius = 0.08
    sections = (Section(1.0, 0.16),) + ((Section(0.3, 0.0),) if base == "closed" else ())
    geometry = Geometry(nose=Nose(shape, 0.5, 0.16), sections=sections, base=base)
    exact = nose_volume(shape, 0.5, radius) + math.pi * radius**2 * 1.0
    if base == "closed":
        exact += math.pi * radius**2 * 0.3 / 3.0
    errors = []
    for resolution in (Resolution(12, 8, 4, 2), Resolution(24, 16, 4, 2), Resolution(48, 32, 4, 2)):
        mesh = mesh_vehicle(geometry, resolution)
        check_mesh(mesh)
        assert mesh.volume > 0.0
        # Side normals point away from the axis.
        body = mesh.component == BODY
        yz = mesh.centroids[body, 1:]
        radial = yz / np.linalg.norm(yz, axis=1)[:, None]
        assert np.all(np.einsum("ij,ij->i", mesh.normals[body, 1:], radial) > 0.0)
        assert (BASE in mesh.component) == (base == "flat")
        assert_mirror(mesh)
        errors.append(abs(mesh.volume / exact - 1.0))
    assert errors[-1] < 0.01
    assert errors[2] < errors[1] < errors[0]


def test_profile_body_is_closed() -> None:
    geometry = Geometry(profile_x=[0.0, 0.2, 0.8, 1.2], profile_radius=[0.0, 0.05, 0.06, 0.04],
                        base="flat")
    mesh = mesh_vehicle(geometry, COARSE)
    check_mesh(mesh)
    # Straight generators between profile points: only the polygonal ring error remains.
    x, r = geometry.outline
    exact = float(np.sum(math.pi * np.diff(x) * (r[:-1] ** 2 + r[:-1] * r[1:] + r[1:] ** 2) / 3))
    n = COARSE.circumferential
    assert mesh.volume == pytest.approx(exact * math.sin(2 * math.pi / n) * n / (2 * math.pi),
                                        rel=1e-9)
    for shoulder in (0.2, 0.8):
        assert np.any(np.isclose(mesh.vertices[:, 0], shoulder, rtol=0.0, atol=1e-12))


def test_tip_and_closed_tail_are_triangles() -> None:
    mesh = sphere(1.0, 10, 12)
    triangles = mesh.panels[:, 3] == mesh.panels[:, 2]
    x = mesh.centroids[:, 0]
    assert np.count_nonzero(triangles) == 24
    assert np.all((x[triangles] < 0.2) | (x[triangles] > 1.8))
    assert np.all(~triangles[(x > 0.2) & (x < 1.8)])


def test_flat_base_disc_has_triangles_at_centre_and_faces_aft() -> None:
    geometry = Geometry(nose=Nose("cone", 0.5, 0.2), sections=(Section(1.0, 0.2),), base="flat")
    mesh = mesh_vehicle(geometry, Resolution(10, 24, 4, 2))
    base = mesh.component == BASE
    np.testing.assert_allclose(mesh.normals[base], np.tile([1.0, 0.0, 0.0], (base.sum(), 1)),
                               atol=1e-12)
    triangles = base & (mesh.panels[:, 3] == mesh.panels[:, 2])
    assert np.count_nonzero(triangles) == 24
    n = 24
    polygon = 0.5 * n * math.sin(2 * math.pi / n) * 0.1**2
    assert mesh.areas[base].sum() == pytest.approx(polygon, rel=1e-12)


# ---------------------------------------------------------------------------- symmetry, wakes


def test_mirror_index_is_an_involution_mapping_y_to_minus_y(sample_mesh: PanelMesh) -> None:
    assert_mirror(sample_mesh)
    assert_mirror(sphere(1.0, 6, 8))
    image = sample_mesh.mirrored()
    check_mesh(image)
    np.testing.assert_allclose(image.centroids, sample_mesh.centroids[sample_mesh.mirror_index],
                               atol=1e-12)
    np.testing.assert_allclose(image.normals,
                               sample_mesh.normals[sample_mesh.mirror_index], atol=1e-9)


def test_no_panel_straddles_the_pitch_plane(sample_mesh: PanelMesh) -> None:
    y = sample_mesh.corners[:, :, 1]
    tol = 1e-12
    assert not np.any((y.max(axis=1) > tol) & (y.min(axis=1) < -tol))


def test_stretched_scales_x_about_the_nose_tip(sample_mesh: PanelMesh) -> None:
    stretched = sample_mesh.stretched(1.25)
    check_mesh(stretched)
    assert stretched.volume == pytest.approx(1.25 * sample_mesh.volume, rel=1e-12)
    np.testing.assert_allclose(stretched.vertices[:, 0], 1.25 * sample_mesh.vertices[:, 0])
    assert np.array_equal(stretched.panels, sample_mesh.panels)
    with pytest.raises(InputError):
        sample_mesh.stretched(0.0)


# ---------------------------------------------------------------------------- presets, errors


def test_preset_panel_counts(sample_geometry: Geometry) -> None:
    counts = {name: mesh_vehicle(sample_geometry, Resolution.preset(name)).panel_count
              for name in ("coarse", "default", "fine")}
    assert 300 <= counts["coarse"] <= 600
    assert counts["default"] >= 2000
    assert counts["fine"] >= 6000
    with pytest.raises(InputError):
        Resolution.preset("medium")


@pytest.mark.parametrize("field,value", [("circumferential", 2), ("circumferential", 7),
                                         ("axial", 1), ("chordwise", 1), ("spanwise", 0)])
def test_degenerate_resolution_raises_mesh_error(field: str, value: int) -> None:
    counts = {"axial": 10, "circumferential": 8, "chordwise": 4, "spanwise": 2, field: value}
    with pytest.raises(MeshError, match=field):
        Resolution(**counts)


def test_degenerate_outline_raises_mesh_error() -> None:
    with pytest.raises(MeshError):
        mesh_body_of_revolution([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], "closed", 2)
    with pytest.raises(MeshError):
        mesh_body_of_revolution([0.0, 1.0, 1.0], [0.0, 1.0, 0.0], "closed", 8)
    with pytest.raises(MeshError):
        mesh_body_of_revolution([0.0, 1.0, 2.0], [0.0, 1.0, 0.5], "closed", 8)
    with pytest.raises(MeshError):
        mesh_body_of_revolution([0.0, 1.0], [0.0, 1.0], "flat", 8)


def test_check_mesh_catches_flipped_open_and_degenerate_meshes(sample_mesh: PanelMesh) -> None:
    m = sample_mesh
    reversed_loops = m.panels[:, ::-1].copy()
    triangles = m.panels[:, 3] == m.panels[:, 2]
    reversed_loops[triangles] = m.panels[triangles][:, [2, 1, 0, 0]]
    flipped = PanelMesh(m.vertices, reversed_loops, m.component, m.mirror_index, m.wake_edges,
                        m.wake_upper, m.wake_lower)
    with pytest.raises(MeshError, match="volume"):
        check_mesh(flipped)
    one = m.panels.copy()
    quad = int(np.flatnonzero(~triangles)[10])
    one[quad] = one[quad, ::-1]
    with pytest.raises(MeshError, match=r"twice|open"):
        check_mesh(PanelMesh(m.vertices, one, m.component, m.mirror_index, m.wake_edges,
                             m.wake_upper, m.wake_lower))
    keep = np.arange(m.panel_count) != 3
    with pytest.raises(MeshError, match="open"):
        check_mesh(PanelMesh(m.vertices, m.panels[keep], m.component[keep],
                             np.zeros(keep.sum(), dtype=int), m.wake_edges[:0], m.wake_upper[:0],
                             m.wake_lower[:0]))
    collapsed = m.panels.copy()
    collapsed[7] = (collapsed[7, 0], collapsed[7, 0], collapsed[7, 1], collapsed[7, 1])
    with pytest.raises(MeshError, match="degenerate"):
        check_mesh(PanelMesh(m.vertices, collapsed, m.component, m.mirror_index, m.wake_edges,
                             m.wake_upper, m.wake_lower))


def test_cosine_nodes_cluster_at_both_ends() -> None:
    nodes = cosine_nodes(10)
    assert nodes[0] == 0.0 and nodes[-1] == 1.0
    steps = np.diff(nodes)
    assert steps[0] < steps[5] / 5 and steps[-1] < steps[5] / 5
    np.testing.assert_allclose(steps, steps[::-1], atol=1e-15)


def test_unsymmetric_fin_roll_is_refused() -> None:
    fins = Fins(4, 0.2, 0.1, 0.1, 0.1, 1.2, 0.005, roll_deg=30.0)
    geometry = Geometry(nose=Nose("cone", 0.5, 0.16), sections=(Section(1.0, 0.16),),
                        base="flat", fins=fins)
    with pytest.raises(UnsupportedError, match="roll_deg"):
        mesh_vehicle(geometry, COARSE)


# ---------------------------------------------------------------------------- fins


def finned(fins: Fins, base: str = "flat") -> Geometry:
    sections = (Section(1.0, 0.16),) + ((Section(0.3, 0.0),) if base == "closed" else ())
    return Geometry(nose=Nose("tangent_ogive", 0.5, 0.16), sections=sections, base=base,
                    fins=fins)


FIN_SETS = {
    "four_plus": Fins(4, 0.2, 0.1, 0.1, 0.1, 1.25, 0.006),
    "four_cross": Fins(4, 0.2, 0.1, 0.1, 0.1, 1.25, 0.006, roll_deg=45.0),
    "three": Fins(3, 0.2, 0.1, 0.1, 0.1, 1.25, 0.006),
    "six": Fins(6, 0.2, 0.1, 0.1, 0.1, 1.25, 0.006),
    "pointed_tip": Fins(4, 0.2, 0.0, 0.1, 0.2, 1.25, 0.006),
    "te_at_base": Fins(4, 0.2, 0.1, 0.1, 0.1, 1.3, 0.006),
    "pair_sideways": Fins(2, 0.2, 0.1, 0.1, 0.1, 1.25, 0.006, roll_deg=90.0),
}


@pytest.mark.parametrize("name", sorted(FIN_SETS))
def test_finned_bodies_are_closed_symmetric_and_shed_from_te_and_rim(name: str) -> None:
    fins = FIN_SETS[name]
    geometry = finned(fins)
    resolution = Resolution(16, 16, 6, 3)
    mesh = mesh_vehicle(geometry, resolution)
    check_mesh(mesh)
    assert_mirror(mesh)
    assert set(np.unique(mesh.component)) == {BODY, BASE, *range(FIN, FIN + fins.count)}
    edges = mesh.vertices[mesh.wake_edges]  # (W, 2, 3)
    upper, lower = mesh.component[mesh.wake_upper], mesh.component[mesh.wake_lower]
    rim = (upper == BODY) & (lower == BASE)
    fin = (upper >= FIN) & (upper == lower)
    assert np.all(rim | fin)
    assert np.count_nonzero(fin) == fins.count * resolution.spanwise
    # The base rim: x = L, r = R, and the whole ring.
    np.testing.assert_allclose(edges[rim][..., 0], geometry.length, atol=1e-12)
    np.testing.assert_allclose(np.hypot(edges[rim][..., 1], edges[rim][..., 2]), 0.08, atol=1e-12)
    ring = np.linalg.norm(edges[rim][:, 1] - edges[rim][:, 0], axis=1).sum()
    assert ring == pytest.approx(2 * math.pi * 0.08, rel=0.03)
    # Fin trailing edges: on the TE line x = x_TE,root + η (sweep + c_t − c_r), zero thickness
    # (on the fin mid-plane), the segments adding up to the TE line length.
    angles = np.radians(fins.roll_deg + 360.0 * (upper[fin] - FIN) / fins.count)
    e_s = np.stack([np.zeros_like(angles), np.sin(angles), np.cos(angles)], axis=1)
    e_t = np.stack([np.zeros_like(angles), np.cos(angles), -np.sin(angles)], axis=1)
    for end in (0, 1):
        point = edges[fin][:, end]
        np.testing.assert_allclose(np.einsum("ij,ij->i", point, e_t), 0.0, atol=1e-12)
        rho = np.einsum("ij,ij->i", point, e_s)
        eta = np.clip((rho - 0.08) / fins.span, 0.0, 1.0)
        x_te = fins.trailing_edge_x + eta * (fins.sweep_length + fins.tip_chord - fins.root_chord)
        np.testing.assert_allclose(point[:, 0], x_te, atol=1e-9)
    te_length = math.hypot(fins.span, fins.sweep_length + fins.tip_chord - fins.root_chord)
    segments = np.linalg.norm(edges[fin][:, 1] - edges[fin][:, 0], axis=1)
    assert segments.sum() == pytest.approx(fins.count * te_length, rel=1e-3)


def test_sample_vehicle_fins_point_where_roll_says(sample_geometry: Geometry,
                                                   sample_mesh: PanelMesh) -> None:
    fins = sample_geometry.fins
    assert fins is not None and fins.roll_deg == 0.0
    tip = 0.08 + fins.span
    # roll 0: fin 0 points +z (top), fin 1 +y (starboard), fin 2 −z, fin 3 −y.
    for k, direction in enumerate([(0, 0, 1), (0, 1, 0), (0, 0, -1), (0, -1, 0)]):
        corners = sample_mesh.corners[sample_mesh.component == FIN + k].reshape(-1, 3)
        e_s = np.array(direction, dtype=float)
        e_t = np.array([0.0, e_s[2], -e_s[1]])
        assert (corners @ e_s).max() == pytest.approx(tip, rel=1e-12)
        assert (corners @ e_s).min() > 0.08 - fins.thickness
        assert np.abs(corners @ e_t).max() == pytest.approx(fins.thickness / 2, rel=0.02)
        assert np.all(corners[:, 0] >= fins.root_leading_edge_x - 1e-12)
        assert np.all(corners[:, 0] <= fins.trailing_edge_x + fins.sweep_length + 1e-12)


def test_fin_volume_and_wetted_area_converge_to_the_section_integrals() -> None:
    from scipy.integrate import simpson

    fins = FIN_SETS["four_plus"]
    geometry = finned(fins)
    # Independent dense quadrature of the stated shape: NACA 00xx closed-TE thickness of
    # absolute max thickness t; the exposed fin is ruled from root to tip.
    xi = np.linspace(0.0, 1.0, 400001)
    poly = 0.2969 * np.sqrt(xi) - 0.1260 * xi - 0.3516 * xi**2 + 0.2843 * xi**3 - 0.1036 * xi**4
    f = poly / poly.max()
    section_ratio = float(simpson(f, x=xi))  # section area = t c · section_ratio
    mean_chord = 0.5 * (fins.root_chord + fins.tip_chord)
    fin_volume = fins.count * fins.thickness * section_ratio * mean_chord * fins.span
    eta = np.linspace(0.0, 1.0, 201)
    chord = fins.root_chord + eta * (fins.tip_chord - fins.root_chord)
    x_eta = fins.sweep_length + xi[:, None] * (fins.tip_chord - fins.root_chord)
    h_xi = np.gradient(0.5 * fins.thickness * f, xi)[:, None]
    # The root sits on the body at ρ = √(r² − h²), so the span grows by r − √(r² − h²).
    span = (fins.span + 0.08 - np.sqrt(0.08**2 - (0.5 * fins.thickness * f) ** 2))[:, None]
    element = np.sqrt((h_xi * span) ** 2 + (h_xi * x_eta) ** 2 + (chord * span) ** 2)
    side = simpson(simpson(element, x=eta, axis=1)[1:-1], x=xi[1:-1])
    cap = fins.thickness * section_ratio * fins.tip_chord
    fin_area = fins.count * (2.0 * side + cap)

    volume_errors, area_errors = [], []
    for n in (4, 8, 16):
        mesh = mesh_vehicle(geometry, Resolution(2 * n, 4 * n, 2 * n, n))
        body = mesh.component == BODY
        stations = np.unique(np.round(mesh.corners[body][..., 0], 12))
        radius = geometry.radius(stations)
        radius[0] = 0.0
        # The same body rings without the fins (the 4·n nodes fall on the same angles).
        bare = mesh_body_of_revolution(stations, radius, "flat", 4 * n,
                                       base_rings=max(1, 4 * n // 8))
        volume_errors.append(abs((mesh.volume - bare.volume) / fin_volume - 1.0))
        area_errors.append(abs(mesh.areas[mesh.component >= FIN].sum() / fin_area - 1.0))
    # The residual volume error is the polygonal ring under the fin root, ∝ 1/n².
    # Measured: volume 0.96 %, 0.20 %, 0.027 %; area 0.17 %, 0.055 %, 0.001 %.
    assert volume_errors[-1] < 0.001 and volume_errors[2] < volume_errors[1] < volume_errors[0]
    assert area_errors[-1] < 3e-4 and area_errors[2] < area_errors[1] < area_errors[0]


def test_axial_nodes_cluster_at_tip_shoulders_fin_edges_and_base(sample_geometry: Geometry,
                                                                 sample_mesh: PanelMesh) -> None:
    body = sample_mesh.component == BODY
    x = np.unique(np.round(sample_mesh.corners[body][..., 0], 12))
    fins = sample_geometry.fins
    assert fins is not None
    targets = [0.0, *sample_geometry.shoulders, fins.root_leading_edge_x, fins.trailing_edge_x,
               sample_geometry.length]
    steps = np.diff(x)
    for target in targets:
        i = int(np.argmin(np.abs(x - target)))
        assert abs(x[i] - target) < 1e-12
        around = steps[max(i - 1, 0):i + 1]
        assert around.min() < 0.25 * steps.max()
    # Under the fin root the stations are the fin's cosine chordwise nodes.
    root = x[(x >= fins.root_leading_edge_x - 1e-12) & (x <= fins.trailing_edge_x + 1e-12)]
    expected = fins.root_leading_edge_x + fins.root_chord * cosine_nodes(COARSE.chordwise)
    np.testing.assert_allclose(root, expected, atol=1e-12)


def test_fins_too_thick_for_the_ring_raise_mesh_error() -> None:
    fins = Fins(8, 0.2, 0.1, 0.1, 0.1, 1.25, 0.07)  # roots 2·26° wide, 45° apart
    with pytest.raises(MeshError, match="circumferential"):
        mesh_vehicle(finned(fins), Resolution(8, 8, 4, 2))


def test_plot_mesh_writes_a_png(tmp_path: Path, sample_mesh: PanelMesh) -> None:
    from launchdiv_ros.plots.mesh import plot_mesh

    by_component = plot_mesh(sample_mesh, None, tmp_path / "mesh.png")
    by_value = plot_mesh(sample_mesh, sample_mesh.normals[:, 2], tmp_path / "cp.png",
                         value_label="n_z")
    for path in (by_component, by_value):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20000
    with pytest.raises(ValueError, match="panels"):
        plot_mesh(sample_mesh, np.zeros(3), tmp_path / "bad.png")


def test_fin_root_over_a_boattail_shoulder_and_on_a_closed_tail() -> None:
    # The 1.2 m shoulder lies under the fin root: it becomes a fin chordwise node too.
    fins = Fins(4, 0.4, 0.1, 0.1, 0.1, 1.0, 0.006)
    geometry = Geometry(nose=Nose("von_karman", 0.5, 0.16),
                        sections=(Section(0.7, 0.16), Section(0.3, 0.12)), base="flat", fins=fins)
    mesh = mesh_vehicle(geometry, COARSE)
    check_mesh(mesh)
    assert_mirror(mesh)
    for part in (mesh.component == BODY, mesh.component >= FIN):
        x = mesh.corners[part][..., 0]
        assert np.any(np.abs(x - 1.2) < 1e-12)
    # A closed tail behind the fins: only the fin trailing edges shed.
    fins = Fins(3, 0.3, 0.1, 0.1, 0.1, 0.9, 0.006)
    geometry = Geometry(nose=Nose("cone", 0.5, 0.16),
                        sections=(Section(0.7, 0.16), Section(0.3, 0.0)), base="closed", fins=fins)
    mesh = mesh_vehicle(geometry, COARSE)
    check_mesh(mesh)
    assert_mirror(mesh)
    assert len(mesh.wake_edges) == 3 * COARSE.spanwise
    assert np.all(mesh.component[mesh.wake_upper] >= FIN)


def test_resolution_presets_list_is_what_preset_accepts(sample_geometry: Geometry) -> None:
    from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS

    panels = [mesh_vehicle(sample_geometry, Resolution.preset(n)).panel_count
              for n in RESOLUTION_PRESETS]
    assert panels == sorted(panels) and len(set(panels)) == 3  # coarsest first


# ---------------------------------------------------------------------------- segment edges


def test_aligned_nodes_snap_or_insert_and_keep_fixed_nodes() -> None:
    from launchdiv_ros.core.aero.mesh import aligned_nodes

    nodes = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    # 1.2 is within a quarter spacing of 1.0: that node moves; 2.5 is not: a node is inserted
    out = aligned_nodes(nodes, [1.2, 2.5])
    np.testing.assert_array_equal(out, [0.0, 1.2, 2.0, 2.5, 3.0, 4.0])
    # a fixed node never moves: the cut beside it is inserted
    out = aligned_nodes(nodes, [1.2], fixed=[False, True, False, False, False])
    np.testing.assert_array_equal(out, [0.0, 1.0, 1.2, 2.0, 3.0, 4.0])
    # cuts outside, or on a node, change nothing
    np.testing.assert_array_equal(aligned_nodes(nodes, [-1.0, 0.0, 2.0, 4.0, 9.0]), nodes)
    # a cut nearest to an end (which never moves) is inserted beside it
    np.testing.assert_array_equal(aligned_nodes(nodes, [3.9, 0.1]),
                                  [0.0, 0.1, 1.0, 2.0, 3.0, 3.9, 4.0])


@pytest.mark.parametrize("section", ["naca00xx", "biconvex"])
def test_vehicle_meshes_put_a_ring_on_every_segment_edge(section: str) -> None:
    """No body panel straddles a cut; a cut under the fin root is a chordwise node of the fin
    (so the body rings there keep welding to it); the mesh stays closed and symmetric."""
    fins = Fins(4, 0.4, 0.2, 0.15, 0.2, 1.4, 0.006)
    geometry = Geometry(nose=Nose("tangent_ogive", 0.5, 0.16), sections=(Section(1.5, 0.16),),
                        base="flat", fins=fins)
    cuts = [0.33, 0.9, 1.5, 1.61]  # 1.5 and 1.61 lie under the fin root (1.4 … 1.8)
    mesh = mesh_vehicle(geometry, COARSE, fin_section=section, cuts=cuts)
    check_mesh(mesh)
    assert_mirror(mesh)
    body = mesh.corners[mesh.component == BODY][..., 0]
    for cut in cuts:
        straddle = (body.min(axis=1) < cut - 1e-12) & (body.max(axis=1) > cut + 1e-12)
        assert not np.any(straddle), cut
        assert np.any(np.abs(body - cut) < 1e-12), cut
    root = mesh.corners[mesh.component >= FIN][..., 0]
    for cut in cuts[2:]:
        assert np.any(np.abs(root - cut) < 1e-12), cut
    plain = mesh_vehicle(geometry, COARSE, fin_section=section)
    assert mesh.panel_count > plain.panel_count
    assert mesh.volume == pytest.approx(plain.volume, rel=0.01)
