"""Viscous term V = (1/ρ) ∂_j [μ (∂_j u_i + ∂_i u_j)] at cell centres (paper eq. 2, docs/method.md §3 step 1).

Full stress form with variable μ (no simplification to μ∇²u, which is wrong where μ varies),
second-order conservative central differences (stencil in
:mod:`mics_core.kernels.viscous_kernels`). The paper writes ∂/∂x_i in the outer derivative; it is
∂/∂x_j (docs/method.md §2).

**[choice] μ at faces**: arithmetic mean ½(μ_L + μ_R) by default (:attr:`FaceViscosity.ARITHMETIC`);
the harmonic mean 2μ_Lμ_R/(μ_L + μ_R) (better for a sharp viscosity jump across the face normal) is
offered as :attr:`FaceViscosity.HARMONIC`. With μ_c = μ_f everywhere (docs/method.md §5.1) both are identical.

Boundary behaviour comes from the velocity ghosts (:mod:`mics_core.ghosts`): odd reflection gives
the wall shear (u_c − u_w)/(Δy/2), even reflection zero stress; μ ghosts are even reflections.
Units: V in m/s², μ in Pa·s, ρ in kg/m³.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from .grid import GHOST, Grid
from .kernels.viscous_kernels import face_viscosity_arithmetic, face_viscosity_harmonic, viscous_term


class FaceViscosity(Enum):
    """How μ is averaged onto a face from its two cells."""

    ARITHMETIC = "arithmetic"  # default
    HARMONIC = "harmonic"


_FACE_KERNELS = {
    FaceViscosity.ARITHMETIC: face_viscosity_arithmetic,
    FaceViscosity.HARMONIC: face_viscosity_harmonic,
}


def face_viscosity(viscosity: np.ndarray, grid: Grid, averaging: FaceViscosity = FaceViscosity.ARITHMETIC,
                   out: np.ndarray | None = None) -> np.ndarray:
    """μ on every face [Pa·s], shape (2, nx+1, ny+1), from the padded μ (ghosts filled)."""
    if out is None:
        out = grid.new_face()
    try:
        kernel = _FACE_KERNELS[averaging]
    except KeyError:
        raise ValueError(f"unknown face viscosity {averaging!r}; valid: {[a.value for a in FaceViscosity]}") from None
    kernel(viscosity, GHOST, grid.nx, grid.ny, out)
    return out


def viscous_rate(velocity: np.ndarray, viscosity_face: np.ndarray, density: np.ndarray, grid: Grid,
                 out: np.ndarray | None = None) -> np.ndarray:
    """V_i = (1/ρ) ∂_j[μ(∂_j u_i + ∂_i u_j)] at the interior centres [m/s²], shape (2, nx, ny).

    Parameters
    ----------
    velocity : ndarray (2, nx+2G, ny+2G), ghosts filled [m/s].
    viscosity_face : ndarray (2, nx+1, ny+1), μ on the faces (:func:`face_viscosity`) [Pa·s].
    density : ndarray (nx+2G, ny+2G), ρ [kg/m³].
    grid : Grid
    out : ndarray (2, nx, ny), optional.
    """
    if out is None:
        out = np.empty((2, grid.nx, grid.ny))
    viscous_term(velocity, viscosity_face, density, GHOST, grid.nx, grid.ny, grid.dx, grid.dy, out)
    return out
