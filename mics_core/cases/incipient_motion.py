"""The paper's incipient-motion case (docs/method.md §8): one mobile disc in the pocket of fixed bed discs.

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

import math
import numbers
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Callable

import numpy as np

from . import incipient_diagnostics as _diag
from ..boundary import BoundaryConditions, Side
from ..coupled_simulation import CoupledSimulation, Recorder, SnapshotRecorder
from ..coupling import advection_splitting_for, CoupledStepReport, CouplingScheme
from ..forcing import Forcing, Ramp, Sinusoid
from ..grid import Grid, whole_cells
from ..parameters import (AdvectionRate, ContactParameters, FluidProperties, GravityPlacement, PressureSettings,
                          SolverSettings, require_enums, require_positive, require_whole_number)
from ..particles import mixture_momentum
from ..rigid_constraint import CouplingSettings
from ..scene import Scene, discs_from
from ..simulation import SimulationDiverged
from ..steadiness import (PeriodicityCheck, SteadinessCheck, SteadinessCriterion, check_periodicity, check_steadiness,
                          last_period_peak)
from ..state import FlowState, ParticleSet


class ReferenceVelocity(Enum):
    """Which velocity U_ref enters F_D* = ½ρ_f C_d(Re) U_ref|U_ref| d (docs/method.md §8 [choice])."""

    CENTRE_HEIGHT = "centre_height"  # u at the particle-centre height, half a period upstream (default)
    MEAN_OVER_HEIGHT = "mean_over_height"  # mean u over the particle's height on that section


@dataclass(frozen=True)
class SettlingSettings:
    """Phase 1 (still water).

    speed_tolerance : mobile-disc speed below which it counts as at rest [in √(g d)] (default 1e-3).
    hold_time : how long the speed must stay below the tolerance [in √(d/g)] (default 1.0).
    max_time : give up settling after this time [s] (default 1.0); the run then fails.
    coupling_scheme : coupling order while settling; None (default) = the case's ``coupling_scheme``.
        Settling with the paper's order and forcing with another separates the effect of the scheme on
        the onset from its effect on the settled state (docs/validation.md §4.5).
    force_tolerance : None (default) or a fraction of |F_G| [1]: the grain also counts as at rest only while both
        components of the fluid force on it are below this. The speed alone ends the settling before the residual
        settling flow's force has decayed at fine grids (docs/validation.md §7.5: +1.6 % of F_G at 48 cells per d
        after the default hold, below 0.3 % after 10 √(d/g)).
    """

    speed_tolerance: float = 1.0e-3
    hold_time: float = 1.0
    max_time: float = 1.0
    coupling_scheme: CouplingScheme | None = None
    force_tolerance: float | None = None

    def __post_init__(self) -> None:
        require_enums(self)
        require_positive(self, "speed_tolerance", "√(g d)")
        require_positive(self, "hold_time", "√(d/g)", allow_zero=True)
        require_positive(self, "max_time", "s")
        if self.force_tolerance is not None:
            require_positive(self, "force_tolerance", "1")


@dataclass(frozen=True)
class OnsetRule:
    """Event detection (docs/method.md §8).

    rotation_threshold : C1 when the disc's rotation about its downstream pivot exceeds this [deg]
        and the upstream contact has opened (default 1°).
    gamma_min_drag_fraction : γ = F_D*/F_D is only evaluated where |F_D| > this × F_G (default 0.05).
    release_margin_steps : after C2 the run goes on this many steps, then stops (default 100).
    """

    rotation_threshold: float = 1.0
    gamma_min_drag_fraction: float = 0.05
    release_margin_steps: int = 100

    def __post_init__(self) -> None:
        require_positive(self, "rotation_threshold", "deg")
        require_positive(self, "gamma_min_drag_fraction", "1", allow_zero=True)
        require_whole_number(self, "release_margin_steps", minimum=0)


class ForcingProtocol(Enum):
    """How the pressure drop is applied after settling (docs/method.md §8d)."""

    IMPULSIVE = "impulsive"  # ΔP = r ρ_s g d switched on at t = 0 (the paper's)
    RAMP = "ramp"  # ΔP rising linearly from 0 at a given rate, capped at r ρ_s g d
    HOLD_RELEASE = "hold_release"  # grain held while the flow becomes steady at r ρ_s g d, then released
    OSCILLATORY = "oscillatory"  # ΔP = ρ_s g d [r + a sin(2π t/T)]
    HOLD_OSCILLATORY = "hold_oscillatory"  # grain held while the oscillatory flow becomes periodic, then released

    @property
    def holds_grain(self) -> bool:
        """The grain is held fixed while the flow develops (HOLD_RELEASE, HOLD_OSCILLATORY)."""
        return self in (ForcingProtocol.HOLD_RELEASE, ForcingProtocol.HOLD_OSCILLATORY)

    @property
    def oscillates(self) -> bool:
        """ΔP(t) = ρ_s g d [r + a sin(2π t/T)] (OSCILLATORY, HOLD_OSCILLATORY)."""
        return self in (ForcingProtocol.OSCILLATORY, ForcingProtocol.HOLD_OSCILLATORY)


@dataclass(frozen=True)
class ForcingSettings:
    """The forcing protocol and its parameters (dimensionless unless stated; time in √(d/g)).

    protocol : :class:`ForcingProtocol` (default ``IMPULSIVE``, the paper's).
    ramp_rate : RAMP: dr/dt of the ratio r = ΔP/(ρ_s g d) per √(d/g) [1]; the ramp stops at the case's
        ``pressure_drop_ratio``.
    oscillation_amplitude : OSCILLATORY, HOLD_OSCILLATORY: a, in units of ρ_s g d [1]; the mean is the case's ratio.
    oscillation_period : OSCILLATORY, HOLD_OSCILLATORY: T [√(d/g)].
    release_window : HOLD_RELEASE, HOLD_OSCILLATORY: W, how long the released grain is watched [√(d/g)].
    steadiness_window : HOLD_RELEASE: the trailing window of the steadiness test [√(d/g)].
    stress_tolerance, flux_tolerance : HOLD_RELEASE: tolerances of the steadiness test [1]
        (:mod:`mics_core.steadiness`). HOLD_OSCILLATORY: ``flux_tolerance`` is the largest change of the domain
        momentum from one period to the next, relative to its largest magnitude.
    moment_tolerance : HOLD_OSCILLATORY: the largest change of the held grain's D_m/|F_G| from one period to the
        next [1] (with ``flux_tolerance``, the periodicity test of :func:`mics_core.steadiness.check_periodicity`).
        Default 2e-4: a transient decaying over τ still has ≈ change · e^{−T/τ}/(1 − e^{−T/τ}) to go, ≈ 3× the change
        for T = τ/3, so 2e-4 keeps that below ≈ 0.2 % of a threshold amplitude (dD_m/da ≳ 2), a tenth of the
        search's 2 %.
    max_hold_time : HOLD_RELEASE, HOLD_OSCILLATORY: give up (``SteadinessNotReached``) after holding this long [√(d/g)]
        (HOLD_OSCILLATORY: at least two wave periods, the least the periodicity test needs).
    check_interval : HOLD_RELEASE: test steadiness every this many steps (HOLD_OSCILLATORY tests at every period end).
    """

    protocol: ForcingProtocol = ForcingProtocol.IMPULSIVE
    ramp_rate: float = 0.01
    oscillation_amplitude: float = 0.0
    oscillation_period: float = 10.0
    release_window: float = 10.0
    steadiness_window: float = 5.0
    stress_tolerance: float = 0.01
    flux_tolerance: float = 0.01
    max_hold_time: float = 200.0
    check_interval: int = 50
    moment_tolerance: float = 2e-4

    def __post_init__(self) -> None:
        require_enums(self)
        positive = ("oscillation_period", "release_window", "steadiness_window", "stress_tolerance",
                    "flux_tolerance", "max_hold_time", "moment_tolerance")
        for name in positive:
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"forcing.{name} must be positive and finite, got {value}")
        if self.protocol is ForcingProtocol.RAMP and not (self.ramp_rate > 0.0 and math.isfinite(self.ramp_rate)):
            raise ValueError(f"forcing.ramp_rate must be positive and finite, got {self.ramp_rate}")
        if self.check_interval < 1:
            raise ValueError(f"forcing.check_interval must be ≥ 1 step, got {self.check_interval}")
        if self.protocol is ForcingProtocol.HOLD_OSCILLATORY and self.max_hold_time < 2.0 * self.oscillation_period:
            raise ValueError(f"forcing.max_hold_time ({self.max_hold_time:g} √(d/g)) must be at least two wave periods "
                             f"(2 × {self.oscillation_period:g} √(d/g)): periodicity compares one period with the one before")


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
    initial_gap : gap above the pocket at the start of settling, in d (default 0.05); with asperities
        (``contact.asperity_height``) measured from where the contact surfaces touch.
    pressure_drop_ratio : r = ΔP/(ρ_s g d) (paper 1.02), ρ_s the particle density [choice].
    time_step : Δt [s] (paper 2e-4); None = Courant-limited from ``courant_number``.
    courant_number : when ``time_step`` is None, Δt = courant_number · Δx / √(ΔP/ρ_f) (the paper's
        Δt is 0.08 on this scale); the run still checks max|u|Δt/Δx ≤ 1 every step.
    forcing_steps : maximum number of forcing steps (paper 2000).
    gravity_placement : docs/method.md §2 choice. reference_velocity : docs/method.md §8 choice.
    coupling_scheme : the constrained coupling (default), the paper's order (``PAPER``) or the rigid
        predictor (:class:`mics_core.coupling.CouplingScheme`, docs/method.md §8b).
    viscous_number : when ``time_step`` is None, Δt is also at most κ Δx²/ν with κ = viscous_number
        (default 1/12; small grains and viscous fluids are viscosity-limited) [1].
    forcing : the forcing protocol (:class:`ForcingSettings`; default the paper's impulsive start).
    contact, pressure, settling, onset : nested settings.
    snapshot_interval : write field snapshots every this many forcing steps (0 = none).
    coupling : settings of the constrained coupling (:class:`~mics_core.rigid_constraint.CouplingSettings`); None
        (default) = its defaults.
    advection_rate : how the advection rate is taken from the QSI sweeps (:class:`~mics_core.parameters.AdvectionRate`;
        default the paper's semi-Lagrangian rate).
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
    viscous_number: float = 1.0 / 12.0
    forcing_steps: int = 2000
    gravity_placement: GravityPlacement = GravityPlacement.PARTICLE_EQUATION
    reference_velocity: ReferenceVelocity = ReferenceVelocity.CENTRE_HEIGHT
    coupling_scheme: CouplingScheme = CouplingScheme.CONSTRAINED
    contact: ContactParameters = field(default_factory=ContactParameters)
    pressure: PressureSettings = field(default_factory=PressureSettings)
    settling: SettlingSettings = field(default_factory=SettlingSettings)
    onset: OnsetRule = field(default_factory=OnsetRule)
    forcing: ForcingSettings = field(default_factory=ForcingSettings)
    snapshot_interval: int = 0
    coupling: CouplingSettings | None = None
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN

    def __post_init__(self) -> None:
        require_enums(self)
        for name, kind in (("contact", ContactParameters), ("pressure", PressureSettings),
                           ("settling", SettlingSettings), ("onset", OnsetRule), ("forcing", ForcingSettings)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"IncipientMotionCase.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if self.coupling is not None and not isinstance(self.coupling, CouplingSettings):
            raise ValueError(f"IncipientMotionCase.coupling must be a CouplingSettings or None, got {self.coupling!r}")
        for name, unit in (("particle_diameter", "m"), ("bed_diameter_ratio", "1"), ("fluid_density", "kg/m³"),
                           ("kinematic_viscosity", "m²/s"), ("gravity", "m/s², the magnitude |g|"),
                           ("domain_length", "particle diameters"), ("domain_height", "particle diameters"),
                           ("courant_number", "1"), ("viscous_number", "1")):
            require_positive(self, name, unit)
        require_positive(self, "pressure_drop_ratio", "1", allow_zero=True)
        s = self.specific_gravity
        if not (isinstance(s, numbers.Real) and math.isfinite(s) and s > 1.0):
            raise ValueError(f"IncipientMotionCase.specific_gravity must be a finite number > 1 [1] (a grain heavier "
                             f"than the fluid, or it cannot rest in its pocket), got {self.specific_gravity!r}")
        if self.time_step is not None:
            require_positive(self, "time_step", "s")
        gap = self.initial_gap  # a small overlap (< the contact's overlap limit) may start a grain already pressed in
        if not (isinstance(gap, numbers.Real) and math.isfinite(gap) and gap > -self.contact.overlap_limit):
            raise ValueError(f"IncipientMotionCase.initial_gap must be a finite number > "
                             f"−{self.contact.overlap_limit:g} (the contact's overlap_limit) [particle diameters], "
                             f"got {gap!r}")
        require_whole_number(self, "cells_per_diameter")
        require_whole_number(self, "bed_particles", minimum=2)
        require_whole_number(self, "pocket")
        require_whole_number(self, "forcing_steps")
        require_whole_number(self, "snapshot_interval", minimum=0)


def case_momentum_x(simulation: CoupledSimulation) -> float:
    """P_x [kg/s], the x-momentum of the fluid and the particles per metre of span, in the representation of the
    simulation's coupling (docs/method.md §8, the bed-stress budget).

    Constrained coupling: ρ_f Σ (u − α R) ΔV + Σ_k m_k u_k (:func:`mics_core.particles.mixture_momentum`). A partly
    covered cell there holds the fluid's part and the body's part of its velocity side by side (u = φ + α R), so
    Σ ρ u ΔV would count its fluid at the mixture density, and the density of a fixed disc, on which the flow does not
    depend, would enter the budget. The paper's order and the rigid predictor carry the one-fluid mixture velocity:
    Σ ρ u ΔV (:func:`~mics_core.cases.incipient_diagnostics.domain_momentum_x`). With every particle at rest the
    constrained value is ρ_f Σ u ΔV (R = 0), computed so.
    """
    state, grid = simulation.state, simulation.grid
    if simulation.coupling_scheme is not CouplingScheme.CONSTRAINED:
        return _diag.domain_momentum_x(state.velocity, state.density, grid)
    particles = simulation.particles
    if not (particles.velocity.any() or particles.angular_velocity.any()):
        return float(simulation.fluid.density * grid.interior(state.velocity[0]).sum() * grid.cell_volume)
    return float(mixture_momentum(simulation.workspace.coverage, particles, state.velocity,
                                  simulation.fluid.density)[0])


TIME_SERIES_UNITS: dict[str, str] = {
    # name: unit — one row per forcing step; the contract between the run, io and mics_study.
    "step": "1",
    "time": "s",
    "time_normalised": "1 (t/sqrt(d/g))",
    "pressure_drop": "Pa",  # ΔP(t) of the forcing schedule at the row's time (constant for impulsive and hold_release)
    "drag": "N/m",  # F_D = f_x of the coupling's force (constrained: docs/method.md §8b; paper: eq. 15)
    "lift": "N/m",  # F_L = f_y
    "drag_equation_15": "N/m",  # x-component of the paper's eq. (15) from the same step
    "lift_equation_15": "N/m",  # its y-component
    "drag_momentum_exchange": "N/m",  # §5.3 momentum-exchange force; the same as drag under the constrained coupling
    "lift_momentum_exchange": "N/m",  # its y-component
    "submerged_weight": "N/m",  # |F_G| = (σ − ρ_f) g π d²/4
    "drag_normalised": "1 (F_D/|F_G|)",
    "lift_normalised": "1 (F_L/|F_G|)",
    "rolling_criterion": "1 (D/|F_G|)",  # D = F_D cos α + (F_L − F_G) sin α, eq. (17)
    "rolling_criterion_equilibrium": "1 (D*/|F_G|)",  # D* with F_D* from eq. (16)
    "fluid_torque": "N",  # m_f of eq. (14) on the mobile disc, counter-clockwise positive (per metre of span)
    "rolling_criterion_with_torque": "1 (D_m/|F_G|)",  # D_m = D − 2 m_f/d: the moment balance including m_f
    "equilibrium_drag": "N/m",  # F_D*
    "gamma": "1",  # F_D*/F_D (NaN where |F_D| is below the threshold)
    "reference_velocity": "m/s",  # U_ref
    "reynolds": "1",  # |U_ref| d/ν
    "support_force_upstream": "N/m",  # normal contact force from the upstream pocket disc
    "support_force_downstream": "N/m",  # from the downstream pocket disc
    "support_force_bed": "N/m",  # summed over every bed disc (the pocket discs and the others): release C2
    "pivot_angle": "rad",  # angle from vertical of the line downstream contact → centre
    "rotation_about_pivot": "rad",  # rotation of that line since t = 0 (positive downstream)
    "position_x": "m",
    "position_y": "m",
    "velocity_x": "m/s",
    "velocity_y": "m/s",
    "angle": "rad",
    "angular_velocity": "rad/s",
    "momentum_x": "kg/s",  # x-momentum of fluid and particles per metre of span (case_momentum_x; bed-stress budget)
    "bed_shear_stress": "Pa",
    "shields": "1",
    "pressure_outer_iterations": "1",
    "pressure_inner_iterations": "1",
    "max_divergence": "1/s",
    "max_courant": "1",
}

EVENT_NAMES: tuple[str, ...] = ("t_D", "t_D_star", "t_D_torque", "t_C1", "t_C2")
"""Event times [s] after the forcing starts; NaN when the event did not happen in the run."""


# ---------------------------------------------------------------------------------------------
# Geometry and scales
# ---------------------------------------------------------------------------------------------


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


def pocket_height(diameter: float, bed_diameter: float, asperity_height: float = 0.0) -> float:
    """Height [m] of the centre of a disc of ``diameter`` resting on two touching bed discs of
    ``bed_diameter`` above the bed-disc centres: √(((d + K)/2 + 2h)² − (K/2)²), h the contacts' asperity height
    (:class:`~mics_core.parameters.ContactParameters`; the contact surfaces touch, the discs do not)."""
    return math.sqrt((0.5 * (diameter + bed_diameter) + 2.0 * asperity_height) ** 2 - (0.5 * bed_diameter) ** 2)


def pressure_drop_for(ratio: float, specific_gravity: float, fluid_density: float, gravity: float,
                      particle_diameter: float) -> float:
    """ΔP = ratio · ρ_s g d [Pa], ρ_s = s ρ_f the particle density [kg/m³], |g| [m/s²], d [m] (docs/method.md §8
    [choice]); ``ratio`` = 1 gives the unit ρ_s g d."""
    return ratio * specific_gravity * fluid_density * gravity * particle_diameter


def pressure_drop_of(case: IncipientMotionCase, ratio: float) -> float:
    """ΔP = ratio · ρ_s g d [Pa] of the case's grain for a pressure-drop ratio (or wave amplitude) ``ratio`` [1]
    (:func:`pressure_drop_for`)."""
    return pressure_drop_for(ratio, case.specific_gravity, case.fluid_density, case.gravity, case.particle_diameter)


def pressure_drop(case: IncipientMotionCase) -> float:
    """ΔP = r ρ_s g d [Pa] of the case's ratio r."""
    return pressure_drop_of(case, case.pressure_drop_ratio)


def time_step(case: IncipientMotionCase) -> float:
    """Δt [s]: ``case.time_step`` if set, else min(``courant_number`` · Δx / U_P, ``viscous_number`` · Δx²/ν) with
    the pressure-drop velocity U_P = √(ΔP_max/ρ_f), ΔP_max the largest pressure drop of the protocol. (The paper's Δt = 2e-4 s at 8 cells per diameter is a Courant number
    of 0.08 on U_P = 0.5 m/s.)"""
    if case.time_step is not None:
        return case.time_step
    dx = case.particle_diameter / case.cells_per_diameter
    ratio = case.pressure_drop_ratio
    if case.forcing.protocol.oscillates:
        ratio += abs(case.forcing.oscillation_amplitude)
    velocity = math.sqrt(max(pressure_drop_of(case, ratio), 1e-300) / case.fluid_density)
    return min(case.courant_number * dx / velocity, case.viscous_number * dx * dx / case.kinematic_viscosity)


def build(case: IncipientMotionCase) -> IncipientMotionSetup:
    """Grid, boundaries, particles and scales of the incipient-motion case (docs/method.md §8)."""
    d = case.particle_diameter
    bed_d = case.bed_diameter_ratio * d
    length, height = case.domain_length * d, case.domain_height * d
    cells = 1.0 / case.cells_per_diameter  # a cell in particle diameters
    nx = whole_cells(case.domain_length, cells, "domain_length [d]")
    ny = whole_cells(case.domain_height, cells, "domain_height [d]")
    if case.bed_particles * bed_d > length * (1 + 1e-12):
        raise ValueError(
            f"{case.bed_particles} bed discs of {bed_d} m do not fit in a domain of length {length} m"
        )
    if case.coupling_scheme is CouplingScheme.CONSTRAINED and case.gravity_placement is GravityPlacement.GRID:
        raise ValueError("coupling_scheme 'constrained' needs gravity_placement 'particle_equation'; "
                         "gravity on the grid is available with coupling_scheme 'paper'")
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
    mobile_y = 0.5 * bed_d + pocket_height(d, bed_d, case.contact.asperity_height) + case.initial_gap * d
    if mobile_y + 0.5 * d >= height:
        raise ValueError("the mobile disc does not fit below the lid")
    positions = np.vstack([bed, [[mobile_x, mobile_y]]])
    diameters = np.concatenate([np.full(case.bed_particles, bed_d), [d]])
    density = case.specific_gravity * case.fluid_density
    fixed = np.concatenate([np.ones(case.bed_particles, dtype=bool), [False]])
    particles = ParticleSet.from_discs(positions, diameters, density, fixed)

    weight = float(_diag.submerged_weight(d, density, case.fluid_density, case.gravity))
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
        time_scale=_diag.time_scale(d, case.gravity),
        velocity_scale=_diag.velocity_scale(d, case.gravity),
    )


# ---------------------------------------------------------------------------------------------
# The run: settling, then forcing with diagnostics every step
# ---------------------------------------------------------------------------------------------


class SettlingFailed(SimulationDiverged):
    """The mobile disc did not come to rest within ``settling.max_time``."""


class SteadinessNotReached(SimulationDiverged):
    """HOLD_RELEASE (HOLD_OSCILLATORY): the flow around the held grain did not become steady (periodic) within
    ``forcing.max_hold_time``."""


@dataclass(frozen=True)
class HoldReport:
    """HOLD_RELEASE and HOLD_OSCILLATORY: the hold phase (docs/method.md §8d).

    steps, time [s] : how long the grain was held. stress_imbalance, flux_drift : the steadiness test's measured
    ratios when it passed [1] (HOLD_OSCILLATORY: stress_imbalance NaN, flux_drift the momentum's change from one
    period to the next). bed_shear_stress : the steady bed stress ΔP H/L [Pa] (HOLD_OSCILLATORY: its period mean,
    mean ΔP H/L); shields : θ = τ/((ρ_s − ρ_f) g d) [1]. bed_shear_stress_budget : the momentum-budget stress averaged
    over the steadiness window (the last period) [Pa].
    drag, lift [N/m], fluid_torque [N m/m] : the fluid force and torque on the held grain in the last held step
    (HOLD_OSCILLATORY: in the step of the last period where D_m is largest).
    rolling_criterion : D/|F_G| of that force about the downstream contact (forces through the centre) [1].
    rolling_criterion_with_torque : D_m/|F_G| = (D − 2 m_f/d)/|F_G|, the steady moment balance with the fluid torque
        (HOLD_OSCILLATORY: its largest value over the last period): positive means the flow would tip the grain out
        of its pocket (the held-moment threshold of docs/method.md §8d) [1].
    peak_phase : HOLD_OSCILLATORY: where in the wave period the largest D_m falls, (t mod T)/T with t from the start
        of the wave (ΔP rising through its mean at 0) [1]; NaN otherwise.
    moment_change : HOLD_OSCILLATORY: the largest change of D_m/|F_G| from one period to the next when the test
        passed [1]; NaN otherwise.
    """

    steps: int
    time: float
    stress_imbalance: float
    flux_drift: float
    bed_shear_stress: float
    shields: float
    bed_shear_stress_budget: float
    drag: float = math.nan
    lift: float = math.nan
    fluid_torque: float = math.nan
    rolling_criterion: float = math.nan
    rolling_criterion_with_torque: float = math.nan
    peak_phase: float = math.nan
    moment_change: float = math.nan


@dataclass(frozen=True)
class SettlingReport:
    """Phase 1 outcome: steps and time taken [s], final speed [m/s] and final centre [m]."""

    steps: int
    time: float
    final_speed: float
    final_position: tuple[float, float]


@dataclass
class IncipientMotionResult:
    """What :func:`run` returns.

    case : the definition run. setup : the derived geometry and scales.
    settling : phase 1 outcome.
    time_series : one row per forcing step (row 0 = the settled state at t = 0), keys and units in
        :data:`TIME_SERIES_UNITS`.
    events : {t_D, t_D_star, t_D_torque, t_C1, t_C2} [s] after the forcing starts (NaN if not
        reached); t_D_torque is the upward zero crossing of D_m = D − 2 m_f/d.
    statistics : γ statistics and the onset state (:class:`mics_core.cases.incipient_diagnostics.OnsetStatistics`),
        plus the protocol's quantities (:data:`PROTOCOL_STATISTICS`).
    hold : the hold phase (HOLD_RELEASE and HOLD_OSCILLATORY only).
    output_path : the HDF5 file written (None if no output was asked for).
    state, particles : the final flow state and particles, for inspection.
    """

    case: IncipientMotionCase
    setup: IncipientMotionSetup
    settling: SettlingReport
    time_series: dict
    events: dict
    statistics: dict
    output_path: Path | None
    state: FlowState
    particles: ParticleSet
    hold: HoldReport | None = None

    @property
    def events_normalised(self) -> dict:
        """Event times in √(d/g)."""
        return {name: value / self.setup.time_scale for name, value in self.events.items()}


Progress = Callable[[str, int, int], None]
"""``progress(phase, step, total)`` with phase "settling" or "forcing"."""


def solver_settings(case: IncipientMotionCase, setup: IncipientMotionSetup) -> SolverSettings:
    """The fluid-step settings of the case."""
    return SolverSettings(time_step=setup.time_step, pressure=case.pressure, gravity_placement=case.gravity_placement,
                          advection_splitting=advection_splitting_for(case.coupling_scheme),
                          advection_rate=case.advection_rate)


def scene(case: IncipientMotionCase, setup: IncipientMotionSetup | None = None) -> Scene:
    """The :class:`~mics_core.scene.Scene` of the settling phase: still water, the bed discs fixed, the grain free."""
    setup = setup or build(case)
    return Scene(setup.grid, setup.settling_boundaries, setup.fluid, solver_settings(case, setup),
                 discs_from(setup.particles), contact=case.contact, coupling_scheme=case.coupling_scheme,
                 coupling=case.coupling)


def _snapshot_fields(state: FlowState, setup: IncipientMotionSetup, coverage) -> dict:
    from ..particles import volume_fraction

    grid = setup.grid
    velocity = grid.interior(state.velocity)
    return {
        "velocity_x": velocity[0].copy(),
        "velocity_y": velocity[1].copy(),
        "pressure": grid.interior(state.pressure).copy(),
        "vorticity": _diag.vorticity(state.velocity, grid),
        "volume_fraction": volume_fraction(coverage),
    }


def run(case: IncipientMotionCase, output_path: str | Path | None = None, progress: Progress | None = None) -> IncipientMotionResult:
    """Run the incipient-motion case: settle in still water, then force with ΔP = r ρ_s g d.

    Phase 1 (settling, docs/method.md §8): steps with no pressure drop until the mobile disc's speed has stayed
    below ``settling.speed_tolerance``·√(g d) for ``settling.hold_time``·√(d/g); fails with
    :class:`SettlingFailed` after ``settling.max_time``. Phase 2 (forcing): t = 0 when ΔP is switched
    on; one time-series row per step (row 0 is the settled state); the run stops after
    ``forcing_steps`` steps, or ``onset.release_margin_steps`` steps after the release C2.

    Per-row definitions [choice]: the pivot is the downstream pocket disc; α in D is the pivot angle
    of the *settled* state (D is a static criterion); ``pivot_angle`` is its current value and
    ``rotation_about_pivot`` = α(0) − α(t), positive when the disc rolls downstream. U_ref per
    ``case.reference_velocity``. D (eq. 17) has only the forces through the centre; the extra column
    ``rolling_criterion_with_torque`` D_m = D − 2 m_f/d adds the fluid torque m_f of eq. (14), which
    a shear flow exerts in the rolling direction (a disc can roll with D < 0 but D_m > 0). The bed
    shear stress is the domain momentum budget
    τ_b = (ΔP H − dP_x/dt)/L (:func:`mics_core.cases.incipient_diagnostics.bed_shear_stress_momentum_budget`).

    Every step is guarded (Courant number, finite values, pressure convergence): a violation raises a
    :class:`~mics_core.simulation.SimulationDiverged` naming the phase, step, time, value and limit.
    With ``output_path`` the run is written atomically to that HDF5 file (+ CSV, + XDMF when
    ``snapshot_interval`` > 0).
    """
    setup = build(case)
    grid = setup.grid
    settings = solver_settings(case, setup)
    dt = settings.time_step
    m, up, down = setup.mobile_index, setup.upstream_index, setup.downstream_index
    bed = setup.particles.fixed.astype(bool)  # the bed discs (mask over particles)
    d = case.particle_diameter
    simulation = CoupledSimulation(scene(case, setup), phase="settling")
    state, particles = simulation.state, simulation.particles
    simulation.coupling_scheme = case.settling.coupling_scheme or case.coupling_scheme

    # -- phase 1: settling -------------------------------------------------------------------
    tolerance = case.settling.speed_tolerance * setup.velocity_scale
    force_tolerance = case.settling.force_tolerance
    force_limit = math.inf if force_tolerance is None else force_tolerance * abs(setup.submerged_weight)
    hold_steps = max(1, math.ceil(case.settling.hold_time * setup.time_scale / dt))
    max_steps = max(1, math.ceil(case.settling.max_time / dt))
    quiet = [0]

    def settled(sim, report) -> bool:
        at_rest = (float(np.hypot(*sim.particles.velocity[m])) < tolerance
                   and float(np.abs(report.forces.fluid_force[m]).max()) < force_limit)
        quiet[0] = quiet[0] + 1 if at_rest else 0
        return quiet[0] >= hold_steps

    outcome = simulation.run(steps=max_steps, stop=settled, progress=progress, phase="settling")
    speed = float(np.hypot(*particles.velocity[m]))
    if not outcome.stopped_by_rule:
        force = float(np.abs(outcome.report.forces.fluid_force[m]).max())  # the last step's
        force_text = ("" if force_tolerance is None else
                      f", the largest component of the fluid force on it {force / abs(setup.submerged_weight):.3g} F_G "
                      f"(settling.force_tolerance = {force_tolerance:g} F_G)")
        raise SettlingFailed(
            f"settling: the mobile disc's speed {speed:.3g} m/s (limit {tolerance:.3g} m/s, "
            f"{case.settling.speed_tolerance:g} √(g d)){force_text}: not at rest for {case.settling.hold_time:g} √(d/g) "
            f"after {max_steps} steps, t = {state.time:.4g} s (settling.max_time = {case.settling.max_time:g} s)"
        )
    report = outcome.report
    settling = SettlingReport(outcome.steps, state.time, speed,
                              (float(particles.position[m, 0]), float(particles.position[m, 1])))

    # -- phase 2 (HOLD_RELEASE, HOLD_OSCILLATORY): hold the grain until the flow is steady (periodic) --
    simulation.coupling_scheme = case.coupling_scheme
    hold = None
    forcing_steps = case.forcing_steps
    if case.forcing.protocol.holds_grain:
        hold_phase = _hold_until_steady if case.forcing.protocol is ForcingProtocol.HOLD_RELEASE else _hold_until_periodic
        hold, report = hold_phase(simulation, case, setup, progress)  # row 0 = the last held step
        forcing_steps = max(1, math.ceil(case.forcing.release_window * setup.time_scale / dt - 1e-9))

    # -- phase 3: forcing (after the release for the held protocols) ------------------------------
    simulation.restart_clock()
    simulation.forcing = forcing_schedule(case, setup, hold)
    period = grid.length_x
    pivot = particles.position[down].copy()
    alpha0 = float(_diag.pivot_angle(particles.position[m], pivot, period))
    weight = setup.submerged_weight

    def row(sim, report: CoupledStepReport) -> dict:
        drag, lift = (float(v) for v in report.forces.fluid_force[m])
        torque = float(report.forces.fluid_torque[m])
        centre = particles.position[m]
        u_ref = float(_diag.reference_velocity(state.velocity, grid, centre, d, case.reference_velocity))
        alpha = float(_diag.pivot_angle(centre, pivot, period))
        contacts = report.contacts.contacts
        fluid_report = report.fluid
        values = {
            "step": state.step, "time": state.time, "pressure_drop": sim.boundaries_at(state.time).pressure_drop[0],
            "drag": drag, "lift": lift, "fluid_torque": torque,
            "drag_equation_15": report.equation_15_force[m, 0] if report.equation_15_force.size else math.nan,
            "lift_equation_15": report.equation_15_force[m, 1] if report.equation_15_force.size else math.nan,
            "drag_momentum_exchange": report.momentum_exchange_force[m, 0],
            "lift_momentum_exchange": report.momentum_exchange_force[m, 1],
            "submerged_weight": weight,
            "reference_velocity": u_ref,
            "support_force_upstream": contacts.normal_force_between(m, up),
            "support_force_downstream": contacts.normal_force_between(m, down),
            "support_force_bed": contacts.normal_force_with(m, bed),
            "pivot_angle": alpha, "rotation_about_pivot": alpha0 - alpha,
            "position_x": centre[0], "position_y": centre[1],
            "velocity_x": particles.velocity[m, 0], "velocity_y": particles.velocity[m, 1],
            "angle": particles.angle[m], "angular_velocity": particles.angular_velocity[m],
            "momentum_x": case_momentum_x(sim),
            "pressure_outer_iterations": fluid_report.outer_iterations,
            "pressure_inner_iterations": fluid_report.inner_iterations,
            "max_divergence": fluid_report.max_divergence, "max_courant": fluid_report.max_courant,
        }
        return values

    recorder = Recorder(row)
    threshold = math.radians(case.onset.rotation_threshold)
    onset_seen, stop_at = [False], [None]

    def released(sim, report) -> bool:
        """Online stopping rule (the events themselves are detected afterwards from the series)."""
        rows, n = recorder.rows, sim.state.step
        if not onset_seen[0] and rows["rotation_about_pivot"][-1] > threshold and rows["support_force_upstream"][-1] <= 0.0:
            onset_seen[0] = True
        if onset_seen[0] and stop_at[0] is None and rows["support_force_bed"][-1] <= 0.0:
            stop_at[0] = n + case.onset.release_margin_steps
        return stop_at[0] is not None and n >= stop_at[0]

    snapshot_writer = None
    if output_path is not None:
        from ..io import RunWriter

        output_path = Path(output_path)
        output_path.parent.mkdir(parents=True, exist_ok=True)
        snapshot_writer = RunWriter(output_path, case, grid=grid if case.snapshot_interval > 0 else None,
                                    units=TIME_SERIES_UNITS, particle_diameters=particles.diameter,
                                    time_unit=setup.time_scale, event_names=EVENT_NAMES)
    try:
        recorder.record(simulation, report)
        simulation.add_observer(recorder)
        if snapshot_writer is not None and case.snapshot_interval > 0:
            snapshots = SnapshotRecorder(snapshot_writer, case.snapshot_interval,
                                         lambda sim: _snapshot_fields(sim.state, setup, sim.workspace.coverage))
            snapshots.take(simulation)
            simulation.add_observer(snapshots)
        simulation.run(steps=forcing_steps, stop=released, progress=progress, phase="forcing")
        rows = recorder.rows
        series = _finish_series(rows, case, setup)
        events = _diag.detect_events(series, case.onset)
        statistics = _diag.onset_statistics(series, events, setup.time_scale).as_dict()
        statistics.update(protocol_statistics(case, setup, series, events, hold))
        if snapshot_writer is not None:
            snapshot_writer.finish(series, events, statistics)
    except BaseException:
        if snapshot_writer is not None:
            snapshot_writer.abort()
        raise
    return IncipientMotionResult(case, setup, settling, series, events, statistics,
                                 output_path, state, particles, hold)


PROTOCOL_STATISTICS: dict[str, str] = {
    "ratio_at_onset": "1 (ΔP(t_C1)/(ρ_s g d))",
    "quasi_steady_shields_at_onset": "1 (ΔP(t_C1) H/(L (ρ_s − ρ_f) g d))",
    "onset_wave_period": "1 (index of the wave period holding t_C1, counted from the forcing start (the release), oscillatory protocols only)",
    "hold_time_normalised": "1 (hold duration/sqrt(d/g), held protocols only)",
    "hold_shields": "1 (steady θ = ΔP H/(L (ρ_s − ρ_f) g d), held protocols only; hold_oscillatory: of the mean ΔP)",
    "hold_stress_imbalance": "1",
    "hold_flux_drift": "1",
    "quasi_steady_shields_at_moment_balance": "1 (ΔP(t_D_torque) H/(L (ρ_s − ρ_f) g d): when D_m first turns positive)",
    "budget_shields_at_moment_balance": "1 (the momentum-budget θ the flow exerts at t_D_torque)",
    "hold_drag_normalised": "1 (F_D/|F_G| on the held grain in the last held step, held protocols only; hold_oscillatory: in the step of the largest D_m)",
    "hold_lift_normalised": "1 (F_L/|F_G|, ditto)",
    "hold_torque_normalised": "1 (2 m_f/(d |F_G|), ditto)",
    "hold_rolling_criterion": "1 (D/|F_G| of that held force)",
    "hold_rolling_criterion_with_torque": "1 (D_m/|F_G| of the held steady force and torque; > 0: the steady flow tips the grain; hold_oscillatory: the largest over the last period)",
    "hold_peak_phase": "1 (hold_oscillatory: (t mod T)/T where the held D_m is largest, 0 = ΔP rising through its mean)",
    "hold_moment_change": "1 (hold_oscillatory: largest change of the held D_m/|F_G| from one period to the next)",
}
"""Statistics every run adds for its forcing protocol (NaN where they do not apply)."""


def forcing_schedule(case: IncipientMotionCase, setup: IncipientMotionSetup, hold: HoldReport | None = None) -> Forcing:
    """ΔP(t) of the forcing phase, t from the start of forcing (the release for the held protocols) [Pa].

    HOLD_OSCILLATORY: the wave that started with the hold goes on in phase (``hold.time`` earlier)."""
    settings = case.forcing
    unit = pressure_drop_of(case, 1.0)  # ρ_s g d [Pa]
    if settings.protocol is ForcingProtocol.RAMP:
        return Forcing(pressure_drop_x=Ramp(rate=settings.ramp_rate * unit / setup.time_scale, final=setup.pressure_drop))
    if settings.protocol.oscillates:
        return Forcing(pressure_drop_x=wave_pressure_drop(case, setup, start=-(hold.time if hold is not None else 0.0)))
    return Forcing.constant_pressure_drop(setup.pressure_drop)


def wave_pressure_drop(case: IncipientMotionCase, setup: IncipientMotionSetup, start: float = 0.0) -> Sinusoid:
    """ΔP(t) = ρ_s g d [r + a sin(2π (t − start)/T)] of the oscillatory protocols [Pa]; ``start`` [s]."""
    settings = case.forcing
    return Sinusoid(mean=setup.pressure_drop, amplitude=settings.oscillation_amplitude * pressure_drop_of(case, 1.0),
                    period=settings.oscillation_period * setup.time_scale, start=start)


def quasi_steady_shields(case: IncipientMotionCase, pressure_drop_value) -> float:
    """θ = ΔP H/(L (ρ_s − ρ_f) g d): the bed stress ΔP H/L of the steady periodic channel in Shields units [1]."""
    weight_per_area = (case.specific_gravity - 1.0) * case.fluid_density * case.gravity * case.particle_diameter
    return pressure_drop_value * case.domain_height / (case.domain_length * weight_per_area)


def protocol_statistics(case: IncipientMotionCase, setup: IncipientMotionSetup, series: dict, events: dict,
                        hold: HoldReport | None) -> dict:
    """The :data:`PROTOCOL_STATISTICS` of one run."""
    unit = pressure_drop_of(case, 1.0)
    onset = events.get("t_C1", math.nan)
    drop = float(np.interp(onset, series["time"], series["pressure_drop"])) if math.isfinite(onset) else math.nan
    tipping = events.get("t_D_torque", math.nan)
    at_tipping = (lambda name: float(np.interp(tipping, series["time"], series[name]))) if math.isfinite(tipping) else (lambda name: math.nan)
    period = math.nan
    if case.forcing.protocol.oscillates and math.isfinite(onset):
        wave_period = case.forcing.oscillation_period * setup.time_scale
        offset = math.fmod(hold.time, wave_period) if hold is not None else 0.0  # the wave's phase at the release
        period = float(math.floor((onset + offset) / wave_period) + 1)
    return {
        "ratio_at_onset": drop / unit,
        "quasi_steady_shields_at_onset": quasi_steady_shields(case, drop),
        "onset_wave_period": period,
        "quasi_steady_shields_at_moment_balance": quasi_steady_shields(case, at_tipping("pressure_drop")),
        "budget_shields_at_moment_balance": at_tipping("shields"),
        "hold_time_normalised": hold.time / setup.time_scale if hold else math.nan,
        "hold_shields": hold.shields if hold else math.nan,
        "hold_stress_imbalance": hold.stress_imbalance if hold else math.nan,
        "hold_flux_drift": hold.flux_drift if hold else math.nan,
        "hold_drag_normalised": hold.drag / abs(setup.submerged_weight) if hold else math.nan,
        "hold_lift_normalised": hold.lift / abs(setup.submerged_weight) if hold else math.nan,
        "hold_torque_normalised": (float(torque_moment(hold.fluid_torque, setup.submerged_weight, case.particle_diameter))
                                   if hold else math.nan),
        "hold_rolling_criterion": hold.rolling_criterion if hold else math.nan,
        "hold_rolling_criterion_with_torque": hold.rolling_criterion_with_torque if hold else math.nan,
        "hold_peak_phase": hold.peak_phase if hold else math.nan,
        "hold_moment_change": hold.moment_change if hold else math.nan,
    }


def _hold_until_steady(simulation: CoupledSimulation, case: IncipientMotionCase, setup: IncipientMotionSetup,
                       progress: Progress | None) -> tuple[HoldReport, CoupledStepReport]:
    """HOLD_RELEASE: hold the mobile grain where it settled, drive the flow at ΔP until it is steady
    (:mod:`mics_core.steadiness`), then free the grain (docs/method.md §8d). Returns the hold's report and the
    last held step's report (the forcing series' row 0). Raises :class:`SteadinessNotReached`."""
    settings, tau, grid = case.forcing, setup.time_scale, setup.grid
    dt = simulation.settings.time_step
    simulation.hold([setup.mobile_index])
    simulation.restart_clock()
    simulation.forcing = Forcing.constant_pressure_drop(setup.pressure_drop)
    criterion = SteadinessCriterion(settings.steadiness_window * tau, settings.stress_tolerance, settings.flux_tolerance)
    drive = setup.pressure_drop * grid.length_y  # ΔP H [N/m]
    times = [0.0]
    momenta = [case_momentum_x(simulation)]
    last = [SteadinessCheck(False, math.nan, math.nan)]

    def steady(sim, report) -> bool:
        times.append(sim.state.time)
        momenta.append(case_momentum_x(sim))
        if sim.state.step % settings.check_interval:
            return False
        last[0] = check_steadiness(np.asarray(times), np.asarray(momenta), drive, criterion)
        return last[0].steady

    max_steps = max(1, math.ceil(settings.max_hold_time * tau / dt - 1e-9))
    outcome = simulation.run(steps=max_steps, stop=steady, progress=progress, phase="holding")
    check = last[0]
    if not outcome.stopped_by_rule:
        raise SteadinessNotReached(
            f"holding: the flow around the held grain is not steady after {outcome.steps} steps, "
            f"t = {simulation.state.time:.4g} s = {simulation.state.time / tau:.4g} √(d/g) (forcing.max_hold_time = "
            f"{settings.max_hold_time:g} √(d/g)): stress imbalance {check.stress_imbalance:.3g} (tolerance "
            f"{settings.stress_tolerance:g}), flux drift {check.flux_drift:.3g} (tolerance {settings.flux_tolerance:g}) "
            f"over the last {settings.steadiness_window:g} √(d/g)")
    simulation.release_held()
    stress = setup.pressure_drop * grid.length_y / grid.length_x
    budget = stress - check.momentum_rate / grid.length_x  # ⟨τ_b⟩_W = (ΔP H − b)/L, b the window-mean dP_x/dt
    m, weight, d = setup.mobile_index, abs(setup.submerged_weight), case.particle_diameter
    drag, lift = (float(v) for v in outcome.report.forces.fluid_force[m])
    torque = float(outcome.report.forces.fluid_torque[m])
    particles = simulation.particles
    alpha = float(_diag.pivot_angle(particles.position[m], particles.position[setup.downstream_index], grid.length_x))
    criterion, balance = moment_balance(drag, lift, torque, weight, alpha, d)
    hold = HoldReport(outcome.steps, simulation.state.time, check.stress_imbalance, check.flux_drift, stress,
                      quasi_steady_shields(case, setup.pressure_drop), budget, drag, lift, torque, float(criterion),
                      float(balance))
    return hold, outcome.report


def moment_balance(drag, lift, torque, weight: float, pivot_angle: float, diameter: float):
    """(D/|F_G|, D_m/|F_G|) of the held grain: D = F_D cos α + (F_L − F_G) sin α about the downstream contact and
    D_m = D − 2 m_f/d with the fluid torque m_f (docs/method.md §8d). ``drag``, ``lift`` [N/m] and ``torque`` [N m/m]
    may be arrays; ``weight`` |F_G| [N/m], ``pivot_angle`` α [rad], ``diameter`` d [m]."""
    rolling = _diag.rolling_criterion(drag, lift, weight, pivot_angle) / weight
    return rolling, rolling - torque_moment(torque, weight, diameter)


def torque_moment(torque, weight: float, diameter: float):
    """2 m_f/(d |F_G|): the fluid torque m_f [N m/m] (array or scalar) as a moment about a contact in units of the
    weight's lever d/2, the term by which D_m differs from D (docs/method.md §8d); |F_G| ``weight`` [N/m], d [m]."""
    return 2.0 * np.asarray(torque, dtype=float) / (diameter * abs(weight))


def _hold_until_periodic(simulation: CoupledSimulation, case: IncipientMotionCase, setup: IncipientMotionSetup,
                         progress: Progress | None) -> tuple[HoldReport, CoupledStepReport]:
    """HOLD_OSCILLATORY: hold the mobile grain where it settled, drive the flow with the wave ΔP(t) until the flow and
    the held grain's moment balance repeat from one period to the next (:func:`mics_core.steadiness.check_periodicity`
    at every period end: the domain momentum within ``flux_tolerance`` of itself, D_m/|F_G| within
    ``moment_tolerance``), then free the grain (docs/method.md §8d). The hold ends in the first step at or after a
    period end, so the release comes within one step of the wave's phase 0. Returns the hold's report (D_m its
    largest value over the last period) and the last held step's report. Raises :class:`SteadinessNotReached`."""
    settings, tau, grid = case.forcing, setup.time_scale, setup.grid
    dt = simulation.settings.time_step
    m, d, weight = setup.mobile_index, case.particle_diameter, abs(setup.submerged_weight)
    simulation.hold([m])
    simulation.restart_clock()
    forcing = wave_pressure_drop(case, setup)
    simulation.forcing = Forcing(pressure_drop_x=forcing)
    period = forcing.period
    particles = simulation.particles
    alpha = float(_diag.pivot_angle(particles.position[m], particles.position[setup.downstream_index], grid.length_x))
    times, momenta, drags, lifts, torques = [], [], [], [], []
    if simulation.last_report is not None:  # t = 0: the settled state (its last step), so the test can run at 2T
        times.append(0.0)
        momenta.append(case_momentum_x(simulation))
        drags.append(float(simulation.last_report.forces.fluid_force[m, 0]))
        lifts.append(float(simulation.last_report.forces.fluid_force[m, 1]))
        torques.append(float(simulation.last_report.forces.fluid_torque[m]))
    ends = [2]  # the next period end to test at (the test needs two whole periods)
    last = [(PeriodicityCheck(False, math.nan), PeriodicityCheck(False, math.nan))]

    def moment(drag, lift, torque):
        return moment_balance(drag, lift, torque, weight, alpha, d)[1]

    def periodic(sim, report) -> bool:
        times.append(sim.state.time)
        momenta.append(case_momentum_x(sim))
        drag, lift = (float(v) for v in report.forces.fluid_force[m])
        drags.append(drag), lifts.append(lift), torques.append(float(report.forces.fluid_torque[m]))
        if sim.state.time < ends[0] * period * (1.0 - 1e-12):
            return False
        ends[0] = math.floor(sim.state.time / period * (1.0 + 1e-12)) + 1
        t = np.asarray(times)
        flux = check_periodicity(t, np.asarray(momenta), period, settings.flux_tolerance)
        balance = check_periodicity(t, moment(np.asarray(drags), np.asarray(lifts), np.asarray(torques)), period,
                                    settings.moment_tolerance, scale=1.0)
        last[0] = (flux, balance)
        return flux.periodic and balance.periodic

    max_steps = max(1, math.ceil(settings.max_hold_time * tau / dt - 1e-9))
    outcome = simulation.run(steps=max_steps, stop=periodic, progress=progress, phase="holding")
    flux, balance = last[0]
    if not outcome.stopped_by_rule:
        raise SteadinessNotReached(
            f"holding: the oscillating flow around the held grain is not periodic after {outcome.steps} steps, "
            f"t = {simulation.state.time:.4g} s = {simulation.state.time / tau:.4g} √(d/g) (forcing.max_hold_time = "
            f"{settings.max_hold_time:g} √(d/g), wave period {settings.oscillation_period:g} √(d/g)): from one period "
            f"to the next the momentum changes by {flux.change:.3g} of itself (tolerance {settings.flux_tolerance:g}) "
            f"and the held D_m/|F_G| by {balance.change:.3g} (tolerance {settings.moment_tolerance:g})")
    simulation.release_held()
    t = np.asarray(times)
    peak, phase = last_period_peak(t, moment(np.asarray(drags), np.asarray(lifts), np.asarray(torques)), period)
    stress = setup.pressure_drop * grid.length_y / grid.length_x  # the period mean of ΔP H/L
    momentum_then = float(np.interp(t[-1] - period, t, np.asarray(momenta)))
    budget = stress - (momenta[-1] - momentum_then) / (period * grid.length_x)  # period-mean (ΔP H − dP_x/dt)/L
    criterion, balance_at_peak = moment_balance(drags[peak], lifts[peak], torques[peak], weight, alpha, d)
    hold = HoldReport(outcome.steps, simulation.state.time, math.nan, flux.change, stress,
                      quasi_steady_shields(case, setup.pressure_drop), budget, drags[peak], lifts[peak], torques[peak],
                      float(criterion), float(balance_at_peak), phase, balance.change)
    return hold, outcome.report


def _finish_series(rows: dict, case: IncipientMotionCase, setup: IncipientMotionSetup) -> dict:
    """Arrays from the recorded rows plus the derived columns (normalised forces, D, D*, γ, τ_b, θ)."""
    series = {name: np.asarray(values, dtype=float) for name, values in rows.items() if values}
    series["step"] = series["step"].astype(np.int64)
    for name in ("pressure_outer_iterations", "pressure_inner_iterations"):
        series[name] = series[name].astype(np.int64)
    d = case.particle_diameter
    alpha0 = series["pivot_angle"][0]
    series.update(_diag.rolling_columns(series["drag"], series["lift"], series["reference_velocity"], alpha0,
                                        setup.submerged_weight, d, case.fluid_density, case.kinematic_viscosity,
                                        case.onset.gamma_min_drag_fraction))
    # moment balance about the pivot including the fluid torque (not in the paper's eq. 17): the
    # clockwise moment of F_D, F_L, F_G about the contact point is (d/2)·D, that of m_f is −m_f
    series["rolling_criterion_with_torque"] = (series["rolling_criterion"]
                                               - torque_moment(series["fluid_torque"], setup.submerged_weight, d))
    series["time_normalised"] = series["time"] / setup.time_scale
    if series["time"].size >= 2:
        tau = _diag.bed_shear_stress_momentum_budget(series["time"], series["momentum_x"], series["pressure_drop"],
                                                      setup.grid.length_y, setup.grid.length_x)
    else:
        tau = np.full(series["time"].size, np.nan)
    series["bed_shear_stress"] = np.asarray(tau, dtype=float)
    series["shields"] = _diag.shields_number(series["bed_shear_stress"], d, case.specific_gravity * case.fluid_density,
                                             case.fluid_density, case.gravity)
    missing = set(TIME_SERIES_UNITS) - set(series)
    if missing:
        raise AssertionError(f"time series lacks {sorted(missing)}")
    return {name: series[name] for name in TIME_SERIES_UNITS}
