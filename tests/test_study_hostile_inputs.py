"""Hostile spec inputs (issue 12): each is refused before any run with one capped line per problem
naming file, key path and reason (exit 2), or — for valid inputs that used to be refused — accepted.
The full campaign with counts is ``validation/hardening_campaign.py``."""

from __future__ import annotations

import textwrap
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mics_study import spec as spec_module
from mics_study.cli import app

runner = CliRunner()

BASE = """\
name: hostile
case:
  forcing_steps: 400
sweep:
  axes:
    - path: pressure_drop_ratio
      values: [0.8, 1.0]
"""


def validate(path: Path, *options: str):
    result = runner.invoke(app, ["validate", str(path), *options])
    return result.exit_code, result.stdout, result.stderr


def assert_refused(path: Path, key_path: str | None, reason: str, *options: str) -> str:
    code, stdout, stderr = validate(path, *options)
    assert code == 2, stdout + stderr
    assert "Traceback" not in stdout + stderr
    lines = stderr.strip().splitlines()
    assert lines and all(len(line) <= spec_module.MAX_MESSAGE_LENGTH for line in lines)
    prefix = f"{path}: {key_path}: " if key_path else f"{path}: "
    matching = [line for line in lines if line.startswith(prefix) and reason in line]
    assert matching, lines
    return matching[0]


def write(tmp_path: Path, content: str | bytes, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    return path


def case(extra: str) -> str:
    return BASE.replace("  forcing_steps: 400\n", "  forcing_steps: 400\n" + textwrap.indent(textwrap.dedent(extra).strip("\n"), "  ") + "\n")


def axes(text: str, mode: str = "product") -> str:
    return f"name: hostile\ncase:\n  forcing_steps: 400\nsweep:\n  mode: {mode}\n  axes:\n" + textwrap.indent(textwrap.dedent(text).strip("\n"), "    ") + "\n"


@pytest.mark.parametrize(("content", "reason"), [
    (bytes(range(256)), "not UTF-8 text"),
    (BASE.encode("utf-16"), "UTF-16"),
    (BASE + "? [a, b]\n: c\n", "a key must be a plain value"),
])
def test_unreadable_yaml_is_one_line(tmp_path, content, reason):
    assert_refused(write(tmp_path, content), None, reason)
    assert_refused(write(tmp_path, content, "case.yaml"), None, reason, "--case")


def test_alias_bomb_is_refused_quickly(tmp_path):
    lines = ["name: bomb", "a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 10)]
    lines.append("case: {forcing_steps: *a9}")
    clock = time.monotonic()
    assert_refused(write(tmp_path, "\n".join(lines) + "\n"), None, "expands to more than")
    assert time.monotonic() - clock < 10


@pytest.mark.parametrize(("extra", "key_path", "reason"), [
    ("initial_gap: yes", "case.initial_gap", "not a boolean"),
    ("pressure_drop_ratio: '1.0'", "case.pressure_drop_ratio", "not a string"),
    ("contact:\n  tangential_damping: 0", "case.contact.tangential_damping", "true or false"),
])
def test_numbers_and_flags_are_strict(tmp_path, extra, key_path, reason):
    assert_refused(write(tmp_path, case(extra)), key_path, reason)


def test_boolean_forcing_steps_is_refused(tmp_path):
    assert_refused(write(tmp_path, BASE.replace("forcing_steps: 400", "forcing_steps: true")), "case.forcing_steps", "not a boolean")


def test_flag_axis_of_strings_is_refused_not_merged(tmp_path):
    text = axes("- path: contact.tangential_damping\n  values: ['no', 'off', 0, 'false']")
    line = assert_refused(write(tmp_path, text), "sweep.axes[0].values[0]", "true or false")
    assert "tangential_damping" in line


def test_repeated_sweep_values_are_an_error(tmp_path):
    text = axes("- path: pressure_drop_ratio\n  values: [1.02, 1.02, 1.0200000000001]")
    assert_refused(write(tmp_path, text), "sweep.axes[0].values[1]", "repeats values[0]")
    assert_refused(write(tmp_path, text), "sweep.axes[0].values[2]", "repeats values[0]")


def test_an_integer_and_its_float_are_one_value(tmp_path):
    """1 and 1.0 of a float parameter (and 8 and 8.0 of a whole-number one) name one case: validate used to count
    three cases where plan made two."""
    text = axes("- path: pressure_drop_ratio\n  values: [1, 1.0, 2]")
    assert_refused(write(tmp_path, text), "sweep.axes[0].values[1]", "repeats values[0] = 1 ")
    zipped = axes("- path: pressure_drop_ratio\n  values: [1, 1.0]\n  group: g\n"
                  "- path: cells_per_diameter\n  values: [8, 8.0]\n  group: g")
    assert_refused(write(tmp_path, zipped), "sweep.axes (group 'g')", "zipped row 1 repeats row 0")


def test_values_of_the_wrong_type_are_not_also_called_repeats(tmp_path):
    text = axes("- path: pressure_drop_ratio\n  values: ['a', 'a', 'a']")
    assert_refused(write(tmp_path, text), "sweep.axes[0].values[2]", "valid number")
    code, stdout, stderr = validate(write(tmp_path, text))
    assert len(stderr.strip().splitlines()) == 3 and "repeats" not in stderr, stderr


def test_long_name_is_refused_by_validate(tmp_path):
    assert_refused(write(tmp_path, BASE.replace("name: hostile", "name: " + "n" * 300)), "name", "at most 100 characters")


def test_error_lines_are_capped(tmp_path):
    text = axes("- path: pressure_drop_ratio\n  values: ['" + "x" * 5000 + "']")
    line = assert_refused(write(tmp_path, text), "sweep.axes[0].values[0]", "more characters)")
    assert len(line) <= spec_module.MAX_MESSAGE_LENGTH


def test_size_limits_refuse_unless_forced(tmp_path):
    many = axes("- path: pressure_drop_ratio\n  values: [" + ", ".join(f"{0.5 + k * 1e-3:.4f}" for k in range(200)) + "]\n"
                "- path: contact.friction\n  values: [" + ", ".join(f"{0.1 + k * 1e-3:.4f}" for k in range(60)) + "]")
    path = write(tmp_path, many)
    clock = time.monotonic()
    assert_refused(path, "sweep", f"12000 cases, more than the limit of {spec_module.MAX_CASES}")
    assert time.monotonic() - clock < 10
    plan = runner.invoke(app, ["plan", str(path)])
    assert plan.exit_code == 2 and "--force" in plan.stderr
    huge = write(tmp_path, case("cells_per_diameter: 1000000"), "huge.yaml")
    line = assert_refused(huge, "case.cells_per_diameter", "of memory per case")
    assert "PiB" in line and "--force" in line
    big = write(tmp_path, case("cells_per_diameter: 2000\ntime_step: null"), "big.yaml")  # 1.2e8 cells, ≈ 43 GiB, otherwise valid
    assert_refused(big, "case.cells_per_diameter", "above the limit of 4 GiB")
    code, stdout, stderr = validate(big, "--force")
    assert code == 0 and "--force given" in stderr, stdout + stderr


def test_core_viscous_bound_runs_in_validate(tmp_path):
    text = case("time_step: 0.3\npressure_drop_ratio: 0.0").replace("values: [0.8, 1.0]", "values: [0.0]")
    line = assert_refused(write(tmp_path, text), None, "viscous stability number")
    assert "exceeds the limit 1" in line


def test_courant_number_one_is_refused_for_a_resolved_time_step(tmp_path):
    assert_refused(write(tmp_path, case("time_step: null\ncourant_number: 1.0")), "case.courant_number", "exceeds 1")
    cylinder = write(tmp_path, "name: cyl\ncase_type: fixed_cylinder\ncase:\n  courant_number: 1.0\n", "cyl.yaml")
    assert_refused(cylinder, "case.courant_number", "above the QSI limit 1")


def test_zipped_pairs_are_checked_as_pairs(tmp_path):
    """Δt = 1e-3 s is too long at r = 1.02 (Courant estimate > 1) but valid at r = 0 (no flow)."""
    valid = axes("- path: pressure_drop_ratio\n  values: [1.02, 0.0]\n- path: time_step\n  values: [2.0e-4, 1.0e-3]", "zip")
    code, stdout, stderr = validate(write(tmp_path, valid))
    assert code == 0 and "2 cases" in stdout, stdout + stderr
    invalid = axes("- path: pressure_drop_ratio\n  values: [0.0, 1.02]\n- path: time_step\n  values: [2.0e-4, 1.0e-3]", "zip")
    assert_refused(write(tmp_path, invalid, "bad.yaml"), "sweep (pressure_drop_ratio=1.02, time_step=0.001)", "Courant number")


def test_a_section_swept_as_a_parameter_is_named_a_section(tmp_path):
    text = axes("- path: contact\n  values: [1, 2]")
    assert_refused(write(tmp_path, text), "sweep.axes[0].path", "'contact' is a section, not a case parameter")
