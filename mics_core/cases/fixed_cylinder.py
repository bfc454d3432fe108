"""Fixed circular cylinder in a uniform stream: drag, lift and shedding (the paper's Fig. 1).

A disc of diameter d is held fixed (``ParticleSet.fixed``) in a uniform stream U. The fluid force on it is the
coupled step's (:func:`mics_core.coupling.coupled_step`): the constrained coupling's own force by default
(docs/method.md §8b), eq. (15) of the paper with ``coupling_scheme: paper`` (§3 steps 5–8); with no mobile particle
the DEM part is trivial. Reported, per step:

    C_d = 2 F_x / (ρ_f U² d),     C_l = 2 F_y / (ρ_f U² d),     Re = U d / ν,

F per metre of span [N/m]. For unsteady runs the Strouhal number St = f d / U is taken from the lift
signal over the averaging window: f = 1 / (mean period between upward zero crossings of C_l − ⟨C_l⟩),
the periods from linearly interpolated crossing times (an FFT peak is reported alongside as a check).
The blockage ratio is d / H.

Set-up [choices]
    * x_low: velocity inlet, uniform U. x_high: outflow (zero gradient, p' = 0).
    * y_low, y_high: **free-slip walls**. For a cylinder on the centre line, free-slip walls at ±H/2 are the
      mirror-image equivalent of a cylinder row periodic in y with spacing H (identical for symmetric
      steady flow), so the blockage d/H means the same thing in both; free-slip walls keep the pressure
      problem non-singular with the Dirichlet outflow and do not let a shedding wake re-enter at the
      other side. Either way the wall boundary layer is absent, so U stays the free-stream speed.
    * The cylinder centre is ``upstream`` diameters from the inlet and at mid-height, shifted by
      ``centre_offset`` (in cells) so that it is not on a grid symmetry line unless asked.
    * Start from uniform flow u = U everywhere (then the rigid imposition sets u = 0 inside the disc;
      the first projection removes the impulsive start's divergence). An optional transverse
      perturbation v = ε U exp(−r²/d²) centred 1.5 d behind the cylinder, applied once at t = 0,
      triggers vortex shedding in unsteady runs without waiting for round-off to break the symmetry.
    * Time step Δt = min(C Δx / U, κ Δx² / ν) — the Courant limit of the QSI advection and the explicit
      viscous limit of the Euler predictor. **The two limits interact**: the predictor is additive,
      u* = uⁿ + Δt (A + V), so its von Neumann amplification is the 2 × 2 matrix G_QSI,x G_QSI,y I + κ Ŝ(θ),
      Ŝ the symbol of the full-stress viscous operator (:func:`mics_core.diagnostics_fluid.viscous_number`;
      its largest eigenvalue is −12 at θ = (π, π), against −8 for the 5-point Laplacian). Scanning θ
      numerically, the largest stable κ is 1/6 / 0.141 / 0.123 / 0.104 / 0.094 / 0.083 / 0.043 at local
      Courant numbers c_x = 0 / 0.2 / 0.3 / 0.4 / 0.45 / 0.5 / 0.7 (c_y = 0), 0.081 at (0.5, 0.2). Without
      advection κ ≤ 1/6 is exact (measured on Taylor–Green: 0.165 stable, 0.1725 blows up), which is why
      κ = 0.2 blew up within 30 steps at Re = 1–5 and κ = 0.2, C = 0.4 within 10 steps at Re = 20 (an
      earlier analysis with the Laplacian's symbol had allowed ¼). Defaults C = 0.3 and κ = 0.1: beside
      the cylinder the local speed reaches ≈ 1.2–1.5 U (c ≈ 0.36–0.45), where the frozen-coefficient bound
      is 0.094–0.11, and the runs are stable (measured from Re = 1 to 200); a smaller κ costs steps
      directly at Re ≲ 60, where the viscous limit is the binding one at 20 cells per d. An explicit
      ``time_step`` overrides both (the Courant guard still runs every step, and the run refuses to
      start above the viscous bound without advection, ``SolverSettings.viscous_limit``).
    * Force variants (docs/method.md §8a), computed every step side by side:
        - ``drag`` / ``lift`` — the coupled step's fluid force, the one that would move the particle: the
          constrained coupling's own force (the default, docs/method.md §8b); eq. (15), f = Σ_c α_c σ ΔV a_c,
          with the paper's order (``CouplingScheme.PAPER``); that scheme's momentum exchange with
          ``CouplingScheme.RIGID_PREDICTOR``. Eq. (15) is also reported on its own (``mean_drag_equation_15``);
        - ``momentum_exchange`` — the momentum the rigid-motion step (step 8) removes from the grid
          in the cylinder's cells, per unit time: F = P / Δt with P = Σ_c α_c ρ_c ΔV (u_f,c − 0) taken from
          u_f^{n+1} before imposition (:func:`mics_core.particles.rigid_momentum_exchange`), plus the
          change of the particle's own momentum (zero for a fixed particle). The constrained coupling has no
          step 8 and reports its own force here, so under it ``momentum_exchange`` equals ``drag``;
        - ``drag_control_volume`` — the steady momentum balance of boxes around the cylinder at the end of
          the run (:func:`control_volume_force`), independent of how the particle is represented.
      Measured (docs/validation.md §4): the momentum exchange agrees with the control-volume balance
      within 0.1–3 %, eq. (15) is 10–15 % lower at 10–40 cells per d. **The momentum exchange is the
      validated drag of a held body** (the one compared with the published values); eq. (15) is the
      paper's estimator, kept for comparison. In a steady state the gap is exactly
      F_mx − F_15 = Σ_c (1 − α_c) ρ_f ΔV a_c: the surface forces on the fluid part of the partially
      covered cells, which step 8 holds still as well (tests/test_force_estimators.py). That band carries
      the velocity jump, so the gap is a fixed fraction of the force and does not vanish with refinement.

Sources: Dennis & Chang (1970), Fornberg (1980) (steady C_d), White (1991) fit C_d ≈ 1 + 10 Re^(−2/3)
(paper eq. 16), Williamson (1988) St(Re) = −3.3265/Re + 0.1816 + 1.6e−4 Re.
"""

from __future__ import annotations

import math
from enum import Enum
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..boundary import BoundaryConditions, InletProfile, Side
from ..coupled_simulation import CoupledSimulation, Recorder
from ..coupling import advection_splitting_for, CouplingScheme
from ..grid import GHOST, Grid, whole_cells
from ..parameters import (ADVECTIVE_VISCOUS_LIMIT, AdvectionRate, FluidProperties, PressureSettings, SolverSettings,
                          require_enums)
from ..rigid_constraint import CouplingSettings, WallShearModel
from ..scene import GivenFlow, Scene, discs_from
from ..state import FlowState, ParticleSet


def free_stream_velocity(reynolds: float, kinematic_viscosity: float, diameter: float) -> float:
    """U = Re ν / d [m/s]."""
    return reynolds * kinematic_viscosity / diameter


def time_step_limits(reynolds: float, cells_per_diameter: int, diameter: float, kinematic_viscosity: float,
                     courant_number: float, viscous_number: float) -> tuple[float, float]:
    """(C Δx / U, κ Δx² / ν) [s] with Δx = d / cells_per_diameter (module docstring: the two interact)."""
    spacing = diameter / cells_per_diameter
    velocity = free_stream_velocity(reynolds, kinematic_viscosity, diameter)
    return courant_number * spacing / velocity, viscous_number * spacing * spacing / kinematic_viscosity


def step_count(duration: float, diameter: float, velocity: float, time_step: float) -> int:
    """Steps to cover ``duration`` convective times d/U with Δt = ``time_step``."""
    return int(math.ceil(duration * (diameter / velocity) / time_step - 1e-9))


class ChannelWalls(Enum):
    """The side walls of the fixed-cylinder box.

    FREE_SLIP (default): free-slip walls and a uniform inlet U (the paper's Fig. 1 set-up, unbounded flow
    approximated). NO_SLIP: no-slip walls and the parabolic inlet of mean speed U (maximum 1.5 U) — the walled
    channel of the Schäfer & Turek (1996) benchmark 2D-1 (H = 4.1 d, cylinder 2 d from the inlet and 2 d from
    the lower wall: upstream 2, downstream 20, height 4.1, centre_offset (0, −0.05 d/Δx))."""

    FREE_SLIP = "free_slip"
    NO_SLIP = "no_slip"


@dataclass(frozen=True)
class FixedCylinderCase:
    """Definition of one fixed-cylinder run. SI units unless stated.

    Parameters
    ----------
    reynolds : float
        Re = U d / ν (sets U from d and ν).
    cells_per_diameter : int
        d / Δx (Δx = Δy).
    upstream, downstream, height : float
        Inlet-to-centre distance, centre-to-outflow distance and domain height H, in diameters.
    density_ratio : float
        σ / ρ_f of the cylinder (its density on the grid; the cylinder does not move).
    courant_number : float
        C in Δt = C Δx / U (default 0.3; the local maximum speed near the cylinder is ≈ 1.5 U).
    viscous_number : float
        κ in Δt ≤ κ Δx² / ν (default 0.1, see the module docstring: the predictor adds the advection
        and viscous increments, so the two limits are not independent).
    time_step : float or None
        Δt [s]; None (default) = min of the two limits above.
    duration : float
        Run length in convective times d / U.
    averaging_window : float
        Length of the averaging window at the end of the run, in convective times d / U.
    diameter : float
        d [m] (default 0.01).
    fluid : FluidProperties
        ρ_f, ν (gravity is not used: the cylinder is held and the fluid has uniform density).
    initial_perturbation : float
        ε: a one-off transverse velocity ε U exp(−r²/d²) behind the cylinder at t = 0 (default 0).
    centre_offset : tuple of float
        Shift of the cylinder centre from (upstream d, H/2), in cells (default (0.25, 0.1)).
    coupling_scheme : CouplingScheme
        Particle coupling (default the constrained one; ``PAPER`` is the paper's order).
    walls : ChannelWalls
        Free-slip walls with a uniform inlet (default) or no-slip walls with a parabolic inlet of mean U.
    divergence_tolerance : float
        C-HSMAC tolerance D₀ in units of U/Δx (default 1e-6), used when ``pressure`` is None.
    pressure : PressureSettings or None
        Full C-HSMAC settings (overrides ``divergence_tolerance``); None = defaults with D₀ as above.
    wall_shear : WallShearModel
        Wall-shear model of the constrained coupling (default ``continuous``, docs/method.md §8b).
    sub_grid_time_scale : float or None
        τ [s] of the constrained coupling's sub-grid terms (:attr:`CouplingSettings.sub_grid_time_scale`; default None:
        τ = Δt).
    advection_rate : AdvectionRate
        How the advection rate is taken from the QSI sweeps (:class:`~mics_core.parameters.AdvectionRate`; default the
        paper's semi-Lagrangian rate).
    advective_viscous_limit : float
        The run's limit on max|u|² Δt/ν with the Richardson rate (``SolverSettings.advective_viscous_limit``; default
        the uniform-flow bound's 1.8) [1].
    """

    reynolds: float = 20.0
    cells_per_diameter: int = 20
    upstream: float = 8.0
    downstream: float = 16.0
    height: float = 16.0
    density_ratio: float = 2.5
    courant_number: float = 0.3
    viscous_number: float = 0.1
    time_step: float | None = None
    duration: float = 40.0
    averaging_window: float = 10.0
    diameter: float = 0.01
    fluid: FluidProperties = field(default_factory=FluidProperties)
    initial_perturbation: float = 0.0
    centre_offset: tuple[float, float] = (0.25, 0.1)
    coupling_scheme: CouplingScheme = CouplingScheme.CONSTRAINED
    walls: ChannelWalls = ChannelWalls.FREE_SLIP
    divergence_tolerance: float = 1.0e-6
    pressure: PressureSettings | None = None
    wall_shear: WallShearModel = CouplingSettings().wall_shear
    sub_grid_time_scale: float | None = None
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN
    advective_viscous_limit: float = ADVECTIVE_VISCOUS_LIMIT

    def __post_init__(self) -> None:
        require_enums(self)
        if not self.reynolds > 0:
            raise ValueError(f"reynolds must be positive, got {self.reynolds}")
        if self.cells_per_diameter < 2:
            raise ValueError(f"cells_per_diameter must be at least 2, got {self.cells_per_diameter}")
        if min(self.upstream, self.downstream) <= 0.5 or self.height <= 1.0:
            raise ValueError("the cylinder must fit inside the domain (upstream, downstream > 0.5 d, height > 1 d)")
        if not 0 < self.averaging_window <= self.duration:
            raise ValueError("averaging_window must lie in (0, duration]")

    # -- derived scales ----------------------------------------------------------------------
    @property
    def velocity(self) -> float:
        """Free-stream speed U = Re ν / d [m/s]."""
        return free_stream_velocity(self.reynolds, self.fluid.kinematic_viscosity, self.diameter)

    @property
    def spacing(self) -> float:
        """Δx = Δy = d / cells_per_diameter [m]."""
        return self.diameter / self.cells_per_diameter

    @property
    def convective_time(self) -> float:
        """d / U [s]."""
        return self.diameter / self.velocity

    @property
    def blockage(self) -> float:
        """d / H."""
        return 1.0 / self.height

    def time_step_limits(self) -> tuple[float, float]:
        """(C Δx / U, κ Δx² / ν) [s]."""
        return time_step_limits(self.reynolds, self.cells_per_diameter, self.diameter, self.fluid.kinematic_viscosity,
                                self.courant_number, self.viscous_number)

    def resolved_time_step(self) -> float:
        """Δt [s]: ``time_step`` if given, else the smaller of the Courant and viscous limits."""
        return self.time_step if self.time_step is not None else min(self.time_step_limits())

    def steps(self) -> int:
        """Number of steps to cover ``duration`` convective times."""
        return step_count(self.duration, self.diameter, self.velocity, self.resolved_time_step())


@dataclass(frozen=True)
class FixedCylinderResult:
    """What :func:`run` reports. Coefficients per step are arrays over steps 1 … N.

    Attributes
    ----------
    case : FixedCylinderCase
    time : ndarray
        t / (d/U) after each step.
    drag_coefficient, lift_coefficient : ndarray
        C_d, C_l of the coupling's force per step: the constrained coupling's own force (default), or the
        paper's eq. (15) with ``CouplingScheme.PAPER`` (reads 10–13 % low on a held body, module docstring).
    drag_coefficient_momentum_exchange, lift_coefficient_momentum_exchange : ndarray
        The same from the momentum removed by the rigid-motion step (docs/method.md §8a): the validated drag.
    mean_drag, mean_lift : float
        Means of C_d, C_l over the averaging window.
    mean_drag_momentum_exchange : float
        Mean of the momentum-exchange C_d over the window.
    drag_drift : float
        Relative change of C_d over the window, (mean of its last half − mean of its first half)/mean —
        how far from steady (or stationary) the run still is.
    lift_amplitude : float
        (max − min)/2 of C_l over the window.
    strouhal, strouhal_fft : float
        St = f d / U from zero crossings and from the FFT peak of C_l over the window (NaN if fewer
        than two periods or if the lift amplitude is below 1e-3).
    blockage : float
        d / H.
    time_step : float
        Δt [s]. steps : int. cells : int (nx·ny). wall_time : float [s].
    grid : Grid
    max_pressure_iterations : int
        Largest C-HSMAC outer iteration count of the run.
    drag_control_volume, lift_control_volume : dict
        C_d and C_l of the final state from the momentum balance of square boxes around the cylinder
        (:func:`control_volume_force`), keyed by the box half-width in diameters (1, 1.5, 2, 3, those that fit
        0.5 d inside the domain); meaningful for steady runs only.
    mean_drag_equation_15 : float
        Mean over the window of the C_d of the paper's eq. (15) from the same steps (NaN for RIGID_PREDICTOR).
    pressure_difference : float
        Δp = p(front) − p(back) of the final state [Pa] (:func:`front_back_pressure_difference`).
    pressure_difference_outside : float
        The same between the points one cell spacing Δx outside the front and back of the surface [Pa]: the
        fluid's pressure without the interpolation across the surface (a diagnostic, not the benchmark's Δp).
    """

    case: FixedCylinderCase
    time: np.ndarray
    drag_coefficient: np.ndarray
    lift_coefficient: np.ndarray
    drag_coefficient_momentum_exchange: np.ndarray
    lift_coefficient_momentum_exchange: np.ndarray
    mean_drag: float
    mean_lift: float
    mean_drag_momentum_exchange: float
    drag_drift: float
    lift_amplitude: float
    strouhal: float
    strouhal_fft: float
    blockage: float
    time_step: float
    steps: int
    cells: int
    wall_time: float
    grid: Grid
    max_pressure_iterations: int
    drag_control_volume: dict = field(default_factory=dict)
    mean_drag_equation_15: float = math.nan
    pressure_difference: float = math.nan
    lift_control_volume: dict = field(default_factory=dict)
    pressure_difference_outside: float = math.nan

    def summary(self) -> dict:
        """Scalars as a flat dict (for tables)."""
        c = self.case
        return dict(reynolds=c.reynolds, cells_per_diameter=c.cells_per_diameter, upstream=c.upstream,
                    downstream=c.downstream, height=c.height, density_ratio=c.density_ratio,
                    scheme=c.coupling_scheme.value, drag=self.mean_drag, lift=self.mean_lift,
                    drag_momentum_exchange=self.mean_drag_momentum_exchange, drag_drift=self.drag_drift,
                    lift_amplitude=self.lift_amplitude, strouhal=self.strouhal, strouhal_fft=self.strouhal_fft,
                    blockage=self.blockage, time_step=self.time_step, steps=self.steps, cells=self.cells,
                    wall_time=self.wall_time,
                    **{f"drag_control_volume_{k:g}d": v for k, v in self.drag_control_volume.items()})


def white_drag(reynolds):
    """White (1991) fit, paper eq. (16): C_d ≈ 1 + 10 Re^(−2/3)."""
    return 1.0 + 10.0 * np.asarray(reynolds, dtype=float) ** (-2.0 / 3.0)


def williamson_strouhal(reynolds):
    """Williamson (1988) parallel-shedding fit St = −3.3265/Re + 0.1816 + 1.6e−4 Re (49 < Re < 180)."""
    re = np.asarray(reynolds, dtype=float)
    return -3.3265 / re + 0.1816 + 1.6e-4 * re


@dataclass
class FixedCylinderSetup:
    """Grid, boundaries, initial state and the one fixed particle of a case (built by :func:`build`)."""

    case: FixedCylinderCase
    grid: Grid
    boundaries: BoundaryConditions
    state: FlowState
    particles: ParticleSet
    settings: SolverSettings
    fluid: FluidProperties

    def scene(self) -> Scene:
        """The :class:`~mics_core.scene.Scene` of this set-up (the prepared inflow as its initial flow)."""
        return Scene(self.grid, self.boundaries, self.fluid, self.settings, discs_from(self.particles),
                     initial_flow=GivenFlow(self.state), coupling_scheme=self.case.coupling_scheme,
                     coupling=CouplingSettings(wall_shear=self.case.wall_shear,
                                               sub_grid_time_scale=self.case.sub_grid_time_scale), name=f"fixed cylinder Re = {self.case.reynolds:g}")


def build(case: FixedCylinderCase) -> FixedCylinderSetup:
    """Grid, boundaries, uniform-flow state and the fixed cylinder for ``case`` (not yet imposed)."""
    d, h = case.diameter, case.spacing
    cells = 1.0 / case.cells_per_diameter  # a cell in diameters
    nx = whole_cells(case.upstream + case.downstream, cells, "upstream + downstream [d]")
    ny = whole_cells(case.height, cells, "the channel height [d]")
    grid = Grid(nx, ny, nx * h, ny * h)
    U = case.velocity
    fluid = case.fluid
    state = FlowState.at_rest(grid, fluid.density, fluid.dynamic_viscosity)
    if case.walls is ChannelWalls.NO_SLIP:
        boundaries = BoundaryConditions(Side.inlet(1.5 * U, InletProfile.PARABOLIC), Side.outflow(), Side.no_slip(),
                                        Side.no_slip())
        s = (np.arange(ny) + 0.5) / ny  # cell-centre heights over H (the x-faces share them)
        profile = 6.0 * U * s * (1.0 - s)  # parabola of mean U
        grid.interior(state.velocity[0])[...] = profile[None, :]
        state.face_velocity[0, :, :ny] = profile[None, :]
    else:
        boundaries = BoundaryConditions(Side.inlet(U), Side.outflow(), Side.free_slip(), Side.free_slip())
        state.velocity[0][...] = U
        state.face_velocity[0, :, : ny] = U
    centre = (case.upstream * d + case.centre_offset[0] * h, 0.5 * ny * h + case.centre_offset[1] * h)
    if case.initial_perturbation:
        X, Y = grid.centre_mesh()
        r2 = ((X - centre[0] - 1.5 * d) ** 2 + (Y - centre[1]) ** 2) / d**2
        grid.interior(state.velocity[1])[...] = case.initial_perturbation * U * np.exp(-r2)
    particles = ParticleSet.from_discs([centre], d, case.density_ratio * fluid.density, fixed=True)
    dt = case.resolved_time_step()
    pressure = case.pressure or PressureSettings(divergence_tolerance=case.divergence_tolerance * U / h)
    settings = SolverSettings(time_step=dt, pressure=pressure,
                              advection_splitting=advection_splitting_for(case.coupling_scheme),
                              advection_rate=case.advection_rate,
                              advective_viscous_limit=case.advective_viscous_limit)
    return FixedCylinderSetup(case, grid, boundaries, state, particles, settings, fluid)


def control_volume_force(state: FlowState, grid: Grid, centre, half_width: float) -> np.ndarray:
    """Fluid force [N/m] on whatever lies inside a square box, from the steady momentum balance of the box.

        F_i = ∮ [ −ρ u_i (u·n) − p n_i + τ_ij n_j ] dS,   τ_ij = μ (∂u_i/∂x_j + ∂u_j/∂x_i),

    n the outward normal of the box, evaluated on the lines of cell centres nearest to ``centre`` ±
    ``half_width`` (trapezoidal rule along each side, central differences for the stresses). It uses the
    flow only, not the particle representation, so it is an independent check of eq. (15) in steady flow
    (the unsteady term −d/dt ∫ρu dV is left out: only meaningful once the flow is steady).
    """
    g = GHOST
    dx, dy = grid.dx, grid.dy
    u, v = state.velocity[0], state.velocity[1]
    p, rho, mu = state.pressure, state.density, state.viscosity
    xc, yc = grid.centres(0), grid.centres(1)
    i0 = int(np.argmin(np.abs(xc - (centre[0] - half_width))))
    i1 = int(np.argmin(np.abs(xc - (centre[0] + half_width))))
    j0 = int(np.argmin(np.abs(yc - (centre[1] - half_width))))
    j1 = int(np.argmin(np.abs(yc - (centre[1] + half_width))))

    def dudx(f, i, j):
        return (f[i + g + 1, j + g] - f[i + g - 1, j + g]) / (2 * dx)

    def dudy(f, i, j):
        return (f[i + g, j + g + 1] - f[i + g, j + g - 1]) / (2 * dy)

    force = np.zeros(2)
    jj = np.arange(j0, j1 + 1)
    wy = np.full(jj.size, dy)
    wy[0] = wy[-1] = 0.5 * dy
    for i, sign in ((i0, -1.0), (i1, 1.0)):  # vertical sides, n = (sign, 0)
        U, V = u[i + g, jj + g], v[i + g, jj + g]
        R, P, M = rho[i + g, jj + g], p[i + g, jj + g], mu[i + g, jj + g]
        txx = 2 * M * dudx(u, i, jj)
        txy = M * (dudy(u, i, jj) + dudx(v, i, jj))
        force[0] += np.sum(wy * sign * (-R * U * U - P + txx))
        force[1] += np.sum(wy * sign * (-R * V * U + txy))
    ii = np.arange(i0, i1 + 1)
    wx = np.full(ii.size, dx)
    wx[0] = wx[-1] = 0.5 * dx
    for j, sign in ((j0, -1.0), (j1, 1.0)):  # horizontal sides, n = (0, sign)
        U, V = u[ii + g, j + g], v[ii + g, j + g]
        R, P, M = rho[ii + g, j + g], p[ii + g, j + g], mu[ii + g, j + g]
        tyy = 2 * M * dudy(v, ii, j)
        txy = M * (dudy(u, ii, j) + dudx(v, ii, j))
        force[0] += np.sum(wx * sign * (-R * U * V + txy))
        force[1] += np.sum(wx * sign * (-R * V * V - P + tyy))
    return force


def _strouhal(t: np.ndarray, signal: np.ndarray) -> tuple[float, float]:
    """(St from upward zero crossings, St from the FFT peak) of ``signal`` sampled at convective times ``t``."""
    if signal.size < 8:
        return math.nan, math.nan
    s = signal - signal.mean()
    if 0.5 * (s.max() - s.min()) < 1e-3:
        return math.nan, math.nan
    up = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    st_cross = math.nan
    if up.size >= 3:
        tc = t[up] + (t[up + 1] - t[up]) * (-s[up]) / (s[up + 1] - s[up])
        st_cross = (up.size - 1) / (tc[-1] - tc[0])
    dtn = float(np.mean(np.diff(t)))
    n = 8 * s.size
    spectrum = np.abs(np.fft.rfft(s * np.hanning(s.size), n=n))
    freq = np.fft.rfftfreq(n, d=dtn)
    st_fft = float(freq[1 + np.argmax(spectrum[1:])])
    return float(st_cross), st_fft


def run(case: FixedCylinderCase, progress: Callable[[int, int, float], None] | None = None) -> FixedCylinderResult:
    """Run ``case`` and return its :class:`FixedCylinderResult`.

    Parameters
    ----------
    case : FixedCylinderCase
    progress : callable, optional
        ``progress(step, steps, drag_coefficient)`` after every step.

    Raises
    ------
    mics_core.simulation.SimulationDiverged
        (a subclass, from :func:`~mics_core.simulation.check_initial` and :func:`~mics_core.simulation.check_step`) if
        the time step is beyond the viscous bound, or a step is non-finite, exceeds the Courant limit or C-HSMAC does
        not converge.
    """
    setup = build(case)
    simulation = CoupledSimulation(setup.scene())
    grid, state, particles, fluid = setup.grid, simulation.state, simulation.particles, setup.fluid
    dt = setup.settings.time_step
    steps = case.steps()
    U, d = case.velocity, case.diameter
    scale = 2.0 / (fluid.density * U * U * d)

    def row(sim, report):
        f, fm = report.forces.fluid_force[0], report.momentum_exchange_force[0]
        drag = scale * f[0]
        if progress is not None:
            progress(sim.state.step, steps, drag)
        return {"drag": drag, "lift": scale * f[1], "drag_mx": scale * fm[0], "lift_mx": scale * fm[1],
                "drag_15": scale * report.equation_15_force[0, 0] if report.equation_15_force.size else math.nan,
                "time": sim.state.time / case.convective_time, "outer": report.fluid.outer_iterations}

    recorder = Recorder(row)
    simulation.add_observer(recorder)
    start = _time.perf_counter()
    simulation.run(steps=steps)
    wall = _time.perf_counter() - start
    rows = recorder.as_arrays()
    tn, drag, lift, drag_15 = rows["time"], rows["drag"], rows["lift"], rows["drag_15"]
    drag_mx, lift_mx = rows["drag_mx"], rows["lift_mx"]
    max_outer = int(rows["outer"].max())
    window = tn >= tn[-1] - case.averaging_window - 1e-9
    w_drag, w_lift = drag[window], lift[window]
    half = w_drag.size // 2
    mean_drag = float(w_drag.mean())
    drift = float((w_drag[half:].mean() - w_drag[:half].mean()) / mean_drag) if half else math.nan
    st, st_fft = _strouhal(tn[window], w_lift)
    cv, cv_lift = {}, {}
    for half in (1.0, 1.5, 2.0, 3.0):
        if half <= min(case.upstream, case.downstream, 0.5 * case.height) - 0.5 + 1e-9:
            force = scale * control_volume_force(state, grid, particles.position[0], half * d)
            cv[half], cv_lift[half] = float(force[0]), float(force[1])
    return FixedCylinderResult(
        case=case, time=tn, drag_coefficient=drag, lift_coefficient=lift,
        drag_coefficient_momentum_exchange=drag_mx, lift_coefficient_momentum_exchange=lift_mx,
        mean_drag=mean_drag, mean_lift=float(w_lift.mean()), mean_drag_momentum_exchange=float(drag_mx[window].mean()),
        drag_drift=drift, lift_amplitude=float(0.5 * (w_lift.max() - w_lift.min())), strouhal=st, strouhal_fft=st_fft,
        blockage=case.blockage, time_step=dt, steps=steps, cells=grid.cells, wall_time=wall, grid=grid,
        max_pressure_iterations=max_outer, drag_control_volume=cv,
        mean_drag_equation_15=float(drag_15[window].mean()),
        pressure_difference=front_back_pressure_difference(state, grid, particles.position[0], 0.5 * d),
        lift_control_volume=cv_lift,
        pressure_difference_outside=front_back_pressure_difference(state, grid, particles.position[0],
                                                                   0.5 * d + grid.dx),
    )


def front_back_pressure_difference(state: FlowState, grid: Grid, centre, radius: float) -> float:
    """p(X − R, Y) − p(X + R, Y) [Pa]: the pressure at the front and back points of the cylinder's surface,
    bilinear between cell centres (the benchmark's Δp)."""
    p = grid.interior(state.pressure)

    def at(x: float, y: float) -> float:
        fx = (x - grid.origin_x) / grid.dx - 0.5
        fy = (y - grid.origin_y) / grid.dy - 0.5
        i, j = int(math.floor(fx)), int(math.floor(fy))
        tx, ty = fx - i, fy - j
        return float((1 - tx) * (1 - ty) * p[i, j] + tx * (1 - ty) * p[i + 1, j] + (1 - tx) * ty * p[i, j + 1]
                     + tx * ty * p[i + 1, j + 1])

    return at(centre[0] - radius, centre[1]) - at(centre[0] + radius, centre[1])
