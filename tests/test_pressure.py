"""CBP face terms and the C-HSMAC projection (docs/method.md §3 steps 2–4, §4.2, §4.3)."""

from __future__ import annotations

import numpy as np
import pytest

from mics_core import pressure as P
from mics_core.boundary import BoundaryConditions, InletProfile, Side
from mics_core.grid import GHOST, Grid
from mics_core.parameters import FaceInterpolation, Preconditioner, PressureSettings

CHANNEL = BoundaryConditions.periodic_channel()
PERIODIC = BoundaryConditions.fully_periodic()
INLET_OUTFLOW = BoundaryConditions(Side.inlet(0.2, InletProfile.PARABOLIC), Side.outflow(), Side.no_slip(), Side.free_slip())
WALLED = BoundaryConditions(Side.no_slip(), Side.free_slip(), Side.no_slip(), Side.no_slip(0.1))
VERTICAL_OUTFLOW = BoundaryConditions(Side.periodic(), Side.periodic(), Side.outflow(), Side.inlet(0.1))
ALL = [CHANNEL, PERIODIC, INLET_OUTFLOW, WALLED, VERTICAL_OUTFLOW]
IDS = ["channel", "periodic", "inlet-outflow", "walled", "outflow-low-inlet-high"]


def grid_and_density(shape=(12, 10), seed=0):
    grid = Grid(shape[0], shape[1], 0.06, 0.05)
    rho = grid.new_scalar(-1.0)  # ghosts deliberately wrong: the face terms read the interior only
    grid.interior(rho)[...] = np.random.default_rng(seed).uniform(1000.0, 2500.0, grid.shape)
    return grid, rho


def test_face_coefficients_match_numpy_reference():
    grid, rho = grid_and_density()
    r = grid.interior(rho)
    for bc in ALL:
        beta = P.face_coefficients(rho, grid, bc)
        expected = np.zeros(grid.face_shape)
        expected[0, 1:-1, :-1] = 2 / (r[:-1] + r[1:])
        expected[1, :-1, 1:-1] = 2 / (r[:, :-1] + r[:, 1:])
        if bc.periodic(0):
            expected[0, 0, :-1] = expected[0, -1, :-1] = 2 / (r[-1] + r[0])
        else:
            expected[0, 0, :-1], expected[0, -1, :-1] = 1 / r[0], 1 / r[-1]
        if bc.periodic(1):
            expected[1, :-1, 0] = expected[1, :-1, -1] = 2 / (r[:, -1] + r[:, 0])
        else:
            expected[1, :-1, 0], expected[1, :-1, -1] = 1 / r[:, 0], 1 / r[:, -1]
        np.testing.assert_allclose(beta, expected, rtol=1e-15)


def filled_velocity(grid, function):
    """Padded centre velocity (u, v) = function(x, y) evaluated at centres *and* ghost centres."""
    x, y = grid.padded_centre_mesh()
    return np.stack(function(x, y))


def test_interpolation_is_exact_for_linear_and_cubic_fields_at_interior_faces():
    grid, _ = grid_and_density()
    xf, yc = np.meshgrid(grid.faces(0), grid.centres(1), indexing="ij")
    xc, yf = np.meshgrid(grid.centres(0), grid.faces(1), indexing="ij")
    linear = lambda x, y: (1 + 3 * x - 2 * y, 2 - x + 5 * y)
    cubic = lambda x, y: (x**3 / 1e-4 - y**2 / 1e-3 + x, y**3 / 1e-4 + x * y / 1e-3)
    for function, interpolation in ((linear, FaceInterpolation.LINEAR), (cubic, FaceInterpolation.CUBIC)):
        face = P.interpolate_to_faces(filled_velocity(grid, function), grid, WALLED, 0.0, interpolation)
        np.testing.assert_allclose(face[0, 1:-1, :-1], function(xf, yc)[0][1:-1], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(face[1, :-1, 1:-1], function(xc, yf)[1][:, 1:-1], rtol=1e-12, atol=1e-12)
        assert np.all(face[0, :, -1] == 0) and np.all(face[1, -1, :] == 0)  # unused entries


def test_interpolation_boundary_faces():
    grid, _ = grid_and_density()
    rng = np.random.default_rng(2)
    velocity = rng.standard_normal((2,) + grid.padded_shape)
    u = grid.interior(velocity)
    # walls: zero normal velocity (a moving lid moves tangentially)
    face = P.interpolate_to_faces(velocity, grid, WALLED, 0.0, FaceInterpolation.LINEAR)
    assert np.all(face[0, 0, :-1] == 0) and np.all(face[0, -1, :-1] == 0)
    assert np.all(face[1, :-1, 0] == 0) and np.all(face[1, :-1, -1] == 0)
    # parabolic inlet on the low x side, outflow at high x: adjacent cell's normal velocity
    face = P.interpolate_to_faces(velocity, grid, INLET_OUTFLOW, 0.0, FaceInterpolation.LINEAR)
    s = (np.arange(grid.ny) + 0.5) / grid.ny
    np.testing.assert_allclose(face[0, 0, :-1], 4 * 0.2 * s * (1 - s), rtol=1e-15)
    np.testing.assert_array_equal(face[0, -1, :-1], u[0, -1, :])
    # uniform inlet on a high side flows into the domain: −U; outflow on the low side
    face = P.interpolate_to_faces(velocity, grid, VERTICAL_OUTFLOW, 0.0, FaceInterpolation.LINEAR)
    np.testing.assert_array_equal(face[1, :-1, -1], -0.1)
    np.testing.assert_array_equal(face[1, :-1, 0], u[1, :, 0])
    # periodic ends: one face, the wrapped mean (ghosts of ``velocity`` are random, not used)
    np.testing.assert_allclose(face[0, 0, :-1], 0.5 * (u[0, -1, :] + u[0, 0, :]), rtol=1e-15)
    np.testing.assert_array_equal(face[0, 0, :-1], face[0, -1, :-1])


def test_pressure_face_acceleration_linear_pressure_outflow_and_drop():
    grid, rho = grid_and_density()
    bc = BoundaryConditions(Side.inlet(0.1), Side.outflow(), Side.no_slip(), Side.no_slip())
    beta = P.face_coefficients(rho, grid, bc)
    x, y = grid.centre_mesh()
    p = grid.new_scalar(np.nan)  # ghosts must not be read
    grid.interior(p)[...] = 3.0 + 200.0 * x - 50.0 * y
    acc = P.pressure_face_acceleration(p, beta, grid, bc)
    np.testing.assert_allclose(acc[0, 1:-1, :-1], -beta[0, 1:-1, :-1] * 200.0, rtol=1e-12)
    np.testing.assert_allclose(acc[1, :-1, 1:-1], beta[1, :-1, 1:-1] * 50.0, rtol=1e-12)
    assert np.all(acc[0, 0, :-1] == 0) and np.all(acc[1, :-1, 0] == 0) and np.all(acc[1, :-1, -1] == 0)
    # outflow (high x): p = 0 on the face, half-spacing gradient (0 − p_c)/(h/2)
    pc = grid.interior(p)[-1, :]
    np.testing.assert_allclose(acc[0, -1, :-1], -beta[0, -1, :-1] * (0.0 - pc) / (grid.dx / 2), rtol=1e-12)
    # periodic channel with a pressure drop: β G on every x-face, including the periodic end
    drop = 7.0
    bc = CHANNEL.with_pressure_drop(drop)
    beta = P.face_coefficients(rho, grid, bc)
    acc = P.pressure_face_acceleration(grid.new_scalar(), beta, grid, bc)
    np.testing.assert_allclose(acc[0, :, :-1], beta[0, :, :-1] * drop / grid.length_x, rtol=1e-15)
    assert np.all(acc[1] == 0)


def test_gravity_face_acceleration():
    grid, rho = grid_and_density()
    beta = P.face_coefficients(rho, grid, CHANNEL)
    acc = P.gravity_face_acceleration(beta, 1000.0, (0.5, -9.8), grid, CHANNEL)
    np.testing.assert_allclose(acc[0, :, :-1], (1 - 1000.0 * beta[0, :, :-1]) * 0.5, rtol=1e-14)
    np.testing.assert_allclose(acc[1, :-1, 1:-1], (1 - 1000.0 * beta[1, :-1, 1:-1]) * -9.8, rtol=1e-14)
    assert np.all(acc[1, :, 0] == 0) and np.all(acc[1, :, -1] == 0)  # walls


def test_centre_mean_and_divergence():
    grid, _ = grid_and_density()
    xf, yc = np.meshgrid(grid.faces(0), grid.centres(1), indexing="ij")
    xc, yf = np.meshgrid(grid.centres(0), grid.faces(1), indexing="ij")
    face = grid.new_face()
    face[0, :, :-1] = 2.0 * xf + yc
    face[1, :-1, :] = -5.0 * yf + xc
    x, y = grid.centre_mesh()
    mean = P.centre_mean(face, grid)
    np.testing.assert_allclose(mean[0], 2.0 * x + y, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(mean[1], -5.0 * y + x, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(P.divergence(face, grid), -3.0, rtol=1e-12)


def test_pressure_ghosts():
    grid, _ = grid_and_density()
    g, nx, ny = GHOST, grid.nx, grid.ny
    rng = np.random.default_rng(5)
    for bc in (PERIODIC, VERTICAL_OUTFLOW, INLET_OUTFLOW):
        p = grid.new_scalar(np.nan)
        grid.interior(p)[...] = rng.standard_normal(grid.shape)
        P.fill_pressure_ghosts(p, grid, bc)
        assert np.all(np.isfinite(p))
        inner = p[:, g : g + ny]
        if bc.periodic(0):
            np.testing.assert_array_equal(inner[:g], inner[nx : nx + g])
            np.testing.assert_array_equal(inner[nx + g :], inner[g : 2 * g])
        else:  # inlet (even) low, outflow (odd) high
            np.testing.assert_array_equal(inner[:g], inner[g : 2 * g][::-1])
            np.testing.assert_array_equal(inner[nx + g :], -inner[nx : nx + g][::-1])
        col = p[:, :]
        if bc is VERTICAL_OUTFLOW:  # outflow (odd) low, inlet (even) high, corners included
            np.testing.assert_array_equal(col[:, :g], -col[:, g : 2 * g][:, ::-1])
            np.testing.assert_array_equal(col[:, ny + g :], col[:, ny : ny + g][:, ::-1])


# -- C-HSMAC -------------------------------------------------------------------------------------
def random_faces(grid, bc, seed):
    velocity = grid.new_vector()
    velocity[...] = 0.1 * np.random.default_rng(seed).standard_normal(velocity.shape)
    return P.interpolate_to_faces(velocity, grid, bc, 0.0, FaceInterpolation.LINEAR)


@pytest.mark.parametrize("preconditioner", list(Preconditioner))
@pytest.mark.parametrize("bc", ALL, ids=IDS)
def test_project_leaves_divergence_below_tolerance(bc, preconditioner):
    grid, rho = grid_and_density((24, 20), seed=1)
    beta = P.face_coefficients(rho, grid, bc)
    face = random_faces(grid, bc, seed=2)
    start = face.copy()
    p = grid.new_scalar()
    old = p.copy()
    dt = 2e-4
    settings = PressureSettings(divergence_tolerance=1e-6, preconditioner=preconditioner)
    report = P.project(face, p, beta, grid, bc, dt, settings)
    div = P.divergence(face, grid)
    assert report.converged and report.outer_iterations >= 1
    assert np.abs(div).max() < settings.divergence_tolerance
    assert report.max_divergence == pytest.approx(np.abs(div).max())
    # the correction is exactly Δt (a_p(p_new) − a_p(p_old)): fixed faces untouched, outflow consistent
    change = P.pressure_face_acceleration(p, beta, grid, bc) - P.pressure_face_acceleration(old, beta, grid, bc)
    np.testing.assert_allclose(face, start + dt * change, rtol=0, atol=1e-12 * np.abs(start).max())
    # ghosts refilled consistently
    filled = P.fill_pressure_ghosts(p.copy(), grid, bc)
    np.testing.assert_array_equal(filled, p)


@pytest.mark.parametrize("bc", ALL, ids=IDS)
def test_solve_target_meets_the_divergence_tolerance_in_one_solve(bc):
    """PressureSettings.target_fraction q (docs/method.md §4.3): asked for min(α^k ε_φ, q D₀/max|D^k|), one solve
    takes a random divergence (max|D⁰| ≈ 1.5e8 D₀) below D₀ where the paper's sequence α^k ε_φ alone needs three
    (ε_φ = 1e-3 leaves ≈ 1e5 D₀); both end below D₀, and their faces differ by a gradient field whose divergence
    is below 2 D₀, i.e. by less than ≈ 2 D₀ L (L the domain's larger side, 1.2e-7 m/s here; measured 4e-11 to 3.3e-10
    m/s over the five boundary sets)."""
    grid, rho = grid_and_density((24, 20), seed=1)
    beta = P.face_coefficients(rho, grid, bc)
    faces, reports = {}, {}
    for theta in (0.0, 0.25):
        face = random_faces(grid, bc, seed=2)
        settings = PressureSettings(divergence_tolerance=1e-6, target_fraction=theta)
        reports[theta] = P.project(face, grid.new_scalar(), beta, grid, bc, 2e-4, settings)
        assert reports[theta].converged
        assert np.abs(P.divergence(face, grid)).max() < settings.divergence_tolerance
        faces[theta] = face
    assert reports[0.0].outer_iterations >= 2
    assert reports[0.25].outer_iterations == 1
    bound = 2.0 * 1e-6 * max(grid.length_x, grid.length_y)
    assert np.abs(faces[0.25] - faces[0.0]).max() < bound


def test_solve_tolerance_rule():
    """ε_k = min(α^k ε_φ, max(q D₀/max|D^k|, 1e-13)); q = 0 or D₀ = 0 (iterate to the outer limit): the sequence
    alone."""
    from mics_core.kernels.pressure_kernels import SOLVE_TOLERANCE_FLOOR, solve_tolerance

    assert solve_tolerance(1e-3, 0.25, 1e-6, 1e-2) == pytest.approx(2.5e-5)  # a large divergence: q D₀/max|D|
    assert solve_tolerance(1e-3, 0.25, 1e-12, 1e3) == SOLVE_TOLERANCE_FLOOR == 1e-13  # never below the floor
    assert solve_tolerance(1e-3, 0.25, 1e-6, 1e-5) == 1e-3  # small: the sequence is already enough
    assert solve_tolerance(1e-3, 0.0, 1e-6, 1e-2) == 1e-3
    assert solve_tolerance(1e-3, 0.25, 0.0, 1e-2) == 1e-3
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="target_fraction"):
            PressureSettings(target_fraction=bad)
    assert PressureSettings(target_fraction=0.0).target_fraction == 0.0


def test_project_returns_immediately_when_divergence_free_and_reports_failure():
    grid, rho = grid_and_density((24, 20), seed=1)
    beta = P.face_coefficients(rho, grid, CHANNEL)
    face = grid.new_face()
    report = P.project(face, grid.new_scalar(), beta, grid, CHANNEL, 1e-3, PressureSettings())
    assert report == P.PressureReport(0, 0, 0.0, True)
    face = random_faces(grid, CHANNEL, seed=3)
    report = P.project(face, grid.new_scalar(), beta, grid, CHANNEL, 1e-3,
                       PressureSettings(max_outer_iterations=1, preconditioner=Preconditioner.NONE, max_inner_iterations=2))
    assert not report.converged and report.outer_iterations == 1


@pytest.mark.parametrize("interface_in_cell", [False, True], ids=["jump-at-face", "jump-inside-cell"])
def test_resting_two_layer_fluid_is_in_discrete_hydrostatic_balance(interface_in_cell):
    """ρ = 2500 below, 1000 above, gravity on the grid; from û = 0, step 2 + C-HSMAC give face
    accelerations −β δp/δy + (1 − ρ_f β) g that vanish, and so does their PG centre mean."""
    grid = Grid(48, 40, 0.06, 0.05)
    bc = BoundaryConditions.periodic_channel(lid=Side.free_slip())
    x, y = grid.centre_mesh()
    rho = grid.new_scalar()
    interface = 0.02 + (0.5 * grid.dy if interface_in_cell else 0.0)
    density = np.where(y < interface, 2500.0, 1000.0)
    if interface_in_cell:  # a cut cell, as a volume fraction would make it
        density[np.abs(y - interface) < 1e-12] = 1750.0
    grid.interior(rho)[...] = density
    beta = P.face_coefficients(rho, grid, bc)
    gravity, dt = (0.0, -9.8), 2e-4
    p = grid.new_scalar()
    gravity_acc = P.gravity_face_acceleration(beta, 1000.0, gravity, grid, bc)
    face = dt * (P.pressure_face_acceleration(p, beta, grid, bc) + gravity_acc)  # step 2 from û* = 0
    scale = 9.8  # m/s²
    settings = PressureSettings(divergence_tolerance=1e-12 * scale * dt / grid.dy, solver_tolerance=1e-6)
    report = P.project(face, p, beta, grid, bc, dt, settings)
    assert report.converged
    total = P.pressure_face_acceleration(p, beta, grid, bc) + gravity_acc
    assert np.abs(total).max() < 1e-12 * scale
    assert np.abs(P.centre_mean(total, grid)).max() < 1e-12 * scale
    assert np.abs(face).max() < 1e-12 * scale * dt
    # the pressure is the discrete hydrostatic one: δp/δy = (ρ̄_f − ρ_fluid) g_y on every y-face
    dp = np.diff(grid.interior(p), axis=1) / grid.dy
    rho_face = 1 / beta[1, :-1, 1:-1]
    np.testing.assert_allclose(dp, (rho_face - 1000.0) * gravity[1], rtol=0, atol=1e-9 * 1500 * 9.8)


def test_pressure_drop_in_periodic_channel():
    """û⁰ = Δt β G. Uniform density: already divergence-free, φ = 0 and the whole drive is the face
    term β G. Density varying along x only: continuity forces û = const = Δt G / mean_f(ρ̄_f) and φ is
    the periodic part with δφ/δx = G − û/(Δt β)."""
    grid = Grid(48, 40, 0.06, 0.05)
    drop, dt = 150.0, 2e-4
    bc = BoundaryConditions.periodic_channel(lid=Side.free_slip(), pressure_drop=drop)
    big_g = drop / grid.length_x
    settings = PressureSettings(divergence_tolerance=1e-12)
    rho = grid.new_scalar(1000.0)
    beta = P.face_coefficients(rho, grid, bc)
    p = grid.new_scalar()
    face = dt * P.pressure_face_acceleration(p, beta, grid, bc)
    report = P.project(face, p, beta, grid, bc, dt, settings)
    assert report.outer_iterations == 0 and np.all(p == 0.0)
    np.testing.assert_allclose(face[0, :, :-1], dt * big_g / 1000.0, rtol=1e-15)

    x, _ = grid.centre_mesh()
    grid.interior(rho)[...] = 1750.0 + 750.0 * np.sin(2 * np.pi * x / grid.length_x) ** 3
    beta = P.face_coefficients(rho, grid, bc)
    p = grid.new_scalar()
    face = dt * P.pressure_face_acceleration(p, beta, grid, bc)
    report = P.project(face, p, beta, grid, bc, dt, settings)
    assert report.converged
    mean_face_density = np.mean(1 / beta[0, :-1, 0])  # the nx distinct x-faces of a row
    np.testing.assert_allclose(face[0, :, :-1], dt * big_g / mean_face_density, rtol=1e-9)
    np.testing.assert_allclose(face[1], 0.0, atol=1e-12 * dt * big_g / 1000.0)
    # φ is periodic and carries only the periodic part: zero mean, equal across the periodic face
    interior = grid.interior(p)
    assert abs(interior.mean()) < 1e-10 * np.abs(interior).max()
    total = P.pressure_face_acceleration(p, beta, grid, bc)
    np.testing.assert_allclose(total[0, :, :-1], big_g / mean_face_density, rtol=1e-9)
