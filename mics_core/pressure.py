"""CBP face velocities, C-HSMAC projection with Bi-CGSTAB, and the PG centre update.

INTERFACE STUB — to be implemented (see the docstrings for the contract). SPEC.md §3 steps 2–4,
§4.2, §4.3; paper eqs. (4)–(12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .boundary import BoundaryConditions
from .grid import Grid
from .parameters import FaceInterpolation, PressureSettings


@dataclass(frozen=True)
class PressureReport:
    """Outcome of one C-HSMAC projection.

    outer_iterations : C-HSMAC iterations k performed.
    inner_iterations : Bi-CGSTAB iterations summed over the outer iterations.
    max_divergence : max |div û| over the cells after the last update [1/s].
    converged : max_divergence < D₀ within the allowed iterations.
    """

    outer_iterations: int
    inner_iterations: int
    max_divergence: float
    converged: bool


def face_coefficients(density: np.ndarray, grid: Grid, boundaries: BoundaryConditions, out: np.ndarray | None = None) -> np.ndarray:
    """β at faces = 2/(ρ_L + ρ_R) [m³/kg], shape (2, nx+1, ny+1). Boundary faces use the
    periodic neighbour, or the adjacent cell's 1/ρ on a non-periodic side."""
    raise NotImplementedError


def interpolate_to_faces(velocity: np.ndarray, grid: Grid, boundaries: BoundaryConditions, time: float,
                         interpolation: FaceInterpolation, out: np.ndarray | None = None) -> np.ndarray:
    """û* from centre velocities (ghosts filled), shape (2, nx+1, ny+1). Boundary faces: wall 0,
    inlet the prescribed profile, outflow the adjacent interior value, periodic the wrapped mean."""
    raise NotImplementedError


def pressure_face_acceleration(pressure: np.ndarray, beta: np.ndarray, grid: Grid, boundaries: BoundaryConditions,
                               out: np.ndarray | None = None) -> np.ndarray:
    """−β_f δp/δx|_f + β_f G_a at every face [m/s²], shape (2, nx+1, ny+1); G_a = ΔP_a/L_a on a
    periodic axis with a pressure drop. Zero on faces with a fixed normal velocity."""
    raise NotImplementedError


def gravity_face_acceleration(beta: np.ndarray, fluid_density: float, gravity: tuple[float, float], grid: Grid,
                              boundaries: BoundaryConditions, out: np.ndarray | None = None) -> np.ndarray:
    """F_f = (1 − ρ_f β_f) g_a at every face [m/s²] (gravity on the grid, SPEC §2)."""
    raise NotImplementedError


def centre_mean(face_field: np.ndarray, grid: Grid, out: np.ndarray | None = None) -> np.ndarray:
    """Mean of the two faces of each cell per axis, shape (2, nx, ny) (the PG average, SPEC §4.2)."""
    raise NotImplementedError


def divergence(face_velocity: np.ndarray, grid: Grid, out: np.ndarray | None = None) -> np.ndarray:
    """D_ij = (û_{i+½} − û_{i−½})/Δx + (v̂_{j+½} − v̂_{j−½})/Δy [1/s], shape (nx, ny)."""
    raise NotImplementedError


def project(face_velocity: np.ndarray, pressure: np.ndarray, beta: np.ndarray, grid: Grid,
            boundaries: BoundaryConditions, time_step: float, settings: PressureSettings) -> PressureReport:
    """C-HSMAC (eqs. 9–11): update ``face_velocity`` and ``pressure`` in place until
    max|div û| < D₀. Raises nothing; the caller decides what a non-converged report means."""
    raise NotImplementedError
