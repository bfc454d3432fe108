"""Ghost filling (mics_core.ghosts): kernels vs a plain numpy reference, and the face values
each boundary kind must produce (docs/method.md §4.1, §7)."""

import itertools

import numpy as np
import pytest

from mics_core.boundary import BoundaryConditions, BoundaryKind, Edge, InletProfile, Side
from mics_core.ghosts import fill_scalar_ghosts, fill_velocity_ghosts, inlet_profile
from mics_core.grid import GHOST as G, Grid

GRID = Grid(7, 5, 1.4, 0.5, origin_x=0.3, origin_y=-0.2)

SIDES = {
    "periodic": Side.periodic(),
    "no_slip": Side.no_slip(0.7),
    "free_slip": Side.free_slip(),
    "inlet_uniform": Side.inlet(1.3),
    "inlet_parabolic": Side.inlet(0.9, InletProfile.PARABOLIC),
    "outflow": Side.outflow(),
}


def _boundary_sets():
    non_periodic = [k for k in SIDES if k != "periodic"]
    combos = []
    for xs in [("periodic", "periodic")] + list(itertools.product(non_periodic, repeat=2))[::3]:
        for ys in [("periodic", "periodic")] + list(itertools.product(non_periodic, repeat=2))[1::4]:
            combos.append(BoundaryConditions(SIDES[xs[0]], SIDES[xs[1]], SIDES[ys[0]], SIDES[ys[1]]))
    return combos


def _reference_fill(field, grid, bcs, vector):
    """Plain numpy: x then y, every rule written out explicitly."""
    f = field.copy() if vector else field[None].copy()
    for axis in (0, 1):
        n = grid.cells_along(axis)
        fa = np.moveaxis(f, axis + 1, 1)  # view: (comp, normal, tangential)
        if bcs.periodic(axis):
            fa[:, :G] = fa[:, n : n + G].copy()
            fa[:, n + G :] = fa[:, G : 2 * G].copy()
            continue
        for high in (False, True):
            side = bcs.side(axis, high)
            for k in range(G):
                ghost, mirror = (n + G + k, n + G - 1 - k) if high else (G - 1 - k, G + k)
                for comp in range(f.shape[0]):
                    m = fa[comp, mirror].copy()
                    if not vector or side.kind is BoundaryKind.OUTFLOW:
                        fa[comp, ghost] = m
                    elif comp == axis:  # normal component
                        if side.kind is BoundaryKind.INLET:
                            b = (-1 if high else 1) * inlet_profile(side, grid, axis)
                            fa[comp, ghost] = 2 * b - m
                        else:
                            fa[comp, ghost] = -m
                    else:  # tangential
                        if side.kind is BoundaryKind.NO_SLIP:
                            fa[comp, ghost] = 2 * side.wall_velocity - m
                        elif side.kind is BoundaryKind.FREE_SLIP:
                            fa[comp, ghost] = m
                        else:  # inlet: tangential 0
                            fa[comp, ghost] = -m
    return f if vector else f[0]


@pytest.mark.parametrize("bcs", _boundary_sets(), ids=lambda b: f"{b.x_low.kind.value}-{b.x_high.kind.value}/{b.y_low.kind.value}-{b.y_high.kind.value}")
def test_kernels_match_numpy_reference(bcs):
    rng = np.random.default_rng(1)
    vel = rng.standard_normal((2,) + GRID.padded_shape)
    sca = rng.standard_normal(GRID.padded_shape)
    ref_v = _reference_fill(vel, GRID, bcs, vector=True)
    ref_s = _reference_fill(sca, GRID, bcs, vector=False)
    fill_velocity_ghosts(vel, GRID, bcs)
    fill_scalar_ghosts(sca, GRID, bcs)
    np.testing.assert_array_equal(vel, ref_v)
    np.testing.assert_array_equal(sca, ref_s)


def _face_values(vel, axis, high):
    """Linear interpolant ½(ghost₀ + interior₀) on the boundary face, per component, interior span."""
    n = GRID.cells_along(axis)
    fa = np.moveaxis(vel, axis + 1, 1)
    g0, i0 = (n + G, n + G - 1) if high else (G - 1, G)
    t = slice(G, G + GRID.cells_along(1 - axis))
    return 0.5 * (fa[:, g0, t] + fa[:, i0, t]), fa[:, g0, t] - fa[:, i0, t]


@pytest.mark.parametrize("axis,high", [(0, False), (0, True), (1, False), (1, True)])
def test_face_values_every_kind(axis, high):
    rng = np.random.default_rng(2)
    n_t = GRID.cells_along(1 - axis)
    for name, side in SIDES.items():
        if name == "periodic":
            continue
        sides = [Side.outflow()] * 4
        sides[2 * axis + int(high)] = side
        bcs = BoundaryConditions(*sides)
        vel = rng.standard_normal((2,) + GRID.padded_shape)
        fill_velocity_ghosts(vel, GRID, bcs)
        face, jump = _face_values(vel, axis, high)
        normal, tangential = face[axis], face[1 - axis]
        if side.kind is BoundaryKind.NO_SLIP:
            np.testing.assert_allclose(normal, 0, atol=1e-14)
            np.testing.assert_allclose(tangential, 0.7, atol=1e-14)
        elif side.kind is BoundaryKind.FREE_SLIP:
            np.testing.assert_allclose(normal, 0, atol=1e-14)
            np.testing.assert_allclose(jump[1 - axis], 0, atol=1e-14)  # zero normal gradient
        elif side.kind is BoundaryKind.INLET:
            prof = inlet_profile(side, GRID, axis)[G : G + n_t] * (-1 if high else 1)
            np.testing.assert_allclose(normal, prof, atol=1e-14)
            np.testing.assert_allclose(tangential, 0, atol=1e-14)
        elif side.kind is BoundaryKind.OUTFLOW:
            np.testing.assert_allclose(jump, 0, atol=1e-14)


def test_parabolic_inlet_profile_shape():
    side = Side.inlet(2.0, InletProfile.PARABOLIC)
    prof = inlet_profile(side, GRID, 0)[G : G + GRID.ny]
    s = (np.arange(GRID.ny) + 0.5) / GRID.ny
    np.testing.assert_allclose(prof, 8.0 * s * (1 - s))


def test_periodic_corners_wrap_both_axes():
    rng = np.random.default_rng(3)
    interior = rng.standard_normal(GRID.shape)
    f = GRID.pad(interior)
    fill_scalar_ghosts(f, GRID, BoundaryConditions.fully_periodic())
    ii = (np.arange(GRID.padded_shape[0]) - G) % GRID.nx
    jj = (np.arange(GRID.padded_shape[1]) - G) % GRID.ny
    np.testing.assert_array_equal(f, interior[np.ix_(ii, jj)])


def test_ghost_plans_are_kept_when_only_the_pressure_drop_changes():
    """A wave changes ΔP every step: the plans (which do not use it) are kept; a new wall speed rebuilds them."""
    from mics_core.ghosts import GhostPlans

    grid = Grid(8, 6, 1.0, 1.0)
    base = BoundaryConditions.periodic_channel(lid=Side.no_slip(0.0), pressure_drop=1.0)
    plans = GhostPlans(grid, base)
    velocity, scalar = plans.velocity, plans.scalar
    plans.update(base.with_pressure_drop(2.5))
    assert plans.velocity is velocity and plans.scalar is scalar
    plans.update(base.with_side(Edge.Y_HIGH, Side.no_slip(0.3)))
    assert plans.velocity is not velocity
    field = np.zeros((2,) + grid.padded_shape)
    plans.velocity.fill(field)
    np.testing.assert_allclose(field, fill_velocity_ghosts(np.zeros_like(field), grid,
                                                           base.with_side(Edge.Y_HIGH, Side.no_slip(0.3))))
