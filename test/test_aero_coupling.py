"""The panel coupling (core.aero.coupling): the deformed shape's normal wash solved on the loads'
factorisation, against the rigid slopes, the strip coupling where no deformation is involved, the
lumped beam's own shape functions, and slender-body theory with its curvature term.

Coarse meshes; tolerances in each test, from the measured values quoted beside them.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from launchdiv_ros.core.aero.coupling import (
    generalised_incidence_forces,
    incidence_pressure_slopes,
    modal_matrices,
)
from launchdiv_ros.core.aero.sections import loads_mesh
from launchdiv_ros.core.aero.solver import solve_flow
from launchdiv_ros.core.errors import InputError, UnsupportedError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.io.yaml_vehicle import vehicle_from_mapping
from launchdiv_ros.core.loads import strip_matrices
from launchdiv_ros.core.modal import ModeShapes, modal_basis, rigid_modes, shapes_along
from launchdiv_ros.core.pipeline import prepare, run_divergence
from launchdiv_ros.core.response import modal_operators
from launchdiv_ros.core.stability import boundary_of_operators

SAMPLE = str(Path(__file__).resolve().parent.parent / "config" / "sample_vehicle.yaml")


@pytest.fixture(scope="module")
def sample():
    vehicle = load_vehicle(SAMPLE)
    return vehicle, prepare(vehicle, "coarse", aero_coupling="panel")


def test_a_uniform_incidence_is_the_rigid_problem(sample):
    """One more right-hand side of ones: ∂Cp/∂α of the rigid solve, to round-off."""
    vehicle, _ = sample
    mesh = loads_mesh(vehicle, "coarse")
    flow = solve_flow(mesh, vehicle.flight.mach, 0.0)
    slopes = incidence_pressure_slopes(mesh, vehicle.flight.mach,
                                       np.ones((mesh.panel_count, 2)) * [1.0, -2.5], [1.0, -2.5])
    scale = np.max(np.abs(flow.dcp_dalpha))
    np.testing.assert_allclose(slopes[:, 0], flow.dcp_dalpha, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(slopes[:, 1], -2.5 * flow.dcp_dalpha, rtol=0, atol=3e-12 * scale)
    linear = incidence_pressure_slopes(mesh, vehicle.flight.mach, np.ones((mesh.panel_count, 1)),
                                       [1.0], pressure_rule="linear")
    np.testing.assert_allclose(linear[:, 0], flow.dcp_dalpha_linear, rtol=0, atol=1e-12 * scale)
    with pytest.raises(InputError, match="pressure_rule"):
        incidence_pressure_slopes(mesh, 0.8, np.ones((mesh.panel_count, 1)), [1.0],
                                  pressure_rule="newtonian")


def test_a_rigid_body_has_the_strip_stiffness(sample):
    """No deformation, the same loads: a rigid basis (translation, pitch) gets the strip A to
    round-off, and so do the rigid columns of the sample's nine-mode basis; the gust forcing of a
    uniform incidence is the strip model's G·1 (both: measured ≤ 3e-15 of the largest entry)."""
    vehicle, prepared = sample
    structure = vehicle.structure
    y, psi = rigid_modes(structure)
    rigid = ModeShapes(structure.x, y, psi)
    panel = modal_matrices(vehicle, rigid, resolution="coarse")
    strip = strip_matrices(y, psi, prepared.loads)
    scale = np.max(np.abs(strip.stiffness))
    np.testing.assert_allclose(panel.stiffness, strip.stiffness, rtol=0, atol=1e-12 * scale)
    # a heave plunges every station alike: its column of H is the strip one too
    np.testing.assert_allclose(panel.plunge[:, 0], strip.plunge[:, 0], rtol=0,
                               atol=1e-12 * np.max(np.abs(strip.plunge)))
    basis = prepared.basis
    full = strip_matrices(basis.deflection, basis.slope, prepared.loads)
    scale = np.max(np.abs(full.stiffness))
    np.testing.assert_allclose(prepared.matrices.stiffness[:, :2], full.stiffness[:, :2],
                               rtol=0, atol=1e-12 * scale)
    # …but not the elastic columns: the deformed shape's own aerodynamics differ
    assert np.max(np.abs(prepared.matrices.stiffness[:, 2:] - full.stiffness[:, 2:])) > 0.05 * scale
    mesh = loads_mesh(vehicle, "coarse")
    forces = generalised_incidence_forces(
        mesh, basis, vehicle.geometry.length, vehicle.flight.mach, vehicle.reference.area,
        vehicle.reference.diameter, extra=np.ones((mesh.panel_count, 1)), extra_tail=[1.0])
    gust = modal_operators(basis, prepared.loads).gust
    np.testing.assert_allclose(forces[:, -1], gust, rtol=0, atol=1e-12 * np.max(np.abs(gust)))


def test_shapes_between_the_stations_are_the_lumped_beams(sample):
    """The cubic through each span's end deflections and slopes (an independent Hermite spline
    agrees to round-off); its curvature at the fore end of a span is the TMM's bending moment
    over EI there (measured 2e-12 relative); straight beyond the end stations."""
    vehicle, prepared = sample
    basis = prepared.basis
    x = basis.stations_x
    points = np.linspace(x[0], x[-1], 401)
    y, psi = shapes_along(basis, points)
    for k in range(basis.count):
        spline = CubicHermiteSpline(x, basis.deflection[k], basis.slope[k])
        scale = np.max(np.abs(basis.deflection[k]))
        np.testing.assert_allclose(y[k], spline(points), rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(psi[k], spline(points, 1), rtol=0,
                                   atol=1e-11 * scale / (x[1] - x[0]))
    # ψ′ just aft of each station: M/EI of the transfer-matrix state there
    rigidity = vehicle.structure.flexural_rigidity
    h = 1e-7
    _, ahead = shapes_along(basis, x[:-1] + h)
    _, there = shapes_along(basis, x[:-1] + 2 * h)
    curvature = (there - ahead) / h
    for k in range(2, basis.count):
        expected = basis.moment[k, :-1] / rigidity
        np.testing.assert_allclose(curvature[k], expected, rtol=0,
                                   atol=2e-5 * np.max(np.abs(expected)))
    y_out, psi_out = shapes_along(basis, [0.0, vehicle.geometry.length])
    np.testing.assert_allclose(psi_out[:, 0], basis.slope[:, 0], rtol=1e-12)
    np.testing.assert_allclose(y_out[:, 1], basis.deflection[:, -1] + (
        vehicle.geometry.length - x[-1]) * basis.slope[:, -1], rtol=1e-12)


# A uniform free-free beam inside a slender ogive–cylinder–flare body (flat base, no fins): the
# nose lifts 2 S_nose, the flare 2 (S_base − S_nose), so it is statically stable and diverges.
BEAM_STATIONS = 12
BEAM_LENGTH = 4.0


def flared_beam(rigidity: float = 2e5):
    x = (np.arange(BEAM_STATIONS) + 0.5) * BEAM_LENGTH / BEAM_STATIONS
    mass = np.full(BEAM_STATIONS, 8.0)
    span = BEAM_LENGTH / BEAM_STATIONS
    document = {
        "name": "flared_beam", "reference": {"diameter": 0.16},
        "geometry": {"nose": {"shape": "tangent_ogive", "length": 0.64},
                     "sections": [{"length": 2.86, "aft_diameter": 0.16},
                                  {"length": 0.5, "aft_diameter": 0.32}], "base": "flat"},
        "structure": {"stations": {"x": x.tolist(), "mass": mass.tolist(),
                                   "rotary_inertia": (mass * span**2 / 12).tolist()},
                      "flexural_rigidity": [rigidity] * (BEAM_STATIONS - 1)},
        "flight": {"mach": 0.0, "alpha_deg": 5.0, "reference_lambda": 1000.0},
        "analysis": {"modes": 8, "lambda_sweep": [1000.0, 2000.0]},
    }
    return vehicle_from_mapping(document)


def slender_body_stiffness(vehicle, basis, curvature: bool) -> np.ndarray:
    """A_kl of slender-body theory: the load per length dN/dx = 2 q d(S α_l)/dx with α_l = ψ_l(x)
    (the slope of an independent Hermite spline of the mode), lumped on each segment's station
    as the structure takes it (force at x_j and its moment about x_j); without ``curvature`` the
    S α_l′ term is left out. Gauss–Legendre quadrature on every piece between the stations, the
    segment edges and the outline's breaks (the integrand is smooth on each)."""
    x = basis.stations_x
    length = vehicle.geometry.length
    area = vehicle.reference.area
    edges = np.r_[0.0, 0.5 * (x[1:] + x[:-1]), length]
    breaks = np.unique(np.r_[edges, x, vehicle.geometry.outline[0]])
    nodes, weights = np.polynomial.legendre.leggauss(24)
    splines = [CubicHermiteSpline(x, basis.deflection[k], basis.slope[k], extrapolate=True)
               for k in range(basis.count)]
    stiffness = np.zeros((basis.count, basis.count))
    h = 1e-6
    for a, b in itertools.pairwise(breaks):
        s = 0.5 * (a + b) + 0.5 * (b - a) * nodes
        w = 0.5 * (b - a) * weights
        j = np.clip(np.searchsorted(edges, 0.5 * (a + b)) - 1, 0, x.size - 1)
        radius = vehicle.geometry.radius(s)
        section = math.pi * radius**2
        d_section = math.pi * (vehicle.geometry.radius(s + h) ** 2
                               - vehicle.geometry.radius(s - h) ** 2) / (2 * h)
        for ell in range(basis.count):
            # beyond the end stations the free ends are straight: the end slope, no curvature
            inside = (s > x[0]) & (s < x[-1])
            slope = np.where(inside, splines[ell](np.clip(s, x[0], x[-1]), 1),
                             np.where(s <= x[0], basis.slope[ell, 0], basis.slope[ell, -1]))
            bend = np.where(inside, splines[ell](np.clip(s, x[0], x[-1]), 2), 0.0)
            load = 2.0 * (d_section * slope + (section * bend if curvature else 0.0)) / area
            work = basis.deflection[:, j, None] + (s - x[j]) * basis.slope[:, j, None]
            stiffness[:, ell] += work @ (w * load)
    return stiffness


def divergence_of(basis, loads, stiffness) -> float:
    operators = modal_operators(basis, loads)
    found = boundary_of_operators(type(operators)(
        frequencies=operators.frequencies, load_shape=operators.load_shape,
        stiffness=stiffness, gust=operators.gust), 1e7)
    assert found.kind == "divergence"
    return float(found.lambda_N)


def test_uniform_beam_boundary_against_slender_body_theory_with_its_curvature_term():
    """Slender-body theory gives dN/dx = 2q(S α)′ = 2q(S′α + S α′): the strip loads keep 2qS′α,
    the panel solution of the deformed shape carries the curvature term 2q S α′ too. On the
    flared beam the curvature term lowers slender-body theory's divergence by 14.7 %; the panel
    coupling lowers the panel strip boundary by 15.2 % (agreement within 1 % of the boundary), and
    each panel boundary lies within 5 % of its slender-body counterpart (measured −1.2 % strip,
    −1.7 % coupled: the 3D flare carries less than slender-body theory's 2ΔS)."""
    vehicle = flared_beam()
    prepared = prepare(vehicle, "coarse", aero_coupling="panel")
    basis, loads = prepared.basis, prepared.loads
    strip = divergence_of(basis, loads, strip_matrices(basis.deflection, basis.slope,
                                                       loads).stiffness)
    panel = divergence_of(basis, loads, prepared.matrices.stiffness)
    sbt_strip = divergence_of(basis, loads, slender_body_stiffness(vehicle, basis, False))
    sbt_full = divergence_of(basis, loads, slender_body_stiffness(vehicle, basis, True))
    assert sbt_full / sbt_strip - 1.0 < -0.10  # the curvature term matters here
    assert panel / strip - 1.0 == pytest.approx(sbt_full / sbt_strip - 1.0, abs=0.01)
    assert panel == pytest.approx(sbt_full, rel=0.05)
    assert strip == pytest.approx(sbt_strip, rel=0.05)
    # the same boundary from the pipeline (the coupling threaded through the sweep's operators)
    report = run_divergence(vehicle, [30000.0, 40000.0], prepared=prepared,
                            with_alpha_study=False, aero_coupling="panel")
    assert report.boundary.lambda_N == pytest.approx(panel, rel=1e-9)
    assert report.aero_coupling == "panel"


def test_sample_boundaries_with_the_panel_coupling_and_the_damping(sample):
    """On the sample (coarse mesh) the panel coupling raises the divergence boundary by 5.0 %
    (the curvature of the modes over the cylinder); with the aerodynamic damping it is still a
    divergence, 10.3 % higher again (measured 112641 → 118320 N; 130519 N)."""
    vehicle, prepared = sample
    strip = run_divergence(vehicle, prepared=prepared, with_alpha_study=False,
                           aero_coupling="strip")
    panel = run_divergence(vehicle, prepared=prepared, with_alpha_study=False,
                           aero_coupling="panel")
    damped = run_divergence(vehicle, prepared=prepared, with_alpha_study=False,
                            aero_coupling="panel", aero_damping=True)
    assert strip.boundary.kind == panel.boundary.kind == damped.boundary.kind == "divergence"
    assert panel.boundary.lambda_N / strip.boundary.lambda_N - 1.0 == pytest.approx(0.050,
                                                                                   abs=0.01)
    assert damped.boundary.lambda_N > panel.boundary.lambda_N
    assert (strip.aero_coupling, panel.aero_coupling) == ("strip", "panel")


def test_panel_coupling_is_refused_where_no_factorisation_is_kept():
    vehicle = load_vehicle(SAMPLE)
    basis = modal_basis(vehicle.structure, 4)
    with pytest.raises(UnsupportedError, match=r"^analysis\.aero_coupling = panel: not available "
                                               r"at mach = 2 \(supersonic_panel\)"):
        from launchdiv_ros.core.aero.methods import modal_matrices as by_method

        by_method(vehicle, basis, 2.0, "coarse")
    with pytest.raises(InputError, match=r"structure\.stations\.x"):
        modal_matrices(vehicle, ModeShapes(basis.stations_x[:-1], basis.deflection[:, :-1],
                                           basis.slope[:, :-1]), resolution="coarse")


def test_cli_refuses_the_panel_coupling_at_a_supersonic_mach_in_one_line(tmp_path, capsys):
    import yaml

    from launchdiv_ros.cli import main

    data = yaml.safe_load(Path(SAMPLE).read_text())
    data["flight"]["mach"] = 2.0
    path = tmp_path / "supersonic.yaml"
    path.write_text(yaml.safe_dump(data))
    for command in (["divergence", str(path)], ["respond", str(path), "--lambda", "30000"]):
        assert main([*command, "--resolution", "coarse", "--aero-coupling", "panel"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert "--aero-coupling = panel: not available at mach = 2 (supersonic_panel)" in err
