"""Building blocks shared by every case type's spec model (pydantic v2) and by the service's checks.

Strict field types (:data:`Number`, :data:`Integer`, :data:`Flag`: no booleans or strings coerced into
numbers), the model configuration every spec uses, the sub-models several case types share (contact law,
pressure solver, carrier fluid), a validation finding (:class:`Problem`), the size limits of a case and a
study (:class:`CaseSize`), the leaf parameter paths of a model, and the core's own start-up checks
(:func:`core_problems`). This module imports nothing from the rest of :mod:`mics_study`, so the case-type
modules (:mod:`mics_study.case_types`) can build on it without import cycles.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, Any, Callable

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from mics_core.parameters import ContactEnd, ContactParameters, FluidProperties, Preconditioner, PressureSettings
from mics_core.grid import whole_cells

_CORE_CONTACT = ContactParameters()
_CORE_PRESSURE = PressureSettings()
_CORE_FLUID = FluidProperties()

MODEL_CONFIG = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, validate_default=True)
"""Configuration of every spec model: unknown keys are errors, values are frozen, no NaN/inf, defaults validated."""
_MODEL_CONFIG = MODEL_CONFIG


def added_field(value: Any) -> dict[str, Any]:
    """``json_schema_extra`` of a case field added after cases of its type were first run, with ``value`` (JSON) the
    setting those cases already used: while the field has exactly that value it is left out of the hashed case document
    (:func:`mics_study.sweep.canonical_case_document`), so adding the field keeps the id of every finished case. Any
    other value enters the id — also a later change of the field's default, which then names new cases."""
    return {"case_id_omits_value": value}


def _plain(kind: str):
    """A before-validator rejecting what YAML would otherwise coerce silently into a ``kind``:
    booleans (``yes``, ``on``, ``true``) and strings."""

    def check(value: Any) -> Any:
        if isinstance(value, bool):
            raise ValueError(f"Input should be a valid {kind}, not a boolean (YAML reads yes/no/on/off/true/false as booleans)")
        if isinstance(value, str):
            raise ValueError(f"Input should be a valid {kind}, not a string")
        return value

    return check


def _plain_flag(value: Any) -> Any:
    """Accept only true/false for a flag (no 0/1, no "no"/"off" strings)."""
    if not isinstance(value, bool):
        raise ValueError("Input should be true or false")
    return value


def _short(value: Any, limit: int = 60) -> Any:
    text = repr(value)
    return value if len(text) <= limit else text[:limit] + "…"


Number = Annotated[float, BeforeValidator(_plain("number"))]
"""A float field that accepts ints and floats only (strict: no booleans, no strings)."""
Integer = Annotated[int, BeforeValidator(_plain("integer"))]
"""An int field that accepts numbers only (no booleans, no strings; 2.0 → 2, 2.5 is an error)."""
Flag = Annotated[bool, BeforeValidator(_plain_flag)]
"""A boolean field that accepts true/false only."""

short = _short


class ContactSpec(BaseModel):
    """DEM contact law (Cundall & Strack 1979, docs/method.md §6); mirrors ``ContactParameters``."""

    model_config = MODEL_CONFIG

    normal_stiffness: Number = Field(_CORE_CONTACT.normal_stiffness, gt=0, description="Normal spring stiffness k_n [N/m per m of span].")
    restitution: Number = Field(_CORE_CONTACT.restitution, gt=0, le=1, description="Normal restitution coefficient e [1], 0 < e ≤ 1.")
    tangential_stiffness_ratio: Number = Field(_CORE_CONTACT.tangential_stiffness_ratio, gt=0, description="Tangential over normal stiffness k_t/k_n [1].")
    friction: Number = Field(_CORE_CONTACT.friction, ge=0, description="Coulomb friction coefficient μ_c [1].")
    tangential_damping: Flag = Field(_CORE_CONTACT.tangential_damping, description="Apply a tangential dashpot η_t = η_n √(k_t/k_n) [flag].")
    substeps: Integer | None = Field(_CORE_CONTACT.substeps, ge=1, description="Fixed number of contact sub-steps per fluid step [1]; null lets the solver pick Δt_s ≤ t_c/substeps_per_contact.")
    contact_end: ContactEnd = Field(_CORE_CONTACT.contact_end, description="Rule that ends a contact: 'overlap' (overlap back to zero) or 'force' (normal force back to zero) [choice].")
    substeps_per_contact: Number = Field(_CORE_CONTACT.substeps_per_contact, ge=20, description="Minimum sub-steps per contact duration t_c when substeps is null [1] (the least accepted is 20: at t_c/20 the restitution for e = 0.3 is off by 1.3–1.9 %, docs/method.md §6).")
    asperity_height: Number = Field(_CORE_CONTACT.asperity_height, ge=0, json_schema_extra=added_field(0.0), description="Roughness height h [m] ≥ 0 that carries contact loads but not the flow: contact surfaces lie h outside the discs the fluid sees, so touching grains leave a fluid gap of 2h (docs/method.md §6). 0 (default): the bed discs touch and, in 2-D, seal the pore under a resting grain, and the rolling onset then does not converge under grid refinement (docs/validation.md §7.5b).")

    overlap_limit: Number = Field(_CORE_CONTACT.overlap_limit, gt=0, json_schema_extra=added_field(_CORE_CONTACT.overlap_limit), description="Largest contact overlap δ/d [1] a run accepts (d the smaller contact diameter of the pair, disc diameter + 2 asperity_height; the disc's against a wall); a larger one stops the case with a message (the contact is then far softer than the grains it models). Default 0.05.")

    def to_core(self) -> ContactParameters:
        return ContactParameters(**dict(self))


class PressureSpec(BaseModel):
    """C-HSMAC / Bi-CGSTAB settings (docs/method.md §4.3); mirrors ``PressureSettings``."""

    model_config = MODEL_CONFIG

    divergence_tolerance: Number = Field(_CORE_PRESSURE.divergence_tolerance, gt=0, description="D₀ [1/s]: C-HSMAC stops when max|div û| < D₀ in every cell.")
    solver_tolerance: Number = Field(_CORE_PRESSURE.solver_tolerance, gt=0, lt=1, description="ε_φ [1]: relative residual asked of the first Bi-CGSTAB solve.")
    tightening: Number = Field(_CORE_PRESSURE.tightening, gt=0, lt=1, description="α [1] < 1: the paper's sequence, α^k ε_φ for the k-th solve (see target_fraction).")
    target_fraction: Number = Field(_CORE_PRESSURE.target_fraction, ge=0, le=1, json_schema_extra=added_field(0.0), description="q [1] in [0, 1]: the k-th solve is asked for min(α^k ε_φ, q D₀/max|D^k|), meant to take the divergence to about q D₀ in one solve instead of solving again (docs/method.md §4.3). Default 0.25; 0: the sequence α^k ε_φ alone, the solver as it was before this option (cases run then keep their ids). The settling_disc type has no pressure section and its id does not hold q; its Re_max moved by 1.6e-7 of itself.")
    max_outer_iterations: Integer = Field(_CORE_PRESSURE.max_outer_iterations, ge=1, description="C-HSMAC iterations before the step fails [1].")
    max_inner_iterations: Integer = Field(_CORE_PRESSURE.max_inner_iterations, ge=1, description="Bi-CGSTAB iterations per solve [1].")
    preconditioner: Preconditioner = Field(_CORE_PRESSURE.preconditioner, description="Bi-CGSTAB preconditioner: 'none', 'jacobi' or 'multigrid' [choice].")

    def to_core(self) -> PressureSettings:
        return PressureSettings(**dict(self))


class FluidPropertiesSpec(BaseModel):
    """The carrier fluid; mirrors ``FluidProperties``."""

    model_config = MODEL_CONFIG

    density: Number = Field(_CORE_FLUID.density, gt=0, description="Fluid density ρ_f [kg/m³].")
    kinematic_viscosity: Number = Field(_CORE_FLUID.kinematic_viscosity, gt=0, description="Kinematic viscosity ν [m²/s].")
    gravity: tuple[Number, Number] = Field(_CORE_FLUID.gravity, description="Gravitational acceleration (g_x, g_y) [m/s²]; not used by the fixed cylinder (held disc, uniform-density fluid).")

    def to_core(self) -> FluidProperties:
        return FluidProperties(**dict(self))



# ----------------------------------------------------------------------------------------------
# Findings
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """One validation finding: ``path`` is a dotted key path (``sweep.axes[0].path``)."""

    path: str
    message: str

    def line(self, source: str) -> str:
        text = f"{source}: {self.path}: {self.message}" if self.path else f"{source}: {self.message}"
        return cap_line(text)


MAX_MESSAGE_LENGTH = 500
"""Longest line a validation message may have [characters]; longer ones are cut with '… (N more characters)'."""


def count_of(number: int, noun: str) -> str:
    """``1 case``, ``3 cases``: a count and its noun for the service's messages."""
    return f"{number} {noun}{'' if number == 1 else 's'}"


def cap_line(text: str, limit: int = MAX_MESSAGE_LENGTH) -> str:
    """One line of at most ``limit`` characters (newlines replaced, the rest cut and counted)."""
    text = " ".join(str(text).splitlines())
    if len(text) <= limit:
        return text
    return text[: limit - 30] + f"… ({len(text) - limit + 30} more characters)"


def _g(value: float) -> str:
    return f"{value:.3g}"


format_number = _g


# ----------------------------------------------------------------------------------------------
# Size of a case and of a study (checked before anything is allocated)
# ----------------------------------------------------------------------------------------------

MAX_CASES = 10_000
"""Most cases a study may have without ``--force`` [1]."""

MAX_CASE_MEMORY = 4 * 2**30
"""Largest estimated memory of one case without ``--force`` [bytes] (4 GiB)."""

MAX_CELL_STEPS = 1.0e12
"""Largest estimated total work of a study without ``--force`` [cell-steps] (Σ cells × steps)."""

BYTES_PER_CELL = 8 * 67
"""Memory estimate per grid cell [bytes]: ≈ 67 float64 arrays of the grid's size (flow state with
ghosts, face velocities, workspaces of the step, the pressure solver and its multigrid levels, the 3 × 4 rows
of the moving-body solves' projected initial guess, ``CouplingSettings.pressure_guess_vectors``, and the 7 rows (6 of
them integer) of their pore deflation, ``CouplingSettings.pore_deflation``)."""


@dataclass(frozen=True)
class CaseSize:
    """Estimated size of one case: grid cells, steps (upper bound) and memory [bytes]."""

    cells: int
    steps: int

    @property
    def memory_bytes(self) -> float:
        return float(self.cells) * BYTES_PER_CELL

    @property
    def cell_steps(self) -> float:
        return float(self.cells) * self.steps


def size_problems(size: CaseSize, force: bool) -> tuple[list[Problem], list[Problem]]:
    """An error (a warning with ``force``) when a case's estimated memory exceeds :data:`MAX_CASE_MEMORY`."""
    if size.memory_bytes <= MAX_CASE_MEMORY:
        return [], []
    text = (f"{size.cells:.3g} grid cells need about {format_bytes(size.memory_bytes)} of memory per case "
            f"(estimate {BYTES_PER_CELL} bytes per cell), above the limit of {format_bytes(MAX_CASE_MEMORY)}")
    if force:
        return [], [Problem("cells_per_diameter", text + " (--force given)")]
    return [Problem("cells_per_diameter", text + "; lower cells_per_diameter or the domain, or pass --force")], []


def format_bytes(value: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024 or unit == "PiB":
            return f"{value:.3g} {unit}"
        value /= 1024
    return f"{value:.3g} PiB"  # pragma: no cover


# ----------------------------------------------------------------------------------------------
# The core's own checks (one definition: mics_core), run before anything is computed
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CoreSetup:
    """What the core's start-up guard needs of a built case: the initial state, the grid, the solver
    settings, and the case parameter a too-long time step is reported on."""

    state: Any
    grid: Any
    settings: Any
    time_step_parameter: str


def core_problems(build: Callable[[], CoreSetup]) -> list[Problem]:
    """Geometry (the core's ``build``, called by ``build``) and the viscous bound
    (:func:`mics_core.simulation.check_viscous_limit`) of a case, as the solver applies them at start-up."""
    from mics_core.simulation import SimulationDiverged, check_viscous_limit

    try:
        setup = build()
    except (ValueError, ZeroDivisionError, OverflowError) as error:
        return [Problem("", f"the core rejects this case: {error}")]
    try:
        check_viscous_limit(setup.state, setup.grid, setup.settings, "time step")
    except SimulationDiverged as error:
        return [Problem(setup.time_step_parameter, str(error))]
    return []


# ----------------------------------------------------------------------------------------------
# Paths into a case model
# ----------------------------------------------------------------------------------------------


def nested_model(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside a field annotation (``PressureSpec | None`` → PressureSpec), or None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for inner in typing.get_args(annotation):
        found = nested_model(inner)
        if found is not None:
            return found
    return None


def whole_cells_problems(key: str, length: float, spacing: float, what: str) -> list[Problem]:
    """The core's whole-cell check (:func:`mics_core.grid.whole_cells`) of ``length`` in cells of ``spacing`` as a
    pre-run error at ``key``, so that a spec is refused for exactly what the core's ``build`` would refuse."""
    try:
        whole_cells(length, spacing, what)
    except ValueError as error:
        return [Problem(key, str(error))]
    return []


def declared_fields(model: type[BaseModel]) -> dict[str, Any]:
    """The model's fields, its own in the order the class declares them, then those it inherits (a case spec's
    shared :class:`~mics_study.case_types.base.CouplingOptionsSpec` options): pydantic lists inherited fields first,
    and table columns and parameter listings keep the order they had before the options were shared."""
    own = [name for name in vars(model).get("__annotations__", {}) if name in model.model_fields]
    order = own + [name for name in model.model_fields if name not in own]
    return {name: model.model_fields[name] for name in order}


def parameter_paths(model: type[BaseModel], prefix: str = "") -> dict[str, Any]:
    """Every leaf parameter of a case model: dotted path → its pydantic FieldInfo, in :func:`declared_fields` order.

    Nested models are entered, also optional ones (``pressure: PressureSpec | None`` of the fixed
    cylinder gives ``pressure.solver_tolerance`` …; see :func:`nullable_parameter_paths`).
    """
    paths: dict[str, Any] = {}
    for name, info in declared_fields(model).items():
        nested = nested_model(info.annotation)
        if nested is not None:
            paths.update(parameter_paths(nested, f"{prefix}{name}."))
        else:
            paths[f"{prefix}{name}"] = info
    return paths


def nullable_parameter_paths(model: type[BaseModel], prefix: str = "", inside_optional: bool = False) -> set[str]:
    """Leaf paths that can be absent: inside a nested model that may be null (e.g. ``pressure.*``)."""
    paths: set[str] = set()
    for name, info in model.model_fields.items():
        nested = nested_model(info.annotation)
        if nested is not None:
            optional = inside_optional or type(None) in typing.get_args(info.annotation)
            paths |= nullable_parameter_paths(nested, f"{prefix}{name}.", optional)
        elif inside_optional:
            paths.add(f"{prefix}{name}")
    return paths
