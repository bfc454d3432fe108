"""Case type ``incipient_motion`` (the default): the paper's case, a bed particle under a pressure drop.

Core: :mod:`mics_core.cases.incipient_motion` (``run(case, output_path=None, progress=None)``, writes
result.h5; ``progress(phase, step, total)`` is already the service's contract). Spec model
:class:`IncipientMotionCaseSpec` mirrors ``IncipientMotionCase`` field by field.

Physical cross-field checks (each problem one line with key path and reason):

* **Courant limit with a fixed time step.** The QSI advection is stable for max|u|Δt/Δx ≤ 1
  (docs/method.md §3). The velocity scale is estimated *before* running as the smaller of

  - free acceleration of the fluid by the mean pressure gradient over the whole forcing phase,
    U_acc = (ΔP/L) T / ρ_f with ΔP the core's pressure drop r ρ_s g d, L the domain length [m] and
    T = forcing_steps·Δt (held protocols: the longest hold plus the release window; an upper bound of the bulk
    velocity: walls and particles only retard the flow; oscillatory protocols: ΔP at the crest),
  - the rough-bed equilibrium velocity U_eq = (u_*/κ) ln(11 H/k_s) (Keulegan's depth-averaged log
    law, :func:`mics_core.formulas.keulegan_mean_velocity`), u_* = √((ΔP/L) H/ρ_f) from the momentum
    balance of the channel (free-slip lid), κ = 0.41, k_s = K (the bed-disc diameter), H the domain height [m], and
  - the steady laminar speed at the free-slip lid, G H²/(2 μ) (:func:`mics_core.formulas.laminar_channel_velocity`;
    an upper bound of the steady flow, which the bed only slows: the binding one for small grains in viscous fluids);

  Co = U Δt/Δx must be ≤ 1. This is an estimate of the bulk flow; the solver itself checks the real
  max|u|Δt/Δx every step and stops with :class:`SimulationDiverged` if it is exceeded.
* **Resolution.** At least 4 cells per particle diameter (a disc must cover whole cells); below 8
  (the paper's value) a warning: the fluid force is then uncertain by more than ~10 % (docs/method.md §8a).
* **Contact sub-steps.** With ``contact.substeps`` fixed (and a fixed Δt), each DEM sub-step
  Δt/substeps must be ≤ t_c/20, t_c the core's contact duration
  (:func:`mics_core.contacts.contact_duration`) of the mobile disc against a fixed bed disc or wall
  (m_eff = m = σπd²/4 per metre of span; docs/method.md §6).
* Geometry: the mobile disc must be heavier than the fluid (s > 1) to settle into its pocket; the
  pocket needs two bed discs; the bed must fit the domain; the disc must fit under the lid. The core's
  own ``build`` and viscous bound run afterwards (:func:`mics_study.models.core_problems`).

Tables: ``summary`` (one row per case), ``time_series`` (long), and where the ratio is swept ``onset``
and ``threshold``, where the resolution is swept ``convergence`` (:mod:`mics_study.tables`). Figures:
onset time vs ratio, critical Shields vs Soulsby–Whitehouse, γ statistics, grid convergence of C1.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
from pydantic import BaseModel, Field

from mics_core import formulas
from mics_core.cases import incipient_motion as core
from mics_core.cases.incipient_motion import (ForcingProtocol, ForcingSettings, IncipientMotionCase, OnsetRule, ReferenceVelocity,
                                              SettlingSettings, TIME_SERIES_UNITS)
from mics_core.contacts import contact_duration as core_contact_duration
from mics_core.coupling import CouplingScheme
from mics_core.parameters import GravityPlacement

from .. import extract
from ..columns import IDENTITY_COLUMNS, STRING, apply_dtypes, flatten, identity_row, long_frame, parameter_columns
from ..extract import soulsby_whitehouse
from ..models import (MODEL_CONFIG, added_field, whole_cells_problems, CaseSize, ContactSpec, CoreSetup, Integer, Number, Problem, PressureSpec,
                      format_number as _g)
from .base import SUB_GRID_DERIVED, CaseType, CouplingOptionsSpec, ReportContext, group_label, groups, recorded_sub_grid_used

_CORE_CASE = IncipientMotionCase()
_CORE_SETTLING = SettlingSettings()
_CORE_ONSET = OnsetRule()
_CORE_FORCING = ForcingSettings()

KARMAN = 0.41
"""von Kármán constant κ used in the equilibrium-velocity estimate of the Courant check."""

SUBSTEPS_PER_CONTACT = 20.0
"""Fewest DEM sub-steps per contact duration t_c with fixed ``contact.substeps`` (docs/method.md §6)."""


class SettlingSpec(BaseModel):
    """Phase 1, settling in still water; mirrors ``SettlingSettings``."""

    model_config = MODEL_CONFIG

    speed_tolerance: Number = Field(_CORE_SETTLING.speed_tolerance, gt=0, description="Mobile-disc speed below which it counts as at rest [in √(g d)].")
    hold_time: Number = Field(_CORE_SETTLING.hold_time, ge=0, description="How long the speed must stay below the tolerance [in √(d/g)].")
    max_time: Number = Field(_CORE_SETTLING.max_time, gt=0, description="Give up settling after this time [s]; the run then fails.")
    coupling_scheme: CouplingScheme | None = Field(_CORE_SETTLING.coupling_scheme, description="Coupling while settling [choice]: null (default) = the case's coupling_scheme; e.g. settle with 'paper' and force with 'constrained' to compare schemes from one settled state.")
    force_tolerance: Number | None = Field(_CORE_SETTLING.force_tolerance, gt=0, lt=1, json_schema_extra=added_field(None), description="null (default) or a fraction of |F_G| [1]: the grain counts as at rest only while both components of the fluid force on it are also below this (at fine grids the speed alone ends the settling before the residual flow's force has decayed; docs/validation.md §7.5).")

    def to_core(self) -> SettlingSettings:
        return SettlingSettings(**dict(self))


class OnsetSpec(BaseModel):
    """Event detection rule (docs/method.md §8); mirrors ``OnsetRule``."""

    model_config = MODEL_CONFIG

    rotation_threshold: Number = Field(_CORE_ONSET.rotation_threshold, gt=0, lt=90, description="C1 when the rotation about the downstream pivot exceeds this [deg] and the upstream contact has opened.")
    gamma_min_drag_fraction: Number = Field(_CORE_ONSET.gamma_min_drag_fraction, ge=0, lt=1, description="γ = F_D*/F_D is evaluated only where |F_D| > this × F_G [1].")
    release_margin_steps: Integer = Field(_CORE_ONSET.release_margin_steps, ge=0, description="After release (C2) the run continues this many steps [1].")

    def to_core(self) -> OnsetRule:
        return OnsetRule(**dict(self))


class ForcingSpec(BaseModel):
    """The forcing protocol after settling (docs/method.md §8d); mirrors ``ForcingSettings``. Times in √(d/g)."""

    model_config = MODEL_CONFIG

    protocol: ForcingProtocol = Field(_CORE_FORCING.protocol, description="'impulsive' (the paper's: ΔP = r ρ_s g d from t = 0), 'ramp' (ΔP rising at ramp_rate, capped at r ρ_s g d), 'hold_release' (grain held until the flow is steady at r ρ_s g d, then released and watched for release_window), 'oscillatory' (ΔP = ρ_s g d [r + a sin(2π t/T)]) or 'hold_oscillatory' (grain held under the oscillatory ΔP until the flow and the held grain's moment balance repeat from period to period, then released) [choice].")
    ramp_rate: Number = Field(_CORE_FORCING.ramp_rate, gt=0, description="ramp: dr/dt of r = ΔP/(ρ_s g d) [1 per √(d/g)].")
    oscillation_amplitude: Number = Field(_CORE_FORCING.oscillation_amplitude, ge=0, description="oscillatory, hold_oscillatory: amplitude a of r [1].")
    oscillation_period: Number = Field(_CORE_FORCING.oscillation_period, gt=0, description="oscillatory, hold_oscillatory: period T [√(d/g)].")
    release_window: Number = Field(_CORE_FORCING.release_window, gt=0, description="hold_release, hold_oscillatory: how long the released grain is watched, W [√(d/g)].")
    steadiness_window: Number = Field(_CORE_FORCING.steadiness_window, gt=0, description="hold_release: trailing window of the steadiness test [√(d/g)].")
    stress_tolerance: Number = Field(_CORE_FORCING.stress_tolerance, gt=0, lt=1, description="hold_release: the bed stress must be within this fraction of ΔP H/L [1].")
    flux_tolerance: Number = Field(_CORE_FORCING.flux_tolerance, gt=0, lt=1, description="hold_release: the flux may change by at most this fraction over the window; hold_oscillatory: the domain momentum by at most this fraction of itself from one period to the next [1].")
    max_hold_time: Number = Field(_CORE_FORCING.max_hold_time, gt=0, description="hold_release, hold_oscillatory: give up (failure 'not_steady') after holding this long [√(d/g)].")
    check_interval: Integer = Field(_CORE_FORCING.check_interval, ge=1, description="hold_release: test steadiness every this many steps [1] (hold_oscillatory tests at every period end).")
    moment_tolerance: Number = Field(_CORE_FORCING.moment_tolerance, gt=0, lt=1, json_schema_extra=added_field(0.0002), description="hold_oscillatory: the held grain's moment balance D_m/|F_G| may change by at most this from one period to the next [1].")

    def to_core(self) -> ForcingSettings:
        return ForcingSettings(**dict(self))


class IncipientMotionCaseSpec(CouplingOptionsSpec):
    """One incipient-motion run (docs/method.md §8); mirrors ``IncipientMotionCase`` with the same defaults."""

    model_config = MODEL_CONFIG

    particle_diameter: Number = Field(_CORE_CASE.particle_diameter, gt=0, description="Mobile-disc diameter d [m] (paper 0.01).")
    specific_gravity: Number = Field(_CORE_CASE.specific_gravity, gt=1, description="Specific gravity s = σ/ρ_f [1] of mobile and bed discs (paper 2.5); > 1, a grain that can rest in its pocket.")
    bed_diameter_ratio: Number = Field(_CORE_CASE.bed_diameter_ratio, gt=0, description="Bed-disc over mobile-disc diameter K/d [1] (paper 1).")
    fluid_density: Number = Field(_CORE_CASE.fluid_density, gt=0, description="Fluid density ρ_f [kg/m³].")
    kinematic_viscosity: Number = Field(_CORE_CASE.kinematic_viscosity, gt=0, description="Kinematic viscosity ν [m²/s].")
    gravity: Number = Field(_CORE_CASE.gravity, gt=0, description="Gravitational acceleration |g| [m/s²].")
    domain_length: Number = Field(_CORE_CASE.domain_length, gt=0, description="Domain length L [in particle diameters] (paper 6).")
    domain_height: Number = Field(_CORE_CASE.domain_height, gt=0, description="Domain height H [in particle diameters] (paper 5).")
    cells_per_diameter: Integer = Field(_CORE_CASE.cells_per_diameter, ge=1, description="Grid resolution d/Δx [cells per diameter] (paper 8 → 48 × 40).")
    bed_particles: Integer = Field(_CORE_CASE.bed_particles, ge=2, description="Number of fixed bed discs [1] (paper 6).")
    pocket: Integer = Field(_CORE_CASE.pocket, ge=1, description="The mobile disc sits between bed discs pocket and pocket+1 [1-based index] (paper 3).")
    initial_gap: Number = Field(_CORE_CASE.initial_gap, ge=0, description="Gap above the pocket at the start of settling [in particle diameters].")
    pressure_drop_ratio: Number = Field(_CORE_CASE.pressure_drop_ratio, ge=0, description="Pressure-drop ratio r = ΔP/(ρ_s g d) [1] (paper 1.02), ρ_s the particle density.")
    time_step: Number | None = Field(_CORE_CASE.time_step, gt=0, description="Fixed time step Δt [s] (paper 2e-4); null = Courant-limited from courant_number.")
    courant_number: Number = Field(_CORE_CASE.courant_number, gt=0, le=1, description="Target max|u|Δt/Δx [1] when time_step is null.")
    viscous_number: Number = Field(_CORE_CASE.viscous_number, gt=0, description="When time_step is null Δt is also at most κ Δx²/ν with this κ [1] (small grains, viscous fluids).")
    forcing_steps: Integer = Field(_CORE_CASE.forcing_steps, ge=1, description="Maximum number of forcing steps [1] (paper 2000).")
    gravity_placement: GravityPlacement = Field(_CORE_CASE.gravity_placement, description="Where the submerged weight acts: 'particle_equation' (default) or 'grid' [choice, docs/method.md §2].")
    reference_velocity: ReferenceVelocity = Field(_CORE_CASE.reference_velocity, description="U_ref of F_D*: 'centre_height' (default) or 'mean_over_height' [choice, docs/method.md §8].")
    coupling_scheme: CouplingScheme = Field(_CORE_CASE.coupling_scheme, description="Particle coupling: 'constrained' (default: rigid constraint inside the pressure solve, body velocity iterated, docs/method.md §8b), 'paper' (the paper's order, eq. 15 force; 'explicit' is accepted as its old name) or 'rigid_predictor' [choice].")
    contact: ContactSpec = Field(default_factory=ContactSpec, description="DEM contact law (docs/method.md §6).")
    pressure: PressureSpec = Field(default_factory=PressureSpec, description="Pressure solver settings (docs/method.md §4.3).")
    settling: SettlingSpec = Field(default_factory=SettlingSpec, description="Phase 1 settling settings.")
    onset: OnsetSpec = Field(default_factory=OnsetSpec, description="Event detection rule.")
    forcing: ForcingSpec = Field(default_factory=ForcingSpec, description="Forcing protocol after settling (docs/method.md §8d).")
    snapshot_interval: Integer = Field(_CORE_CASE.snapshot_interval, ge=0, description="Write field snapshots every this many forcing steps [1]; 0 = none.")

    def to_core(self) -> IncipientMotionCase:
        """The core's frozen dataclass with the same values."""
        values = dict(self)
        for name in ("contact", "pressure", "settling", "onset", "forcing"):
            values[name] = values[name].to_core()
        for name in ("wall_shear", "sub_grid_time_scale", "sub_grid_viscous_number"):
            values.pop(name)
        values["coupling"] = self.coupling_settings(self.particle_diameter / self.cells_per_diameter,
                                                    self.kinematic_viscosity)
        return IncipientMotionCase(**values)

    def constrained_coupling_used(self) -> bool:
        """The forcing's ``coupling_scheme`` or the settling's (``settling.coupling_scheme``, null: the same) is the
        constrained coupling: both phases take the coupling options."""
        settling = self.settling.coupling_scheme or self.coupling_scheme
        return CouplingScheme.CONSTRAINED in (self.coupling_scheme, settling)

    def sub_grid_scales(self) -> tuple[float, float, float]:
        """(Δx [m], ν [m²/s], Δt [s]) of the run (:func:`resolved_time_step`)."""
        return self.particle_diameter / self.cells_per_diameter, self.kinematic_viscosity, resolved_time_step(self)


def resolved_time_step(case: IncipientMotionCaseSpec) -> float:
    """Δt [s] as the core resolves it (:func:`mics_core.cases.incipient_motion.time_step`)."""
    return core.time_step(case.to_core())


def courant_estimate(case: IncipientMotionCaseSpec) -> tuple[float, float]:
    """(estimated Courant number [1], velocity scale U [m/s]) for a fixed time step (module doc)."""
    core_case = case.to_core()
    time_step = core.time_step(core_case)
    d = case.particle_diameter
    pressure_drop = core.pressure_drop(core_case)
    length = case.domain_length * d
    height = case.domain_height * d
    forcing = case.forcing
    if forcing.protocol.oscillates:
        pressure_drop += core.pressure_drop_of(core_case, forcing.oscillation_amplitude)
    gradient = pressure_drop / length
    duration = case.forcing_steps * time_step
    if forcing.protocol.holds_grain:
        scale = math.sqrt(d / case.gravity)
        duration = (forcing.max_hold_time + forcing.release_window) * scale
    u_accelerated = gradient * duration / case.fluid_density
    u_star = formulas.friction_velocity(gradient, height, case.fluid_density)
    u_equilibrium = formulas.keulegan_mean_velocity(u_star, height, case.bed_diameter_ratio * d, KARMAN)
    u_laminar = formulas.laminar_channel_velocity(gradient, height, case.fluid_density * case.kinematic_viscosity)
    velocity = min(u_accelerated, u_equilibrium, u_laminar)
    spacing = d / case.cells_per_diameter
    return velocity * time_step / spacing, velocity


def contact_duration(case: IncipientMotionCaseSpec) -> float:
    """t_c [s] of the mobile disc against a fixed disc or wall (m_eff = m, per metre of span), the core's formula."""
    mass = formulas.disc_mass(case.specific_gravity * case.fluid_density, case.particle_diameter)
    return core_contact_duration(case.contact.normal_stiffness, mass, case.contact.restitution)


def case_size(case: IncipientMotionCaseSpec) -> CaseSize:
    """(L N)(H N) cells; forcing_steps (held protocols: the longest hold plus the release window) plus at most
    settling.max_time/Δt settling steps."""
    n = case.cells_per_diameter
    cells = round(case.domain_length * n) * round(case.domain_height * n)
    time_step = resolved_time_step(case)
    if not (time_step > 0 and math.isfinite(time_step)):
        return CaseSize(int(cells), int(case.forcing_steps))
    settling = math.ceil(case.settling.max_time / time_step)
    forcing = case.forcing_steps
    if case.forcing.protocol.holds_grain:
        scale = math.sqrt(case.particle_diameter / case.gravity)
        forcing = math.ceil((case.forcing.max_hold_time + case.forcing.release_window) * scale / time_step)
    return CaseSize(int(cells), int(forcing + settling))


def core_setup(case: IncipientMotionCaseSpec) -> CoreSetup:
    """The core's build and solver settings, the state at rest (for the viscous bound)."""
    from mics_core.state import FlowState

    core_case = case.to_core()
    setup = core.build(core_case)
    settings = core.solver_settings(core_case, setup)
    state = FlowState.at_rest(setup.grid, setup.fluid.density, setup.fluid.dynamic_viscosity)
    return CoreSetup(state, setup.grid, settings, "time_step" if case.time_step is not None else "courant_number")


def problems(case: IncipientMotionCaseSpec) -> tuple[list[Problem], list[Problem]]:
    """Cross-field checks of an incipient-motion case (module docstring)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    n = case.cells_per_diameter
    if n < 4:
        errors.append(Problem("cells_per_diameter", f"{n} cells per particle diameter cannot represent a disc on the grid; at least 4 are needed"))
    elif n < 8:
        warnings.append(Problem("cells_per_diameter", f"{n} cells per diameter is below the paper's 8: the fluid force on the particle is then uncertain by more than ~10 % (docs/method.md §8a)"))
    for name in ("domain_length", "domain_height"):  # the core's own check and message (mics_core.grid.whole_cells)
        errors += whole_cells_problems(name, getattr(case, name), 1.0 / n, f"{name} [d]")
    if case.specific_gravity <= 1.0:
        errors.append(Problem("specific_gravity", f"s = {_g(case.specific_gravity)} ≤ 1: a disc no heavier than the fluid does not settle into its pocket"))
    if case.pocket > case.bed_particles - 1:
        errors.append(Problem("pocket", f"pocket {case.pocket} needs bed discs {case.pocket} and {case.pocket + 1}, but there are only {case.bed_particles} bed discs"))
    bed_length = case.bed_particles * case.bed_diameter_ratio
    if bed_length > case.domain_length + 1e-9:
        errors.append(Problem("domain_length", f"{case.bed_particles} touching bed discs of {_g(case.bed_diameter_ratio)} d need a length of {_g(bed_length)} d, but the domain is {_g(case.domain_length)} d long"))
    needed_height = case.bed_diameter_ratio + 1.0 + case.initial_gap
    if case.domain_height <= needed_height:
        errors.append(Problem("domain_height", f"the mobile disc resting on the bed reaches {_g(needed_height)} d, the lid is at {_g(case.domain_height)} d: the disc does not fit under the lid"))
    courant, velocity = courant_estimate(case)
    if courant > 1.0 and case.time_step is None:
        errors.append(Problem("courant_number", (
            f"C = {_g(case.courant_number)} sets Δt = C Δx/√(ΔP/ρ_f) = {_g(resolved_time_step(case))} s, too long for the flow this forcing drives: "
            f"with a velocity scale U ≈ {_g(velocity)} m/s (free acceleration by the pressure gradient, capped by the rough-bed log law) "
            f"the Courant number U Δt/Δx ≈ {_g(courant)} exceeds 1 (QSI stability limit; the solver would stop); lower courant_number")))
    if case.time_step is not None:
        if courant > 1.0:
            errors.append(Problem("time_step", (
                f"Δt = {_g(case.time_step)} s is too long for the flow this forcing drives: with a velocity scale U ≈ {_g(velocity)} m/s "
                f"(free acceleration by the pressure gradient, capped by the rough-bed log law) and Δx = {_g(case.particle_diameter / n)} m "
                f"the Courant number U Δt/Δx ≈ {_g(courant)} exceeds 1 (QSI stability limit); shorten time_step, or set it to null for a Courant-limited step")))
        if case.contact.substeps is not None:
            t_c = contact_duration(case)
            sub = case.time_step / case.contact.substeps
            if sub > t_c / SUBSTEPS_PER_CONTACT:
                needed = math.ceil(case.time_step / (t_c / SUBSTEPS_PER_CONTACT))
                errors.append(Problem("contact.substeps", (
                    f"with Δt = {_g(case.time_step)} s and {case.contact.substeps} contact sub-steps each sub-step lasts {_g(sub)} s, "
                    f"longer than 1/20 of the contact duration t_c = {_g(t_c)} s of the mobile disc (k_n = {_g(case.contact.normal_stiffness)} N/m², "
                    f"e = {_g(case.contact.restitution)}): a collision would be resolved by fewer than 20 sub-steps; use at least {needed} or leave substeps null")))
    errors += case.coupling_option_problems(case.particle_diameter / n, case.kinematic_viscosity, resolved_time_step(case),
                                            velocity, "the velocity scale of the flow this forcing drives (free acceleration "
                                            "by the pressure gradient, capped by the rough-bed log law)")
    warnings += case.coupling_option_warnings()
    return errors, warnings



# ----------------------------------------------------------------------------------------------
# Running and recording
# ----------------------------------------------------------------------------------------------


def run(solver, core_case: IncipientMotionCase, output_path: Path, progress) -> Any:
    """The core's ``run(case, output_path, progress)``: its progress is ``progress(phase, step, total)``
    already; older solvers calling ``progress(step, total)`` are accepted too."""

    def forward(*arguments: Any) -> None:
        phase = arguments[0] if len(arguments) > 2 else "incipient_motion"
        progress(phase, arguments[-2], arguments[-1])

    return solver(core_case, output_path=output_path, progress=forward)


def record(result: Any, case: IncipientMotionCaseSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """result.json fields (events and statistics as the core reports them) and the time series."""
    series = dict(getattr(result, "time_series", {}) or {})
    return {"events": dict(getattr(result, "events", {}) or {}),
            "statistics": dict(getattr(result, "statistics", {}) or {})}, series


# ----------------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------------


def summary_frame(records: Sequence[Mapping[str, Any]]) -> tuple[pd.DataFrame, dict[str, tuple[str, str, str]]]:
    """One row per case → (frame, column metadata {name: (dtype, unit, description)}).

    Each record is :func:`mics_study.runner.read_case_record`'s dict, optionally with a loaded
    ``time_series`` mapping (used to fill onset quantities the result lacks).
    """
    columns = dict(IDENTITY_COLUMNS)
    columns.update(parameter_columns(IncipientMotionCaseSpec))
    for name, (unit, description) in {**extract.DERIVED_UNITS, **SUB_GRID_DERIVED}.items():
        columns[name] = ("float64", unit, description)
    for name, unit in extract.EVENT_UNITS.items():
        columns[name] = ("float64", unit, extract.EVENT_DESCRIPTIONS[name] + " [s after the forcing starts]")
        columns[f"{name}_normalised"] = ("float64", "1", f"{name} / sqrt(d/g)")
    extra_statistics: list[str] = []
    for record in records:
        for key in ((record.get("result") or {}).get("statistics") or {}):
            if key not in extract.STATISTIC_UNITS and key not in extra_statistics:
                extra_statistics.append(key)
    for name, unit in extract.STATISTIC_UNITS.items():
        columns[name] = ("float64", unit, f"statistic {name} (from the run)")
    columns["lag_D_star_minus_C1"] = ("float64", "s", "t_D_star - t_C1")
    for name in extra_statistics:
        columns[name] = ("float64", "unknown", f"statistic {name} passed through from the run")
    columns["rolling_onset_reached"] = ("bool", "", "rolling onset C1 happened in the run")

    rows = []
    for record in records:
        case = record.get("case") or {}
        result = record.get("result") or {}
        row = identity_row(record)
        row.update(flatten(case))
        groups = extract.derived_groups(case)
        row.update(groups)
        row.update(recorded_sub_grid_used(IncipientMotionCaseSpec, case))
        events = result.get("events") or {}
        row.update(extract.normalised_events(events, groups["time_scale"]))
        row.update(extract.onset_quantities(result.get("statistics") or {}, events, record.get("time_series")))
        row["rolling_onset_reached"] = bool(math.isfinite(row["t_C1"]))
        rows.append(row)
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(columns))
    return apply_dtypes(frame, columns), columns


# ----------------------------------------------------------------------------------------------
# Time series (long)
# ----------------------------------------------------------------------------------------------

TIME_SERIES_COLUMNS = {
    "case_id": (STRING, "", "case id"),
    "step": ("int64", "1", "forcing step"),
    "time": ("float64", "s", "time after the forcing starts"),
    "variable": (STRING, "", "time-series variable (TIME_SERIES_UNITS key)"),
    "value": ("float64", "see unit column", "value of the variable"),
    "unit": (STRING, "", "unit of the value"),
}


def time_series_frame(series_by_case: Iterable[tuple[str, Mapping[str, np.ndarray]]]) -> tuple[pd.DataFrame, dict]:
    """Long-format time series: one row per (case, step, variable)."""
    return long_frame(series_by_case, TIME_SERIES_COLUMNS, TIME_SERIES_UNITS)


# Threshold summaries and grid convergence
# ----------------------------------------------------------------------------------------------

ONSET_VALUES = ["t_C1", "t_C1_normalised", "t_C2", "t_D", "t_D_star", "lag_C1_minus_D", "lag_D_star_minus_C1",
                "ratio_D_star_over_C1", "onset_reference_velocity", "onset_reynolds", "onset_bed_shear_stress",
                "onset_shields", "shields_critical_soulsby_whitehouse", "dimensionless_grain_size", "galileo",
                "gamma_mean", "gamma_min", "gamma_max", "rolling_onset_reached"]


def _group_columns(swept: Sequence[str], excluded: Sequence[str]) -> list[str]:
    return [path for path in swept if path not in excluded]


def onset_frame(summary: pd.DataFrame, summary_columns: Mapping, swept: Sequence[str]) -> tuple[pd.DataFrame, dict]:
    """Onset against the pressure-drop ratio, per group of the other swept parameters (done cases)."""
    keys = _group_columns(swept, ["pressure_drop_ratio"])
    names = ["case_id", *keys, "pressure_drop_ratio", *ONSET_VALUES]
    columns = {name: summary_columns[name] for name in names}
    frame = summary.loc[summary["status"] == "done", names].sort_values([*keys, "pressure_drop_ratio"], kind="stable")
    return frame.reset_index(drop=True), columns


def threshold_frame(onset: pd.DataFrame, summary_columns: Mapping, swept: Sequence[str]) -> tuple[pd.DataFrame, dict]:
    """Per group: largest ratio without onset, smallest ratio with onset, onset values at the latter."""
    keys = _group_columns(swept, ["pressure_drop_ratio"])
    carried = ["t_C1", "t_C1_normalised", "lag_C1_minus_D", "lag_D_star_minus_C1", "onset_reynolds", "onset_shields",
               "shields_critical_soulsby_whitehouse", "dimensionless_grain_size"]
    columns = {name: summary_columns[name] for name in keys}
    columns.update({
        "cases": ("int64", "1", "done cases in the group"),
        "ratio_without_onset_max": ("float64", "1", "largest swept pressure-drop ratio without rolling onset"),
        "ratio_with_onset_min": ("float64", "1", "smallest swept pressure-drop ratio with rolling onset"),
    })
    columns.update({f"{name}_at_threshold": (summary_columns[name][0], summary_columns[name][1],
                                             f"{name} of the case at ratio_with_onset_min") for name in carried})
    rows = []
    grouped = onset.groupby(keys, dropna=False, sort=True) if keys else [((), onset)]
    for key, group in grouped:
        key = key if isinstance(key, tuple) else (key,)
        row: dict[str, Any] = dict(zip(keys, key))
        rolled = group[group["rolling_onset_reached"]]
        still = group[~group["rolling_onset_reached"]]
        row["cases"] = len(group)
        row["ratio_without_onset_max"] = float(still["pressure_drop_ratio"].max()) if len(still) else math.nan
        row["ratio_with_onset_min"] = float(rolled["pressure_drop_ratio"].min()) if len(rolled) else math.nan
        first = rolled.sort_values("pressure_drop_ratio").iloc[0] if len(rolled) else None
        for name in carried:
            row[f"{name}_at_threshold"] = float(first[name]) if first is not None else math.nan
        rows.append(row)
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(columns))
    return apply_dtypes(frame, columns), columns


ONSET_FORMAL_ORDER = 1.0
"""Formal order of onset quantities in cells per diameter: the volume-fraction interface smears forces
over one cell, so they converge at first order (docs/method.md §8a). Caps the order used in the GCI."""

CONVERGENCE_QUANTITIES = ("t_C1", "t_D", "onset_shields")


def convergence_frame(summary: pd.DataFrame, summary_columns: Mapping, swept: Sequence[str]) -> tuple[pd.DataFrame, dict]:
    """Grid-convergence estimates where cells_per_diameter is a sweep axis (Roache GCI, F_s = 1.25)."""
    keys = _group_columns(swept, ["cells_per_diameter"])
    columns = {name: summary_columns[name] for name in keys}
    columns.update({
        "quantity": (STRING, "", "summary column the estimate is for"),
        "unit": (STRING, "", "unit of the quantity"),
        "resolution_fine": ("float64", "cells per diameter", "finest resolution N1"),
        "resolution_medium": ("float64", "cells per diameter", "N2"),
        "resolution_coarse": ("float64", "cells per diameter", "N3"),
        "value_fine": ("float64", "see unit column", "quantity at N1"),
        "value_medium": ("float64", "see unit column", "quantity at N2"),
        "value_coarse": ("float64", "see unit column", "quantity at N3"),
        "convergence": (STRING, "", "monotone | oscillatory | divergent | undetermined | insufficient | incomplete | exact"),
        "observed_order": ("float64", "1", "observed order of convergence p (monotone only)"),
        "extrapolated": ("float64", "see unit column", "Richardson-extrapolated value (monotone only)"),
        "gci_order": ("float64", "1", "order used in the GCI: min(observed, formal order 1) (docs/method.md §8a: forces converge at first order)"),
        "gci_fine": ("float64", "1", "grid convergence index of the finest grid, relative, safety factor 1.25"),
        "uncertainty_fine": ("float64", "see unit column", "the same as an absolute band: 1.25 |phi2-phi1|/(r^p-1)"),
    })
    rows = []
    if "cells_per_diameter" in swept:
        done = summary[summary["status"] == "done"]
        grouped = done.groupby(keys, dropna=False, sort=True) if keys else [((), done)]
        for key, group in grouped:
            key = key if isinstance(key, tuple) else (key,)
            if group["cells_per_diameter"].nunique() < 3:
                continue
            for quantity in CONVERGENCE_QUANTITIES:
                estimate = extract.grid_convergence(group["cells_per_diameter"].to_numpy(float), group[quantity].to_numpy(float),
                                                   formal_order=ONSET_FORMAL_ORDER)
                rows.append({**dict(zip(keys, key)), "quantity": quantity, "unit": summary_columns[quantity][1], **estimate})
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(columns))
    return apply_dtypes(frame, columns), columns




RAMP_COLUMNS = {
    "group": (STRING, "", "the other swept values (JSON)"),
    "rates": ("int64", "1", "ramp rates with rolling onset used in the fit"),
    "smallest_rate": ("float64", "1 per sqrt(d/g)", "smallest ramp rate with onset"),
    "shields_at_smallest_rate": ("float64", "1", "quasi-steady theta at onset, Delta P(t_C1) H/(L (rho_s - rho_f) g d), at the smallest rate"),
    "zero_rate_shields": ("float64", "1", "theta at onset extrapolated linearly to zero rate (least squares over the rates)"),
    "zero_rate_shields_standard_error": ("float64", "1", "standard error of the intercept (NaN with two rates)"),
    "slope": ("float64", "sqrt(d/g)", "d theta_onset / d rate of the fit"),
    "ratio_at_onset_zero_rate": ("float64", "1", "the same extrapolation for r = Delta P/(rho_s g d) at onset"),
    "zero_rate_budget_shields": ("float64", "1", "the same extrapolation for the momentum-budget theta at onset (the bed stress the flow exerts, which lags Delta P)"),
    "zero_rate_budget_shields_at_moment_balance": ("float64", "1", "the same extrapolation for the momentum-budget theta at t_D_torque, "
                                                   "when the grain's moment balance D_m first turns positive (compare with held_moment)"),
}


def ramp_frame(summary: pd.DataFrame, swept: Sequence[str]) -> tuple[pd.DataFrame, dict]:
    """θ at onset against the ramp rate, extrapolated to zero rate per group of the other swept values
    (docs/method.md §8d): a straight-line least-squares fit θ_onset = θ₀ + b ṙ over the rates with onset."""
    import json

    keys = [key for key in swept if key not in ("forcing.ramp_rate", "pressure_drop_ratio")]
    done = summary[(summary["status"] == "done") & summary["rolling_onset_reached"].fillna(False).astype(bool)]
    rows = []
    for label, group in (groups(done, keys) if len(done) else []):
        rates = group["forcing.ramp_rate"].to_numpy(dtype=float)
        theta = group["quasi_steady_shields_at_onset"].to_numpy(dtype=float)
        ratio = group["ratio_at_onset"].to_numpy(dtype=float)
        budget = group["onset_shields"].to_numpy(dtype=float)
        keep = np.isfinite(theta) & np.isfinite(rates)
        rates, theta, ratio, budget = rates[keep], theta[keep], ratio[keep], budget[keep]
        row = {"group": json.dumps({key: group.iloc[0][key] for key in keys}, sort_keys=True, default=str), "rates": int(rates.size),
               "smallest_rate": math.nan, "shields_at_smallest_rate": math.nan, "zero_rate_shields": math.nan,
               "zero_rate_shields_standard_error": math.nan, "slope": math.nan, "ratio_at_onset_zero_rate": math.nan,
               "zero_rate_budget_shields": math.nan, "zero_rate_budget_shields_at_moment_balance": math.nan}
        if rates.size:
            k = int(np.argmin(rates))
            row.update(smallest_rate=float(rates[k]), shields_at_smallest_rate=float(theta[k]))
        if np.unique(rates).size >= 2:
            design = np.column_stack([np.ones_like(rates), rates])
            coefficients, residual, _, _ = np.linalg.lstsq(design, theta, rcond=None)
            row.update(zero_rate_shields=float(coefficients[0]), slope=float(coefficients[1]),
                       ratio_at_onset_zero_rate=float(np.linalg.lstsq(design, ratio, rcond=None)[0][0]))
            if np.isfinite(budget).all():
                row["zero_rate_budget_shields"] = float(np.linalg.lstsq(design, budget, rcond=None)[0][0])
            tipping = (group["budget_shields_at_moment_balance"].to_numpy(dtype=float)[keep]
                       if "budget_shields_at_moment_balance" in group else np.full(rates.size, np.nan))
            if np.isfinite(tipping).all():
                row["zero_rate_budget_shields_at_moment_balance"] = float(np.linalg.lstsq(design, tipping, rcond=None)[0][0])
            if rates.size >= 3:
                dof = rates.size - 2
                sigma2 = float(np.sum((theta - design @ coefficients) ** 2)) / dof
                covariance = sigma2 * np.linalg.inv(design.T @ design)
                row["zero_rate_shields_standard_error"] = float(math.sqrt(covariance[0, 0]))
        rows.append(row)
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(RAMP_COLUMNS))
    return apply_dtypes(frame, RAMP_COLUMNS), dict(RAMP_COLUMNS)


def extra_tables(summary: pd.DataFrame, summary_columns: Mapping, swept: Sequence[str]) -> dict[str, tuple[pd.DataFrame, dict]]:
    """``onset`` and ``threshold`` where the pressure-drop ratio is swept, ``convergence`` where the resolution is,
    ``ramp`` where the ramp rate is."""
    tables: dict[str, tuple[pd.DataFrame, dict]] = {}
    if "forcing.ramp_rate" in swept:
        tables["ramp"] = ramp_frame(summary, swept)
    if "pressure_drop_ratio" in swept:
        onset, onset_columns = onset_frame(summary, summary_columns, swept)
        tables["onset"] = (onset, onset_columns)
        tables["threshold"] = threshold_frame(onset, summary_columns, swept)
    if "cells_per_diameter" in swept:
        tables["convergence"] = convergence_frame(summary, summary_columns, swept)
    return tables


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------


def threshold_figures(context: ReportContext) -> None:
    """From a threshold search: shields_curve.png (θ_c with its bracket against D_gr, Soulsby–Whitehouse and the
    static pivoting-grain model) and, where the release window or the wave period is swept, θ_c (or the critical
    amplitude) against it (threshold_window.png, threshold_waves.png)."""
    import json

    from mics_core.cases.incipient_diagnostics import static_pivot_shields

    table = context.read("threshold_search")
    done = table[(table["status"] == "converged") & np.isfinite(table["critical_shields_estimate"].to_numpy(float))]
    if len(done):
        figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
        sizes = done["grain_size"].to_numpy(float)
        grid = np.logspace(np.log10(max(0.3 * np.nanmin(sizes), 0.1)), np.log10(3.0 * np.nanmax(sizes)), 200)
        axis.loglog(grid, soulsby_whitehouse(grid), "k-", label="Soulsby & Whitehouse (1997)")
        for height in sorted(set(done["domain_height"].dropna())):
            axis.loglog(grid, static_pivot_shields(grid, float(height)), "k--", lw=0.9,
                        label=f"static pivot, laminar steady profile, H = {height:g} d (docs/method.md §9.7)")
        estimate = done["critical_shields_estimate"].to_numpy(float)
        if "critical_shields_interpolated" in done:  # held_moment: the interpolated root inside its bracket
            interpolated = done["critical_shields_interpolated"].to_numpy(float)
            estimate = np.where(np.isfinite(interpolated), interpolated, estimate)
        lower, upper = done["critical_shields_lower"].to_numpy(float), done["critical_shields_upper"].to_numpy(float)
        axis.errorbar(sizes, estimate, yerr=[estimate - lower, upper - estimate], fmt="o", color="C3", capsize=3,
                      label=f"θ_c, {done['protocol'].iloc[0]}, {done['criterion'].iloc[0]} (bracket)")
        axis.set_xlabel("dimensionless grain size D_gr [1]")
        axis.set_ylabel("critical Shields number θ_c [1]")
        axis.set_title("2-D disc pocket: horizon-free threshold")
        axis.legend(fontsize=7)
        context.save(figure, "shields_curve.png")
    for key, name, label in (("forcing.release_window", "threshold_window.png", "release window W [√(d/g)]"),
                             ("forcing.oscillation_period", "threshold_waves.png", "wave period T [√(d/g)]")):
        values = table["group"].map(lambda text: json.loads(text).get(key))
        chosen = table[values.notna() & (table["status"] == "converged")]
        if not len(chosen):
            continue
        x = values[chosen.index].to_numpy(float)
        shields = np.isfinite(chosen["critical_shields_estimate"].to_numpy(float)).all()
        column = "critical_shields" if shields else "critical_ratio"
        middle = chosen[f"{column}_estimate"].to_numpy(float)
        if f"{column}_interpolated" in chosen:  # held_moment: the interpolated root inside its bracket
            interpolated = chosen[f"{column}_interpolated"].to_numpy(float)
            middle = np.where(np.isfinite(interpolated), interpolated, middle)
        low = chosen["critical_shields_lower"].to_numpy(float) if shields else chosen["lower"].to_numpy(float)
        high = chosen["critical_shields_upper"].to_numpy(float) if shields else chosen["upper"].to_numpy(float)
        window = key == "forcing.release_window"
        if window:
            x = 1.0 / x  # the finite-window threshold approaches the infinite-window one as W^-p
        order = np.argsort(x)
        figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
        axis.errorbar(x[order], middle[order], yerr=[middle[order] - low[order], high[order] - middle[order]], fmt="o-", capsize=3)
        if window and context.has_table("threshold_window_convergence"):
            for _, row in context.read("threshold_window_convergence").iterrows():
                if np.isfinite(row["extrapolated"]):
                    axis.errorbar([0.0], [row["extrapolated"]], yerr=[row["uncertainty_fine"]], fmt="*", ms=10, capsize=3,
                                  label=f"W → ∞: {row['extrapolated']:.3g} ± {row['uncertainty_fine']:.2g} (GCI, order {row['observed_order']:.2g})")
            axis.set_xlim(left=0.0)
            axis.legend(fontsize=7)
        axis.set_xlabel("1/W [1/√(d/g)]" if window else label)
        axis.set_ylabel("critical Shields number θ_c [1]" if shields else f"critical {chosen['parameter'].iloc[0]} [1]")
        axis.set_title("Threshold bracket per group")
        context.save(figure, name)


def figures(context: ReportContext) -> None:
    """onset_time.png, critical_shields.png, gamma.png and (resolution swept) convergence.png; the threshold-search
    figures of :func:`threshold_figures` when the study is a search."""
    if context.has_table("threshold_search"):
        threshold_figures(context)
    summary = context.read("summary")
    swept = [path for path in context.plan.get("swept", []) if path != "pressure_drop_ratio"]
    done = summary[summary["status"] == "done"].sort_values("pressure_drop_ratio")

    def empty(axis, text: str = "no finished case with rolling onset") -> None:
        axis.text(0.5, 0.5, text, transform=axis.transAxes, ha="center", va="center", color="0.4")

    # Onset time against the pressure-drop ratio.
    figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
    plotted = False
    for label, group in groups(done, swept):
        rolled = group[group["rolling_onset_reached"]]
        if len(rolled):
            line, = axis.plot(rolled["pressure_drop_ratio"], rolled["t_C1_normalised"], "o-", label=f"C1: {label}")
            axis.plot(rolled["pressure_drop_ratio"], rolled["t_D_normalised"], "--", color=line.get_color(), alpha=0.6)
            axis.plot(rolled["pressure_drop_ratio"], rolled["t_D_star_normalised"], ":", color=line.get_color(), alpha=0.6)
            plotted = True
    if plotted:
        axis.plot([], [], "k--", alpha=0.6, label="t_D (dashed)")
        axis.plot([], [], "k:", alpha=0.6, label="t_D* (dotted)")
        axis.legend(fontsize=7)
    else:
        empty(axis)
    axis.set_xlabel("pressure-drop ratio ΔP/(ρ_s g d) [1]")
    axis.set_ylabel("onset time t/√(d/g) [1]")
    axis.set_title("Rolling onset C1 against the forcing")
    context.save(figure, "onset_time.png")

    # Critical Shields number against the Soulsby–Whitehouse curve.
    figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
    grain = np.logspace(-1, 3, 200)
    axis.loglog(grain, soulsby_whitehouse(grain), "k-", label="Soulsby & Whitehouse (1997)")
    points = None
    if context.has_table("threshold"):
        threshold = context.read("threshold")
        points = threshold[np.isfinite(threshold["onset_shields_at_threshold"].to_numpy(float))]
        if len(points):
            axis.loglog(points["dimensionless_grain_size_at_threshold"], points["onset_shields_at_threshold"], "s", color="C3",
                        label="this study: θ at onset, smallest ratio with C1")
    rolled = done[done["rolling_onset_reached"]]
    if len(rolled):
        axis.loglog(rolled["dimensionless_grain_size"], rolled["onset_shields"], ".", color="C0", alpha=0.5, label="θ at onset, every case with C1")
    axis.set_xlabel("dimensionless grain size D_gr = d[g(s−1)/ν²]^(1/3) [1]")
    axis.set_ylabel("Shields number θ [1]")
    axis.legend(fontsize=7)
    if context.has_table("threshold_search"):  # the runs' onsets, not the search's threshold: say where that is
        axis.set_title("θ at onset of the search's runs (θ_c of the search: shields_curve.png)", fontsize=10)
    else:
        axis.set_title("Critical Shields number")
    context.save(figure, "critical_shields.png")

    # γ statistics.
    figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
    plotted = False
    for label, group in groups(done, swept):
        mean = group["gamma_mean"].to_numpy(float)
        if np.isfinite(mean).any():
            low = mean - group["gamma_min"].to_numpy(float)
            high = group["gamma_max"].to_numpy(float) - mean
            axis.errorbar(group["pressure_drop_ratio"], mean, yerr=[low, high], fmt="o-", capsize=3, label=label)
            plotted = True
    if plotted:
        axis.axhline(1.0, color="0.5", lw=0.8)
        axis.legend(fontsize=7)
    else:
        empty(axis, "no γ statistics")
    axis.set_xlabel("pressure-drop ratio ΔP/(ρ_s g d) [1]")
    axis.set_ylabel("γ = F_D*/F_D before onset [1] (mean, min–max)")
    axis.set_title("Equilibrium drag over computed drag")
    context.save(figure, "gamma.png")

    # Grid convergence of C1.
    if context.has_table("convergence"):
        convergence = context.read("convergence")
        rows = convergence[convergence["quantity"] == "t_C1"]
        if len(rows):
            figure, axis = context.plt.subplots(figsize=(6.4, 4.4))
            keys = [key for key in context.plan.get("swept", []) if key != "cells_per_diameter"]
            for _, row in rows.iterrows():
                h = 1.0 / np.array([row["resolution_fine"], row["resolution_medium"], row["resolution_coarse"]])
                values = [row["value_fine"], row["value_medium"], row["value_coarse"]]
                line, = axis.plot(h, values, "o-", label=f"{group_label(row, keys)} ({row['convergence']})")
                if np.isfinite(row["extrapolated"]):
                    axis.plot([0.0], [row["extrapolated"]], "*", color=line.get_color(), ms=10)
            axis.set_xlim(left=0.0)
            axis.set_xlabel("1/N, N = cells per diameter [1]")
            axis.set_ylabel("t_C1 [s] (star: Richardson extrapolation)")
            axis.legend(fontsize=6)
            axis.set_title("Grid convergence of the rolling onset")
            context.save(figure, "convergence.png")



CASE_TYPE = CaseType(
    name="incipient_motion",
    summary="a bed particle under a pressure drop, docs/method.md §8",
    model=IncipientMotionCaseSpec,
    solver="mics_core.cases.incipient_motion:run",
    run=run,
    record=record,
    time_series_units=TIME_SERIES_UNITS,
    problems=problems,
    size=case_size,
    core_setup=core_setup,
    primary_table="summary",
    primary_frame=summary_frame,
    time_series_frame=time_series_frame,
    extra_tables=extra_tables,
    figures=figures,
    threshold_search=True,
)
