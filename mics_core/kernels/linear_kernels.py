"""Numba kernels of the variable-coefficient pressure equation and its solvers (SPEC §4.3).

The equation (paper eqs. 9–11, the C-HSMAC correction step) is

    ∇·(β ∇φ) = b ,   β = 1/ρ at faces,

discretised on cell centres with the 5-point finite-volume stencil

    (L φ)_c = Σ_faces β_f (φ_nb − φ_c) / h_a²                                   (1)

(h_a the spacing along the face normal). The kernels work on the *finite-volume form*
M = −ΔV L (symmetric, positive semi-definite): for a cell c and each of its four faces
k = 2a + s (axis a, s = 0 low / 1 high side),

    (M φ)_c = diag_c φ_c − Σ_k W[k, c] φ_{nb[k, c]},
    W[k, c] = β_f t_f / d_f ,   diag_c = Σ_k (W[k, c] + B[k, c]),

with t_f the face length, d_f the centre-to-centre distance, and B[k, c] = β_f t_f/(d_f/2) the
Dirichlet weight of an outflow face (φ = 0 on the face, half-spacing gradient). A wall or inlet
face has W = B = 0 (∂φ/∂n = 0); a periodic face couples to the wrapped neighbour.

All multigrid levels are stored concatenated in flat arrays (level ℓ occupies the cells
``offset[ℓ] … offset[ℓ+1]−1``), neighbours as global indices, so that one kernel applies to every
level and the whole Bi-CGSTAB iteration (with its V-cycle preconditioner) runs inside one
compiled function.

Multigrid [choice] (a fixed linear preconditioner, so that Bi-CGSTAB sees one operator):
  * coarsening by aggregation of 2 cells per axis (axes with ≥ 4 cells), an odd count leaving a
    one-cell aggregate at the high end; the coarse grid is a non-uniform cell-centred grid;
  * coarse weights re-discretised: W_IJ = (Σ_{fine faces of I|J} β_f t_f) / D_IJ with D_IJ the
    distance between the coarse centres (the face-length-weighted mean of the fine β on the coarse
    face), Dirichlet weights likewise with the half width;
  * restriction = sum over the aggregate (FV residuals), prolongation = piecewise-constant
    injection (its transpose);
  * red–black Gauss–Seidel smoothing, red→black before and black→red after the coarse correction
    (symmetric V-cycle);
  * the coarsest level (≤ 64 cells) solved directly with a precomputed dense inverse; a singular
    coarsest operator (no Dirichlet face anywhere) is regularised by s 11ᵀ, which returns the
    zero-sum solution for the zero-sum right-hand sides that reach it.

Kernels import nothing from mics_core; they take arrays and scalars only.
"""

from __future__ import annotations

import numpy as np
from numba import njit

PRECONDITIONER_NONE = 0
PRECONDITIONER_JACOBI = 1
PRECONDITIONER_MULTIGRID = 2

# work-array rows used by bicgstab
_R, _RHAT, _P, _V, _S, _T, _Y, _Z = 0, 1, 2, 3, 4, 5, 6, 7
WORK_ROWS = 8


# -- stencil construction ------------------------------------------------------------------------
@njit(cache=True)
def build_fine_stencil(beta, nx, ny, spacing, slot_kind, weight, boundary_weight, diagonal):
    """Finest-level weights from the face coefficients.

    Parameters
    ----------
    beta : (2, nx+1, ny+1) float64
        Face coefficients β_f = 1/ρ_f [m³/kg] (layout of :mod:`mics_core.grid`).
    nx, ny : int
    spacing : (2,) float64
        (Δx, Δy) [m].
    slot_kind : (4, N) int64
        Per cell and face slot k = 2a + s: 0 coupled (interior or periodic), 1 fixed normal
        velocity (Neumann), 2 outflow (Dirichlet φ = 0 at the face).
    weight, boundary_weight : (4, Ntot) float64, out
        W and B of the module docstring (first N = nx·ny cells written).
    diagonal : (Ntot,) float64, out
    """
    for i in range(nx):
        for j in range(ny):
            c = i * ny + j
            d = 0.0
            for a in range(2):
                h = spacing[a]
                t = spacing[1 - a]
                for s in range(2):
                    k = 2 * a + s
                    fi = i + s * (1 - a)
                    fj = j + s * a
                    b = beta[a, fi, fj]
                    kind = slot_kind[k, c]
                    if kind == 0:
                        w = b * t / h
                        weight[k, c] = w
                        boundary_weight[k, c] = 0.0
                        d += w
                    elif kind == 2:
                        w = 2.0 * b * t / h
                        weight[k, c] = 0.0
                        boundary_weight[k, c] = w
                        d += w
                    else:
                        weight[k, c] = 0.0
                        boundary_weight[k, c] = 0.0
            diagonal[c] = d


@njit(cache=True)
def coarsen_stencils(level_offset, neighbour, parent, factor, boundary_factor, weight, boundary_weight, diagonal):
    """Re-discretised coarse weights on every level from the finest one (see module docstring).

    ``factor[k, c]`` = d_f / D_IJ for a fine face between different aggregates I ≠ J (else 0);
    ``boundary_factor[k, c]`` = (fine width)/(coarse width) along the face normal.
    """
    levels = level_offset.shape[0] - 1
    for level in range(levels - 1):
        c0, c1 = level_offset[level + 1], level_offset[level + 2]
        for cc in range(c0, c1):
            for k in range(4):
                weight[k, cc] = 0.0
                boundary_weight[k, cc] = 0.0
        for c in range(level_offset[level], level_offset[level + 1]):
            big = parent[c]
            for k in range(4):
                weight[k, big] += weight[k, c] * factor[k, c]
                boundary_weight[k, big] += boundary_weight[k, c] * boundary_factor[k, c]
        for cc in range(c0, c1):
            d = 0.0
            for k in range(4):
                d += weight[k, cc] + boundary_weight[k, cc]
            diagonal[cc] = d


@njit(cache=True)
def coarsest_inverse(level_offset, neighbour, weight, diagonal, singular, inverse):
    """Dense inverse of the coarsest-level operator M_c (+ s 11ᵀ when ``singular``) into ``inverse``."""
    levels = level_offset.shape[0] - 1
    c0 = level_offset[levels - 1]
    n = level_offset[levels] - c0
    matrix = np.zeros((n, n))
    mean_diagonal = 0.0
    for r in range(n):
        c = c0 + r
        matrix[r, r] += diagonal[c]
        mean_diagonal += diagonal[c]
        for k in range(4):
            matrix[r, neighbour[k, c] - c0] -= weight[k, c]
    if singular:
        shift = mean_diagonal / n / n
        for r in range(n):
            for q in range(n):
                matrix[r, q] += shift
    inverse[:n, :n] = np.linalg.inv(matrix)


# -- operator and smoother -----------------------------------------------------------------------
@njit(cache=True)
def apply_operator(x, out, start, stop, neighbour, weight, diagonal):
    """out_c = (M x)_c for cells start ≤ c < stop (global indices)."""
    for c in range(start, stop):
        acc = diagonal[c] * x[c]
        for k in range(4):
            acc -= weight[k, c] * x[neighbour[k, c]]
        out[c] = acc


@njit(cache=True)
def residual(x, rhs, out, start, stop, neighbour, weight, diagonal):
    """out_c = rhs_c − (M x)_c for start ≤ c < stop."""
    for c in range(start, stop):
        acc = rhs[c] - diagonal[c] * x[c]
        for k in range(4):
            acc += weight[k, c] * x[neighbour[k, c]]
        out[c] = acc


@njit(cache=True)
def gauss_seidel_colour(x, rhs, start, stop, colour, wanted, neighbour, weight, diagonal):
    """One Gauss–Seidel pass over the cells of one colour (red = 0, black = 1) of one level."""
    for c in range(start, stop):
        if colour[c] == wanted:
            d = diagonal[c]
            if d > 0.0:
                acc = rhs[c]
                for k in range(4):
                    acc += weight[k, c] * x[neighbour[k, c]]
                x[c] = acc / d


@njit(cache=True)
def v_cycle(rhs_fine, out_fine, level_offset, neighbour, weight, diagonal, parent, colour, inverse,
            x_all, rhs_all, res_all, sweeps):
    """One symmetric V-cycle for M z = r with zero initial guess: ``out_fine`` ← z ≈ M⁻¹ r.

    ``x_all``, ``rhs_all``, ``res_all`` are work vectors over all levels. ``sweeps`` red–black
    Gauss–Seidel sweeps before (red→black) and after (black→red) each coarse correction.
    """
    levels = level_offset.shape[0] - 1
    n0 = level_offset[1]
    for c in range(n0):
        rhs_all[c] = rhs_fine[c]
    # down
    for level in range(levels - 1):
        a, b = level_offset[level], level_offset[level + 1]
        for c in range(a, b):
            x_all[c] = 0.0
        for _ in range(sweeps):
            gauss_seidel_colour(x_all, rhs_all, a, b, colour, 0, neighbour, weight, diagonal)
            gauss_seidel_colour(x_all, rhs_all, a, b, colour, 1, neighbour, weight, diagonal)
        residual(x_all, rhs_all, res_all, a, b, neighbour, weight, diagonal)
        cb, ce = b, level_offset[level + 2]
        for cc in range(cb, ce):
            rhs_all[cc] = 0.0
        for c in range(a, b):
            rhs_all[parent[c]] += res_all[c]
    # coarsest: dense inverse
    a, b = level_offset[levels - 1], level_offset[levels]
    n = b - a
    for r in range(n):
        acc = 0.0
        for q in range(n):
            acc += inverse[r, q] * rhs_all[a + q]
        x_all[a + r] = acc
    # up
    for level in range(levels - 2, -1, -1):
        a, b = level_offset[level], level_offset[level + 1]
        for c in range(a, b):
            x_all[c] += x_all[parent[c]]
        for _ in range(sweeps):
            gauss_seidel_colour(x_all, rhs_all, a, b, colour, 1, neighbour, weight, diagonal)
            gauss_seidel_colour(x_all, rhs_all, a, b, colour, 0, neighbour, weight, diagonal)
    for c in range(n0):
        out_fine[c] = x_all[c]


@njit(cache=True)
def precondition(kind, r, z, level_offset, neighbour, weight, diagonal, parent, colour, inverse,
                 x_all, rhs_all, res_all, sweeps):
    """z = K⁻¹ r for the preconditioner ``kind`` (0 none, 1 Jacobi, 2 multigrid V-cycle)."""
    n = level_offset[1]
    if kind == PRECONDITIONER_MULTIGRID:
        v_cycle(r, z, level_offset, neighbour, weight, diagonal, parent, colour, inverse, x_all, rhs_all, res_all, sweeps)
    elif kind == PRECONDITIONER_JACOBI:
        for c in range(n):
            d = diagonal[c]
            z[c] = r[c] / d if d > 0.0 else r[c]
    else:
        for c in range(n):
            z[c] = r[c]


@njit(cache=True)
def _dot(a, b, n):
    acc = 0.0
    for c in range(n):
        acc += a[c] * b[c]
    return acc


@njit(cache=True)
def bicgstab(rhs, x, tolerance, max_iterations, kind, level_offset, neighbour, weight, diagonal, parent, colour,
             inverse, x_all, rhs_all, res_all, sweeps, work):
    """Right-preconditioned Bi-CGSTAB (van der Vorst 1992) for M x = rhs on the finest level.

    Stops when ‖rhs − M x‖₂ ≤ ``tolerance`` · ‖rhs‖₂ (true residual of the recurrence).

    Parameters
    ----------
    rhs : (N,) float64
    x : (N,) float64, in/out
        Initial guess on entry, solution on exit.
    tolerance : float
        Relative residual asked for.
    max_iterations : int
    kind : int
        Preconditioner (0 none, 1 Jacobi, 2 multigrid).
    work : (8, N) float64
        Work vectors.

    Returns
    -------
    iterations : int
    relative_residual : float
    """
    n = level_offset[1]
    r = work[_R]
    rhat = work[_RHAT]
    p = work[_P]
    v = work[_V]
    s = work[_S]
    t = work[_T]
    y = work[_Y]
    z = work[_Z]
    norm_b = np.sqrt(_dot(rhs, rhs, n))
    if norm_b == 0.0:
        for c in range(n):
            x[c] = 0.0
        return 0, 0.0
    residual(x, rhs, r, 0, n, neighbour, weight, diagonal)
    norm_r = np.sqrt(_dot(r, r, n))
    if norm_r <= tolerance * norm_b:
        return 0, norm_r / norm_b
    for c in range(n):
        rhat[c] = r[c]
        p[c] = 0.0
        v[c] = 0.0
    rho_old = 1.0
    alpha = 1.0
    omega = 1.0
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        rho = _dot(rhat, r, n)
        if rho == 0.0:  # breakdown: restart from the current residual
            for c in range(n):
                rhat[c] = r[c]
                p[c] = 0.0
                v[c] = 0.0
            rho = _dot(rhat, r, n)
            rho_old, alpha, omega = 1.0, 1.0, 1.0
            if rho == 0.0:
                break
        beta_ = (rho / rho_old) * (alpha / omega)
        for c in range(n):
            p[c] = r[c] + beta_ * (p[c] - omega * v[c])
        precondition(kind, p, y, level_offset, neighbour, weight, diagonal, parent, colour, inverse,
                     x_all, rhs_all, res_all, sweeps)
        apply_operator(y, v, 0, n, neighbour, weight, diagonal)
        denominator = _dot(rhat, v, n)
        if denominator == 0.0:
            break
        alpha = rho / denominator
        for c in range(n):
            x[c] += alpha * y[c]
            s[c] = r[c] - alpha * v[c]
        norm_s = np.sqrt(_dot(s, s, n))
        if norm_s <= tolerance * norm_b:
            for c in range(n):
                r[c] = s[c]
            norm_r = norm_s
            break
        precondition(kind, s, z, level_offset, neighbour, weight, diagonal, parent, colour, inverse,
                     x_all, rhs_all, res_all, sweeps)
        apply_operator(z, t, 0, n, neighbour, weight, diagonal)
        tt = _dot(t, t, n)
        if tt == 0.0:
            break
        omega = _dot(t, s, n) / tt
        for c in range(n):
            x[c] += omega * z[c]
            r[c] = s[c] - omega * t[c]
        norm_r = np.sqrt(_dot(r, r, n))
        if norm_r <= tolerance * norm_b:
            break
        if omega == 0.0:
            break
        rho_old = rho
    # report the true residual (guards against recurrence drift)
    residual(x, rhs, r, 0, n, neighbour, weight, diagonal)
    norm_r = np.sqrt(_dot(r, r, n))
    return iterations, norm_r / norm_b


@njit(cache=True)
def update_coefficients(beta, nx, ny, spacing, slot_kind, kind, singular, level_offset, neighbour, parent,
                        factor, boundary_factor, weight, boundary_weight, diagonal, inverse):
    """Fine stencil from β, and (multigrid) all coarse stencils and the coarsest inverse."""
    build_fine_stencil(beta, nx, ny, spacing, slot_kind, weight, boundary_weight, diagonal)
    if kind == PRECONDITIONER_MULTIGRID:
        coarsen_stencils(level_offset, neighbour, parent, factor, boundary_factor, weight, boundary_weight, diagonal)
        coarsest_inverse(level_offset, neighbour, weight, diagonal, singular, inverse)


@njit(cache=True)
def remove_mean(x, n):
    """x ← x − mean(x) over the first n entries."""
    m = 0.0
    for c in range(n):
        m += x[c]
    m /= n
    for c in range(n):
        x[c] -= m
