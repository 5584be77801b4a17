"""Iterative solution of the dense Dirichlet panel system, for meshes whose LU costs too much.

The influence matrix of a Dirichlet panel method is a second-kind integral operator: the −½ on
its diagonal dominates and most of its spectrum clusters between −1 and 0 around −½. What
slows a Krylov method is the part near 0: the thin fins, whose two faces (8 mm apart on the
sample) nearly cancel each other's doublets, give modes that are smooth over a whole fin (the
sample's 3,000-unknown mesh has 39 eigenvalues of modulus below 0.05). A block-Jacobi
preconditioner with each fin's rows in one block and the body in spatial clusters takes those
out exactly, and GMRES then converges in 26 to 28 iterations from 3,000 to 5,600 unknowns, so
the solve costs a few tens of matrix-vector products (memory-bound: one pass over the matrix
each) against the N³/3 multiply-adds of an LU factorisation.

GMRES is written here rather than taken from scipy.sparse.linalg because every unit problem
and every modal right-hand side of one mesh shares the matrix: the Arnoldi processes of all
right-hand sides advance in lockstep, so one pass over the matrix serves them all (scipy's gmres
takes one right-hand side at a time and would read the matrix once per right-hand side and
iteration).

Units: whatever the system's (the panel solver's μ in m per unit U); the tolerance is on the
relative residual ‖b − A x‖/‖b‖ of every right-hand side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from launchdiv_ros.core.errors import MeshError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Rows of one preconditioner block (a spatial cluster of control points) on the body.
BLOCK_SIZE = 1000
#: Rows of a group (a fin) kept in one block: the near-null modes of a thin fin's two faces
#: are smooth over the whole fin, and split into clusters of a few hundred rows GMRES needs
#: 140 iterations on the sample's 3,000-unknown mesh against 26 with each fin whole.
GROUP_SIZE = 6000
#: Relative residual every right-hand side is solved to: far below the discretisation error
#: (0.1 % and more on the meshes that need this path), and μ then agrees with LU to ≈ 1e-9.
RELATIVE_TOLERANCE = 1e-11
MAX_ITERATIONS = 400


def spatial_blocks(points: FloatArray, size: int = BLOCK_SIZE,
                   groups: IntArray | None = None, group_size: int | None = None
                   ) -> list[IntArray]:
    """Index sets of at most ``size`` points (N, 3) by recursive bisection along the widest
    extent at the median, nearby points sharing a block. With ``groups`` (N,) labels (< 0: no
    group), the points of each group stay together up to ``group_size`` points and are bisected
    on their own beyond it (a thin fin: its faces' near-null couplings span the whole fin)."""
    blocks: list[IntArray] = []
    everything = np.arange(points.shape[0], dtype=np.int64)
    if groups is None:
        stack = [everything]
    else:
        labels = np.asarray(groups)
        stack = [everything[labels < 0]]
        for label in np.unique(labels[labels >= 0]):
            members = everything[labels == label]
            if group_size is not None and members.size <= group_size:
                blocks.append(members)
            else:
                stack.append(members)
    while stack:
        index = stack.pop()
        if index.size == 0:
            continue
        if index.size <= size:
            blocks.append(index)
            continue
        cloud = points[index]
        axis = int(np.argmax(np.ptp(cloud, axis=0)))
        order = np.argsort(cloud[:, axis], kind="stable")
        half = index.size // 2
        stack.append(index[order[half:]])
        stack.append(index[order[:half]])
    return blocks


@dataclass(frozen=True, eq=False)
class BlockJacobi:
    """M⁻¹ for M the block diagonal of A over ``blocks`` (each block LU-factorised)."""

    blocks: list[IntArray]
    factors: list[tuple[FloatArray, NDArray[np.int32]]]

    @classmethod
    def of(cls, matrix: FloatArray, points: FloatArray, size: int = BLOCK_SIZE,
           groups: IntArray | None = None, group_size: int = GROUP_SIZE) -> BlockJacobi:
        """The diagonal blocks of ``matrix`` (N, N) over :func:`spatial_blocks` of its rows'
        control points ``points`` (N, 3) and ``groups``."""
        blocks = spatial_blocks(points, size, groups, group_size)
        factors = []
        for index in blocks:
            try:
                factors.append(scipy.linalg.lu_factor(matrix[np.ix_(index, index)],
                                                      check_finite=False))
            except (np.linalg.LinAlgError, ValueError) as err:
                raise MeshError(f"influence matrix: a diagonal block of {index.size} panels is "
                                f"singular ({err})") from err
        return cls(blocks, factors)

    def apply(self, vectors: FloatArray) -> FloatArray:
        """M⁻¹ X for X (N, L)."""
        out = np.empty_like(vectors)
        for index, lu in zip(self.blocks, self.factors, strict=True):
            out[index] = scipy.linalg.lu_solve(lu, vectors[index], check_finite=False)
        return out


@dataclass(frozen=True)
class GmresResult:
    """Solutions (N, L), the iterations taken and each right-hand side's final relative
    residual (recomputed as ‖b − A x‖/‖b‖, not the Arnoldi estimate)."""

    solution: FloatArray
    iterations: int
    residuals: FloatArray


def gmres(matrix: FloatArray, rhs: FloatArray, preconditioner: BlockJacobi, *,
          rtol: float = RELATIVE_TOLERANCE, max_iterations: int = MAX_ITERATIONS
          ) -> GmresResult:
    """Solve A X = B, B (N, L), by right-preconditioned GMRES (no restart), all columns in
    lockstep: one product A·(N × L) per iteration. Raises MeshError if a column's residual is
    still above ``rtol`` after ``max_iterations`` (a system this method cannot solve)."""
    b = np.asarray(rhs, dtype=float)
    single = b.ndim == 1
    b = b.reshape(b.shape[0], -1)
    n, columns = b.shape
    norms = np.linalg.norm(b, axis=0)
    live = norms > 0.0
    scale = np.where(live, norms, 1.0)
    basis = np.zeros((columns, max_iterations + 1, n))
    basis[:, 0] = (b / scale).T
    hessenberg = np.zeros((max_iterations + 1, max_iterations, columns))
    cosines = np.zeros((max_iterations, columns))
    sines = np.zeros((max_iterations, columns))
    g = np.zeros((max_iterations + 1, columns))
    g[0] = np.where(live, 1.0, 0.0)
    steps = 0
    for k in range(max_iterations):
        w = matrix @ preconditioner.apply(np.ascontiguousarray(basis[:, k].T))
        for col in range(columns):
            # Classical Gram–Schmidt twice: as stable as modified Gram–Schmidt, in BLAS passes.
            v = basis[col, :k + 1]
            vector = w[:, col]
            h = v @ vector
            vector = vector - h @ v
            again = v @ vector
            vector = vector - again @ v
            hessenberg[:k + 1, k, col] = h + again
            length = float(np.linalg.norm(vector))
            hessenberg[k + 1, k, col] = length
            basis[col, k + 1] = vector / length if length > 0.0 else 0.0
        for i in range(k):  # the rotations so far, then a new one for row k + 1
            upper = hessenberg[i, k].copy()
            hessenberg[i, k] = cosines[i] * upper + sines[i] * hessenberg[i + 1, k]
            hessenberg[i + 1, k] = -sines[i] * upper + cosines[i] * hessenberg[i + 1, k]
        radius = np.hypot(hessenberg[k, k], hessenberg[k + 1, k])
        safe = np.where(radius > 0.0, radius, 1.0)
        cosines[k] = np.where(radius > 0.0, hessenberg[k, k] / safe, 1.0)
        sines[k] = np.where(radius > 0.0, hessenberg[k + 1, k] / safe, 0.0)
        hessenberg[k, k] = radius
        hessenberg[k + 1, k] = 0.0
        g[k + 1] = -sines[k] * g[k]
        g[k] = cosines[k] * g[k]
        steps = k + 1
        if np.all(np.abs(g[k + 1]) <= 0.1 * rtol):
            break
    solution = np.zeros((n, columns))
    for col in range(columns):
        if not live[col]:
            continue
        triangle = hessenberg[:steps, :steps, col]
        y = scipy.linalg.solve_triangular(triangle, g[:steps, col], check_finite=False)
        solution[:, col] = y @ basis[col, :steps]
    solution = preconditioner.apply(solution) * scale
    residuals = np.linalg.norm(b - matrix @ solution, axis=0) / scale
    if np.any(residuals[live] > rtol):
        raise MeshError(f"influence matrix of {n} unknowns: GMRES reached a relative residual "
                        f"of {float(np.max(residuals)):.1e} in {steps} iterations (tolerance "
                        f"{rtol:.0e})")
    return GmresResult(solution[:, 0] if single else solution, steps, residuals)
