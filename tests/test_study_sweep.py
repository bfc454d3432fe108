"""Case ids (stable across key order and processes, sensitive to every value) and sweep expansion."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from mics_study import spec as spec_module
from mics_study.sweep import case_identifier, combine_axes, expand_study, make_case

CASE = {"particle_diameter": 0.01, "specific_gravity": 2.5, "contact": {"friction": 0.5, "restitution": 0.3}, "forcing_steps": 500}


def identifier(values: dict) -> str:
    return case_identifier(spec_module.IncipientMotionCaseSpec.model_validate(values))


def test_case_id_is_independent_of_key_order_and_of_defaults_being_spelled_out():
    reordered = {"forcing_steps": 500, "contact": {"restitution": 0.3, "friction": 0.5}, "specific_gravity": 2.5, "particle_diameter": 0.01}
    assert identifier(CASE) == identifier(reordered)
    assert identifier(CASE) == identifier({"forcing_steps": 500})  # the rest are the defaults
    assert identifier({"particle_diameter": 0.01}) == identifier({"particle_diameter": 1e-2})
    assert identifier({"pressure_drop_ratio": 0.1 + 0.2}) == identifier({"pressure_drop_ratio": 0.3})  # canonical floats
    assert identifier({"cells_per_diameter": 8.0}) == identifier({"cells_per_diameter": 8})
    assert len(identifier(CASE)) == 16


def test_a_field_added_later_keeps_the_ids_of_finished_cases_at_its_original_value():
    """A field marked added_field(v) is left out of the hashed document while it has the value v (compared after the
    case id's rounding, in nested models and sequences of models too), so the id is the one the case had before the
    field existed. Any other value enters the id — also a later default that differs from v. case.json stores it."""
    from pydantic import BaseModel, Field

    from mics_study.models import MODEL_CONFIG, added_field
    from mics_study.sweep import PlannedCase

    class Before(BaseModel):
        model_config = MODEL_CONFIG
        rate: float = 1.0

    class After(BaseModel):
        model_config = MODEL_CONFIG
        rate: float = 1.0
        tolerance: float = Field(0.3, json_schema_extra=added_field(0.3))

    class NewDefault(BaseModel):  # the default changed later: such cases must not reuse the old ones
        model_config = MODEL_CONFIG
        rate: float = 1.0
        tolerance: float = Field(0.5, json_schema_extra=added_field(0.3))

    class OuterBefore(BaseModel):
        model_config = MODEL_CONFIG
        inner: Before = Field(default_factory=Before)
        items: tuple[Before, ...] = (Before(), Before(rate=2.0))

    class OuterAfter(BaseModel):
        model_config = MODEL_CONFIG
        inner: After = Field(default_factory=After)
        items: tuple[After, ...] = (After(), After(rate=2.0))

    assert case_identifier(After()) == case_identifier(Before())
    assert case_identifier(After(tolerance=0.1 + 0.2)) == case_identifier(Before())  # the id's rounding
    assert case_identifier(After(tolerance=0.31)) != case_identifier(Before())
    assert case_identifier(After(rate=2.0)) == case_identifier(Before(rate=2.0))
    assert case_identifier(NewDefault()) != case_identifier(Before())
    assert case_identifier(OuterAfter()) == case_identifier(OuterBefore())
    assert case_identifier(OuterAfter(items=(After(tolerance=0.4),))) != case_identifier(OuterBefore(items=(Before(),)))
    stored = PlannedCase(case_identifier(After()), "incipient_motion", After()).document()
    assert stored["case"] == {"rate": 1.0, "tolerance": 0.3}


def test_the_default_incipient_motion_case_keeps_its_id():
    """The id every finished study directory relies on. If this fails, a change has renamed every finished case
    (users' studies would re-run from nothing): mark new fields added_field(value), or change the id only on purpose.
    Changed on purpose twice, each time keeping the earlier cases' ids for a spec that states the earlier setting:
    the default wall shear became 'continuous' (new physics; ``wall_shear: cell`` kept the cases run before), then each
    pressure solve was asked for 0.25 D₀ (``pressure.target_fraction``; results move within the projection's
    tolerance, but they are not the same numbers; ``target_fraction: 0`` keeps the cases run before)."""
    assert identifier({}) == "9960ddeb706ab274"
    assert identifier({"pressure": {"target_fraction": 0}}) == "b48fe3a2f2edcfc9"
    assert identifier({"wall_shear": "cell", "pressure": {"target_fraction": 0}}) == "89adce0e13c9384d"


def test_case_id_is_stable_across_processes():
    code = ("import json,sys; from mics_study import spec; from mics_study.sweep import case_identifier;"
            "print(case_identifier(spec.IncipientMotionCaseSpec.model_validate(json.loads(sys.argv[1]))))")
    outputs = set()
    for seed in ("0", "12345"):
        environment = {**os.environ, "PYTHONHASHSEED": seed}
        result = subprocess.run([sys.executable, "-c", code, json.dumps(CASE)], capture_output=True, text=True, env=environment, check=True)
        outputs.add(result.stdout.strip())
    assert outputs == {identifier(CASE)}


def _perturbed(path: str, info) -> object:
    base = spec_module.IncipientMotionCaseSpec().model_dump(mode="json")
    value = spec_module.get_path(base, path)
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        if path == "specific_gravity":
            return 2.6
        return value * 0.9 if value else 0.5  # a zero default (e.g. a wave amplitude) must change too
    if value is None:
        if path.endswith("coupling_scheme"):
            return "rigid_predictor"
        if path.endswith("force_tolerance"):
            return 0.001  # a fraction of F_G, below 1
        return 0.0001 if "time_step" in path else 7
    enum = [a for a in getattr(info.annotation, "__members__", {}).values()]
    return next(member.value for member in enum if member.value != value)


def test_case_id_changes_when_any_value_changes():
    base = identifier({})
    seen = {base}
    for path, info in spec_module.parameter_paths().items():
        values = spec_module.set_path({}, path, _perturbed(path, info))
        changed = identifier(values)
        assert changed not in seen, path
        seen.add(changed)


def test_product_zip_and_grouped_axes():
    def study(sweep):
        return spec_module.StudySpec.model_validate({"name": "s", "case": {"forcing_steps": 100}, "sweep": sweep})

    axes = [{"path": "pressure_drop_ratio", "values": [0.8, 1.0, 1.2]}, {"path": "specific_gravity", "values": [2.5, 2.65, 2.7]},
            {"path": "cells_per_diameter", "values": [8, 10]}]
    assert len(expand_study(study({"axes": axes}))) == 18
    assert len(expand_study(study({"mode": "zip", "axes": axes[:2]}))) == 3
    grouped = [axes[0], {**axes[1], "group": "grain"}, {"path": "particle_diameter", "values": [0.01, 0.008, 0.012], "group": "grain"}, axes[2]]
    assignments = combine_axes(study({"axes": grouped}).sweep)
    assert len(assignments) == 3 * 3 * 2
    assert all(list(a) == ["pressure_drop_ratio", "specific_gravity", "particle_diameter", "cells_per_diameter"] for a in assignments)
    assert {(a["specific_gravity"], a["particle_diameter"]) for a in assignments} == {(2.5, 0.01), (2.65, 0.008), (2.7, 0.012)}
    # Dotted paths into nested settings, and duplicates collapse to one case.
    cases = expand_study(study({"axes": [{"path": "contact.friction", "values": [0.3, 0.3, 0.6]}]}))
    assert [case.case.contact.friction for case in cases] == [0.3, 0.6]
    assert cases[0].parameters == {"contact.friction": 0.3}


def test_planned_case_document_round_trips():
    from mics_study.sweep import planned_from_document

    planned = make_case(spec_module.IncipientMotionCaseSpec(), "incipient_motion", {"contact.friction": 0.4})
    document = json.loads(json.dumps(planned.document()))
    assert planned_from_document(document).case_id == planned.case_id
    document["case"]["contact"]["friction"] = 0.41
    with pytest.raises(ValueError, match="hashes to"):
        planned_from_document(document)
