"""Runner: resume after SIGKILL, failure isolation, timeouts, retries, loky vs dask (fake solver)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from mics_study import runner as runner_module
from mics_study.cli import app
from mics_study.tables import read_table

from test_study_support import fake_reference, markers

cli = CliRunner()


def study_file(tmp_path: Path, name: str, ratios, *, jobs=2, isolation="inline", timeout=60, retries=0, extra_axes="") -> Path:
    text = f"""
    name: {name}
    case:
      forcing_steps: 400
    sweep:
      axes:
        - path: pressure_drop_ratio
          values: {list(ratios)}
    {textwrap.indent(textwrap.dedent(extra_axes), "    ").strip()}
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


def run_cli(spec: Path, solver: str = "run", *arguments: str):
    return cli.invoke(app, ["run", str(spec), "--no-progress", "--solver", f"incipient_motion={fake_reference(solver)}", *arguments])


def case_dirs(directory: Path) -> list[Path]:
    return sorted((directory / "cases").iterdir())


def test_finished_study_is_not_recomputed_and_says_so(tmp_path):
    spec = study_file(tmp_path, "again", [0.8, 1.0, 1.2], jobs=1)
    first = run_cli(spec)
    assert first.exit_code == 0, first.output
    assert "ran 3 cases" in first.output
    second = run_cli(spec)
    assert second.exit_code == 0
    assert "nothing new to run" in second.output
    directory = tmp_path / "runs-again"
    assert all(markers(case, "start") == 1 for case in case_dirs(directory))
    for case in case_dirs(directory):
        status = json.loads((case / "status.json").read_text())
        assert status["state"] == "done" and status["attempts"] == 1 and status["host"] and status["pid"]
        assert {"case.json", "status.json", "run.log", "result.h5", "result.json", "time_series.npz"} <= {p.name for p in case.iterdir()}
    plan = cli.invoke(app, ["plan", str(spec)])
    assert "3 already done, 0 failed, 0 to run" in plan.output


def test_study_files_get_the_permissions_of_the_users_umask(tmp_path):
    """Every file of a study (tables, case files, figures' manifests) is created as ``open`` would create it, 0o666
    less the umask — not owner-only, as the temporary files behind the atomic writes are."""
    spec = study_file(tmp_path, "modes", [0.8, 1.0], jobs=1)
    previous = os.umask(0o027)
    try:
        result = run_cli(spec)
    finally:
        os.umask(previous)
    assert result.exit_code == 0, result.output
    files = [path for path in (tmp_path / "runs-modes").rglob("*") if path.is_file() and path.suffix != ".lock"]
    assert len(files) > 10
    modes = {path.relative_to(tmp_path).as_posix(): oct(path.stat().st_mode & 0o777) for path in files}
    assert set(modes.values()) == {"0o640"}, modes


def test_a_directory_holding_another_study_is_refused_unless_taken_over(tmp_path):
    """``--out`` pointing at another study's directory would replace its plan and drop its tables: refused with the
    reason, nothing written (``plan`` warns of it); ``--take-over`` takes the directory over."""
    first = study_file(tmp_path, "first", [0.8, 1.0], jobs=1)
    assert run_cli(first).exit_code == 0
    directory = tmp_path / "runs-first"
    tables = sorted(path.name for path in (directory / "tables").iterdir())
    study = (directory / "study.json").read_bytes()
    second = study_file(tmp_path, "second", [1.2], jobs=1)
    refused = run_cli(second, "run", "--out", str(directory))
    assert refused.exit_code == 2, refused.output
    assert "holds another study (name 'first', not 'second')" in refused.output and "--take-over" in refused.output
    planned = cli.invoke(app, ["plan", str(second), "--out", str(directory)])
    assert planned.exit_code == 0 and "warning: run would refuse this directory" in planned.output
    assert sorted(path.name for path in (directory / "tables").iterdir()) == tables
    assert (directory / "study.json").read_bytes() == study and len(case_dirs(directory)) == 2
    assert run_cli(first).exit_code == 0  # the study itself still resumes there
    forced = run_cli(second, "run", "--out", str(directory), "--take-over")
    assert forced.exit_code == 0, forced.output
    assert json.loads((directory / "study.json").read_text())["name"] == "second"


def test_ctrl_c_says_what_is_kept_and_how_to_resume(tmp_path, monkeypatch):
    spec = study_file(tmp_path, "interrupted", [0.8], jobs=1)

    def interrupted(*arguments, **keywords):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner_module, "run_study", interrupted)
    result = run_cli(spec)
    assert result.exit_code == 130
    assert "interrupted: finished cases are kept, the cases" in result.output and f"mics-study run {spec}` resumes" in result.output
    result = run_cli(spec, "run", "--out", str(tmp_path / "elsewhere"), "--force")
    assert f"`mics-study run {spec} --out {tmp_path / 'elsewhere'} --force` resumes" in result.output


def test_report_that_draws_no_figure_says_why(tmp_path, monkeypatch):
    """A case type draws nothing without finished cases (a scene study whose cases all failed): report says so
    instead of printing nothing."""
    from mics_study import report as report_module

    spec = study_file(tmp_path, "nothing", [1.6], jobs=1)
    assert run_cli(spec, "run_diverging").exit_code == 1
    monkeypatch.setattr(report_module, "make_report", lambda directory: [])
    result = cli.invoke(app, ["report", str(tmp_path / "runs-nothing")])
    assert result.exit_code == 0, result.output
    assert "no figures drawn" in result.output and "has no finished case" in result.output


def test_diverging_case_is_isolated_and_reported(tmp_path):
    spec = study_file(tmp_path, "diverge", [0.8, 1.0, 1.6, 1.2], jobs=2, isolation="subprocess")
    result = run_cli(spec, "run_diverging")
    assert result.exit_code == 1, result.output
    assert "1 failed case:" in result.output
    failed_line = next(line for line in result.output.splitlines() if "[diverged]" in line)
    assert "pressure_drop_ratio=1.6" in failed_line and "step 137" in failed_line
    directory = tmp_path / "runs-diverge"
    states = {}
    for case in case_dirs(directory):
        status = json.loads((case / "status.json").read_text())
        states[json.loads((case / "case.json").read_text())["parameters"]["pressure_drop_ratio"]] = status
    assert [states[r]["state"] for r in (0.8, 1.0, 1.2)] == ["done"] * 3
    failed = states[1.6]
    assert failed["state"] == "failed" and failed["error"]["kind"] == "diverged"
    assert "exceeds the limit 1" in failed["error"]["message"] and "SimulationDiverged" in failed["error"]["traceback_tail"]
    summary = read_table(directory / "tables" / "summary.parquet")
    row = summary[summary["pressure_drop_ratio"] == 1.6].iloc[0]
    assert row["status"] == "failed" and row["error_kind"] == "diverged" and "step 137" in row["error_message"]
    status = cli.invoke(app, ["status", str(directory)])
    assert status.exit_code == 1 and "3 done, 1 failed" in status.output
    # Without --retry-failed the failure is reported again but not rerun; with it, it is rerun.
    again = run_cli(spec, "run_diverging")
    assert again.exit_code == 1 and "nothing new to run" in again.output and "--retry-failed" in again.output
    retried = run_cli(spec, "run_diverging", "--retry-failed")
    assert retried.exit_code == 1 and "ran 1 case " in retried.output
    case = next(c for c in case_dirs(directory) if json.loads((c / "case.json").read_text())["parameters"]["pressure_drop_ratio"] == 1.6)
    assert json.loads((case / "status.json").read_text())["attempts"] == 2


def test_timeout_kills_the_case_process_and_retries(tmp_path):
    spec = study_file(tmp_path, "slow", [1.0], jobs=1, isolation="subprocess", timeout=1.0, retries=1)
    clock = time.monotonic()
    result = run_cli(spec, "run_sleeping")
    elapsed = time.monotonic() - clock
    assert result.exit_code == 1
    assert "[timeout]" in result.output
    assert elapsed < 60.0  # an attempt that was not killed would sleep 60 s: this proves the kill on any machine
    (case,) = case_dirs(tmp_path / "runs-slow")
    status = json.loads((case / "status.json").read_text())
    assert status["attempts"] == 2 and status["error"]["kind"] == "timeout"
    assert [entry["outcome"] for entry in status["history"]] == ["timeout", "timeout"]


def test_inline_timeout_is_enforced_through_the_progress_callback(tmp_path):
    spec = study_file(tmp_path, "inline", [1.0], jobs=1, isolation="inline", timeout=0.5)
    result = run_cli(spec, "run_sleeping")
    assert result.exit_code == 1 and "[timeout]" in result.output


def test_stale_running_status_is_rerun(tmp_path):
    spec = study_file(tmp_path, "stale", [1.0], jobs=1)
    assert run_cli(spec).exit_code == 0
    (case,) = case_dirs(tmp_path / "runs-stale")
    (case / "result.json").unlink()  # as if killed before the result was written
    status = json.loads((case / "status.json").read_text())
    (case / "status.json").write_text(json.dumps({**status, "state": "running"}))
    assert runner_module.case_state(case) == "pending"
    result = run_cli(spec)
    assert result.exit_code == 0 and "ran 1 case " in result.output
    assert markers(case, "done") == 2


def test_killed_study_resumes_without_losing_or_duplicating_cases(tmp_path):
    ratios = [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4]
    spec = study_file(tmp_path, "killed", ratios, jobs=2, isolation="subprocess")
    directory = tmp_path / "runs-killed"
    command = [sys.executable, "-m", "mics_study.cli", "run", str(spec), "--no-progress",
               "--solver", f"incipient_motion={fake_reference('run_slow')}"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            finished = list(directory.glob("cases/*/result.json")) if directory.exists() else []
            if len(finished) >= 3:
                break
            assert process.poll() is None, "the study finished before it could be killed"
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    time.sleep(1.0)  # orphaned case processes notice their dead parent (watchdog, 0.5 s)
    done_before = {path.parent.name for path in directory.glob("cases/*/result.json")}
    assert 3 <= len(done_before) < len(ratios)
    started_before = {case.name: markers(case, "start") for case in case_dirs(directory)}
    # A solver call that returned but whose result was not yet persisted when the study was killed
    # is not a finished case: it is (correctly) run again, so count those calls too.
    returned_before = {case.name: markers(case, "done") for case in case_dirs(directory)}

    resumed = run_cli(spec, "run_slow")
    assert resumed.exit_code == 0, resumed.output
    assert f"ran {len(ratios) - len(done_before)} cases" in resumed.output
    cases = case_dirs(directory)
    assert len(cases) == len(ratios)
    for case in cases:
        assert json.loads((case / "status.json").read_text())["state"] == "done"
        if case.name in done_before:  # finished cases were not run again
            assert markers(case, "start") == 1 and markers(case, "done") == 1, case.name
        else:  # unfinished cases ran exactly once more, to completion
            assert markers(case, "start") == started_before.get(case.name, 0) + 1, case.name
            assert markers(case, "done") == returned_before.get(case.name, 0) + 1, case.name
        assert (case / "result.json").exists()
    summary = read_table(directory / "tables" / "summary.parquet")
    assert len(summary) == len(ratios) and set(summary["status"]) == {"done"}
    assert sorted(summary["pressure_drop_ratio"]) == ratios


def test_kill_of_the_run_process_alone_stops_its_workers(tmp_path):
    """``kill -9`` of the ``run`` process only (a user's ``kill -9 PID``, not its whole process group): its joblib
    workers, re-parented, start no further case and stop the ones they were running, which stay pending."""
    from test_study_faults import case_processes, wait_until

    ratios = [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4]
    spec = study_file(tmp_path, "orphans", ratios, jobs=2, isolation="subprocess")
    directory = tmp_path / "runs-orphans"
    command = [sys.executable, "-m", "mics_study.cli", "run", str(spec), "--no-progress",
               "--solver", f"incipient_motion={fake_reference('run_sleeping')}"]  # each case sleeps 60 s
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        starts = lambda: sum(markers(case, "start") for case in case_dirs(directory)) if (directory / "cases").exists() else 0
        assert wait_until(lambda: starts() >= 2, 60, 0.05), "the cases did not start"
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        assert wait_until(lambda: not case_processes(directory), 10, 0.1), "case processes outlived their study run"
        started = starts()
        time.sleep(2.5)  # more than two owner checks (1 s) of any worker still alive
        assert starts() == started == 2, "a worker of the killed run started another case"
        assert not case_processes(directory)
        for case in case_dirs(directory):
            assert not (case / "result.json").exists()
            assert not list(case.glob(".*.tmp")), f"partial files left in {case.name}"
            status = json.loads((case / "status.json").read_text()) if (case / "status.json").exists() else {}
            assert status.get("state", "pending") == "pending", case.name
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)  # idle loky workers of the dead run


def test_inline_case_stops_when_its_study_run_dies(tmp_path, monkeypatch):
    """With ``isolation: inline`` the worker runs the solver itself; it checks at the progress calls that its run is
    alive and, once it is not, stops the case and leaves it pending with the attempt recorded as abandoned. A task
    whose run is already dead starts nothing."""
    from mics_study import execution
    from mics_study.sweep import expand_study
    from mics_study.spec import load_study

    spec = load_study(study_file(tmp_path, "inline-owner", [0.8], jobs=2)).spec
    (planned,) = expand_study(spec)
    directory = runner_module.prepare_case(tmp_path / "runs", planned)
    solver = f"{fake_reference('run_slow')}"
    dead = execution.run_case_task(str(directory), solver, isolation="inline", owner=os.getpid() + 10**6)
    assert dead.state == "abandoned" and markers(directory, "start") == 0
    checks = []
    monkeypatch.setattr(execution, "OWNER_POLL_SECONDS", 0.0)
    monkeypatch.setattr(execution, "owner_alive", lambda owner: checks.append(owner) or len(checks) < 3)
    outcome = execution.run_case_task(str(directory), solver, isolation="inline", owner=12345)
    assert outcome.state == "abandoned" and markers(directory, "start") == 1 and markers(directory, "done") == 0
    status = json.loads((directory / "status.json").read_text())
    assert status["state"] == "pending" and status["history"][-1]["outcome"] == "abandoned"
    assert runner_module.case_state(directory) == "pending" and not (directory / "result.json").exists()
    assert not list(directory.glob(".*.tmp"))


def test_dask_backend_gives_the_same_tables_as_loky(tmp_path):
    pytest.importorskip("dask.distributed")
    spec = study_file(tmp_path, "backends", [0.8, 1.0, 1.2], jobs=2)
    loky = run_cli(spec, "run", "--out", str(tmp_path / "loky"))
    assert loky.exit_code == 0, loky.output
    dask = run_cli(spec, "run", "--out", str(tmp_path / "dask"), "--backend", "dask")
    assert dask.exit_code == 0, dask.output
    volatile = ["elapsed_seconds"]
    for table in ("summary", "onset", "time_series"):
        left = read_table(tmp_path / "loky" / "tables" / f"{table}.parquet")
        right = read_table(tmp_path / "dask" / "tables" / f"{table}.parquet")
        left = left.drop(columns=[c for c in volatile if c in left]).sort_values(list(left.columns[:3])).reset_index(drop=True)
        right = right.drop(columns=[c for c in volatile if c in right]).sort_values(list(right.columns[:3])).reset_index(drop=True)
        pd.testing.assert_frame_equal(left, right)


def test_missing_dask_gives_a_clear_error(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name.startswith("dask"):
            raise ImportError("No module named 'dask'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    spec = study_file(tmp_path, "nodask", [1.0], jobs=1)
    result = run_cli(spec, "run", "--backend", "dask")
    assert result.exit_code == 2 and "pip install 'mics[dask]'" in result.output


@pytest.mark.slow
def test_quick_study_with_the_real_solver(tmp_path):
    """The shipped smoke study with the core solver (``pytest -m slow``; ~10 s on 2 cores)."""
    spec = Path(__file__).resolve().parent.parent / "studies" / "quick.yaml"
    result = cli.invoke(app, ["run", str(spec), "--no-progress", "--out", str(tmp_path / "quick")])
    assert result.exit_code == 0, result.output
    summary = read_table(tmp_path / "quick" / "tables" / "summary.parquet")
    assert len(summary) == 3 and set(summary["status"]) == {"done"}
    assert summary["steps"].min() > 1


def test_changed_base_value_is_reported_with_new_and_orphaned_cases(tmp_path):
    spec = study_file(tmp_path, "changed", [0.8, 1.0], jobs=1)
    assert run_cli(spec).exit_code == 0
    old_cases = {case.name for case in case_dirs(tmp_path / "runs-changed")}
    spec.write_text(spec.read_text().replace("forcing_steps: 400", "forcing_steps: 500"))
    plan = cli.invoke(app, ["plan", str(spec)])
    result = run_cli(spec)
    assert result.exit_code == 0, result.output
    for output in (plan.stderr, result.stderr):
        assert "case.forcing_steps 400 → 500" in output
        assert "2 of 2 cases are new and will be computed" in output
        assert "2 finished cases of the previous plan are no longer in this study (orphaned" in output
        assert all(case_id in output for case_id in old_cases)
    assert "ran 2 cases" in result.stdout
    again = run_cli(spec)
    assert again.exit_code == 0 and "orphaned" not in again.stderr and "nothing new to run" in again.stdout


def test_a_case_finished_under_an_earlier_plan_is_called_reused_not_new(tmp_path):
    """A swept value changed and changed back: its case is finished in cases/ and is not computed again, so the
    change report must not call it new."""
    spec = study_file(tmp_path, "back", [0.8, 1.0], jobs=1)
    assert run_cli(spec).exit_code == 0
    original = spec.read_text()
    spec.write_text(original.replace("[0.8, 1.0]", "[0.8, 1.2]"))
    assert run_cli(spec).exit_code == 0
    spec.write_text(original)
    back = run_cli(spec)
    assert back.exit_code == 0, back.output
    assert "0 of 2 cases are new and will be computed; finished under an earlier plan and reused: 1" in back.stderr
    assert "nothing new to run" in back.stdout


def test_ctrl_c_tabulates_the_cases_that_finished(tmp_path, monkeypatch):
    """Interrupted after the first of two cases: that case is in the tables at once, not only after a resume."""
    from mics_study import backends

    real = backends.run_case_task
    calls = []

    def interrupt_the_second(*arguments, **keywords):
        calls.append(arguments[0])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*arguments, **keywords)

    monkeypatch.setattr(backends, "run_case_task", interrupt_the_second)
    spec = study_file(tmp_path, "halfway", [0.8, 1.0], jobs=1)
    result = run_cli(spec)
    assert result.exit_code == 130 and "interrupted: finished cases are kept (and in the tables)" in result.output
    summary = read_table(tmp_path / "runs-halfway" / "tables" / "summary.parquet")
    assert sorted(summary["status"]) == ["done", "pending"]


def test_an_attempt_whose_process_died_is_recorded_as_interrupted(tmp_path):
    """A kill leaves status.json at 'running' with no history entry for that attempt; the resume records it."""
    spec = study_file(tmp_path, "died", [1.0], jobs=1)
    assert run_cli(spec).exit_code == 0
    (case,) = case_dirs(tmp_path / "runs-died")
    (case / "result.json").unlink()
    (case / "status.json").write_text(json.dumps({"case_id": case.name, "state": "running", "attempts": 1,
                                                  "started": "2026-01-01T00:00:00Z", "history": []}))
    assert run_cli(spec).exit_code == 0
    status = json.loads((case / "status.json").read_text())
    assert status["attempts"] == 2 and status["state"] == "done"
    assert [entry["outcome"] for entry in status["history"]] == ["interrupted", "done"]
    assert status["history"][0]["attempt"] == 1 and status["history"][0]["started"] == "2026-01-01T00:00:00Z"


def test_status_names_a_running_cases_worker_and_case_process(tmp_path):
    from mics_study.files import CaseFiles, case_lock

    spec = study_file(tmp_path, "busy", [1.0], jobs=1)
    assert run_cli(spec).exit_code == 0
    (case,) = case_dirs(tmp_path / "runs-busy")
    (case / "result.json").unlink()
    (case / "progress.json").unlink()
    (case / "status.json").write_text(json.dumps({"case_id": case.name, "state": "running", "attempts": 1,
                                                  "host": "node7", "pid": 111, "case_pid": 222, "history": []}))
    with case_lock(CaseFiles(case).lock) as descriptor:
        assert descriptor is not None
        starting = cli.invoke(app, ["status", str(tmp_path / "runs-busy")])
        (case / "progress.json").write_text(json.dumps({"phase": "forcing", "step": 40, "total": 400}))
        stepping = cli.invoke(app, ["status", str(tmp_path / "runs-busy")])
    assert f"running {case.name} on node7 (worker pid 111, case process pid 222), starting" in starting.output
    assert "(worker pid 111, case process pid 222), forcing step 40/400" in stepping.output


def test_a_case_failed_under_an_earlier_plan_is_not_called_new(tmp_path):
    spec = study_file(tmp_path, "failedback", [1.0, 1.6], jobs=1)
    assert run_cli(spec, "run_diverging").exit_code == 1
    original = spec.read_text()
    spec.write_text(original.replace("[1.0, 1.6]", "[1.0]"))
    assert run_cli(spec, "run_diverging").exit_code == 0
    spec.write_text(original)
    back = run_cli(spec, "run_diverging")
    expected = ("0 of 2 cases are new and will be computed; failed under an earlier plan (run again only with "
                "--retry-failed): 1")
    assert expected in back.stderr, back.stderr
