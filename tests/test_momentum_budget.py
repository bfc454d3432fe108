"""The momentum of the bed-stress budget τ_b = (ΔP H − dP_x/dt)/L (docs/method.md §8) in the coupling's own terms.

Under the constrained coupling a partly covered cell holds the fluid's part and the body's part of its velocity side by
side, so the budget's momentum is ρ_f Σ (u − α R) ΔV + Σ m u (:func:`mics_core.cases.incipient_motion.case_momentum_x`).
Σ ρ u ΔV, used before, counted the fluid of those cells at the mixture density: the budget then depended on the density
of fixed discs, which the flow does not, and the paper's case's θ at C1 read 0.3412 instead of 0.3489 (−2.2 %).
"""

from __future__ import annotations

import numpy as np
import pytest

from mics_core.boundary import BoundaryConditions, Side
from mics_core.cases.incipient_diagnostics import domain_momentum_x
from mics_core.cases.incipient_motion import case_momentum_x
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.forcing import Forcing
from mics_core.grid import Grid
from mics_core.parameters import FluidProperties, SolverSettings
from mics_core.particles import mixture_momentum
from mics_core.scene import Disc, Scene


def _channel(discs, steps=60):
    """A periodic channel (no-slip floor, free-slip lid) driven by a mean pressure drop, Δx = 1 mm."""
    grid = Grid(24, 16, 0.024, 0.016)
    sides = BoundaryConditions(Side.periodic(), Side.periodic(), Side.no_slip(), Side.free_slip())
    scene = Scene(grid, sides, FluidProperties(kinematic_viscosity=1e-5, gravity=(0.0, 0.0)),
                  SolverSettings(time_step=2e-3), tuple(discs), forcing=Forcing.constant_pressure_drop(0.5),
                  name="channel")
    simulation = CoupledSimulation(scene)
    simulation.run(steps=steps)
    return simulation


def test_the_budget_momentum_does_not_depend_on_a_fixed_discs_density():
    light, heavy = (_channel([Disc((0.012, 0.008), 0.0061, density, "fixed")]) for density in (2500.0, 10000.0))
    np.testing.assert_allclose(light.state.velocity, heavy.state.velocity, rtol=0, atol=1e-12)
    momentum = case_momentum_x(light)
    assert momentum > 0 and case_momentum_x(heavy) == pytest.approx(momentum, rel=1e-10)
    # with every particle at rest it is computed as ρ_f Σ u ΔV: the same as the general formula
    general = mixture_momentum(light.workspace.coverage, light.particles, light.state.velocity, light.fluid.density)
    assert momentum == pytest.approx(float(general[0]), rel=1e-12)
    # the one-fluid sum, which counted the disc's density in its partly covered cells, does not
    old_light = domain_momentum_x(light.state.velocity, light.state.density, light.grid)
    old_heavy = domain_momentum_x(heavy.state.velocity, heavy.state.density, heavy.grid)
    assert old_heavy / old_light - 1 > 1e-3


def test_the_budget_momentum_of_a_moving_disc_is_the_mixture_momentum():
    simulation = _channel([Disc((0.012, 0.008), 0.0061, 1500.0)], steps=30)
    assert np.abs(simulation.particles.velocity).max() > 1e-4
    expected = mixture_momentum(simulation.workspace.coverage, simulation.particles, simulation.state.velocity,
                                simulation.fluid.density)[0]
    assert case_momentum_x(simulation) == pytest.approx(float(expected), rel=1e-12)


def test_the_paper_coupling_keeps_the_one_fluid_momentum():
    """With a fixed disc of σ ≠ ρ_f, where the two sums differ (first test)."""
    disc = Disc((0.012, 0.008), 0.0061, 2500.0, "fixed")
    simulation = CoupledSimulation(_channel([disc], steps=1).scene.with_changes(coupling_scheme="paper"))
    simulation.run(steps=20)
    one_fluid = domain_momentum_x(simulation.state.velocity, simulation.state.density, simulation.grid)
    assert case_momentum_x(simulation) == one_fluid
    fluid_only = simulation.fluid.density * simulation.grid.interior(simulation.state.velocity[0]).sum() \
        * simulation.grid.cell_volume
    assert abs(one_fluid / fluid_only - 1) > 1e-3
