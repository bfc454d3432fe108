"""The recycled factorisation of the general constrained step's pressure solve (docs/method.md §4.3):
mics_core.linear.direct.SymmetricFactorization (LDLᵀ with a fixed ordering and pattern) and
mics_core.pressure.project_recycled (C-HSMAC with Bi-CGSTAB preconditioned by the factors of a recent operator).

The LDLᵀ solve must equal the SuperLU one of the same matrix (same gauge normalisation) for every boundary kind; the
recycled projection must meet the same criterion as :func:`project` and return the *current* operator's solution
(that of a tight iterative projection) whether its factors are of this operator or of another, and it must refactor
exactly when the diagonal moved by more than ``refactor_change`` or a solve took more than ``refactor_iterations``.
"""

from __future__ import annotations

import numpy as np
import pytest

from mics_core.linear.direct import DirectPoissonSolver, SymmetricFactorization
from mics_core.parameters import PressureSettings
from mics_core.pressure import PressureWorkspace, RecycledFactorization, project, project_recycled

from test_linear_direct import BOUNDARIES, _projection_problem, solvers


@pytest.mark.parametrize("shape", [(48, 40), (13, 10), (5, 4)], ids=["48x40", "odd", "smallest"])
@pytest.mark.parametrize("name", list(BOUNDARIES))
def test_ldl_solution_is_the_lu_one(name, shape):
    rng = np.random.default_rng(3)
    grid, iterative, direct = solvers(shape, BOUNDARIES[name], rng)
    ldl = SymmetricFactorization(iterative.hierarchy, grid.cells)
    assert ldl.refactor(iterative.hierarchy)
    assert ldl.singular == direct.singular
    b = rng.standard_normal(grid.cells)
    if direct.singular:
        b -= b.mean()
    phi = ldl.solve(b.copy(), np.zeros(grid.cells))
    reference = direct.solve(b.copy(), np.zeros(grid.cells))
    np.testing.assert_allclose(phi, reference, rtol=0.0, atol=1e-9 * np.abs(reference).max())
    assert np.abs(direct.matrix @ phi - b).max() <= 1e-10 * np.abs(b).max()


def test_ldl_refactor_follows_new_weights():
    """Refactoring the same pattern from other weights gives the other matrix's solution."""
    rng = np.random.default_rng(4)
    grid, iterative, _ = solvers((48, 40), BOUNDARIES["channel"], rng)
    ldl = SymmetricFactorization(iterative.hierarchy, grid.cells)
    grid, other, _ = solvers((48, 40), BOUNDARIES["channel"], np.random.default_rng(9))
    assert ldl.refactor(other.hierarchy)
    direct = DirectPoissonSolver(other.hierarchy, grid.cells)
    b = rng.standard_normal(grid.cells)
    b -= b.mean()
    np.testing.assert_allclose(ldl.solve(b.copy(), np.zeros(grid.cells)), direct.solve(b.copy(), np.zeros(grid.cells)),
                               rtol=0.0, atol=1e-9 * np.abs(direct.solve(b.copy(), np.zeros(grid.cells))).max())


def _perturbed(beta, grid, seed, low, high):
    """β times a random factor in [low, high] per face, the two copies of a periodic end face kept equal (so that the
    operator stays symmetric)."""
    factor = np.random.default_rng(seed).uniform(low, high, beta.shape)
    factor[0, grid.nx, :] = factor[0, 0, :]
    factor[1, :, grid.ny] = factor[1, :, 0]
    return beta * factor


def _tight(grid, boundaries, beta, faces):
    face, pressure = faces.copy(), grid.new_scalar()
    report = project(face, pressure, beta, grid, boundaries, 1e-3, PressureSettings(divergence_tolerance=1e-12),
                     PressureWorkspace(grid, boundaries))
    assert report.converged
    return face, pressure


@pytest.mark.parametrize("name", ["channel", "inlet-outflow"])
def test_recycled_projection_with_stale_factors_solves_the_current_operator(name):
    grid, boundaries, beta, workspace, _, faces = _projection_problem(name)
    settings = PressureSettings()
    face_tight, pressure_tight = _tight(grid, boundaries, beta, faces)
    recycled = RecycledFactorization(PressureWorkspace(grid, boundaries), refactor_iterations=1000,
                                     refactor_change=np.inf)
    # factors of another operator: β perturbed by up to 20 % (a grain that moved a little)
    assert recycled.refactor(_perturbed(beta, grid, 1, 0.8, 1.2))
    face, pressure = faces.copy(), grid.new_scalar()
    report = project_recycled(face, pressure, beta, grid, boundaries, 1e-3, settings, recycled)
    assert report.converged and report.max_divergence < settings.divergence_tolerance
    assert recycled.factorizations == 1  # the stale factors were kept (only the iteration count depends on them)
    assert report.inner_iterations > report.outer_iterations  # more than one Bi-CGSTAB iteration per solve
    scale = np.abs(faces).max()
    np.testing.assert_allclose(face, face_tight, rtol=0.0, atol=1e-6 * scale)
    p_tight = grid.interior(pressure_tight)
    np.testing.assert_allclose(grid.interior(pressure), p_tight, rtol=0.0, atol=1e-5 * np.ptp(p_tight))
    # with the factors of the current operator: one solve of one iteration, and the exact answer
    fresh = RecycledFactorization(PressureWorkspace(grid, boundaries))
    face, pressure = faces.copy(), grid.new_scalar()
    report = project_recycled(face, pressure, beta, grid, boundaries, 1e-3, settings, fresh)
    assert (report.outer_iterations, report.inner_iterations, fresh.factorizations) == (1, 1, 1)
    np.testing.assert_allclose(face, face_tight, rtol=0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(grid.interior(pressure), p_tight, rtol=0.0, atol=1e-8 * np.ptp(p_tight))


@pytest.mark.parametrize("name", ["channel", "inlet-outflow"])
def test_recycled_projection_takes_the_solve_target(name):
    """PressureSettings.target_fraction reaches the factored C-HSMAC (docs/method.md §4.3): with the stale factors above,
    the paper's sequence α^k ε_φ alone (q = 0) needs more than one solve, the target q = 0.25 one; both meet D₀."""
    grid, boundaries, beta, _, _, faces = _projection_problem(name)
    outer = {}
    for q in (0.0, 0.25):
        recycled = RecycledFactorization(PressureWorkspace(grid, boundaries), refactor_iterations=1000,
                                         refactor_change=np.inf)
        assert recycled.refactor(_perturbed(beta, grid, 1, 0.8, 1.2))
        settings = PressureSettings(target_fraction=q)
        report = project_recycled(faces.copy(), grid.new_scalar(), beta, grid, boundaries, 1e-3, settings, recycled)
        assert report.converged and report.max_divergence < settings.divergence_tolerance
        outer[q] = report.outer_iterations
    assert outer[0.0] > 1 and outer[0.25] == 1, outer


def test_refactor_triggers():
    grid, boundaries, beta, _, _, faces = _projection_problem("channel")
    settings = PressureSettings()
    recycled = RecycledFactorization(PressureWorkspace(grid, boundaries), refactor_iterations=2, refactor_change=0.5)

    def step(b):
        before = recycled.factorizations
        project_recycled(faces.copy(), grid.new_scalar(), b, grid, boundaries, 1e-3, settings, recycled)
        return recycled.factorizations - before

    assert step(beta) == 1  # first use: factor
    assert step(beta) == 0  # same operator
    assert step(1.1 * beta) == 0  # diagonal changed by 10 % < 50 %: the old factors precondition well
    assert step(2.0 * beta) == 1  # changed by 100 %: refactor
    # a face leaving the floor (×10³ in one coefficient) changes one diagonal by far more than 50 %
    lifted = beta.copy()
    interior = beta[0, 1:grid.nx, :grid.ny]
    i, j = np.argwhere((interior > 0.0) & (interior < 1e-8))[0]
    lifted[0, 1 + i, j] *= 1e3
    assert step(2.0 * lifted) == 1
    # a solve with kept factors that needs more than refactor_iterations: stopped there, the operator factored and
    # C-HSMAC continued within the same projection, which still meets D₀
    recycled.refactor_change = np.inf
    perturbed = 2.0 * _perturbed(beta, grid, 2, 0.2, 5.0)
    before = recycled.factorizations
    report = project_recycled(faces.copy(), grid.new_scalar(), perturbed, grid, boundaries, 1e-3, settings, recycled)
    assert recycled.factorizations == before + 1 and not recycled.stale and recycled.current
    assert report.converged and report.outer_iterations >= 2
    assert step(perturbed) == 0  # the same operator again
