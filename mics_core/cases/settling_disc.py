"""A free disc settling from rest in a closed box: the standard 2-D sedimentation benchmark.

Geometry and fluid of Glowinski, Pan, Hesla, Joseph & Périaux (2001, J. Comput. Phys. 169, §5.1) and Wan &
Turek (2006): a box of 2 cm × 6 cm with no-slip walls, fluid ρ_f = 1000 kg/m³ and ν = 1e-5 m²/s (0.1 cm²/s),
g = 9.81 m/s² downwards, a disc of d = 0.25 cm and σ = 1250 kg/m³ released at rest at (1 cm, 4 cm). The disc
accelerates to a maximum speed at t ≈ 0.5 s and then slows as it nears the floor; the published maximum particle
Reynolds number Re_max = d max|v| / ν is ≈ 17.3 as we read it (docs/validation.md §7.4: read with the particle's
density instead it would be 13.84 in this Re). The release point lies on the box's symmetry line, so the exact
motion is vertical with ω = 0.

Everything is SI (per metre of span). The run records the disc's velocity, position and angular velocity
every step and returns Re(t), Re_max and the symmetry residues (lateral drift, |ω| d/|v|).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..boundary import BoundaryConditions, Side
from ..coupled_simulation import CoupledSimulation, Recorder
from ..coupling import CouplingScheme, advection_splitting_for
from ..grid import Grid, whole_cells
from ..parameters import AdvectionRate, FluidProperties, PressureSettings, SolverSettings, require_enums
from ..rigid_constraint import CouplingSettings, WallShearModel
from ..scene import Disc, Scene
from .incipient_diagnostics import particle_reynolds, velocity_scale as velocity_scale_of

PUBLISHED_MAXIMUM_REYNOLDS = 17.3
"""Re_max of the benchmark, ≈ 17.3 (Glowinski et al. 2001; Wan & Turek 2006), read as d max|v|/ν [1]."""


@dataclass(frozen=True)
class SettlingDiscCase:
    """One settling run.

    cells_per_diameter : d/Δx (the box is 8 d × 24 d, so it must make whole cells) [1].
    viscous_number : κ = ν Δt/Δx² (default 1/12) [1]; ``time_step`` overrides it [s].
    duration : simulated time [s] (default 0.7: the speed maximum is at ≈ 0.53 s).
    start_offset : release point shifted by this many cells from (1 cm, 4 cm), (x, y) [1]: (0, 0) puts the
        centre on a grid node (the box's symmetry line), (0.5, 0.5) on a cell centre.
    coupling_scheme : particle coupling.
    diameter [m], particle_density [kg/m³], fluid : the benchmark's values.
    width, height : box [m]. release : (x, y) of the centre [m].
    sub_grid_time_scale : τ [s] of the constrained coupling's sub-grid terms
        (:attr:`~mics_core.rigid_constraint.CouplingSettings.sub_grid_time_scale`; default None: τ = Δt).
    advection_rate : how the advection rate is taken from the QSI sweeps (:class:`~mics_core.parameters.AdvectionRate`;
        default the paper's semi-Lagrangian rate).
    wall_shear : wall-shear model of the constrained coupling (:class:`~mics_core.rigid_constraint.WallShearModel`;
        default ``CONTINUOUS``).
    """

    cells_per_diameter: int = 16
    viscous_number: float = 1.0 / 12.0
    time_step: float | None = None
    duration: float = 0.7
    start_offset: tuple[float, float] = (0.0, 0.0)
    coupling_scheme: CouplingScheme = CouplingScheme.CONSTRAINED
    diameter: float = 0.0025
    particle_density: float = 1250.0
    fluid: FluidProperties = field(default_factory=lambda: FluidProperties(1000.0, 1.0e-5, (0.0, -9.81)))
    width: float = 0.02
    height: float = 0.06
    release: tuple[float, float] = (0.01, 0.04)
    sub_grid_time_scale: float | None = None
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN
    wall_shear: WallShearModel = CouplingSettings().wall_shear

    def __post_init__(self) -> None:
        require_enums(self)

    @property
    def spacing(self) -> float:
        """Δx [m]."""
        return self.diameter / self.cells_per_diameter

    def resolved_time_step(self) -> float:
        """Δt [s]: ``time_step`` or κ Δx²/ν."""
        return self.time_step if self.time_step is not None else self.viscous_number * self.spacing ** 2 / self.fluid.kinematic_viscosity


@dataclass
class SettlingDiscResult:
    """Time series (one row per step) and the benchmark's numbers.

    time [s], velocity (steps, 2) [m/s], position (steps, 2) [m], angular_velocity [rad/s], reynolds [1].
    maximum_reynolds : max over the run of ρ_f d |v|/μ [1]. time_of_maximum [s].
    lateral_drift : max |x − x₀| / d [1]. maximum_spin : max |ω| d / |v| over the steps with |v| > 10 % of its
    maximum [1]. iterations : mean body-velocity iterations per step (constrained coupling) [1].
    """

    case: SettlingDiscCase
    time: np.ndarray
    velocity: np.ndarray
    position: np.ndarray
    angular_velocity: np.ndarray
    reynolds: np.ndarray
    maximum_reynolds: float
    time_of_maximum: float
    lateral_drift: float
    maximum_spin: float
    iterations: float
    steps: int
    cells: int
    wall_time: float


_BENCHMARK = SettlingDiscCase()
PUBLISHED_MAXIMUM_REYNOLDS_PARTICLE_DENSITY_READING = (PUBLISHED_MAXIMUM_REYNOLDS * _BENCHMARK.fluid.density
                                                       / _BENCHMARK.particle_density)
"""The published 17.3 read as σ max|v| d/μ (the particle's density σ, σ/ρ_f = 1.25), expressed as ρ_f max|v| d/μ:
13.84 [1]. Unverified: read as ρ_f U d/μ, 17.3 needs a drag coefficient below the unconfined cylinder's at the speed
maximum although the walls only add drag, and one public reproduction of this case compares on the particle-density
basis; the original papers could not be checked (docs/validation.md §7.4)."""


def build(case: SettlingDiscCase) -> Scene:
    """The :class:`~mics_core.scene.Scene` of ``case``: the closed no-slip box and the one free disc."""
    h = case.spacing
    grid = Grid(whole_cells(case.width, h, "the box width [m]"), whole_cells(case.height, h, "the box height [m]"),
                case.width, case.height)
    walls = BoundaryConditions(Side.no_slip(), Side.no_slip(), Side.no_slip(), Side.no_slip())
    centre = (case.release[0] + case.start_offset[0] * h, case.release[1] + case.start_offset[1] * h)
    velocity_scale = velocity_scale_of(case.diameter, abs(case.fluid.gravity[1]))
    settings = SolverSettings(time_step=case.resolved_time_step(),
                              pressure=PressureSettings(divergence_tolerance=1e-6 * velocity_scale / h),
                              advection_splitting=advection_splitting_for(case.coupling_scheme),
                              advection_rate=case.advection_rate)
    return Scene(grid, walls, case.fluid, settings, (Disc(centre, case.diameter, case.particle_density),),
                 coupling_scheme=case.coupling_scheme,
                 coupling=CouplingSettings(wall_shear=case.wall_shear, sub_grid_time_scale=case.sub_grid_time_scale),
                 name=f"settling disc, {case.cells_per_diameter} cells per d")


def run(case: SettlingDiscCase) -> SettlingDiscResult:
    """Run ``case`` (guards as every run loop: viscous bound, Courant, finite values, C-HSMAC convergence)."""
    import time as _time

    scene = build(case)
    simulation = CoupledSimulation(scene)
    recorder = Recorder(lambda sim, report: {
        "time": sim.state.time, "velocity_x": sim.particles.velocity[0, 0], "velocity_y": sim.particles.velocity[0, 1],
        "position_x": sim.particles.position[0, 0], "position_y": sim.particles.position[0, 1],
        "angular_velocity": sim.particles.angular_velocity[0],
        "iterations": report.constraint.iterations if report.constraint is not None else 1})
    simulation.add_observer(recorder)
    steps = max(1, math.ceil(case.duration / scene.settings.time_step - 1e-9))
    x0 = simulation.particles.position[0, 0]
    start = _time.perf_counter()
    simulation.run(steps=steps)
    wall = _time.perf_counter() - start
    rows = recorder.as_arrays()
    time = rows["time"]
    velocity = np.column_stack([rows["velocity_x"], rows["velocity_y"]])
    position = np.column_stack([rows["position_x"], rows["position_y"]])
    spin = rows["angular_velocity"]
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    reynolds = particle_reynolds(speed, case.diameter, case.fluid.kinematic_viscosity)
    k = int(np.argmax(reynolds))
    moving = speed > 0.1 * speed.max()
    return SettlingDiscResult(
        case=case, time=time, velocity=velocity, position=position, angular_velocity=spin, reynolds=reynolds,
        maximum_reynolds=float(reynolds[k]), time_of_maximum=float(time[k]),
        lateral_drift=float(np.abs(position[:, 0] - x0).max() / case.diameter),
        maximum_spin=float(np.max(np.abs(spin[moving]) * case.diameter / speed[moving])) if moving.any() else math.nan,
        iterations=float(rows["iterations"].mean()), steps=steps, cells=scene.grid.cells, wall_time=wall)
