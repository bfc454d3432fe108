"""Cost of a held-grain step: the paper's case with every particle fixed, forced by the pressure drop (issue 11).

Run: ``python benchmarks/hold_phase.py [--steps 2000] [--repeats 3] [--cells-per-diameter 8] [--no-free]``
(``--steps 20000`` times a whole 20 000-step hold). Single process, single numba thread.

What is timed
    The paper's incipient-motion case (:func:`mics_core.cases.incipient_motion.build` with the default
    :class:`IncipientMotionCase` at ``--cells-per-diameter``), every particle ``fixed=True`` (the hold protocol:
    the grain held while the flow develops), the forcing boundaries (the case's ΔP from t = 0), particles
    placed with :func:`place_particles`, then ``--steps`` real :func:`mics_core.coupling.coupled_step` calls with
    the default coupling (``CouplingScheme.CONSTRAINED``). Before timing, the same set-up is stepped
    ``--warmup`` times on a throw-away state so that numba's compile/cache-load time is excluded. The timed run is
    repeated ``--repeats`` times from a fresh state; the median is quoted (min and max beside it).

    For comparison the same case with the grain *free* (the mobile disc not fixed), settled for 400 steps in
    still water first (not timed, as ``benchmarks/paper_case.py`` does) and then forced.

Printed
    ms per step, ns per cell-step, C-HSMAC outer / Bi-CGSTAB inner iterations per step, the projected time of
    20 000 steps (median per-step cost × 20 000), the maximum Courant number reached (the run loop would stop the
    run above 1) and a per-phase profile from one more run with :class:`mics_core.rigid_constraint.PhaseTimer`
    switched on (phases: advection, viscous, constraint set-up — predictor, step-n geometry, wall shear, β̃,
    initial faces —, pressure solve, force integration, DEM, end-of-step geometry update, other = the rest of
    ``coupled_step``). ``--no-fast-path`` switches the held-grain cache off
    (``ConstraintWorkspace.hold_cache = False``), for a before/after ratio within one process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from mics_core import contacts  # noqa: E402
from mics_core.cases.incipient_motion import IncipientMotionCase, build, solver_settings  # noqa: E402
from mics_core.coupling import CoupledWorkspace, coupled_step, place_particles  # noqa: E402
from mics_core.rigid_constraint import PhaseTimer  # noqa: E402
from mics_core.state import FlowState  # noqa: E402

PROJECTED_STEPS = 20_000
SETTLING_STEPS = 400


class Run:
    """One set-up of the case, ready to step: held (all fixed) or free grain."""

    def __init__(self, case: IncipientMotionCase, held: bool, fast_path: bool) -> None:
        setup = build(case)
        self.setup = setup
        self.case = case
        self.settings = solver_settings(case, setup)
        self.state = FlowState.at_rest(setup.grid, setup.fluid.density, setup.fluid.dynamic_viscosity)
        self.particles = setup.particles.copy()
        self.contact_state = contacts.ContactState.empty()
        if held:
            self.particles.fixed[:] = True
        self.workspace = CoupledWorkspace(setup.grid, setup.forcing_boundaries, self.particles)
        if hasattr(self.workspace.constraint, "hold_cache"):
            self.workspace.constraint.hold_cache = fast_path
        place_particles(self.state, self.particles, setup.fluid, self.workspace)
        if not held:
            self.steps(SETTLING_STEPS, setup.settling_boundaries)

    def steps(self, count: int, boundaries=None) -> dict:
        s = self.setup
        boundaries = s.forcing_boundaries if boundaries is None else boundaries
        outer = inner = solves = 0
        courant = 0.0
        finite = True
        for _ in range(count):
            report = coupled_step(self.state, self.particles, self.contact_state, s.grid, boundaries, s.fluid,
                                  self.settings, self.case.contact, self.workspace)
            outer += report.fluid.outer_iterations
            inner += report.fluid.inner_iterations
            solves += report.constraint.iterations
            courant = max(courant, report.fluid.max_courant)
            finite = finite and report.fluid.finite
        return dict(outer=outer / count, inner=inner / count, solves=solves / count, courant=courant, finite=finite)


def measure(case: IncipientMotionCase, held: bool, steps: int, repeats: int, warmup: int, fast_path: bool) -> dict:
    """Median wall time of ``steps`` coupled steps over ``repeats`` fresh runs, and a per-phase profile."""
    Run(case, held, fast_path).steps(warmup)  # numba compile / cache load, not timed
    walls = []
    counts = None
    for _ in range(repeats):
        run = Run(case, held, fast_path)
        start = time.perf_counter()
        counts = run.steps(steps)
        walls.append(time.perf_counter() - start)
    run = Run(case, held, fast_path)
    timer = PhaseTimer()
    run.workspace.constraint.timer = timer
    start = time.perf_counter()
    run.steps(steps)
    profiled = time.perf_counter() - start
    phases = dict(timer.totals)
    phases["other"] += max(profiled - sum(timer.totals.values()), 0.0)  # coupled_step outside the constrained step
    cells = run.setup.grid.cells
    median = statistics.median(walls)
    return dict(walls=walls, median=median, per_step=median / steps, per_cell_step=median / (steps * cells),
                cells=cells, phases=phases, profiled=profiled, steps=steps, **counts)


def report(label: str, m: dict) -> None:
    steps = m["steps"]
    print(f"[{label}] {steps} steps on {m['cells']} cells, {len(m['walls'])} runs: median {m['median']:.3f} s "
          f"(min {min(m['walls']):.3f}, max {max(m['walls']):.3f}) = {1e3 * m['per_step']:.3f} ms/step, "
          f"{1e9 * m['per_cell_step']:.0f} ns/cell-step")
    print(f"[{label}] per step: {m['solves']:.2f} constraint solves, {m['outer']:.2f} C-HSMAC outer / "
          f"{m['inner']:.2f} Bi-CGSTAB inner iterations; max Courant {m['courant']:.3f}"
          f"{'' if m['finite'] else ', NON-FINITE values reached'}"
          f"{' (above 1: the run loop would have stopped)' if m['courant'] > 1.0 else ''}")
    print(f"[{label}] projected {PROJECTED_STEPS} steps: {m['per_step'] * PROJECTED_STEPS:.1f} s")
    total = m["profiled"]
    print(f"[{label}] per-phase profile (one more run, timer on: {1e3 * total / steps:.3f} ms/step)")
    print(f"    {'phase':<18} {'ms/step':>9} {'share':>7}")
    for name, seconds in m["phases"].items():
        print(f"    {name:<18} {1e3 * seconds / steps:9.4f} {100 * seconds / total:6.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells-per-diameter", type=int, default=8)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--no-free", action="store_true", help="skip the free-grain comparison")
    parser.add_argument("--no-fast-path", action="store_true", help="switch the held-grain cache off")
    args = parser.parse_args()
    case = IncipientMotionCase(cells_per_diameter=args.cells_per_diameter)
    fast = not args.no_fast_path
    held = measure(case, True, args.steps, args.repeats, args.warmup, fast)
    report("held", held)
    if not args.no_free:
        free = measure(case, False, args.steps, args.repeats, args.warmup, fast)
        report("free", free)
        print(f"ratio held / free per step: {held['per_step'] / free['per_step']:.3f}")


if __name__ == "__main__":
    main()
