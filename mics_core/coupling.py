"""The particle-coupled MICS step: docs/method.md §3 steps 5–8 around the fluid step (paper eqs. 13–15).

One step n → n+1 of the mixture with particles:

1–4. The fluid step of :mod:`mics_core.step` on the mixture (ρ carries σ inside the discs):
     predictor (eq. 3), faces (eq. 4), C-HSMAC (eqs. 9–11), PG (eq. 12) → u_f^{n+1}, p^{n+1}.
5.   Fluid force and torque on every particle, eq. (15), from the *same* terms the fluid step used:
     a_c = A_c + V_c + ā_p,c (advection rate, viscous rate and the PG centre value of −(1/ρ)∇p
     including the mean drop G), f_k = Σ_c α_kc ΔV σ_k a_c (:func:`mics_core.particles.fluid_force`).
6.   Particle motion, eqs. (13)–(14), with DEM contacts sub-cycled (:func:`mics_core.contacts.advance`),
     the hydrodynamic force frozen over the fluid step. The body force depends on the gravity
     placement (docs/method.md §2):

     * ``PARTICLE_EQUATION`` (default): the submerged weight (σ − ρ_f) V g of eq. (13);
     * ``GRID``: the grid body force F = (1 − ρ_f/ρ) g that entered the faces, integrated over the
       particle's cells with the eq. (15) weights, Σ_c α_kc ΔV σ_k ā_F,c (and its torque).
       Eq. (13) then has no separate gravity term. F_D, F_L stay the eq. (15) surface-force part.

7.   Geometry: volume fractions, ρ and μ at the new positions (:mod:`mics_core.particles`).
8.   Weighted averaging of u at centres and faces with the rigid motion v_k + ω_k ẑ × r
     (docs/method.md §5.2 and the face [choice] documented in :mod:`mics_core.particles`).
     p^{n+1} = p_f^{n+1} [choice].

Fixed particles keep v = ω = 0 but get their forces (for the bed shear stress). Everything here is
driver code; the kernels live in the concept modules.

Momentum-exchange force (docs/method.md §8a, a diagnostic reported every step)
    ``CoupledStepReport.momentum_exchange_force`` is F_mx,k = Σ_c (α_c/s_c) α_kc ρ_c ΔV (u_f,c^{n+1} − U_k^n(x_c)) / Δt
    (and the matching torque), evaluated after step 4 with the step-n particle velocities and coverage
    (:func:`mics_core.particles.rigid_momentum_exchange`, grid weight α ρ_c). Since step 8 removes
    Σ_c w (u_f − U^{n+1}), F_mx = (momentum removed by step 8 + Σ_c w ΔV (U^{n+1} − U^n)) / Δt, i.e. "removed
    momentum plus the change of the particle's own momentum" up to the partially covered cells; for a
    fixed particle it is exactly the momentum step 8 removes per unit time. Reported, not used to move
    the particles.

Coupling scheme (:class:`CouplingScheme`)
    ``CONSTRAINED`` (default): the rigid-body constraint inside the pressure solve, documented in
    :mod:`mics_core.rigid_constraint`. ``PAPER`` is the paper's order above and is unchanged.

    ``RIGID_PREDICTOR`` (an option, not the paper's): the rigid motion is imposed on the *predicted*
    field before the pressure solve, so that C-HSMAC sees the particles as (nearly) rigid within the
    step instead of as heavy fluid:

    1.  predictor and faces as in steps 1–2 → u*, û⁰;
    1b. u*_c ← (1 − α_c) u*_c + Σ_k α_kc Ũ_k(x_c), and the faces likewise (the step-8 operators), with the
        predicted rigid motion Ũ_k = (v_kⁿ, ω_kⁿ) (zero for fixed particles); the momentum this removes,
        P*_k = Σ_c w_kc ΔV (u*_c − Ũ_k(x_c)), w_kc = (α_c/s_c) α_kc ρ_c, is recorded;
    3–4. C-HSMAC and PG on the imposed field → u_f^{n+1}, p^{n+1};
    5.  fluid force = momentum exchange, f_k = [P*_k + Σ_c w_kc ΔV (u_f,c^{n+1} − Ũ_k(x_c))] / Δt — the
        momentum the grid loses to the particle in the step (1b plus step 8 with Ũ), torque likewise. In a
        partially covered cell u*_imposed − Ũ = (1 − α)(u* − Ũ), so the two terms do not overlap. For a
        fixed particle this is exactly the momentum the two impositions remove per unit time;
    6–8. as in the explicit order (DEM, geometry and step 8 unchanged). With ``GravityPlacement.GRID`` the
        exchange contains Δt ā_F; its grid-weighted integral Σ_c w_kc ΔV ā_F,c is reported as the body force
        and subtracted from the exchange, so ``fluid_force`` stays the surface-force part.

    ``ParticleForces.fluid_force`` then holds this momentum-exchange force; ``momentum_exchange_force``
    holds the same numbers.

Inertia (measured, :mod:`mics_core.cases.accelerated_disc`, tests/test_added_mass.py)
    In an impulsively accelerated flow the paper's order gives a *free* disc the potential-flow added mass
    (b/a → 2/(s + 1), first order), but a *held* disc only the free disc's inertial force 2 s/(s + 1) ρ_f V a
    instead of 2 ρ_f V a: the projection accelerates the disc region as free heavy fluid and step 8 stops it
    afterwards. ``RIGID_PREDICTOR`` misses both (+20 % free, −14 % held at s = 2.5) because the projection
    moves the imposed faces again. Neither treats contact-held particles as rigid inside the pressure solve.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from . import contacts as _contacts
from . import particles as _particles
from .boundary import BoundaryConditions
from .grid import Grid
from .parameters import AdvectionSplitting, ContactParameters, FluidProperties, GravityPlacement, SolverSettings
from .state import FlowState, ParticleSet
from .rigid_constraint import (DEFAULT_COUPLING_SETTINGS, ConstraintReport, ConstraintWorkspace, CouplingSettings,
                               constrained_step)
from .step import FluidWorkspace, StepReport, step as fluid_step


class CouplingScheme(Enum):
    """Order of the particle coupling within a step.

    CONSTRAINED (default): the rigid-body constraint held inside the pressure solve, the body velocity
    iterated to agree with the flow (:mod:`mics_core.rigid_constraint`).
    PAPER: the paper's order, docs/method.md §3 steps 1–8 (fluid step on the mixture, eq. 15, motion, geometry, rigid
    averaging). ``"explicit"`` (its earlier name) is accepted as an alias.
    RIGID_PREDICTOR: predicted rigid motion imposed on u* before the pressure solve, force from the
    momentum exchange (module docstring).
    """

    CONSTRAINED = "constrained"
    PAPER = "paper"
    RIGID_PREDICTOR = "rigid_predictor"

    @classmethod
    def _missing_(cls, value):
        if value == "explicit":
            return cls.PAPER
        return None


def coupling_scheme(value) -> CouplingScheme:
    """The :class:`CouplingScheme` of ``value`` (a member or its value, e.g. ``"paper"``); a ValueError that lists
    the valid values otherwise."""
    try:
        return CouplingScheme(value)
    except ValueError:
        raise ValueError(f"unknown coupling scheme {value!r}; valid: {[s.value for s in CouplingScheme]}") from None


def advection_splitting_for(scheme: CouplingScheme) -> AdvectionSplitting:
    """The QSI sweep combination that goes with a coupling: the paper's alternating order with the paper's
    coupling (so that ``PAPER`` is the paper's method as a whole), the symmetric mean otherwise."""
    return AdvectionSplitting.ALTERNATING if scheme is CouplingScheme.PAPER else AdvectionSplitting.SYMMETRIC


@dataclass(frozen=True)
class ParticleForces:
    """Forces on every particle during one step (per metre of span).

    fluid_force : (n, 2) [N/m] the fluid force the coupling moves the particle with (F_D, F_L for the mobile disc):
        CONSTRAINED, its own force (surface-force density over the covered cells, wall shear and swept-cell
        exchange, :mod:`mics_core.rigid_constraint`); PAPER, eq. (15)'s surface-force part; RIGID_PREDICTOR, the
        momentum exchange. Eq. (15) of every scheme is also in ``CoupledStepReport.equation_15_force``.
    fluid_torque : (n,) [N] its torque about each centre.
    body_force : (n, 2) [N/m] submerged weight (or the grid body force integrated, GRID placement).
    contact_force : (n, 2) [N/m] DEM force averaged over the step (impulse/Δt).
    contact_torque : (n,) [N].
    """

    fluid_force: np.ndarray
    fluid_torque: np.ndarray
    body_force: np.ndarray
    contact_force: np.ndarray
    contact_torque: np.ndarray


@dataclass(frozen=True)
class CoupledStepReport:
    """What one coupled step did: the fluid part, the contacts and the forces."""

    fluid: StepReport
    contacts: _contacts.ContactReport
    forces: ParticleForces
    momentum_exchange_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """(n, 2) [N/m] the docs/method.md §8a momentum-exchange force (module docstring); diagnostic only. With the
    constrained coupling, which has no step-8 removal, it holds the coupling's own force."""
    momentum_exchange_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """(n,) [N] its torque."""
    equation_15_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """(n, 2) [N/m] the paper's eq. (15) from the same step (equal to ``forces.fluid_force`` in the paper's order)."""
    equation_15_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """(n,) [N] its torque."""
    constraint: ConstraintReport | None = None
    """The constrained coupling's body-velocity iteration (None for the other schemes)."""


class CoupledWorkspace:
    """Preallocated work of the coupled step for one grid and one set of particles."""

    def __init__(self, grid: Grid, boundaries: BoundaryConditions, particles: ParticleSet) -> None:
        self.fluid = FluidWorkspace(grid, boundaries)
        self.coverage = _particles.Coverage.build(grid, boundaries, particles)
        self.acceleration = np.zeros((2,) + grid.shape)
        n = particles.count
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.body_force = np.zeros((n, 2))
        self.body_torque = np.zeros(n)
        self.constraint = ConstraintWorkspace(grid, particles)


def place_particles(state: FlowState, particles: ParticleSet, fluid: FluidProperties, workspace: CoupledWorkspace) -> None:
    """Steps 7–8 at the current particle positions: coverage, ρ, μ and the rigid motion on the grid.

    Call once on the initial state before the first :func:`coupled_step`.
    """
    ws = workspace
    ws.coverage.update(particles)
    ws.constraint.forget_swept_exchange()  # the particles were placed, not moved by a step
    ws.constraint.forget_face_memory()
    ws.constraint.first_trial_accepted = False  # no last step to judge the first trial by
    ws.constraint.forget_pressure_guess()  # nor solutions of this geometry to start the solves from
    _particles.update_mixture_properties(ws.coverage, particles, fluid, state.density, state.viscosity)
    ws.fluid.ghosts.scalar.fill(state.density)
    ws.fluid.ghosts.scalar.fill(state.viscosity)
    _particles.impose_rigid_motion(ws.coverage, particles, state.velocity)
    _particles.impose_rigid_face_velocity(ws.coverage, particles, state.face_velocity)
    ws.fluid.ghosts.velocity.fill(state.velocity)


def coupled_step(state: FlowState, particles: ParticleSet, contact_state: _contacts.ContactState, grid: Grid,
                 boundaries: BoundaryConditions, fluid: FluidProperties, settings: SolverSettings,
                 contact_parameters: ContactParameters, workspace: CoupledWorkspace,
                 scheme: CouplingScheme = CouplingScheme.CONSTRAINED,
                 coupling_settings: CouplingSettings | None = None) -> CoupledStepReport:
    """Advance fluid and particles one step in place and report.

    ``scheme`` selects the coupling (:class:`CouplingScheme`, default the constrained one;
    ``CouplingScheme.PAPER`` is docs/method.md §3 steps 1–8). ``coupling_settings`` tunes the constrained scheme's
    iteration (defaults of :class:`~mics_core.rigid_constraint.CouplingSettings`).
    Raises nothing about divergence: the caller's guards judge the report (as for the fluid step).
    """
    if not isinstance(scheme, CouplingScheme):
        scheme = coupling_scheme(scheme)
    if scheme is CouplingScheme.CONSTRAINED:
        return _constrained(state, particles, contact_state, grid, boundaries, fluid, settings, contact_parameters,
                            workspace, coupling_settings or DEFAULT_COUPLING_SETTINGS)
    if scheme is CouplingScheme.RIGID_PREDICTOR:
        return _rigid_predictor_step(state, particles, contact_state, grid, boundaries, fluid, settings,
                                     contact_parameters, workspace)
    ws = workspace
    dt = settings.time_step
    fluid_report = fluid_step(state, grid, boundaries, fluid, settings, ws.fluid)  # steps 1–4
    # docs/method.md §8a diagnostic: momentum gained by the particles' cells, grid weight, before imposition
    exchange, exchange_torque = _particles.rigid_momentum_exchange(ws.coverage, particles, state.velocity,
                                                                   state.density)
    exchange /= dt
    exchange_torque /= dt
    # step 5: eq. (15) from the terms of steps 1 and 4
    np.add(ws.fluid.advection, ws.fluid.viscous, out=ws.acceleration)
    ws.acceleration += ws.fluid.pressure_acceleration
    _particles.fluid_force(ws.coverage, particles, ws.acceleration, ws.force, ws.torque)
    fluid_force, fluid_torque = ws.force.copy(), ws.torque.copy()
    # step 6: body force by placement, then DEM-sub-cycled motion
    if settings.gravity_placement is GravityPlacement.PARTICLE_EQUATION:
        ws.body_force[...] = _particles.submerged_weight(particles, fluid.density, fluid.gravity)
        ws.body_torque.fill(0.0)
    else:
        _particles.fluid_force(ws.coverage, particles, ws.fluid.body_acceleration, ws.body_force, ws.body_torque)
    contact_report = _contacts.advance(particles, contact_state, fluid_force + ws.body_force,
                                       fluid_torque + ws.body_torque, dt, contact_parameters, grid, boundaries)
    # steps 7–8
    place_particles(state, particles, fluid, ws)
    forces = ParticleForces(fluid_force, fluid_torque, ws.body_force.copy(),
                            contact_report.contact_force, contact_report.contact_torque)
    return CoupledStepReport(fluid_report, contact_report, forces, exchange, exchange_torque,
                             fluid_force, fluid_torque)


def _constrained(state, particles, contact_state, grid, boundaries, fluid, settings, contact_parameters, workspace,
                 coupling_settings) -> CoupledStepReport:
    """``CouplingScheme.CONSTRAINED``: :func:`mics_core.rigid_constraint.constrained_step`."""
    ws = workspace
    (fluid_report, contact_report, fluid_force, fluid_torque, body_force, paper_force, paper_torque,
     constraint) = constrained_step(state, particles, contact_state, grid, boundaries, fluid, settings,
                                    contact_parameters, ws.fluid, ws.coverage, ws.constraint, coupling_settings)
    ws.body_force[...] = body_force
    ws.body_torque.fill(0.0)
    forces = ParticleForces(fluid_force, fluid_torque, body_force, contact_report.contact_force,
                            contact_report.contact_torque)
    return CoupledStepReport(fluid_report, contact_report, forces, fluid_force.copy(), fluid_torque.copy(),
                             paper_force, paper_torque, constraint)


def _rigid_predictor_step(state: FlowState, particles: ParticleSet, contact_state: _contacts.ContactState, grid: Grid,
                          boundaries: BoundaryConditions, fluid: FluidProperties, settings: SolverSettings,
                          contact_parameters: ContactParameters, workspace: CoupledWorkspace) -> CoupledStepReport:
    """``CouplingScheme.RIGID_PREDICTOR`` (module docstring): imposition on u* before C-HSMAC."""
    from . import pressure as _pressure
    from .grid import GHOST
    from .kernels.fluid_kernels import courant_and_finite
    from .step import correct, predict

    ws = workspace
    fws = ws.fluid
    fws.update(boundaries)
    dt = settings.time_step
    predict(state, grid, boundaries, fluid, settings, fws)  # steps 1–2: u* in fws.predicted, û⁰ in state
    # 1b: momentum removed by imposing the predicted rigid motion (Ũ = current v, ω), then impose it
    removed, removed_torque = _particles.rigid_momentum_exchange(ws.coverage, particles, fws.predicted, state.density)
    _particles.impose_rigid_motion(ws.coverage, particles, fws.predicted)
    _particles.impose_rigid_face_velocity(ws.coverage, particles, state.face_velocity)
    fws.ghosts.velocity.fill(fws.predicted)
    pr = _pressure.project(state.face_velocity, state.pressure, fws.beta, grid, boundaries, dt, settings.pressure,
                           fws.pressure_workspace(settings.pressure.preconditioner))  # step 3
    correct(state, grid, boundaries, settings, fws)  # step 4
    state.time += dt
    state.step += 1
    cmax, finite = courant_and_finite(state.velocity, state.pressure, GHOST, grid.nx, grid.ny, dt / grid.dx, dt / grid.dy)
    fluid_report = StepReport(state.step, state.time, pr.outer_iterations, pr.inner_iterations, pr.max_divergence,
                              pr.converged, cmax, finite)
    # step 5: momentum the particle's cells lost in this step: P* (step 1b) + Σ w (u_f^{n+1} − Ũ) (what step 8
    # removes when Ũ is kept); in partially covered cells u*_imposed − Ũ = (1 − α)(u* − Ũ), so P* is not
    # contained in the second term and both are needed.
    exchange, exchange_torque = _particles.rigid_momentum_exchange(ws.coverage, particles, state.velocity,
                                                                   state.density)
    exchange += removed
    exchange_torque += removed_torque
    exchange /= dt
    exchange_torque /= dt
    # step 6: body force by placement. With gravity on the grid, u_f already holds Δt ā_F: its grid-weighted
    # integral Σ w ā_F is the body force and is taken out of the exchange, which keeps the surface forces.
    if settings.gravity_placement is GravityPlacement.PARTICLE_EQUATION:
        ws.body_force[...] = _particles.submerged_weight(particles, fluid.density, fluid.gravity)
        ws.body_torque.fill(0.0)
    else:
        still = particles.copy()
        still.velocity[...] = 0.0
        still.angular_velocity[...] = 0.0
        body, body_torque = _particles.rigid_momentum_exchange(ws.coverage, still, grid.pad(fws.body_acceleration),
                                                               state.density)
        ws.body_force[...] = body
        ws.body_torque[...] = body_torque
        exchange -= body
        exchange_torque -= body_torque
    fluid_force, fluid_torque = exchange.copy(), exchange_torque.copy()
    contact_report = _contacts.advance(particles, contact_state, fluid_force + ws.body_force,
                                       fluid_torque + ws.body_torque, dt, contact_parameters, grid, boundaries)
    place_particles(state, particles, fluid, ws)  # steps 7–8
    forces = ParticleForces(fluid_force, fluid_torque, ws.body_force.copy(),
                            contact_report.contact_force, contact_report.contact_torque)
    return CoupledStepReport(fluid_report, contact_report, forces, exchange, exchange_torque)
