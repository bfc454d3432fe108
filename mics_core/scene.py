"""A scene: everything that defines a coupled fluid–particle run, as one value (docs/method.md §8c).

A :class:`Scene` is the grid, the fluid, the per-side boundary conditions, the particles, the contact
law, the forcing schedule (:mod:`mics_core.forcing`), the initial flow and the solver settings. It
holds no state: :class:`mics_core.coupled_simulation.CoupledSimulation` builds the flow state, the
particle arrays and the workspaces from it and runs it. Case builders (:mod:`mics_core.cases`) return
scenes; a user's own geometry is a scene written by hand or read from YAML by the study service.

Particles are discs (:class:`Disc`), each with a :class:`Motion`:

* ``FREE``  — moves under fluid force, gravity (submerged weight) and contacts, eqs. (13)–(14);
* ``FIXED`` — never moves (v = ω = 0) but receives its fluid force (a bed disc, a held cylinder);
* ``HELD``  — fixed until the scene's :class:`Release` rule fires, free afterwards (a grain held
  while the flow develops). The release time is recorded as the event ``"release"``.

Initial flows are small callables ``initial_flow(grid, fluid) -> FlowState``: :class:`FluidAtRest`,
:class:`UniformFlow`, :class:`GivenFlow` (a copy of a prepared state). All quantities SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Callable

import numpy as np

from .boundary import BoundaryConditions
from .coupling import CouplingScheme
from .forcing import Forcing
from .grid import Grid
from .parameters import ContactParameters, FluidProperties, SolverSettings, number_pair, require_enums
from .rigid_constraint import CouplingSettings
from .state import FlowState, ParticleSet

__all__ = ["Motion", "Disc", "Release", "ReleaseAtTime", "FluidAtRest", "UniformFlow", "GivenFlow", "Scene"]


class Motion(Enum):
    """How a disc moves (module docstring)."""

    FREE = "free"
    FIXED = "fixed"
    HELD = "held"


@dataclass(frozen=True)
class Disc:
    """One disc particle.

    position : (x, y) centre [m]. diameter : d [m]. density : σ [kg/m³]. motion : :class:`Motion`.
    velocity : initial (u, v) [m/s]. angular_velocity : initial ω [rad/s], counter-clockwise positive.
    angle : initial rotation angle [rad].
    """

    position: tuple[float, float]
    diameter: float
    density: float
    motion: Motion = Motion.FREE
    velocity: tuple[float, float] = (0.0, 0.0)
    angular_velocity: float = 0.0
    angle: float = 0.0

    def __post_init__(self) -> None:
        for name, unit in (("position", "m"), ("velocity", "m/s")):
            value = getattr(self, name)
            pair = number_pair(value)
            if pair is None:
                raise ValueError(f"Disc.{name} must be two numbers (x, y) [{unit}] (the discs are 2-D), got {value!r}")
            object.__setattr__(self, name, pair)
        require_enums(self)
        if not (math.isfinite(self.diameter) and self.diameter > 0.0):
            raise ValueError(f"disc diameter must be a finite positive length, got {self.diameter} m")
        if not (math.isfinite(self.density) and self.density > 0.0):
            raise ValueError(f"disc density must be finite and positive, got {self.density} kg/m³")
        for name, unit in (("position", "m"), ("velocity", "m/s"), ("angular_velocity", "rad/s"), ("angle", "rad")):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"disc {name} must be finite, got {getattr(self, name)} {unit}")
        if self.motion is not Motion.FREE and (any(self.velocity) or self.angular_velocity):
            raise ValueError(f"a {self.motion.value} disc cannot have an initial velocity")


class Release:
    """When ``HELD`` discs become free: ``rule(simulation) -> bool``, asked after every step until True."""

    def __call__(self, simulation) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class ReleaseAtTime(Release):
    """Release once the simulation time reaches ``time`` [s]."""

    time: float

    def __call__(self, simulation) -> bool:
        return simulation.state.time >= self.time - 1e-9 * simulation.settings.time_step


@dataclass(frozen=True)
class FluidAtRest:
    """u = 0, p = 0, ρ = ρ_f, μ = μ_f (the particles are imposed afterwards)."""

    def __call__(self, grid: Grid, fluid: FluidProperties) -> FlowState:
        return FlowState.at_rest(grid, fluid.density, fluid.dynamic_viscosity)


@dataclass(frozen=True)
class UniformFlow:
    """u = ``velocity`` [m/s] at every centre and face (inside the discs the rigid motion is imposed)."""

    velocity: tuple[float, float]

    def __call__(self, grid: Grid, fluid: FluidProperties) -> FlowState:
        state = FlowState.at_rest(grid, fluid.density, fluid.dynamic_viscosity)
        for axis in (0, 1):
            state.velocity[axis][...] = self.velocity[axis]
            state.face_velocity[axis][...] = self.velocity[axis]
        return state


@dataclass(frozen=True, eq=False)
class GivenFlow:
    """A copy of a prepared ``state`` (its grid must be the scene's)."""

    state: FlowState

    def __call__(self, grid: Grid, fluid: FluidProperties) -> FlowState:
        if self.state.velocity.shape != grid.new_vector().shape:
            raise ValueError(f"the given flow state has velocity shape {self.state.velocity.shape}, "
                             f"the grid needs {grid.new_vector().shape}")
        return self.state.copy()


@dataclass(frozen=True, eq=False)
class Scene:
    """A coupled run's definition (module docstring). Build a run with :meth:`simulation`.

    Parameters
    ----------
    grid, boundaries, fluid, settings
        Grid, base boundary conditions (kinds and data at t = 0 unless scheduled), fluid properties,
        fluid-step settings (Δt, pressure solver, limits).
    particles : tuple of Disc
    contact : ContactParameters
        DEM contact law (Cundall–Strack spring–dashpot).
    forcing : Forcing
        Time-dependent boundary data (default: none, the base data hold).
    initial_flow : callable ``(grid, fluid) -> FlowState``
    coupling_scheme : CouplingScheme
        Default :attr:`CouplingScheme.CONSTRAINED`.
    coupling : CouplingSettings or None
        The constrained coupling's iteration settings (None: defaults).
    release : Release or None
        Required if any disc is ``HELD``.
    name : str
        Names the run in guard messages ("settling disc, 8 cells per d: step 12, t = …").

    Run it with ``mics_core.coupled_simulation.CoupledSimulation(scene)``.
    """

    grid: Grid
    boundaries: BoundaryConditions
    fluid: FluidProperties
    settings: SolverSettings
    particles: tuple[Disc, ...] = ()
    contact: ContactParameters = field(default_factory=ContactParameters)
    forcing: Forcing = field(default_factory=Forcing)
    initial_flow: Callable[[Grid, FluidProperties], FlowState] = field(default_factory=FluidAtRest)
    coupling_scheme: CouplingScheme = CouplingScheme.CONSTRAINED
    coupling: CouplingSettings | None = None
    release: Release | None = None
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "particles", tuple(self.particles))
        require_enums(self)
        self.forcing.check(self.boundaries)
        if any(d.motion is Motion.HELD for d in self.particles) and self.release is None:
            raise ValueError("a scene with held discs needs a release rule")
        periodic = (self.boundaries.periodic(0), self.boundaries.periodic(1))
        outside = self.grid.outside([d.position for d in self.particles], periodic).any(axis=1)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            x, y = self.particles[k].position
            raise ValueError(f"disc {k} centre ({x:g}, {y:g}) m lies outside the domain")

    def particle_set(self) -> ParticleSet:
        """The particles as arrays (``fixed`` True for FIXED and HELD discs)."""
        if not self.particles:
            return ParticleSet.empty()
        particles = ParticleSet.from_discs([d.position for d in self.particles], [d.diameter for d in self.particles],
                                           [d.density for d in self.particles],
                                           fixed=[d.motion is not Motion.FREE for d in self.particles])
        particles.velocity[...] = [d.velocity for d in self.particles]
        particles.angular_velocity[...] = [d.angular_velocity for d in self.particles]
        particles.angle[...] = [d.angle for d in self.particles]
        return particles

    @property
    def held(self) -> np.ndarray:
        """Boolean mask of the HELD discs."""
        return np.array([d.motion is Motion.HELD for d in self.particles], dtype=bool)

    def with_changes(self, **changes) -> "Scene":
        """A copy with some fields replaced (e.g. ``forcing=``, ``settings=``)."""
        return replace(self, **changes)


def discs_from(particles: ParticleSet, held=None) -> tuple[Disc, ...]:
    """Discs from a :class:`ParticleSet` (fixed → FIXED, else FREE; ``held`` mask → HELD)."""
    held = np.zeros(particles.count, dtype=bool) if held is None else np.asarray(held, dtype=bool)
    discs = []
    for k in range(particles.count):
        motion = Motion.HELD if held[k] else (Motion.FIXED if particles.fixed[k] else Motion.FREE)
        moving = motion is Motion.FREE
        discs.append(Disc(tuple(particles.position[k]), float(particles.diameter[k]), float(particles.density[k]), motion,
                          tuple(particles.velocity[k]) if moving else (0.0, 0.0),
                          float(particles.angular_velocity[k]) if moving else 0.0, float(particles.angle[k])))
    return tuple(discs)
