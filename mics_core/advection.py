"""QSI advection rate A(uⁿ) at cell centres (docs/method.md §3 step 1, §4.1; paper eq. 3).

**[choice: reconstruction]** The original QSI formula (Ushijima et al. 2001) is not available;
docs/method.md §4.1 reconstructs it as a directionally split semi-Lagrangian interpolation with a locally fitted
6-point quintic (weights in :mod:`mics_core.kernels.advection_kernels`). Both velocity components
are swept with the *frozen* uⁿ, vⁿ: first along one axis, ghosts refilled, then along the other; with
``AdvectionSplitting.ALTERNATING`` (the paper's, used with ``coupling_scheme: paper``) the order alternates every step
(x first on even steps). The advection rate is

    A = (u^swept − uⁿ) / Δt          [m/s²], shape (2, nx, ny).

With ``AdvectionSplitting.SYMMETRIC`` (the default, docs/method.md §4.1) the rate is the mean
of both orders, ½ (A_xy + A_yx), every step (:func:`symmetric_advection_rate`).

Properties (tested): 5th-order convergence in 1D at fixed Courant number; |amplification| ≤ 1 for
0 ≤ |c| ≤ 1 (von Neumann). Stability needs max |u_a| Δt/Δx_a ≤ 1 (the run loop checks it).
"""

from __future__ import annotations

import numpy as np

from .ghosts import GhostPlan
from .grid import GHOST, Grid
from .kernels.advection_kernels import qsi_sweep, qsi_weights, symmetric_rate


def weights(courant: float) -> np.ndarray:
    """QSI weights (w₋₃ … w₂) for a Courant number 0 ≤ c ≤ 1 (docs/method.md §4.1), as an array of 6."""
    return np.array(qsi_weights(float(courant)))


def amplification_factor(courant: float, wavenumber: np.ndarray) -> np.ndarray:
    """Von Neumann amplification G(θ) = Σ_k w_k e^{i k θ}, k = −3 … 2, of one 1D QSI step.

    Parameters
    ----------
    courant : float, 0 ≤ c ≤ 1.
    wavenumber : ndarray, θ = κ Δx ∈ [0, π].
    """
    w = weights(courant)
    k = np.arange(-3, 3)
    return (w[None, :] * np.exp(1j * np.outer(wavenumber, k))).sum(axis=1)


def sweep(field: np.ndarray, frozen: np.ndarray, grid: Grid, axis: int, time_step: float, out: np.ndarray) -> np.ndarray:
    """One QSI sweep of ``field`` (padded, ghosts filled) along ``axis`` into the interior of ``out``.

    ``frozen`` is the advecting velocity (padded (2, …)) [m/s]; ``time_step`` Δt [s].
    Ghosts of ``out`` are left untouched.
    """
    _check_contiguous(field, frozen, out)
    flat_out = out.reshape(-1)
    qsi_sweep(field.reshape(-1), frozen.reshape(-1), axis, time_step / grid.spacing[axis], GHOST, grid.nx, grid.ny,
              flat_out, flat_out, 0.0, np.empty((1, 1, 1)))
    return out


def symmetric_advection_rate(velocity: np.ndarray, grid: Grid, ghost_plan: GhostPlan, time_step: float,
                             work: np.ndarray, second: np.ndarray, out: np.ndarray) -> np.ndarray:
    """A = ½ (A_xy + A_yx) [m/s²], the mean of :func:`advection_rate` with x first and with y first, into ``out``
    (2, nx, ny) in one kernel call (:func:`~mics_core.kernels.advection_kernels.symmetric_rate`; the same values as
    the two calls and their mean). ``second`` (2, nx, ny) is scratch and holds A_yx on exit; ``velocity``,
    ``ghost_plan``, ``work`` as in :func:`advection_rate`."""
    _check_contiguous(velocity, work)
    symmetric_rate(velocity, work, ghost_plan.periodic, ghost_plan.cells, ghost_plan.sign, ghost_plan.value,
                   time_step / grid.dx, time_step / grid.dy, GHOST, grid.nx, grid.ny, 1.0 / time_step, out, second)
    return out


def _check_contiguous(*arrays: np.ndarray) -> None:
    for a in arrays:
        if not a.flags.c_contiguous:
            raise ValueError("QSI needs C-contiguous padded arrays (as Grid.new_vector makes them)")


def advection_rate(
    velocity: np.ndarray,
    grid: Grid,
    ghost_plan: GhostPlan,
    time_step: float,
    x_first: bool,
    work: np.ndarray,
    out: np.ndarray,
) -> np.ndarray:
    """Advection rate A = (u^swept − uⁿ)/Δt of the velocity at the interior cell centres.

    Parameters
    ----------
    velocity : ndarray (2, nx+2G, ny+2G)
        uⁿ with ghosts filled [m/s]; it is also the frozen advecting velocity.
    grid : Grid
    ghost_plan : GhostPlan
        Velocity ghost plan, used to refill the intermediate field between the sweeps.
    time_step : float
        Δt [s].
    x_first : bool
        Sweep x then y (True) or y then x (False); alternate it every step.
    work : ndarray (2, nx+2G, ny+2G)
        Scratch for the intermediate field. ``velocity`` and ``work`` must be C-contiguous (as
        :meth:`Grid.new_vector` makes them): the kernel works on flat views of them.
    out : ndarray (2, nx, ny)
        Receives A [m/s²].

    Returns
    -------
    out
    """
    first, second = (0, 1) if x_first else (1, 0)
    h = (grid.dx, grid.dy)
    _check_contiguous(velocity, work)
    vel = velocity.reshape(-1)  # views (C-contiguous padded arrays, as the grid allocates them)
    tmp = work.reshape(-1)
    qsi_sweep(vel, vel, first, time_step / h[first], GHOST, grid.nx, grid.ny, tmp, vel, 0.0, out)
    ghost_plan.fill(work)
    qsi_sweep(tmp, vel, second, time_step / h[second], GHOST, grid.nx, grid.ny, tmp, vel, 1.0 / time_step, out)
    return out
