"""Why the paper's eq. (15) force and the momentum-exchange force differ on a held particle (docs/method.md §8a).

For a fixed particle (v = ω = 0, one particle, so α_c = α_kc) step 8 sets u_c = (1 − α_c) u_f,c. With
a_c = A_c + V_c + ā_p,c the per-cell acceleration of the fluid step, u_f,c = u_cⁿ + Δt a_c exactly, so per
step (closed form, any state)

    F_mx − F_15 = Σ_c α_c [ρ_c u_cⁿ/Δt + (ρ_c − σ) a_c] ΔV                                     (1)

with F_mx = Σ_c α_c ρ_c ΔV u_f,c/Δt and F_15 = Σ_c α_c σ ΔV a_c. In a steady state u_cⁿ = (1 − α_c) u_f,c,
i.e. α_c u_cⁿ = (1 − α_c) Δt a_c, and (1) becomes, with ρ_c = (1 − α_c) ρ_f + α_c σ,

    F_mx − F_15 = Σ_c (1 − α_c) ρ_f ΔV a_c                                                      (2)

— the surface forces on the *fluid part* of the partially covered cells, which the rigid constraint holds
still as well, and which eq. (15) does not count. The band of partially covered cells is about one cell
wide and carries the whole velocity jump, so a_c there scales like 1/Δx and (2) is a fixed fraction of the
force, not one that vanishes with refinement. That is the measured behaviour: eq. (15) stays 10–13 % below
the control-volume balance from 10 to 40 cells per d (docs/validation.md §4), and the gap closes as σ → ∞
(ρ_c → α σ in the band).
"""

from __future__ import annotations

import numpy as np
import pytest

from mics_core.cases.fixed_cylinder import FixedCylinderCase, build
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.coupling import CouplingScheme


def _sums(ws, state, grid, particles, velocity_before, dt, fluid_density):
    """Sums of (1), (2) and of the covered cells' momentum change rate Σ_c ρ_c ΔV (u^{n+1} − uⁿ)/Δt over
    the held particle's cells, x components [N/m]."""
    c = ws.coverage
    sl = c.particle_entries(0)
    i, j = c.cell_index[sl, 0], c.cell_index[sl, 1]
    alpha = c.fraction[sl]
    g = grid.interior
    rho = g(state.density)[i, j]
    sigma = particles.density[0]
    a = ws.acceleration[0][i, j]
    u_n = velocity_before[i, j]
    dv = grid.dx * grid.dy
    closed = float(np.sum(alpha * (rho * u_n / dt + (rho - sigma) * a)) * dv)
    steady = float(np.sum((1.0 - alpha) * fluid_density * a) * dv)
    change = float(np.sum(rho * (g(state.velocity[0])[i, j] - u_n)) * dv / dt)
    return closed, steady, change


@pytest.mark.pinned
@pytest.mark.parametrize("density_ratio", [2.5, 10.0])
def test_eq15_misses_the_fluid_part_of_partially_covered_cells(density_ratio, pinned):
    """(1) holds to round-off every step; at steady state (2) accounts for the whole gap F_mx − F_15.

    Subtracting (2) from (1) leaves exactly −Σ_c ρ_c ΔV (u_c^{n+1} − u_cⁿ)/Δt, the momentum change of the
    covered cells, so (1) − (2) = −change is a second identity; "steady" is then a measured statement:
    at the end of this 15 d/U run the change is below 0.2 % of the gap. The gap as a fraction of the force is
    pinned (tests/data/pinned.json)."""
    case = FixedCylinderCase(reynolds=20, cells_per_diameter=8, upstream=4, downstream=8, height=8,
                             duration=15.0, averaging_window=2.0, density_ratio=density_ratio)
    setup = build(case)
    simulation = CoupledSimulation(setup.scene().with_changes(coupling_scheme=CouplingScheme.PAPER))
    grid, state, particles, ws = setup.grid, simulation.state, simulation.particles, simulation.workspace
    dt = setup.settings.time_step
    steps = case.steps()
    worst_closed = 0.0
    for n in range(steps):
        before = grid.interior(state.velocity[0]).copy()
        report = simulation.advance()
        gap = report.momentum_exchange_force[0, 0] - report.forces.fluid_force[0, 0]
        closed, steady, change = _sums(ws, state, grid, particles, before, dt, setup.fluid.density)
        scale = abs(report.momentum_exchange_force[0, 0])
        worst_closed = max(worst_closed, abs(gap - closed) / scale, abs(closed - steady + change) / scale)
    assert worst_closed < 1e-10  # identity (1) and (1) − (2) = −change, every step
    mx, f15 = report.momentum_exchange_force[0, 0], report.forces.fluid_force[0, 0]
    # steady: the covered cells' momentum no longer changes, so (2) is the gap
    assert abs(change) < 2e-3 * abs(gap)
    assert steady == pytest.approx(gap, rel=2e-3)
    # and it is a sizeable part of the force, smaller for a heavier held disc (ρ_c → α σ in the band)
    assert gap / mx > 0.04
    pinned.check(f"held_cylinder.re20.cells8.density_ratio{density_ratio:g}.equation_15_gap_fraction", gap / mx)
    assert f15 < mx
