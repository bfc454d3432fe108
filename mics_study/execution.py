"""Execution of one case: the solver call (in the case process, or inline), attempts, timeouts, retries.

**Solver lookup.** Each case type's entry in :mod:`mics_study.registry` names its solver as an import
reference ``module:function`` (or ``/path/to/file.py:function``), resolved lazily in the process that
runs the case; callers can override it per run (tests inject a fake solver this way). The entry calls
it (``CaseType.run``) with the one progress contract ``progress(phase, step, total)`` and turns the
result into result.json fields and a time series (``CaseType.record``). A solver raises
``SimulationDiverged`` (a RuntimeError) when a run blows up.

**Timeouts [choice].** With ``isolation: subprocess`` (default) each attempt runs in its own Python
process (``python -m mics_study.case_process``), started by the worker; the worker waits at most
``timeout`` seconds, then kills the process group. This works whatever the solver is doing (even
inside a numba kernel) and also isolates crashes. The child exits if its parent worker dies: the
worker's pid is passed on the command line and checked at once and every 0.2 s (also a worker that
died during the child's start-up is noticed), plus the Linux parent-death signal. The child runs
as ``python -P``: the working directory is not on its import path. A case whose result.json was
written before the timeout kill counts as done; ``.*.tmp`` leftovers of a killed attempt are removed.
With ``isolation: inline`` the case runs in the worker and the timeout is checked at every progress
callback of the solver (cooperative, cheaper start-up, for debugging).

**Retries.** ``retries`` extra attempts are made after a timeout or a crash of the case process.
A solver exception (e.g. divergence) is deterministic and is not retried.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from . import registry
from .parent_watch import PARENT_GONE_EXIT_CODE, parent_watchdog  # noqa: F401 - re-exported
from .provenance import code_commit, code_version, library_versions  # noqa: F401 - re-exported
from .files import (CaseFiles, atomic_write_json, case_lock, case_state, fcntl, has_result, now_iso, read_json, read_status,
                    remove_temporary_files, save_time_series)

SOLVER_REGISTRY: dict[str, str] = {name: entry.solver for name, entry in registry.CASE_TYPES.items()}
"""Case type → import reference of the single-run function (resolved lazily; from :mod:`mics_study.registry`)."""

FAILURE_KINDS = ("diverged", "settling_failed", "not_steady", "error", "timeout", "crashed")
RETRIABLE_KINDS = ("timeout", "crashed")
TRACEBACK_TAIL_LINES = 25
PROGRESS_WRITE_INTERVAL = 2.0  # s between progress.json updates of a running case

CASE_PROCESS_MODULE = "mics_study.case_process"
"""Module run as ``python -P -m`` for a case process: it arms the parent watch before anything heavy is imported,
then calls :func:`case_process_main`."""


# ----------------------------------------------------------------------------------------------
# Solver lookup and versions
# ----------------------------------------------------------------------------------------------


def resolve_solver(reference: str) -> Callable[..., Any]:
    """Import ``module:function`` or ``/path/file.py:function`` and return the function."""
    target, separator, attribute = reference.rpartition(":")
    if not separator or not target or not attribute:
        raise ValueError(f"solver reference {reference!r} must look like 'module:function' or 'file.py:function'")
    if target.endswith(".py"):
        path = Path(target).resolve()
        name = "mics_study_solver_" + str(abs(hash(str(path))))
        module = sys.modules.get(name)
        if module is None:
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None:
                raise ImportError(f"cannot load solver file {path}")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            spec.loader.exec_module(module)
    else:
        module = importlib.import_module(target)
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise ImportError(f"{target} has no function {attribute!r} (solver reference {reference!r}); "
                          "the core's single-run function may not exist yet") from None


def solver_reference(case_type: str, solvers: Mapping[str, str] | None = None) -> str:
    table = {**SOLVER_REGISTRY, **(solvers or {})}
    try:
        return table[case_type]
    except KeyError:
        raise ValueError(f"no solver registered for case type {case_type!r}; known: {sorted(table)}") from None


# ----------------------------------------------------------------------------------------------
# Executing one case (in the case process, or inline)
# ----------------------------------------------------------------------------------------------


class CaseTimeout(RuntimeError):
    """The case exceeded its wall-clock limit (raised from the progress callback, inline mode)."""


def classify_exception(error: BaseException) -> str:
    if isinstance(error, CaseTimeout):
        return "timeout"
    names = {cls.__name__ for cls in type(error).__mro__}
    if "SettlingFailed" in names:
        return "settling_failed"
    if "SteadinessNotReached" in names:
        return "not_steady"
    if "SimulationDiverged" in names:
        return "diverged"
    return "error"


def error_document(error: BaseException) -> dict[str, Any]:
    lines = traceback.format_exception(type(error), error, error.__traceback__)
    tail = "".join(lines).splitlines()[-TRACEBACK_TAIL_LINES:]
    return {"kind": classify_exception(error), "type": type(error).__name__, "message": str(error), "traceback_tail": "\n".join(tail)}


def execute_case(directory: Path, reference: str, deadline: float | None = None,
                 owner: int | None = None) -> dict[str, Any]:
    """Run the solver for the case in ``directory`` and write time_series.npz, then result.json.

    ``deadline`` (time.monotonic() value) is checked at every progress callback, and so (at most every
    :data:`OWNER_POLL_SECONDS`) is that the study run ``owner`` is alive (:func:`owner_alive`; :class:`OwnerGone`
    otherwise). Raises whatever the solver raises.
    """
    from .sweep import planned_from_document

    files = CaseFiles(Path(directory))
    document = read_json(files.case)
    if not isinstance(document, dict):
        raise RuntimeError(f"{files.case} is missing or unreadable")
    planned = planned_from_document(document)
    core_case = planned.case.to_core()
    solver = resolve_solver(reference)
    last_write = [0.0]
    started = time.monotonic()
    last_owner_check = [started]

    def progress(*arguments: Any) -> None:
        """The uniform contract ``progress(phase, step, total)`` (``progress(step, total)`` accepted too)."""
        step, total = arguments[-2], arguments[-1]
        phase = arguments[0] if len(arguments) > 2 else None
        now = time.monotonic()
        if deadline is not None and now > deadline:
            raise CaseTimeout(f"case exceeded its time limit at step {step} of {total}")
        if owner is not None and now - last_owner_check[0] >= OWNER_POLL_SECONDS:
            last_owner_check[0] = now
            if not owner_alive(owner):
                raise OwnerGone()
        if now - last_write[0] >= PROGRESS_WRITE_INTERVAL:
            last_write[0] = now
            with contextlib.suppress(OSError):
                atomic_write_json(files.progress, {"phase": phase, "step": int(step), "total": int(total), "elapsed_seconds": now - started})

    version, commit, versions = code_version(), code_commit(), library_versions()  # before the solver: keeps the persist window short
    entry = registry.case_type(planned.case_type)
    result = entry.run(solver, core_case, files.hdf5, progress)
    elapsed = time.monotonic() - started
    fields, series = entry.record(result, planned.case)
    document = {"case_id": planned.case_id, "case_type": planned.case_type, **fields}
    save_time_series(files.time_series, series)
    steps = int(len(next(iter(series.values())))) if series else 0
    output_path = getattr(result, "output_path", None)
    document.update({
        "output_path": Path(output_path).name if output_path else None,
        "time_series_file": files.time_series.name,
        "steps": steps,
        "elapsed_seconds": elapsed,
        "solver": reference,
        "code_version": version,
        "code_commit": commit,
        "library_versions": versions,
        "finished": now_iso(),
    })
    atomic_write_json(files.result, document)
    return document


def _hold_inherited_lock(descriptor: int | None) -> None:
    """Check that the case lock inherited from the worker is really held (same open file description)."""
    if descriptor is None or fcntl is None or descriptor < 0:
        return
    fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)  # no-op on the shared description; raises if not ours


def case_process_main(argv: list[str] | None = None, watch_parent: bool = True) -> int:
    """Run one case directory (the case process). ``watch_parent=False`` when the caller
    (:mod:`mics_study.case_process`) has armed the parent watch already."""
    parser = argparse.ArgumentParser(prog="python -m mics_study.case_process", description="Run one case directory (internal).")
    parser.add_argument("directory", type=Path)
    parser.add_argument("--solver", required=True)
    parser.add_argument("--parent-pid", type=int, default=None)
    parser.add_argument("--lock-fd", type=int, default=None)
    parser.add_argument("--death-signal", action="store_true")
    arguments = parser.parse_args(argv)
    if watch_parent:
        parent_watchdog(arguments.parent_pid, death_signal=arguments.death_signal)
    _hold_inherited_lock(arguments.lock_fd)
    files = CaseFiles(arguments.directory)
    print(f"[{now_iso()}] case {files.directory.name}: solver {arguments.solver}, pid {os.getpid()}", flush=True)
    try:
        document = execute_case(files.directory, arguments.solver)
    except BaseException as error:  # noqa: BLE001 - every failure is recorded
        details = error_document(error)
        with contextlib.suppress(Exception):
            atomic_write_json(files.error, details)
        print(details["traceback_tail"], file=sys.stderr, flush=True)
        return 3
    print(f"[{now_iso()}] done in {document['elapsed_seconds']:.3f} s, {document['steps']} time-series rows", flush=True)
    return 0


# ----------------------------------------------------------------------------------------------
# One case, with status bookkeeping (runs in a worker)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CaseOutcome:
    """What a worker reports back for one case."""

    case_id: str
    state: str  # done | failed | running (held by another process) | skipped (already done) | abandoned (its run died)
    attempts: int = 0
    elapsed_seconds: float = 0.0
    error_kind: str | None = None
    error_message: str | None = None


def _log(files: CaseFiles, text: str) -> None:
    with open(files.log, "a", encoding="utf-8") as stream:
        stream.write(f"[{now_iso()}] {text}\n")


def _tail(path: Path, lines: int = TRACEBACK_TAIL_LINES) -> str:
    try:
        return "\n".join(path.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def _case_command(files: CaseFiles, reference: str, lock_descriptor: int | None) -> list[str]:
    """The case process's command line: ``-P`` keeps the working directory off ``sys.path`` (a
    ``h5py.py`` next to where ``run`` was started must not be imported by the case)."""
    command = [sys.executable, "-P", "-m", CASE_PROCESS_MODULE, str(files.directory), "--solver", reference,
               "--parent-pid", str(os.getpid())]
    if lock_descriptor is not None and lock_descriptor >= 0:
        command += ["--lock-fd", str(lock_descriptor)]
    if threading.current_thread() is threading.main_thread():  # dask runs tasks in threads that may exit
        command.append("--death-signal")
    return command


def _case_environment() -> dict[str, str]:
    """The worker's environment with mics first on PYTHONPATH, without empty (= working directory) entries."""
    package_root = str(Path(__file__).resolve().parent.parent)
    environment = dict(os.environ)
    inherited = [entry for entry in environment.get("PYTHONPATH", "").split(os.pathsep) if entry and entry != "."]
    environment["PYTHONPATH"] = os.pathsep.join([package_root, *inherited])
    environment["PYTHONSAFEPATH"] = "1"
    return environment


OWNER_POLL_SECONDS = 1.0
"""How often a worker checks, while its case runs, that the study run which dispatched it is still alive [s]."""


class OwnerGone(Exception):
    """The study run that dispatched this worker's task has died; the task stops and leaves its case pending."""


def owner_alive(owner: int | None) -> bool:
    """Whether the study run (process id ``owner``) that dispatched this task is alive.

    A joblib/loky worker is a child of the run; when the run dies (``kill -9``) the worker is re-parented, so its
    parent's process id changes (this holds also while the dead run is a zombie). None (a dask task, which may run on
    another machine) and the run's own process: always alive."""
    return owner is None or owner == os.getpid() or os.getppid() == owner


def _attempt_subprocess(files: CaseFiles, reference: str, timeout: float | None, status: dict,
                        lock_descriptor: int | None = None, owner: int | None = None) -> dict | None:
    """One attempt in a child process; returns an error document or None on success.

    A case whose process wrote its result but was killed at the timeout (or crashed after) counts as
    done: the result is complete (result.json is written last, atomically). Raises :class:`OwnerGone`, after
    killing the case process and removing its partial files, when the study run ``owner`` dies meanwhile
    (:func:`owner_alive`, checked every :data:`OWNER_POLL_SECONDS`).
    """
    with contextlib.suppress(FileNotFoundError):
        files.error.unlink()
    pass_fds = (lock_descriptor,) if lock_descriptor is not None and lock_descriptor >= 0 else ()
    with open(files.log, "ab") as log:
        process = subprocess.Popen(_case_command(files, reference, lock_descriptor),
                                   stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                   start_new_session=True, env=_case_environment(), pass_fds=pass_fds)
        status["case_pid"] = process.pid
        atomic_write_json(files.status, status)
        try:
            code = _wait_while_owned(process, timeout, owner)
        except OwnerGone:
            _kill_case_process(process, files)
            raise
        except subprocess.TimeoutExpired:
            _kill_case_process(process, files)
            if has_result(files):  # finished right at the limit: the result is complete
                return None
            return {"kind": "timeout", "type": "CaseTimeout", "message": f"case exceeded its time limit of {timeout:g} s (process killed)",
                    "traceback_tail": _tail(files.log)}
    if has_result(files):
        return None
    remove_temporary_files(files.directory)
    details = read_json(files.error)
    if isinstance(details, dict):
        return details
    reason = f"killed by signal {-code}" if code < 0 else f"exit code {code}"
    return {"kind": "crashed", "type": "ProcessError", "message": f"case process ended without a result ({reason})", "traceback_tail": _tail(files.log)}


def _kill_case_process(process: subprocess.Popen, files: CaseFiles) -> None:
    """Kill the case process's session (it and anything it started), reap it, remove its partial files."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    remove_temporary_files(files.directory)


def _wait_while_owned(process: subprocess.Popen, timeout: float | None, owner: int | None) -> int:
    """``process.wait(timeout)``, raising :class:`OwnerGone` as soon as the study run ``owner`` is found dead."""
    if owner is None or owner == os.getpid():
        return process.wait(timeout=timeout)
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        remaining = None if deadline is None else deadline - time.monotonic()
        if remaining is not None and remaining <= 0:
            raise subprocess.TimeoutExpired(process.args, timeout)
        try:
            return process.wait(timeout=OWNER_POLL_SECONDS if remaining is None else min(OWNER_POLL_SECONDS, remaining))
        except subprocess.TimeoutExpired:
            if not owner_alive(owner):
                raise OwnerGone() from None


def _attempt_inline(files: CaseFiles, reference: str, timeout: float | None, owner: int | None = None) -> dict | None:
    """One attempt in this process; returns an error document or None on success. Raises :class:`OwnerGone`, with
    the partial files removed, when the study run ``owner`` is found dead at a progress call."""
    deadline = time.monotonic() + timeout if timeout else None
    try:
        execute_case(files.directory, reference, deadline, owner)
    except OwnerGone:
        remove_temporary_files(files.directory)
        raise
    except Exception as error:  # noqa: BLE001
        if has_result(files):
            return None
        details = error_document(error)
        atomic_write_json(files.error, details)
        return details
    return None


def run_case_task(directory: str, reference: str, timeout: float | None = None, retries: int = 0,
                  isolation: str = "subprocess", owner: int | None = None) -> CaseOutcome:
    """Run one case directory to completion (done or failed), updating status.json. Never raises.

    ``owner``: process id of the study run that dispatched the task (local workers only). If that run has died, the
    task starts nothing, and a case it is running is stopped and left pending (:func:`owner_alive`): a killed study
    stops computing instead of leaving orphaned workers that take on the rest of its cases."""
    files = CaseFiles(Path(directory))
    case_id = files.directory.name
    if not owner_alive(owner):
        return CaseOutcome(case_id, "abandoned")
    try:
        with case_lock(files.lock) as lock_descriptor:
            if lock_descriptor is None:
                return CaseOutcome(case_id, "running", error_message="another process is running this case")
            if case_state(files.directory) == "done":
                return CaseOutcome(case_id, "skipped")
            remove_temporary_files(files.directory)
            status = read_status(files)
            attempts = int(status.get("attempts", 0))
            history = list(status.get("history", []))
            if status.get("state") == "running" and attempts and not any(
                    entry.get("attempt") == attempts for entry in history if isinstance(entry, dict)):
                # we hold the lock, so the process of that attempt is gone (a kill, Ctrl-C, a power cut): record it
                history.append({"attempt": attempts, "started": status.get("started"), "elapsed_seconds": None,
                                "outcome": "interrupted"})
            started_all = time.monotonic()
            details: dict | None = None
            for attempt in range(retries + 1):
                attempts += 1
                started = now_iso()
                clock = time.monotonic()
                status = {"case_id": case_id, "state": "running", "attempts": attempts, "started": started, "finished": None,
                          "host": socket.gethostname(), "pid": os.getpid(), "isolation": isolation, "error": None, "history": history}
                atomic_write_json(files.status, status)
                _log(files, f"attempt {attempts} started ({isolation}, timeout {timeout} s)")
                try:
                    if isolation == "inline":
                        details = _attempt_inline(files, reference, timeout, owner)
                    else:
                        details = _attempt_subprocess(files, reference, timeout, status, lock_descriptor, owner)
                except OwnerGone:
                    _log(files, f"attempt {attempts} stopped: the study run (pid {owner}) that started it has died")
                    history.append({"attempt": attempts, "started": started, "elapsed_seconds": time.monotonic() - clock,
                                    "outcome": "abandoned"})
                    status.update({"state": "pending", "finished": now_iso(), "error": None, "history": history})
                    atomic_write_json(files.status, status)
                    return CaseOutcome(case_id, "abandoned", attempts, time.monotonic() - started_all)
                elapsed = time.monotonic() - clock
                history.append({"attempt": attempts, "started": started, "elapsed_seconds": elapsed,
                                "outcome": "done" if details is None else details.get("kind", "error")})
                status.update({"finished": now_iso(), "elapsed_seconds": elapsed, "history": history})
                if details is None:
                    status["state"] = "done"
                    atomic_write_json(files.status, status)
                    _log(files, f"attempt {attempts} done in {elapsed:.3f} s")
                    return CaseOutcome(case_id, "done", attempts, time.monotonic() - started_all)
                status["state"] = "failed"
                status["error"] = details
                atomic_write_json(files.status, status)
                _log(files, f"attempt {attempts} failed ({details.get('kind')}): {details.get('message')}")
                if details.get("kind") not in RETRIABLE_KINDS:
                    break
            assert details is not None
            return CaseOutcome(case_id, "failed", attempts, time.monotonic() - started_all, details.get("kind"), details.get("message"))
    except Exception as error:  # noqa: BLE001 - a bookkeeping failure must not stop the study
        return CaseOutcome(case_id, "failed", 0, 0.0, "error", f"runner error: {type(error).__name__}: {error}")



_case_process_main = case_process_main
