"""Physical parameters and solver settings as small frozen value objects (SI units).

Defaults are documented here once; every module that uses a setting reads it from these
objects, never from globals.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import types
import typing
from dataclasses import dataclass, field
from enum import Enum


class GravityPlacement(Enum):
    """Where the mixture's body force (ρ − ρ_f) g goes (docs/method.md §2 [choice]).

    PARTICLE_EQUATION (default): no gravity on the grid; the submerged weight (σ − ρ_f) V g is the
        second term of eq. (13).
    GRID: F = (1 − ρ_f/ρ) g applied at the faces with the pressure gradient (balanced force,
        docs/method.md §3 step 1–2); eq. (13) then carries no gravity term.
    """

    PARTICLE_EQUATION = "particle_equation"
    GRID = "grid"


class FaceInterpolation(Enum):
    """Interpolation of predicted centre velocities u* to faces (docs/method.md §4.2)."""

    LINEAR = "linear"  # û*_{i+½} = ½(u*_i + u*_{i+1})  (default)
    CUBIC = "cubic"  # 4-point: (−u_{i−1} + 9u_i + 9u_{i+1} − u_{i+2})/16


class AdvectionSplitting(Enum):
    """How the two directional QSI sweeps are combined (docs/method.md §4.1 [choice]).

    SYMMETRIC (default): both orders every step, x-then-y and y-then-x, and the mean of the two rates —
        the step operator is the same every step, so a steady state is a fixed point of it (the
        alternating order makes steady states flip between two states, measured up to 3.5e-3 in a held
        cylinder's C_d and 4e-3 of the lid speed in a cavity), and the splitting error is symmetric.
    ALTERNATING: the paper's order, x first on even steps and y first on odd ones (half the QSI cost).
    """

    SYMMETRIC = "symmetric"
    ALTERNATING = "alternating"


class AdvectionRate(Enum):
    """How the advection rate A is taken from the QSI sweeps (docs/method.md §4.1a).

    SEMI_LAGRANGIAN (default, the paper's): A = (u^swept(Δt) − uⁿ)/Δt. The sweep transports the frozen field over
        the step, so A carries the step's own first-order term, A = −u·∇u + (Δt/2) (u·∇)²u + O(Δt²): a steady state
        depends on Δt at first order (an along-stream diffusion U² Δt/2).
    RICHARDSON: A = 2 A(Δt/2) − A(Δt), the first-order term removed; a steady state then changes at O(Δt²). Twice
        the QSI cost (eight sweeps per step with the symmetric splitting instead of four). The forward-Euler
        predictor is then stable only while the physical viscosity outweighs the advection,
        max|u|² Δt/ν ≤ ``SolverSettings.advective_viscous_limit`` (checked every step).
    """

    SEMI_LAGRANGIAN = "semi_lagrangian"
    RICHARDSON = "richardson"


ADVECTIVE_VISCOUS_LIMIT = 1.8
"""Default of ``SolverSettings.advective_viscous_limit`` [1]: below the uniform-flow von Neumann bound of the predictor
with the Richardson rate, Ψ = U² Δt/ν ≤ 1.88 / 1.95 / 1.97 / 1.99 at ν Δt/Δx² = 1/12 / 1/24 / 1/48 / 1/96 (the
transverse wave; ``validation/richardson_stability.py``)."""


class FluidPressureSolve(Enum):
    """How the fluid step (:func:`mics_core.step.step`) solves its pressure equation (docs/method.md §4.3)."""

    ITERATIVE = "iterative"  # default: C-HSMAC with Bi-CGSTAB, as the paper (no solve when max|D| < D₀ already)
    DIRECT = "direct"  # an exact sparse-LU solve on every step, then the D₀ check (C-HSMAC continues if unmet)


class Preconditioner(Enum):
    """Preconditioner of the Bi-CGSTAB pressure solve (docs/method.md §4.3)."""

    NONE = "none"
    JACOBI = "jacobi"
    MULTIGRID = "multigrid"  # default: one geometric V-cycle


@dataclass(frozen=True)
class FluidProperties:
    """The carrier fluid.

    Parameters
    ----------
    density : float
        ρ_f [kg/m³] (default water, 1000).
    kinematic_viscosity : float
        ν [m²/s] (default 1e-6).
    gravity : tuple of float
        (g_x, g_y) [m/s²] (default (0, −9.8)).
    """

    density: float = 1000.0
    kinematic_viscosity: float = 1.0e-6
    gravity: tuple[float, float] = (0.0, -9.8)

    def __post_init__(self) -> None:
        require_positive(self, "density", "kg/m³")
        require_positive(self, "kinematic_viscosity", "m²/s")
        gravity = number_pair(self.gravity)
        if gravity is None or not all(math.isfinite(g) for g in gravity):
            raise ValueError(f"FluidProperties.gravity must be two finite numbers [m/s²], got {self.gravity!r}")
        object.__setattr__(self, "gravity", gravity)

    @property
    def dynamic_viscosity(self) -> float:
        """μ_f = ρ_f ν [Pa·s]."""
        return self.density * self.kinematic_viscosity


@dataclass(frozen=True)
class PressureSettings:
    """C-HSMAC and Bi-CGSTAB settings (docs/method.md §4.3).

    Parameters
    ----------
    divergence_tolerance : float
        D₀ [1/s]: C-HSMAC stops when max |div û| < D₀ in every cell.
    solver_tolerance : float
        ε_φ: relative residual ‖r‖₂/‖b‖₂ asked of the first Bi-CGSTAB solve.
    tightening : float
        0 < α ≤ 1: the paper's sequence, α^k ε_φ for the k-th solve (α = 1: every solve for ε_φ).
    target_fraction : float
        0 ≤ q ≤ 1: the k-th solve is asked for min(α^k ε_φ, q D₀/max|D^k|), meant to take the divergence to about
        q D₀ in one solve (default 0.25; a heuristic, C-HSMAC solves again when it falls short); 0: the sequence
        α^k ε_φ alone (the paper's C-HSMAC as first implemented).
    max_outer_iterations : int
        C-HSMAC iterations before the step fails.
    max_inner_iterations : int
        Bi-CGSTAB iterations per solve before it is declared unconverged.
    preconditioner : Preconditioner
    """

    divergence_tolerance: float = 1.0e-6
    solver_tolerance: float = 1.0e-3
    tightening: float = 0.1
    target_fraction: float = 0.25
    max_outer_iterations: int = 20
    max_inner_iterations: int = 200
    preconditioner: Preconditioner = Preconditioner.MULTIGRID

    def __post_init__(self) -> None:
        require_enums(self)
        require_positive(self, "divergence_tolerance", "1/s", allow_zero=True)  # 0: iterate to max_outer_iterations
        require_positive(self, "solver_tolerance", "1")
        require_positive(self, "tightening", "1", at_most=1.0)
        require_positive(self, "target_fraction", "1", allow_zero=True, at_most=1.0)
        require_whole_number(self, "max_outer_iterations")
        require_whole_number(self, "max_inner_iterations")


@dataclass(frozen=True)
class SolverSettings:
    """Time stepping and discretisation choices.

    Parameters
    ----------
    time_step : float
        Δt [s].
    courant_limit : float
        Largest allowed max|u|Δt/Δx (QSI stability, docs/method.md §3); exceeding it stops the run.
    viscous_limit : float
        Largest allowed stability number Λ of the explicit viscous term
        (:func:`mics_core.diagnostics_fluid.viscous_number`; Λ = 6 ν Δt/Δx² on a square grid), checked
        before the first step. The default 1 is the exact bound without advection, so the guard rejects
        only set-ups that cannot be stable: with advection the predictor's von Neumann bound is lower
        (Λ ≤ 0.85 / 0.74 / 0.62 / 0.50 / 0.26 at local Courant numbers 0.2 / 0.3 / 0.4 / 0.5 / 0.7 along one
        axis), which the per-step Courant and finite-value guards then have to catch.
    pressure : PressureSettings
    face_interpolation : FaceInterpolation
    gravity_placement : GravityPlacement
    advection_splitting : AdvectionSplitting
    advection_rate : AdvectionRate
    fluid_pressure_solve : FluidPressureSolve
        The pressure solve of the fluid step (:func:`mics_core.step.step`: fluid-only runs and the paper's coupling
        order; the constrained coupling has its own, ``CouplingSettings.held_pressure_solve`` and
        ``mobile_pressure_solve``). ``ITERATIVE`` (default): C-HSMAC with Bi-CGSTAB, which skips the solve when the
        predicted faces already meet D₀, so a steady state is a fixed point of the step only to within D₀.
        ``DIRECT``: one exact solve by a sparse LU on every step (:func:`mics_core.pressure.project_direct`),
        factored at the first step and again whenever the face coefficients β change; a steady state is then a fixed
        point to round-off. Meant for flows whose density does not change (no particles, or particles that do not
        move); with moving particles (the paper's order) it refactors every step (≈ 5 ms at 48 × 40 cells).
    advective_viscous_limit : float
        Largest allowed Ψ = max|u|² Δt/ν_f [1] with ``AdvectionRate.RICHARDSON`` (ignored otherwise), checked before
        the first step and after every step; exceeding it stops the run. The default :data:`ADVECTIVE_VISCOUS_LIMIT`
        = 1.8 lies below the predictor's von Neumann bound in a uniform flow, Ψ ≤ 1.88–1.99 (docs/method.md §4.1a).
        The bound is for the maximum speed filling the domain; where the fastest flow is local it is conservative
        (a held cylinder's channel at 8 cells per d runs stably with Ψ = 2.1 at its peak, docs/validation.md §7.2).
    """

    time_step: float
    courant_limit: float = 1.0
    viscous_limit: float = 1.0
    pressure: PressureSettings = field(default_factory=PressureSettings)
    face_interpolation: FaceInterpolation = FaceInterpolation.LINEAR
    gravity_placement: GravityPlacement = GravityPlacement.PARTICLE_EQUATION
    advection_splitting: AdvectionSplitting = AdvectionSplitting.SYMMETRIC
    advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN
    advective_viscous_limit: float = ADVECTIVE_VISCOUS_LIMIT
    fluid_pressure_solve: FluidPressureSolve = FluidPressureSolve.ITERATIVE

    def __post_init__(self) -> None:
        require_positive(self, "time_step", "s")
        require_enums(self)
        if not isinstance(self.pressure, PressureSettings):
            raise ValueError(f"SolverSettings.pressure must be a PressureSettings, got {self.pressure!r}")
        for name in ("courant_limit", "viscous_limit", "advective_viscous_limit"):
            require_positive(self, name, "1", allow_infinite=True)  # an infinite limit switches its guard off


def number_pair(value) -> tuple[float, float] | None:
    """``value`` as two floats (x, y), or None if it is not a sequence of exactly two numbers."""
    try:
        pair = tuple(float(component) for component in value)
    except (TypeError, ValueError):
        return None
    return pair if len(pair) == 2 else None


def require_positive(settings, name: str, unit: str, allow_zero: bool = False, allow_infinite: bool = False,
                     at_most: float | None = None) -> None:
    """Raise a ValueError naming ``type(settings).name`` unless that field is a finite number > 0 (≥ 0 with
    ``allow_zero``; +∞ too with ``allow_infinite``; and ≤ ``at_most`` if given) [in ``unit``]."""
    value = getattr(settings, name)
    try:
        ok = (math.isfinite(value) or (allow_infinite and value == math.inf)) and (
            value >= 0.0 if allow_zero else value > 0.0)
    except TypeError:
        ok = False
    if not ok:
        what = "a number" if allow_infinite else "a finite number"
        raise ValueError(f"{type(settings).__name__}.{name} must be {what} "
                         f"{'≥' if allow_zero else '>'} 0 [{unit}], got {value!r}")
    if at_most is not None and value > at_most:
        raise ValueError(f"{type(settings).__name__}.{name} must lie in {'[' if allow_zero else '('}0, {at_most:g}], "
                         f"got {value!r}")


def enum_member(enum_type: type[Enum], value, where: str) -> Enum:
    """The member of ``enum_type`` that ``value`` is or names: the member itself, its value (``"grid"``; also in
    another case, ``"GRID"``) or its name; a ValueError naming ``where`` and the valid values otherwise.

    Settings are compared with ``is`` deep inside the solver, so a plain string must become the member here: left
    as it is, it would match no branch and silently select another one.
    """
    if isinstance(value, enum_type):
        return value
    if isinstance(value, str):
        try:
            return enum_type(value)
        except ValueError:
            pass
        for member in enum_type:
            if value.lower() == str(member.value).lower() or value.upper() == member.name:
                return member
    valid = ", ".join(repr(member.value) for member in enum_type)
    raise ValueError(f"{where} must be one of {valid} (a {enum_type.__name__} or its value), got {value!r}")


@functools.cache
def _enum_fields(cls: type) -> tuple[tuple[str, type[Enum], bool], ...]:
    """(name, enum type, None allowed) of every field of the dataclass ``cls`` annotated with an Enum or Enum | None."""
    hints = typing.get_type_hints(cls)
    found = []
    for item in dataclasses.fields(cls):
        hint = hints.get(item.name)
        union = typing.get_origin(hint) in (typing.Union, types.UnionType)
        members = typing.get_args(hint) if union else (hint,)
        enums = [member for member in members if isinstance(member, type) and issubclass(member, Enum)]
        if len(enums) == 1:
            found.append((item.name, enums[0], type(None) in members))
    return tuple(found)


def require_enums(settings) -> None:
    """Replace every Enum-annotated field of the frozen dataclass ``settings`` given as its value string by the member
    (:func:`enum_member`), and raise a ValueError naming ``type(settings).field`` and the valid values for anything
    else (None only where the annotation allows it)."""
    for name, enum_type, optional in _enum_fields(type(settings)):
        value = getattr(settings, name)
        if value is None and optional:
            continue
        object.__setattr__(settings, name, enum_member(enum_type, value, f"{type(settings).__name__}.{name}"))


def require_whole_number(settings, name: str, allow_none: bool = False, minimum: int = 1) -> None:
    """Raise a ValueError naming ``type(settings).name`` unless that field is a whole number ≥ ``minimum`` (default
    1; not a bool; None too with ``allow_none``): an iteration, sub-step or vector count."""
    value = getattr(settings, name)
    if allow_none and value is None:
        return
    if not (isinstance(value, numbers.Integral) and not isinstance(value, bool) and value >= minimum):
        raise ValueError(f"{type(settings).__name__}.{name} must be a whole number ≥ {minimum}"
                         f"{' or None' if allow_none else ''}, got {value!r}")


class ContactEnd(Enum):
    """Which rule ends a DEM contact (docs/method.md §6); the measured restitution depends on it."""

    OVERLAP = "overlap"  # contact ends when the overlap returns to zero; the dashpot may pull briefly
    FORCE = "force"  # contact ends when k δ + η δ̇ returns to zero: never any attraction (default)


@dataclass(frozen=True)
class ContactParameters:
    """Linear spring–dashpot–Coulomb contacts (Cundall & Strack 1979, docs/method.md §6), per metre of span.

    Parameters
    ----------
    normal_stiffness : float
        k_n [N/m per m of span] (default 1e6, 10 mm gravel).
    restitution : float
        e ∈ (0, 1]; η_n = 2ζ√(m_eff k_n), ζ = −ln e/√(π² + ln² e) (default 0.3).
    tangential_stiffness_ratio : float
        k_t / k_n (default 2/7, the ratio that makes normal and tangential periods equal for discs).
    friction : float
        Coulomb coefficient μ_c (default 0.5).
    tangential_damping : bool
        Apply a tangential dashpot η_t = η_n √(k_t/k_n) (default True).
    substeps : int or None
        Fixed number of contact sub-steps per fluid step; None picks Δt_s ≤ t_c/``substeps_per_contact``.
    contact_end : ContactEnd
        Default FORCE: no attraction ever (docs/method.md §6, rule ``force``). The nominal e then sets η_n by the
        formula above, and the measured binary restitution is the force-rule value of
        docs/method.md §9.6 (0.451 for ζ = 0.3, i.e. nominal e = 0.372); OVERLAP reproduces e exactly
        at the price of a short tensile dashpot phase (up to 0.08 F_G on an opening pocket contact).
    substeps_per_contact : float
        Minimum number of sub-steps per contact duration t_c of the lightest pair when ``substeps``
        is None (default 50; the study service accepts no fewer than 20, docs/method.md §6 — 50 keeps the measured restitution within
        0.3 % of e for e ≥ 0.3, see mics_core.contacts).
    overlap_limit : float
        Largest overlap δ/d [1] (d the smaller contact diameter 2(a + h) of the pair; the disc's for a wall) a run
        accepts (default 0.05): a larger one stops the run
        (:class:`mics_core.coupled_simulation.ContactOverlapExceeded`), since the contact is then far softer than the
        grains it models and a disc can sink into its neighbour or off the grid.
    asperity_height : float
        h [m] ≥ 0 (default 0): surface roughness that carries contact loads but not the flow. Every particle's contact
        surface lies h outside the surface the fluid sees (contact radius R = a + h, a the disc radius), so two
        particles in contact leave a fluid gap of about 2h and a particle on a wall one of about h. With h = 0 the
        discs of a bed touch and, in 2-D, seal the pore under a resting grain (docs/method.md §6 "Asperities").
    """

    normal_stiffness: float = 1.0e6
    restitution: float = 0.3
    tangential_stiffness_ratio: float = 2.0 / 7.0
    friction: float = 0.5
    tangential_damping: bool = True
    substeps: int | None = None
    contact_end: ContactEnd = ContactEnd.FORCE
    substeps_per_contact: float = 50.0
    asperity_height: float = 0.0
    overlap_limit: float = 0.05

    def __post_init__(self) -> None:
        require_enums(self)
        require_positive(self, "normal_stiffness", "N/m per m of span")
        require_positive(self, "restitution", "1", at_most=1.0)
        require_positive(self, "tangential_stiffness_ratio", "1", allow_zero=True)
        require_positive(self, "friction", "1", allow_zero=True)
        require_positive(self, "substeps_per_contact", "1")
        if self.substeps_per_contact < 1.0:
            raise ValueError(f"ContactParameters.substeps_per_contact must be ≥ 1, got {self.substeps_per_contact!r}")
        require_whole_number(self, "substeps", allow_none=True)
        require_positive(self, "overlap_limit", "1")
        require_positive(self, "asperity_height", "m", allow_zero=True)
