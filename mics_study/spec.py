"""Study and case specifications: the only validation boundary of mics (pydantic v2).

A *case* YAML mirrors the core's case dataclass of its case type field by field (same names, defaults
read from the dataclass, enums by their value strings); ``to_core()`` hands the core its plain frozen
dataclass. The case types and their spec models are the entries of :mod:`mics_study.registry`
(``incipient_motion`` — the default —, ``fixed_cylinder``, ``settling_disc``, ``walled_channel``; one
module each in :mod:`mics_study.case_types`, whose docstring lists that type's physical checks).
``CASE_SPECS`` maps case type → model; a study's ``case`` section is validated with the model of its
``case_type``. A *study* YAML holds a name, a base case, sweep axes addressed by dotted path
(``pressure_drop_ratio``, ``contact.friction`` …) combined as a full product or zipped, execution
settings and output settings; ``study_type: threshold_search`` adds a bisection of the pressure-drop
ratio (see :mod:`mics_study.threshold`; only for case types that support it).

Checks of every case, whatever its type (each problem on one line with file, key path and reason):
the estimated size (memory per case, :mod:`mics_study.models`) first; then the case type's own
physical cross-field checks; then the core's own geometry checks (its ``build``) and its viscous bound
(:func:`mics_core.simulation.check_viscous_limit`), as the solver would apply them at start-up.

YAML is loaded with a safe loader (no object construction from tags) that also rejects duplicate
keys; unknown keys are errors. Every swept value is validated as if it were in the base case.
"""

from __future__ import annotations

import difflib
import json
import re
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Union

import yaml
from pydantic import BaseModel, Field, ValidationError, ValidationInfo, field_validator, model_validator

from mics_core.cases.incipient_motion import ForcingProtocol

from . import registry
from .axes import FLOAT_DIGITS, axis_blocks, canonicalise, combine_axes
from .case_types.fixed_cylinder import (  # noqa: F401 - re-exported (the spec models' historical home)
    CYLINDER_STEPS_WARNING,
    LOCAL_COURANT_LIMIT,
    PEAK_SPEED_FACTOR,
    VISCOUS_NUMBER_LIMIT,
    FixedCylinderCaseSpec,
)
from .case_types.incipient_motion import (  # noqa: F401 - re-exported
    KARMAN,
    IncipientMotionCaseSpec,
    OnsetSpec,
    SettlingSpec,
    contact_duration,
    courant_estimate,
    resolved_time_step as resolved_incipient_time_step,
)
from .case_types.settling_disc import SettlingDiscCaseSpec  # noqa: F401 - re-exported
from .case_types.walled_channel import WalledChannelCaseSpec  # noqa: F401 - re-exported
from .models import (  # noqa: F401 - re-exported
    BYTES_PER_CELL,
    MAX_CASE_MEMORY,
    MAX_CASES,
    MAX_CELL_STEPS,
    MAX_MESSAGE_LENGTH,
    MODEL_CONFIG as _MODEL_CONFIG,
    CaseSize,
    ContactSpec,
    Flag,
    FluidPropertiesSpec,
    Integer,
    Number,
    PressureSpec,
    Problem,
    cap_line,
    core_problems,
    format_bytes as _bytes,
    format_number as _g,
    nested_model as _nested_model,
    nullable_parameter_paths,
    parameter_paths as _parameter_paths,
    short as _short,
    size_problems,
)

SPEC_SCHEMA_VERSION = 1
"""Version of the case/study schema; part of every case id (see :mod:`mics_study.sweep`)."""

HELD_PROTOCOLS = tuple(protocol.value for protocol in ForcingProtocol if protocol.holds_grain)
"""Forcing protocols that hold the grain while the flow develops, then release it (docs/method.md §8d)."""
WAVE_PROTOCOLS = tuple(protocol.value for protocol in ForcingProtocol if protocol.oscillates)
"""Forcing protocols whose pressure drop is a wave, r + a sin(2π t/T)."""

CASE_SPECS: dict[str, type[BaseModel]] = {name: entry.model for name, entry in registry.CASE_TYPES.items()}
"""Case type → its pydantic model (from :mod:`mics_study.registry`)."""

CaseTypeName = Literal[registry.case_type_names()]  # type: ignore[valid-type]
"""The registered case type names, as a pydantic Literal."""

AnyCaseSpec = Union[tuple(CASE_SPECS.values())]  # type: ignore[valid-type]
"""Any registered case type's spec model (the study schema's union)."""


def case_size(case: BaseModel) -> CaseSize:
    """Cells and steps of a case from its values alone (nothing allocated), by its case type."""
    return registry.case_type_of(case).size(case)


def case_problems(case: BaseModel, force: bool = False) -> tuple[list[Problem], list[Problem]]:
    """Physical cross-field checks of a validated case: (errors, warnings), paths relative to the case.

    The size check runs first (nothing is allocated for a case beyond the memory limit), then the
    case type's checks, then the core's own geometry and stability checks.
    """
    entry = registry.case_type_of(case)
    size = entry.size(case)
    errors, warnings = size_problems(size, force)
    if errors:
        return errors, warnings
    more_errors, more_warnings = entry.problems(case)
    errors, warnings = errors + more_errors, warnings + more_warnings
    if not errors and size.memory_bytes <= MAX_CASE_MEMORY:
        errors += core_problems(lambda: entry.core_setup(case))
    return errors, warnings

# ----------------------------------------------------------------------------------------------
# Study models
# ----------------------------------------------------------------------------------------------


class SweepAxis(BaseModel):
    """One sweep axis: a case parameter addressed by dotted path and the values it takes."""

    model_config = _MODEL_CONFIG

    path: str = Field(description="Dotted path of a case parameter, e.g. 'pressure_drop_ratio' or 'contact.friction' [key path].")
    values: list[Any] = Field(min_length=1, description="Values of the parameter [in the parameter's own unit, see the case schema].")
    group: str | None = Field(None, description="Axes with the same group label are zipped together (equal lengths); groups and ungrouped axes combine as a product [label].")


class SweepSpec(BaseModel):
    """How the axes combine into cases."""

    model_config = _MODEL_CONFIG

    mode: Literal["product", "zip"] = Field("product", description="'product': every combination (axes sharing a 'group' label are zipped first); 'zip': the i-th values of all axes together (equal lengths) [choice].")
    axes: list[SweepAxis] = Field(default_factory=list, description="Sweep axes; none = the base case alone.")


class ExecutionSpec(BaseModel):
    """How the cases are executed."""

    model_config = _MODEL_CONFIG

    jobs: Integer = Field(2, ge=1, description="Number of cases run at the same time [workers].")
    backend: Literal["loky", "dask"] = Field("loky", description="'loky' (joblib, local processes) or 'dask' (dask.distributed) [choice].")
    scheduler: str | None = Field(None, description="Dask scheduler address (tcp://host:port); null starts a local cluster on 127.0.0.1 [address].")
    timeout: Number | None = Field(3600.0, gt=0, description="Wall-clock limit per case attempt [s]; null = none. Enforced by killing the case's subprocess.")
    retries: Integer = Field(0, ge=0, description="Extra attempts after a timeout or a crash of the case process [1]; solver errors (e.g. divergence) are deterministic and not retried.")
    isolation: Literal["subprocess", "inline"] = Field("subprocess", description="'subprocess' (each case in its own Python process, hard timeout) or 'inline' (in the worker; timeout checked at each progress call) [choice].")


class OutputSpec(BaseModel):
    """Where and how results are written."""

    model_config = _MODEL_CONFIG

    directory: str | None = Field(None, description="Study directory [path]; null = runs/<study name> (relative to the working directory).")
    formats: list[Literal["parquet", "csv"]] = Field(default_factory=lambda: ["parquet", "csv"], min_length=1, description="Table formats written side by side [choice].")
    time_series: Flag = Field(True, description="Also write the long-format time-series table of all cases [flag].")


class ThresholdSearchSpec(BaseModel):
    """Bisection of the forcing for the smallest value at which the grain moves (mics_study.threshold, docs/method.md §8d)."""

    model_config = _MODEL_CONFIG

    parameter: Literal["pressure_drop_ratio", "forcing.oscillation_amplitude"] = Field(
        "pressure_drop_ratio", description="The bisected case parameter: r = ΔP/(ρ_s g d) (default) or the wave amplitude a [choice].")
    lower: Number = Field(gt=0, description="Lower end of the initial bracket [1, in the parameter's unit]; expected not to move.")
    upper: Number = Field(gt=0, description="Upper end of the initial bracket [1]; expected to move.")
    tolerance: Number | None = Field(None, gt=0, description="Stop when the bracket is narrower than this [1, in the parameter]; null = relative_tolerance only.")
    relative_tolerance: Number | None = Field(None, gt=0, lt=1, description="Stop when the bracket is narrower than this fraction of its upper end [1] (0.02: θ_c to 2 %); null = tolerance only.")
    horizon: Number | None = Field(None, gt=0, description="Onset counts only within this time after the forcing starts (the release for the held protocols) [s]; required except for hold_release and hold_oscillatory, whose release window is the horizon.")
    max_runs: Integer = Field(30, ge=2, description="Largest number of runs per search group [1].")
    criterion: Literal["left_pocket", "held_moment"] | None = Field(None, description=(
        "What 'the grain moves' means [choice]; null = by protocol (hold_release, hold_oscillatory: left_pocket, the "
        "released grain leaves its pocket within the release window; otherwise onset C1 within the horizon). "
        "'held_moment' (held protocols): the moment balance of the held grain about its downstream contact, D_m ≥ 0 "
        "at the end of the hold (hold_oscillatory: at its largest over the last period) — the release-window-free "
        "limit (docs/method.md §8d)."))
    method: Literal["bisection", "interpolation"] = Field("bisection", description=(
        "How the next values are chosen [choice]: 'bisection' (the bracket's midpoint) or, with criterion held_moment, "
        "'interpolation' (the root of D_m interpolated between the bracket ends, ± 0.4 × the tolerance, run side by side)."))

    @model_validator(mode="after")
    def _ordered(self) -> "ThresholdSearchSpec":
        if self.upper <= self.lower:
            raise ValueError(f"the bracket is empty: upper ({self.upper}) must exceed lower ({self.lower})")
        if self.tolerance is None and self.relative_tolerance is None:
            raise ValueError("give tolerance (absolute) or relative_tolerance (fraction of the upper end), or both")
        return self


class StudySpec(BaseModel):
    """A parameter study: base case, sweep, execution and output settings."""

    model_config = _MODEL_CONFIG

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=100, description="Study name; the default output directory is runs/<name> [identifier].")
    description: str = Field("", description="Free text [text].")
    study_type: Literal["sweep", "threshold_search"] = Field("sweep", description="'sweep' runs every case of the sweep; 'threshold_search' bisects the pressure-drop ratio for each sweep case [choice].")
    case_type: CaseTypeName = Field(registry.DEFAULT_CASE_TYPE, description=f"Which core case the base case describes: {registry.describe_case_types()} [choice].")
    case: AnyCaseSpec | None = Field(None, description="The base case (same fields as a standalone case YAML of case_type); null or absent = the defaults.")
    sweep: SweepSpec = Field(default_factory=SweepSpec, description="Sweep axes.")
    execution: ExecutionSpec = Field(default_factory=ExecutionSpec, description="Execution settings.")
    output: OutputSpec = Field(default_factory=OutputSpec, description="Output settings.")
    search: ThresholdSearchSpec | None = Field(None, description="Threshold-search settings (required when study_type is threshold_search).")

    @field_validator("case", mode="wrap")
    @classmethod
    def _case_of_its_type(cls, value: Any, handler: Any, info: ValidationInfo) -> Any:
        """Validate the case with the model of ``case_type`` (errors keep the path case.<key>)."""
        model = CASE_SPECS.get(info.data.get("case_type"))  # type: ignore[arg-type]
        if model is None:  # case_type itself is invalid and reported; do not guess a model
            return None
        if isinstance(value, model):
            return value
        if isinstance(value, BaseModel):
            value = value.model_dump(mode="json")
        return model.model_validate({} if value is None else value)

    def output_directory(self) -> Path:
        return Path(self.output.directory) if self.output.directory else Path("runs") / self.name


# ----------------------------------------------------------------------------------------------
# Paths into the case model
# ----------------------------------------------------------------------------------------------


def parameter_paths(model: type[BaseModel] = IncipientMotionCaseSpec, prefix: str = "") -> dict[str, Any]:
    """Every leaf parameter of a case model: dotted path → its pydantic FieldInfo (:func:`mics_study.models.parameter_paths`)."""
    return _parameter_paths(model, prefix)


def unknown_path_message(path: str, known: typing.Iterable[str]) -> str:
    known = list(known)
    inside = sorted(name for name in known if name.startswith(path + "."))
    if inside:
        shown = ", ".join(inside[:6]) + (", …" if len(inside) > 6 else "")
        return f"'{path}' is a section, not a case parameter; sweep one of its parameters ({shown})"
    close = difflib.get_close_matches(path, known, n=1, cutoff=0.6)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"unknown case parameter '{path}'{hint}"


def set_path(values: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """Copy of a nested dict with ``path`` (dotted) set to ``value``."""
    head, _, rest = path.partition(".")
    out = dict(values)
    if rest:
        inner = out.get(head)
        out[head] = set_path(dict(inner) if isinstance(inner, dict) else {}, rest, value)
    else:
        out[head] = value
    return out


def get_path(values: dict[str, Any], path: str) -> Any:
    for part in path.split("."):
        values = values[part]
    return values


# ----------------------------------------------------------------------------------------------
# Loading and error formatting
# ----------------------------------------------------------------------------------------------


class SpecError(Exception):
    """An invalid specification: every problem on one line (``file: key.path: reason``)."""

    def __init__(self, source: str, problems: list[Problem]):
        self.source = source
        self.problems = problems
        super().__init__("\n".join(problem.line(source) for problem in problems))

    @property
    def lines(self) -> list[str]:
        return [problem.line(self.source) for problem in self.problems]


MAX_ALIASES = 100
"""Most YAML aliases (``*name``) a spec may use; more is refused (an alias 'bomb' expands exponentially)."""

MAX_SPEC_BYTES = 1_000_000
"""Largest spec file read [bytes]."""


MAX_VALUES = 100_000
"""Most values (mapping entries, list items, scalars) a spec may expand to, aliases counted at every use."""


def expanded_size(data: Any, limit: int) -> int:
    """Number of values in ``data`` with shared (aliased) subtrees counted at every occurrence;
    stops counting just above ``limit`` (so an alias bomb costs at most ``limit`` steps)."""
    count, stack = 0, [data]
    while stack and count <= limit:
        item = stack.pop()
        count += 1
        if isinstance(item, dict):
            stack.extend(item.values())
            count += len(item)
        elif isinstance(item, list):
            stack.extend(item)
    return count


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that rejects duplicate and unhashable mapping keys and limits aliases
    (no tag-based object construction)."""

    def compose_node(self, parent, index):  # type: ignore[override]
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                event = self.peek_event()
                raise yaml.composer.ComposerError(None, None, f"more than {MAX_ALIASES} aliases (*name): refused, an alias "
                                                  "chain can expand a small file into gigabytes", event.start_mark)
        return super().compose_node(parent, index)


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    mapping: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, f"a key must be a plain value (a name), not a {type(key).__name__}",
                                                    key_node.start_mark) from None
        if key in mapping:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key '{key}'", key_node.start_mark)
        mapping[key] = loader.construct_object(value_node, deep=deep)
    return mapping


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 (PyYAML) reads 1e-6 — an exponent without a decimal point — as text; YAML 1.2 and every physicist read it
# as a number. This resolver (the 1.1 float pattern with the point made optional before an exponent) makes it a float.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def read_yaml(path: Path) -> Any:
    """Safe YAML load; raises SpecError with the line and column on a syntax error."""
    source = str(path)
    try:
        if Path(path).is_file() and Path(path).stat().st_size > MAX_SPEC_BYTES:
            raise SpecError(source, [Problem("", f"the file is larger than {MAX_SPEC_BYTES} bytes; a spec is a short YAML file")])
        data = Path(path).read_bytes()
    except OSError as error:
        raise SpecError(source, [Problem("", f"cannot read the file: {error.strerror or error}")]) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        hint = " (it looks like UTF-16; save it as UTF-8)" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise SpecError(source, [Problem("", f"not UTF-8 text: byte {error.start} cannot be decoded{hint}; a spec must be a UTF-8 YAML file")]) from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 — a SafeLoader subclass
        if expanded_size(data, MAX_VALUES) > MAX_VALUES:
            raise SpecError(source, [Problem("", f"the document expands to more than {MAX_VALUES} values (YAML aliases "
                                                 "repeat whole subtrees); refused")])
        return data
    except RecursionError:
        raise SpecError(source, [Problem("", "invalid YAML: nested too deeply")]) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        reason = getattr(error, "problem", None) or str(error)
        raise SpecError(source, [Problem(where, f"invalid YAML: {reason}")]) from None


def format_location(location: tuple[Any, ...], prefix: str = "") -> str:
    text = prefix
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _model_at(root: type[BaseModel], location: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model class found at a location (for 'did you mean' on unknown keys)."""
    model: type[BaseModel] | None = root
    for part in location:
        if isinstance(part, int) or model is None:
            continue
        info = model.model_fields.get(str(part))
        model = _nested_model(info.annotation) if info is not None else None
    return model


def validation_problems(error: ValidationError, root: type[BaseModel] = None, prefix: str = "",
                        case_model: type[BaseModel] | None = None) -> list[Problem]:
    """One Problem per pydantic error, with the key path and the offending input.

    ``case_model``: the model of the study's ``case`` section (by its case_type), for 'did you mean'.
    """
    root = root or StudySpec
    problems = []
    for item in error.errors(include_url=False):
        location = tuple(item["loc"])
        kind = item["type"]
        message = item["msg"]
        if kind == "extra_forbidden":
            parent = format_location(location[:-1], prefix)
            message = f"unknown key '{location[-1]}'" + (f" in {parent}" if parent else "")
            if case_model is not None and root is StudySpec and location[:1] == ("case",):
                model = _model_at(case_model, location[1:-1])
            else:
                model = _model_at(root, location[:-1])
            if model is not None:
                close = difflib.get_close_matches(str(location[-1]), list(model.model_fields), n=1, cutoff=0.6)
                if close:
                    message += f" (did you mean '{close[0]}'?)"
        elif kind != "missing" and "input" in item:
            message = f"{message} (got {item['input']!r})"
        if message.startswith("Value error, "):
            message = message[len("Value error, "):]
        problems.append(Problem(format_location(location, prefix), message))
    return problems


@dataclass(frozen=True)
class LoadedStudy:
    """A validated study, where it came from, and the warnings found while validating it."""

    spec: StudySpec
    source: str
    warnings: tuple[str, ...]


def _looks_like_a_case(data: dict) -> list[Problem]:
    """A hint when a study file has no ``case:`` section and most of its keys are the fields of a case type."""
    if "case" in data or not data:
        return []
    keys = {key for key in data if isinstance(key, str)}
    known = {name: len(keys & set(model.model_fields)) for name, model in CASE_SPECS.items()}
    name = max(known, key=known.get)  # the case type that knows most of the keys (the first such in the registry)
    if known[name] * 2 <= len(keys):
        return []
    option = "" if name == registry.DEFAULT_CASE_TYPE else f" --case-type {name}"
    return [Problem("", f"this looks like a standalone case file ({name}), not a study: validate it with "
                        f"`mics-study validate --case{option} FILE`, or put its keys under `case:` in a study")]


def validate_study_data(data: Any, source: str, force: bool = False) -> LoadedStudy:
    """Validate an already parsed study mapping (see :func:`load_study`)."""
    if not isinstance(data, dict):
        raise SpecError(source, [Problem("", f"a study must be a mapping of keys, got {type(data).__name__}")])
    try:
        study = StudySpec.model_validate(data)
    except ValidationError as error:
        case_model = CASE_SPECS.get(data.get("case_type", "incipient_motion")) if isinstance(data.get("case_type", "incipient_motion"), str) else None
        raise SpecError(source, _looks_like_a_case(data) + validation_problems(error, case_model=case_model)) from None
    errors, warnings = study_problems(study, force)
    if errors:
        raise SpecError(source, errors)
    return LoadedStudy(study, source, tuple(problem.line(source) for problem in warnings))


def load_study(path: str | Path, force: bool = False) -> LoadedStudy:
    """Read, parse and fully validate a study YAML (including every swept value and case).

    Raises :class:`SpecError` listing every problem found. ``force`` lifts the size limits.
    """
    return validate_study_data(read_yaml(Path(path)), str(path), force)


def load_case_spec(path: str | Path, case_type: str = "incipient_motion") -> BaseModel:
    """Read and validate a standalone case YAML (just the case's keys) → pydantic model of ``case_type``."""
    source = str(path)
    if case_type not in CASE_SPECS:
        raise SpecError(source, [Problem("", f"unknown case type '{case_type}'; known: {', '.join(CASE_SPECS)}")])
    model = CASE_SPECS[case_type]
    data = read_yaml(Path(path))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SpecError(source, [Problem("", f"a case must be a mapping of keys, got {type(data).__name__}")])
    try:
        case = model.model_validate(data)
    except ValidationError as error:
        hint = []
        if isinstance(data.get("case"), dict) or {"sweep", "study_type"} & set(data):
            hint = [Problem("", "this looks like a study file (it has a case: section or a sweep): validate it without --case")]
        raise SpecError(source, hint + validation_problems(error, model)) from None
    errors, _ = case_problems(case)
    if errors:
        raise SpecError(source, errors)
    return case


def load_case(path: str | Path, case_type: str = "incipient_motion") -> Any:
    """Read and validate a standalone case YAML → the core's frozen dataclass of ``case_type`` (``IncipientMotionCase`` by default)."""
    return load_case_spec(path, case_type).to_core()


def case_warnings(case: BaseModel, source: str = "case") -> list[str]:
    return [problem.line(source) for problem in case_problems(case)[1]]


def study_case_count(study: StudySpec) -> int:
    """Number of cases the sweep generates, from the axis lengths alone (nothing expanded)."""
    count = 1
    for _, block in axis_blocks(study.sweep):
        count *= min(len(study.sweep.axes[index].values) for index in block)
    return count


def _canonical_value(value: Any) -> Any:
    try:
        return json.dumps(canonicalise(value), sort_keys=True)
    except (TypeError, ValueError):
        return repr(value)


def _duplicate_problems(study: StudySpec, validated: dict[int, dict[int, Any]]) -> list[Problem]:
    """Values of one axis (or rows of zipped axes) that name the same case: an error, not a silent merge.

    Compared as the case model holds them (``validated``: axis index → value index → the validated value at the
    axis's path), so ``1`` and ``1.0`` of a float parameter are one value, as in the case id; a value that failed
    validation has its own error and is not compared."""
    problems = []
    for index, axis in enumerate(study.sweep.axes):
        seen: dict[str, int] = {}
        for value_index, value in validated.get(index, {}).items():
            key = _canonical_value(value)
            if key in seen and len(axis_blocks_of(study, index)) == 1:
                first = axis.values[seen[key]]
                problems.append(Problem(f"sweep.axes[{index}].values[{value_index}]", (
                    f"{_short(axis.values[value_index])!r} repeats values[{seen[key]}] = {_short(first)!r} "
                    f"(equal to {FLOAT_DIGITS} significant digits, the precision of case ids): the two would be one case; remove one")))
            seen.setdefault(key, value_index)
    for label, block in axis_blocks(study.sweep):
        if len(block) < 2:
            continue
        rows: dict[str, int] = {}
        for row_index, row in enumerate(zip(*(study.sweep.axes[i].values for i in block))):
            if not all(row_index in validated.get(i, {}) for i in block):
                continue
            key = _canonical_value([validated[i][row_index] for i in block])
            if key in rows:
                where = "sweep.axes" if label is None else f"sweep.axes (group '{label}')"
                problems.append(Problem(where, f"zipped row {row_index} repeats row {rows[key]} ({_short(list(row))!r}): the two would be one case; remove one"))
            rows.setdefault(key, row_index)
    return problems


def axis_blocks_of(study: StudySpec, index: int) -> list[int]:
    """Indices of the axes zipped with axis ``index`` (itself included)."""
    for _, block in axis_blocks(study.sweep):
        if index in block:
            return block
    return [index]


TIME_STEP_PATHS = ("time_step", "viscous_number", "courant_number")
"""Case parameters that set the time step Δt."""

SUB_GRID_PATHS = ("sub_grid_time_scale", "sub_grid_viscous_number")
"""Case parameters that fix the constrained coupling's sub-grid time scale τ (docs/method.md §8b)."""


def _time_step_sweep_warnings(study: StudySpec) -> list[Problem]:
    """A warning for each axis that sweeps the time step of a constrained-coupling case whose sub-grid time scale is
    left at τ = Δt: the held-body surface pressure, lift and threshold then drift with Δt (docs/validation.md §7.2,
    §7.5c), so the runs do not compare like with like."""
    fields = CASE_SPECS[study.case_type].model_fields
    if not all(name in fields for name in SUB_GRID_PATHS):
        return []
    base = study.case.model_dump(mode="json")
    swept = {axis.path for axis in study.sweep.axes}
    if any(base.get(name) is not None or name in swept for name in SUB_GRID_PATHS):
        return []
    if base.get("coupling_scheme") not in (None, "constrained") and "coupling_scheme" not in swept:
        return []
    return [Problem(f"sweep.axes[{index}].path", (
        f"sweeping {axis.path} with the sub-grid time scale left at τ = Δt: the coupling's surface pressure, lift and "
        f"held-moment threshold then change with Δt without a limit (docs/validation.md §7.2, §7.5c); set "
        f"sub_grid_viscous_number (e.g. 1/12) or sub_grid_time_scale to the largest Δt of the sweep"))
        for index, axis in enumerate(study.sweep.axes) if axis.path in TIME_STEP_PATHS]


def _beyond_base(found: list[tuple[str, Any, list[Problem]]], base_found: set[tuple[str, str]]
                 ) -> list[tuple[str, Any, Problem]]:
    """The (where, value, problem) of ``found`` (each value's problems) worth reporting beside the base case's: all
    but those the base case has too (``base_found``: (path, message)) and every value has alike — a problem that does
    not depend on the values is the base case's, said once."""
    common = set(base_found)
    for _, _, problems in found:
        common &= {(problem.path, problem.message) for problem in problems}
    return [(where, value, problem) for where, value, problems in found for problem in problems
            if (problem.path, problem.message) not in common]


def study_problems(study: StudySpec, force: bool = False) -> tuple[list[Problem], list[Problem]]:
    """Cross-field checks of a pydantic-valid study: size, base case, axes, every swept value and case.

    Values of zipped axes are checked physically as the rows they form (a time step valid only with
    its zipped pressure-drop ratio is not rejected alone); every value's type is checked on its own.
    Beyond :data:`MAX_CASES`, :data:`MAX_CASE_MEMORY` or :data:`MAX_CELL_STEPS` the study is refused
    unless ``force``. An error that the base case and every value of an axis (or both search bounds) have alike — the
    same key path and reason, so not caused by those values — is reported once, on the base case.
    """
    errors: list[Problem] = []
    warnings: list[Problem] = []
    case_model = CASE_SPECS[study.case_type]
    if study.study_type == "threshold_search" and not registry.case_type(study.case_type).threshold_search:
        supported = ", ".join(name for name, entry in registry.CASE_TYPES.items() if entry.threshold_search)
        return [Problem("study_type", (
            f"threshold_search bisects the pressure-drop ratio at which a bed particle starts to roll: it is only valid "
            f"with case_type: {supported}, not {study.case_type}; use study_type: sweep"))], warnings
    base_errors, base_warnings = case_problems(study.case, force)
    errors += [Problem("case." + p.path, p.message) for p in base_errors]
    base_found = {(p.path, p.message) for p in base_errors}  # not repeated where every value of an axis has it too
    warnings += [Problem("case." + p.path, p.message) for p in base_warnings]

    known = parameter_paths(case_model)
    base_values = study.case.model_dump(mode="json")
    axes_ok = True
    seen: set[str] = set()
    validated: dict[int, dict[int, Any]] = {}  # axis → value index → the value as the case model holds it
    for index, axis in enumerate(study.sweep.axes):
        where = f"sweep.axes[{index}]"
        if axis.path not in known:
            errors.append(Problem(f"{where}.path", unknown_path_message(axis.path, known)))
            axes_ok = False
            continue
        if axis.path in seen:
            errors.append(Problem(f"{where}.path", f"'{axis.path}' is swept by more than one axis"))
            axes_ok = False
        seen.add(axis.path)
        searched = study.search.parameter if study.search is not None else "pressure_drop_ratio"
        if study.study_type == "threshold_search" and axis.path == searched:
            errors.append(Problem(f"{where}.path", f"a threshold search bisects {searched} itself; it cannot also be a sweep axis"))
            axes_ok = False
        found_per_value: list[tuple[str, Any, list[Problem]]] = []
        for value_index, value in enumerate(axis.values):
            value_where = f"{where}.values[{value_index}]"
            try:
                candidate = case_model.model_validate(set_path(base_values, axis.path, value))
            except ValidationError as error:
                for problem in validation_problems(error, case_model):
                    errors.append(Problem(value_where, f"{problem.path}: {problem.message}"))
                axes_ok = False
                found_per_value.append((value_where, value, []))
                continue
            validated.setdefault(index, {})[value_index] = get_path(candidate.model_dump(mode="json"), axis.path)
            if len(axis_blocks_of(study, index)) > 1:
                continue  # zipped: checked as part of its row below
            value_errors, _ = case_problems(candidate, force)
            axes_ok = axes_ok and not value_errors
            found_per_value.append((value_where, value, value_errors))
        for value_where, value, problem in _beyond_base(found_per_value, base_found):
            errors.append(Problem(value_where, f"{axis.path} = {value!r}: {problem.path}: {problem.message}"))
    warnings += _time_step_sweep_warnings(study)
    for label, block in axis_blocks(study.sweep):
        lengths = [len(study.sweep.axes[index].values) for index in block]
        if len(set(lengths)) > 1:
            where = "sweep.axes" if label is None else f"sweep.axes (group '{label}')"
            errors.append(Problem(where, f"zipped axes {[study.sweep.axes[i].path for i in block]} must have equal numbers of values, got {lengths}"))
            axes_ok = False
    errors += _duplicate_problems(study, validated)
    count = study_case_count(study) if axes_ok else 0
    if count > MAX_CASES and not force:
        errors.append(Problem("sweep", f"the sweep has {count} cases, more than the limit of {MAX_CASES}; split the study or pass --force"))
        return errors, warnings
    if study.study_type == "threshold_search":
        if study.search is None:
            errors.append(Problem("search", "a threshold_search study needs a 'search' section (lower, upper, tolerance, horizon)"))
        else:
            case = study.case
            protocol = case.forcing.protocol.value if hasattr(case, "forcing") else "impulsive"
            held = protocol in HELD_PROTOCOLS
            if study.search.horizon is None and not held:
                errors.append(Problem("search.horizon", (
                    f"a search with forcing.protocol '{protocol}' needs a horizon [s]: under that forcing the flow keeps changing, "
                    f"so 'the grain moves' only means something within a stated time (hold_release and hold_oscillatory need none: "
                    f"their release window is the horizon)")))
            if study.search.criterion is not None and not held:
                errors.append(Problem("search.criterion", (
                    f"criterion '{study.search.criterion}' judges the held grain or its release: it needs case.forcing.protocol "
                    f"'hold_release' or 'hold_oscillatory', got '{protocol}' (leave criterion out for onset within the horizon)")))
            if study.search.method == "interpolation" and study.search.criterion != "held_moment":
                errors.append(Problem("search.method", "method 'interpolation' interpolates the held moment D_m: it needs "
                                      "criterion 'held_moment' (the other criteria give only moved / did not move)"))
            if study.search.parameter == "forcing.oscillation_amplitude" and protocol not in WAVE_PROTOCOLS:
                errors.append(Problem("search.parameter", "searching the wave amplitude needs case.forcing.protocol 'oscillatory' or "
                                      f"'hold_oscillatory', got '{protocol}'"))
            if study.search.horizon is not None and case.time_step is not None and case.forcing_steps * case.time_step < study.search.horizon and not held:
                errors.append(Problem("search.horizon", (
                    f"the horizon {_g(study.search.horizon)} s is longer than a run lasts "
                    f"(forcing_steps × time_step = {_g(case.forcing_steps * case.time_step)} s): onset after the end of a run cannot be seen")))
            bounds = []
            for label, ratio in (("lower", study.search.lower), ("upper", study.search.upper)):
                candidate = case_model.model_validate(set_path(base_values, study.search.parameter, ratio))
                bounds.append((f"search.{label}", ratio, case_problems(candidate, force)[0]))
            for where, ratio, problem in _beyond_base(bounds, base_found):
                errors.append(Problem(where, f"{study.search.parameter} = {ratio!r}: {problem.path}: {problem.message}"))
    elif study.search is not None:
        errors.append(Problem("search", "a 'search' section only applies to study_type: threshold_search"))
    if errors or not axes_ok:
        return errors, warnings
    # Combinations: each generated case is checked as a whole (cross-field checks across axes). A warning
    # the base case already gave is not repeated per combination (nor, with no axes, for the one case).
    seen_messages: set[str] = {problem.message for problem in base_warnings}
    total_cell_steps = 0.0
    for assignment in combine_axes(study.sweep):
        values = base_values
        for path, value in assignment.items():
            values = set_path(values, path, value)
        try:
            candidate = case_model.model_validate(values)
        except ValidationError as error:  # pragma: no cover - values were validated one by one
            for problem in validation_problems(error, case_model):
                errors.append(Problem("sweep", f"{assignment}: {problem.path}: {problem.message}"))
            continue
        total_cell_steps += case_size(candidate).cell_steps
        case_errors, case_warns = case_problems(candidate, force)
        label = ", ".join(f"{k}={_short(v)!r}" for k, v in assignment.items())
        for problem in case_errors:
            errors.append(Problem(f"sweep ({label})", f"{problem.path}: {problem.message}"))
        for problem in case_warns:
            if problem.message not in seen_messages:
                seen_messages.add(problem.message)
                warnings.append(Problem(f"sweep ({label})", f"{problem.path}: {problem.message}"))
    if total_cell_steps > MAX_CELL_STEPS:
        text = f"the study needs about {total_cell_steps:.3g} cell-steps (Σ cells × steps), more than the limit of {MAX_CELL_STEPS:.3g}"
        if force:
            warnings.append(Problem("sweep", text + " (--force given)"))
        else:
            errors.append(Problem("sweep", text + "; reduce the sweep or the resolution, or pass --force"))
    return errors, warnings


def study_json_schema() -> dict[str, Any]:
    """JSON schema of a study YAML (every field with its unit in the description)."""
    return StudySpec.model_json_schema()


def case_json_schema(case_type: str = "incipient_motion") -> dict[str, Any]:
    """JSON schema of a standalone case YAML of ``case_type``."""
    return CASE_SPECS[case_type].model_json_schema()
