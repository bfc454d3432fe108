"""Study orchestration: plan a study's cases, run the ones not done yet, rebuild the tables.

The pieces it orchestrates live in their own modules (re-exported here for callers of the old names):
:mod:`mics_study.files` (the case store: layout of a study directory, atomic files, case states and
locks), :mod:`mics_study.execution` (one case: the solver call through its case-type entry, subprocess
isolation, timeouts, retries) and :mod:`mics_study.backends` (joblib/loky and dask.distributed).

``python -m mics_study.case_process DIRECTORY --solver REF`` is the case process the worker starts
(:mod:`mics_study.case_process`; ``python -m mics_study.runner`` still runs one, for old command lines).

A ``running`` status left by a killed process is treated as not done: on the next ``run`` the case
runs again. A resumed run cannot start a second solver while an orphaned case process still holds the
case's lock. ``--retry-failed`` runs failed cases again on a later ``run``.
"""

from __future__ import annotations

import contextlib
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping

from . import tables as tables_module
from . import threshold as threshold_module
from .backends import BACKENDS, BackendUnavailable, Task, dispatch, _dispatch_dask, _dispatch_loky  # noqa: F401 - re-exported
from .execution import (  # noqa: F401 - re-exported
    FAILURE_KINDS,
    PARENT_GONE_EXIT_CODE,
    PROGRESS_WRITE_INTERVAL,
    RETRIABLE_KINDS,
    SOLVER_REGISTRY,
    TRACEBACK_TAIL_LINES,
    CaseOutcome,
    CaseTimeout,
    case_process_main,
    classify_exception,
    code_version,
    error_document,
    execute_case,
    library_versions,
    resolve_solver,
    run_case_task,
    solver_reference,
    _case_process_main,
)
from .files import (  # noqa: F401 - re-exported
    CASES_DIRECTORY,
    CaseFiles,
    atomic_write_bytes,
    atomic_write_json,
    case_directory,
    case_lock,
    case_state,
    has_result,
    load_time_series,
    now_iso,
    read_case_record,
    read_json,
    read_status,
    remove_temporary_files,
    save_time_series,
    set_aside_corrupt,
)
from .models import count_of
from .sweep import expand_study, make_case, swept_paths


@dataclass
class RunReport:
    """Outcome of running a list of cases."""

    total: int
    already_done: list[str] = field(default_factory=list)
    ran: list[CaseOutcome] = field(default_factory=list)
    skipped_failed: list[str] = field(default_factory=list)
    busy: list[str] = field(default_factory=list)
    elapsed_seconds: float = 0.0

    @property
    def failures(self) -> list[CaseOutcome]:
        return [outcome for outcome in self.ran if outcome.state == "failed"]

    @property
    def nothing_to_run(self) -> bool:
        return not self.ran and not self.busy


def prepare_case(study_directory: Path, planned) -> Path:
    """Create the case directory with case.json (and a pending status) if missing; returns it."""
    directory = case_directory(study_directory, planned.case_id)
    files = CaseFiles(directory)
    directory.mkdir(parents=True, exist_ok=True)
    if isinstance(read_json(files.case), dict) and isinstance(read_json(files.status), dict):
        return directory
    with case_lock(files.lock) as lock_descriptor:
        if lock_descriptor is None:  # another process runs the case and keeps its files
            return directory
        if not isinstance(read_json(files.case), dict):
            atomic_write_json(files.case, planned.document())
        if not isinstance(read_json(files.status), dict):
            saved = set_aside_corrupt(files.status)
            atomic_write_json(files.status, {"case_id": planned.case_id, "state": "pending", "attempts": 0, "history": [],
                                             **({"corrupt_status_saved_as": saved} if saved else {})})
    return directory



def run_cases(study_directory: Path, planned_cases: Iterable, *, jobs: int = 2, backend: str = "loky",
              scheduler: str | None = None, timeout: float | None = None, retries: int = 0,
              isolation: str = "subprocess", retry_failed: bool = False, solvers: Mapping[str, str] | None = None,
              show_progress: bool = False, description: str = "cases") -> RunReport:
    """Run every case that is not done yet (failed ones too with ``retry_failed``)."""
    clock = time.monotonic()
    planned_cases = list(planned_cases)
    report = RunReport(total=len(planned_cases))
    tasks: list[Task] = []
    for planned in planned_cases:
        directory = prepare_case(Path(study_directory), planned)
        state = case_state(directory)
        if state == "done":
            report.already_done.append(planned.case_id)
            if read_status(CaseFiles(directory)).get("state") != "done" or any(directory.glob(".*.tmp")):
                _mark_recovered(CaseFiles(directory))
        elif state == "failed" and not retry_failed:
            report.skipped_failed.append(planned.case_id)
        elif state == "running":
            report.busy.append(planned.case_id)
        else:
            tasks.append((str(directory), solver_reference(planned.case_type, solvers), timeout, retries, isolation))
    if tasks:
        outcomes = dispatch(tasks, backend, jobs, scheduler)
        with _progress_bar(len(tasks), description, show_progress) as advance:
            for outcome in outcomes:
                if outcome.state == "running":
                    report.busy.append(outcome.case_id)
                elif outcome.state == "skipped":
                    report.already_done.append(outcome.case_id)
                elif outcome.state == "abandoned":  # only a dead run's workers abandon a case: not while we listen
                    report.busy.append(outcome.case_id)
                else:
                    report.ran.append(outcome)
                advance(outcome)
    report.elapsed_seconds = time.monotonic() - clock
    return report


def _mark_recovered(files: CaseFiles) -> None:
    """A done case (result.json exists) whose status was not updated, or with temporary files left by a
    kill: record it as done and remove the leftovers (under the case lock)."""
    with case_lock(files.lock) as lock_descriptor:
        if lock_descriptor is None:
            return
        remove_temporary_files(files.directory)
        status = read_status(files)
        if status.get("state") != "done":
            status.update({"state": "done", "error": None, "recovered": True})
            atomic_write_json(files.status, status)


@contextlib.contextmanager
def _progress_bar(total: int, description: str, enabled: bool) -> Iterator[Callable[[CaseOutcome], None]]:
    if not enabled:
        yield lambda outcome: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = Console(stderr=True)
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[failed]} failed"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(description, total=total, failed=0)
        failed = [0]

        def advance(outcome: CaseOutcome) -> None:
            if outcome.state == "failed":
                failed[0] += 1
            progress.update(task, advance=1, failed=failed[0])

        yield advance


# ----------------------------------------------------------------------------------------------
# Whole studies
# ----------------------------------------------------------------------------------------------


@dataclass
class CaseFailure:
    case_id: str
    kind: str | None
    message: str | None
    parameters: dict[str, Any]


@dataclass
class StudyRunReport:
    """What ``run_study`` did: counts, failures, tables written and (threshold search) bracket lines."""

    name: str
    directory: Path
    total: int = 0
    already_done: int = 0
    ran: int = 0
    succeeded: int = 0
    busy: list[str] = field(default_factory=list)
    failures: list[CaseFailure] = field(default_factory=list)
    retried_none: list[str] = field(default_factory=list)
    elapsed_seconds: float = 0.0
    tables: dict[str, list[Path]] = field(default_factory=dict)
    tables_error: str | None = None
    tables_rebuilt_stale: bool = False
    warnings: list[str] = field(default_factory=list)
    search_lines: list[str] = field(default_factory=list)

    @property
    def nothing_new(self) -> bool:
        return self.ran == 0 and not self.busy

    @property
    def exit_code(self) -> int:
        return 1 if (self.failures or self.busy or self.tables_error) else 0


def _study_document(spec, source: str | None) -> dict[str, Any]:
    return {**spec.model_dump(mode="json"), "source": source, "written": now_iso()}


def _write_plan(directory: Path, spec, planned: list, swept: list[str]) -> None:
    atomic_write_json(directory / "plan.json", {
        "study": spec.name, "study_type": spec.study_type, "case_type": spec.case_type, "swept": swept,
        "cases": [{"case_id": case.case_id, "parameters": case.parameters} for case in planned]})


def _execution(spec, jobs: int | None, backend: str | None, scheduler: str | None) -> dict[str, Any]:
    execution = spec.execution
    return {"jobs": jobs or execution.jobs, "backend": backend or execution.backend,
            "scheduler": scheduler if scheduler is not None else execution.scheduler,
            "timeout": execution.timeout, "retries": execution.retries, "isolation": execution.isolation}


def run_study(spec, *, directory: Path | None = None, source: str | None = None, jobs: int | None = None,
              backend: str | None = None, scheduler: str | None = None, retry_failed: bool = False,
              solvers: Mapping[str, str] | None = None, show_progress: bool = False,
              take_over: bool = False) -> StudyRunReport:
    """Run (or resume) a validated study into its directory and rebuild its tables.

    Finished cases are never recomputed; failed ones only with ``retry_failed``. A directory that holds another study
    (a different name, case type or study type in its study.json) is refused unless ``take_over``
    (:func:`check_directory_owner`).
    """
    directory = Path(directory) if directory is not None else spec.output_directory()
    check_output_directory(directory)
    if not take_over:
        check_directory_owner(directory, spec)
    report_changes = [] if spec.study_type == "threshold_search" else plan_changes(directory, spec, expand_study(spec))
    atomic_write_json(directory / "study.json", _study_document(spec, source))
    settings = _execution(spec, jobs, backend, scheduler)
    report = StudyRunReport(spec.name, directory)
    report.warnings += report_changes
    clock = time.monotonic()
    all_cases: dict[str, Any] = {}

    def execute(planned: list, label: str) -> RunReport:
        for case in planned:
            all_cases.setdefault(case.case_id, case)
        result = run_cases(directory, planned, retry_failed=retry_failed, solvers=solvers, show_progress=show_progress,
                           description=label, **settings)
        report.total = len(all_cases)
        report.already_done += len(result.already_done)
        report.ran += len(result.ran)
        report.succeeded += sum(case_state(case_directory(directory, outcome.case_id)) == "done" for outcome in result.ran)
        report.busy += result.busy
        return result

    try:
        if spec.study_type == "threshold_search":
            swept = swept_paths(spec) + [spec.search.parameter]

            def execute_round(planned: list) -> dict[str, tuple[str, Any]]:
                _write_plan(directory, spec, list({**all_cases, **{c.case_id: c for c in planned}}.values()), swept)
                execute(planned, f"{spec.name} ({spec.search.method} search)")
                outcomes = {}
                for case in planned:
                    files = CaseFiles(case_directory(directory, case.case_id))
                    error = (read_json(files.status) or {}).get("error") or {}
                    reason = f"{error.get('kind')}: {str(error.get('message', ''))[:200]}" if error else None
                    outcomes[case.case_id] = (case_state(files.directory), read_json(files.result), reason)
                return outcomes

            def on_round(groups: list, planned: list) -> None:
                atomic_write_json(threshold_module.search_path(directory), threshold_module.search_document(spec, groups))

            groups = threshold_module.run_threshold_search(spec, execute_round, on_round)
            atomic_write_json(threshold_module.search_path(directory), threshold_module.search_document(spec, groups))
            report.search_lines = threshold_module.describe(groups)
            planned_all = list(all_cases.values())
        else:
            swept = swept_paths(spec)
            planned_all = expand_study(spec)
            _write_plan(directory, spec, planned_all, swept)
            execute(planned_all, spec.name)
    except KeyboardInterrupt as interrupt:  # the finished cases are kept: tabulate them before leaving (atomic writes)
        interrupt.tables_rebuilt = False
        if (directory / "plan.json").exists():
            with contextlib.suppress(Exception):
                tables_module.build_tables(directory, [])
                interrupt.tables_rebuilt = True
        raise
    _write_plan(directory, spec, planned_all, swept)

    for case in planned_all:
        files = CaseFiles(case_directory(directory, case.case_id))
        if case_state(files.directory) == "failed":
            error = (read_status(files)).get("error") or {}
            report.failures.append(CaseFailure(case.case_id, error.get("kind"), error.get("message"), case.parameters))
    stale = not tables_module.tables_up_to_date(directory)
    if report.ran or stale:
        report.tables_rebuilt_stale = stale and not report.ran
        try:
            report.tables = tables_module.build_tables(directory, report.warnings)
        except Exception as error:  # noqa: BLE001 - reported, the cases are safe
            report.tables_error = f"{type(error).__name__}: {error}"
    report.elapsed_seconds = time.monotonic() - clock
    return report


class OutputDirectoryError(RuntimeError):
    """The study directory cannot be created or written (a file, read-only, name too long …)."""


def check_output_directory(directory: Path) -> None:
    """Create the study directory if needed and check it can be written; raises OutputDirectoryError (one line)."""
    directory = Path(directory)
    try:
        if directory.exists() and not directory.is_dir():
            raise OutputDirectoryError(f"{directory} exists and is not a directory; choose another --out")
        directory.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=directory, prefix=".write-check.", delete=True)
        probe.close()
    except OSError as error:
        raise OutputDirectoryError(f"cannot write to the study directory {directory}: {error.strerror or error}") from None


def check_directory_owner(directory: Path, spec) -> None:
    """Raise OutputDirectoryError if ``directory`` holds a study other than ``spec``: its study.json names another
    study, case type or study type. Running there would plan the new study's cases and drop the old one's tables
    (its finished cases stay on disk, orphaned); ``run --take-over`` takes the directory over knowingly."""
    previous = read_json(Path(directory) / "study.json")
    if not isinstance(previous, dict):
        return
    differences = [f"{key} {previous.get(key)!r}, not {getattr(spec, key)!r}" for key in ("name", "case_type", "study_type")
                   if key in previous and previous.get(key) != getattr(spec, key)]
    if differences:
        raise OutputDirectoryError(
            f"{directory} holds another study ({'; '.join(differences)}): running '{spec.name}' there would replace "
            "its plan and tables. Choose another --out, or pass --take-over to take the directory over")


def _flat(values: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(values, dict):
        return {prefix.rstrip("."): values} if prefix else {}
    flat: dict[str, Any] = {}
    for key, value in values.items():
        flat.update(_flat(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}": value})
    return flat


def plan_changes(directory: Path, spec, planned: list) -> list[str]:
    """Lines describing how ``planned`` differs from the plan already in ``directory``.

    Names the base values that changed (case.<key> old → new), how many cases are new (computed) and
    which finished cases of the previous plan are no longer part of the study (orphaned: kept in
    cases/, but left out of plan, status and tables). Empty if nothing changed or there is no plan.
    """
    directory = Path(directory)
    previous = read_json(directory / "plan.json")
    if not isinstance(previous, dict) or not isinstance(previous.get("cases"), list):
        return []
    old_ids = [entry.get("case_id") for entry in previous["cases"] if isinstance(entry, dict)]
    new_ids = {case.case_id for case in planned}
    previous_ids = set(old_ids)
    added = [case.case_id for case in planned if case.case_id not in previous_ids]
    states = {case_id: case_state(case_directory(directory, case_id)) for case_id in added}
    reused = [case_id for case_id in added if states[case_id] == "done"]
    failed = [case_id for case_id in added if states[case_id] == "failed"]
    new = [case_id for case_id in added if states[case_id] not in ("done", "failed")]
    orphaned = [case_id for case_id in old_ids if isinstance(case_id, str) and case_id not in new_ids
                and case_directory(directory, case_id).exists() and case_state(case_directory(directory, case_id)) == "done"]
    if not added and not orphaned:
        return []
    lines = []
    old_study = read_json(directory / "study.json")
    if isinstance(old_study, dict):
        old_case = old_study.get("case") or {}
        try:  # fields added since the last run then read as their defaults, not as a change
            old_case = type(spec.case).model_validate(old_case).model_dump(mode="json")
        except (ValueError, TypeError):  # an older schema: compare the raw values
            pass
        before, after = _flat(old_case), _flat(spec.case.model_dump(mode="json"))
        changed = [f"case.{key} {before.get(key)!r} → {after.get(key)!r}" for key in sorted(set(before) | set(after))
                   if before.get(key) != after.get(key)]
        if changed:
            lines.append("the base case changed since the last run: " + "; ".join(changed[:10]) + (" …" if len(changed) > 10 else ""))
    lines.append(f"{len(new)} of {count_of(len(planned), 'case')} {'is' if len(new) == 1 else 'are'} new and will be computed"
                 + (f"; finished under an earlier plan and reused: {len(reused)}" if reused else "")
                 + (f"; failed under an earlier plan (run again only with --retry-failed): {len(failed)}" if failed else ""))
    if orphaned:
        shown = ", ".join(orphaned[:5]) + (" …" if len(orphaned) > 5 else "")
        lines.append(f"{len(orphaned)} finished cases of the previous plan are no longer in this study (orphaned: kept in "
                     f"{directory / CASES_DIRECTORY}, left out of plan, status and tables): {shown}")
    return lines


def plan_study(spec, directory: Path | None = None) -> list[dict[str, Any]]:
    """Cases of a sweep study with their current state in ``directory`` (done | failed | pending | running).

    For a threshold search: the runs recorded so far (the next midpoints depend on their results).
    """
    directory = Path(directory) if directory is not None else spec.output_directory()
    if spec.study_type == "threshold_search":
        planned = []
        document = read_json(threshold_module.search_path(directory)) or {}
        for group in document.get("groups", []):
            parameter = group.get("parameter", "pressure_drop_ratio")
            for run in group.get("runs", []):
                planned.append(make_case(spec.case, spec.case_type, {**group["group"], parameter: run.get("value", run.get(parameter))}))
        if not planned:
            for group in threshold_module.initial_groups(spec):
                for ratio in group.pending_ratios():
                    planned.append(make_case(spec.case, spec.case_type, {**group.group, group.parameter: ratio}))
    else:
        planned = expand_study(spec)
    rows = []
    for case in planned:
        case_dir = case_directory(directory, case.case_id)
        rows.append({"case_id": case.case_id, "parameters": case.parameters, "state": case_state(case_dir) if case_dir.exists() else "pending"})
    return rows


def study_status(directory: Path) -> dict[str, Any]:
    """Counts by state and the failed cases of a study directory (from plan.json)."""
    directory = Path(directory)
    plan = read_json(directory / "plan.json")
    if not isinstance(plan, dict):
        raise FileNotFoundError(f"{directory} is not a study directory (no plan.json)")
    counts = {"done": 0, "failed": 0, "pending": 0, "running": 0}
    failures = []
    running = []
    for entry in plan.get("cases", []):
        case_dir = case_directory(directory, entry["case_id"])
        state = case_state(case_dir) if case_dir.exists() else "pending"
        counts[state] = counts.get(state, 0) + 1
        status = read_status(CaseFiles(case_dir))
        if state == "failed":
            error = status.get("error") or {}
            failures.append({"case_id": entry["case_id"], "parameters": entry.get("parameters", {}), "kind": error.get("kind"),
                             "message": error.get("message"), "attempts": status.get("attempts")})
        elif state == "running":
            progress = read_json(CaseFiles(case_dir).progress) or {}
            running.append({"case_id": entry["case_id"], "host": status.get("host"), "pid": status.get("pid"),
                            "case_pid": status.get("case_pid"), "phase": progress.get("phase"),
                            "step": progress.get("step"), "total": progress.get("total")})
    return {"study": plan.get("study"), "study_type": plan.get("study_type"), "total": len(plan.get("cases", [])),
            "counts": counts, "failures": failures, "running": running,
            "search": read_json(directory / "search.json")}

if __name__ == "__main__":
    from .case_process import main as _case_process

    sys.exit(_case_process())
