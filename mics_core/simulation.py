"""The fluid run loop: time control, observers and guards around :func:`mics_core.step.step`.

docs/method.md §3 ("Time step and guards": after every step the Courant number, finite velocity and pressure and the
C-HSMAC convergence are checked, and a violation stops the run naming the step, the time and the limit). The loop owns everything that is not
physics: how many steps, when to stop, what to record (observers), and the guards:

* Courant number of u^{n+1} above ``SolverSettings.courant_limit``  → :class:`CourantLimitExceeded`
* a non-finite velocity or pressure                                 → :class:`NonFiniteState`
* a C-HSMAC projection that did not reach D₀                         → :class:`PressureNotConverged`
* before the first step, a viscous number above ``SolverSettings.viscous_limit`` → :class:`ViscousLimitExceeded`
  (:func:`check_initial`, also used by the coupled run loops)
* with ``AdvectionRate.RICHARDSON``, max|u|² Δt/ν_f above ``SolverSettings.advective_viscous_limit``
                                                                     → :class:`AdvectiveViscousLimitExceeded`

all subclasses of :class:`SimulationDiverged` (a ``RuntimeError``), raised by :func:`check_step`
(reusable by other run loops, e.g. the coupled particle runs). The state is left as the failing step
produced it, for inspection.

Time-varying boundary data: assign ``simulation.boundaries`` (a new
:class:`~mics_core.boundary.BoundaryConditions`, e.g. ``bcs.with_pressure_drop(dp)``) between steps,
directly or from an observer; the next step uses it.
"""

from __future__ import annotations

from typing import Callable, Iterable

from .boundary import BoundaryConditions
from .diagnostics_fluid import advective_viscous_number, courant_and_finite, viscous_number
from .grid import Grid
from .parameters import AdvectionRate, FluidProperties, SolverSettings
from .state import FlowState
from .step import FluidWorkspace, StepReport, step

Observer = Callable[["Simulation", StepReport], None]
"""Called after every step with the simulation (state at ``sim.state``) and the step's report."""


class SimulationDiverged(RuntimeError):
    """The run was stopped by a guard. ``report`` holds the failing step's report (None before step 1)."""

    def __init__(self, message: str, report: StepReport | None = None) -> None:
        super().__init__(message)
        self.report = report


class CourantLimitExceeded(SimulationDiverged):
    """max |u_a| Δt/Δx_a exceeded the limit."""


class ViscousLimitExceeded(SimulationDiverged):
    """The viscous stability number (:func:`mics_core.diagnostics_fluid.viscous_number`) exceeded the limit."""


class AdvectiveViscousLimitExceeded(SimulationDiverged):
    """max|u|² Δt/ν_f exceeded ``SolverSettings.advective_viscous_limit`` (``AdvectionRate.RICHARDSON`` only)."""


def check_advective_viscous(state: FlowState, grid: Grid, settings: SolverSettings, kinematic_viscosity: float,
                            report: StepReport, context: str = "") -> None:
    """The guard :func:`check_step` cannot apply (a report carries no speed), after the step of ``report``: with
    ``AdvectionRate.RICHARDSON``, raise :class:`AdvectiveViscousLimitExceeded` if Ψ = max|u|² Δt/ν_f
    (:func:`mics_core.diagnostics_fluid.advective_viscous_number`, ``kinematic_viscosity`` ν_f [m²/s] the fluid's)
    exceeds ``settings.advective_viscous_limit``; nothing otherwise. ``context`` as for :func:`check_step`."""
    if settings.advection_rate is AdvectionRate.RICHARDSON:  # the only rate with this limit
        _check_advective_viscous(state, grid, settings, kinematic_viscosity, step_where(report, context), report)


def step_where(report: StepReport, context: str) -> str:
    """The place a guard message names: the context, the step and the time of ``report``."""
    return f"{context + ': ' if context else ''}step {report.step}, t = {report.time:.6g} s"


def _check_advective_viscous(state: FlowState, grid: Grid, settings: SolverSettings, kinematic_viscosity: float,
                             where: str, report: StepReport | None) -> None:
    """The Richardson rate's guard (its callers test ``settings.advection_rate`` first: only that rate has it)."""
    number = advective_viscous_number(state.velocity, grid, settings.time_step, kinematic_viscosity)
    if number > settings.advective_viscous_limit:
        raise AdvectiveViscousLimitExceeded(
            f"{where}: max|u|² Δt/ν = {number:.4g} exceeds the limit {settings.advective_viscous_limit:.4g} of the "
            f"Richardson advection rate (Δt = {settings.time_step:.4g} s): advection outweighs viscosity and the "
            "predictor is unstable; reduce Δt or use advection_rate semi_lagrangian", report)


class NonFiniteState(SimulationDiverged):
    """A NaN or infinity appeared in the velocity or the pressure."""


class PressureNotConverged(SimulationDiverged):
    """C-HSMAC did not reach the divergence tolerance D₀."""


def check_step(report: StepReport, settings: SolverSettings, context: str = "") -> None:
    """Apply the run guards to one step's report; raise the matching :class:`SimulationDiverged`.

    Parameters
    ----------
    report : StepReport
    settings : SolverSettings
        Supplies the Courant limit, Δt and D₀ named in the messages.
    context : str
        Optional prefix for the message (e.g. a run phase such as ``"settling"``).
    """
    def where() -> str:  # formatted only when a guard raises
        return step_where(report, context)

    if not report.finite:
        raise NonFiniteState(f"{where()}: non-finite velocity or pressure", report)
    if not report.pressure_converged:
        raise PressureNotConverged(
            f"{where()}: C-HSMAC stopped at max|div u| = {report.max_divergence:.4g} 1/s after "
            f"{report.outer_iterations} iterations; tolerance D0 = {settings.pressure.divergence_tolerance:.4g} 1/s",
            report)
    if report.max_courant > settings.courant_limit:
        raise CourantLimitExceeded(
            f"{where()}: Courant number {report.max_courant:.4g} exceeds the limit "
            f"{settings.courant_limit:.4g} (Δt = {settings.time_step:.4g} s)", report)


def check_initial(state: FlowState, grid: Grid, settings: SolverSettings, context: str = "",
                  kinematic_viscosity: float | None = None) -> None:
    """Guards on a state before its first step: finite values, the Courant and the viscous limit, and with
    ``AdvectionRate.RICHARDSON`` the advective–viscous limit (``kinematic_viscosity`` ν_f [m²/s] then required).

    Raises the matching :class:`SimulationDiverged` subclass (with ``report=None``).
    """
    dt = settings.time_step
    cmax, finite = courant_and_finite(state.velocity, state.pressure, grid, dt)
    where = f"{context + ': ' if context else ''}initial state (step {state.step}, t = {state.time:.6g} s)"
    if not finite:
        raise NonFiniteState(f"{where}: non-finite velocity or pressure")
    if cmax > settings.courant_limit:
        raise CourantLimitExceeded(
            f"{where}: Courant number {cmax:.4g} exceeds the limit {settings.courant_limit:.4g} (Δt = {dt:.4g} s)")
    check_viscous_limit(state, grid, settings, where)
    if settings.advection_rate is AdvectionRate.RICHARDSON:
        if kinematic_viscosity is None:
            raise ValueError("the Richardson advection rate's guard needs the fluid's kinematic viscosity")
        _check_advective_viscous(state, grid, settings, kinematic_viscosity, where, None)


def check_viscous_limit(state: FlowState, grid: Grid, settings: SolverSettings, where: str = "initial state") -> None:
    """The viscous guard of :func:`check_initial` alone (no numba kernel): raise :class:`ViscousLimitExceeded`
    if the explicit viscous term's stability number Λ exceeds ``settings.viscous_limit``.

    Also used before any run (``mics-study validate``) so the check has one definition.
    """
    dt = settings.time_step
    kappa = viscous_number(state.viscosity, state.density, grid, dt)
    if kappa > settings.viscous_limit:
        raise ViscousLimitExceeded(
            f"{where}: viscous stability number max(μ/ρ) Δt max(4/Δx² + 2/Δy², 2/Δx² + 4/Δy²) = {kappa:.4g} exceeds the limit "
            f"{settings.viscous_limit:.4g} (Δt = {dt:.4g} s): the explicit viscous term is unstable; reduce Δt")


class Simulation:
    """A fluid-only simulation: state, boundaries and settings, stepped by :meth:`run`.

    Parameters
    ----------
    grid : Grid
    boundaries : BoundaryConditions
    state : FlowState
        Initial state (modified in place as the run advances).
    fluid : FluidProperties
    settings : SolverSettings
    observers : iterable of callables, optional
        ``observer(simulation, report)`` after every step.
    """

    def __init__(self, grid: Grid, boundaries: BoundaryConditions, state: FlowState, fluid: FluidProperties,
                 settings: SolverSettings, observers: Iterable[Observer] = ()) -> None:
        self.grid = grid
        self.boundaries = boundaries
        self.state = state
        self.fluid = fluid
        self.settings = settings
        self.observers: list[Observer] = list(observers)
        self.workspace = FluidWorkspace(grid, boundaries)
        self.last_report: StepReport | None = None
        self._check_initial()

    def _check_initial(self) -> None:
        check_initial(self.state, self.grid, self.settings, kinematic_viscosity=self.fluid.kinematic_viscosity)

    def add_observer(self, observer: Observer) -> None:
        """Append an observer."""
        self.observers.append(observer)

    def advance(self) -> StepReport:
        """One step with the guards; raises a :class:`SimulationDiverged` subclass on a violation."""
        report = step(self.state, self.grid, self.boundaries, self.fluid, self.settings, self.workspace)
        self.last_report = report
        check_step(report, self.settings)
        check_advective_viscous(self.state, self.grid, self.settings, self.fluid.kinematic_viscosity, report)
        for observer in self.observers:
            observer(self, report)
        return report

    def run(self, steps: int | None = None, until: float | None = None,
            stop: Callable[["Simulation", StepReport], bool] | None = None) -> StepReport | None:
        """Advance ``steps`` steps, or until ``time ≥ until`` [s], or until ``stop(sim, report)`` is True.

        At least one of ``steps`` and ``until`` is required. Returns the last report.
        """
        if steps is None and until is None:
            raise ValueError("run needs steps= or until=")
        dt = self.settings.time_step
        report = self.last_report
        n = 0
        while True:
            if steps is not None and n >= steps:
                break
            if until is not None and self.state.time >= until - 1e-9 * dt:
                break
            report = self.advance()
            n += 1
            if stop is not None and stop(self, report):
                break
        return report


class FluidCase:
    """What a fluid case builder returns: everything needed to run, plus exact solutions if known.

    Attributes
    ----------
    grid, boundaries, state, fluid, settings
        As for :class:`Simulation`.
    exact : callable or None
        ``exact(t) -> (velocity (2, nx, ny), pressure (nx, ny) or None)`` at the interior centres, SI.
    description : str
    info : dict
        Named case quantities in SI units (e.g. ``pressure_gradient`` [Pa/m] of a channel).
    """

    def __init__(self, grid: Grid, boundaries: BoundaryConditions, state: FlowState, fluid: FluidProperties,
                 settings: SolverSettings, exact=None, description: str = "", info: dict | None = None) -> None:
        self.grid = grid
        self.boundaries = boundaries
        self.state = state
        self.fluid = fluid
        self.settings = settings
        self.exact = exact
        self.description = description
        self.info = dict(info or {})

    def simulation(self, observers: Iterable[Observer] = ()) -> Simulation:
        """A :class:`Simulation` over this case's state (which it then advances in place)."""
        return Simulation(self.grid, self.boundaries, self.state, self.fluid, self.settings, observers)



class TextProgress:
    """A plain-text progress indication for long runs (standard library only).

    Use as the ``progress`` callback of a case's ``run``: called as ``progress(phase, step, total)``,
    it prints ``phase step/total (percent) elapsed, ETA`` to ``stream`` at most every ``interval``
    seconds and whenever ``step`` reaches ``total``. ``total`` is the phase's maximum number of steps, so the
    ETA is an upper bound when a run can stop early (e.g. after the release); the coupled run loop ends such a
    phase with ``progress(phase, n, n)`` (:meth:`mics_core.coupled_simulation.CoupledSimulation.run`), which prints
    its last line.
    """

    def __init__(self, stream=None, interval: float = 1.0) -> None:
        import sys
        import time

        self._stream = stream if stream is not None else sys.stderr
        self._interval = interval
        self._clock = time.perf_counter
        self._phase: str | None = None
        self._start = self._last = 0.0

    def __call__(self, phase: str, step: int, total: int) -> None:
        now = self._clock()
        if phase != self._phase:
            self._phase, self._start, self._last = phase, now, now
        if now - self._last < self._interval and step < total:
            return
        self._last = now
        elapsed = now - self._start
        eta = elapsed * (total - step) / step if step else float("nan")
        print(f"{phase} {step}/{total} ({100.0 * step / total:.0f} %) {elapsed:.1f} s, ETA ≤ {eta:.1f} s",
              file=self._stream, flush=True)
