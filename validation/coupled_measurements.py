"""Coupled-step measurements reported in docs/validation.md §4 (resting disc, neutrally buoyant disc).

    python validation/coupled_measurements.py            # prints the markdown tables (≈ 2 min)

Resting disc: the paper's pocket geometry (6 fixed bed discs, mobile disc s = 2.5 in the pocket
between the 3rd and 4th), periodic x, no-slip floor, free-slip lid, still water, 8 cells per d. The
mobile disc starts at its static equilibrium (overlap δ = F_G/(√3 k_n) on each of its two 30° contacts,
i.e. 2 F_G/(3 k_n) below the touching position) with the fluid at rest, so every velocity that appears
is spurious. After ``settle`` steps the disc is held by nothing but its contacts for ``hold`` steps, over
which we measure the centre drift, the time-averaged eq. (15) fluid force, contact force and body force
(in F_G), and the spurious speed max and RMS over the grid (in √(g d)), for both gravity placements and
three Δt.

Neutrally buoyant disc: fully periodic 6 d × 6 d box, 8 cells per d, uniform u = U, disc σ = ρ_f;
(a) the disc starts moving with the flow (v = U): it must keep v = U; (b) it starts at rest: total
momentum is conserved, so the disc and the fluid must reach the common velocity U (1 − φ) with
φ = (π d²/4)/(L_x L_y) the solid area fraction (the mixture momentum of the imposed initial state).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from mics_core.boundary import BoundaryConditions
from mics_core.cases.incipient_motion import IncipientMotionCase, build
from mics_core.cases.incipient_motion import scene as incipient_scene
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.coupling import CouplingScheme
from mics_core.grid import Grid
from mics_core.parameters import ContactParameters, FluidProperties, GravityPlacement, SolverSettings
from mics_core.rigid_constraint import CouplingSettings
from mics_core.scene import Disc, Scene, UniformFlow


def resting_disc(placement: GravityPlacement, time_step: float = 2e-4, cells: int = 8, settle_time: float = 0.04,
                 hold_steps: int = 1000, scheme: CouplingScheme = CouplingScheme.PAPER,
                 coupling: CouplingSettings | None = None) -> dict:
    """Measure the resting disc (module docstring). Forces in F_G, speeds in √(g d), drift in d. ``coupling``: the
    constrained coupling's settings (None: its defaults)."""
    contact = ContactParameters()
    probe = IncipientMotionCase(cells_per_diameter=cells)
    weight = (probe.specific_gravity - 1) * probe.fluid_density * probe.gravity * math.pi * probe.particle_diameter**2 / 4
    gap = -2.0 * weight / (3.0 * contact.normal_stiffness) / probe.particle_diameter
    case = IncipientMotionCase(cells_per_diameter=cells, initial_gap=gap, coupling_scheme=scheme,
                               gravity_placement=placement, time_step=time_step)
    s = build(case)
    settings = SolverSettings(time_step=time_step, gravity_placement=placement)
    simulation = CoupledSimulation(incipient_scene(case, s).with_changes(settings=settings, contact=contact,
                                                                         coupling=coupling))
    flow, p = simulation.state, simulation.particles
    m = s.mobile_index
    d = p.diameter[m]
    vs = math.sqrt(probe.gravity * d)
    fg = s.submerged_weight
    simulation.run(steps=int(round(settle_time / time_step)))
    x0 = p.position[m].copy()
    fluid, contact_force, body, umax, urms = [], [], [], 0.0, []
    for _ in range(hold_steps):
        r = simulation.advance()
        fluid.append(r.forces.fluid_force[m])
        contact_force.append(r.forces.contact_force[m])
        body.append(r.forces.body_force[m])
        speed = np.sqrt((s.grid.interior(flow.velocity) ** 2).sum(axis=0))
        umax = max(umax, float(speed.max()))
        urms.append(float(np.sqrt((speed**2).mean())))
    return dict(placement=placement.value, scheme=scheme.value, time_step=time_step, cells=cells,
                drift=float(np.linalg.norm(p.position[m] - x0) / d),
                fluid=np.mean(fluid, axis=0) / fg, contact=np.mean(contact_force, axis=0) / fg,
                body=np.mean(body, axis=0) / fg, max_speed=umax / vs, rms_speed=float(np.mean(urms)) / vs,
                final_rms_speed=urms[-1] / vs, particle_speed=float(np.linalg.norm(p.velocity[m])) / vs)


def neutral_disc(start_with_flow: bool, steps: int = 2000, cells: int = 8, speed: float = 1e-3, box: int = 6,
                 scheme: CouplingScheme = CouplingScheme.PAPER) -> dict:
    """Neutrally buoyant disc in uniform periodic flow (module docstring), box × box diameters.
    Velocities in U."""
    d = 0.01
    n = box * cells
    grid = Grid(n, n, box * d, box * d)
    fluid = FluidProperties(gravity=(0.0, 0.0))
    h = d / cells
    dt = min(0.3 * h / speed, 0.1 * h * h / fluid.kinematic_viscosity)
    disc = Disc(((box / 2 - 0.7) * d, (box / 2 + 0.1) * d), d, fluid.density,
                velocity=(speed if start_with_flow else 0.0, 0.0))
    simulation = CoupledSimulation(Scene(grid, BoundaryConditions.fully_periodic(), fluid, SolverSettings(time_step=dt),
                                         (disc,), initial_flow=UniformFlow((speed, 0.0)), coupling_scheme=scheme,
                                         name="neutral disc"))
    flow, p = simulation.state, simulation.particles
    momentum0 = float((grid.interior(flow.density) * grid.interior(flow.velocity[0])).sum() * grid.cell_volume)
    simulation.run(steps=steps)
    phi = math.pi * d * d / 4 / (grid.length_x * grid.length_y)
    momentum = float((grid.interior(flow.density) * grid.interior(flow.velocity[0])).sum() * grid.cell_volume)
    u = grid.interior(flow.velocity)
    return dict(start_with_flow=start_with_flow, steps=steps, time_convective=steps * dt * speed / d,
                particle_velocity=p.velocity[0] / speed, expected=1.0 if start_with_flow else 1.0 - phi,
                fluid_mean=float(u[0].mean()) / speed, fluid_spread=float(u[0].max() - u[0].min()) / speed,
                momentum_change=momentum / momentum0 - 1.0)


def main() -> int:
    print("| placement | Δt [s] | drift [d] | F_fluid,y [F_G] | F_contact,y [F_G] | F_body,y [F_G] | max |u| [√(gd)] | "
          "RMS |u| [√(gd)] (mean / final) |")
    print("|---|---|---|---|---|---|---|---|")
    for placement in (GravityPlacement.PARTICLE_EQUATION, GravityPlacement.GRID):
        for dt in (2e-4, 1e-4, 5e-5):
            r = resting_disc(placement, dt)
            print(f"| {r['placement']} | {dt:g} | {r['drift']:.2e} | {r['fluid'][1]:+.4g} | {r['contact'][1]:.5g} | "
                  f"{r['body'][1]:.4g} | {r['max_speed']:.3g} | {r['rms_speed']:.3g} / {r['final_rms_speed']:.3g} |", flush=True)
    print()
    print("| start | box [d] | steps | t U/d | v/U (disc) | expected | mean u/U | u spread/U | momentum change |")
    print("|---|---|---|---|---|---|---|---|---|")
    for start, box, steps in ((True, 6, 2000), (False, 6, 4000), (False, 4, 2500)):
        r = neutral_disc(start, steps=steps, box=box)
        print(f"| {'with the flow' if start else 'at rest'} | {box} | {r['steps']} | {r['time_convective']:.3g} | "
              f"{r['particle_velocity'][0]:.5f}, {r['particle_velocity'][1]:+.1e} | {r['expected']:.5f} | "
              f"{r['fluid_mean']:.5f} | {r['fluid_spread']:.2e} | {r['momentum_change']:+.2e} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
