"""Viscous operator V = (1/ρ) ∂_j[μ(∂_j u_i + ∂_i u_j)] (mics_core.viscous): second-order
convergence on a manufactured field with variable μ and ρ, and the stencil against numpy on walls."""

import numpy as np
import pytest

from mics_core.boundary import BoundaryConditions, Side
from mics_core.ghosts import fill_scalar_ghosts, fill_velocity_ghosts
from mics_core.grid import GHOST as G, Grid
from mics_core.viscous import FaceViscosity, face_viscosity, viscous_rate

K = 2 * np.pi


def _manufactured(x, y):
    """u, v, μ, ρ and the exact V (derivatives by hand; see the module docstring of the test)."""
    sx, cx, sy, cy = np.sin(K * x), np.cos(K * x), np.sin(K * y), np.cos(K * y)
    s2y, c2y = np.sin(2 * K * y), np.cos(2 * K * y)
    u = sx * cy
    ux, uy = K * cx * cy, -K * sx * sy
    uxx, uyy, uxy = -K**2 * u, -K**2 * u, -K**2 * cx * sy
    v = cx * s2y
    vx, vy = -K * sx * s2y, 2 * K * cx * c2y
    vxx, vyy, vxy = -K**2 * v, -4 * K**2 * v, -2 * K**2 * sx * c2y
    mu = 1e-3 * (1 + 0.5 * sx * sy)
    mux, muy = 1e-3 * 0.5 * K * cx * sy, 1e-3 * 0.5 * K * sx * cy
    rho = 1000.0 * (1 + 0.3 * np.cos(K * (x + y)))
    vxr = (2 * mux * ux + 2 * mu * uxx + muy * (uy + vx) + mu * (uyy + vxy)) / rho
    vyr = (mux * (vx + uy) + mu * (vxx + uxy) + 2 * muy * vy + 2 * mu * vyy) / rho
    return u, v, mu, rho, np.stack([vxr, vyr])


def _error(n, averaging):
    grid = Grid(n, n, 1.0, 1.0)
    bcs = BoundaryConditions.fully_periodic()
    x, y = grid.centre_mesh()
    u, v, mu, rho, exact = _manufactured(x, y)
    vel = grid.pad(np.stack([u, v]))
    mu_p, rho_p = grid.pad(mu), grid.pad(rho)
    fill_velocity_ghosts(vel, grid, bcs)
    fill_scalar_ghosts(mu_p, grid, bcs)
    fill_scalar_ghosts(rho_p, grid, bcs)
    visc = viscous_rate(vel, face_viscosity(mu_p, grid, averaging), rho_p, grid)
    err = visc - exact
    scale = np.abs(exact).max()
    return np.abs(err).max() / scale, np.sqrt((err**2).mean()) / scale


@pytest.mark.parametrize("averaging", list(FaceViscosity))
def test_manufactured_variable_viscosity_second_order(averaging):
    ns = [16, 32, 64]
    errs = np.array([_error(n, averaging) for n in ns])
    orders = np.log2(errs[:-1] / errs[1:])
    print(f"\nviscous ({averaging.value})  N={ns}  rel Linf={errs[:, 0]}  rel L2={errs[:, 1]}  orders Linf={orders[:, 0]} L2={orders[:, 1]}")
    assert orders.min() >= 1.9, orders


def _reference_viscous(vel, mu, rho, dx, dy):
    """Plain numpy of the same stencil (arithmetic face μ), interior only."""
    h = (dx, dy)
    nx, ny = vel.shape[1] - 2 * G, vel.shape[2] - 2 * G
    out = np.zeros((2, nx, ny))

    def sl(di, dj):
        return (slice(G + di, G + nx + di), slice(G + dj, G + ny + dj))

    def stress_low(comp, d, oi, oj):
        # σ_{comp,d} on the low face (direction d) of cells shifted by (oi, oj)
        e = (1, 0) if d == 0 else (0, 1)
        o = (0, 1) if d == 0 else (1, 0)
        mu_f = 0.5 * (mu[sl(oi, oj)] + mu[sl(oi - e[0], oj - e[1])])
        normal = (vel[comp][sl(oi, oj)] - vel[comp][sl(oi - e[0], oj - e[1])]) / h[d]
        if comp == d:
            return 2 * mu_f * normal
        cross = (vel[d][sl(oi + o[0], oj + o[1])] - vel[d][sl(oi - o[0], oj - o[1])]
                 + vel[d][sl(oi - e[0] + o[0], oj - e[1] + o[1])] - vel[d][sl(oi - e[0] - o[0], oj - e[1] - o[1])]) / (4 * h[1 - d])
        return mu_f * (normal + cross)

    for comp in range(2):
        out[comp] = ((stress_low(comp, 0, 1, 0) - stress_low(comp, 0, 0, 0)) / dx
                     + (stress_low(comp, 1, 0, 1) - stress_low(comp, 1, 0, 0)) / dy) / rho[sl(0, 0)]
    return out


def test_stencil_matches_numpy_with_walls():
    rng = np.random.default_rng(5)
    grid = Grid(8, 6, 0.8, 0.9)
    bcs = BoundaryConditions(Side.inlet(0.2), Side.outflow(), Side.no_slip(0.4), Side.free_slip())
    vel = grid.pad(rng.standard_normal((2, 8, 6)))
    mu = grid.pad(rng.uniform(1e-3, 2e-3, (8, 6)))
    rho = grid.pad(rng.uniform(900, 2500, (8, 6)))
    fill_velocity_ghosts(vel, grid, bcs)
    fill_scalar_ghosts(mu, grid, bcs)
    fill_scalar_ghosts(rho, grid, bcs)
    got = viscous_rate(vel, face_viscosity(mu, grid), rho, grid)
    np.testing.assert_allclose(got, _reference_viscous(vel, mu, rho, grid.dx, grid.dy), rtol=1e-12, atol=1e-14)


def test_uniform_viscosity_reduces_to_laplacian_for_solenoidal_field():
    """With constant μ, ∂_j(μ ∂_i u_j) = μ ∂_i(div u); for a discretely smooth solenoidal field V ≈ ν∇²u."""
    n = 64
    grid = Grid(n, n, 1.0, 1.0)
    bcs = BoundaryConditions.fully_periodic()
    x, y = grid.centre_mesh()
    u, v = -np.cos(K * x) * np.sin(K * y), np.sin(K * x) * np.cos(K * y)
    vel = fill_velocity_ghosts(grid.pad(np.stack([u, v])), grid, bcs)
    mu = fill_scalar_ghosts(grid.new_scalar(1e-3), grid, bcs)
    rho = grid.new_scalar(1000.0)
    got = viscous_rate(vel, face_viscosity(mu, grid), rho, grid)
    exact = -2 * K**2 * 1e-6 * np.stack([u, v])
    # the 5-point Laplacian alone has relative truncation error (KΔx)²/12 on this mode
    assert np.abs(got - exact).max() / np.abs(exact).max() < (K * grid.dx) ** 2 / 12
