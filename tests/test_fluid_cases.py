"""Fluid-only solver against exact and invariant answers (docs/method.md §3, §4, §7, §9).

Every boundary kind is exercised: periodic (Taylor–Green, channels), no-slip with and without wall
velocity (channels, cavity), free-slip (channel lid), inlet and outflow (inlet channel).
Printed numbers (run with ``-s``) are the measured errors quoted in docs/api_fluid.md.
"""

import dataclasses
import math

import numpy as np
import pytest

from mics_core.boundary import BoundaryConditions, InletProfile, Side
from mics_core.cases.cavity import cavity
from mics_core.cases.channel import inlet_channel, periodic_channel, poiseuille_startup
from mics_core.cases.taylor_green import taylor_green
from mics_core.diagnostics_fluid import error_norms, max_divergence, viscous_number
from mics_core.grid import Grid
from mics_core.parameters import (AdvectionSplitting, FluidPressureSolve, FluidProperties, GravityPlacement,
                                  PressureSettings, SolverSettings)
from mics_core.simulation import (CourantLimitExceeded, NonFiniteState, PressureNotConverged, Simulation,
                                  SimulationDiverged, ViscousLimitExceeded)
from mics_core.state import FlowState


def test_taylor_green_second_order():
    """Taylor–Green vortex (U = 1 m/s, k = 1 1/m, ν = 0.01 m²/s) to T = 0.5 s at N = 16, 32, 64.

    The scheme is first order in time (explicit Euler predictor; the QSI departure point uses the
    frozen uⁿ), so Δt is refined with Δx² (10, 40, 160 steps): the observed order is then that of
    the whole scheme, spatial and temporal error together. Pressure is compared up to a constant.
    """
    T = 0.5
    rows = []
    for n, steps in ((16, 10), (32, 40), (64, 160)):
        case = taylor_green(n, time_step=T / steps)
        case.simulation().run(steps=steps)
        vel, p = case.exact(case.state.time)
        assert case.state.time == pytest.approx(T)
        eu = error_norms(case.grid.interior(case.state.velocity), vel)
        ep = error_norms(case.grid.interior(case.state.pressure), p, remove_mean=True)
        rows.append(eu + ep)
    e = np.array(rows)
    orders = np.log2(e[:-1] / e[1:])
    print("\nTaylor–Green N=16,32,64  [u L2, u Linf, p L2, p Linf]")
    for n, r in zip((16, 32, 64), e):
        print(f"  N={n:3d}  " + "  ".join(f"{v:.3e}" for v in r))
    print("  orders  " + "  ".join(np.array2string(o, precision=2) for o in orders))
    assert orders[:, :2].min() >= 1.8, orders  # velocity, both norms
    assert orders[:, 2:].min() >= 1.8, orders  # pressure up to a constant


@pytest.mark.parametrize("free_slip_lid", [False, True], ids=["no-slip-lid", "free-slip-lid"])
def test_periodic_channel_startup_and_steady(free_slip_lid):
    """Pressure-driven channel, 20 cells across, from rest to steady (2 H²/ν).

    Start-up series (derived in mics_core.cases.channel; u_t = ν u_yy + G/ρ, u(0,t)=0):
      no-slip lid:   u = G y(H−y)/(2μ) − Σ_{n odd} 4GH²/(μπ³n³) sin(nπy/H) exp(−n²π²νt/H²)
      free-slip lid: u = G y(2H−y)/(2μ) − Σ_{m≥0} 2G/(μHλ_m³) sin(λ_m y) exp(−λ_m²νt),
                     λ_m = (2m+1)π/(2H).
    Transient and steady state must be within 1.2 (Δy/H)² of the steady centreline velocity, the second-order
    error of the wall closure (measured at 20 cells: no-slip 1.002 (Δy/H)², free-slip 0.25 (Δy/H)²).
    """
    case = periodic_channel(ny=20, free_slip_lid=free_slip_lid)
    sim = case.simulation()
    g, nu = case.grid, case.fluid.kinematic_viscosity
    t_visc = g.length_y**2 / nu
    umax = case.exact(1e12)[0][0].max()
    worst = 0.0
    for frac in (0.02, 0.05, 0.1, 0.2, 0.5, 2.0):
        sim.run(until=frac * t_visc)
        exact = case.exact(sim.state.time)[0]
        err = np.abs(g.interior(sim.state.velocity) - exact).max() / umax
        worst = max(worst, err)
        if frac < 2.0:
            print(f"\n  t = {frac:4.2f} H²/ν  max|u − series|/u_max = {err:.3e}", end="")
    print(f"\n channel ({'free-slip' if free_slip_lid else 'no-slip'} lid) steady max|u − exact|/u_max = {err:.3e}"
          f" (Δy/H)² = {(g.dy / g.length_y) ** 2:.3e}; worst transient {worst:.3e}")
    bound = 1.2 * (g.dy / g.length_y) ** 2
    assert err < bound
    assert worst < bound
    assert np.abs(g.interior(sim.state.velocity)[1]).max() < 1e-12 * umax


def test_pressure_drop_switched_on_between_steps():
    """Replacing the BoundaryConditions mid-run: no drop → still fluid; then the start-up series."""
    case = periodic_channel(ny=20)
    drop = case.boundaries.pressure_drop[0]
    sim = Simulation(case.grid, case.boundaries.with_pressure_drop(0.0), case.state, case.fluid, case.settings)
    sim.run(steps=20)
    assert np.abs(case.grid.interior(sim.state.velocity)).max() == 0.0
    t_on = sim.state.time
    sim.boundaries = case.boundaries.with_pressure_drop(drop)
    sim.run(steps=200)
    g = case.grid
    exact = poiseuille_startup(g.centres(1), sim.state.time - t_on, case.info["pressure_gradient"],
                               case.info["dynamic_viscosity"], case.fluid.density, g.length_y)
    umax = case.exact(1e12)[0][0].max()
    assert np.abs(g.interior(sim.state.velocity)[0] - exact[None, :]).max() / umax < 5e-3


@pytest.mark.parametrize("bcs", [BoundaryConditions.periodic_channel(),
                                 BoundaryConditions(Side.no_slip(), Side.no_slip(), Side.no_slip(), Side.free_slip())],
                         ids=["periodic-x", "closed-box"])
@pytest.mark.parametrize("smeared", [False, True], ids=["sharp", "one-cell-interface"])
def test_two_layer_fluid_stays_at_rest(bcs, smeared):
    """ρ = 2500 below, 1000 above, gravity (0, −9.8) on the grid (balanced at faces), 200 steps.

    D₀ = 1e-9 1/s (the velocity left by the projection is of order D₀ Δx per step; with the default
    D₀ = 1e-6 1/s max|u| after 200 steps measured 7.9e-9 m/s).
    """
    grid = Grid(16, 20, 0.02, 0.025)
    state = FlowState.at_rest(grid, 1000.0, 1e-3)
    y = grid.centres(1)
    rho = np.where(y < 0.0125, 2500.0, 1000.0)
    if smeared:
        rho = np.where(y < 0.0115, 2500.0, np.where(y < 0.012, 1750.0, 1000.0))
    grid.interior(state.density)[...] = rho[None, :]
    settings = SolverSettings(time_step=1e-3, gravity_placement=GravityPlacement.GRID,
                              pressure=PressureSettings(divergence_tolerance=1e-9))
    sim = Simulation(grid, bcs, state, FluidProperties(1000.0, 1e-6, (0.0, -9.8)), settings)
    peak = []
    sim.add_observer(lambda s, r: peak.append(np.abs(grid.interior(s.state.velocity)).max()))
    sim.run(steps=200)
    print(f"\n two-layer rest: max|u| over 200 steps = {max(peak):.3e} m/s")
    assert max(peak) < 1e-8
    # and the pressure carries the excess weight: the discrete hydrostatic balance at every y-face,
    # β_f (p_j − p_{j−1})/Δy = (1 − ρ_f β_f) g_y  ⇔  p_{j−1} − p_j = 9.8 Δy (ρ̄_f − ρ_f), ρ̄_f = ½(ρ_{j−1} + ρ_j)
    p = grid.interior(state.pressure)
    expected = np.sum(9.8 * grid.dy * (0.5 * (rho[1:] + rho[:-1]) - 1000.0))
    # to the projection's tolerance: a divergence D₀ is removed by a pressure correction of order
    # ρ D₀ L²/Δt = 2500 · 1e-9 · (0.025 m)² / 1e-3 s ≈ 1.6e-6 Pa (measured: 1.9e-7 Pa, each solve asked for 0.25 D₀;
    # 1e-9 of the 165 Pa before, when a second solve took the divergence to ≈ 0.01 D₀); a wrong discrete balance is off
    # by O(ρ g Δy) ≈ 30 Pa
    resolution = 2500.0 * settings.pressure.divergence_tolerance * grid.length_y ** 2 / settings.time_step
    assert p[:, 0].mean() - p[:, -1].mean() == pytest.approx(expected, abs=resolution)


def test_lid_driven_cavity_bounded_mass_conserving_and_ghia():
    """32² cavity, Re = 100, to t = 20 L/U (near steady). Every step: converged projection and
    max div < D₀, finite, |u| ≤ U. Centreline extrema against Ghia, Ghia & Shin (1982), Re = 100:
    u_min = −0.2109 (vertical centreline), v_max = 0.1753, v_min = −0.2453 (horizontal centreline);
    a 32² grid is coarse: within 3 % (measured −0.2064, 0.1740, −0.2455: 2.1 %, 0.7 %, 0.1 %)."""
    case = cavity(32, reynolds=100.0)
    D0 = case.settings.pressure.divergence_tolerance
    g = case.grid
    worst = {"div": 0.0, "speed": 0.0}

    def watch(sim, report):
        worst["div"] = max(worst["div"], max_divergence(sim.state.face_velocity, g))
        worst["speed"] = max(worst["speed"], np.abs(g.interior(sim.state.velocity)).max())

    sim = case.simulation([watch])
    sim.run(until=20.0)
    u = g.interior(case.state.velocity)
    n = g.nx
    u_centre = 0.5 * (u[0, n // 2 - 1, :] + u[0, n // 2, :])
    v_centre = 0.5 * (u[1, :, n // 2 - 1] + u[1, :, n // 2])
    print(f"\n cavity Re=100 32²: u_min {u_centre.min():.4f} (Ghia −0.2109), v_max {v_centre.max():.4f} (0.1753),"
          f" v_min {v_centre.min():.4f} (−0.2453); max div {worst['div']:.2e} < D0 {D0:.2e}; max|u| {worst['speed']:.3f}")
    assert worst["div"] < D0
    assert worst["speed"] <= 1.0
    assert u_centre.min() == pytest.approx(-0.2109, rel=0.03)
    assert v_centre.max() == pytest.approx(0.1753, rel=0.03)
    assert v_centre.min() == pytest.approx(-0.2453, rel=0.03)
    # no flux through any wall face
    assert np.abs(case.state.face_velocity[0, [0, n], :n]).max() == 0.0
    assert np.abs(case.state.face_velocity[1, :n, [0, n]]).max() == 0.0


@pytest.mark.parametrize("profile", [InletProfile.UNIFORM, InletProfile.PARABOLIC])
def test_inlet_outflow_channel_reaches_poiseuille(profile):
    """Inlet at x = 0, outflow at x = 3H, no-slip walls, Re = 10, 20 cells across, to t = 4 s
    (≫ the development time H²/(π²ν) ≈ 0.1 s for ν = 0.1 m²/s). Downstream of x = 1.5 H the
    profile must be within 0.5 % of the Poiseuille profile with the inlet's flow rate, and the
    flow rate must be the same at every section."""
    case = inlet_channel(nx=60, ny=20, height=1.0, length=3.0, profile=profile, reynolds=10.0)
    sim = case.simulation()
    sim.run(until=4.0)
    g = case.grid
    u = g.interior(case.state.velocity)
    exact = case.exact(sim.state.time)[0]
    umax = exact[0].max()
    x = g.centres(0)
    down = x > 1.5
    err = np.abs(u[0, down] - exact[0, down]).max() / umax
    flux = case.state.face_velocity[0, :, : g.ny].sum(axis=1) * g.dy
    print(f"\n inlet channel ({profile.value}): downstream max|u − Poiseuille|/u_max = {err:.3e};"
          f" flux spread {np.ptp(flux) / flux.mean():.1e}")
    assert err < 5e-3
    assert np.ptp(flux) < 1e-6 * flux.mean()


@pytest.mark.parametrize("stability_number, stable", [(0.99, True), (1.035, False)])
def test_viscous_stability_number_is_the_real_bound(stability_number, stable):
    """Λ = 6 ν Δt/Δx² (full stress form, diagnostics_fluid.viscous_number) is the exact bound of the explicit
    viscous term without advection: with the guard switched off, Taylor–Green at Courant 0.003 stays on the
    exact solution at Λ = 0.99 and blows up at Λ = 1.035 (measured: step 630). The default guard rejects
    the second before step 1."""
    h2 = (2 * np.pi / 16) ** 2
    nu = stability_number * h2 / 6.0
    case = taylor_green(16, velocity=1e-3, kinematic_viscosity=nu, time_step=1.0)
    assert viscous_number(case.state.viscosity, case.state.density, case.grid, 1.0) == pytest.approx(stability_number)
    unguarded = SolverSettings(time_step=1.0, pressure=case.settings.pressure, viscous_limit=math.inf)
    sim = Simulation(case.grid, case.boundaries, case.state, case.fluid, unguarded)
    if stable:
        sim.run(steps=1500)
        error = np.abs(case.grid.interior(case.state.velocity) - case.exact(case.state.time)[0]).max()
        assert error < 1e-6 * 1e-3
    else:
        with pytest.raises(SimulationDiverged):
            sim.run(steps=1500)
        fresh = taylor_green(16, velocity=1e-3, kinematic_viscosity=nu, time_step=1.0)
        with pytest.raises(ViscousLimitExceeded, match=r"initial state .*viscous stability number .* = 1.035 exceeds the limit 1 "):
            Simulation(fresh.grid, fresh.boundaries, fresh.state, fresh.fluid,
                       SolverSettings(time_step=1.0, pressure=fresh.settings.pressure))


def test_guards_stop_the_run_with_clear_errors():
    case = taylor_green(16)
    with pytest.raises(CourantLimitExceeded, match=r"initial state .*Courant number .* exceeds the limit 1"):
        Simulation(case.grid, case.boundaries, case.state, case.fluid,
                   SolverSettings(time_step=2.0, pressure=case.settings.pressure))
    sim = case.simulation()
    sim.run(steps=2)
    case.state.velocity[0, 5, 5] = np.nan
    with pytest.raises(NonFiniteState, match=r"step 3, t = "):
        sim.advance()
    case = taylor_green(16)
    strict = SolverSettings(time_step=case.settings.time_step,
                            pressure=PressureSettings(divergence_tolerance=1e-30, max_outer_iterations=2))
    sim = Simulation(case.grid, case.boundaries, case.state, case.fluid, strict)
    with pytest.raises(PressureNotConverged, match=r"step 1, .*D0 = 1e-30") as info:
        sim.advance()
    assert isinstance(info.value, SimulationDiverged) and info.value.report.step == 1
    # the Courant guard during the run: accelerate until the limit is crossed
    case = periodic_channel(ny=20, time_step=2.0, centreline_velocity=0.01)
    sim = Simulation(case.grid, case.boundaries, case.state, case.fluid,
                     SolverSettings(time_step=0.01, courant_limit=0.02, pressure=case.settings.pressure))
    with pytest.raises(CourantLimitExceeded, match=r"step \d+, t = .* exceeds the limit 0.02"):
        sim.run(steps=5000)


def test_docs_example_runs():
    """The example in docs/api_fluid.md (merged into the README) runs as written."""
    import pathlib
    import re

    text = (pathlib.Path(__file__).parents[1] / "docs" / "api_fluid.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "docs/api_fluid.md", "exec"), namespace)
    assert namespace["r"].finite and namespace["u"].max() > 0


def test_taylor_green_spatial_order_by_richardson_in_time():
    """Spatial error alone: Richardson extrapolation in Δt (u_R = 2u(Δt/2) − u(Δt), Δt = T/200, T/400)
    removes the first-order temporal error; the remaining error must converge at ≥ 2 (measured:
    u L2 6.3e-5, 9.0e-6, 2.1e-6 → orders 2.8, 2.1; p L2 27, 6.4, 1.6 Pa → 2.1, 2.0). Also records
    checks the first-order time error at a fixed Courant number 0.25 (u L2 9.3e-3, 3.8e-3, 1.9e-3: orders 1.3, 1.0)."""
    T = 0.5
    rows = []
    for n in (16, 32, 64):
        out = []
        for steps in (200, 400):
            case = taylor_green(n, time_step=T / steps)
            case.simulation().run(steps=steps)
            out.append((case.grid.interior(case.state.velocity).copy(), case.grid.interior(case.state.pressure).copy()))
        vel, p = case.exact(T)
        rows.append(error_norms(2 * out[1][0] - out[0][0], vel) + error_norms(2 * out[1][1] - out[0][1], p, True))
    e = np.array(rows)
    orders = np.log2(e[:-1] / e[1:])
    print("\nTaylor–Green spatial (Richardson in time) [u L2, u Linf, p L2, p Linf]:\n", e, "\n orders\n", orders)
    assert orders.min() >= 1.9
    fixed = []
    for n in (16, 32, 64):
        case = taylor_green(n, courant=0.25)
        steps = int(np.ceil(T / case.settings.time_step))
        case = taylor_green(n, time_step=T / steps)
        case.simulation().run(steps=steps)
        fixed.append(error_norms(case.grid.interior(case.state.velocity), case.exact(T)[0])[0])
    fixed_orders = np.log2(np.array(fixed[:-1]) / np.array(fixed[1:]))
    print(" fixed Courant 0.25: u L2", fixed, "orders", fixed_orders)
    # Δt ∝ Δx: the first-order time error dominates, so the combined order is 1, not the spatial 2
    assert np.all((fixed_orders > 0.8) & (fixed_orders < 1.5))


def test_step_keeps_the_terms_for_the_particle_force():
    """u^{n+1} − uⁿ = Δt (A + V + ā_p + ā_F) exactly, with the terms left in the workspace (the
    eq. 15 force uses the same terms), on a wall-bounded case with gravity on the grid."""
    from mics_core.step import FluidWorkspace, step

    case = cavity(16, reynolds=50.0)
    settings = SolverSettings(time_step=case.settings.time_step, pressure=case.settings.pressure,
                              gravity_placement=GravityPlacement.GRID)
    g = case.grid
    x, y = g.centre_mesh()
    g.interior(case.state.density)[...] = 1000.0 + 500.0 * (y < 0.3)
    ws = FluidWorkspace(g, case.boundaries)
    fluid = FluidProperties(1000.0, case.fluid.kinematic_viscosity, (0.0, -9.8))
    for _ in range(3):
        before = g.interior(case.state.velocity).copy()
        report = step(case.state, g, case.boundaries, fluid, settings, ws)
        total = ws.advection + ws.viscous + ws.pressure_acceleration + ws.body_acceleration
        np.testing.assert_allclose(g.interior(case.state.velocity) - before, settings.time_step * total,
                                   rtol=1e-10, atol=1e-15)
        assert report.pressure_converged and report.finite
    assert np.abs(ws.body_acceleration).max() > 0


@pytest.mark.parametrize("splitting", list(AdvectionSplitting), ids=lambda s: s.value)
def test_steady_cavity_is_a_fixed_point_of_the_symmetric_splitting(splitting):
    """16² cavity at Re = 50, tight D₀, 1500 steps (steady): the symmetric QSI splitting (default) changes the
    field by < 1e-8 of the lid speed from one step to the next (measured 2e-11); the paper's alternating order
    flips between two states (measured 4.3e-3 U every step, the two-step change 1e-11)."""
    case = cavity(16, reynolds=50.0, pressure=PressureSettings(divergence_tolerance=1e-11 * 16, solver_tolerance=1e-8))
    settings = dataclasses.replace(case.settings, advection_splitting=splitting)
    sim = Simulation(case.grid, case.boundaries, case.state, case.fluid, settings)
    sim.run(steps=1500)
    before = case.grid.interior(sim.state.velocity).copy()
    sim.run(steps=1)
    one = case.grid.interior(sim.state.velocity).copy()
    sim.run(steps=1)
    two = case.grid.interior(sim.state.velocity).copy()
    if splitting is AdvectionSplitting.SYMMETRIC:
        assert np.abs(one - before).max() < 1e-8
    else:
        assert np.abs(one - before).max() > 1e-3
        assert np.abs(two - before).max() < 1e-8


def _one_step_changes(case, settings, steps: int, samples: int) -> np.ndarray:
    """max_c |u^{n+1} − uⁿ| [m/s] over ``samples`` consecutive steps after ``steps`` steps of ``case``."""
    sim = Simulation(case.grid, case.boundaries, case.state, case.fluid, settings)
    sim.run(steps=steps)
    changes = []
    for _ in range(samples):
        before = case.grid.interior(sim.state.velocity).copy()
        sim.run(steps=1)
        changes.append(np.abs(case.grid.interior(sim.state.velocity) - before).max())
    return np.array(changes)


@pytest.mark.parametrize("divergence_tolerance", [None, 1e-6], ids=["case D0", "default D0"])
def test_steady_cavity_is_a_fixed_point_with_the_direct_fluid_solve(divergence_tolerance):
    """The same cavity at its own D₀ (1e-8 U/Δx) and at PressureSettings' default (1e-6 1/s = 6e-8 U/Δx here):
    C-HSMAC skips the solve whenever the predicted faces already meet D₀, so the steady state keeps moving by about
    D₀ from step to step (the control: a median change above 1e-8 U over 40 steps); ``FluidPressureSolve.DIRECT``
    solves exactly on every step and the change is round-off, below 1e-12 U (the measured values:
    docs/validation.md §7.2)."""
    pressure = None if divergence_tolerance is None else PressureSettings(divergence_tolerance=divergence_tolerance)
    iterative = cavity(16, reynolds=50.0, pressure=pressure)
    skipping = _one_step_changes(iterative, iterative.settings, 1500, 40)
    direct = cavity(16, reynolds=50.0, pressure=pressure)
    exact = _one_step_changes(direct, dataclasses.replace(direct.settings,
                                                          fluid_pressure_solve=FluidPressureSolve.DIRECT), 1500, 40)
    assert np.median(skipping) > 1e-8  # the iterative solve's residue, which the direct solve removes
    assert exact.max() < 1e-12


def test_direct_fluid_solve_refactors_when_the_density_changes():
    """``FluidPressureSolve.DIRECT`` reuses its LU while β is unchanged and refactors when it changes: after the
    density of a block of cells is raised 2.5-fold, the step's exact solve still meets D₀ on its own (one solve, no
    Bi-CGSTAB iteration), which stale factors of the uniform operator would not; and it matches the iterative C-HSMAC
    of the same step to the iterative solver's tolerance."""
    from mics_core.step import FluidWorkspace, step

    case = cavity(16, reynolds=50.0)
    g = case.grid
    settings = dataclasses.replace(case.settings, fluid_pressure_solve=FluidPressureSolve.DIRECT)
    state = case.state
    ws = FluidWorkspace(g, case.boundaries)
    for _ in range(20):
        step(state, g, case.boundaries, case.fluid, settings, ws)
    uniform = ws.direct
    heavy = g.interior(state.density)
    heavy[4:9, 5:11] *= 2.5
    twin = state.copy()
    first = step(state, g, case.boundaries, case.fluid, settings, ws)
    assert (first.outer_iterations, first.inner_iterations) == (1, 0) and first.pressure_converged
    factored = ws.direct
    assert factored is not uniform
    second = step(state, g, case.boundaries, case.fluid, settings, ws)  # same β: the same factors
    assert ws.direct is factored and (second.outer_iterations, second.inner_iterations) == (1, 0)
    tight = dataclasses.replace(case.settings, pressure=PressureSettings(divergence_tolerance=1e-12 * 16,
                                                                         solver_tolerance=1e-10))
    step(twin, g, case.boundaries, case.fluid, tight, FluidWorkspace(g, case.boundaries))
    step(twin, g, case.boundaries, case.fluid, tight, FluidWorkspace(g, case.boundaries))
    np.testing.assert_allclose(g.interior(state.velocity), g.interior(twin.velocity), rtol=0, atol=1e-9)


def test_fluid_pressure_solve_string_is_the_enum_it_names():
    """Its value string becomes the member (it never silently runs the iterative solve); any other value is refused
    with a message naming the field (every Enum setting: tests/test_input_validation.py)."""
    assert SolverSettings(time_step=1e-3, fluid_pressure_solve="direct").fluid_pressure_solve is FluidPressureSolve.DIRECT
    with pytest.raises(ValueError, match="SolverSettings.fluid_pressure_solve must be one of 'iterative', 'direct'"):
        SolverSettings(time_step=1e-3, fluid_pressure_solve="exact")
