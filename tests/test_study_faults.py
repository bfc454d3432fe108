"""Fault injection against the study service: real ``kill -9`` of real ``mics-study run`` processes
(at many points, including the case process's start-up window and between the last result and the
table rebuild), concurrent runs on one directory, corrupted status/plan/case/result files, a case
that finishes right at its timeout, a read-only study directory and a module planted in the working
directory.

Every test asserts the service's invariants:

* no case run twice: at most one solver at a time per case (the fake solvers hold an flock and
  leave an ``overlap-*`` marker otherwise) and at most one successful solver run per finished case
  (one ``done in`` line in its run.log, from the case process);
* no finished result lost: a result.json seen before a fault is byte-identical afterwards;
* the tables equal those of an uninterrupted run (volatile columns dropped);
* errors are one line (no traceback) with the right exit code.

The fake solvers are in ``test_study_support.py``; each case costs well under a second.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from mics_study.tables import read_table

from test_study_support import fake_reference, markers

RATIOS = [0.8, 1.0, 1.2]
VOLATILE = ["elapsed_seconds", "attempts"]
TRACEBACK = "Traceback (most recent call last)"


def study_file(tmp_path: Path, name: str, ratios=RATIOS, *, jobs=1, isolation="subprocess", timeout=60, retries=0) -> Path:
    text = f"""
    name: {name}
    case:
      forcing_steps: 400
    sweep:
      axes:
        - path: pressure_drop_ratio
          values: {list(ratios)}
    execution:
      jobs: {jobs}
      isolation: {isolation}
      timeout: {timeout}
      retries: {retries}
    output:
      directory: {tmp_path / ("runs-" + name)}
    """
    path = tmp_path / f"{name}.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def cli_command(spec: Path, solver: str, *arguments: str) -> list[str]:
    return [sys.executable, "-m", "mics_study.cli", "run", str(spec), "--no-progress",
            "--solver", f"incipient_motion={fake_reference(solver)}", *arguments]


def environment(**values: str) -> dict[str, str]:
    return {**os.environ, **{key: str(value) for key, value in values.items()}}


def run_to_end(spec: Path, solver: str, *arguments: str, env=None, cwd=None, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run(cli_command(spec, solver, *arguments), capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)


def run_here(spec: Path, solver: str, *arguments: str) -> subprocess.CompletedProcess:
    """``mics-study run`` in this process (typer's runner): for tests whose fault is not a kill."""
    from typer.testing import CliRunner

    from mics_study.cli import app

    result = CliRunner().invoke(app, cli_command(spec, solver, *arguments)[3:])
    return subprocess.CompletedProcess(["mics-study"], result.exit_code, result.stdout, result.stderr)


def cases_of(directory: Path) -> list[Path]:
    return sorted((directory / "cases").iterdir()) if (directory / "cases").exists() else []


def done_lines(case: Path) -> int:
    """Successful solver runs recorded by case processes in run.log."""
    log = case / "run.log"
    lines = log.read_text(errors="replace").splitlines() if log.exists() else []
    return sum(line.split("] ", 1)[-1].startswith("done in ") for line in lines)  # not the worker's "attempt N done in"


def results(directory: Path) -> dict[str, bytes]:
    return {case.name: (case / "result.json").read_bytes() for case in cases_of(directory) if (case / "result.json").exists()}


def case_processes(directory: Path) -> list[int]:
    """pids of live case processes (python -m mics_study.case_process) working in ``directory``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"mics_study.case_process" in command and any(str(directory).encode() in part for part in command):
            try:
                state = (entry / "stat").read_text().split(") ", 1)[1].split()[0]
            except (OSError, IndexError):
                continue
            if state != "Z":
                found.append(int(entry.name))
    return found


def wait_until(predicate, timeout: float, interval: float = 0.005) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def kill_study(process: subprocess.Popen) -> None:
    """kill -9 of the ``run`` process (and its loky workers: its process group; case processes have their own)."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def comparable(path: Path) -> pd.DataFrame:
    frame = read_table(path)
    frame = frame.drop(columns=[c for c in VOLATILE if c in frame])
    keys = [c for c in ("case_id", "step", "variable") if c in frame]
    return frame.sort_values(keys).reset_index(drop=True)


def assert_tables_equal(directory: Path, reference: Path) -> None:
    names = sorted(path.name for path in (reference / "tables").glob("*.parquet"))
    assert names == sorted(path.name for path in (directory / "tables").glob("*.parquet"))
    for name in names:
        pd.testing.assert_frame_equal(comparable(directory / "tables" / name), comparable(reference / "tables" / name))


def assert_invariants(directory: Path, results_before: dict[str, bytes], reference: Path | None = None,
                      unfinished: tuple[str, ...] = ()) -> None:
    """``unfinished``: cases whose result was destroyed on purpose (they must run again)."""
    assert not case_processes(directory), "a case process outlived the study"
    after = results(directory)
    for case_id, content in results_before.items():
        assert after.get(case_id) == content, f"finished result of {case_id} lost or rewritten"
    for case in cases_of(directory):
        assert markers(case, "overlap") == 0, f"two solvers ran {case.name} at once"
        assert done_lines(case) <= (2 if case.name in unfinished else 1), f"{case.name} finished twice"
        assert json.loads((case / "status.json").read_text())["state"] == "done", case.name
        assert not list(case.glob(".*.tmp")), f"temporary files left in {case.name}"
    if reference is not None:
        assert_tables_equal(directory, reference)


@pytest.fixture(scope="module")
def reference_tables(tmp_path_factory) -> Path:
    """Tables of one uninterrupted run of the 3-case study (the fast solver gives the same series)."""
    tmp_path = tmp_path_factory.mktemp("reference")
    spec = study_file(tmp_path, "reference", isolation="inline")
    result = run_here(spec, "run")
    assert result.returncode == 0, result.stdout + result.stderr
    return tmp_path / "runs-reference"


# ---------------------------------------------------------------------------------------------- kill -9


@pytest.mark.parametrize("delay", [0.0, 0.1, 0.45])
def test_kill_of_run_at_a_case_start_then_immediate_resume_runs_nothing_twice(tmp_path, reference_tables, delay):
    """kill -9 of ``run`` ``delay`` s after a case's run.log says "attempt N started" (0: inside the case
    process's start-up window), then resume at once: no second solver, nothing lost, same tables."""
    spec = study_file(tmp_path, "kill")
    directory = tmp_path / "runs-kill"
    env = environment(MICS_FAKE_SECONDS="0.4")
    before: dict[str, bytes] = {}
    for target in range(len(RATIOS)):  # kill once while each case in turn is starting
        process = subprocess.Popen(cli_command(spec, "run_timed"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                   start_new_session=True, env=env)
        started = lambda: sum("started (" in (case / "run.log").read_text() for case in cases_of(directory)
                              if (case / "run.log").exists()) > target
        assert wait_until(started, 60), "no case started"
        time.sleep(delay)
        kill_study(process)
        before.update(results(directory))
    resumed = run_to_end(spec, "run_timed", env=env)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert TRACEBACK not in resumed.stderr
    assert_invariants(directory, before, reference_tables)


def test_kill_between_the_last_result_and_the_table_rebuild(tmp_path, reference_tables):
    """The tables exist from an earlier run of two cases; the study gains a third case and a helper
    kills ``run`` (-9) the moment its result.json appears. The next ``run`` has nothing to run but must
    rebuild the tables (they would otherwise lack the last case forever)."""
    spec = study_file(tmp_path, "lastresult", RATIOS[:-1])
    directory = tmp_path / "runs-lastresult"
    first = run_here(spec, "run")
    assert first.returncode == 0, first.stdout + first.stderr
    spec.write_text(spec.read_text().replace(str(RATIOS[:-1]), str(RATIOS)))
    killed = run_to_end(spec, "run_then_kill_study", env=environment(MICS_FAKE_KILL_RATIO=RATIOS[-1]))
    assert killed.returncode == -signal.SIGKILL, killed.stdout + killed.stderr
    before = results(directory)
    assert len(before) == len(RATIOS)
    assert len(read_table(directory / "tables" / "summary.parquet")) == len(RATIOS) - 1, "the kill came after the tables"
    resumed = run_here(spec, "run")
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert "nothing new to run" in resumed.stdout and "rebuilt" in resumed.stdout
    assert_invariants(directory, before, reference_tables)


def test_concurrent_runs_on_one_directory_share_the_work(tmp_path, reference_tables):
    spec = study_file(tmp_path, "concurrent", [0.8, 0.9, 1.0, 1.2], jobs=2)
    directory = tmp_path / "runs-concurrent"
    env = environment(MICS_FAKE_SECONDS="0.3")
    processes = [subprocess.Popen(cli_command(spec, "run_timed"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
                 for _ in range(2)]
    outputs = [process.communicate(timeout=120) for process in processes]
    for process, (stdout, stderr) in zip(processes, outputs):
        assert process.returncode in (0, 1), stdout + stderr  # 1: some cases were busy in another run
        assert TRACEBACK not in stderr
    for case in cases_of(directory):
        assert markers(case, "done") == 1, f"{case.name} solved {markers(case, 'done')} times"
    final = run_here(spec, "run")
    assert final.returncode == 0 and "nothing new to run" in final.stdout, final.stdout + final.stderr
    assert_invariants(directory, {})
    summary = read_table(directory / "tables" / "summary.parquet")
    assert len(summary) == 4 and set(summary["status"]) == {"done"}


# ---------------------------------------------------------------------------------------------- corrupted files


def finished_study(tmp_path: Path, name: str, isolation: str = "inline") -> tuple[Path, Path]:
    spec = study_file(tmp_path, name, isolation=isolation)
    result = run_here(spec, "run")
    assert result.returncode == 0, result.stdout + result.stderr
    return spec, tmp_path / f"runs-{name}"


def test_garbage_status_of_a_done_case_is_kept_aside_and_not_rerun(tmp_path, reference_tables):
    spec, directory = finished_study(tmp_path, "status")
    before = results(directory)
    case = cases_of(directory)[0]
    (case / "status.json").write_bytes(b"\x00garbage{")
    again = run_here(spec, "run")
    assert again.returncode == 0 and "nothing new to run" in again.stdout, again.stdout + again.stderr
    status = json.loads((case / "status.json").read_text())
    saved = case / status["corrupt_status_saved_as"]
    assert saved.read_bytes() == b"\x00garbage{" and status["state"] == "done"
    assert all(markers(c, "done") == 1 for c in cases_of(directory))
    assert_invariants(directory, before, reference_tables)


def test_unreadable_plan_never_empties_the_tables(tmp_path, reference_tables):
    spec, directory = finished_study(tmp_path, "plan")
    before = results(directory)
    table = (directory / "tables" / "summary.parquet").read_bytes()
    (directory / "plan.json").write_text("{not json")
    tables = subprocess.run([sys.executable, "-m", "mics_study.cli", "tables", str(directory)], capture_output=True, text=True)
    assert tables.returncode == 2 and TRACEBACK not in tables.stderr
    assert len(tables.stderr.strip().splitlines()) == 1 and "plan.json" in tables.stderr
    assert (directory / "tables" / "summary.parquet").read_bytes() == table
    again = run_here(spec, "run")  # rewrites the plan; the tables stay complete
    assert again.returncode == 0, again.stdout + again.stderr
    assert_invariants(directory, before, reference_tables)


def test_bad_case_json_and_truncated_time_series_do_not_break_the_tables(tmp_path, reference_tables):
    spec, directory = finished_study(tmp_path, "casefiles")
    before = results(directory)
    first, second = cases_of(directory)[:2]
    (first / "case.json").write_text('{"case": "not a mapping"')
    series = (second / "time_series.npz").read_bytes()
    (second / "time_series.npz").write_bytes(series[: len(series) // 2])
    tables = subprocess.run([sys.executable, "-m", "mics_study.cli", "tables", str(directory)], capture_output=True, text=True)
    assert tables.returncode == 0 and TRACEBACK not in tables.stderr, tables.stderr
    warnings = tables.stderr.strip().splitlines()
    assert any(first.name in line and "case.json" in line for line in warnings)
    assert any(second.name in line and "time_series.npz" in line for line in warnings)
    assert any("shrinks from 3 to 2 rows" in line for line in warnings)
    assert len(read_table(directory / "tables" / "summary.parquet")) == 2
    (second / "time_series.npz").write_bytes(series)
    again = run_here(spec, "run")  # rewrites case.json; the shrunken tables are stale and rebuilt
    assert again.returncode == 0 and "rebuilt" in again.stdout, again.stdout + again.stderr
    assert_invariants(directory, before, reference_tables)


def test_a_finished_case_records_its_code_version_and_commit_and_the_tables_carry_them(tmp_path):
    """result.json and every table say which sources (their digest) and which commit produced a case."""
    from mics_study.provenance import code_commit, code_version

    _, directory = finished_study(tmp_path, "provenance")
    documents = [json.loads((case / "result.json").read_text()) for case in cases_of(directory)]
    assert len(documents) == len(RATIOS)
    assert {document["code_version"] for document in documents} == {code_version()}
    assert {document["code_commit"] for document in documents} == {code_commit()}
    summary = read_table(directory / "tables" / "summary.parquet")
    assert set(summary["code_version"]) == {code_version()}
    assert set(summary["code_commit"].fillna("")) == {code_commit()}


def test_finished_cases_of_two_code_versions_are_warned_about(tmp_path):
    """A study resumed after the code changed holds results of two solvers: the tables say so (one line, with the
    versions and their case counts), and say nothing while every case has one version."""
    spec, directory = finished_study(tmp_path, "versions")
    tables = [sys.executable, "-m", "mics_study.cli", "tables", str(directory)]
    same = subprocess.run(tables, capture_output=True, text=True)
    assert same.returncode == 0 and "code versions" not in same.stderr, same.stderr
    case = cases_of(directory)[0]
    result = json.loads((case / "result.json").read_text())
    current = result["code_version"]
    result["code_version"] = "0.0.1+gdeadbeef00"
    (case / "result.json").write_text(json.dumps(result))
    mixed = subprocess.run(tables, capture_output=True, text=True)
    assert mixed.returncode == 0 and TRACEBACK not in mixed.stderr, mixed.stderr
    lines = [line for line in mixed.stderr.splitlines() if "code versions" in line]
    assert len(lines) == 1, mixed.stderr
    assert "mix results of 2 code versions" in lines[0]
    assert "0.0.1+gdeadbeef00 (1 case)" in lines[0] and f"{current} ({len(cases_of(directory)) - 1} cases)" in lines[0]
    assert sorted(set(read_table(directory / "tables" / "summary.parquet")["code_version"])) == sorted({current, "0.0.1+gdeadbeef00"})
    del result["events"]  # the odd case is no longer finished: only finished cases count
    (case / "result.json").write_text(json.dumps(result))
    unfinished = subprocess.run(tables, capture_output=True, text=True)
    assert unfinished.returncode == 0 and "code versions" not in unfinished.stderr, unfinished.stderr


def test_torn_result_file_is_not_a_finished_case(tmp_path, reference_tables):
    spec, directory = finished_study(tmp_path, "torn")
    case = cases_of(directory)[1]
    (case / "result.json").write_text('{"events": {"t_C1"')
    tables = subprocess.run([sys.executable, "-m", "mics_study.cli", "tables", str(directory)], capture_output=True,
                            text=True)
    assert tables.returncode == 0 and TRACEBACK not in tables.stderr, tables.stderr
    warned = [line for line in tables.stderr.splitlines() if case.name in line]
    assert len(warned) == 1 and "result.json is unreadable or incomplete" in warned[0], tables.stderr
    before = {k: v for k, v in results(directory).items() if k != case.name}
    again = run_here(spec, "run")
    assert again.returncode == 0 and "ran 1 case " in again.stdout, again.stdout + again.stderr
    assert markers(case, "done") == 2 and all(markers(c, "done") == 1 for c in cases_of(directory) if c != case)
    assert_invariants(directory, before, reference_tables, unfinished=(case.name,))


# ---------------------------------------------------------------------------------------------- timeouts, paths, modules


def test_case_that_finishes_at_its_timeout_is_done_once(tmp_path, monkeypatch):
    """A case process that wrote its result and is then killed at its time limit counts as done, once, and leaves no
    temporary file. The limit is made to fall right after the result is written (the wait raises the timeout as soon
    as result.json exists) instead of by a clock, which the case's start-up on a loaded machine would race."""
    import mics_study.execution as execution

    directory = tmp_path / "runs-edge"
    spec = study_file(tmp_path, "edge", [1.0], timeout=600.0, retries=1)
    monkeypatch.setenv("MICS_FAKE_LINGER", "60")  # the case process outlives its result
    timed_out = []

    def timeout_once_the_result_exists(process, timeout, owner):
        deadline = time.monotonic() + 120.0
        while process.poll() is None and time.monotonic() < deadline:
            if any(directory.glob("cases/*/result.json")):
                timed_out.append(True)
                raise subprocess.TimeoutExpired(process.args, timeout)
            time.sleep(0.02)
        return process.wait()

    monkeypatch.setattr(execution, "_wait_while_owned", timeout_once_the_result_exists)
    result = run_here(spec, "run_lingering")
    assert timed_out == [True], "the case process ended before its result was written: the fake did not linger"
    assert result.returncode == 0, result.stdout + result.stderr
    assert "(1 done, 0 failed)" in result.stdout
    (case,) = cases_of(directory)
    status = json.loads((case / "status.json").read_text())
    assert status["state"] == "done" and status["attempts"] == 1
    assert markers(case, "done") == 1
    summary = read_table(directory / "tables" / "summary.parquet")
    assert list(summary["status"]) == ["done"]
    assert_invariants(directory, {})


def _private_mounts() -> bool:
    """Whether this process may make a private read-only bind mount (root with the mount capability, not merely uid 0
    in a container without it)."""
    if os.geteuid() != 0 or not shutil.which("unshare"):
        return False
    import tempfile

    with tempfile.TemporaryDirectory() as scratch:
        probe = subprocess.run(["unshare", "-m", "sh", "-c", 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" "$1"',
                                "sh", scratch], capture_output=True, text=True)
    return probe.returncode == 0


def read_only(directory: Path, command: list[str]) -> subprocess.CompletedProcess:
    """Run ``command`` with ``directory`` read-only: a private read-only bind mount where that is allowed, else chmod
    (which does not stop root: the caller's probe then finds the directory writable and skips)."""
    if _private_mounts():
        script = 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" "$1" && shift && exec "$@"'
        return subprocess.run(["unshare", "-m", "sh", "-c", script, "sh", str(directory), *command], capture_output=True, text=True)
    modes = {path: path.stat().st_mode for path in [directory, *directory.rglob("*")] if path.is_dir()}
    try:
        for path in modes:
            path.chmod(0o555)
        return subprocess.run(command, capture_output=True, text=True)
    finally:
        for path, mode in modes.items():
            path.chmod(mode)


def test_read_only_study_directory_gives_one_line_errors(tmp_path, reference_tables):
    spec, directory = finished_study(tmp_path, "readonly")
    before = results(directory)
    probe = read_only(directory, ["sh", "-c", f"touch {directory}/probe"])
    if probe.returncode == 0:
        pytest.skip("cannot make a directory read-only here (root without the mount capability)")
    assert "Read-only file system" in probe.stderr or "Permission denied" in probe.stderr, probe.stderr
    run = read_only(directory, cli_command(spec, "run"))
    assert run.returncode == 2 and TRACEBACK not in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "cannot write" in run.stderr
    tables = read_only(directory, [sys.executable, "-m", "mics_study.cli", "tables", str(directory)])
    assert tables.returncode == 1 and TRACEBACK not in tables.stderr, tables.stderr
    assert len(tables.stderr.strip().splitlines()) == 1 and "cannot write the tables" in tables.stderr
    assert_invariants(directory, before, reference_tables)


@pytest.mark.parametrize("isolation", ["subprocess", "inline"])
def test_module_planted_in_the_working_directory_is_not_imported(tmp_path, isolation):
    work = tmp_path / "work"
    work.mkdir()
    planted = tmp_path / "planted-ran"
    (work / "h5py.py").write_text(f"open({str(planted)!r}, 'w').write('imported')\nraise SystemExit('planted h5py imported')\n")
    spec = study_file(tmp_path, f"planted-{isolation}", [1.0, 1.2], jobs=2, isolation=isolation)
    script = Path(sys.executable).with_name("mics-study")  # the installed entry point, as a user starts it
    command = [str(script), *cli_command(spec, "run")[3:]] if script.exists() else [sys.executable, "-P", *cli_command(spec, "run")[1:]]
    result = subprocess.run(command, capture_output=True, text=True, cwd=work, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert not planted.exists(), "a module from the working directory ran inside a case"
