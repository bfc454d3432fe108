"""One fluid step n → n+1 (docs/method.md §3 steps 1–4; paper eqs. 3, 4, 9–12) — physics only.

In order:

1. **Predictor (eq. 3)** at the centres, explicit Euler, no pressure gradient at the centres (CBP):
   u* = uⁿ + Δt [A(uⁿ) + V(uⁿ)], A the QSI advection rate (:mod:`mics_core.advection`; by default the mean
   of the x-then-y and y-then-x sweeps, ``AdvectionSplitting``; the paper's alternating order x-first on even
   steps, y-first on odd ones, is the option ALTERNATING; ``AdvectionRate.RICHARDSON`` takes each order's rate as
   2 A(Δt/2) − A(Δt)), V the variable-μ viscous term (:mod:`mics_core.viscous`).
   **[choice] Balanced force:** a grid body force is *never* added at the centres.
2. **Face velocities (eq. 4)**: ghosts of u* filled, û* = face interpolation of u*, then
   û⁰ = û* + Δt [a_p(pⁿ) + a_F], with a_p = −β δp/δx + β G (pressure and mean drop) and
   a_F = (1 − ρ_f β) g only when ``GravityPlacement.GRID`` (docs/method.md §2).
3. **C-HSMAC (eqs. 9–11)**: :func:`mics_core.pressure.project` → p^{n+1}, divergence-free û^{n+1}
   (``FluidPressureSolve.DIRECT``: :func:`mics_core.pressure.project_direct`, an exact first solve on every step).
4. **PG (eq. 12)**: u^{n+1} = u* + Δt [ā_p(p^{n+1}) + ā_F], ā the mean of the two faces of each
   cell (docs/method.md §4.2) — every face term that changed û enters the centres the same way, so a resting
   stratified fluid stays at rest.

Steps 5–8 (particles) are *not* done here; see the marked hook in :func:`step`. The terms a particle
coupling needs for eq. (15) stay in the workspace after the step: ``workspace.advection`` (A),
``workspace.viscous`` (V), ``workspace.pressure_acceleration`` (ā_p of p^{n+1}, incl. G, i.e.
−((1/ρ)∂p/∂x)_c) and ``workspace.body_acceleration`` (ā_F, zero unless gravity is on the grid).

The state is updated in place; all work arrays are preallocated in :class:`FluidWorkspace`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import pressure as _pressure
from .advection import advection_rate, symmetric_advection_rate
from .boundary import BoundaryConditions
from .ghosts import GhostPlans
from .grid import GHOST, Grid
from .kernels.fluid_kernels import add_face_terms, corrector, courant_and_finite, predictor
from .linear.direct import DirectPoissonSolver
from .parameters import (AdvectionRate, AdvectionSplitting, FluidPressureSolve, FluidProperties, GravityPlacement,
                         Preconditioner, SolverSettings)
from .state import FlowState
from .viscous import FaceViscosity, face_viscosity, viscous_rate


@dataclass(frozen=True)
class StepReport:
    """What one fluid step did.

    Attributes
    ----------
    step : int
        Index of the completed step (state.step after it).
    time : float
        Time after the step [s].
    outer_iterations, inner_iterations : int
        C-HSMAC iterations and Bi-CGSTAB iterations summed over them.
    max_divergence : float
        max |div û^{n+1}| [1/s].
    pressure_converged : bool
        The C-HSMAC loop met D₀.
    max_courant : float
        max |u_a| Δt/Δx_a of u^{n+1} (:mod:`mics_core.diagnostics_fluid`).
    finite : bool
        u^{n+1} and p^{n+1} are finite everywhere in the interior.
    """

    step: int
    time: float
    outer_iterations: int
    inner_iterations: int
    max_divergence: float
    pressure_converged: bool
    max_courant: float
    finite: bool


class FluidWorkspace:
    """Preallocated work arrays and ghost plans for one grid (build once, reuse every step).

    Parameters
    ----------
    grid : Grid
    boundaries : BoundaryConditions
        Initial boundary conditions; :meth:`update` switches them (e.g. a pressure drop switched on).
    face_viscosity_averaging : FaceViscosity
        μ on faces (docs/method.md [choice], default arithmetic).

    Attributes (after a step)
    -------------------------
    advection, viscous : ndarray (2, nx, ny)
        A(uⁿ) and V(uⁿ) [m/s²].
    predicted : ndarray (2, nx+2G, ny+2G)
        u* [m/s], ghosts filled.
    beta : ndarray (2, nx+1, ny+1)
        Face coefficients β_f = 2/(ρ_L + ρ_R) of the mixture density on either side [m³/kg] (1/ρ_f in pure fluid).
    face_pressure_acceleration, face_body_acceleration : ndarray (2, nx+1, ny+1)
        a_p(p^{n+1}) and a_F [m/s²].
    pressure_acceleration, body_acceleration : ndarray (2, nx, ny)
        Their centre means ā_p, ā_F [m/s²].
    direct : DirectPoissonSolver or None
        The LU of the last operator ``FluidPressureSolve.DIRECT`` factored (:meth:`direct_solver`).
    """

    def __init__(self, grid: Grid, boundaries: BoundaryConditions,
                 face_viscosity_averaging: FaceViscosity = FaceViscosity.ARITHMETIC) -> None:
        self.grid = grid
        self.ghosts = GhostPlans(grid, boundaries)
        self.boundaries = boundaries
        self.face_viscosity_averaging = face_viscosity_averaging
        nx, ny = grid.shape
        self.work = grid.new_vector()
        self.predicted = grid.new_vector()
        self.advection = np.zeros((2, nx, ny))
        self.advection_second = np.zeros((2, nx, ny))
        self.advection_half = np.zeros((2, nx, ny))  # A(Δt/2) of AdvectionRate.RICHARDSON
        self.viscous = np.zeros((2, nx, ny))
        self.pressure_acceleration = np.zeros((2, nx, ny))
        self.body_acceleration = np.zeros((2, nx, ny))
        self.mu_face = grid.new_face()
        self.beta = grid.new_face()
        self.face_pressure_acceleration = grid.new_face()
        self.face_body_acceleration = grid.new_face()
        self._dx, self._dy = grid.dx, grid.dy

        self._pressure_ws = None
        self._pressure_key = None
        # FluidPressureSolve.DIRECT: its own pressure workspace (for the key: boundary kinds, preconditioner), the β it
        # factored and the factorisation (``direct``, a DirectPoissonSolver; None until the first such step)
        self._direct_workspace = None
        self._direct_key = None
        self._direct_beta = None
        self.direct: DirectPoissonSolver | None = None

    def update(self, boundaries: BoundaryConditions) -> None:
        """Use ``boundaries`` from now on (ghost plans rebuilt only if they changed)."""
        if boundaries is not self.boundaries:
            self.ghosts.update(boundaries)
            self.boundaries = boundaries
            self._pressure_ws = None

    def pressure_workspace(self, preconditioner) -> "_pressure.PressureWorkspace":
        """The pressure module's workspace for the current boundaries and ``preconditioner``."""
        if self._pressure_ws is None or self._pressure_key is not preconditioner:
            self._pressure_ws = _pressure.workspace_for(self.grid, self.boundaries, preconditioner)
            self._pressure_key = preconditioner
        return self._pressure_ws

    def direct_solver(self, beta: np.ndarray, preconditioner: Preconditioner) -> tuple["_pressure.PressureWorkspace",
                                                                                       DirectPoissonSolver]:
        """A pressure workspace whose coefficients are those of ``beta`` [m³/kg] and the LU of that operator, for
        ``FluidPressureSolve.DIRECT``. Both are this method's own (a coupled step writing its β̃ into the shared
        workspace cannot change them). The workspace is rebuilt when the boundary kinds or ``preconditioner``
        change; the coefficients and the LU when ``beta`` differs from the one factored (one array comparison per
        step otherwise)."""
        key = (self.boundaries.kinds, preconditioner)
        if self._direct_workspace is None or self._direct_key != key:
            self._direct_workspace = _pressure.PressureWorkspace(self.grid, self.boundaries, preconditioner)
            self._direct_key = key
            self.direct = None
        if self.direct is None or not np.array_equal(self._direct_beta, beta):
            self._direct_workspace.solver.set_coefficients(beta)
            self._direct_beta = beta.copy()
            self.direct = DirectPoissonSolver(self._direct_workspace.solver.hierarchy, self.grid.cells)
        return self._direct_workspace, self.direct


def rates(state: FlowState, grid: Grid, settings: SolverSettings, ws: FluidWorkspace, timer=None) -> None:
    """The rates of docs/method.md §3 step 1: ghosts of u, ρ, μ filled, A(uⁿ) in ``ws.advection`` and V(uⁿ) in
    ``ws.viscous`` (the first part of :func:`predict`; the constrained coupling forms its own predictor from them).

    ``timer``: optional :class:`mics_core.rigid_constraint.PhaseTimer`, charged "advection" and "viscous"."""
    dt = settings.time_step
    vplan, splan = ws.ghosts.velocity, ws.ghosts.scalar
    vplan.fill(state.velocity)
    splan.fill(state.density)
    splan.fill(state.viscosity)
    richardson = settings.advection_rate is AdvectionRate.RICHARDSON
    if settings.advection_splitting is AdvectionSplitting.SYMMETRIC:
        if richardson:
            _advection(state.velocity, grid, vplan, dt, True, ws, ws.advection, richardson)
            _advection(state.velocity, grid, vplan, dt, False, ws, ws.advection_second, richardson)
            ws.advection += ws.advection_second
            ws.advection *= 0.5
        else:  # both orders and their mean in one kernel call, the same values
            symmetric_advection_rate(state.velocity, grid, vplan, dt, ws.work, ws.advection_second, ws.advection)
    else:
        _advection(state.velocity, grid, vplan, dt, state.step % 2 == 0, ws, ws.advection, richardson)
    if timer is not None:
        timer.lap("advection")
    face_viscosity(state.viscosity, grid, ws.face_viscosity_averaging, ws.mu_face)
    viscous_rate(state.velocity, ws.mu_face, state.density, grid, ws.viscous)
    if timer is not None:
        timer.lap("viscous")


def _advection(velocity: np.ndarray, grid: Grid, plan, time_step: float, x_first: bool, ws: FluidWorkspace,
               out: np.ndarray, richardson: bool) -> None:
    """One sweep order's rate into ``out``: A(Δt), or with ``richardson`` 2 A(Δt/2) − A(Δt) (``AdvectionRate``)."""
    if richardson:
        half = ws.advection_half
        advection_rate(velocity, grid, plan, 0.5 * time_step, x_first, ws.work, half)
        advection_rate(velocity, grid, plan, time_step, x_first, ws.work, out)
        half *= 2.0
        np.subtract(half, out, out=out)
    else:
        advection_rate(velocity, grid, plan, time_step, x_first, ws.work, out)


def predict(state: FlowState, grid: Grid, boundaries: BoundaryConditions, fluid: FluidProperties,
            settings: SolverSettings, ws: FluidWorkspace, timer=None) -> None:
    """docs/method.md §3 steps 1–2: A, V, u* (in ``ws.predicted``) and û⁰ (in ``state.face_velocity``).

    ``timer``: optional :class:`mics_core.rigid_constraint.PhaseTimer`, charged "advection" and "viscous"."""
    dt = settings.time_step
    g, nx, ny = GHOST, grid.nx, grid.ny
    vplan = ws.ghosts.velocity
    # step 1: predictor at centres (no pressure, no body force: CBP + balanced force)
    rates(state, grid, settings, ws, timer)
    predictor(state.velocity, ws.advection, ws.viscous, dt, g, nx, ny, ws.predicted)
    vplan.fill(ws.predicted)
    # step 2: faces, old pressure, body force at faces only
    _pressure.face_coefficients(state.density, grid, boundaries, out=ws.beta)
    _pressure.interpolate_to_faces(ws.predicted, grid, boundaries, state.time + dt, settings.face_interpolation,
                                   out=state.face_velocity)
    _pressure.pressure_face_acceleration(state.pressure, ws.beta, grid, boundaries, out=ws.face_pressure_acceleration)
    if settings.gravity_placement is GravityPlacement.GRID:
        _pressure.gravity_face_acceleration(ws.beta, fluid.density, fluid.gravity, grid, boundaries,
                                            out=ws.face_body_acceleration)
    else:
        ws.face_body_acceleration.fill(0.0)
    add_face_terms(state.face_velocity, ws.face_pressure_acceleration, ws.face_body_acceleration, dt)


def correct(state: FlowState, grid: Grid, boundaries: BoundaryConditions, settings: SolverSettings,
            ws: FluidWorkspace) -> None:
    """docs/method.md §3 step 4 (PG, eq. 12): u^{n+1} = u* + Δt (ā_p(p^{n+1}) + ā_F), ghosts filled."""
    dt = settings.time_step
    _pressure.pressure_face_acceleration(state.pressure, ws.beta, grid, boundaries, out=ws.face_pressure_acceleration)
    _pressure.centre_mean(ws.face_pressure_acceleration, grid, out=ws.pressure_acceleration)
    if settings.gravity_placement is GravityPlacement.GRID:
        _pressure.centre_mean(ws.face_body_acceleration, grid, out=ws.body_acceleration)
    else:
        ws.body_acceleration.fill(0.0)
    corrector(ws.predicted, ws.pressure_acceleration, ws.body_acceleration, dt, GHOST, grid.nx, grid.ny, state.velocity)
    ws.ghosts.velocity.fill(state.velocity)


def step(state: FlowState, grid: Grid, boundaries: BoundaryConditions, fluid: FluidProperties,
         settings: SolverSettings, workspace: FluidWorkspace | None = None) -> StepReport:
    """Advance the fluid one step in place (docs/method.md §3 steps 1–4) and report.

    Parameters
    ----------
    state : FlowState
        uⁿ, ûⁿ, pⁿ, ρ, μ at tⁿ; replaced in place by the n+1 values, ``time`` and ``step`` advanced.
    grid : Grid
    boundaries : BoundaryConditions
        Boundary data for this step (may differ from the previous step's).
    fluid : FluidProperties
        ρ_f and g (used only with ``GravityPlacement.GRID``).
    settings : SolverSettings
        Δt, pressure settings, face interpolation, gravity placement.
    workspace : FluidWorkspace, optional
        Reuse one per grid in a loop; built here if omitted (allocates).

    Returns
    -------
    StepReport
        Raises nothing: the caller (:class:`mics_core.simulation.Simulation`) decides what a
        non-converged, non-finite or too-high-Courant step means.
    """
    ws = workspace if workspace is not None else FluidWorkspace(grid, boundaries)
    ws.update(boundaries)
    dt = settings.time_step
    predict(state, grid, boundaries, fluid, settings, ws)  # steps 1–2
    if settings.fluid_pressure_solve is FluidPressureSolve.DIRECT:  # step 3
        pws, direct = ws.direct_solver(ws.beta, settings.pressure.preconditioner)
        pr = _pressure.project_direct(state.face_velocity, state.pressure, ws.beta, grid, boundaries, dt,
                                      settings.pressure, pws, direct)
    else:
        pr = _pressure.project(state.face_velocity, state.pressure, ws.beta, grid, boundaries, dt, settings.pressure,
                               ws.pressure_workspace(settings.pressure.preconditioner))
    correct(state, grid, boundaries, settings, ws)  # step 4
    # ---- HOOK: docs/method.md §3 steps 5–8 (particles) go here -------------------------------------------
    # 5. eq. (15) forces from ws.advection, ws.viscous, ws.pressure_acceleration (same terms as 1, 4)
    # 6. particle motion + DEM, 7. geometry (ρ, μ), 8. rigid averaging of state.velocity and
    #    state.face_velocity (then refill velocity ghosts with ws.ghosts.velocity.fill).
    # ------------------------------------------------------------------------------------------
    state.time += dt
    state.step += 1
    cmax, finite = courant_and_finite(state.velocity, state.pressure, GHOST, grid.nx, grid.ny,
                                      dt / ws._dx, dt / ws._dy)
    return StepReport(state.step, state.time, pr.outer_iterations, pr.inner_iterations, pr.max_divergence,
                      pr.converged, cmax, finite)
