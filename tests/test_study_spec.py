"""Study specs: one-line errors with file and key path (exit code 2), physical checks, schema, case YAML."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mics_core.cases.incipient_motion import IncipientMotionCase, OnsetRule, SettlingSettings
from mics_core.parameters import ContactParameters, PressureSettings
from mics_study import spec as spec_module
from mics_study.cli import app
from mics_study.models import declared_fields

runner = CliRunner()

GOOD = """
name: good
case:
  forcing_steps: 100
sweep:
  axes:
    - path: pressure_drop_ratio
      values: [0.8, 1.0]
"""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def validate(path: Path):
    result = runner.invoke(app, ["validate", str(path)])
    lines = [line for line in result.output.splitlines() if line.strip()]
    return result.exit_code, lines


def test_valid_study_passes(tmp_path):
    code, lines = validate(write(tmp_path, GOOD))
    assert code == 0, lines
    assert "2 cases" in lines[-1]


@pytest.mark.parametrize(
    ("text", "path", "reason"),
    [
        # typo'd key in the case
        (GOOD.replace("forcing_steps: 100", "forcing_step: 100"), "case.forcing_step", "unknown key 'forcing_step' in case (did you mean 'forcing_steps'?)"),
        # negative diameter
        (GOOD.replace("forcing_steps: 100", "particle_diameter: -0.01"), "case.particle_diameter", "greater than 0 (got -0.01)"),
        # wrong type
        (GOOD.replace("forcing_steps: 100", "cells_per_diameter: eight"), "case.cells_per_diameter", "valid integer"),
        # typo'd axis path
        (GOOD.replace("path: pressure_drop_ratio", "path: pressure_drop_ratoi"), "sweep.axes[0].path",
         "unknown case parameter 'pressure_drop_ratoi' (did you mean 'pressure_drop_ratio'?)"),
        # nested typo'd key
        (GOOD.replace("forcing_steps: 100", "contact:\n    fricton: 0.4"), "case.contact.fricton", "did you mean 'friction'?"),
        # a swept value that is invalid on its own
        (GOOD.replace("values: [0.8, 1.0]", "values: [0.8, -1.0]"), "sweep.axes[0].values[1]", "pressure_drop_ratio: Input should be greater than or equal to 0"),
        # unknown top-level key
        (GOOD + "\nexecutoin: {jobs: 2}\n", "executoin", "did you mean 'execution'?"),
    ],
)
def test_spec_errors_are_one_line_with_file_and_key_path(tmp_path, text, path, reason):
    file = write(tmp_path, text, "bad.yaml")
    code, lines = validate(file)
    assert code == 2
    matching = [line for line in lines if line.startswith(f"{file}: {path}: ")]
    assert matching, lines
    assert reason in matching[0], matching[0]


def test_courant_violation_is_rejected_in_physical_words(tmp_path):
    text = GOOD.replace("forcing_steps: 100", "time_step: 0.002\n  forcing_steps: 2000")
    file = write(tmp_path, text, "courant.yaml")
    code, lines = validate(file)
    assert code == 2
    line = next(line for line in lines if line.startswith(f"{file}: case.time_step: "))
    assert "Courant number" in line and "exceeds 1" in line
    # Every problem fits on one line, and the swept cases are checked as well.
    assert all(line.startswith(str(file)) for line in lines)


def test_swept_value_breaking_the_courant_limit_is_named(tmp_path):
    text = GOOD.replace("forcing_steps: 100", "forcing_steps: 2000").replace("values: [0.8, 1.0]", "values: [0.8, 40.0]")
    file = write(tmp_path, text)
    code, lines = validate(file)
    assert code == 2
    assert any(line.startswith(f"{file}: sweep.axes[0].values[1]: pressure_drop_ratio = 40.0: time_step: ") for line in lines), lines


def test_contact_substeps_rule_and_resolution_limits(tmp_path):
    file = write(tmp_path, GOOD.replace("forcing_steps: 100", "contact:\n    substeps: 1\n  cells_per_diameter: 3"))
    code, lines = validate(file)
    assert code == 2
    substeps = next(line for line in lines if ": case.contact.substeps: " in line)
    assert "1/20 of the contact duration" in substeps and "use at least 3" in substeps
    assert any(": case.cells_per_diameter: 3 cells per particle diameter" in line for line in lines)
    # 6 cells per diameter is allowed with a warning.
    code, lines = validate(write(tmp_path, GOOD.replace("forcing_steps: 100", "cells_per_diameter: 6")))
    assert code == 0
    assert sum(line.startswith("warning:") and "below the paper's 8" in line for line in lines) == 1  # once, not per case


def test_yaml_is_loaded_safely_and_duplicates_are_errors(tmp_path):
    file = write(tmp_path, GOOD + "\nfoo: !!python/object/apply:os.system ['echo pwned']\n")
    code, lines = validate(file)
    assert code == 2 and "invalid YAML" in lines[0] and "pwned" not in "".join(lines[1:])
    file = write(tmp_path, GOOD.replace("forcing_steps: 100", "forcing_steps: 100\n  forcing_steps: 200"), "dup.yaml")
    code, lines = validate(file)
    assert code == 2 and "duplicate key 'forcing_steps'" in lines[0] and lines[0].startswith(f"{file}: line ")


def test_numbers_with_an_exponent_and_no_decimal_point_are_numbers(tmp_path):
    """YAML 1.1 would read 1e-6 as text; a spec reads it (and 2E+3, -5e-1, 1.5e-4) as the number it is, while a
    quoted '1e-6' stays text."""
    from mics_study.spec import read_yaml

    file = tmp_path / "numbers.yaml"
    file.write_text("a: 1e-6\nb: 2E+3\nc: -5e-1\nd: 1.5e-4\ne: '1e-6'\nf: 12\ng: 1_0e2\nh: e5\n")
    data = read_yaml(file)
    assert data == {"a": 1e-6, "b": 2000.0, "c": -0.5, "d": 1.5e-4, "e": "1e-6", "f": 12, "g": 1000.0, "h": "e5"}
    assert [type(data[k]) for k in "abcdf"] == [float, float, float, float, int]
    code, lines = validate(write(tmp_path, GOOD.replace("forcing_steps: 100", "forcing_steps: 100\n  time_step: 2e-4")))
    assert code == 0, lines


def test_a_case_file_given_as_a_study_and_a_study_given_as_a_case_get_a_hint(tmp_path):
    root = Path(__file__).resolve().parents[1] / "studies"
    code, lines = validate(root / "cases" / "paper.yaml")
    assert code == 2 and "looks like a standalone case file (incipient_motion)" in lines[0] and "--case" in lines[0]
    result = runner.invoke(app, ["validate", "--case", str(root / "quick.yaml")])
    assert result.exit_code == 2 and "looks like a study file" in result.output.splitlines()[0]
    cylinder = tmp_path / "cylinder_case.yaml"  # keys of both types; only the fixed cylinder knows them all
    cylinder.write_text("cells_per_diameter: 10\nreynolds: 20.0\ncoupling_scheme: paper\n")
    code, lines = validate(cylinder)
    assert code == 2 and "(fixed_cylinder)" in lines[0] and "--case --case-type fixed_cylinder FILE" in lines[0]
    code, lines = validate(root / "quick.yaml")  # a study itself gets no such hint
    assert code == 0 and not any("looks like" in line for line in lines)


def test_zip_lengths_and_threshold_search_checks(tmp_path):
    text = GOOD.replace("axes:", "mode: zip\n  axes:\n    - path: specific_gravity\n      values: [2.5]")
    code, lines = validate(write(tmp_path, text))
    assert code == 2 and any("sweep.axes: zipped axes" in line for line in lines)
    text = """
    name: search
    study_type: threshold_search
    case: {forcing_steps: 100}
    search: {lower: 0.3, upper: 2.0, tolerance: 0.05, horizon: 0.5}
    """
    code, lines = validate(write(tmp_path, text))
    assert code == 2 and any(": search.horizon: " in line and "longer than a run lasts" in line for line in lines)


def test_schema_command_prints_json_schema_with_units():
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0
    schema = json.loads(result.output)
    case = schema["$defs"]["IncipientMotionCaseSpec"]["properties"]
    assert "[m]" in case["particle_diameter"]["description"]
    result = runner.invoke(app, ["schema", "--case"])
    assert "pressure_drop_ratio" in json.loads(result.output)["properties"]


def test_every_field_description_states_a_unit():
    models = [spec_module.IncipientMotionCaseSpec, spec_module.ContactSpec, spec_module.PressureSpec, spec_module.SettlingSpec,
              spec_module.OnsetSpec, spec_module.StudySpec, spec_module.SweepSpec, spec_module.SweepAxis, spec_module.ExecutionSpec,
              spec_module.OutputSpec, spec_module.ThresholdSearchSpec]
    for model in models:
        for name, info in model.model_fields.items():
            nested = spec_module._nested_model(info.annotation) is not None
            assert nested or "[" in (info.description or ""), f"{model.__name__}.{name}: {info.description}"


@pytest.mark.parametrize(("model", "core"), [
    (spec_module.IncipientMotionCaseSpec, IncipientMotionCase), (spec_module.ContactSpec, ContactParameters),
    (spec_module.PressureSpec, PressureSettings), (spec_module.SettlingSpec, SettlingSettings), (spec_module.OnsetSpec, OnsetRule)])
def test_models_mirror_the_core_dataclasses_field_by_field(model, core):
    # the one translation: the core's coupling settings are given in a case spec by the wall-shear model and the
    # sub-grid time scale, in seconds or as a viscous number (docs/method.md §8b)
    translated = {"coupling": ["wall_shear", "sub_grid_time_scale", "sub_grid_viscous_number"]}
    expected = [name for field in dataclasses.fields(core) for name in translated.get(field.name, [field.name])]
    # in declaration order: the spec's own fields, then the coupling options it shares (CouplingOptionsSpec)
    assert list(declared_fields(model)) == expected
    assert model().to_core() == core()


def test_standalone_case_yaml_loads_to_the_core_dataclass(tmp_path):
    file = write(tmp_path, """
    particle_diameter: 0.008
    gravity_placement: grid
    coupling_scheme: paper
    contact: {friction: 0.4, contact_end: force}
    """, "case.yaml")
    case = spec_module.load_case(file)
    assert isinstance(case, IncipientMotionCase)
    assert case.particle_diameter == 0.008 and case.contact.friction == 0.4
    assert case.gravity_placement.value == "grid" and case.contact.contact_end.value == "force"
    bad = write(tmp_path, "particle_diameter: 0.01\nbogus: 1\n", "bad_case.yaml")
    with pytest.raises(spec_module.SpecError) as error:
        spec_module.load_case(bad)
    assert error.value.lines == [f"{bad}: bogus: unknown key 'bogus'"]
    result = runner.invoke(app, ["validate", "--case", str(file)])
    assert result.exit_code == 0 and "valid case" in result.output


def test_shipped_studies_are_valid():
    root = Path(__file__).resolve().parent.parent / "studies"
    names = sorted(path.name for path in root.glob("*.yaml"))
    assert {"quick.yaml", "threshold.yaml", "threshold_search.yaml", "scene.yaml"} <= set(names)
    for name in names:
        loaded = spec_module.load_study(root / name)
        assert loaded.spec.name == name.removesuffix(".yaml")


def test_schema_case_type_without_case_is_an_error_not_ignored():
    from typer.testing import CliRunner

    from mics_study.cli import app

    result = CliRunner().invoke(app, ["schema", "--case-type", "scene"])
    assert result.exit_code == 2 and "needs --case" in result.output
    validate = CliRunner().invoke(app, ["validate", "studies/threshold.yaml", "--case-type", "scene"])
    assert validate.exit_code == 2 and "needs --case" in validate.output
