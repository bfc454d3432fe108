"""Every case builder's default time step is stable at two resolutions.

``check_initial`` (viscous bound, Courant number, finite values) passes for each builder at a coarse and a fine
grid, and the fluid cases then run 300 guarded steps — the viscous and QSI limits interact (docs/method.md §3,
"Viscous stability"), so the start-up guard alone cannot tell. (Before the cavity's default diffusion number was
lowered from 0.15 to 0.1, ``cavity(64, reynolds=100)`` exceeded the Courant limit at step 196 with its own default Δt, measured.) The coupled
builders run 20 guarded coupled steps: enough to catch an initial-state or first-projection problem, not a
validation of the case.
"""

from __future__ import annotations

import pytest

from mics_core.cases import accelerated_disc, fixed_cylinder, incipient_motion, settling_disc
from mics_core.cases.cavity import cavity
from mics_core.cases.channel import inlet_channel, periodic_channel
from mics_core.cases.taylor_green import taylor_green
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.simulation import check_initial

FLUID_BUILDERS = {
    "cavity": lambda n: cavity(n, reynolds=100.0),
    "taylor_green": lambda n: taylor_green(n),
    "periodic_channel": lambda n: periodic_channel(ny=n),
    "inlet_channel": lambda n: inlet_channel(nx=4 * n, ny=n),
}


@pytest.mark.parametrize("n", [32, 64])
@pytest.mark.parametrize("name", sorted(FLUID_BUILDERS))
def test_fluid_builder_default_time_step_is_stable(name, n):
    case = FLUID_BUILDERS[name](n)
    check_initial(case.state, case.grid, case.settings, name)
    case.simulation().run(steps=300)  # guarded: raises SimulationDiverged on a blow-up


COUPLED_SCENES = {
    "incipient_motion": lambda cells: incipient_motion.scene(incipient_motion.IncipientMotionCase(cells_per_diameter=cells)),
    "fixed_cylinder": lambda cells: fixed_cylinder.build(fixed_cylinder.FixedCylinderCase(
        reynolds=20, cells_per_diameter=cells, upstream=4, downstream=8, height=8)).scene(),
    "walled_channel": lambda cells: fixed_cylinder.build(fixed_cylinder.FixedCylinderCase(
        reynolds=20, cells_per_diameter=cells, walls=fixed_cylinder.ChannelWalls.NO_SLIP)).scene(),
    "settling_disc": lambda cells: settling_disc.build(settling_disc.SettlingDiscCase(cells_per_diameter=cells)),
    "accelerated_disc": lambda cells: accelerated_disc.build(accelerated_disc.AcceleratedDiscCase(cells_per_diameter=cells)),
}


@pytest.mark.parametrize("cells", [8, 16])
@pytest.mark.parametrize("name", sorted(COUPLED_SCENES))
def test_coupled_builder_default_time_step_is_stable(name, cells):
    simulation = CoupledSimulation(COUPLED_SCENES[name](cells))  # check_initial on construction
    simulation.run(steps=20)
