"""A disc in an impulsively accelerated periodic flow: the inertial (added-mass) response of the coupling.

A fully periodic box of ``box`` × ``box`` diameters, no gravity, at rest. At t = 0 a mean pressure gradient G
[Pa/m] is switched on, so the fluid accelerates at a ≈ G/ρ_f. One disc of density σ = s ρ_f sits near the
centre, off the grid symmetry lines. Over the first step the boundary layer is far thinner than a cell
(√(ν Δt) ≪ Δx), so the response is the potential-flow one (Lamb, Hydrodynamics §92; a circular cylinder has
the added-mass coefficient C_a = 1 per unit span):

* a **free** disc accelerates at b = (1 + C_a) ρ_f a / (σ + C_a ρ_f), i.e. b/a = 2/(s + 1)
  (:func:`free_acceleration_ratio`);
* a **held** disc feels F = (1 + C_a) ρ_f V a = 2 ρ_f V a, V = π d²/4 per metre of span
  (:data:`HELD_FORCE_RATIO`).

Here a is the mean acceleration of the uncovered cells; in the periodic box the disc's own disturbance
changes it by O(V/box²), which the box size keeps below 1e-4 (measured: a 24 d box gives the first-step
ratios of a 12 d box to four digits). Results are per metre of span, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..boundary import BoundaryConditions
from ..coupled_simulation import CoupledSimulation
from ..coupling import CouplingScheme, advection_splitting_for
from ..forcing import Forcing
from ..formulas import disc_area
from ..grid import Grid
from ..parameters import FluidProperties, PressureSettings, SolverSettings, require_enums
from ..scene import Disc, Motion, Scene

ADDED_MASS_COEFFICIENT = 1.0
"""C_a of a circular cylinder in unbounded potential flow [1]."""

HELD_FORCE_RATIO = 1.0 + ADDED_MASS_COEFFICIENT
"""F / (ρ_f V a) on a held cylinder in a uniformly accelerating flow [1]."""


def free_acceleration_ratio(specific_gravity: float) -> float:
    """b/a = (1 + C_a)/(s + C_a) of a free cylinder of specific gravity s [1]."""
    return (1.0 + ADDED_MASS_COEFFICIENT) / (specific_gravity + ADDED_MASS_COEFFICIENT)


@dataclass(frozen=True)
class AcceleratedDiscCase:
    """One impulsive-start run (module docstring).

    specific_gravity : s = σ/ρ_f [1]. cells_per_diameter : d/Δx. held : the disc is fixed (else free).
    scheme : coupling order. box : box side [d]. time_step : Δt [s]. pressure_gradient : G [Pa/m].
    diameter : d [m]. fluid : FluidProperties (gravity is ignored: the box has none).
    """

    specific_gravity: float = 2.5
    cells_per_diameter: int = 16
    held: bool = False
    scheme: CouplingScheme = CouplingScheme.PAPER
    box: int = 12
    time_step: float = 2.0e-4
    pressure_gradient: float = 100.0
    diameter: float = 0.01
    fluid: FluidProperties = FluidProperties(density=1000.0, kinematic_viscosity=1.0e-6, gravity=(0.0, 0.0))

    def __post_init__(self) -> None:
        require_enums(self)


@dataclass(frozen=True)
class ImpulsiveResponse:
    """The first step of an :class:`AcceleratedDiscCase`.

    fluid_acceleration : a [m/s²], mean over the uncovered cells. disc_acceleration : b [m/s²] (0 if held).
    acceleration_ratio : b/a [1]. fluid_force_ratio, momentum_exchange_ratio : the coupled step's fluid force
    (eq. 15, or the scheme's) and the docs/method.md §8a momentum exchange along the stream, over ρ_f V a [1].
    """

    fluid_acceleration: float
    disc_acceleration: float
    acceleration_ratio: float
    fluid_force_ratio: float
    momentum_exchange_ratio: float


def build(case: AcceleratedDiscCase) -> Scene:
    """The :class:`~mics_core.scene.Scene` of ``case``: the periodic box driven by G from rest, one disc."""
    d = case.diameter
    length = case.box * d
    n = case.box * case.cells_per_diameter
    grid = Grid(n, n, length, length)
    fluid = FluidProperties(density=case.fluid.density, kinematic_viscosity=case.fluid.kinematic_viscosity,
                            gravity=(0.0, 0.0))
    centre = (0.5 * length + 0.13 * grid.dx, 0.5 * length + 0.07 * grid.dx)
    disc = Disc(centre, d, case.specific_gravity * fluid.density, Motion.FIXED if case.held else Motion.FREE)
    settings = SolverSettings(time_step=case.time_step, advection_splitting=advection_splitting_for(case.scheme),
                              pressure=PressureSettings(divergence_tolerance=1e-10 / grid.dx))
    return Scene(grid, BoundaryConditions.fully_periodic(), fluid, settings, (disc,),
                 forcing=Forcing.constant_pressure_drop(case.pressure_gradient * length), coupling_scheme=case.scheme,
                 name="accelerated disc")


def first_step(case: AcceleratedDiscCase) -> ImpulsiveResponse:
    """Run one coupled step from rest and return the :class:`ImpulsiveResponse`."""
    scene = build(case)
    simulation = CoupledSimulation(scene)
    report = simulation.advance()
    grid, particles, fluid = scene.grid, simulation.particles, scene.fluid
    d = case.diameter
    coverage = simulation.workspace.coverage
    entries = coverage.particle_entries(0)
    uncovered = np.ones(grid.shape, dtype=bool)
    uncovered[coverage.cell_index[entries, 0], coverage.cell_index[entries, 1]] = False
    a = float(grid.interior(simulation.state.velocity)[0][uncovered].mean()) / case.time_step
    b = float(particles.velocity[0, 0]) / case.time_step
    scale = fluid.density * disc_area(d) * a
    return ImpulsiveResponse(a, b, b / a, float(report.forces.fluid_force[0, 0]) / scale,
                             float(report.momentum_exchange_force[0, 0]) / scale)
