"""Cost of a held-grain step: the paper's case with every particle fixed, forced by the pressure drop (issue 11).

Run: ``python benchmarks/hold_phase.py [--steps 2000] [--repeats 3] [--cells-per-diameter 8] [--no-free]
[--held-pressure-solve both|direct|iterative] [--wave-amplitude A [--wave-period T]]`` (``--steps 20000`` times a whole
20 000-step hold; ``--wave-amplitude`` forces with the wave of hold_oscillatory, ΔP changing every step). Single
process, single numba thread.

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

    The held grain is timed with each ``--held-pressure-solve`` (``CouplingSettings.held_pressure_solve``: DIRECT,
    the default — a sparse LU of the fixed operator —, and ITERATIVE — C-HSMAC with Bi-CGSTAB, the general step's
    solve), ``both`` (default) printing the ratio DIRECT / ITERATIVE per step. The free grain never takes the fast
    path; it runs once, with the default settings.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


from mics_core.cases.incipient_motion import (ForcingProtocol, ForcingSettings, IncipientMotionCase, build,  # noqa: E402
                                              forcing_schedule, scene)
from mics_core.coupled_simulation import CoupledSimulation  # noqa: E402
from mics_core.rigid_constraint import CouplingSettings, HeldPressureSolve, PhaseTimer  # noqa: E402
from mics_core.scene import Motion  # noqa: E402
from mics_core.simulation import SimulationDiverged  # noqa: E402

PROJECTED_STEPS = 20_000
SETTLING_STEPS = 400


class Run:
    """One simulation of the case, ready to step: held (all fixed, forced from rest) or free grain (settled, then
    forced). Steps through the one coupled run loop, guards included."""

    def __init__(self, case: IncipientMotionCase, held: bool, fast_path: bool,
                 solve: HeldPressureSolve = HeldPressureSolve.DIRECT) -> None:
        setup = build(case)
        self.setup = setup
        definition = scene(case, setup)
        definition = definition.with_changes(coupling=dataclasses.replace(definition.coupling or CouplingSettings(),
                                                                          held_pressure_solve=solve))
        forcing = forcing_schedule(case, setup)  # the case's ΔP, or its wave (--wave-amplitude)
        if held:
            definition = definition.with_changes(
                particles=tuple(dataclasses.replace(d, motion=Motion.FIXED) for d in definition.particles), forcing=forcing)
        self.simulation = CoupledSimulation(definition)
        self.workspace = self.simulation.workspace
        self.workspace.constraint.hold_cache = fast_path
        if not held:
            self.simulation.run(steps=SETTLING_STEPS, phase="settling")
            self.simulation.forcing = forcing
        self.counts = dict(outer=0, inner=0, solves=0, courant=0.0, finite=True)
        self.simulation.add_observer(self._count)

    def _count(self, simulation, report) -> None:
        c = self.counts
        c["outer"] += report.fluid.outer_iterations
        c["inner"] += report.fluid.inner_iterations
        c["solves"] += report.constraint.iterations
        c["courant"] = max(c["courant"], report.fluid.max_courant)
        c["finite"] = c["finite"] and report.fluid.finite

    def steps(self, count: int) -> dict:
        """``count`` guarded steps (fewer if a guard stops the run: ``stopped`` then holds its message)."""
        self.counts.update(outer=0, inner=0, solves=0, courant=0.0, finite=True)
        start = self.simulation.state.step
        stopped = None
        try:
            self.simulation.run(steps=count, phase="forcing")
        except SimulationDiverged as error:
            stopped = str(error)
        done = max(1, self.simulation.state.step - start)
        c = self.counts
        return dict(outer=c["outer"] / done, inner=c["inner"] / done, solves=c["solves"] / done, courant=c["courant"],
                    finite=c["finite"], completed=done, stopped=stopped)


def measure(case: IncipientMotionCase, held: bool, steps: int, repeats: int, warmup: int, fast_path: bool,
            solves: tuple = (HeldPressureSolve.DIRECT,)) -> dict:
    """Median wall time of ``steps`` coupled steps over ``repeats`` fresh runs per held pressure solve (the repeats
    of the solves interleaved, so that the machine's load affects them alike), and a per-phase profile of each.

    Returns {solve: result dict}.
    """
    for solve in solves:
        Run(case, held, fast_path, solve).steps(warmup)  # numba compile / cache load, not timed
    walls = {solve: [] for solve in solves}
    counts = {}
    for _ in range(repeats):
        for solve in solves:
            run = Run(case, held, fast_path, solve)
            start = time.perf_counter()
            counts[solve] = run.steps(steps)
            walls[solve].append(time.perf_counter() - start)
    results = {}
    for solve in solves:
        run = Run(case, held, fast_path, solve)
        timer = PhaseTimer()
        run.workspace.constraint.timer = timer
        start = time.perf_counter()
        run.steps(steps)
        profiled = time.perf_counter() - start
        phases = dict(timer.totals)
        phases["other"] += max(profiled - sum(timer.totals.values()), 0.0)  # coupled_step outside the constrained step
        cells = run.setup.grid.cells
        median = statistics.median(walls[solve])
        done = counts[solve]["completed"]
        results[solve] = dict(walls=walls[solve], median=median, per_step=median / done,
                              per_cell_step=median / (done * cells), cells=cells, phases=phases, profiled=profiled,
                              steps=done, **counts[solve])
    return results


def report(label: str, m: dict) -> None:
    steps = m["steps"]
    print(f"[{label}] {steps} steps on {m['cells']} cells, {len(m['walls'])} runs: median {m['median']:.3f} s "
          f"(min {min(m['walls']):.3f}, max {max(m['walls']):.3f}) = {1e3 * m['per_step']:.3f} ms/step, "
          f"{1e9 * m['per_cell_step']:.0f} ns/cell-step")
    print(f"[{label}] per step: {m['solves']:.2f} constraint solves, {m['outer']:.2f} C-HSMAC outer / "
          f"{m['inner']:.2f} Bi-CGSTAB inner iterations; max Courant {m['courant']:.3f}"
          f"{'' if m['finite'] else ', NON-FINITE values reached'}"
          f"{' (above 1)' if m['courant'] > 1.0 else ''}")
    if m.get("stopped"):
        print(f"[{label}] the run loop's guard stopped the run after {m['completed']} steps: {m['stopped']}")
    print(f"[{label}] projected {PROJECTED_STEPS} steps: {m['per_step'] * PROJECTED_STEPS:.1f} s")
    total = m["profiled"]
    print(f"[{label}] per-phase profile (one more run, timer on: {1e3 * total / steps:.3f} ms/step)")
    print(f"    {'phase':<18} {'ms/step':>9} {'share':>7}")
    for name, seconds in m["phases"].items():
        print(f"    {name:<18} {1e3 * seconds / steps:9.4f} {100 * seconds / total:6.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells-per-diameter", type=int, default=8)
    parser.add_argument("--kinematic-viscosity", type=float, default=None,
                        help="ν [m²/s] of the fluid (default the paper's water); e.g. 1e-3 for the main job's first grain, "
                             "whose hold becomes steady (Δt then viscosity-limited: time_step null)")
    parser.add_argument("--pressure-drop-ratio", type=float, default=None, help="r = ΔP/(ρ_s g d) (default the paper's 1.02)")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--no-free", action="store_true", help="skip the free-grain comparison")
    parser.add_argument("--no-fast-path", action="store_true", help="switch the held-grain cache off")
    parser.add_argument("--held-pressure-solve", choices=("both", "direct", "iterative"), default="both",
                        help="pressure solve of the held fast path (both: time each and print the ratio)")
    parser.add_argument("--wave-amplitude", type=float, default=None,
                        help="force with the wave ΔP = ρ_s g d [r + a sin(2π t/T)] of hold_oscillatory instead (a [1])")
    parser.add_argument("--wave-period", type=float, default=20.0, help="T of --wave-amplitude [√(d/g)]")
    args = parser.parse_args()
    case = IncipientMotionCase(cells_per_diameter=args.cells_per_diameter)
    if args.kinematic_viscosity is not None:
        case = dataclasses.replace(case, kinematic_viscosity=args.kinematic_viscosity, time_step=None)
    if args.pressure_drop_ratio is not None:
        case = dataclasses.replace(case, pressure_drop_ratio=args.pressure_drop_ratio)
    if args.wave_amplitude is not None:
        case = dataclasses.replace(case, forcing=ForcingSettings(protocol=ForcingProtocol.HOLD_OSCILLATORY,
                                                                 oscillation_amplitude=args.wave_amplitude,
                                                                 oscillation_period=args.wave_period))
    fast = not args.no_fast_path
    chosen = ((HeldPressureSolve.ITERATIVE, HeldPressureSolve.DIRECT) if args.held_pressure_solve == "both"
              else (HeldPressureSolve(args.held_pressure_solve),))
    timed = measure(case, True, args.steps, args.repeats, args.warmup, fast, chosen)
    for solve in chosen:
        report(f"held, {solve.value}", timed[solve])
    held = timed[chosen[-1]]
    if len(timed) == 2:
        before, after = timed[HeldPressureSolve.ITERATIVE], timed[HeldPressureSolve.DIRECT]
        print(f"ratio held direct / iterative per step: {after['per_step'] / before['per_step']:.3f} "
              f"(projected {PROJECTED_STEPS} steps: {before['per_step'] * PROJECTED_STEPS:.1f} s → "
              f"{after['per_step'] * PROJECTED_STEPS:.1f} s)")
    if not args.no_free:
        free = measure(case, False, args.steps, args.repeats, args.warmup, fast)[HeldPressureSolve.DIRECT]
        report("free", free)
        print(f"ratio held / free per step: {held['per_step'] / free['per_step']:.3f}")


if __name__ == "__main__":
    main()
