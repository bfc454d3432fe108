"""Sparse direct solve of the pressure equation ∇·(β∇φ) = b for an operator that does not change (docs/method.md §4.3).

The matrix is the finest-level finite-volume form M = −ΔV L of :mod:`mics_core.kernels.linear_kernels`, assembled
from the very weights the iterative solver applies (``Hierarchy.neighbour``, ``weight``, ``diagonal`` of level 0,
after :meth:`~mics_core.linear.poisson.PoissonSolver.set_coefficients`): row c holds diag_c on the diagonal and
−W[k, c] at the column of each coupled neighbour nb[k, c] (periodic wrap, walls and inlets W = 0, outflow faces only
in diag_c). It is factored once by SuperLU (``scipy.sparse.linalg.splu``, minimum-degree ordering of Mᵀ + M, which
for the 5-point stencil has about half the fill of the default COLAMD ordering); each solve is then the two
triangular sweeps of :func:`mics_core.kernels.linear_kernels.triangular_solve` on the factors (row-oriented, measured
≈ 25 % faster than SuperLU's own solve at 48 × 40 cells).

Singular case (no outflow side, docs/method.md §4.3 [choice]): M has the constants as null space and 1ᵀM = 0 (M is
symmetric), so for a zero-mean right-hand side one equation is implied by the others. The factored matrix is M with
the row and column of one *gauge cell* replaced by its diagonal entry (φ_gauge = 0, that equation dropped); the
solution is then shifted to zero mean, which is the normalisation of the iterative solver (zero-mean φ), so both
solve the same problem and differ only by the iterative solver's residual. The gauge cell is the one with the
largest diagonal (an open fluid cell, never one inside a body where β̃ is floored).

Units: the system is the iterative solver's finite-volume form M φ = b (:mod:`mics_core.linear.poisson`): M in
m³/kg (β times a dimensionless stencil); in the projection φ is the pressure correction [Pa] and b = −ΔV D/Δt
[m²/s²], D the divergence [1/s], ΔV the cell area [m²].
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from ..kernels import linear_kernels as lk
from .hierarchy import Hierarchy


def finite_volume_matrix(hierarchy: Hierarchy, cells: int) -> sparse.csc_matrix:
    """M = −ΔV L of the finest level as a sparse matrix, from the hierarchy's current level-0 weights.

    Parameters
    ----------
    hierarchy : Hierarchy
        With coefficients written (``PoissonSolver.set_coefficients``).
    cells : int
        nx · ny.

    Returns
    -------
    (cells, cells) CSC matrix
        (M φ)_c = diag_c φ_c − Σ_k W[k, c] φ_{nb[k, c]}; entries of a repeated neighbour are summed.
    """
    neighbour = hierarchy.neighbour[:, :cells]
    weight = hierarchy.weight[:, :cells]
    rows = np.concatenate([np.tile(np.arange(cells), 4), np.arange(cells)])
    columns = np.concatenate([neighbour.ravel(), np.arange(cells)])
    values = np.concatenate([-weight.ravel(), hierarchy.diagonal[:cells]])
    keep = values != 0.0
    return sparse.csc_matrix((values[keep], (rows[keep], columns[keep])), shape=(cells, cells))


class DirectPoissonSolver:
    """LU factorisation of the finest-level operator M (module docstring), built once.

    Parameters
    ----------
    hierarchy : Hierarchy
        The iterative solver's hierarchy with its coefficients written; only level 0 is read.
    cells : int
        nx · ny.

    Attributes
    ----------
    matrix : (cells, cells) CSC matrix — M itself (without the gauge), for checks.
    singular : bool — constant null space (no outflow side).
    gauge : int — the cell fixed at φ = 0 before the mean is removed (−1 when not singular).
    """

    def __init__(self, hierarchy: Hierarchy, cells: int) -> None:
        self.cells = cells
        self.singular = bool(hierarchy.singular)
        self.matrix = finite_volume_matrix(hierarchy, cells)
        factored = self.matrix
        self.gauge = -1
        if self.singular:
            diagonal = hierarchy.diagonal[:cells]
            self.gauge = int(np.argmax(diagonal))
            keep = np.ones(cells)
            keep[self.gauge] = 0.0
            mask = sparse.diags(keep)
            factored = (mask @ self.matrix @ mask + sparse.csc_matrix(
                ([diagonal[self.gauge]], ([self.gauge], [self.gauge])), shape=(cells, cells))).tocsc()
        lu = sparse_linalg.splu(factored, permc_spec="MMD_AT_PLUS_A")
        lower = sparse.tril(lu.L, -1).tocsr()
        upper = sparse.triu(lu.U, 1).tocsr()
        lower.sort_indices()
        upper.sort_indices()
        self.factors = (lower.indptr.astype(np.int64), lower.indices.astype(np.int64), lower.data.copy(),
                        upper.indptr.astype(np.int64), upper.indices.astype(np.int64), upper.data.copy(),
                        1.0 / lu.U.diagonal(), lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64))
        """(lower start, index, value, upper start, index, value, 1/diag U, row and column permutation): the
        arguments of :func:`~mics_core.kernels.linear_kernels.triangular_solve`."""
        self.work = np.zeros(cells)

    def solve(self, rhs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """φ with M φ = rhs (zero mean when singular; ``rhs`` must then have zero mean), into ``out`` (cells,).

        ``rhs`` is left unchanged except its gauge entry, which is set to 0 (the dropped equation).
        """
        if self.singular:
            rhs[self.gauge] = 0.0
        lk.triangular_solve(*self.factors, rhs, self.work, out)
        if self.singular:
            lk.remove_mean(out, self.cells)
        return out
