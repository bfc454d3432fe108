"""The held-particle fast path of the constrained coupling (mics_core.rigid_constraint.HoldCache, issue 11 item 6).

With every particle fixed the constrained step skips the body-velocity iteration, the geometry update and the DEM
sub-steps and reuses the step-n geometry, β̃ and the multigrid operator. It evaluates the general step's arithmetic in
the same order, so the hold must give the *same* flow and forces bit for bit as the general step
(``ConstraintWorkspace.hold_cache = False``), and releasing a particle must switch it off and move the particle again.
"""

from __future__ import annotations

import numpy as np
import pytest

import dataclasses

from mics_core import contacts
from mics_core.cases.incipient_motion import IncipientMotionCase, build, scene
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.forcing import Forcing
from mics_core.scene import Motion

CASE = IncipientMotionCase(cells_per_diameter=8)
SETUP = build(CASE)


def _held_run(fast: bool) -> CoupledSimulation:
    """The paper's case with every disc fixed, forced by its ΔP from rest; the fast path on or off."""
    held = scene(CASE, SETUP)
    held = held.with_changes(particles=tuple(dataclasses.replace(d, motion=Motion.FIXED) for d in held.particles),
                             forcing=Forcing.constant_pressure_drop(SETUP.pressure_drop))
    simulation = CoupledSimulation(held)
    simulation.workspace.constraint.hold_cache = fast
    return simulation


def _step(run: CoupledSimulation):
    return run.advance()


def _assert_same(a, b, ra, rb):
    sa, sb = a.state, b.state
    for name in ("velocity", "face_velocity", "pressure", "density", "viscosity"):
        np.testing.assert_array_equal(getattr(sa, name), getattr(sb, name), err_msg=name)
    np.testing.assert_array_equal(a.particles.position, b.particles.position)
    np.testing.assert_array_equal(a.particles.velocity, b.particles.velocity)
    for name in ("fluid_force", "fluid_torque", "body_force", "contact_force", "contact_torque"):
        np.testing.assert_array_equal(getattr(ra.forces, name), getattr(rb.forces, name), err_msg=name)
    np.testing.assert_array_equal(ra.equation_15_force, rb.equation_15_force)
    np.testing.assert_array_equal(ra.equation_15_torque, rb.equation_15_torque)
    np.testing.assert_array_equal(ra.momentum_exchange_force, rb.momentum_exchange_force)
    assert ra.fluid == rb.fluid
    assert ra.contacts.substeps == rb.contacts.substeps and ra.contacts.active_contacts == rb.contacts.active_contacts


@pytest.fixture(scope="module")
def held_pair():
    """50 forcing steps of the paper's case with every disc held, fast path on and off, compared every step."""
    fast, general = _held_run(True), _held_run(False)
    for _ in range(50):
        ra, rb = _step(fast), _step(general)
        _assert_same(fast, general, ra, rb)
    return fast, general


def test_hold_gives_the_general_steps_flow_and_forces_bit_for_bit(held_pair):
    fast, general = held_pair
    assert fast.workspace.constraint.hold is not None  # the fast path ran
    assert general.workspace.constraint.hold is None  # the general iteration ran
    u = SETUP.grid.interior(fast.state.velocity)
    assert np.abs(u).max() > 0.05  # the flow has developed: the comparison is not of two resting states


def test_release_after_the_hold_switches_the_fast_path_off_and_moves_the_grain(held_pair):
    fast, general = held_pair
    k = SETUP.mobile_index
    start = fast.particles.position[k].copy()
    density_held = fast.state.density.copy()
    for run in (fast, general):
        run.particles.fixed[k] = False
    for _ in range(30):
        ra, rb = _step(fast), _step(general)
        _assert_same(fast, general, ra, rb)
    moved = np.hypot(*(fast.particles.position[k] - start))
    assert moved > 1e-6 * CASE.particle_diameter  # the released grain moves (it was held a gap above its pocket)
    assert not np.array_equal(fast.state.density, density_held)  # geometry updated to the new position
    coverage = fast.workspace.coverage
    area = coverage.fraction[coverage.particle_entries(k)].sum() * SETUP.grid.cell_volume
    assert area == pytest.approx(fast.particles.area[k], rel=1e-12)


def test_hold_cache_follows_a_moved_fixed_particle():
    """Moving the held discs between steps (and placing them again) rebuilds the cached geometry."""
    fast, general = _held_run(True), _held_run(False)
    for _ in range(5):
        _assert_same(fast, general, _step(fast), _step(general))
    first_cache = fast.workspace.constraint.hold
    for run in (fast, general):
        run.particles.position[:, 1] += 0.05 * CASE.particle_diameter
        run.place()
    for _ in range(5):
        _assert_same(fast, general, _step(fast), _step(general))
    assert fast.workspace.constraint.hold is not first_cache


def test_all_fixed_contact_shortcut_matches_the_sub_step_kernel(monkeypatch):
    """contacts.advance with every particle fixed skips the kernel; its report equals the kernel's."""
    particles = SETUP.particles.copy()
    particles.fixed[:] = True
    particles.position[SETUP.mobile_index, 1] -= 0.06 * CASE.particle_diameter  # overlapping its supports
    force = np.ones((particles.count, 2))
    torque = np.ones(particles.count)
    state_a = contacts.ContactState.empty()
    a = contacts.advance(particles, state_a, force, torque, 2e-4, CASE.contact, SETUP.grid, SETUP.forcing_boundaries)
    monkeypatch.setattr(contacts, "_every_particle_fixed", lambda particles: False)
    kernel_particles = SETUP.particles.copy()
    kernel_particles.fixed[:] = True
    kernel_particles.position[...] = particles.position
    state_b = contacts.ContactState.empty()
    b = contacts.advance(kernel_particles, state_b, force, torque, 2e-4, CASE.contact, SETUP.grid,
                         SETUP.forcing_boundaries)
    for name in ("substeps", "substep", "contact_duration", "active_contacts", "max_overlap_ratio", "rebuilds"):
        assert getattr(a, name) == getattr(b, name), name
    np.testing.assert_array_equal(a.contact_force, b.contact_force)
    np.testing.assert_array_equal(a.contact_torque, b.contact_torque)
    for name in ("first", "second", "status", "normal_force", "tangential_force", "normal", "point", "overlap"):
        assert getattr(a.contacts, name).shape == getattr(b.contacts, name).shape, name
    np.testing.assert_array_equal(particles.position, kernel_particles.position)
    assert len(state_a) == len(state_b) == 0
