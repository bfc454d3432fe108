"""The Scene, the forcing schedules and the one coupled run loop (docs/method.md §8c).

Each time profile gives the boundary data it promises at chosen times; the coupled simulation applies the schedule
at t^{n+1} (checked against the fluid Simulation with the boundaries assigned by hand), releases held discs when
its rule fires, stops for the stated reason and names the scene and the phase when a guard fires.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mics_core.boundary import BoundaryConditions, Edge, Side
from mics_core.cases.channel import periodic_channel
from mics_core.cases.cavity import cavity
from mics_core.coupled_simulation import (ContactOverlapExceeded, CouplingNotConverged, CoupledSimulation,
                                          ParticleLeftDomain, Recorder, StopReason, check_coupled_step, particle_row,
                                          particle_row_units)
from mics_core.coupling import CouplingScheme
from mics_core.forcing import Constant, Forcing, Ramp, Sinusoid, Step, Tabulated
from mics_core.grid import Grid
from mics_core.parameters import ContactParameters, FluidProperties, SolverSettings
from mics_core.rigid_constraint import CouplingSettings
from mics_core.scene import Disc, GivenFlow, Motion, ReleaseAtTime, Scene
from mics_core.simulation import CourantLimitExceeded, ViscousLimitExceeded


# -- time profiles ------------------------------------------------------------------------------------------------
def test_time_profiles_at_chosen_times():
    assert Constant(3.0)(-1.0) == Constant(3.0)(7.0) == 3.0
    step = Step(5.0, start=0.2, before=1.0)
    assert (step(0.0), step(0.19999), step(0.2), step(9.0)) == (1.0, 1.0, 5.0, 5.0)
    ramp = Ramp(rate=2.0, start=1.0, initial=0.5, final=3.5)
    assert [ramp(t) for t in (0.0, 1.0, 1.5, 2.5, 10.0)] == pytest.approx([0.5, 0.5, 1.5, 3.5, 3.5])
    falling = Ramp(rate=-1.0, initial=2.0, final=0.0)
    assert [falling(t) for t in (0.0, 1.0, 3.0)] == pytest.approx([2.0, 1.0, 0.0])
    assert Ramp(rate=1.0)(1e6) == pytest.approx(1e6)  # unbounded without final
    wave = Sinusoid(mean=1.0, amplitude=0.5, period=2.0, start=1.0)
    assert [wave(t) for t in (0.0, 1.0, 1.5, 2.0, 2.5, 3.0)] == pytest.approx([1.0, 1.0, 1.5, 1.0, 0.5, 1.0], abs=1e-12)
    table = Tabulated((0.0, 1.0, 3.0), (0.0, 2.0, 0.0))
    assert [table(t) for t in (-1.0, 0.5, 2.0, 5.0)] == pytest.approx([0.0, 1.0, 1.0, 0.0])


def test_bad_profiles_are_rejected():
    with pytest.raises(ValueError, match="period"):
        Sinusoid(0.0, 1.0, period=0.0)
    with pytest.raises(ValueError, match="increasing"):
        Tabulated((0.0, 0.0), (1.0, 2.0))
    with pytest.raises(ValueError, match="equally many"):
        Tabulated((0.0, 1.0), (1.0,))
    with pytest.raises(ValueError, match="finite"):
        Ramp(rate=math.inf)


def test_forcing_replaces_only_the_scheduled_data():
    base = BoundaryConditions(Side.periodic(), Side.periodic(), Side.no_slip(), Side.no_slip(0.1), (7.0, 0.0))
    forcing = Forcing(pressure_drop_x=Ramp(rate=10.0), wall_velocity={Edge.Y_HIGH: Sinusoid(0.0, 2.0, period=4.0)})
    at = forcing.boundaries(base, 1.0)
    assert at.pressure_drop == (10.0, 0.0)
    assert at.y_high.wall_velocity == pytest.approx(2.0)
    assert at.y_low == base.y_low and at.x_low == base.x_low
    assert Forcing().boundaries(base, 5.0) is base
    inlet = BoundaryConditions(Side.inlet(1.0), Side.outflow(), Side.free_slip(), Side.free_slip())
    assert Forcing(inlet_velocity={Edge.X_LOW: Step(3.0, start=1.0)}).boundaries(inlet, 2.0).x_low.inlet_velocity == 3.0


def test_forcing_on_a_missing_datum_is_rejected():
    walls = BoundaryConditions(Side.no_slip(), Side.no_slip(), Side.no_slip(), Side.no_slip())
    with pytest.raises(ValueError, match="periodic x axis"):
        Forcing(pressure_drop_x=Constant(1.0)).check(walls)
    with pytest.raises(ValueError, match="inlet there"):
        Forcing(inlet_velocity={Edge.X_LOW: Constant(1.0)}).check(walls)
    with pytest.raises(ValueError, match="no-slip wall there"):
        Forcing(wall_velocity={Edge.Y_HIGH: Constant(1.0)}).check(BoundaryConditions.fully_periodic())


# -- the run loop applies the schedule at t^{n+1} ------------------------------------------------------------------
def _channel_scene(forcing: Forcing, scheme: CouplingScheme) -> tuple[Scene, object]:
    case = periodic_channel(ny=16, nx=4, free_slip_lid=True)
    scene = Scene(case.grid, case.boundaries.with_pressure_drop(0.0), case.fluid, case.settings, forcing=forcing,
                  initial_flow=GivenFlow(case.state), coupling_scheme=scheme, name="ramped channel")
    return scene, case


@pytest.mark.parametrize("scheme", [CouplingScheme.PAPER, CouplingScheme.CONSTRAINED])
def test_ramped_channel_matches_the_fluid_simulation_with_boundaries_set_by_hand(scheme):
    """A particle-free scene under ΔP(t) = rate · t equals the validated fluid Simulation stepped with
    ``bcs.with_pressure_drop(rate · t^{n+1})`` before each step."""
    case0 = periodic_channel(ny=16, nx=4, free_slip_lid=True)
    rate = case0.boundaries.pressure_drop[0] / (200 * case0.settings.time_step)
    scene, case = _channel_scene(Forcing(pressure_drop_x=Ramp(rate=rate)), scheme)
    coupled = CoupledSimulation(scene)
    fluid = case.simulation()
    dt = case.settings.time_step
    for _ in range(300):
        fluid.boundaries = case.boundaries.with_pressure_drop(rate * (fluid.state.time + dt))
        fluid.advance()
    summary = coupled.run(steps=300)
    assert summary.reason is StopReason.STEPS and summary.steps == 300
    assert coupled.boundaries.pressure_drop[0] == pytest.approx(rate * 300 * dt)
    reference = case.grid.interior(fluid.state.velocity)[0]
    scale = np.abs(reference).max()
    assert scale > 0
    np.testing.assert_allclose(case.grid.interior(coupled.state.velocity)[0], reference, atol=1e-9 * scale, rtol=0)


def test_step_forcing_is_on_from_the_first_step_after_its_start():
    case0 = periodic_channel(ny=16, nx=4, free_slip_lid=True)
    dt = case0.settings.time_step
    scene, _ = _channel_scene(Forcing(pressure_drop_x=Step(case0.boundaries.pressure_drop[0], start=5 * dt)),
                              CouplingScheme.PAPER)
    simulation = CoupledSimulation(scene)
    drops = []
    simulation.add_observer(lambda sim, report: drops.append(sim.boundaries.pressure_drop[0]))
    simulation.run(steps=8)
    assert [d > 0 for d in drops] == [False] * 4 + [True] * 4  # step 5 is the one that ends at t = 5 Δt


def test_time_dependent_lid_speed_reaches_the_ghosts():
    """A cavity lid switched on at t = 10 Δt: no motion before, the lid's momentum input after."""
    case = cavity(16)
    lid = case.boundaries.y_high.wall_velocity
    dt = case.settings.time_step
    scene = Scene(case.grid, case.boundaries.with_side(Edge.Y_HIGH, Side.no_slip(0.0)), case.fluid, case.settings,
                  forcing=Forcing(wall_velocity={Edge.Y_HIGH: Step(lid, start=10 * dt)}), coupling_scheme=CouplingScheme.PAPER)
    simulation = CoupledSimulation(scene)
    simulation.run(steps=9)
    assert np.abs(simulation.state.velocity).max() == 0.0
    simulation.run(steps=5)
    top = case.grid.interior(simulation.state.velocity)[0][:, -1]
    assert top.mean() > 0.05 * lid


# -- particles: held until released, stop reasons, guards ----------------------------------------------------------
def _box_scene(**changes) -> Scene:
    d = 0.0025
    grid = Grid(32, 48, 8 * d, 12 * d)
    walls = BoundaryConditions(Side.no_slip(), Side.no_slip(), Side.no_slip(), Side.no_slip())
    fluid = FluidProperties(1000.0, 1.0e-5, (0.0, -9.81))
    dt = 0.05 * grid.dx ** 2 / fluid.kinematic_viscosity
    values = dict(grid=grid, boundaries=walls, fluid=fluid, settings=SolverSettings(time_step=dt),
                  particles=(Disc((4 * d, 8 * d), d, 1250.0, Motion.HELD),), release=ReleaseAtTime(20 * dt),
                  name="held disc")
    values.update(changes)
    return Scene(**values)


def test_held_disc_stays_until_the_release_then_falls():
    scene = _box_scene()
    simulation = CoupledSimulation(scene)
    recorder = Recorder(particle_row)
    recorder.record(simulation, None)
    simulation.add_observer(recorder)
    simulation.run(steps=19)
    assert simulation.particles.fixed[0] and simulation.holding
    simulation.run(steps=1)  # the step that reaches the release time frees the disc after it
    assert not simulation.particles.fixed[0] and not simulation.holding
    assert simulation.events["release"] == pytest.approx(20 * scene.settings.time_step)
    simulation.run(steps=30)
    rows = recorder.as_arrays()
    assert set(rows) == set(particle_row_units(1))
    assert np.all(rows["v_0"][:21] == 0.0) and rows["v_0"][-1] < 0.0  # held (row 0 + 20 steps), then falling
    assert math.isnan(rows["force_x_0"][0]) and np.isfinite(rows["force_y_0"][1:]).all()


def test_run_stops_for_the_stated_reason():
    simulation = CoupledSimulation(_box_scene(particles=(Disc((0.01, 0.02), 0.0025, 1250.0),), release=None))
    dt = simulation.settings.time_step
    assert simulation.run(steps=3).reason is StopReason.STEPS
    outcome = simulation.run(until=10 * dt)
    assert outcome.reason is StopReason.TIME and outcome.steps == 7
    outcome = simulation.run(steps=100, stop=lambda sim, report: sim.particles.velocity[0, 1] < -1e-4)
    assert outcome.reason is StopReason.RULE and outcome.steps < 100
    with pytest.raises(ValueError, match="steps= or until="):
        simulation.run()


def test_guards_name_the_scene_and_the_phase():
    scene = _box_scene()
    with pytest.raises(ViscousLimitExceeded, match="held disc: initial state"):
        CoupledSimulation(scene.with_changes(settings=SolverSettings(time_step=1.0)))
    fast = scene.with_changes(settings=SolverSettings(time_step=0.5 * scene.grid.dx / 0.01),
                              particles=(Disc((0.01, 0.02), 0.0025, 1250.0, velocity=(0.0, -0.03)),), release=None)
    with pytest.raises(CourantLimitExceeded, match="held disc: falling: initial state .* Courant number 1.5"):
        CoupledSimulation(fast, phase="falling").run(steps=5)


def test_invalid_scenes_are_rejected():
    with pytest.raises(ValueError, match="release rule"):
        _box_scene(release=None)
    with pytest.raises(ValueError, match="outside the domain"):
        _box_scene(particles=(Disc((1.0, 0.02), 0.0025, 1250.0),))
    with pytest.raises(ValueError, match="initial velocity"):
        Disc((0.0, 0.0), 0.01, 2500.0, Motion.FIXED, velocity=(1.0, 0.0))
    with pytest.raises(ValueError, match="periodic x axis"):
        _box_scene(forcing=Forcing(pressure_drop_x=Constant(1.0)))
    with pytest.raises(ValueError, match="disc position must be finite"):
        Disc((math.nan, 0.02), 0.0025, 1250.0)
    with pytest.raises(ValueError, match="disc velocity must be finite"):
        Disc((0.01, 0.02), 0.0025, 1250.0, velocity=(math.inf, 0.0))
    with pytest.raises(ValueError, match="Scene.coupling_scheme must be one of .*'paper'.*got 'papers'"):
        _box_scene(coupling_scheme="papers")
    with pytest.raises(ValueError, match=r"SolverSettings.time_step must be a finite number > 0 \[s\], got 0"):
        SolverSettings(time_step=0.0)


def test_a_coupling_scheme_given_by_its_value_runs_as_the_member():
    scene = _box_scene(coupling_scheme="paper")
    assert scene.coupling_scheme is CouplingScheme.PAPER
    CoupledSimulation(scene).run(steps=2)


def test_invalid_contact_and_coupling_settings_are_rejected_by_name():
    for changes, message in ((dict(normal_stiffness=-1.0), "normal_stiffness must be a finite number > 0"),
                             (dict(normal_stiffness=math.nan), "normal_stiffness"),
                             (dict(restitution=1.5), r"restitution must lie in \(0, 1\]"),
                             (dict(friction=-0.5), "friction must be a finite number ≥ 0"),
                             (dict(substeps_per_contact=0.0), "substeps_per_contact"),
                             (dict(substeps=0), "substeps must be a whole number ≥ 1"),
                             (dict(overlap_limit=0.0), "overlap_limit")):
        with pytest.raises(ValueError, match=message):
            ContactParameters(**changes)
    for changes, message in ((dict(max_iterations=0), "max_iterations must be a whole number ≥ 1"),
                             (dict(coefficient_floor=0.0), "coefficient_floor must be a finite number > 0"),
                             (dict(coefficient_floor=2.0), r"coefficient_floor must lie in \(0, 1\]"),
                             (dict(wall_friction=-5.0), "wall_friction"),
                             (dict(velocity_tolerance=math.nan), "velocity_tolerance")):
        with pytest.raises(ValueError, match=message):
            CouplingSettings(**changes)
    from mics_core.parameters import FluidProperties, PressureSettings

    for changes, message in ((dict(divergence_tolerance=math.nan), "divergence_tolerance must be a finite number ≥ 0"),
                             (dict(tightening=1.5), r"tightening must lie in \(0, 1\]"),
                             (dict(max_inner_iterations=0), "max_inner_iterations must be a whole number ≥ 1")):
        with pytest.raises(ValueError, match=message):
            PressureSettings(**changes)
    for changes, message in ((dict(density=-1000.0), "density must be a finite number > 0"),
                             (dict(kinematic_viscosity=0.0), "kinematic_viscosity"),
                             (dict(gravity=(0.0, math.nan)), "gravity must be two finite numbers")):
        with pytest.raises(ValueError, match=message):
            FluidProperties(**changes)


def test_a_contact_far_too_soft_for_its_grain_stops_the_run_by_name():
    """A disc dropped onto the floor with a spring a million times softer than the default sinks into it; the run
    stops once δ/d passes ContactParameters.overlap_limit instead of carrying on with a disc half off the grid."""
    d = 0.0025
    scene = _box_scene(particles=(Disc((4 * d, 0.6 * d), d, 2500.0, velocity=(0.0, -0.3)),), release=None,
                       contact=ContactParameters(normal_stiffness=1.0))
    with pytest.raises(ContactOverlapExceeded, match=r"held disc: step \d+, t = .* overlap reached δ/d = .* limit "
                                                      r"ContactParameters.overlap_limit = 0.05"):
        CoupledSimulation(scene).run(steps=300)


def test_a_body_velocity_iteration_that_does_not_converge_stops_the_run_by_name():
    """One projection per step cannot meet the tolerance for a disc starting to fall (its first guess is the rest
    velocity); the run stops rather than take a force and a velocity that disagree."""
    scene = _box_scene(particles=(Disc((0.01, 0.02), 0.0025, 1250.0),), release=None,
                       coupling=CouplingSettings(max_iterations=1))
    with pytest.raises(CouplingNotConverged, match=r"held disc: step 1, t = .* did not converge in 1 iterations "
                                                   r"\(CouplingSettings.max_iterations = 1\)"):
        CoupledSimulation(scene).run(steps=3)


def test_a_free_disc_whose_centre_leaves_the_domain_stops_the_run_by_name():
    simulation = CoupledSimulation(_box_scene(particles=(Disc((0.01, 0.02), 0.0025, 1250.0),), release=None))
    simulation.run(steps=1)
    check = lambda: check_coupled_step(simulation.last_report, simulation.particles, simulation.grid,  # noqa: E731
                                       simulation.boundaries, simulation.contact, None, "box")
    check()
    simulation.particles.position[0, 1] = -1e-4
    with pytest.raises(ParticleLeftDomain, match=r"box: step 1, t = .* disc 0 left the domain: its centre y = -0.0001 m "
                                                 r"lies outside \[0, 0.03\] m"):
        check()
    simulation.particles.fixed[0] = True  # a fixed disc is where the scene put it
    check()
