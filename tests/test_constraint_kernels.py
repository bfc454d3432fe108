"""Kernels of the constrained step against plain NumPy statements of the same equations (docs/method.md §8b)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mics_core.kernels import constraint_kernels as ck
from mics_core.kernels import particle_kernels as pk


@pytest.mark.parametrize("periodic_x", [False, True])
@pytest.mark.parametrize("periodic_y", [False, True])
def test_face_fluid_fraction_is_one_minus_the_mean_of_the_two_cells(periodic_x, periodic_y):
    """1 − ½(α_L + α_R) on every interior face; on a periodic axis the end faces (one face, held twice) between the last
    and the first cell; 1 on the boundary faces of a walled axis and on the entries that are no face."""
    rng = np.random.default_rng(4)
    nx, ny = 7, 5
    fraction = rng.random((nx, ny))
    out = np.full((2, nx + 1, ny + 1), np.nan)
    ck.face_fluid_fraction(fraction, periodic_x, periodic_y, out)
    expected = np.ones((2, nx + 1, ny + 1))
    expected[0, 1:nx, :ny] = 1.0 - 0.5 * (fraction[:-1, :] + fraction[1:, :])
    expected[1, :nx, 1:ny] = 1.0 - 0.5 * (fraction[:, :-1] + fraction[:, 1:])
    if periodic_x:
        expected[0, 0, :ny] = expected[0, nx, :ny] = 1.0 - 0.5 * (fraction[-1, :] + fraction[0, :])
    if periodic_y:
        expected[1, :nx, 0] = expected[1, :nx, ny] = 1.0 - 0.5 * (fraction[:, -1] + fraction[:, 0])
    np.testing.assert_array_equal(out, expected)


def test_predictor_parts_without_cell_wall_shear_are_the_numpy_expressions_bit_for_bit():
    """The continuous wall shear's U-independent predictor (mobile_predictor_parts with χ = 0, the cell model's wall
    shear off): uⁿ = u, ∇·τ = V ρ, Δu = (1 − α) Δt (A + ∇·τ/ρ_f), in the same order of operations as the NumPy
    statement it replaced; no friction density."""
    rng = np.random.default_rng(5)
    g, nx, ny = 3, 6, 4
    velocity = rng.standard_normal((2, nx + 2 * g, ny + 2 * g))
    density = 1000.0 + 1650.0 * rng.random((nx + 2 * g, ny + 2 * g))
    advection, viscous = rng.standard_normal((2, 2, nx, ny))
    fraction = rng.random((nx, ny))
    rho_f, dt = 1000.0, 2.0e-4
    u_n, increment, viscous_force, friction_density = (np.full((2, nx, ny), np.nan) for _ in range(4))
    zeros = np.zeros((nx, ny))
    ck.mobile_predictor_parts(velocity, advection, viscous, density, fraction, zeros, zeros,
                              rng.standard_normal(velocity.shape), rho_f, dt, g, nx, ny, u_n, increment, viscous_force,
                              friction_density)
    interior = (slice(None), slice(g, g + nx), slice(g, g + ny))
    np.testing.assert_array_equal(u_n, velocity[interior])
    expected_force = viscous * density[g:g + nx, g:g + ny]
    np.testing.assert_array_equal(viscous_force, expected_force)
    np.testing.assert_array_equal(increment, (1.0 - fraction) * dt * (advection + expected_force / rho_f))
    np.testing.assert_array_equal(friction_density, 0.0)


def _arcs(position, radius, h, nx, ny, periodic):
    """The midpoint-rule arcs of :func:`~mics_core.kernels.particle_kernels.boundary_length`, in NumPy: per arc its
    cell (i, j), length and outward normal, kept where the cell lies in the grid (wrapped on periodic axes)."""
    rows = []
    for (x, y), r in zip(position, radius):
        n = 4 * math.ceil(8.0 * 2.0 * math.pi * r / h / 4.0)
        angle = 2.0 * math.pi * (np.arange(n) + 0.5) / n
        i = np.floor((x + r * np.cos(angle)) / h).astype(int)
        j = np.floor((y + r * np.sin(angle)) / h).astype(int)
        if periodic:
            i, j = i % nx, j % ny
        keep = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        rows.append((i[keep], j[keep], np.full(keep.sum(), 2.0 * math.pi * r / n), np.cos(angle[keep]),
                     np.sin(angle[keep])))
    return rows


@pytest.mark.parametrize("periodic", [False, True])
def test_boundary_length_and_facing_in_one_pass(periodic):
    """The length per cell is :func:`boundary_length`'s bit for bit; the facing lengths are, per cell, Σ arc · max(n_x, 0)
    (+x), Σ arc · max(−n_x, 0) (−x), and likewise in y, against a NumPy sum over the same arcs. One disc crosses the
    low x and y edges: wrapped on a periodic grid, cut on a walled one."""
    nx, ny, h = 24, 20, 1.0e-3
    position = np.array([[0.0101, 0.0093], [0.0015, 0.0012]])
    radius = np.array([4.1e-3, 2.6e-3])
    length = np.full((nx, ny), np.nan)
    facing = np.full((4, nx, ny), np.nan)
    pk.boundary_length_and_facing(position, radius, 0.0, 0.0, h, h, nx, ny, periodic, periodic, 8.0, length, facing)
    reference = np.full((nx, ny), np.nan)
    pk.boundary_length(position, radius, 0.0, 0.0, h, h, nx, ny, periodic, periodic, 8.0, reference)
    np.testing.assert_array_equal(length, reference)
    expected = np.zeros((4, nx, ny))
    expected_length = np.zeros((nx, ny))
    for i, j, arc, nxc, nyc in _arcs(position, radius, h, nx, ny, periodic):
        np.add.at(expected_length, (i, j), arc)
        for q, part in enumerate((np.maximum(nxc, 0), np.maximum(-nxc, 0), np.maximum(nyc, 0), np.maximum(-nyc, 0))):
            np.add.at(expected[q], (i, j), arc * part)
    np.testing.assert_allclose(length, expected_length, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(facing, expected, rtol=1e-12, atol=1e-18)
    whole = 2.0 * math.pi * radius.sum()
    if not periodic:  # the cut disc loses the arcs outside the grid
        assert length.sum() < 0.99 * whole
    else:  # every arc counted: the x and y projections of each circumference are 4R to the midpoint rule
        assert length.sum() == pytest.approx(whole, rel=1e-12)
        assert facing[0].sum() + facing[1].sum() == pytest.approx(4.0 * radius.sum(), rel=1e-3)
        assert facing[2].sum() + facing[3].sum() == pytest.approx(4.0 * radius.sum(), rel=1e-3)
