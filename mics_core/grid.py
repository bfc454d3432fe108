"""Uniform collocated Cartesian grid and the index conventions of mics (docs/method.md §3).

This module is the one place where the storage layout is drawn. Every other module follows it.

Axes and units
    Axis 0 is x (streamwise), axis 1 is y (vertical, gravity along −y). Lengths in m.
    The domain is [x0, x0 + L_x] × [y0, y0 + L_y], cut into nx × ny cells of Δx × Δy.

Cell-centre fields (u, v, p, ρ, μ, volume fraction)
    Stored **padded** with ``GHOST = 3`` layers on every side (enough for the 6-point QSI
    stencil, docs/method.md §4.1). Interior cell (i, j), 0 ≤ i < nx, 0 ≤ j < ny, lives at array index
    ``[i + GHOST, j + GHOST]``; its centre is at (x0 + (i + ½)Δx, y0 + (j + ½)Δy).
    Scalars have shape ``(nx + 2G, ny + 2G)``. Vector fields carry a *leading* component axis:
    ``velocity[0]`` is u, ``velocity[1]`` is v, shape ``(2, nx + 2G, ny + 2G)``.

Face-normal fields (û, v̂, face coefficients β)
    Stored **unpadded** in one array of shape ``(2, nx + 1, ny + 1)``:
    ``face[a, i, j]`` is the quantity on the face on the *low* side, in direction a, of interior
    cell (i, j) —
      a = 0: x-face at x = x0 + iΔx between cells (i−1, j) and (i, j); valid 0 ≤ i ≤ nx, 0 ≤ j < ny;
      a = 1: y-face at y = y0 + jΔy between cells (i, j−1) and (i, j); valid 0 ≤ i < nx, 0 ≤ j ≤ ny.
    The unused entries ``face[0, :, ny]`` and ``face[1, nx, :]`` are kept at zero. On a periodic
    axis the first and the last face are the same face and always hold the same value.
    With this layout a stencil is written once for both axes: the low face of cell c in
    direction a is ``face[a, c]`` and its high face is ``face[a, c + e_a]``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

GHOST = 3
"""Ghost layers on each side of every cell-centre array (QSI needs 3)."""


@dataclass(frozen=True)
class Grid:
    """Uniform Cartesian grid of ``nx × ny`` cells over ``length_x × length_y`` metres.

    Parameters
    ----------
    nx, ny : int
        Number of interior cells along x and y.
    length_x, length_y : float
        Domain size along x and y [m].
    origin_x, origin_y : float
        Coordinates of the lower-left domain corner [m].
    """

    nx: int
    ny: int
    length_x: float
    length_y: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    def __post_init__(self) -> None:
        for name in ("nx", "ny"):
            value = getattr(self, name)
            if not (isinstance(value, numbers.Integral) and not isinstance(value, bool)):
                raise ValueError(f"Grid.{name} must be a whole number of cells, got {value!r}")
            object.__setattr__(self, name, int(value))
        if self.nx < 4 or self.ny < 4:
            raise ValueError(f"grid needs at least 4 cells per direction, got {self.nx} × {self.ny}")
        lengths = (self.length_x, self.length_y)
        if not all(isinstance(length, numbers.Real) and math.isfinite(length) and length > 0 for length in lengths):
            raise ValueError(f"domain lengths must be finite and positive, got {self.length_x} × {self.length_y} m")

    # -- spacing ---------------------------------------------------------------------------
    @property
    def dx(self) -> float:
        """Cell width Δx [m]."""
        return self.length_x / self.nx

    @property
    def dy(self) -> float:
        """Cell height Δy [m]."""
        return self.length_y / self.ny

    @property
    def spacing(self) -> np.ndarray:
        """(Δx, Δy) as a float array [m], indexable by axis."""
        return np.array([self.dx, self.dy])

    @property
    def cell_volume(self) -> float:
        """Cell area ΔV = Δx Δy [m²] (volume per unit span in 2D)."""
        return self.dx * self.dy

    @property
    def shape(self) -> tuple[int, int]:
        """Interior shape (nx, ny)."""
        return (self.nx, self.ny)

    @property
    def cells(self) -> int:
        """Number of interior cells."""
        return self.nx * self.ny

    @property
    def padded_shape(self) -> tuple[int, int]:
        """Shape of a padded cell-centre scalar, (nx + 2G, ny + 2G)."""
        return (self.nx + 2 * GHOST, self.ny + 2 * GHOST)

    @property
    def face_shape(self) -> tuple[int, int, int]:
        """Shape of a face-normal field, (2, nx + 1, ny + 1)."""
        return (2, self.nx + 1, self.ny + 1)

    def length(self, axis: int) -> float:
        """Domain length along ``axis`` [m]."""
        return (self.length_x, self.length_y)[axis]

    def cells_along(self, axis: int) -> int:
        """Number of interior cells along ``axis``."""
        return (self.nx, self.ny)[axis]

    # -- coordinates -----------------------------------------------------------------------
    def centres(self, axis: int) -> np.ndarray:
        """Interior cell-centre coordinates along ``axis`` [m], shape (n,)."""
        n = self.cells_along(axis)
        h = self.spacing[axis]
        x0 = (self.origin_x, self.origin_y)[axis]
        return x0 + (np.arange(n) + 0.5) * h

    def faces(self, axis: int) -> np.ndarray:
        """Face coordinates along ``axis`` [m], shape (n + 1,)."""
        n = self.cells_along(axis)
        h = self.spacing[axis]
        x0 = (self.origin_x, self.origin_y)[axis]
        return x0 + np.arange(n + 1) * h

    def centre_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) interior cell-centre coordinates [m], each of shape (nx, ny), ``indexing='ij'``."""
        return np.meshgrid(self.centres(0), self.centres(1), indexing="ij")

    def padded_centre_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) coordinates [m] of every padded centre, the ghosts' included, each of shape :attr:`padded_shape`
        (to fill a padded field with a closed-form function)."""
        x = self.origin_x + (np.arange(-GHOST, self.nx + GHOST) + 0.5) * self.dx
        y = self.origin_y + (np.arange(-GHOST, self.ny + GHOST) + 0.5) * self.dy
        return np.meshgrid(x, y, indexing="ij")

    def outside(self, points, periodic: tuple[bool, bool]) -> np.ndarray:
        """(n, 2) bool: where each of the ``points`` (n, 2) [m] lies on or beyond the domain's edge along an axis
        that is not ``periodic`` (a periodic axis has no edge: always False)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(points.shape, dtype=bool)
        for axis in (0, 1):
            if not periodic[axis]:
                low = (self.origin_x, self.origin_y)[axis]
                out[:, axis] = (points[:, axis] <= low) | (points[:, axis] >= low + self.length(axis))
        return out

    # -- storage ---------------------------------------------------------------------------
    def interior(self, field: np.ndarray) -> np.ndarray:
        """View of the interior part of a padded cell-centre array (scalar or vector)."""
        g = GHOST
        return field[..., g : g + self.nx, g : g + self.ny]

    def new_scalar(self, value: float = 0.0) -> np.ndarray:
        """A padded cell-centre scalar filled with ``value``."""
        return np.full(self.padded_shape, value, dtype=np.float64)

    def new_vector(self) -> np.ndarray:
        """A padded cell-centre vector field of zeros, shape (2, nx + 2G, ny + 2G)."""
        return np.zeros((2,) + self.padded_shape, dtype=np.float64)

    def new_face(self) -> np.ndarray:
        """A face-normal field of zeros, shape (2, nx + 1, ny + 1)."""
        return np.zeros(self.face_shape, dtype=np.float64)

    def pad(self, interior: np.ndarray) -> np.ndarray:
        """A padded copy of an interior array (ghosts zero; fill them with the boundary module)."""
        out = np.zeros(interior.shape[:-2] + self.padded_shape, dtype=np.float64)
        self.interior(out)[...] = interior
        return out


def whole_cells(length: float, spacing: float, what: str) -> int:
    """The number of cells of size ``spacing`` in ``length`` (same unit), which must be a positive whole number to
    1e-9 of a cell.

    Raises ValueError naming ``what`` (e.g. "the channel height [d]") otherwise: a case never rounds its domain
    silently.
    """
    cells = length / spacing
    whole = max(round(cells), 1)
    if abs(cells - whole) > 1e-9:
        raise ValueError(f"{what} of {length:.12g} holds {cells:.12g} cells of {spacing:.12g}: it must be a positive "
                         f"whole number of cells ({whole} cells need {whole * spacing:.12g})")
    return int(whole)


def minimum_image(difference, period: float | None):
    """The difference of two coordinates [m] reduced to the nearest periodic image, d − L round(d/L), on an axis of
    period L [m]; unchanged when ``period`` is None (a non-periodic axis). Works on scalars and arrays."""
    if period is None:
        return difference
    return difference - period * np.round(difference / period)

