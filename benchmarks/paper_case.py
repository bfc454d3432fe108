"""Wall time of the paper's incipient-motion case and where it goes (issue: ≤ 2 s for 2000 forcing steps).

Run: ``python benchmarks/paper_case.py [--cells-per-diameter 8] [--steps 2000]`` (numba cache warm:
the first call of a fresh install compiles; run twice). Single process, single thread.

1. ``run()`` end to end (settling + forcing, stopping after release as the case does).
2. A profile of 2000 forcing steps after settling, **without** the early stop, split into the
   phases of the coupled step: fluid predictor (QSI, viscous, faces), C-HSMAC projection, PG
   correction, eq. (15) forces, DEM sub-cycling, geometry + rigid averaging, and the per-step
   diagnostics of the run loop.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from mics_core import contacts, particles as particle_module, pressure  # noqa: E402
from mics_core import diagnostics as diag  # noqa: E402
from mics_core.cases.incipient_motion import IncipientMotionCase, build, run, solver_settings  # noqa: E402
from mics_core.coupling import CoupledWorkspace, coupled_step, place_particles  # noqa: E402
from mics_core.parameters import GravityPlacement  # noqa: E402
from mics_core.state import FlowState  # noqa: E402
from mics_core.step import correct, predict  # noqa: E402


def profile(case: IncipientMotionCase, steps: int) -> dict[str, float]:
    setup = build(case)
    settings = solver_settings(case, setup)
    grid, fluid, dt = setup.grid, setup.fluid, settings.time_step
    state = FlowState.at_rest(grid, fluid.density, fluid.dynamic_viscosity)
    parts = setup.particles.copy()
    ws = CoupledWorkspace(grid, setup.settling_boundaries, parts)
    place_particles(state, parts, fluid, ws)
    cstate = contacts.ContactState.empty()
    for _ in range(400):  # settle (not timed)
        coupled_step(state, parts, cstate, grid, setup.settling_boundaries, fluid, settings, case.contact, ws)
    bcs = setup.forcing_boundaries
    ws.fluid.update(bcs)
    m = setup.mobile_index
    clock = {k: 0.0 for k in ("predict", "project", "correct", "forces", "contacts", "geometry", "diagnostics")}
    t = time.perf_counter
    for _ in range(steps):
        t0 = t()
        predict(state, grid, bcs, fluid, settings, ws.fluid)
        t1 = t()
        pressure.project(state.face_velocity, state.pressure, ws.fluid.beta, grid, bcs, dt, settings.pressure)
        t2 = t()
        correct(state, grid, bcs, settings, ws.fluid)
        state.time += dt
        state.step += 1
        t3 = t()
        np.add(ws.fluid.advection, ws.fluid.viscous, out=ws.acceleration)
        ws.acceleration += ws.fluid.pressure_acceleration
        force, torque = particle_module.fluid_force(ws.coverage, parts, ws.acceleration)
        body = particle_module.submerged_weight(parts, fluid.density, fluid.gravity)
        t4 = t()
        contacts.advance(parts, cstate, force + body, torque, dt, case.contact, grid, bcs)
        t5 = t()
        place_particles(state, parts, fluid, ws)
        t6 = t()
        diag.reference_velocity(state.velocity, grid, parts.position[m], case.particle_diameter)
        diag.domain_momentum_x(state.velocity, state.density, grid)
        t7 = t()
        for key, a, b in (("predict", t0, t1), ("project", t1, t2), ("correct", t2, t3), ("forces", t3, t4),
                          ("contacts", t4, t5), ("geometry", t5, t6), ("diagnostics", t6, t7)):
            clock[key] += b - a
    return clock


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells-per-diameter", type=int, default=8)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    case = IncipientMotionCase(cells_per_diameter=args.cells_per_diameter, forcing_steps=args.steps)
    run(dataclasses.replace(case, forcing_steps=5))  # warm-up: load the numba cache
    setup = build(case)
    cells = setup.grid.cells
    for placement in GravityPlacement:
        c = dataclasses.replace(case, gravity_placement=placement)
        t0 = time.perf_counter()
        result = run(c)
        wall = time.perf_counter() - t0
        forcing = len(result.time_series["time"]) - 1
        print(f"run() [{placement.value}]: {wall:.2f} s wall for {result.settling.steps} settling + {forcing} forcing steps "
              f"({1e3 * wall / (result.settling.steps + forcing):.3f} ms/step) on {setup.grid.nx}x{setup.grid.ny} cells")
    clock = profile(case, args.steps)
    total = sum(clock.values())
    print(f"\nprofile of {args.steps} forcing steps (no early stop): {total:.2f} s, "
          f"{1e3 * total / args.steps:.3f} ms/step, {1e9 * total / (args.steps * cells):.0f} ns/cell-step")
    for key, value in clock.items():
        print(f"  {key:<12s} {1e3 * value / args.steps:7.3f} ms/step  {100 * value / total:5.1f} %")


if __name__ == "__main__":
    main()
