"""Galilean checks of the force on a moving body: a settling disc against the same disc held in its own frame.

A held body's force is validated against published drag (docs/validation.md §4, §7.2); a free body's force must
give the same answer in the frame that moves with it. Two set-ups, both per metre of span, SI units, with the
sedimentation benchmark's fluid and disc (ρ_f = 1000 kg/m³, ν = 1e-5 m²/s, d = 2.5 mm, σ = 1250 kg/m³,
g = 9.81 m/s², :mod:`mics_core.cases.settling_disc`):

**Periodic box** (:class:`PeriodicSettlingCase`, docs/method.md §9.8). A square box periodic on both axes, with a
mean pressure drop along y that carries the disc's submerged weight, ΔP_y L_x = W = (σ − ρ_f) V g. The mixture then
has no net external force: its momentum P = ρ_f Σ (fluid parts) ΔV + m v must stay zero
(:func:`mics_core.particles.mixture_momentum`), and a free disc settles at a terminal velocity *relative to the
fluid*, w = ⟨u⟩_fluid − v. Held fixed in the same box, the same drop drives the fluid past it; in the steady state
the disc's force is W again and the fluid's mean velocity is the held relative velocity. The two relative velocities
are the same problem seen from two frames and must agree.

**Channel frame** (:class:`ChannelFrameCase`). A disc settling steadily along the centre line of an infinitely long
channel of width 8 d (the benchmark box's width), seen from the disc: the disc held, the walls moving up at U, a
uniform inflow U from below, an outflow at the top. C_d(Re) = 2 F/(ρ_f U² d) of the held disc, and the steady
terminal Reynolds number Re_t where C_d ½ ρ_f U² d = W (:func:`terminal_reynolds`), are what a free disc settling in
the closed box should reach on its plateau before it nears the floor. As Re → 0 the frame has a closed form: the
Stokes drag of a cylinder translating midway between two parallel walls in fluid at rest (Faxén 1946,
:func:`faxen_drag`), which checks the frame's walls and confinement independently of any drag table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..boundary import BoundaryConditions, BoundaryKind, Side
from ..coupled_simulation import CoupledSimulation
from ..coupling import CouplingScheme, advection_splitting_for
from ..grid import Grid
from ..parameters import AdvectionRate, FluidProperties, PressureSettings, SolverSettings, require_enums
from ..particles import mixture_momentum, volume_fraction
from ..rigid_constraint import CouplingSettings, WallShearModel
from ..scene import Disc, Motion, Scene, UniformFlow
from .incipient_diagnostics import velocity_scale

BENCHMARK_FLUID = FluidProperties(1000.0, 1.0e-5, (0.0, -9.81))
"""The sedimentation benchmark's fluid: ρ_f [kg/m³], ν [m²/s], g [m/s²]."""


def _submerged_weight(diameter: float, particle_density: float, fluid: FluidProperties) -> float:
    """W = (σ − ρ_f) π d²/4 |g| [N/m]."""
    return (particle_density - fluid.density) * math.pi * diameter ** 2 / 4.0 * abs(fluid.gravity[1])


@dataclass(frozen=True)
class PeriodicSettlingCase:
    """A disc in a doubly periodic square box whose mean pressure drop carries its submerged weight.

    cells_per_diameter : d/Δx [1]. box_diameters : box side in d [1]. motion : FREE (settling) or FIXED (held).
    duration : simulated time [s]. viscous_number : ν Δt/Δx² [1]. initial_velocity : uniform initial flow (x, y)
    [m/s] (a held run reaches its steady state sooner from a flow near it). coupling_scheme : particle coupling.
    advection_rate : how the advection rate is taken from the QSI sweeps (:class:`~mics_core.parameters.AdvectionRate`).
    divergence_tolerance : C-HSMAC tolerance D₀ in units of √(g d)/Δx [1] (g the fluid's gravity).
    wall_shear : wall-shear model of the constrained coupling (:class:`~mics_core.rigid_constraint.WallShearModel`).
    diameter [m], particle_density [kg/m³], fluid : the benchmark's values.
    """

    cells_per_diameter: int = 8
    box_diameters: int = 5
    motion: Motion = Motion.FREE
    duration: float = 3.0
    viscous_number: float = 1.0 / 12.0
    initial_velocity: tuple[float, float] = (0.0, 0.0)
    coupling_scheme: CouplingScheme = CouplingScheme.CONSTRAINED
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN
    divergence_tolerance: float = 1.0e-6
    wall_shear: WallShearModel = CouplingSettings().wall_shear
    diameter: float = 0.0025
    particle_density: float = 1250.0
    fluid: FluidProperties = field(default_factory=lambda: BENCHMARK_FLUID)

    def __post_init__(self) -> None:
        require_enums(self)

    @property
    def submerged_weight(self) -> float:
        """W [N/m]."""
        return _submerged_weight(self.diameter, self.particle_density, self.fluid)


@dataclass
class PeriodicSettlingResult:
    """Sampled every ``stride`` steps: time [s], disc velocity (k, 2) [m/s], mean fluid velocity (k, 2) [m/s]
    (the fluid parts' momentum over ρ_f times the fluid area), relative velocity w = ⟨u⟩_fluid − v (k, 2) [m/s],
    angular velocity [rad/s], mixture momentum (k, 2) [N s/m]; ``weight`` W [N/m]."""

    case: PeriodicSettlingCase
    time: np.ndarray
    velocity: np.ndarray
    fluid_velocity: np.ndarray
    relative_velocity: np.ndarray
    angular_velocity: np.ndarray
    momentum: np.ndarray
    weight: float


def periodic_settling_scene(case: PeriodicSettlingCase) -> Scene:
    """The :class:`~mics_core.scene.Scene` of ``case``: disc at the box centre, ΔP_y = W / L_x."""
    h = case.diameter / case.cells_per_diameter
    n = case.box_diameters * case.cells_per_diameter
    side = case.box_diameters * case.diameter
    grid = Grid(n, n, side, side)
    boundaries = BoundaryConditions(Side.periodic(), Side.periodic(), Side.periodic(), Side.periodic(),
                                    (0.0, case.submerged_weight / side))
    time_step = case.viscous_number * h * h / case.fluid.kinematic_viscosity
    settings = SolverSettings(
        time_step=time_step,
        pressure=PressureSettings(divergence_tolerance=case.divergence_tolerance
                                  * velocity_scale(case.diameter, abs(case.fluid.gravity[1])) / h),
        advection_splitting=advection_splitting_for(case.coupling_scheme), advection_rate=case.advection_rate)
    disc = Disc((side / 2, side / 2), case.diameter, case.particle_density, case.motion)
    return Scene(grid, boundaries, case.fluid, settings, (disc,), initial_flow=UniformFlow(case.initial_velocity),
                 coupling_scheme=case.coupling_scheme, coupling=CouplingSettings(wall_shear=case.wall_shear),
                 name=f"periodic settling box, {case.cells_per_diameter} cells per d, {case.motion.value}")


def run_periodic(case: PeriodicSettlingCase, stride: int = 25) -> PeriodicSettlingResult:
    """Run ``case`` and sample every ``stride`` steps (and the last)."""
    scene = periodic_settling_scene(case)
    simulation = CoupledSimulation(scene)
    grid = scene.grid
    steps = max(1, round(case.duration / scene.settings.time_step))
    area = grid.length(0) * grid.length(1)
    rows = []
    for step in range(1, steps + 1):
        simulation.advance()
        if step % stride and step != steps:
            continue
        particles = simulation.particles
        momentum = mixture_momentum(simulation.workspace.coverage, particles, simulation.state.velocity,
                                    case.fluid.density)
        fluid_volume = area - volume_fraction(simulation.workspace.coverage).sum() * grid.cell_volume
        disc_momentum = particles.mass[0] * particles.velocity[0]
        fluid_velocity = (momentum - disc_momentum) / (case.fluid.density * fluid_volume)
        rows.append((simulation.state.time, *particles.velocity[0], *fluid_velocity, particles.angular_velocity[0],
                     *momentum))
    data = np.array(rows)
    velocity = data[:, 1:3]
    fluid_velocity = data[:, 3:5]
    return PeriodicSettlingResult(case, data[:, 0], velocity, fluid_velocity, fluid_velocity - velocity, data[:, 5],
                                  data[:, 6:8], case.submerged_weight)


@dataclass(frozen=True)
class ChannelFrameCase:
    """The held disc in the frame of steady settling along an 8 d channel (module docstring).

    cells_per_diameter : d/Δx [1]. reynolds : Re = U d/ν of the frame's speed U [1]. duration : simulated time [s]
    (the drag is steady to 1e-6 after ≈ 0.8 s at Re ≈ 15). upstream, downstream : inflow side and outflow side
    distances from the disc centre, in d [1]. viscous_number : ν Δt/Δx² [1]. advection_rate : how the advection
    rate is taken from the QSI sweeps (:class:`~mics_core.parameters.AdvectionRate`). wall_shear : wall-shear model
    of the constrained coupling (:class:`~mics_core.rigid_constraint.WallShearModel`). sub_grid_time_scale : τ [s] of
    the constrained coupling (:attr:`~mics_core.rigid_constraint.CouplingSettings.sub_grid_time_scale`; None: τ = Δt).
    divergence_tolerance : C-HSMAC's D₀ in units of U/Δx [1] (default 1e-6).
    diameter [m], particle_density [kg/m³] (for the weight that fixes the terminal state), fluid : the benchmark's
    values.
    """

    cells_per_diameter: int = 8
    reynolds: float = 15.0
    duration: float = 1.0
    upstream: int = 8
    downstream: int = 16
    width: int = 8
    viscous_number: float = 1.0 / 12.0
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN
    wall_shear: WallShearModel = CouplingSettings().wall_shear
    sub_grid_time_scale: float | None = None
    divergence_tolerance: float = 1.0e-6
    diameter: float = 0.0025
    particle_density: float = 1250.0
    fluid: FluidProperties = field(default_factory=lambda: BENCHMARK_FLUID)

    def __post_init__(self) -> None:
        require_enums(self)

    @property
    def speed(self) -> float:
        """U = Re ν/d [m/s]."""
        return self.reynolds * self.fluid.kinematic_viscosity / self.diameter


def channel_frame_scene(case: ChannelFrameCase) -> Scene:
    """The :class:`~mics_core.scene.Scene` of ``case``: walls at U, uniform inlet U below, outflow above."""
    d, n = case.diameter, case.cells_per_diameter
    h = d / n
    speed = case.speed
    grid = Grid(case.width * n, (case.upstream + case.downstream) * n, case.width * d,
                (case.upstream + case.downstream) * d)
    boundaries = BoundaryConditions(Side.no_slip(speed), Side.no_slip(speed),
                                    Side(BoundaryKind.INLET, inlet_velocity=speed), Side(BoundaryKind.OUTFLOW))
    settings = SolverSettings(time_step=case.viscous_number * h * h / case.fluid.kinematic_viscosity,
                              pressure=PressureSettings(divergence_tolerance=case.divergence_tolerance * speed / h),
                              advection_rate=case.advection_rate)
    disc = Disc((case.width * d / 2, case.upstream * d), d, case.particle_density, Motion.FIXED)
    return Scene(grid, boundaries, case.fluid, settings, (disc,), initial_flow=UniformFlow((0.0, speed)),
                 coupling=CouplingSettings(wall_shear=case.wall_shear, sub_grid_time_scale=case.sub_grid_time_scale),
                 name=f"settling frame, {n} cells per d, Re {case.reynolds:g}")


def frame_drag_history(case: ChannelFrameCase) -> np.ndarray:
    """The held disc's drag coefficient at every step of a run of ``case``.

    Parameters
    ----------
    case : ChannelFrameCase
        The frame; it runs for max(10, round(duration/Δt)) steps of Δt = κ Δx²/ν.

    Returns
    -------
    numpy.ndarray
        C_d = 2 F_y/(ρ_f U² d) [1] after each step, shape (steps,), F_y [N/m] the fluid force on the disc along the
        flow and U [m/s] the frame's speed; entry k is the value after step k + 1, at time (k + 1) Δt [s].
    """
    scene = channel_frame_scene(case)
    simulation = CoupledSimulation(scene)
    steps = max(10, round(case.duration / scene.settings.time_step))
    dynamic = 0.5 * case.fluid.density * case.speed ** 2 * case.diameter
    history = np.empty(steps)
    for step in range(steps):
        report = simulation.advance()
        history[step] = report.forces.fluid_force[0, 1] / dynamic
    return history


RING_PERIOD = 4
"""Steps per period of the held Stokes frame's drag ring (docs/validation.md §7.2a: autocorrelation ≈ −0.9 at a lag of
2 steps, +0.99 at 4), the residue of pressure solves skipped when the predicted faces already meet D₀: with the held
path's iterative solve, and with its exact solve before it solved every step (2026-12-18). With the exact solve
(the default) there is no ring, and a window of whole periods is just a mean over the window."""


def trailing_window(history: np.ndarray, fraction: float = 0.1, period: int = RING_PERIOD) -> np.ndarray:
    """The last ``fraction`` of ``history``'s steps, rounded down to whole ``period``-step ring periods.

    Parameters
    ----------
    history : numpy.ndarray
        A per-step record, e.g. C_d [1] from :func:`frame_drag_history`.
    fraction : float
        Share of the steps in the window [1].
    period : int
        The window's length is a multiple of this many steps [1] (:data:`RING_PERIOD`), so its mean averages whole
        periods of the ring.

    Returns
    -------
    numpy.ndarray
        ``history[-m:]`` with m = ⌊fraction n/period⌋ period steps (n = ``len(history)``), in ``history``'s units.

    Raises
    ------
    ValueError
        If the window holds no whole period.
    """
    length = int(fraction * len(history)) // period * period
    if length < period:
        raise ValueError(f"{fraction:g} of {len(history)} steps holds no whole {period}-step period")
    return history[len(history) - length:]


def frame_drag_coefficient(case: ChannelFrameCase) -> tuple[float, float]:
    """(C_d, change of C_d over the last 10 % of the run) of the held disc [1]: the last step of
    :func:`frame_drag_history` (with a solve that skips, a sample of the held Stokes frame's ring; :func:`trailing_window`
    for a mean)."""
    history = frame_drag_history(case)
    return float(history[-1]), float(history[-1] - history[int(0.9 * len(history))])


def faxen_error(case: ChannelFrameCase, drag_coefficient: float) -> float:
    """The held disc's F/(μ U) = C_d Re/2 against Faxén's closed form for the frame's blockage 1/width, minus 1 [1]
    (``drag_coefficient`` C_d from :func:`frame_drag_coefficient`; meaningful as Re → 0)."""
    return drag_coefficient * case.reynolds / 2.0 / faxen_drag(1.0 / case.width) - 1.0


def faxen_drag(blockage: float) -> float:
    """F/(μ U) [1]: the Stokes drag per unit span of a cylinder translating at U midway between two parallel walls,
    fluid and walls at rest (in the cylinder's frame: :class:`ChannelFrameCase` as Re → 0).

    Faxén's series (Faxén 1946, as quoted by Ben Richou et al. 2005; docs/method.md, References):

        F/(μ U) = 4π / (−ln k − 0.9157 + 1.7244 k² − 1.7302 k⁴ + 2.4056 k⁶ − 4.5913 k⁸),

    with k = d/H ``blockage``, the diameter over the wall distance [1]. In a channel the walls bound the disturbance,
    so the limit exists (no Stokes paradox); by the fore–aft symmetry of the geometry the inertial correction is
    O(Re²).
    """
    k = blockage
    if not 0.0 < k < 1.0:
        raise ValueError(f"blockage d/H must lie in (0, 1), got {k}")
    return 4.0 * math.pi / (-math.log(k) - 0.9157 + 1.7244 * k**2 - 1.7302 * k**4 + 2.4056 * k**6 - 4.5913 * k**8)


def required_drag_coefficient(case: ChannelFrameCase) -> float:
    """The C_d at which the drag at Re carries the submerged weight, 2 W/(ρ_f U² d) [1]."""
    weight = _submerged_weight(case.diameter, case.particle_density, case.fluid)
    return 2.0 * weight / (case.fluid.density * case.speed ** 2 * case.diameter)


def terminal_reynolds(case: ChannelFrameCase, first: float = 13.0, second: float = 16.0, tolerance: float = 1e-3,
                      max_runs: int = 6) -> tuple[float, list[tuple[float, float]]]:
    """Re_t where C_d(Re) = 2 W/(ρ_f U² d), by the secant method on ln C_d − ln C_d,required against ln Re.

    Returns (Re_t, [(Re, C_d), ...] of every run). ``tolerance`` is relative on Re [1]."""
    runs: list[tuple[float, float]] = []

    def mismatch(reynolds: float) -> float:
        trial = replace(case, reynolds=reynolds)
        drag, _ = frame_drag_coefficient(trial)
        runs.append((reynolds, drag))
        return math.log(drag) - math.log(required_drag_coefficient(trial))

    x0, x1 = math.log(first), math.log(second)
    f0, f1 = mismatch(first), mismatch(second)
    for _ in range(max_runs - 2):
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        if abs(x2 - x1) < tolerance:
            return math.exp(x2), runs
        x0, f0 = x1, f1
        x1, f1 = x2, mismatch(math.exp(x2))
    return math.exp(x1 - f1 * (x1 - x0) / (f1 - f0)), runs
