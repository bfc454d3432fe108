"""The coupled run loop: one :class:`CoupledSimulation` runs any :class:`~mics_core.scene.Scene`.

docs/method.md §8c. The physics of a step is :func:`mics_core.coupling.coupled_step`; everything else
lives here, as the fluid :class:`~mics_core.simulation.Simulation` does for the fluid step:

* the flow state, the particle arrays, the contact history and the workspaces, built from the scene
  (the initial flow, then the particles imposed: coverage, ρ, μ, rigid motion);
* the forcing schedule: before the step n → n+1 the boundary data are the scene's forcing at
  t^{n+1} (:mod:`mics_core.forcing`); ``simulation.forcing`` may be replaced between runs (a phase);
* the guards: :func:`~mics_core.simulation.check_initial` on construction (viscous bound, Courant
  number, finite values), :func:`~mics_core.simulation.check_step` and :func:`check_coupled_step` after every
  step (the fluid's guards; the constrained coupling's body-velocity iteration converged, the contact overlap
  within ``ContactParameters.overlap_limit``, every free disc's centre inside the domain) — a violation
  raises a :class:`~mics_core.simulation.SimulationDiverged` naming the scene, the phase, the step,
  the time, the value and the limit;
* the release of ``HELD`` discs when the scene's release rule fires (event ``"release"``);
* observers ``observer(simulation, report)`` after every step, e.g. a :class:`Recorder` (one row of
  named values per step) or a :class:`SnapshotRecorder` (fields into a :class:`~mics_core.io.RunWriter`);
* stop rules: :meth:`CoupledSimulation.run` stops after ``steps`` steps, at time ``until`` or when
  ``stop(simulation, report)`` is True, and says which (:class:`RunSummary`, :class:`StopReason`);
* progress: ``progress(phase, step, total)``.

No other module steps the coupled system (tests/test_single_run_loop.py checks this).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Iterable, Mapping

import numpy as np

from .boundary import BoundaryConditions
from .contacts import ContactState, deepest_overlap
from .coupling import CoupledStepReport, CoupledWorkspace, CouplingScheme, coupled_step, place_particles
from .grid import Grid
from .parameters import ContactParameters
from .rigid_constraint import DEFAULT_COUPLING_SETTINGS, CouplingSettings
from .scene import Scene
from .simulation import SimulationDiverged, check_advective_viscous, check_initial, check_step, step_where
from .state import ParticleSet

__all__ = ["CoupledSimulation", "StopReason", "RunSummary", "Recorder", "SnapshotRecorder", "particle_row",
           "check_coupled_step", "CouplingNotConverged", "ContactOverlapExceeded", "ParticleLeftDomain"]


class CouplingNotConverged(SimulationDiverged):
    """The constrained coupling's body-velocity iteration stopped at ``CouplingSettings.max_iterations`` without
    meeting its tolerance: the step's force and velocity would not agree."""


class ContactOverlapExceeded(SimulationDiverged):
    """A contact's overlap δ/d exceeded ``ContactParameters.overlap_limit``."""


class ParticleLeftDomain(SimulationDiverged):
    """A free disc's centre left the domain across a side that is not periodic."""


def check_coupled_step(report: CoupledStepReport, particles: ParticleSet, grid: Grid, boundaries: BoundaryConditions,
                       contact: ContactParameters, coupling: CouplingSettings | None, context: str = "") -> None:
    """The coupled guards after one step (those of the fluid are :func:`~mics_core.simulation.check_step`'s): raise
    :class:`CouplingNotConverged`, :class:`ContactOverlapExceeded` or :class:`ParticleLeftDomain` with the step,
    the time, the value and the limit."""
    def where() -> str:  # formatted only when a guard raises
        return step_where(report.fluid, context)

    constraint = report.constraint
    if constraint is not None and not constraint.converged:
        limit = (coupling or DEFAULT_COUPLING_SETTINGS).max_iterations
        raise CouplingNotConverged(
            f"{where()}: the body-velocity iteration did not converge in {constraint.iterations} iterations "
            f"(CouplingSettings.max_iterations = {limit}); last change of the body velocity "
            f"{constraint.velocity_change:.4g} m/s", report.fluid)
    contacts = report.contacts
    if contacts is not None and contacts.max_overlap_ratio > contact.overlap_limit:
        raise ContactOverlapExceeded(
            f"{where()}: a contact overlap reached δ/d = {contacts.max_overlap_ratio:.4g}, above the limit "
            f"ContactParameters.overlap_limit = {contact.overlap_limit:.4g} (normal stiffness "
            f"{contact.normal_stiffness:.4g} N/m per m of span: too soft for these grains, or Δt too long)", report.fluid)
    if particles.count and not _centres_inside(particles.position, grid, boundaries):
        periodic = (boundaries.periodic(0), boundaries.periodic(1))
        outside = grid.outside(particles.position, periodic) & ~particles.fixed[:, None]
        if outside.any():
            k, axis = (int(i) for i in np.argwhere(outside.T)[0][::-1])  # the first disc off an x edge, then y
            low = (grid.origin_x, grid.origin_y)[axis]
            raise ParticleLeftDomain(
                f"{where()}: disc {k} left the domain: its centre {'xy'[axis]} = {particles.position[k, axis]:.6g} m "
                f"lies outside [{low:.6g}, {low + grid.length(axis):.6g}] m", report.fluid)


def _centres_inside(position: np.ndarray, grid: Grid, boundaries: BoundaryConditions) -> bool:
    """True when every centre (fixed or not) lies strictly inside the domain along each non-periodic axis: the
    every-step fast path of :func:`check_coupled_step`, which otherwise tests the mobile discs one by one."""
    for axis, low in enumerate((grid.origin_x, grid.origin_y)):
        if not boundaries.periodic(axis):
            column = position[:, axis]
            if not (column.min() > low and column.max() < low + grid.length(axis)):
                return False
    return True


CoupledObserver = Callable[["CoupledSimulation", CoupledStepReport], None]
Progress = Callable[[str, int, int], None]


class StopReason(Enum):
    """Why :meth:`CoupledSimulation.run` returned."""

    STEPS = "steps"
    TIME = "time"
    RULE = "rule"


@dataclass(frozen=True)
class RunSummary:
    """Outcome of one :meth:`CoupledSimulation.run`: steps taken, why it stopped, the last step's report."""

    steps: int
    reason: StopReason
    report: CoupledStepReport | None

    @property
    def stopped_by_rule(self) -> bool:
        return self.reason is StopReason.RULE


def check_start_overlaps(particles, movable, contact: ContactParameters, grid, boundaries, context: str = "") -> None:
    """Refuse, before the first step, a scene in which a free or held disc overlaps another disc or a wall by more than
    ``contact.overlap_limit`` (:func:`mics_core.contacts.deepest_overlap`): the run would stop at its first contact
    step (:class:`ContactOverlapExceeded`) or blow up at the release, with a message that does not say why."""
    ratio, between = deepest_overlap(particles, movable, contact, grid, boundaries)
    if ratio > contact.overlap_limit:
        prefix = f"{context}: " if context else ""
        raise ValueError(f"{prefix}{between} overlap by δ/d = {ratio:.4g} at the start, more than "
                         f"ContactParameters.overlap_limit = {contact.overlap_limit:g}: move them apart (free and held "
                         f"discs must start touching at most that deep)")


class CoupledSimulation:
    """A coupled fluid–particle run of ``scene`` (module docstring).

    Attributes
    ----------
    scene : Scene
    state : FlowState
        Advanced in place.
    particles : ParticleSet
        Advanced in place (``fixed`` True for FIXED and still-HELD discs).
    contact_state : ContactState
    forcing : Forcing
        The schedule in use (initially ``scene.forcing``).
    coupling_scheme : CouplingScheme
        The coupling in use (initially ``scene.coupling_scheme``; may be switched between phases).
    phase : str
        Names the current phase in guard messages and progress.
    events : dict
        Named event times [s] (``"release"`` when held discs were released).
    boundaries : BoundaryConditions
        The boundary conditions of the last step (or of t = 0 before the first).
    """

    def __init__(self, scene: Scene, observers: Iterable[CoupledObserver] = (), phase: str = "") -> None:
        self.scene = scene
        self.grid = scene.grid
        self.fluid = scene.fluid
        self.settings = scene.settings
        self.forcing = scene.forcing
        self.coupling_scheme: CouplingScheme = scene.coupling_scheme
        self.coupling_settings = scene.coupling
        self.contact = scene.contact
        self.phase = phase
        self.events: dict[str, float] = {}
        self.observers: list[CoupledObserver] = list(observers)
        self.state = scene.initial_flow(scene.grid, scene.fluid)
        self.particles = scene.particle_set()
        self._held = scene.held
        self.contact_state = ContactState.empty()
        self.boundaries = self.forcing.boundaries(scene.boundaries, self.state.time)
        check_start_overlaps(self.particles, ~self.particles.fixed | self._held, self.contact, self.grid,
                             self.boundaries, self.context)
        self.workspace = CoupledWorkspace(self.grid, self.boundaries, self.particles)
        place_particles(self.state, self.particles, self.fluid, self.workspace)
        self.last_report: CoupledStepReport | None = None
        check_initial(self.state, self.grid, self.settings, self.context, self.fluid.kinematic_viscosity)

    # -- naming ----------------------------------------------------------------------------
    @property
    def context(self) -> str:
        """Prefix of guard messages: the scene's name and the phase (once if they are the same word)."""
        parts = [self.scene.name] + ([self.phase] if self.phase != self.scene.name else [])
        return ": ".join(part for part in parts if part)

    @property
    def time(self) -> float:
        """Current time t^n [s]."""
        return self.state.time

    # -- control ---------------------------------------------------------------------------
    def add_observer(self, observer: CoupledObserver) -> None:
        self.observers.append(observer)

    def remove_observer(self, observer: CoupledObserver) -> None:
        self.observers.remove(observer)

    def restart_clock(self) -> None:
        """Set t = 0 and the step counter to 0 (a new phase measured from its start, e.g. the forcing). The flow and
        the coupling's memory of the last step are kept: the next step is the one it would have been."""
        self.workspace.constraint.renumber_steps(self.state.step, 0)
        self.state.time, self.state.step = 0.0, 0

    def hold(self, indices) -> None:
        """Hold the discs ``indices`` where they are (v = ω = 0, fixed) until :meth:`release_held`."""
        indices = np.atleast_1d(np.asarray(indices, dtype=int))
        self.particles.fixed[indices] = True
        self.particles.velocity[indices] = 0.0
        self.particles.angular_velocity[indices] = 0.0
        self._held[indices] = True

    def release_held(self) -> None:
        """Make the HELD discs free now (records the event ``"release"``)."""
        if self._held.any():
            self.particles.fixed[self._held] = False
            self._held = np.zeros_like(self._held)
            self.events["release"] = self.state.time

    @property
    def holding(self) -> bool:
        """True while some HELD disc has not been released."""
        return bool(self._held.any())

    def place(self) -> None:
        """Impose the particles again after their positions were changed by hand between steps (coverage, ρ, μ and
        the rigid motion on the grid, docs/method.md §5)."""
        self.workspace.coverage.update(self.particles)
        place_particles(self.state, self.particles, self.fluid, self.workspace)

    def boundaries_at(self, time: float):
        """The boundary conditions the forcing gives at ``time`` [s]."""
        return self.forcing.boundaries(self.scene.boundaries, time)

    # -- stepping --------------------------------------------------------------------------
    def advance(self) -> CoupledStepReport:
        """One guarded coupled step; then the release rule and the observers."""
        boundaries = self.boundaries_at(self.state.time + self.settings.time_step)
        if boundaries != self.boundaries:
            self.boundaries = boundaries
        report = coupled_step(self.state, self.particles, self.contact_state, self.grid, self.boundaries, self.fluid,
                              self.settings, self.contact, self.workspace, self.coupling_scheme,
                              self.coupling_settings)
        self.last_report = report
        check_step(report.fluid, self.settings, self.context)
        check_coupled_step(report, self.particles, self.grid, self.boundaries, self.contact, self.coupling_settings,
                           self.context)
        check_advective_viscous(self.state, self.grid, self.settings, self.fluid.kinematic_viscosity, report.fluid,
                                self.context)
        if self._held.any() and self.scene.release is not None and self.scene.release(self):
            self.release_held()
        for observer in self.observers:
            observer(self, report)
        return report

    def run(self, steps: int | None = None, until: float | None = None,
            stop: Callable[["CoupledSimulation", CoupledStepReport], bool] | None = None,
            progress: Progress | None = None, phase: str | None = None) -> RunSummary:
        """Advance ``steps`` steps, or until ``time ≥ until`` [s], or until ``stop(sim, report)`` is True.

        At least one of ``steps`` and ``until`` is required. ``phase`` (kept afterwards) names the run in
        guard messages and in ``progress(phase, step, total)``, called after every step; when ``stop`` ends the phase
        early it is called once more as ``progress(phase, n, n)``, so the phase is reported complete at the n steps
        it took.
        """
        if steps is None and until is None:
            raise ValueError("run needs steps= or until=")
        if phase is not None:
            self.phase = phase
        dt = self.settings.time_step
        left = max(0, math.ceil((until - self.state.time) / dt - 1e-9)) if until is not None else None
        total = min(n for n in (steps, left) if n is not None)
        report = self.last_report
        n = 0
        while True:
            if steps is not None and n >= steps:
                return RunSummary(n, StopReason.STEPS, report)
            if until is not None and self.state.time >= until - 1e-9 * dt:
                return RunSummary(n, StopReason.TIME, report)
            report = self.advance()
            n += 1
            if progress is not None:
                progress(self.phase, n, total)
            if stop is not None and stop(self, report):
                if progress is not None and n < total:  # the phase ended early: its last step is its total
                    progress(self.phase, n, n)
                return RunSummary(n, StopReason.RULE, report)


class Recorder:
    """An observer that keeps one row of named values per step.

    ``row(simulation, report) -> mapping name → number``; :meth:`record` adds a row by hand (e.g. the
    state before the first step, with ``report=None``). :meth:`as_arrays` gives float arrays.
    """

    def __init__(self, row: Callable[["CoupledSimulation", CoupledStepReport | None], Mapping[str, float]]) -> None:
        self.row = row
        self.rows: dict[str, list[float]] = {}

    def record(self, simulation: "CoupledSimulation", report: CoupledStepReport | None) -> None:
        values = self.row(simulation, report)
        if self.rows and set(values) != set(self.rows):
            raise ValueError(f"recorder row changed its columns: {sorted(set(values) ^ set(self.rows))}")
        for name, value in values.items():
            self.rows.setdefault(name, []).append(float(value))

    __call__ = record

    def __len__(self) -> int:
        return len(next(iter(self.rows.values()))) if self.rows else 0

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(values, dtype=float) for name, values in self.rows.items()}


class SnapshotRecorder:
    """An observer that appends field snapshots to a :class:`~mics_core.io.RunWriter` every ``interval`` steps.

    ``fields(simulation) -> mapping name → (nx, ny) array``; particle positions are stored with each snapshot.
    :meth:`take` writes one by hand (e.g. the initial state).
    """

    def __init__(self, writer, interval: int, fields: Callable[["CoupledSimulation"], Mapping[str, np.ndarray]]) -> None:
        if interval < 1:
            raise ValueError(f"snapshot interval must be ≥ 1 step, got {interval}")
        self.writer = writer
        self.interval = interval
        self.fields = fields

    def take(self, simulation: "CoupledSimulation") -> None:
        self.writer.append_snapshot(simulation.state.time, simulation.state.step, self.fields(simulation),
                                    simulation.particles.position)

    def __call__(self, simulation: "CoupledSimulation", report: CoupledStepReport) -> None:
        if simulation.state.step % self.interval == 0:
            self.take(simulation)


def particle_row(simulation: "CoupledSimulation", report: CoupledStepReport | None) -> dict[str, float]:
    """A generic per-step row: time [s] and, per particle k, centre ``x_k``, ``y_k`` [m], velocity ``u_k``,
    ``v_k`` [m/s], ``omega_k`` [rad/s], fluid force ``force_x_k``, ``force_y_k`` [N/m] and torque ``torque_k`` [N]
    (NaN before the first step)."""
    p = simulation.particles
    row = {"step": simulation.state.step, "time": simulation.state.time}
    for k in range(p.count):
        force = report.forces.fluid_force[k] if report is not None else (math.nan, math.nan)
        torque = report.forces.fluid_torque[k] if report is not None else math.nan
        row.update({f"x_{k}": p.position[k, 0], f"y_{k}": p.position[k, 1], f"u_{k}": p.velocity[k, 0],
                    f"v_{k}": p.velocity[k, 1], f"omega_{k}": p.angular_velocity[k],
                    f"force_x_{k}": force[0], f"force_y_{k}": force[1], f"torque_{k}": torque})
    return row


def particle_row_units(count: int) -> dict[str, str]:
    """Units of the :func:`particle_row` columns for ``count`` particles."""
    units = {"step": "1", "time": "s"}
    for k in range(count):
        units.update({f"x_{k}": "m", f"y_{k}": "m", f"u_{k}": "m/s", f"v_{k}": "m/s", f"omega_{k}": "rad/s",
                      f"force_x_{k}": "N/m", f"force_y_{k}": "N/m", f"torque_{k}": "N"})
    return units
