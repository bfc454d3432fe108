"""Study spec → list of cases, each named by a content hash (signac-style).

Canonical case: the case model dumped with every default filled (JSON mode: enums by value),
floats canonicalised to 12 significant digits (so 0.1 + 0.2 and 0.3 name the same case; −0.0 → 0.0),
wrapped as ``{"schema_version", "case_type", "case"}`` and serialised with sorted keys and no
whitespace. The case id is the first 16 hex digits of its SHA-256. It is stable across key order
and across runs, and changes when any value (or the schema version) changes. A field marked :func:`mics_study.models.added_field`
(added after cases of its type were first run) is left out of the hashed document while it has the value those
cases used, so adding it keeps the ids — and the finished results — of existing study directories; ``case.json``
still stores every field.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from .axes import FLOAT_DIGITS, axis_blocks, canonical_number, canonicalise, combine_axes  # noqa: F401 - re-exported
from .registry import case_type as _case_type
from .spec import SPEC_SCHEMA_VERSION, StudySpec, set_path

CASE_ID_LENGTH = 16
"""Hex digits of SHA-256 kept in a case id."""


def canonical_case_document(case: BaseModel, case_type: str) -> dict[str, Any]:
    """The document a case id hashes: schema version, case type and the canonical case without the added fields at
    their original value (module docstring)."""
    return {"schema_version": SPEC_SCHEMA_VERSION, "case_type": case_type,
            "case": _identity_values(case, canonicalise(case.model_dump(mode="json")))}


def stored_case_document(case: BaseModel, case_type: str) -> dict[str, Any]:
    """What ``case.json`` holds of a case: schema version, case type and every field of the canonical case."""
    return {"schema_version": SPEC_SCHEMA_VERSION, "case_type": case_type, "case": canonicalise(case.model_dump(mode="json"))}


_OMIT = "case_id_omits_value"


def _identity_values(model: Any, values: Any) -> Any:
    """``values`` (the canonical JSON of ``model``) without the added fields that have their original value, in
    nested models and in sequences of models too."""
    if isinstance(model, (list, tuple)):
        return [_identity_values(item, value) for item, value in zip(model, values)]
    if not isinstance(model, BaseModel):
        return values
    out = {}
    for name, info in type(model).model_fields.items():
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        if _OMIT in extra and values[name] == canonicalise(extra[_OMIT]):
            continue
        out[name] = _identity_values(getattr(model, name), values[name])
    return out


def canonical_json(document: dict[str, Any]) -> str:
    return json.dumps(document, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def case_identifier(case: BaseModel, case_type: str = "incipient_motion") -> str:
    """Case id: first CASE_ID_LENGTH hex digits of sha256(canonical case JSON)."""
    digest = hashlib.sha256(canonical_json(canonical_case_document(case, case_type)).encode("ascii")).hexdigest()
    return digest[:CASE_ID_LENGTH]


@dataclass(frozen=True)
class PlannedCase:
    """One case of a study: its id, type, validated (canonical) case model and swept values."""

    case_id: str
    case_type: str
    case: BaseModel
    parameters: dict[str, Any] = field(default_factory=dict)

    def document(self) -> dict[str, Any]:
        """What case.json holds."""
        return {"case_id": self.case_id, **stored_case_document(self.case, self.case_type), "parameters": canonicalise(self.parameters)}


def make_case(base: BaseModel, case_type: str, overrides: dict[str, Any]) -> PlannedCase:
    """Apply dotted-path overrides to a base case and name the result (values re-validated)."""
    model = _case_type(case_type).model
    values = base.model_dump(mode="json")
    for path, value in overrides.items():
        values = set_path(values, path, value)
    validated = model.model_validate(values)
    canonical = model.model_validate(canonicalise(validated.model_dump(mode="json")))
    parameters = {path: _json_value(validated, path) for path in overrides}
    return PlannedCase(case_identifier(canonical, case_type), case_type, canonical, parameters)


def _json_value(case: BaseModel, path: str) -> Any:
    value: Any = case.model_dump(mode="json")
    for part in path.split("."):
        value = value[part]
    return canonicalise(value)


def expand_study(study: StudySpec) -> list[PlannedCase]:
    """Every case of a sweep study, in sweep order, duplicates (same id) removed."""
    planned: list[PlannedCase] = []
    seen: set[str] = set()
    for assignment in combine_axes(study.sweep):
        case = make_case(study.case, study.case_type, assignment)
        if case.case_id not in seen:
            seen.add(case.case_id)
            planned.append(case)
    return planned


def swept_paths(study: StudySpec) -> list[str]:
    return [axis.path for axis in study.sweep.axes]


def planned_from_document(document: dict[str, Any]) -> PlannedCase:
    """Rebuild a PlannedCase from a case.json document (checks the stored id)."""
    case_type = document["case_type"]
    case = _case_type(case_type).model.model_validate(document["case"])
    case_id = case_identifier(case, case_type)
    if document.get("case_id") not in (None, case_id):
        raise ValueError(f"case.json names case {document.get('case_id')} but its content hashes to {case_id}")
    return PlannedCase(case_id, case_type, case, dict(document.get("parameters", {})))


__all__ = [
    "PlannedCase",
    "case_identifier",
    "canonical_case_document",
    "canonical_json",
    "combine_axes",
    "stored_case_document",
    "expand_study",
    "make_case",
    "planned_from_document",
    "set_path",
    "swept_paths",
]
