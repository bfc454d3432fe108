"""Initial guesses for a sequence of pressure solves from the span of their recent solutions (docs/method.md §4.3).

A run solves M φ = b once or twice per step with an operator M (the finite-volume form of ∇·(β∇·),
:mod:`mics_core.kernels.linear_kernels`) and right-hand sides that change little from one solve to the next. Fischer's
projection method (P. F. Fischer, "Projection techniques for iterative solution of Ax = b with successive
right-hand sides", Comput. Methods Appl. Mech. Engrg. 163 (1998) 193–204) keeps the last K solutions and an
M-orthonormal basis q_1 … q_m of their span (q_iᵀ M q_j = δ_ij, m ≤ K) and starts each solve from

    φ₀ = Σ_i (q_iᵀ b) q_i ,

the M-orthogonal projection of the solution M⁻¹ b onto that span — the vector of the span nearest to it in the
M-norm, found without solving anything. Bi-CGSTAB then solves for the rest to the same tolerance relative to ‖b‖₂, so
the result meets the same criterion as from a zero start; only the iteration count changes (a guess whose residual
exceeds ‖b‖₂ is not used: the solve starts from zero). Each new solution is stored, over the oldest when K are kept.
When M changes (β follows the particles, once per step) the basis is rebuilt from the stored solutions under the new
M before the next solve — newest first, each M-orthogonalised against the newer ones by modified Gram–Schmidt, K
operator applications — which keeps the projection exact for the current operator; the solutions of a step's later
solves (same M) join at the next rebuild.

M is symmetric positive semi-definite; when it is singular (no outflow side) every stored solution has zero mean, so
the M inner product is positive on their span. The kernels are in :mod:`mics_core.kernels.linear_kernels`
(``guess_rebuild``, ``guess_store``, ``guess_initial``) and run inside the C-HSMAC kernel.
"""

from __future__ import annotations

import numpy as np

from ..parameters import require_whole_number


class ProjectedGuess:
    """The stored solutions and basis of the projected initial guess: up to ``vectors`` solutions on ``cells`` cells.

    ``raw`` (K, N) the last solutions, a ring; ``basis`` (K, N) M-orthonormal rows spanning them under the operator
    of the last rebuild, newest first, ``image`` (K, N) their M images; ``counts`` (3,) int64 [stored solutions,
    basis rows, the ring row the next solution goes to], updated in place by the kernels. The content is run state:
    a run restarted from a file starts with none, so it takes other (equally converged) iterates than the
    uninterrupted run.
    """

    def __init__(self, cells: int, vectors: int) -> None:
        self.vectors = vectors
        require_whole_number(self, "vectors", minimum=0)
        self.cells = int(cells)
        self.raw = np.zeros((self.vectors, self.cells))
        self.basis = np.zeros((self.vectors, self.cells))
        self.image = np.zeros((self.vectors, self.cells))
        self.counts = np.zeros(3, dtype=np.int64)

    @property
    def stored(self) -> int:
        """How many solutions are stored now."""
        return int(self.counts[0])

    @property
    def rank(self) -> int:
        """How many basis rows are in use (≤ :attr:`stored`; fewer when some stored solutions are dependent)."""
        return int(self.counts[1])

    def forget(self) -> None:
        """Drop every stored solution (the next solve starts from zero)."""
        self.counts[:] = 0

    def matches(self, cells: int, vectors: int) -> bool:
        """Whether this holds ``vectors`` solutions of ``cells`` cells."""
        return self.cells == cells and self.vectors == vectors


NO_GUESS = ProjectedGuess(0, 0)
"""The empty basis: every solve starts from zero (what :func:`mics_core.pressure.project` uses without a guess)."""
