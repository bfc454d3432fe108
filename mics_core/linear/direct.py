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


def _gauged_solve(kernel, factorization, rhs: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``kernel(*factors, rhs, work, out)`` with the singular operator's gauge: the dropped equation's right-hand side
    set to 0 before, the mean removed after (shared by the two factorisations' ``solve``)."""
    if factorization.singular:
        rhs[factorization.gauge] = 0.0
    kernel(*factorization.factors, rhs, factorization.work, out)
    if factorization.singular:
        lk.remove_mean(out, factorization.cells)
    return out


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
        return _gauged_solve(lk.triangular_solve, self, rhs, out)


class SymmetricFactorization:
    """M = Pᵀ L D Lᵀ P of the finest-level operator with a fixed ordering and pattern, refactored from new weights.

    For an operator whose *values* change from step to step (the constrained coupling's β̃ follows the particles) but
    whose stencil does not: the ordering P and the pattern of L are computed once from the grid's structure, and
    :meth:`refactor` only redoes the numeric factorisation (Davis 2005, "LDL": up-looking LDLᵀ along the elimination
    tree, :func:`~mics_core.kernels.linear_kernels.ldl_numeric`, with the rows' patterns precomputed; no pivoting, M
    being symmetric positive definite once gauge-fixed). Measured at 48 × 40 cells (26 000 entries in L, ≈ 420 000
    multiply-adds): ≈ 0.5 ms per refactorisation on a quiet core against ≈ 5 ms for :class:`DirectPoissonSolver`
    (SuperLU, plus the conversion of its factors).

    P is SuperLU's minimum-degree ordering of Mᵀ + M computed on the structure (unit couplings), so it does not
    depend on β. Singular case (no outflow side): as :class:`DirectPoissonSolver`, the row and column of one gauge
    cell are replaced by its diagonal (φ_gauge = 0, that equation dropped; the caller removes the mean); the gauge
    is the cell with the largest diagonal when the pattern is built, and :meth:`gauge_is_open` tells when it no
    longer is an open cell (a new instance then picks another).

    Parameters
    ----------
    hierarchy : Hierarchy
        The iterative solver's hierarchy (level 0 is read: structure here, weights in :meth:`refactor`), with its
        level-0 coefficients written.
    cells : int
        nx · ny.
    """

    def __init__(self, hierarchy: Hierarchy, cells: int) -> None:
        n = cells
        self.cells = n
        self.singular = bool(hierarchy.singular)
        neighbour = hierarchy.neighbour[:, :n]
        coupled = hierarchy.slot_kind[:, :n] == 0
        diagonal = hierarchy.diagonal[:n]
        self.gauge = int(np.argmax(diagonal)) if self.singular else -1
        # ordering from the structure: unit couplings, diagonal degree + 1 (symmetric positive definite)
        own = np.broadcast_to(np.arange(n), (4, n))
        links = coupled & (neighbour != own)
        if self.singular:
            links &= (own != self.gauge) & (neighbour != self.gauge)
        rows, columns = own[links], neighbour[links]
        structure = sparse.csc_matrix((np.full(rows.size, -1.0), (rows, columns)), shape=(n, n))
        structure = structure + sparse.diags(np.asarray(-structure.sum(axis=1)).ravel() + 1.0)
        structure = sparse.csc_matrix(structure)
        permutation = sparse_linalg.splu(structure, permc_spec="MMD_AT_PLUS_A").perm_c.astype(np.int64)
        self.permutation = permutation
        # the upper-triangle pattern of B = P M Pᵀ (CSC) and where each diagonal and weight of M goes in it
        new_row = permutation[own]
        new_column = permutation[neighbour]
        keep = coupled & (new_row <= new_column)
        if self.singular:
            keep &= ((own != self.gauge) & (neighbour != self.gauge)) | (neighbour == own)
        key_weight = np.where(keep, new_column * n + new_row, -1)
        key_diagonal = permutation * n + permutation
        keys = np.unique(np.concatenate([key_diagonal, key_weight[keep]]))
        self.column_start = np.searchsorted(keys // n, np.arange(n + 1)).astype(np.int64)
        self.row_index = (keys % n).astype(np.int64)
        self.diagonal_entry = np.searchsorted(keys, key_diagonal).astype(np.int64)
        self.weight_entry = np.where(keep, np.searchsorted(keys, np.where(keep, key_weight, 0)), -1).astype(np.int64)
        self.value = np.zeros(keys.size)
        parent = np.zeros(n, dtype=np.int64)
        count = np.zeros(n, dtype=np.int64)
        flag = np.zeros(n, dtype=np.int64)
        entries = lk.ldl_symbolic(n, self.column_start, self.row_index, parent, count, flag)
        self.parent = parent
        self.lower_start = np.concatenate([[0], np.cumsum(count)]).astype(np.int64)
        self.lower_index = np.zeros(entries, dtype=np.int64)
        filled = np.zeros(n, dtype=np.int64)
        lk.ldl_pattern(n, self.column_start, self.row_index, self.lower_start, parent, self.lower_index, filled,
                       np.zeros(n, dtype=np.int64), np.full(n, -1, dtype=np.int64))
        assert np.array_equal(filled, count)
        self.row_start = np.zeros(n + 1, dtype=np.int64)
        self.row_column = np.zeros(entries, dtype=np.int64)
        self.row_slot = np.zeros(entries, dtype=np.int64)
        lk.ldl_row_structure(n, self.lower_start, self.lower_index, self.row_start, self.row_column, self.row_slot)
        self.lower_value = np.zeros(entries)
        self.diagonal = np.zeros(n)
        self._y = np.zeros(n)
        self.work = np.zeros(n)

    @property
    def factors(self) -> tuple:
        """(permutation, L start, index, value, D): the factor arguments of
        :func:`~mics_core.kernels.linear_kernels.ldl_solve`."""
        return self.permutation, self.lower_start, self.lower_index, self.lower_value, self.diagonal

    def gauge_is_open(self, hierarchy: Hierarchy) -> bool:
        """Whether the gauge cell's diagonal is still at least half the largest (always True when not singular)."""
        if not self.singular:
            return True
        diagonal = hierarchy.diagonal[:self.cells]
        return bool(diagonal[self.gauge] >= 0.5 * diagonal.max())

    def refactor(self, hierarchy: Hierarchy) -> bool:
        """Numeric LDLᵀ of the hierarchy's current level-0 operator; False if a pivot was not positive."""
        lk.ldl_assemble(hierarchy.diagonal, hierarchy.weight, self.cells, self.diagonal_entry, self.weight_entry,
                        self.value)
        done = lk.ldl_numeric(self.cells, self.column_start, self.row_index, self.value, self.lower_start,
                              self.lower_index, self.row_start, self.row_column, self.row_slot, self.lower_value,
                              self.diagonal, self._y)
        return done == self.cells

    def solve(self, rhs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """φ with M φ = rhs (zero mean when singular; ``rhs`` must then have zero mean), into ``out`` (cells,).

        ``rhs`` is left unchanged except its gauge entry, which is set to 0 (the dropped equation).
        """
        return _gauged_solve(lk.ldl_solve, self, rhs, out)
