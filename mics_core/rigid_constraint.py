"""The constrained coupling: the rigid-body constraint held inside the pressure solve (docs/method.md §8b).

Why (measured on the paper's order, docs/validation.md §4.5 and §5): imposing the rigid motion only after
the projection gives a held disc the *free* disc's inertial force 2 s/(s + 1) ρ_f V a instead of 2 ρ_f V a,
and re-imposing u ← (1 − α) u + α U on the whole cell every step damps the fluid part of the partially
covered cells by α per step, so lift, surface pressure and settling speed depend on ν Δt/Δx².

The scheme (our choice, assembled from Sharma & Patankar 2005 — rigidity as a constraint on the mixture —,
Uhlmann 2005 and Kempe & Fröhlich 2012 — the force as the fluid's surface force on the body region, iterated
until the body velocity and the flow agree —, and Glowinski et al. 1999 — the body velocity as the unknown of a
fictitious-domain constraint). Each cell c holds a fluid part (1 − α_c) and a body part α_c (α_c = Σ_k α_kc,
volume fractions at the step-n positions); the grid velocity is u_c = (1 − α_c) u_fl,c + α_c R_c with R_c the
rigid velocity U_k(x_c) = v_k + ω_k ẑ × (x_c − X_k) of the disc(s) covering it.

1. **Predictor on the fluid part only.** A (QSI advection rate) and the viscous force density ∇·τ of the
   mixture velocity, then
       u*_c(U) = uⁿ_c + (1 − α_c) Δt [A_c + (∇·τ)_c/ρ_f] + α_c [R_c(U) − R_c(Uⁿ)],
   so the body part of every cell follows the candidate body velocity U exactly and the fluid part gets the
   fluid's acceleration (density ρ_f, not the mixture's), plus the wall shear of the no-slip surface inside
   the cell: the fluid part relaxes towards Rⁿ_c at k_c = 2 ν ℓ_c²/((1 − α_c) ΔV)² (ℓ_c the disc boundary in
   the cell, :func:`_wall_friction_factor`), only where a single body is near (:func:`_single_body_cells`).
   That is ``CouplingSettings.wall_shear = WallShearModel.CELL``; the default, ``CONTINUOUS``, replaces these rates
   by ones that stay continuous as the surface crosses a cell face (:class:`WallShearModel`,
   :class:`ContinuousWallShear`, docs/method.md §8b).
2. **Projection on the fluid part only.** û⁰ = interp(u*) + Δt β̃_f (−δp/δx + G) and C-HSMAC with the
   fluid-fraction face coefficient β̃_f = (1 − α_f)/ρ_f, α_f = ½(α_L + α_R) (the face fraction of the
   rigid-motion step). The pressure correction therefore moves only fluid: the body part of every face keeps
   U·n, i.e. the constraint holds where the pressure is solved. Faces inside a body (α_f = 1) get the floor
   ``CouplingSettings.coefficient_floor`` × 1/ρ_f so that the operator stays regular; the divergence of a
   rigid motion sampled at face centres is zero there, so the floor only fixes the (harmonic) interior
   pressure. Centres: u^{n+1}_c = u*_c + Δt mean_faces(min(1 − α_f, 1 − α_c) (−δp/δx + G)/ρ_f) — the face
   coefficient β̃, except that a cell never gets more than its own fluid fraction of the fluid's acceleration.
   (With β̃ alone a cell covered to 96 % next to an open cell gets half an open cell's acceleration, i.e. its
   4 % of fluid is accelerated ≈ 13 times too much: measured, this drove a slowly growing circulation in the
   fluid trapped between touching discs. With (1 − α_c) alone the open cells next to a body no longer match
   their faces: measured, a held cylinder then settles to a lift coefficient of −0.2.)
   **Sub-grid time scale** (``CouplingSettings.sub_grid_time_scale`` τ, default τ = Δt): with τ > Δt the predicted
   faces also keep λ = 1 − Δt/τ of the last step's face–centre difference D = û − interp(u) (taken after the centre
   update, before the geometry update), û⁰ = interp(u*) + λ D + Δt β̃_f (−δp/δx + G), and the wall shear of step 1
   gets the factor −(1 − e^{−k_c τ}) Δt/τ. A steady state then has D = τ R(p) (R the difference between the
   interpolated centre and the face pressure accelerations) whatever Δt; with τ = Δt the surface pressure of a held
   body has no Δt → 0 limit (docs/validation.md §7.2). The time-step-independent momentum interpolation of Choi (1999).
3. **Force on each body** = the surface force the flow exerts on the body's share of each cell,
       F_k = Σ_c α_kc ΔV [ρ_f A_c + (∇·τ)_c + P_c] + the momentum the wall shear took from the fluid parts,
       P_c = mean_faces(−δp^{n+1}/δx + G),
   and its torque with the arms x_c − X_k. −Σ α ∇p ΔV is the discrete ∮ −p n dS (the pressure inside the body
   is the harmonic extension the floored operator gives), Σ α ∇·τ ΔV the viscous traction. This is the
   force that moves the particle (with the DEM contacts and the submerged weight, eq. 13); the paper's
   eq. (15) is still computed from the same step for comparison.
4. **Body velocity by fixed-point iteration** (partitioned, strongly coupled). Fixed particles: U = 0, one
   pass. Mobile particles: from a guess U⁽⁰⁾ = Uⁿ + Δt bⁿ⁻¹ (last step's acceleration), repeat
   projection (warm-started from the previous pressure) → F_k → DEM sub-cycle from the step-n particle and
   contact state → Û, and drive the residual Û − U to zero by Broyden's method (:class:`BroydenSolver`, the
   inverse Jacobian kept from step to step), started from the relaxation U⁽ᵏ⁺¹⁾ = U⁽ᵏ⁾ + w (Û − U⁽ᵏ⁾) with
   w = m/(m + C_a ρ_f V) for the translation (C_a = 1, the potential-flow added mass of a cylinder) and w = 1
   for the rotation. The fixed point is the
   added-mass-consistent answer: the flow of step 2 is the flow of a body moving at U. Stops when
   |Û − U| is below the tolerances of ``CouplingSettings``; a contact-held particle is solved exactly like a free one,
   its contacts supplying the reaction. The first projection of a step stops at a looser D₀ (×
   ``CouplingSettings.trial_divergence_factor``, an inexact Newton step) unless the last step accepted its first
   trial; a step never ends on a flow that misses D₀ (docs/method.md §8b step 4). Each Bi-CGSTAB solve starts from
   the projection of its solution onto the span of the last ``CouplingSettings.pressure_guess_vectors`` solutions
   (Fischer 1998, :mod:`mics_core.linear.projected_guess`, docs/method.md §4.3) instead of from zero, and each
   V-cycle of its preconditioner is followed by the deflation of the operator's pore spaces
   (``CouplingSettings.pore_deflation``, :mod:`mics_core.linear.pore_deflation`).
5. **Geometry update without damping the fluid.** After the DEM moves the bodies, with the fluid part
   φ_c = u_c − α_c R_c kept: u_c ← α'_c R'_c + φ_c · min(1, (1 − α'_c)/(1 − α_c)) + max(0, α_c − α'_c) R_c
   (primes: new positions and velocities). A cell that stays covered the same keeps its fluid part untouched —
   no per-step relaxation, hence no Δt in the steady state; uncovered fluid leaves with the body's velocity.
   **Swept-cell exchange:** the fluid momentum this creates or destroys in the swept cells, ΔM_c = ρ_f ΔV (φ'_c − φ_c),
   is charged to the bodies whose coverage of the cell changed (weights |α'_kc − α_kc| / Σ_j |α'_jc − α_jc|,
   :func:`mics_core.kernels.particle_kernels.swept_cell_exchange`): −Σ_c w_kc ΔM_c/Δt and its moment about the new
   centre are added to body k's force in the next step (``ConstraintWorkspace.swept_force``; lagged, since they are
   known only after the move). With it the mixture's momentum is conserved to the held body's level (docs/method.md
   §8b, §9.8).

Gravity must be in the particle equation (``GravityPlacement.PARTICLE_EQUATION``); all forces per metre of
span, SI units.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from . import contacts as _contacts
from . import particles as _particles
from . import pressure as _pressure
from .boundary import BoundaryConditions
from .ghosts import GhostPlans
from .grid import GHOST, Grid, minimum_image
from .kernels import constraint_kernels as _ckernels
from .kernels import particle_kernels as _pkernels
from .kernels import pressure_kernels as _prkernels
from .kernels.fluid_kernels import courant_and_finite
from .linear.direct import DirectPoissonSolver
from .linear.projected_guess import ProjectedGuess
from .parameters import (ContactParameters, FaceInterpolation, FluidProperties, GravityPlacement, PressureSettings,
                         SolverSettings, require_enums, require_positive, require_whole_number)
from .state import FlowState, ParticleSet, same_values
from .step import FluidWorkspace, StepReport, rates


class HeldPressureSolve(Enum):
    """How the held-particle fast path (:class:`HoldCache`) solves its pressure equation (docs/method.md §4.3, §8b).

    With every particle fixed the operator ∇·(β̃∇φ) of the projection is the same every step, so it can be factored.

    DIRECT (default): a sparse LU of the operator (SuperLU, :class:`~mics_core.linear.direct.DirectPoissonSolver`),
        factored when the cache is built (≈ 5 ms at 48 × 40 cells), makes the first C-HSMAC solve exact: one solve
        of ≈ 0.06 ms per step instead of ≈ 2 C-HSMAC × 9 Bi-CGSTAB iterations (≈ 0.5 ms). It solves every step, also
        when the predicted faces already meet D₀ (where C-HSMAC would not solve), so that a held steady state is a
        fixed point of the step to round-off (measured on the Re-20 confined cylinder: 2.2e-13 of the force per step,
        against 3.9e-6 with ITERATIVE at the same D₀; docs/validation.md §7.2). C-HSMAC then checks max|div û| < D₀
        as usual and continues with Bi-CGSTAB if it is not met (:func:`mics_core.pressure.project_direct`; measured:
        always met, max|div û| ≈ 1e-13 1/s against D₀ = 1e-6 1/s). Measured against ITERATIVE on the paper's case at
        8 cells per d (docs/validation.md §7.7; 7411 held steps up to the Courant guard, and 20 000 steps at
        ν = 1e-3 m²/s): largest relative differences over the run 2e-7 in the held grain's drag and lift [N/m],
        5e-8 in the velocity [m/s], 1.5e-6 of the pressure range [Pa] (open, partly covered and covered cells alike)
        — exactly ITERATIVE's own distance to a run with a 1000 times tighter D₀, from which DIRECT is ≤ 1e-8 away
        (measured before it solved every step; those forced flows solved every step anyway: 1 outer iteration per step).
    ITERATIVE: C-HSMAC with multigrid-preconditioned Bi-CGSTAB, as the general step; the fast path's results are
        then bit for bit those of the general constrained step (tests/test_hold_phase.py).
    """

    DIRECT = "direct"
    ITERATIVE = "iterative"


class MobilePressureSolve(Enum):
    """How the general constrained step (any particle mobile) solves its pressure equation (docs/method.md §4.3, §8b).

    The operator ∇·(β̃∇φ) changes with the particles' positions, i.e. by little from one step to the next while a grain
    rests or moves slowly, and not at all between the body-velocity iterations of one step.

    ITERATIVE (default): C-HSMAC with the multigrid-preconditioned Bi-CGSTAB (:func:`~mics_core.pressure.project`).
    RECYCLED_LU: C-HSMAC whose Bi-CGSTAB solves of the *current* operator are preconditioned by a sparse LDLᵀ
        factorisation of a recent one (:class:`~mics_core.pressure.RecycledFactorization`,
        :func:`~mics_core.pressure.project_recycled`), refactored when the operator's diagonal moved by more than
        ``CouplingSettings.refactor_change`` or a solve needs more than ``refactor_iterations`` iterations. Same
        criteria (max|div û| < D₀, each solve to ε_k, docs/method.md §4.3), so the answer is the current operator's
        to the same tolerance. Measured (docs/validation.md §7.8, before the solve target): a grain resting on its
        contacts needs no refactorisation and its steps are ≈ 15 % faster (1 instead of ≈ 5.5 Bi-CGSTAB iterations per solve); in the paper's forcing, where
        the grain rolls out of its pocket after ≈ 450 steps and the operator has to be refactored almost every step,
        it is not faster than ITERATIVE (within the noise, up to 5 % slower), so it is not the default.
    """

    ITERATIVE = "iterative"
    RECYCLED_LU = "recycled_lu"


class WallShearModel(Enum):
    """How the no-slip wall shear on the fluid next to a body is modelled in the constrained coupling
    (docs/method.md §8b, step 1); both are added on top of the viscous stencil of the mixture velocity and moved
    to the body's force, and both act only where a single body is near (:func:`_single_body_cells`).

    CELL: the per-cell model (the default until the continuous model replaced it) — the fluid part of a partially
        covered cell (0 < α_c < 1, ℓ_c > 0) relaxes towards the body velocity at k_c = c ν ℓ_c²/((1 − α_c) ΔV)²
        (:func:`_wall_friction_factor`). It is discontinuous where the surface crosses a cell face: with the wall on the face the open cell gets no
        wall shear and the stencil only half of it; with the wall a sliver inside, the full wall shear is added
        to the stencil's. Measured: the held frame's C_d changes by +4.8 % for a half-cell shift of the disc
        across the flow at 8 cells per d.
    CONTINUOUS (default): rates built so that stencil + wall shear keep a linear shear profile next to a grid-aligned
        wall steady whatever the wall's position in the cell (:func:`~mics_core.kernels.constraint_kernels.
        wall_shear_geometry`): the own-wall rate is reduced by (1 − α_c)(½ + α_c − α_c²) and also acts at
        α_c = 0 when the boundary lies in the cell, and an open (or partly covered) cell next to a partly covered
        one gets the share the stencil misses. The force and torque go to the body with the cell-centre arm.
        Measured: 0.32 % instead of 4.8 % for the half-cell shift above; the settling Re_max changes by 0.04 %
        instead of 3.0 % between a start on a node and on a cell centre (docs/validation.md §7.4a).
    """

    CELL = "cell"
    CONTINUOUS = "continuous"


@dataclass(frozen=True)
class CouplingSettings:
    """Settings of the constrained coupling's body-velocity iteration.

    max_iterations : projections per step at most [1].
    velocity_tolerance, force_tolerance : stop when, for every mobile particle k, the residual
        r_k = max(|Û − U|_x, |Û − U|_y, R_k |ω̂ − ω|) satisfies
        r_k ≤ velocity_tolerance · max-norm(Û − Uⁿ) + force_tolerance · F_k Δt/m_k + absolute_velocity_tolerance,
        F_k = max(|submerged weight|, |fluid force|): a residual force below force_tolerance of the particle's
        own force scale [1].
    absolute_velocity_tolerance : floor [m/s].
    coefficient_floor : β̃ floor inside bodies, relative to 1/ρ_f [1].
    wall_friction : coefficient of the wall shear on the fluid part of partially covered cells
        (:func:`_wall_friction_factor`; 2 = linear profile, 0 = none) [1].
    wall_shear : the wall-shear model (:class:`WallShearModel`, default CONTINUOUS).
    added_mass_coefficient : C_a of the relaxation weight w = m/(m + C_a ρ_f V) [1].
    held_pressure_solve : the pressure solve of the held-particle fast path (:class:`HeldPressureSolve`, default
        DIRECT).
    mobile_pressure_solve : the pressure solve of the general step (:class:`MobilePressureSolve`, default
        ITERATIVE).
    refactor_iterations : RECYCLED_LU refactors once a solve took more Bi-CGSTAB iterations than this [1].
    refactor_change : RECYCLED_LU refactors when the operator's diagonal changed by more than this fraction in a cell
        since the last factorisation [1].
    sub_grid_time_scale : τ [s], the time over which the step's two sub-grid terms are defined (docs/method.md §8b,
        "Sub-grid time scale"): the face–centre pressure coupling (the face velocity keeps (1 − Δt/τ) of last step's
        difference û − interp(u) between faces and centres) and the wall-shear relaxation (rate (1 − e^{−k τ})/τ).
        None (the default): τ = Δt, the scheme as it always was, whose steady state depends on Δt through both terms.
        A fixed τ ≥ Δt, e.g. the time step of the largest Δt of a time-step study, makes that steady state
        independent of Δt. It must be positive and not shorter than the time step (one within 1e-9 of Δt is Δt).
    trial_divergence_factor : the first projection of a step's body-velocity iteration (any particle mobile) stops at
        max|div û| < this × D₀ instead of D₀ [1] (≥ 1; 1: every projection to D₀, the scheme as before), unless the
        last step accepted its first trial (a grain at rest: then this one likely will too, and goes to D₀ at once);
        not used when ``max_iterations`` < 3. That projection only gives the force for the first velocity update,
        and the iteration cannot stop on a flow that does not meet D₀: a trial that meets the tolerances on it is
        checked again, unchanged, once C-HSMAC has taken that flow on to D₀. So every step still ends on a flow that
        meets D₀ and a velocity within the tolerances above (an inexact Newton step, docs/method.md §8b).
    pressure_guess_vectors : K, the solutions the ITERATIVE solve of a step with a mobile particle keeps to start
        each Bi-CGSTAB solve from their span instead of from zero (Fischer's projection, docs/method.md §4.3,
        :mod:`mics_core.linear.projected_guess`) [1] (whole number ≥ 0; 0: the zero start, the scheme as before).
        Every solve still meets its tolerance and every step D₀; only the iteration count (and the result within
        those tolerances) changes. Not used by RECYCLED_LU or by held steps.
    pore_deflation : whether the ITERATIVE solve of a step with a mobile particle corrects the pore spaces of its
        operator after every V-cycle (the fluid sealed between touching discs and the floor; docs/method.md §4.3,
        :mod:`mics_core.linear.pore_deflation`) [bool]. Like the guess, it changes the iteration count and the
        result within the tolerances only. False: the preconditioner as before. Not used by RECYCLED_LU, by held
        steps or by a general step whose particles are all fixed.
    """

    max_iterations: int = 30
    wall_friction: float = 2.0
    velocity_tolerance: float = 1.0e-3
    force_tolerance: float = 1.0e-4
    absolute_velocity_tolerance: float = 1.0e-12
    coefficient_floor: float = 1.0e-6
    added_mass_coefficient: float = 1.0
    held_pressure_solve: HeldPressureSolve = HeldPressureSolve.DIRECT
    wall_shear: WallShearModel = WallShearModel.CONTINUOUS
    mobile_pressure_solve: MobilePressureSolve = MobilePressureSolve.ITERATIVE
    refactor_iterations: int = 2
    refactor_change: float = 2.0
    sub_grid_time_scale: float | None = None
    trial_divergence_factor: float = 100.0
    pressure_guess_vectors: int = 4
    pore_deflation: bool = True

    def __post_init__(self) -> None:
        require_enums(self)
        require_whole_number(self, "max_iterations")
        require_whole_number(self, "pressure_guess_vectors", minimum=0)
        for name, unit in (("velocity_tolerance", "1"), ("force_tolerance", "1"), ("absolute_velocity_tolerance", "m/s"),
                           ("wall_friction", "1"), ("added_mass_coefficient", "1")):
            require_positive(self, name, unit, allow_zero=True)
        require_positive(self, "coefficient_floor", "1", at_most=1.0)
        require_positive(self, "refactor_iterations", "1")
        require_positive(self, "refactor_change", "1", allow_infinite=True)  # ∞: never refactor for a change
        factor = self.trial_divergence_factor
        if not (isinstance(factor, numbers.Real) and not isinstance(factor, bool) and math.isfinite(factor)
                and factor >= 1.0):
            raise ValueError(f"CouplingSettings.trial_divergence_factor must be a finite number ≥ 1 [1], got {factor!r}")
        if not isinstance(self.pore_deflation, bool):
            raise ValueError(f"CouplingSettings.pore_deflation must be True or False, got {self.pore_deflation!r}")
        tau = self.sub_grid_time_scale
        if tau is not None and not (math.isfinite(tau) and tau > 0.0):
            raise ValueError(f"CouplingSettings.sub_grid_time_scale must be a positive time in seconds or None, "
                             f"got {tau!r}")


DEFAULT_COUPLING_SETTINGS = CouplingSettings()
"""The defaults, one frozen instance: what a run without its own settings uses (the run loop passes the same object
every step, so the settings derived from it are kept, :meth:`ConstraintWorkspace.trial_pressure`)."""


def trial_pressure_settings(pressure: PressureSettings, coupling: CouplingSettings) -> PressureSettings | None:
    """The pressure settings of the body-velocity iteration's first projection: ``pressure`` with D₀ multiplied by
    ``coupling.trial_divergence_factor``; None when that factor is 1 (every projection to D₀) or ``max_iterations``
    < 3: a step must end on a flow that meets D₀, and the loose projection must leave room for its re-check and for
    a Broyden update."""
    if coupling.trial_divergence_factor == 1.0 or coupling.max_iterations < 3:
        return None
    return replace(pressure, divergence_tolerance=pressure.divergence_tolerance * coupling.trial_divergence_factor)


def sub_grid_time(coupling: CouplingSettings, time_step: float) -> float:
    """τ [s] of the step's sub-grid terms: ``coupling.sub_grid_time_scale``, or Δt when it is None or equal to Δt to
    1e-9 (a τ computed as Δt is, up to rounding, is the default scheme exactly).

    Raises ValueError when τ is shorter than Δt (the face memory 1 − Δt/τ would be negative).
    """
    tau = coupling.sub_grid_time_scale
    if tau is None or abs(tau - time_step) <= 1.0e-9 * time_step:
        return time_step
    if tau < time_step:
        raise ValueError(f"CouplingSettings.sub_grid_time_scale = {tau:.6g} s is shorter than the time step "
                         f"Δt = {time_step:.6g} s; it must be at least Δt")
    return tau


def face_memory_weight(coupling: CouplingSettings, time_step: float) -> float:
    """λ = 1 − Δt/τ [1]: the share of last step's face–centre difference û − interp(u) the faces keep (0 for τ = Δt)."""
    return max(0.0, 1.0 - time_step / sub_grid_time(coupling, time_step))


@dataclass(frozen=True)
class ConstraintReport:
    """What the constrained coupling did in one step: body-velocity iterations, final velocity change
    [m/s] between the last two iterates, and whether the tolerance was met."""

    iterations: int
    velocity_change: float
    converged: bool


class PhaseTimer:
    """Wall time of the constrained step's phases, summed over steps (a profiling aid, off by default).

    Set ``ConstraintWorkspace.timer`` (``CoupledWorkspace.constraint.timer``) to an instance to switch it on; with
    ``None`` (the default) the step only tests ``timer is not None`` at each phase boundary. Each
    :meth:`lap` charges the time since the previous lap (or :meth:`start`) to one phase of :data:`PHASES`.
    """

    PHASES = ("advection", "viscous", "constraint_setup", "pressure", "force", "dem", "geometry", "other")

    def __init__(self) -> None:
        self.totals = dict.fromkeys(self.PHASES, 0.0)
        self._last = 0.0

    def start(self) -> None:
        self._last = time.perf_counter()

    def lap(self, phase: str) -> None:
        now = time.perf_counter()
        self.totals[phase] += now - self._last
        self._last = now

    def reset(self) -> None:
        self.totals = dict.fromkeys(self.PHASES, 0.0)


class ConstraintWorkspace:
    """Preallocated arrays of the constrained coupling for one grid and particle set.

    ``timer``: a :class:`PhaseTimer` to profile the step's phases, or None (default, no timing).
    ``hold_cache``: use the held-particle fast path when every particle is fixed (default True; False forces the
    general iteration, for comparisons). The path's cached geometry lives in ``hold``.
    """

    def __init__(self, grid: Grid, particles: ParticleSet) -> None:
        self.timer: PhaseTimer | None = None
        self.hold_cache = True
        self.hold: HoldCache | None = None
        nx, ny = grid.shape
        self.fraction = np.zeros((nx, ny))  # α_c
        self.wall_length = np.zeros((nx, ny))  # ℓ_c, disc boundary inside each cell [m]
        self.continuous: ContinuousWallShear | None = None  # the last step's wall-shear geometry (its arrays reused)
        self.rigid = np.zeros((2,) + grid.padded_shape)  # α R at the centres (padded, ghosts zero)
        self.rigid_trial = np.zeros((2,) + grid.padded_shape)
        self.face_fluid = grid.new_face()  # 1 − α_f
        self.fluid_beta = grid.new_face()  # 1/ρ_f on faces (boundary rules of face_coefficients)
        self.fluid_beta_key: tuple | None = None  # (ρ_f, side codes) fluid_beta was computed for
        self.beta = grid.new_face()  # β̃ (un-floored)
        self.beta_solve = grid.new_face()  # β̃ with the floor
        self.ones_face = grid.new_face()
        self.ones_face.fill(1.0)  # β = 1 (a unit-coefficient gradient); never written
        self.face_work = grid.new_face()
        self.face_start = grid.new_face()
        # û − interp(u) at the end of the last step (before its geometry update), for a sub-grid time scale τ > Δt;
        # valid for the flow state whose step counter is face_memory_step
        self.face_memory = grid.new_face()
        self.face_memory_step = -1
        self.centre_work = np.zeros((2, nx, ny))
        self.force_density = np.zeros((2, nx, ny))
        self.unit_density = np.ones(particles.count)
        self.previous_acceleration = np.zeros((particles.count, 2))
        self.previous_angular_acceleration = np.zeros(particles.count)
        # reaction of the fluid momentum the last geometry update created in swept cells (step 5), applied in the
        # next step's force; the step-n coverage is kept here while the geometry update refills the coverage
        self.swept_force = np.zeros((particles.count, 2))
        self.swept_torque = np.zeros(particles.count)
        self.swept_active = False
        self.old_offsets = np.zeros(particles.count + 1, dtype=np.int64)
        self.old_cell_index = np.zeros((0, 2), dtype=np.int64)
        self.old_fraction = np.zeros(0)
        self.old_offset = np.zeros((0, 2))
        self.change_sum = np.zeros((nx, ny))
        self.body_change = np.zeros((nx, ny))
        self.fluid_density_field = grid.new_scalar()
        self.broyden = BroydenSolver()
        # whether the last general step accepted its first trial (a grain at rest): this step's first projection
        # then goes to D₀ at once (CouplingSettings.trial_divergence_factor); cleared by a held step and on placing
        self.first_trial_accepted = False
        self._trial_pressure = None  # (pressure settings, coupling settings, trial_pressure_settings of the two)
        self._pressure_guess: ProjectedGuess | None = None  # the mobile projections' recent solutions
        self.factorization: _pressure.RecycledFactorization | None = None  # MobilePressureSolve.RECYCLED_LU
        self.contact_plan: _contacts.ContactPlan | None = None
        self._body_constants: BodyConstants | None = None
        # per-step buffers of the general step
        self.u_n = np.zeros((2, nx, ny))
        self.viscous_force = np.zeros((2, nx, ny))
        self.fluid_increment = np.zeros((2, nx, ny))
        self.friction_density = np.zeros((2, nx, ny))
        self.momentum_change = np.zeros((2, nx, ny))
        self.acceleration = np.zeros((2, nx, ny))
        self.old_fraction_cells = np.zeros((nx, ny))
        self.zeros_cells = np.zeros((nx, ny))

    def body_constants(self, particles: ParticleSet, fluid_density: float, gravity, added_mass_coefficient: float
                       ) -> BodyConstants:
        """:class:`BodyConstants` of ``particles`` in this fluid, kept while their diameters, densities and fixed flags
        (compared byte for byte), the fluid's density, gravity and the added-mass coefficient do not change (the
        arrays are read-only)."""
        key = (particles.diameter.tobytes(), particles.density.tobytes(), particles.fixed.tobytes(),
               float(fluid_density), tuple(np.asarray(gravity, dtype=np.float64).reshape(2)),
               float(added_mass_coefficient))
        kept = self._body_constants
        if kept is None or kept.key != key:
            kept = self._body_constants = BodyConstants.of(particles, fluid_density, gravity, added_mass_coefficient,
                                                           key)
        return kept

    def fluid_face_coefficients(self, fluid_density: float, grid: Grid, boundaries: BoundaryConditions) -> np.ndarray:
        """``fluid_beta``: 1/ρ_f [m³/kg] on the faces (the boundary rules of
        :func:`~mics_core.pressure.face_coefficients`), recomputed only when ρ_f or the boundary kinds change."""
        key = (float(fluid_density), _pressure.side_codes(boundaries).tobytes())
        if self.fluid_beta_key != key:
            self.fluid_density_field.fill(fluid_density)
            _pressure.face_coefficients(self.fluid_density_field, grid, boundaries, out=self.fluid_beta)
            self.fluid_beta_key = key
        return self.fluid_beta

    def pressure_guess(self, cells: int, vectors: int) -> ProjectedGuess | None:
        """The mobile projections' :class:`~mics_core.linear.projected_guess.ProjectedGuess` of ``vectors`` solutions
        (kept from step to step; a new, empty one when the size changes); None for 0 vectors, which also drops the
        kept one."""
        if vectors == 0:
            self._pressure_guess = None
            return None
        guess = self._pressure_guess
        if guess is None or not guess.matches(cells, vectors):
            guess = self._pressure_guess = ProjectedGuess(cells, vectors)
        return guess

    def trial_pressure(self, pressure: PressureSettings, coupling: CouplingSettings) -> PressureSettings | None:
        """:func:`trial_pressure_settings` of ``pressure`` and ``coupling``, kept while the run passes the same two
        objects (a dataclass copy per step otherwise)."""
        kept = self._trial_pressure
        if kept is None or kept[0] is not pressure or kept[1] is not coupling:
            kept = self._trial_pressure = (pressure, coupling, trial_pressure_settings(pressure, coupling))
        return kept[2]

    def forget_pressure_guess(self) -> None:
        """Drop the mobile projections' stored solutions (after particles are placed by hand: the next solves start
        from zero rather than from a guess of the old geometry's history)."""
        if self._pressure_guess is not None:
            self._pressure_guess.forget()

    def forget_swept_exchange(self) -> None:
        """Drop the pending swept-cell exchange (after particles are placed by hand rather than moved by a step)."""
        self.swept_force[...] = 0.0
        self.swept_torque[...] = 0.0
        self.swept_active = False

    def forget_face_memory(self) -> None:
        """Drop the kept face–centre difference (after particles are placed by hand: it belongs to the old geometry)."""
        self.face_memory_step = -1

    def renumber_steps(self, old_step: int, new_step: int) -> None:
        """Keep the face–centre difference across a relabelling of the flow state's step counter (a clock restarted
        between phases): the memory of step ``old_step`` becomes that of ``new_step``."""
        if self.face_memory_step == old_step:
            self.face_memory_step = new_step


def _rigid_field(coverage: _particles.Coverage, particles: ParticleSet, out: np.ndarray) -> np.ndarray:
    """α_c R_c on the padded centres (the body part of the grid velocity), ghosts zero."""
    out.fill(0.0)
    return _particles.impose_rigid_motion(coverage, particles, out)


def _single_body_cells(coverage: _particles.Coverage, boundaries: BoundaryConditions, out: np.ndarray | None = None,
                       count: np.ndarray | None = None) -> np.ndarray:
    """1 where a cell's 3 × 3 neighbourhood touches one body only, else 0 (nx, ny), into ``out`` (float) when given;
    ``count``: (nx, ny) int64 scratch, allocated when not given.

    Bodies are the discs and the non-periodic sides of the domain (walls). Where two bodies meet — the gap at a
    contact point, a disc near a wall — the wall-shear model of one smooth surface does not hold (the fluid
    there is squeezed between two surfaces and the model would lock it, resisting any relative motion of the
    two bodies); those cells get no wall shear.
    """
    nx, ny = coverage.grid.shape
    if out is None:
        out = np.empty((nx, ny))
    if count is None:
        count = np.empty((nx, ny), dtype=np.int64)
    out.fill(0.0)  # the kernel stamps particle marks into it before writing the mask
    _pkernels.single_body_mask(coverage.offsets, coverage.cell_index, nx, ny, coverage.periodic[0],
                               coverage.periodic[1], not boundaries.periodic(0), not boundaries.periodic(1), count, out)
    return out


def _single_body_wall_length(coverage: _particles.Coverage, particles: ParticleSet, boundaries: BoundaryConditions,
                             out: np.ndarray) -> np.ndarray:
    """ℓ_c [m], the disc boundary inside each cell (8 samples per cell side), zero where more than one body is near
    (:func:`_single_body_cells`): the wall length of the cell wall-shear model. Written into ``out`` (nx, ny)."""
    grid = coverage.grid
    _pkernels.boundary_length(particles.position, particles.radius, grid.origin_x, grid.origin_y, grid.dx, grid.dy,
                              grid.nx, grid.ny, coverage.periodic[0], coverage.periodic[1], 8.0, out)
    out *= _single_body_cells(coverage, boundaries)
    return out


def _wall_friction_factor(fraction, wall_length, viscosity, cell_volume, time_step, coefficient, time_scale=None):
    """The cell wall-shear model's step factor F_c = −(1 − e^{−k_c Δt}), the mask χ_c of the cells where it acts, and
    the fraction used in the division (0.5 outside the mask).

    The fluid part of cell c (area (1 − α_c) ΔV) touches the body along the length ℓ_c (``wall_length``) of the disc
    boundary inside the cell; its centroid lies about δ_c = (1 − α_c) ΔV/(2 ℓ_c) from the wall. A linear velocity
    profile from the wall gives the shear μ (u_fl − R_c)/δ_c on ℓ_c, i.e. the rate
        k_c = coefficient · ν ℓ_c² / ((1 − α_c) ΔV)²      (coefficient 2 for the linear profile),
    applied exactly over the step to the fluid part: Δu_c = F_c (u_c − R_c), R_c the body's rigid velocity at the
    cell centre, u_c − R_c = (1 − α_c)(u_fl − R_c) (:func:`~mics_core.kernels.constraint_kernels.mobile_predictor_parts`).
    It is the no-slip condition's shear inside the cell, which the viscous term of the cell-averaged velocity does
    not see; k_c depends on the geometry and ν only, not on Δt.

    With a sub-grid time scale τ ≠ Δt (``time_scale``, :attr:`CouplingSettings.sub_grid_time_scale`) the factor is
    F_c = −(1 − e^{−k_c τ}) Δt/τ: the relaxation over τ applied at the rate per unit time it has over τ, so that its
    share of the steady balance, F_c/Δt, does not depend on Δt."""
    inside = (fraction > 0.0) & (fraction < 1.0) & (wall_length > 0.0)
    safe = np.where(inside, fraction, 0.5)
    rate = np.where(inside, coefficient * viscosity * wall_length ** 2 / ((1.0 - safe) * cell_volume) ** 2, 0.0)
    if time_scale is None or time_scale == time_step:
        return -(1.0 - np.exp(-rate * time_step)), inside, safe
    return -(1.0 - np.exp(-rate * time_scale)) * (time_step / time_scale), inside, safe


class ContinuousWallShear:
    """Geometry of ``WallShearModel.CONTINUOUS`` at the step-n positions: per cell the body index (−1: no wall
    shear), the arm x_c − X_k [m] and the step factor F_c [1]
    (:func:`~mics_core.kernels.constraint_kernels.wall_shear_geometry`), plus the output buffers of
    :func:`~mics_core.kernels.constraint_kernels.wall_shear_increment`.

    ``reuse``: an earlier instance of the same grid and particle count whose arrays this one takes over and
    overwrites (a step's geometry replaces the last one's; the constrained step keeps one instance per workspace
    instead of allocating about ten arrays every step). Every array is rewritten whole, so the result does not
    depend on what the reused arrays held."""

    def __init__(self, coverage: _particles.Coverage, particles: ParticleSet, fraction: np.ndarray,
                 boundaries: BoundaryConditions, viscosity: float, time_step: float, coefficient: float,
                 time_scale: float | None = None, reuse: "ContinuousWallShear | None" = None) -> None:
        grid = coverage.grid
        relaxation_time = time_step if time_scale is None else time_scale
        nx, ny = grid.shape
        if reuse is not None and reuse.body.shape == (nx, ny) and reuse.torque.shape == (particles.count,):
            self.body, self.arm, self.factor, self.increment = reuse.body, reuse.arm, reuse.factor, reuse.increment
            self.force, self.torque = reuse.force, reuse.torque
            self._wall_length, self._facing, self._mask = reuse._wall_length, reuse._facing, reuse._mask
            self._count = reuse._count
        else:
            self.body = np.empty((nx, ny), dtype=np.int64)
            self.arm = np.empty((2, nx, ny))
            self.factor = np.empty((nx, ny))
            self.increment = np.empty((2, nx, ny))
            self.force = np.empty((particles.count, 2))
            self.torque = np.empty(particles.count)
            self._wall_length = np.empty((nx, ny))  # scratch of the geometry kernels
            self._facing = np.empty((4, nx, ny))
            self._mask = np.empty((nx, ny))
            self._count = np.empty((nx, ny), dtype=np.int64)
        if coefficient <= 0.0 or particles.count == 0:
            self.body.fill(-1)
            self.arm.fill(0.0)
            self.factor.fill(0.0)
            self.increment.fill(0.0)
            self.force.fill(0.0)
            self.torque.fill(0.0)
            return
        _pkernels.boundary_length_and_facing(particles.position, particles.radius, grid.origin_x, grid.origin_y,
                                             grid.dx, grid.dy, nx, ny, coverage.periodic[0], coverage.periodic[1], 8.0,
                                             self._wall_length, self._facing)
        mask = _single_body_cells(coverage, boundaries, self._mask, self._count)
        _ckernels.wall_shear_geometry(coverage.offsets, coverage.cell_index, coverage.offset,
                                      np.ascontiguousarray(fraction), self._wall_length, self._facing, mask, nx, ny,
                                      coverage.periodic[0], coverage.periodic[1], grid.dx, grid.dy, viscosity,
                                      coefficient, relaxation_time, self.body, self.arm, self.factor)
        if relaxation_time != time_step:  # F_c = −(1 − e^{−k_c τ}) Δt/τ (:func:`_wall_friction_factor`)
            self.factor *= time_step / relaxation_time

    def apply(self, velocity: np.ndarray, particles: ParticleSet, fluid_density: float, cell_volume: float,
              time_step: float) -> np.ndarray:
        """Δu of the wall shear from the padded ``velocity`` and the bodies' velocities [m/s]; fills ``force``,
        ``torque`` (the bodies' share)."""
        _ckernels.wall_shear_increment(velocity, GHOST, self.factor, self.body, self.arm, particles.velocity,
                                       particles.angular_velocity, fluid_density, cell_volume, time_step,
                                       self.increment, self.force, self.torque)
        return self.increment


def _face_fluid_fraction(fraction: np.ndarray, periodic: tuple[bool, bool], out: np.ndarray) -> np.ndarray:
    """1 − α_f on every face, α_f = ½(α_L + α_R) (the rigid-motion face rule); boundary faces of non-periodic
    axes 1 (their normal velocity belongs to the boundary condition)
    (:func:`~mics_core.kernels.constraint_kernels.face_fluid_fraction`)."""
    _ckernels.face_fluid_fraction(np.ascontiguousarray(fraction), bool(periodic[0]), bool(periodic[1]), out)
    return out


def _force_on_bodies(coverage, workspace, acceleration_density, particles):
    """Force [N/m] and torque [N] on every particle: Σ_c α_c ΔV f_c over the cells it covers, f_c the force density
    ``acceleration_density`` [N/m³] (2, nx, ny) (the unit density makes :func:`~mics_core.particles.fluid_force`'s
    ρ-weighted sum a plain volume integral)."""
    force = np.empty((particles.count, 2))
    torque = np.empty(particles.count)
    g = coverage.grid
    _pkernels.fluid_force(coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset,
                          workspace.unit_density, g.cell_volume, acceleration_density, force, torque)
    return force, torque


class HoldCache:
    """What a step with every particle fixed computes from the geometry alone, kept while nothing changes.

    With all particles fixed the body velocity is known (U = 0: one projection, no body-velocity iteration) and the
    particles never move, so the step-n geometry — α_c, the face fractions, the rigid field, the wall-shear factor and
    mask, β̃ and its floored copy, the mixture β of eq. (15), and the multigrid operator built from β̃ — is the same
    every step. It is rebuilt whenever :meth:`matches` fails: other positions, diameters or densities, other boundary
    kinds, fluid, Δt, face interpolation, preconditioner or coupling settings, or a mixture ρ or μ on the grid that
    is not the one the cache was built with. Boundary *data* that a forcing schedule changes every step (the mean
    pressure drop, inlet speeds) do not rebuild it: :meth:`use_boundaries` refreshes the little that depends on them.
    The projection uses a :class:`~mics_core.pressure.PressureWorkspace` of its own (the shared one is re-discretised
    by every other projection), so its operator can be kept; with
    ``HeldPressureSolve.DIRECT`` (the default) that operator is also factored once (``direct``, a
    :class:`~mics_core.linear.direct.DirectPoissonSolver`), rebuilt with the cache.
    """

    def __init__(self, state: FlowState, particles: ParticleSet, grid: Grid, boundaries: BoundaryConditions,
                 fluid: FluidProperties, settings: SolverSettings, coverage: _particles.Coverage,
                 coupling: CouplingSettings) -> None:
        nx, ny = grid.shape
        dt = settings.time_step
        rho_f = fluid.density
        self.position = particles.position.copy()
        self.diameter = particles.diameter.copy()
        self.particle_density = particles.density.copy()
        self.fluid = fluid
        self.time_step = dt
        self.face_interpolation = settings.face_interpolation
        self.preconditioner = settings.pressure.preconditioner
        self.splitting = settings.advection_splitting
        self.coupling = coupling
        self.density = state.density.copy()
        self.viscosity = state.viscosity.copy()
        # ρ, μ as the general step's geometry update leaves them (the same positions): normally the grid's already
        self.end_density = state.density.copy()
        self.end_viscosity = state.viscosity.copy()
        _particles.update_mixture_properties(coverage, particles, fluid, self.end_density, self.end_viscosity)
        plans = GhostPlans(grid, boundaries)
        plans.scalar.fill(self.end_density)
        plans.scalar.fill(self.end_viscosity)
        self.refresh_properties = not (np.array_equal(self.end_density, state.density)
                                       and np.array_equal(self.end_viscosity, state.viscosity))

        self.fraction = _particles.volume_fraction(coverage, out=np.zeros((nx, ny)))
        self.face_fluid = _face_fluid_fraction(self.fraction, coverage.periodic, grid.new_face())
        rigid = _rigid_field(coverage, particles, grid.new_vector())
        self.rigid = np.ascontiguousarray(rigid[:, GHOST:GHOST + nx, GHOST:GHOST + ny])
        self.continuous = None
        if coupling.wall_shear is WallShearModel.CONTINUOUS:
            self.continuous = ContinuousWallShear(coverage, particles, self.fraction, boundaries,
                                                  fluid.kinematic_viscosity, dt, coupling.wall_friction,
                                                  sub_grid_time(coupling, dt))
            self.friction_factor = np.zeros((nx, ny))
            self.inside = np.zeros((nx, ny))
        elif coupling.wall_friction > 0.0:
            wall_length = _single_body_wall_length(coverage, particles, boundaries, np.zeros((nx, ny)))
            factor, inside, _ = _wall_friction_factor(self.fraction, wall_length, fluid.kinematic_viscosity,
                                                      grid.cell_volume, dt, coupling.wall_friction,
                                                      sub_grid_time(coupling, dt))
            self.friction_factor = np.ascontiguousarray(factor)
            self.inside = inside.astype(np.float64)
        else:
            self.friction_factor = np.zeros((nx, ny))
            self.inside = np.zeros((nx, ny))
        fluid_density_field = grid.new_scalar()
        fluid_density_field.fill(rho_f)
        self.fluid_beta = _pressure.face_coefficients(fluid_density_field, grid, boundaries)
        self.beta = self.fluid_beta * self.face_fluid
        self.beta_solve = np.maximum(self.beta, coupling.coefficient_floor * self.fluid_beta)
        self.ones_face = grid.new_face()
        self.ones_face.fill(1.0)
        self.mixture_beta = _pressure.face_coefficients(state.density, grid, boundaries)
        self.body_force = _particles.submerged_weight(particles, rho_f, fluid.gravity)
        self.codes = _pressure.side_codes(boundaries)
        self.kinds = boundaries.kinds
        self.grid = grid
        self.spacing = np.array([grid.dx, grid.dy])
        self.use_boundaries(boundaries)
        self.cubic = settings.face_interpolation is FaceInterpolation.CUBIC
        self.pressure_workspace = _pressure.PressureWorkspace(grid, boundaries, settings.pressure.preconditioner)
        self.operator_ready = False  # the own workspace's operator is built by the first projection
        self.direct = None  # the LU of that operator (HeldPressureSolve.DIRECT)
        if coupling.held_pressure_solve is HeldPressureSolve.DIRECT:
            self.pressure_workspace.solver.set_coefficients(self.beta_solve)
            self.operator_ready = True
            self.direct = DirectPoissonSolver(self.pressure_workspace.solver.hierarchy, grid.cells)
        self.contact_parameters = None  # the parameters and contact duration of the last full DEM call
        self.contact_duration = None
        # per-step buffers
        self.viscous_force = np.zeros((2, nx, ny))
        self.friction_density = np.zeros((2, nx, ny))
        self.acceleration = np.zeros((2, nx, ny))

    def use_boundaries(self, boundaries: BoundaryConditions) -> None:
        """Take this step's boundary data (same kinds): the mean pressure gradient ΔP/L and the inlet speeds."""
        self.boundaries = boundaries
        self.mean_gradient = _pressure.mean_pressure_gradient(self.grid, boundaries)
        self.inlet_speed, self.inlet_parabolic = _pressure.inlet_arrays(boundaries)

    def matches(self, state: FlowState, particles: ParticleSet, boundaries: BoundaryConditions, fluid: FluidProperties,
                settings: SolverSettings, coupling: CouplingSettings) -> bool:
        """Whether the cached geometry is that of this step (class docstring; boundary data may differ)."""
        return ((boundaries is self.boundaries or boundaries.kinds == self.kinds)
                and settings.time_step == self.time_step
                and settings.face_interpolation is self.face_interpolation
                and settings.pressure.preconditioner is self.preconditioner
                and settings.advection_splitting is self.splitting
                and (coupling is self.coupling or coupling == self.coupling)
                and (fluid is self.fluid or fluid == self.fluid)
                and same_values(particles.position, self.position)
                and same_values(particles.diameter, self.diameter)
                and same_values(particles.density, self.particle_density)
                and same_values(state.density, self.density)
                and same_values(state.viscosity, self.viscosity))


def _face_acceleration(cache: HoldCache, grid: Grid, pressure: np.ndarray, beta: np.ndarray, out: np.ndarray) -> None:
    """:func:`mics_core.pressure.pressure_face_acceleration` with the cached boundary codes and mean gradient."""
    _prkernels.pressure_face_acceleration(out, pressure, GHOST, beta, grid.nx, grid.ny, cache.spacing, cache.codes,
                                          cache.mean_gradient)


def _add_face_memory(state: FlowState, ws: ConstraintWorkspace, weight: float) -> None:
    """û⁰ += λ D, D = û − interp(u) kept at the end of the last step (:func:`_keep_face_memory`), when there is one
    for this flow state's step (a sub-grid time scale τ > Δt, docs/method.md §8b)."""
    if weight > 0.0 and ws.face_memory_step == state.step:
        state.face_velocity += weight * ws.face_memory


def _keep_face_memory(state: FlowState, ws: ConstraintWorkspace, weight: float, nx: int, ny: int, codes,
                      inlet_speed, inlet_parabolic, cubic: bool) -> None:
    """D = û^{n+1} − interp(u^{n+1}) for the next step (``state.velocity`` padded, its ghosts filled), and mark it as
    belonging to the step the state is about to reach; nothing when λ = 0."""
    if weight > 0.0:
        _prkernels.interpolate_to_faces(state.velocity, GHOST, nx, ny, codes, inlet_speed, inlet_parabolic, cubic,
                                        ws.face_memory)
        np.subtract(state.face_velocity, ws.face_memory, out=ws.face_memory)
        ws.face_memory_step = state.step + 1
    else:
        ws.face_memory_step = -1


def _held_step(state, particles, contact_state, grid, boundaries, fluid, settings, contact_parameters, fws, coverage,
               ws, coupling, timer):
    """:func:`constrained_step` when every particle is fixed (``ConstraintWorkspace.hold_cache``).

    The general step with U = 0 known: one projection, no body-velocity iteration, the geometry of
    :class:`HoldCache` instead of recomputing it, no geometry update (nothing moves: ρ, μ, the coverage and the fluid
    parts stay; the fully covered cells get the bodies' zero velocity). Same arithmetic in the same order as the
    general step, so with ``HeldPressureSolve.ITERATIVE`` flow, pressure and forces are bit for bit those of the
    general step (tests/test_hold_phase.py); with DIRECT the projection's first solve is exact
    (:func:`mics_core.pressure.project_direct`) and the results agree to the iterative solver's tolerance.
    """
    ws.first_trial_accepted = False  # the next general step starts from a held state
    cache = ws.hold
    if cache is None or not cache.matches(state, particles, boundaries, fluid, settings, coupling):
        cache = ws.hold = HoldCache(state, particles, grid, boundaries, fluid, settings, coverage, coupling)
    elif boundaries is not cache.boundaries:  # a forcing schedule: new data, same kinds
        cache.use_boundaries(boundaries)
    dt = settings.time_step
    rho_f = fluid.density
    g, nx, ny = GHOST, grid.nx, grid.ny
    if timer is not None:
        timer.lap("constraint_setup")

    rates(state, grid, settings, fws, timer)  # A, V of the mixture velocity
    predicted = fws.predicted
    if cache.continuous is not None:
        increment = cache.continuous.apply(state.velocity, particles, rho_f, grid.cell_volume, dt)
        _ckernels.held_predictor_increment(state.velocity, fws.advection, fws.viscous, state.density, cache.fraction,
                                           increment, cache.rigid, rho_f, dt, g, nx, ny, predicted,
                                           cache.viscous_force)
    else:
        _ckernels.held_predictor(state.velocity, fws.advection, fws.viscous, state.density, cache.fraction,
                                 cache.friction_factor, cache.inside, cache.rigid, rho_f, dt, g, nx, ny, predicted,
                                 cache.viscous_force, cache.friction_density)
    fws.ghosts.velocity.fill(predicted)
    _prkernels.interpolate_to_faces(predicted, g, nx, ny, cache.codes, cache.inlet_speed, cache.inlet_parabolic,
                                    cache.cubic, ws.face_work)
    _face_acceleration(cache, grid, state.pressure, cache.beta_solve, fws.face_pressure_acceleration)
    np.multiply(fws.face_pressure_acceleration, dt, out=state.face_velocity)
    np.add(ws.face_work, state.face_velocity, out=state.face_velocity)
    memory_weight = face_memory_weight(coupling, dt)
    _add_face_memory(state, ws, memory_weight)
    ws.broyden.start_step()
    if timer is not None:
        timer.lap("constraint_setup")

    if cache.direct is not None:
        pr = _pressure.project_direct(state.face_velocity, state.pressure, cache.beta_solve, grid, boundaries, dt,
                                      settings.pressure, cache.pressure_workspace, cache.direct)
    else:
        pr = _pressure.project(state.face_velocity, state.pressure, cache.beta_solve, grid, boundaries, dt,
                               settings.pressure, cache.pressure_workspace,
                               refresh_coefficients=not cache.operator_ready)
        cache.operator_ready = True
    if timer is not None:
        timer.lap("pressure")

    # surface-force density on the body part: ρ_f A + ∇·τ + P − wall-shear momentum
    _face_acceleration(cache, grid, state.pressure, cache.ones_face, fws.face_pressure_acceleration)
    _prkernels.centre_mean(fws.face_pressure_acceleration, nx, ny, ws.centre_work)
    _ckernels.held_force_density(fws.advection, cache.viscous_force, ws.centre_work, cache.friction_density, rho_f,
                                 ws.force_density)
    fluid_force, fluid_torque = _force_on_bodies(coverage, ws, ws.force_density, particles)
    if cache.continuous is not None:
        fluid_force += cache.continuous.force
        fluid_torque += cache.continuous.torque
    if timer is not None:
        timer.lap("force")
    body_force = cache.body_force.copy()
    if cache.contact_parameters is contact_parameters or (cache.contact_parameters is not None
                                                          and cache.contact_parameters == contact_parameters):
        contact_report = _contacts.advance_all_fixed(particles, contact_state, dt, cache.contact_duration)
    else:  # the full call (argument checks) once; it takes the same all-fixed branch
        contact_report = _contacts.advance(particles, contact_state, fluid_force + body_force, fluid_torque, dt,
                                           contact_parameters, grid, boundaries)
        cache.contact_parameters = contact_parameters
        cache.contact_duration = contact_report.contact_duration
    if timer is not None:
        timer.lap("dem")

    # centres (fluid pressure acceleration, as the general step) and the geometry update of fixed bodies
    _face_acceleration(cache, grid, state.pressure, cache.fluid_beta, fws.face_pressure_acceleration)
    _ckernels.held_centre_update(fws.face_pressure_acceleration, cache.face_fluid, cache.fraction, predicted, dt,
                                 g, nx, ny, ws.centre_work, state.velocity)
    fws.ghosts.velocity.fill(state.velocity)
    _keep_face_memory(state, ws, memory_weight, nx, ny, cache.codes, cache.inlet_speed, cache.inlet_parabolic,
                      cache.cubic)
    if timer is not None:
        timer.lap("geometry")

    # paper's eq. (15) from the same step, for comparison (mixture β of the unchanged ρ)
    fws.beta[...] = cache.mixture_beta
    _face_acceleration(cache, grid, state.pressure, cache.mixture_beta, ws.face_work)
    _prkernels.centre_mean(ws.face_work, nx, ny, fws.pressure_acceleration)
    _ckernels.sum_three(fws.advection, fws.viscous, fws.pressure_acceleration, cache.acceleration)
    paper_force, paper_torque = _particles.fluid_force(coverage, particles, cache.acceleration)
    if timer is not None:
        timer.lap("force")
    if cache.refresh_properties:  # ρ, μ were not the coverage's: the general step's geometry update sets them
        state.density[...] = cache.end_density
        state.viscosity[...] = cache.end_viscosity

    state.time += dt
    state.step += 1
    cmax, finite = courant_and_finite(state.velocity, state.pressure, g, nx, ny, dt / grid.dx, dt / grid.dy)
    fluid_report = StepReport(state.step, state.time, pr.outer_iterations, pr.inner_iterations, pr.max_divergence,
                              pr.converged, cmax, finite)
    constraint = ConstraintReport(1, 0.0, True)
    if timer is not None:
        timer.lap("other")
    return (fluid_report, contact_report, fluid_force, fluid_torque, body_force, paper_force, paper_torque,
            constraint)


def constrained_step(state: FlowState, particles: ParticleSet, contact_state: _contacts.ContactState, grid: Grid,
                     boundaries: BoundaryConditions, fluid: FluidProperties, settings: SolverSettings,
                     contact_parameters: ContactParameters, fluid_workspace: FluidWorkspace,
                     coverage: _particles.Coverage, workspace: ConstraintWorkspace, coupling: CouplingSettings):
    """One step of the constrained coupling (module docstring), in place.

    Returns (StepReport, ContactReport, fluid_force, fluid_torque, body_force, equation_15_force,
    equation_15_torque, ConstraintReport). ``coverage`` must hold the step-n positions on entry and holds the
    step-(n+1) positions on exit; ρ, μ are updated to them.
    """
    if settings.gravity_placement is not GravityPlacement.PARTICLE_EQUATION:
        raise ValueError("the constrained coupling needs gravity in the particle equation "
                         "(gravity_placement: particle_equation); use coupling 'paper' for gravity on the grid")
    ws = workspace
    timer = ws.timer
    if timer is not None:
        timer.start()
    fws = fluid_workspace
    fws.update(boundaries)
    if ws.hold_cache and particles.count and particles.fixed.all():
        if ws.swept_active:  # nothing moves while every particle is fixed: no exchange is pending at release
            ws.forget_swept_exchange()
        return _held_step(state, particles, contact_state, grid, boundaries, fluid, settings, contact_parameters, fws,
                          coverage, ws, coupling, timer)
    dt = settings.time_step
    rho_f = fluid.density
    g, nx, ny = GHOST, grid.nx, grid.ny

    # geometry of step n
    _particles.volume_fraction(coverage, out=ws.fraction)
    _face_fluid_fraction(ws.fraction, coverage.periodic, ws.face_fluid)
    fraction = ws.fraction
    _rigid_field(coverage, particles, ws.rigid)  # α R(Uⁿ)
    if timer is not None:
        timer.lap("constraint_setup")

    # A, V of the mixture velocity (the step builds its own predictor and faces from them)
    rates(state, grid, settings, fws, timer)
    u_n = ws.u_n
    viscous_force = ws.viscous_force  # ∇·τ [N/m³]
    fluid_increment = ws.fluid_increment
    friction_density = ws.friction_density
    # wall shear on the fluid part of partially covered cells (module docstring, step 1)
    continuous = None
    if coupling.wall_shear is WallShearModel.CONTINUOUS:
        # the cell model's fused parts with no cell wall shear (χ = 0): uⁿ, ∇·τ and (1 − α) Δt (A + ∇·τ/ρ_f)
        _ckernels.mobile_predictor_parts(state.velocity, fws.advection, fws.viscous, state.density, fraction,
                                         ws.zeros_cells, ws.zeros_cells, ws.rigid, rho_f, dt, g, nx, ny, u_n,
                                         fluid_increment, viscous_force, friction_density)
        continuous = ws.continuous = ContinuousWallShear(coverage, particles, fraction, boundaries,
                                                         fluid.kinematic_viscosity, dt, coupling.wall_friction,
                                                         sub_grid_time(coupling, dt), reuse=ws.continuous)
        fluid_increment += continuous.apply(state.velocity, particles, rho_f, grid.cell_volume, dt)
        friction_density.fill(0.0)
    else:  # the cell model, fused (:func:`~mics_core.kernels.constraint_kernels.mobile_predictor_parts`)
        _single_body_wall_length(coverage, particles, boundaries, ws.wall_length)
        if coupling.wall_friction > 0.0:
            factor, inside, _ = _wall_friction_factor(fraction, ws.wall_length, fluid.kinematic_viscosity,
                                                      grid.cell_volume, dt, coupling.wall_friction,
                                                      sub_grid_time(coupling, dt))
            factor, inside = np.ascontiguousarray(factor), inside.astype(np.float64)
        else:
            factor = inside = ws.zeros_cells
        _ckernels.mobile_predictor_parts(state.velocity, fws.advection, fws.viscous, state.density, fraction, factor,
                                         inside, ws.rigid, rho_f, dt, g, nx, ny, u_n, fluid_increment, viscous_force,
                                         friction_density)

    # face coefficients β̃ = (1 − α_f)/ρ_f, and the floored one for the solve
    ws.fluid_face_coefficients(rho_f, grid, boundaries)  # 1/ρ_f on the faces, into ws.fluid_beta
    np.multiply(ws.fluid_beta, ws.face_fluid, out=ws.beta)
    np.maximum(ws.beta, coupling.coefficient_floor * ws.fluid_beta, out=ws.beta_solve)

    constants = ws.body_constants(particles, rho_f, fluid.gravity, coupling.added_mass_coefficient)
    mobile_index, mass, radius = constants.mobile_index, constants.mass, constants.radius
    any_mobile = mobile_index.size > 0
    body_force = constants.body_force.copy()  # returned in the step's report
    start_particles = _motion_copy(particles)
    start_contacts = contact_state.copy()

    # initial guess of the end-of-step body velocity
    trial = _motion_copy(particles)
    trial.velocity[mobile_index] += dt * ws.previous_acceleration[mobile_index]
    trial.angular_velocity[mobile_index] += dt * ws.previous_angular_acceleration[mobile_index]

    pressure_n = state.pressure.copy()
    predicted = fws.predicted

    # boundary data of the kernels, once per step
    codes = _pressure.side_codes(boundaries)
    mean_gradient = _pressure.mean_pressure_gradient(grid, boundaries)
    inlet_speed, inlet_parabolic = _pressure.inlet_arrays(boundaries)
    cubic = settings.face_interpolation is FaceInterpolation.CUBIC
    spacing = grid.spacing

    def build_predictor(trial_particles):
        _rigid_field(coverage, trial_particles, ws.rigid_trial)
        _ckernels.mobile_predictor(u_n, fluid_increment, ws.rigid_trial, ws.rigid, g, nx, ny, predicted)
        fws.ghosts.velocity.fill(predicted)
        _prkernels.interpolate_to_faces(predicted, g, nx, ny, codes, inlet_speed, inlet_parabolic, cubic, ws.face_work)
        return ws.face_work

    faces = build_predictor(trial)
    _prkernels.pressure_face_acceleration(fws.face_pressure_acceleration, pressure_n, g, ws.beta_solve, nx, ny, spacing,
                                          codes, mean_gradient)
    np.multiply(fws.face_pressure_acceleration, dt, out=state.face_velocity)  # û⁰ = interp(u*) + Δt β̃ a_p(pⁿ)
    state.face_velocity += faces
    memory_weight = face_memory_weight(coupling, dt)
    _add_face_memory(state, ws, memory_weight)
    ws.face_start[...] = faces  # interp(u*) of the current trial, to shift the faces when U changes
    pressure_workspace = fws.pressure_workspace(settings.pressure.preconditioner)
    factorization = None
    if coupling.mobile_pressure_solve is MobilePressureSolve.RECYCLED_LU:
        factorization = ws.factorization
        if (factorization is None or factorization.workspace is not pressure_workspace
                or factorization.refactor_iterations != coupling.refactor_iterations
                or factorization.refactor_change != coupling.refactor_change):
            factorization = ws.factorization = _pressure.RecycledFactorization(
                pressure_workspace, coupling.refactor_iterations, coupling.refactor_change)

    contact_plan = ws.contact_plan  # the DEM's particle- and settings-derived data, kept while they do not change
    if contact_plan is None or not contact_plan.matches(particles, dt, contact_parameters, grid, boundaries):
        contact_plan = ws.contact_plan = _contacts.ContactPlan(particles, dt, contact_parameters, grid, boundaries)

    x_start = _pack(start_particles, radius, mobile_index)
    ws.broyden.start_step()
    outer_total = inner_total = 0
    iterations = 0
    change = 0.0
    converged = not any_mobile
    contact_report = None
    if timer is not None:
        timer.lap("constraint_setup")
    trial_pressure = ws.trial_pressure(settings.pressure, coupling)
    guess = (ws.pressure_guess(grid.cells, coupling.pressure_guess_vectors)
             if any_mobile and factorization is None else None)  # RECYCLED_LU solves without it
    # with every particle fixed the general step stays the held path's arithmetic (no guess, no deflation)
    deflate = coupling.pore_deflation and any_mobile
    updated = False  # a Broyden update was made (the first trial was not accepted)
    while True:
        iterations += 1
        # the first projection to the trial D₀ (CouplingSettings.trial_divergence_factor) unless the last step
        # accepted its first trial; a step ends only on a flow that meets D₀
        loose = (iterations == 1 and trial_pressure is not None and any_mobile
                 and not ws.first_trial_accepted)
        psettings = trial_pressure if loose else settings.pressure
        # β̃ is the same in every iteration of the step: its operator is built by the first projection only
        if factorization is not None:
            pr = _pressure.project_recycled(state.face_velocity, state.pressure, ws.beta_solve, grid, boundaries, dt,
                                            psettings, factorization, refresh_coefficients=iterations == 1)
        else:
            pr = _pressure.project(state.face_velocity, state.pressure, ws.beta_solve, grid, boundaries, dt,
                                   psettings, pressure_workspace, refresh_coefficients=iterations == 1,
                                   guess=guess, deflate_pores=deflate)
        if timer is not None:
            timer.lap("pressure")
        outer_total += pr.outer_iterations
        inner_total += pr.inner_iterations
        # surface-force density on the body part: ρ_f A + ∇·τ + P
        _prkernels.pressure_face_acceleration(fws.face_pressure_acceleration, state.pressure, g, ws.ones_face, nx, ny,
                                              spacing, codes, mean_gradient)
        _prkernels.centre_mean(fws.face_pressure_acceleration, nx, ny, ws.centre_work)
        _ckernels.held_force_density(fws.advection, viscous_force, ws.centre_work, friction_density, rho_f,
                                     ws.force_density)
        fluid_force, fluid_torque = _force_on_bodies(coverage, ws, ws.force_density, particles)
        if continuous is not None:  # the momentum the wall shear took from the fluid
            fluid_force += continuous.force
            fluid_torque += continuous.torque
        if ws.swept_active:  # the swept-cell exchange of the last geometry update (step 5)
            fluid_force += ws.swept_force
            fluid_torque += ws.swept_torque
        if timer is not None:
            timer.lap("force")
        if not any_mobile:
            particles_result = particles
            contact_report = _contacts.advance_planned(particles, contact_state, fluid_force + body_force,
                                                       fluid_torque, contact_plan)
            if timer is not None:
                timer.lap("dem")
            break
        # DEM from the step-n state with this force
        candidate = _motion_copy(start_particles)
        # the DEM kernel only reads the contact history and the wrapper replaces it with new arrays, so each
        # candidate may start from the step's own copy of it without copying it again
        candidate_contacts = _contacts.ContactState(start_contacts.first, start_contacts.second,
                                                    start_contacts.tangential_displacement, start_contacts.status)
        candidate_report = _contacts.advance_planned_deferred(candidate, candidate_contacts, fluid_force + body_force,
                                                              fluid_torque, contact_plan)
        x_trial = np.empty_like(x_start)
        residual = np.empty_like(x_start)
        change, met = _ckernels.body_velocity_residual(
            trial.velocity, trial.angular_velocity, candidate.velocity, candidate.angular_velocity, x_start, radius,
            mobile_index, body_force, fluid_force, mass, coupling.velocity_tolerance, coupling.force_tolerance,
            coupling.absolute_velocity_tolerance, dt, x_trial, residual)
        if met:
            if loose and pr.max_divergence >= settings.pressure.divergence_tolerance:
                # met on a projection short of D₀: the same trial again, its projection taken on to D₀
                if timer is not None:
                    timer.lap("dem")
                continue
            converged = True
        if converged or iterations >= coupling.max_iterations:
            ws.first_trial_accepted = converged and not updated
            particles_result = candidate
            contact_report = candidate_report()
            contact_state.first, contact_state.second = candidate_contacts.first, candidate_contacts.second
            contact_state.tangential_displacement = candidate_contacts.tangential_displacement
            contact_state.status = candidate_contacts.status
            if timer is not None:
                timer.lap("dem")
            break
        # quasi-Newton (Broyden) update of the trial velocity, then shift the faces by the change of interp(u*)
        x_next = ws.broyden.next(x_trial, residual, constants.initial_inverse)
        updated = True
        _unpack(x_next, trial, radius, mobile_index)
        if timer is not None:
            timer.lap("dem")
        _ckernels.shift_faces(state.face_velocity, build_predictor(trial), ws.face_start)
        if timer is not None:
            timer.lap("constraint_setup")

    # centres, on the final predictor u*(U⁽ᴷ⁾): mean of the two faces' fluid pressure accelerations, each weighted
    # by the smaller of the face's and the cell's fluid fraction (module docstring, step 2)
    _prkernels.pressure_face_acceleration(fws.face_pressure_acceleration, state.pressure, g, ws.fluid_beta, nx, ny,
                                          spacing, codes, mean_gradient)
    _ckernels.mobile_centre_update(fws.face_pressure_acceleration, ws.face_fluid, fraction, predicted, dt, g, nx, ny,
                                   ws.centre_work, state.velocity)
    if memory_weight > 0.0:  # D before the geometry update: the faces were projected for the step-n coverage
        fws.ghosts.velocity.fill(state.velocity)
    _keep_face_memory(state, ws, memory_weight, nx, ny, codes, inlet_speed, inlet_parabolic, cubic)
    if timer is not None:
        timer.lap("other")

    # paper's eq. (15) from the same step, for comparison: Σ α σ ΔV (A + V + ā_p(mixture β))
    _prkernels.face_coefficients(state.density, g, nx, ny, codes, fws.beta)
    _prkernels.pressure_face_acceleration(ws.face_work, state.pressure, g, fws.beta, nx, ny, spacing, codes,
                                          mean_gradient)
    _prkernels.centre_mean(ws.face_work, nx, ny, fws.pressure_acceleration)
    acceleration = ws.acceleration
    _ckernels.sum_three(fws.advection, fws.viscous, fws.pressure_acceleration, acceleration)
    paper_force, paper_torque = _particles.fluid_force(coverage, particles, acceleration)
    if timer is not None:
        timer.lap("force")

    # particle update, then the geometry update that keeps the fluid part (step 5)
    if any_mobile:
        particles.position[...] = particles_result.position
        particles.velocity[...] = particles_result.velocity
        particles.angle[...] = particles_result.angle
        particles.angular_velocity[...] = particles_result.angular_velocity
        ws.previous_acceleration[...] = (particles.velocity - start_particles.velocity) / dt
        ws.previous_angular_acceleration[...] = (particles.angular_velocity - start_particles.angular_velocity) / dt
    old_fraction = ws.old_fraction_cells  # α at step n
    old_fraction[...] = fraction
    # the body part of u^{n+1}: the end-of-step velocity at the step-n positions
    _rigid_field(coverage, particles_for_old_positions(start_particles, particles), ws.rigid_trial)
    moved = any_mobile
    if moved:
        _keep_coverage(coverage, ws)
    coverage.update(particles)
    _particles.update_mixture_properties(coverage, particles, fluid, state.density, state.viscosity)
    fws.ghosts.scalar.fill(state.density)
    fws.ghosts.scalar.fill(state.viscosity)
    _particles.volume_fraction(coverage, out=ws.fraction)
    _rigid_field(coverage, particles, ws.rigid)
    # u ← α'R' + φ keep + max(0, α − α') R, and the momentum it creates in swept cells (fused kernel)
    _ckernels.mobile_geometry_update(state.velocity, ws.rigid_trial, ws.rigid, old_fraction, ws.fraction,
                                     rho_f * grid.cell_volume / dt, g, nx, ny, ws.momentum_change)
    ws.swept_active = moved
    if moved:
        _swept_cell_exchange(coverage, ws, ws.momentum_change, particles.position - start_particles.position, grid)
    else:
        ws.swept_force[...] = 0.0
        ws.swept_torque[...] = 0.0
    fws.ghosts.velocity.fill(state.velocity)
    if timer is not None:
        timer.lap("geometry")

    state.time += dt
    state.step += 1
    cmax, finite = courant_and_finite(state.velocity, state.pressure, g, nx, ny, dt / grid.dx, dt / grid.dy)
    fluid_report = StepReport(state.step, state.time, outer_total, inner_total, pr.max_divergence, pr.converged,
                              cmax, finite)
    constraint = ConstraintReport(iterations, change, converged)
    if timer is not None:
        timer.lap("other")
    return (fluid_report, contact_report, fluid_force, fluid_torque, body_force, paper_force, paper_torque,
            constraint)


def _keep_coverage(coverage: _particles.Coverage, ws: ConstraintWorkspace) -> None:
    """Copy the step-n coverage (CSR entries) into ``ws`` before the geometry update refills it."""
    entries = coverage.entries
    if ws.old_cell_index.shape[0] < entries:
        ws.old_cell_index = np.zeros((coverage.cell_index.shape[0], 2), dtype=np.int64)
        ws.old_fraction = np.zeros(coverage.fraction.shape[0])
        ws.old_offset = np.zeros((coverage.offset.shape[0], 2))
    ws.old_offsets[...] = coverage.offsets
    ws.old_cell_index[:entries] = coverage.cell_index[:entries]
    ws.old_fraction[:entries] = coverage.fraction[:entries]
    ws.old_offset[:entries] = coverage.offset[:entries]


def _swept_cell_exchange(coverage: _particles.Coverage, ws: ConstraintWorkspace, momentum_change: np.ndarray,
                         displacement: np.ndarray, grid: Grid) -> None:
    """The bodies' reaction to the fluid momentum the geometry update created (module docstring, step 5), into
    ``ws.swept_force`` [N/m] and ``ws.swept_torque`` [N]; ``momentum_change`` (2, nx, ny) [N/m] per cell,
    ``displacement`` (n, 2) [m] the step's centre displacements, reduced here, in place, to the nearest periodic
    image."""
    for axis in (0, 1):  # in place: the caller's array is a temporary
        if coverage.periodic[axis]:
            displacement[:, axis] = minimum_image(displacement[:, axis], grid.length(axis))
    _pkernels.swept_cell_exchange(ws.old_offsets, ws.old_cell_index, ws.old_fraction, ws.old_offset,
                                  coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset,
                                  displacement, np.ascontiguousarray(momentum_change), ws.change_sum, ws.body_change,
                                  ws.swept_force, ws.swept_torque)


def _pack(particles: ParticleSet, radius: np.ndarray, mobile_index: np.ndarray) -> np.ndarray:
    """[v_x, v_y, R ω] of the mobile particles (indices ``mobile_index``, ascending) as one vector [m/s]."""
    out = np.empty((mobile_index.shape[0], 3))
    out[:, :2] = particles.velocity[mobile_index]
    out[:, 2] = radius[mobile_index] * particles.angular_velocity[mobile_index]
    return out.ravel()


def _unpack(x: np.ndarray, particles: ParticleSet, radius: np.ndarray, mobile_index: np.ndarray) -> None:
    x = x.reshape(-1, 3)
    particles.velocity[mobile_index] = x[:, :2]
    particles.angular_velocity[mobile_index] = x[:, 2] / radius[mobile_index]


@dataclass(frozen=True)
class BodyConstants:
    """What the general step needs of the particles that does not change while their properties do not.

    Attributes
    ----------
    key : tuple
        What it was computed from (:meth:`ConstraintWorkspace.body_constants`).
    mobile : ndarray (n,) bool
    mobile_index : ndarray (M,) int64
        Indices of the mobile particles.
    mass : ndarray (n,)
        m = σ π d²/4 [kg/m].
    radius : ndarray (n,)
        R [m].
    body_force : ndarray (n, 2)
        Submerged weight (σ − ρ_f) π d²/4 g [N/m] (eq. 13).
    initial_inverse : ndarray (3M,)
        Diagonal of the Broyden iteration's initial inverse Jacobian: the added-mass relaxation
        w = m/(m + C_a ρ_f π d²/4) for translation, 1 for rotation.
    """

    key: tuple
    mobile: np.ndarray
    mobile_index: np.ndarray
    mass: np.ndarray
    radius: np.ndarray
    body_force: np.ndarray
    initial_inverse: np.ndarray

    @classmethod
    def of(cls, particles: ParticleSet, fluid_density: float, gravity, added_mass_coefficient: float,
           key: tuple = ()) -> "BodyConstants":
        mobile = particles.mobile
        mass = particles.mass
        weight = np.where(mobile, mass / (mass + added_mass_coefficient * fluid_density * particles.area), 0.0)
        w = weight[mobile]
        arrays = (mobile, np.flatnonzero(mobile), mass, particles.radius,
                  _particles.submerged_weight(particles, fluid_density, gravity),
                  np.column_stack([w, w, np.ones_like(w)]).ravel())
        for array in arrays:  # kept from step to step: an in-place write would be a bug, so make it fail
            array.setflags(write=False)
        return cls(key, *arrays)


class BroydenSolver:
    """Inverse-Broyden ("good" Broyden, Sherman–Morrison form) iteration for x = x̂(x), residual r = x̂ − x.

    x_{k+1} = x_k − H r_k with H ≈ (∂r/∂x)⁻¹, started from H₀ = −diag(w) (the relaxation with the potential-flow
    added mass) and updated with every new pair (Δx, Δr). H is kept from one step to the next, since the added
    mass of a particle changes slowly with its position; it is reset to H₀ when an update would be singular or
    the residual grew more than tenfold in one iteration.
    """

    def __init__(self) -> None:
        self.inverse = None
        self.last_x = None
        self.last_r = None

    def start_step(self) -> None:
        self.last_x = None
        self.last_r = None

    def next(self, x: np.ndarray, r: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
        """The next iterate from the iterate ``x`` and its residual ``r``, which are kept (not copied) for the next
        call's update: pass new arrays every time and do not modify them afterwards."""
        n = x.size
        if self.inverse is None or self.inverse.shape != (n, n):
            self.inverse = -np.diag(diagonal)
        if self.last_x is not None:
            dx = x - self.last_x
            dr = r - self.last_r
            h_dr = self.inverse @ dr
            denominator = float(dx @ h_dr)
            if abs(denominator) > 1e-300 and np.linalg.norm(r) < np.linalg.norm(self.last_r) * 10.0:
                self.inverse += np.outer(dx - h_dr, dx @ self.inverse) / denominator
            else:
                self.inverse = -np.diag(diagonal)
        self.last_x = x
        self.last_r = r
        return x - self.inverse @ r


def _motion_copy(particles: ParticleSet) -> ParticleSet:
    """A copy of the particles' motion (position, velocity, angle, angular velocity) that shares their diameters,
    densities and fixed flags: the general step's temporaries (start, trial, candidate) change only the motion."""
    return ParticleSet(particles.position.copy(), particles.velocity.copy(), particles.angle.copy(),
                       particles.angular_velocity.copy(), particles.diameter, particles.density, particles.fixed)


def particles_for_old_positions(start: ParticleSet, end: ParticleSet) -> ParticleSet:
    """The step-n positions with the end-of-step velocities (the body part the projection used). It shares the
    arrays of ``start`` and ``end``: for reading only."""
    return ParticleSet(start.position, end.velocity, start.angle, end.angular_velocity, start.diameter, start.density,
                       start.fixed)
