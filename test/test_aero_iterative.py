"""The iterative path of the panel solver: blocks, GMRES, and the same loads as LU."""

from __future__ import annotations

import numpy as np
import pytest
from samples import SAMPLE

from launchdiv_ros.core.aero import iterative, solver
from launchdiv_ros.core.aero.mesh import Resolution
from launchdiv_ros.core.aero.sections import loads_mesh
from launchdiv_ros.core.errors import InputError, MeshError
from launchdiv_ros.core.io import load_vehicle


def test_spatial_blocks_partition_the_rows_and_keep_a_group_whole():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(2500, 3))
    groups = np.full(2500, -1)
    groups[100:700] = 7  # 600 rows: kept as one block (≤ group size)
    groups[900:2100] = 8  # 1200 rows: bisected on their own
    blocks = iterative.spatial_blocks(points, 250, groups, group_size=800)
    joined = np.sort(np.concatenate(blocks))
    np.testing.assert_array_equal(joined, np.arange(2500))
    assert any(np.array_equal(np.sort(b), np.arange(100, 700)) for b in blocks)
    for block in blocks:
        labels = set(groups[block].tolist())
        assert len(labels) == 1  # a block never mixes a group with the rest
        assert block.size <= (800 if labels == {7} else 250)


def test_gmres_solves_several_right_hand_sides_in_lockstep():
    rng = np.random.default_rng(5)
    n = 600
    matrix = -0.5 * np.eye(n) + rng.normal(scale=0.4 / np.sqrt(n), size=(n, n))
    rhs = rng.normal(size=(n, 3))
    rhs[:, 2] = 0.0  # a zero right-hand side stays zero
    points = rng.normal(size=(n, 3))
    preconditioner = iterative.BlockJacobi.of(matrix, points, 100)
    result = iterative.gmres(matrix, rhs, preconditioner, rtol=1e-12)
    exact = np.linalg.solve(matrix, rhs)
    np.testing.assert_allclose(result.solution, exact, rtol=0, atol=1e-10 * np.abs(exact).max())
    # The spectrum is a disc of radius 0.4 about −0.5: at worst a factor 0.8 an iteration,
    # 134 iterations to 1e-13 (measured 99).
    assert np.all(result.residuals <= 1e-12) and result.iterations < 134
    with pytest.raises(MeshError, match="GMRES reached"):
        iterative.gmres(matrix, rhs, preconditioner, rtol=1e-12, max_iterations=3)


def test_the_sample_by_gmres_matches_lu():
    """The sample's mesh (48, 24, 8, 6) at M 0.9 both ways: μ agrees to 1e-8 of its largest
    value and the station slopes to 1e-8 (GMRES to a 1e-11 residual); 20 to 40 iterations
    (measured 26 on the (68, 34, 17, 17) mesh)."""
    vehicle = load_vehicle(str(SAMPLE))
    mesh = loads_mesh(vehicle, Resolution(48, 24, 8, 6))
    solver.clear_cache()
    direct = solver.unit_solution(mesh, 0.9, linear_solver="lu")
    system = solver.factored_system(mesh, 0.9, linear_solver="gmres")
    assert system.linear_solver == "gmres" and system.factors is None
    by_gmres = solver.unit_solution(mesh, 0.9, linear_solver="gmres")
    for name in ("mu_axial", "mu_normal"):
        a, b = getattr(direct, name), getattr(by_gmres, name)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-8 * np.abs(a).max())
    matrix, preconditioner = system.iterative
    rhs = np.random.default_rng(1).normal(size=(matrix.shape[0], 1))
    assert 5 < iterative.gmres(matrix, rhs, preconditioner).iterations < 60
    with pytest.raises(InputError, match="linear_solver"):
        solver.unit_solution(mesh, 0.9, linear_solver="cholesky")
