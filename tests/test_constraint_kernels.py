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


def test_continuous_predictor_parts_are_the_numpy_expressions_bit_for_bit():
    """uⁿ = u, ∇·τ = V ρ, Δu = (1 − α) Δt (A + ∇·τ/ρ_f), in the same order of operations as the NumPy statement."""
    rng = np.random.default_rng(5)
    g, nx, ny = 3, 6, 4
    velocity = rng.standard_normal((2, nx + 2 * g, ny + 2 * g))
    density = 1000.0 + 1650.0 * rng.random((nx + 2 * g, ny + 2 * g))
    advection, viscous = rng.standard_normal((2, 2, nx, ny))
    fraction = rng.random((nx, ny))
    rho_f, dt = 1000.0, 2.0e-4
    u_n, increment, viscous_force = (np.full((2, nx, ny), np.nan) for _ in range(3))
    ck.continuous_predictor_parts(velocity, advection, viscous, density, fraction, rho_f, dt, g, nx, ny, u_n,
                                  increment, viscous_force)
    interior = (slice(None), slice(g, g + nx), slice(g, g + ny))
    np.testing.assert_array_equal(u_n, velocity[interior])
    expected_force = viscous * density[g:g + nx, g:g + ny]
    np.testing.assert_array_equal(viscous_force, expected_force)
    np.testing.assert_array_equal(increment, (1.0 - fraction) * dt * (advection + expected_force / rho_f))


@pytest.mark.parametrize("periodic", [False, True])
def test_boundary_length_and_facing_in_one_pass(periodic):
    """The length per cell is :func:`boundary_length`'s bit for bit; the facing lengths split each arc by the signs of
    its normal, so per cell facing[+x] + facing[−x] = Σ arc |n_x| and the four add up, over the grid, to the
    circumference's projections 2 · 2R = 4R on each axis (a disc wholly inside)."""
    nx, ny, h = 24, 20, 1.0e-3
    position = np.array([[0.0101, 0.0093], [0.0031, 0.0150]])
    radius = np.array([4.1e-3, 2.6e-3])
    length = np.full((nx, ny), np.nan)
    facing = np.full((4, nx, ny), np.nan)
    pk.boundary_length_and_facing(position, radius, 0.0, 0.0, h, h, nx, ny, periodic, periodic, 8.0, length, facing)
    reference = np.full((nx, ny), np.nan)
    pk.boundary_length(position, radius, 0.0, 0.0, h, h, nx, ny, periodic, periodic, 8.0, reference)
    np.testing.assert_array_equal(length, reference)
    assert np.all(facing >= 0.0)
    assert np.all(facing[0] + facing[1] + facing[2] + facing[3] >= length - 1e-15)  # |n_x| + |n_y| ≥ 1
    assert np.all(np.hypot(facing[0] + facing[1], facing[2] + facing[3]) <= length * (1 + 1e-12) + 1e-18)
    for k, r in enumerate(radius):  # each disc alone, wholly inside: its projections on x and y are 4R
        one = np.empty((4, nx, ny))
        pk.boundary_length_and_facing(position[k:k + 1], radius[k:k + 1], 0.0, 0.0, h, h, nx, ny, periodic, periodic,
                                      8.0, np.empty((nx, ny)), one)
        n = 4 * math.ceil(8.0 * 2.0 * math.pi * r / h / 4.0)
        midpoint_rule = 2.0 * math.pi * r / n * np.abs(np.cos(2.0 * math.pi * (np.arange(n) + 0.5) / n)).sum()
        assert one[0].sum() + one[1].sum() == pytest.approx(midpoint_rule, rel=1e-12)
        assert one[0].sum() == pytest.approx(one[1].sum(), rel=1e-12)  # mirror-symmetric samples
        assert midpoint_rule == pytest.approx(4.0 * r, rel=1e-3)
