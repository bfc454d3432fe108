"""The paper's incipient-motion case (SPEC.md §8): one mobile disc in the pocket of fixed bed discs.

Domain L × H = 6d × 5d, periodic in x with a mean pressure drop, no-slip floor at y = 0,
free-slip lid [choice]. Six fixed bed discs of diameter K = d touching the floor and each other,
centres at x = d/2, 3d/2, …, y = d/2; the mobile disc (specific gravity s) starts a small gap above
its pocket. Phase 1 settles it in still water; phase 2 switches on ΔP = r ρ_s g d at t = 0.

Every number is a parameter; the defaults are the paper's. Changing d or the resolution rescales
the domain, the grid and (when ``time_step`` is None) the Courant-limited time step consistently.

This module holds the case *definition* (a plain frozen dataclass the study service builds from
YAML) and the names and units of what a run records. The builder and the run loop live below.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from ..parameters import ContactParameters, GravityPlacement, PressureSettings


class ReferenceVelocity(Enum):
    """Which velocity U_ref enters F_D* = ½ρ_f C_d(Re) U_ref|U_ref| d (SPEC §8 [choice])."""

    CENTRE_HEIGHT = "centre_height"  # u at the particle-centre height, half a period upstream (default)
    MEAN_OVER_HEIGHT = "mean_over_height"  # mean u over the particle's height on that section


@dataclass(frozen=True)
class SettlingSettings:
    """Phase 1 (still water).

    speed_tolerance : mobile-disc speed below which it counts as at rest [in √(g d)] (default 1e-3).
    hold_time : how long the speed must stay below the tolerance [in √(d/g)] (default 1.0).
    max_time : give up settling after this time [s] (default 1.0); the run then fails.
    """

    speed_tolerance: float = 1.0e-3
    hold_time: float = 1.0
    max_time: float = 1.0


@dataclass(frozen=True)
class OnsetRule:
    """Event detection (SPEC §8).

    rotation_threshold : C1 when the disc's rotation about its downstream pivot exceeds this [deg]
        and the upstream contact has opened (default 1°).
    gamma_min_drag_fraction : γ = F_D*/F_D is only evaluated where |F_D| > this × F_G (default 0.05).
    release_margin_steps : after C2 the run goes on this many steps, then stops (default 100).
    """

    rotation_threshold: float = 1.0
    gamma_min_drag_fraction: float = 0.05
    release_margin_steps: int = 100


@dataclass(frozen=True)
class IncipientMotionCase:
    """Definition of one incipient-motion run. SI units unless stated.

    particle_diameter : d [m] (paper 0.01).
    specific_gravity : s = σ/ρ_f of the mobile disc (paper 2.5); bed discs have the same s.
    bed_diameter_ratio : K/d, bed-disc diameter over mobile-disc diameter (paper 1).
    fluid_density : ρ_f [kg/m³]. kinematic_viscosity : ν [m²/s]. gravity : |g| [m/s²].
    domain_length, domain_height : L, H in particle diameters (paper 6, 5).
    cells_per_diameter : d/Δx (paper 8 → 48 × 40).
    bed_particles : number of fixed bed discs (paper 6).
    pocket : the mobile disc sits between bed discs ``pocket`` and ``pocket + 1`` (1-based; paper 3).
    initial_gap : gap above the pocket at the start of settling, in d (default 0.05).
    pressure_drop_ratio : r = ΔP/(ρ_s g d) (paper 1.02), ρ_s the particle density [choice].
    time_step : Δt [s] (paper 2e-4); None = Courant-limited from ``courant_number``.
    courant_number : when ``time_step`` is None, Δt = courant_number · Δx / √(ΔP/ρ_f) (the paper's
        Δt is 0.08 on this scale); the run still checks max|u|Δt/Δx ≤ 1 every step.
    forcing_steps : maximum number of forcing steps (paper 2000).
    gravity_placement : SPEC §2 choice. reference_velocity : SPEC §8 choice.
    contact, pressure, settling, onset : nested settings.
    snapshot_interval : write field snapshots every this many forcing steps (0 = none).
    """

    particle_diameter: float = 0.01
    specific_gravity: float = 2.5
    bed_diameter_ratio: float = 1.0
    fluid_density: float = 1000.0
    kinematic_viscosity: float = 1.0e-6
    gravity: float = 9.8
    domain_length: float = 6.0
    domain_height: float = 5.0
    cells_per_diameter: int = 8
    bed_particles: int = 6
    pocket: int = 3
    initial_gap: float = 0.05
    pressure_drop_ratio: float = 1.02
    time_step: float | None = 2.0e-4
    courant_number: float = 0.08
    forcing_steps: int = 2000
    gravity_placement: GravityPlacement = GravityPlacement.PARTICLE_EQUATION
    reference_velocity: ReferenceVelocity = ReferenceVelocity.CENTRE_HEIGHT
    contact: ContactParameters = field(default_factory=ContactParameters)
    pressure: PressureSettings = field(default_factory=PressureSettings)
    settling: SettlingSettings = field(default_factory=SettlingSettings)
    onset: OnsetRule = field(default_factory=OnsetRule)
    snapshot_interval: int = 0


TIME_SERIES_UNITS: dict[str, str] = {
    # name: unit — one row per forcing step; the contract between the run, io and mics_study.
    "step": "1",
    "time": "s",
    "time_normalised": "1 (t/sqrt(d/g))",
    "drag": "N/m",  # F_D = f_x of eq. (15)
    "lift": "N/m",  # F_L = f_y
    "submerged_weight": "N/m",  # |F_G| = (σ − ρ_f) g π d²/4
    "drag_normalised": "1 (F_D/|F_G|)",
    "lift_normalised": "1 (F_L/|F_G|)",
    "rolling_criterion": "1 (D/|F_G|)",  # D = F_D cos α + (F_L − F_G) sin α, eq. (17)
    "rolling_criterion_equilibrium": "1 (D*/|F_G|)",  # D* with F_D* from eq. (16)
    "equilibrium_drag": "N/m",  # F_D*
    "gamma": "1",  # F_D*/F_D (NaN where |F_D| is below the threshold)
    "reference_velocity": "m/s",  # U_ref
    "reynolds": "1",  # |U_ref| d/ν
    "support_force_upstream": "N/m",  # normal contact force from the upstream pocket disc
    "support_force_downstream": "N/m",  # from the downstream pocket disc
    "pivot_angle": "rad",  # angle from vertical of the line downstream contact → centre
    "rotation_about_pivot": "rad",  # rotation of that line since t = 0 (positive downstream)
    "position_x": "m",
    "position_y": "m",
    "velocity_x": "m/s",
    "velocity_y": "m/s",
    "angle": "rad",
    "angular_velocity": "rad/s",
    "bed_shear_stress": "Pa",
    "shields": "1",
    "pressure_outer_iterations": "1",
    "pressure_inner_iterations": "1",
    "max_divergence": "1/s",
    "max_courant": "1",
}

EVENT_NAMES: tuple[str, ...] = ("t_D", "t_D_star", "t_C1", "t_C2")
"""Event times [s] after the forcing starts; NaN when the event did not happen in the run."""


# ---------------------------------------------------------------------------------------------
# Geometry and scales
# ---------------------------------------------------------------------------------------------

import math  # noqa: E402

import numpy as np  # noqa: E402

from ..boundary import BoundaryConditions, Side  # noqa: E402
from ..grid import Grid  # noqa: E402
from ..parameters import FluidProperties  # noqa: E402
from ..state import ParticleSet  # noqa: E402


@dataclass(frozen=True)
class IncipientMotionSetup:
    """Everything a run needs, derived from an :class:`IncipientMotionCase` by :func:`build`.

    grid : the Cartesian grid (L = domain_length·d, H = domain_height·d, d/Δx = cells_per_diameter).
    settling_boundaries : periodic x without pressure drop, no-slip floor, free-slip lid.
    forcing_boundaries : the same with ΔP = r ρ_s g d along x.
    fluid : water properties and gravity (0, −g).
    particles : bed discs (fixed) followed by the mobile disc, at their initial positions.
    mobile_index, upstream_index, downstream_index : indices into ``particles`` of the mobile disc
        and of the two bed discs forming its pocket (upstream = smaller x).
    time_step : Δt [s]. pressure_drop : ΔP [Pa]. submerged_weight : |F_G| [N/m].
    time_scale : √(d/g) [s]. velocity_scale : √(g d) [m/s].
    """

    grid: Grid
    settling_boundaries: BoundaryConditions
    forcing_boundaries: BoundaryConditions
    fluid: FluidProperties
    particles: ParticleSet
    mobile_index: int
    upstream_index: int
    downstream_index: int
    time_step: float
    pressure_drop: float
    submerged_weight: float
    time_scale: float
    velocity_scale: float


def pocket_height(diameter: float, bed_diameter: float) -> float:
    """Height [m] of the centre of a disc of ``diameter`` resting on two touching bed discs of
    ``bed_diameter`` above the bed-disc centres: √(((d + K)/2)² − (K/2)²)."""
    return math.sqrt((0.5 * (diameter + bed_diameter)) ** 2 - (0.5 * bed_diameter) ** 2)


def pressure_drop(case: IncipientMotionCase) -> float:
    """ΔP = r ρ_s g d [Pa] with ρ_s the particle density (SPEC §8 [choice])."""
    particle_density = case.specific_gravity * case.fluid_density
    return case.pressure_drop_ratio * particle_density * case.gravity * case.particle_diameter


def time_step(case: IncipientMotionCase) -> float:
    """Δt [s]: ``case.time_step`` if set, else ``courant_number`` · Δx / U_P with the pressure-drop
    velocity U_P = √(ΔP/ρ_f). (The paper's Δt = 2e-4 s at 8 cells per diameter is a Courant number
    of 0.08 on U_P = 0.5 m/s.)"""
    if case.time_step is not None:
        return case.time_step
    dx = case.particle_diameter / case.cells_per_diameter
    velocity = math.sqrt(max(pressure_drop(case), 1e-300) / case.fluid_density)
    return case.courant_number * dx / velocity


def build(case: IncipientMotionCase) -> IncipientMotionSetup:
    """Grid, boundaries, particles and scales of the incipient-motion case (SPEC §8)."""
    d = case.particle_diameter
    bed_d = case.bed_diameter_ratio * d
    length, height = case.domain_length * d, case.domain_height * d
    nx = round(case.domain_length * case.cells_per_diameter)
    ny = round(case.domain_height * case.cells_per_diameter)
    if not math.isclose(nx, case.domain_length * case.cells_per_diameter, abs_tol=1e-9):
        raise ValueError(
            f"domain_length × cells_per_diameter must be a whole number of cells, got {case.domain_length} × {case.cells_per_diameter}"
        )
    if not math.isclose(ny, case.domain_height * case.cells_per_diameter, abs_tol=1e-9):
        raise ValueError(
            f"domain_height × cells_per_diameter must be a whole number of cells, got {case.domain_height} × {case.cells_per_diameter}"
        )
    if case.bed_particles * bed_d > length * (1 + 1e-12):
        raise ValueError(
            f"{case.bed_particles} bed discs of {bed_d} m do not fit in a domain of length {length} m"
        )
    if not 1 <= case.pocket < case.bed_particles:
        raise ValueError(f"pocket must lie between bed discs 1 and {case.bed_particles}, got {case.pocket}")
    grid = Grid(nx, ny, length, height)
    settling = BoundaryConditions(Side.periodic(), Side.periodic(), Side.no_slip(), Side.free_slip())
    drop = pressure_drop(case)
    forcing = settling.with_pressure_drop(drop)
    fluid = FluidProperties(case.fluid_density, case.kinematic_viscosity, (0.0, -case.gravity))

    bed_x = 0.5 * bed_d + bed_d * np.arange(case.bed_particles)
    bed = np.column_stack([bed_x, np.full(case.bed_particles, 0.5 * bed_d)])
    upstream, downstream = case.pocket - 1, case.pocket
    mobile_x = 0.5 * (bed_x[upstream] + bed_x[downstream])
    mobile_y = 0.5 * bed_d + pocket_height(d, bed_d) + case.initial_gap * d
    if mobile_y + 0.5 * d >= height:
        raise ValueError("the mobile disc does not fit below the lid")
    positions = np.vstack([bed, [[mobile_x, mobile_y]]])
    diameters = np.concatenate([np.full(case.bed_particles, bed_d), [d]])
    density = case.specific_gravity * case.fluid_density
    fixed = np.concatenate([np.ones(case.bed_particles, dtype=bool), [False]])
    particles = ParticleSet.from_discs(positions, diameters, density, fixed)

    weight = (density - case.fluid_density) * case.gravity * 0.25 * math.pi * d**2
    return IncipientMotionSetup(
        grid=grid,
        settling_boundaries=settling,
        forcing_boundaries=forcing,
        fluid=fluid,
        particles=particles,
        mobile_index=case.bed_particles,
        upstream_index=upstream,
        downstream_index=downstream,
        time_step=time_step(case),
        pressure_drop=drop,
        submerged_weight=weight,
        time_scale=math.sqrt(d / case.gravity),
        velocity_scale=math.sqrt(case.gravity * d),
    )
