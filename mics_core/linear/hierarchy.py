"""Grid hierarchy (structure only) for the pressure solver: neighbours, aggregation, coarsening factors.

Built once per grid and boundary set with numpy; the coefficients that change every step (β from
ρ) are written into the arrays of :class:`Hierarchy` by the kernels of
:mod:`mics_core.kernels.linear_kernels` (see its docstring for the equations and the multigrid
[choice]s).

Level 0 is the pressure grid itself, cell c = i·ny + j. Level ℓ+1 aggregates pairs of cells of
level ℓ along every axis that has at least 4 cells (an odd count leaves a one-cell aggregate at the
high end); coarsening stops when a level has ≤ ``COARSEST_CELLS`` cells or no axis can be halved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..boundary import BoundaryConditions, BoundaryKind

COUPLED, FIXED, OUTFLOW = 0, 1, 2
"""Face-slot kinds shared with the kernels: coupled (interior/periodic), fixed normal velocity
(Neumann for φ), outflow (Dirichlet φ = 0 at the face)."""

COARSEST_CELLS = 64
"""Coarsening stops at or below this many cells; that level is solved by a dense inverse."""


_LAST_CODES: list = [None, None]  # (boundaries, codes) of the last call: the run loop asks ~12 times per step


def side_codes(boundaries: BoundaryConditions) -> np.ndarray:
    """(2, 2) int64 array [axis, high]: 0 periodic, 1 fixed normal velocity (wall/inlet), 2 outflow.

    The array of the last call is returned again for the same ``boundaries`` object (callers must not modify it).
    """
    if boundaries is _LAST_CODES[0]:
        return _LAST_CODES[1]
    codes = _side_codes(boundaries)
    _LAST_CODES[0], _LAST_CODES[1] = boundaries, codes
    return codes


def _side_codes(boundaries: BoundaryConditions) -> np.ndarray:
    codes = np.zeros((2, 2), dtype=np.int64)
    for axis in (0, 1):
        for high in (0, 1):
            kind = boundaries.side(axis, bool(high)).kind
            if kind is BoundaryKind.PERIODIC:
                codes[axis, high] = COUPLED
            elif kind is BoundaryKind.OUTFLOW:
                codes[axis, high] = OUTFLOW
            else:
                codes[axis, high] = FIXED
    return codes


@dataclass
class Hierarchy:
    """Flat, concatenated storage of all levels (see :mod:`mics_core.kernels.linear_kernels`).

    Attributes
    ----------
    level_offset : (levels+1,) int64
    level_shape : list of (int, int)
    neighbour, slot_kind : (4, Ntot) int64
    parent : (Ntot,) int64 — coarse global index of each cell (−1 on the coarsest level)
    level_dims : (levels, 2) int64 — (n0, n1) of every level (cell (i, j) at offset + i·n1 + j)
    colour : (Ntot,) int8 — red (0) / black (1), (i + j) mod 2
    two_colour : (levels,) bool — every coupling of the level joins a red and a black cell (false
        when a periodic axis has an odd count)
    factor, boundary_factor : (4, Ntot) float64 — coarsening factors
    weight, boundary_weight : (4, Ntot) float64 — W and B (rewritten every coefficient update)
    diagonal : (Ntot,) float64
    inverse : (n_c, n_c) float64 — dense inverse of the coarsest operator
    singular : bool — no Dirichlet face anywhere: constant null space
    """

    level_offset: np.ndarray
    level_shape: list
    level_dims: np.ndarray
    neighbour: np.ndarray
    slot_kind: np.ndarray
    parent: np.ndarray
    colour: np.ndarray
    two_colour: np.ndarray
    factor: np.ndarray
    boundary_factor: np.ndarray
    weight: np.ndarray
    boundary_weight: np.ndarray
    diagonal: np.ndarray
    inverse: np.ndarray
    singular: bool

    @property
    def levels(self) -> int:
        return len(self.level_shape)

    @property
    def total_cells(self) -> int:
        return int(self.level_offset[-1])


def _level_structure(shape, codes, offset):
    """Neighbours, slot kinds and colours of one level with ``shape`` cells, global ``offset``."""
    n0, n1 = shape
    count = n0 * n1
    neighbour = np.empty((4, count), dtype=np.int64)
    slot_kind = np.empty((4, count), dtype=np.int64)
    i, j = np.meshgrid(np.arange(n0), np.arange(n1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    own = offset + i * n1 + j
    index = (i, j)
    sizes = (n0, n1)
    for axis in (0, 1):
        for high in (0, 1):
            k = 2 * axis + high
            step = 1 if high else -1
            moved = [i.copy(), j.copy()]
            moved[axis] = index[axis] + step
            outside = (moved[axis] < 0) | (moved[axis] >= sizes[axis])
            periodic = codes[axis, 0] == COUPLED
            moved[axis] = moved[axis] % sizes[axis]
            nb = offset + moved[0] * n1 + moved[1]
            kind = np.zeros(count, dtype=np.int64)
            if not periodic:
                kind[outside] = codes[axis, high]
                nb = np.where(outside, own, nb)
            neighbour[k] = nb
            slot_kind[k] = kind
    colour = ((i + j) % 2).astype(np.int8)
    return neighbour, slot_kind, colour


def build_hierarchy(nx: int, ny: int, spacing, codes: np.ndarray, multigrid: bool) -> Hierarchy:
    """Structure of the solver levels for an ``nx × ny`` grid of ``spacing`` = (Δx, Δy) [m].

    With ``multigrid`` False only the finest level is built.
    """
    shapes = [(nx, ny)]
    widths = [[np.full(nx, float(spacing[0])), np.full(ny, float(spacing[1]))]]
    if multigrid:
        while shapes[-1][0] * shapes[-1][1] > COARSEST_CELLS:
            n0, n1 = shapes[-1]
            new_shape, new_widths = [], []
            for axis, n in enumerate((n0, n1)):
                w = widths[-1][axis]
                if n >= 4:
                    m = (n + 1) // 2
                    wn = np.zeros(m)
                    np.add.at(wn, np.arange(n) // 2, w)
                    new_shape.append(m)
                    new_widths.append(wn)
                else:
                    new_shape.append(n)
                    new_widths.append(w.copy())
            if tuple(new_shape) == (n0, n1):
                break
            shapes.append(tuple(new_shape))
            widths.append(new_widths)
    counts = [a * b for a, b in shapes]
    level_offset = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    total = int(level_offset[-1])
    neighbour = np.empty((4, total), dtype=np.int64)
    slot_kind = np.empty((4, total), dtype=np.int64)
    colour = np.empty(total, dtype=np.int8)
    parent = np.full(total, -1, dtype=np.int64)
    factor = np.zeros((4, total))
    boundary_factor = np.zeros((4, total))
    for level, shape in enumerate(shapes):
        a, b = level_offset[level], level_offset[level + 1]
        neighbour[:, a:b], slot_kind[:, a:b], colour[a:b] = _level_structure(shape, codes, a)
    for level in range(len(shapes) - 1):
        (n0, n1), (m0, m1) = shapes[level], shapes[level + 1]
        a, b = level_offset[level], level_offset[level + 1]
        i, j = np.meshgrid(np.arange(n0), np.arange(n1), indexing="ij")
        i, j = i.ravel(), j.ravel()
        ci = i // 2 if m0 < n0 else i
        cj = j // 2 if m1 < n1 else j
        parent[a:b] = level_offset[level + 1] + ci * m1 + cj
        fine_index = (i, j)
        coarse_index = (ci, cj)
        for axis in (0, 1):
            wf, wc = widths[level][axis], widths[level + 1][axis]
            for high in (0, 1):
                k = 2 * axis + high
                nb_local = neighbour[k, a:b] - a
                nb_index = (nb_local // n1, nb_local % n1)[axis]
                pc = parent[a:b]
                pn = parent[neighbour[k, a:b]]
                coupled = (slot_kind[k, a:b] == COUPLED) & (pc != pn)
                nb_coarse = nb_index // 2 if (wc.size < wf.size) else nb_index
                d_fine = 0.5 * (wf[fine_index[axis]] + wf[nb_index])
                d_coarse = 0.5 * (wc[coarse_index[axis]] + wc[nb_coarse])
                factor[k, a:b] = np.where(coupled, d_fine / d_coarse, 0.0)
                dirichlet = slot_kind[k, a:b] == OUTFLOW
                boundary_factor[k, a:b] = np.where(dirichlet, wf[fine_index[axis]] / wc[coarse_index[axis]], 0.0)
    two_colour = np.ones(len(shapes), dtype=np.bool_)
    for level in range(len(shapes)):
        a, b = level_offset[level], level_offset[level + 1]
        own = np.arange(a, b)
        nb = neighbour[:, a:b]
        joined = (slot_kind[:, a:b] == COUPLED) & (nb != own)
        two_colour[level] = not np.any(joined & (colour[nb] == colour[own]))
    n_coarse = counts[-1]
    singular = not bool(np.any(codes == OUTFLOW))
    return Hierarchy(
        level_offset=level_offset,
        level_shape=shapes,
        level_dims=np.array(shapes, dtype=np.int64).reshape(len(shapes), 2),
        neighbour=neighbour,
        slot_kind=slot_kind,
        parent=parent,
        colour=colour,
        two_colour=two_colour,
        factor=factor,
        boundary_factor=boundary_factor,
        weight=np.zeros((4, total)),
        boundary_weight=np.zeros((4, total)),
        diagonal=np.zeros(total),
        inverse=np.zeros((n_coarse, n_coarse)) if multigrid else np.zeros((1, 1)),
        singular=singular,
    )
