"""``mics-study`` — command-line front end of the study service (typer).

This module only parses arguments, calls :mod:`mics_study` functions and sets exit codes:

* 0 — success; 1 — at least one case failed (or is still running elsewhere, or the tables could not
  be built); 2 — invalid specification or usage (every problem on one line: ``file: key.path: reason``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from . import registry, runner, spec as spec_module
from .models import count_of

app = typer.Typer(
    name="mics-study",
    help="Parameter studies with the MICS solver. Case types: " + registry.describe_case_types() + ".\n\n"
         "Example: mics-study run studies/quick.yaml && mics-study report runs/quick",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

SPEC_ERROR = 2
CASE_FAILED = 1
INTERRUPTED = 130
"""Exit code of a run stopped by Ctrl-C (SIGINT), as a shell reports a process killed by it (128 + 2)."""

CASE_TYPE_HELP = f"With --case: the case type, one of {', '.join(registry.CASE_TYPES)} (default {registry.DEFAULT_CASE_TYPE})."


def _standalone_case_type(case: bool, case_type: str | None, study_note: str) -> str:
    """The ``--case-type`` of a command that takes ``--case`` (default :data:`registry.DEFAULT_CASE_TYPE`); exits with
    an error if it is given without ``--case``, where it would be ignored."""
    if case_type is not None and not case:
        _echo_error(f"--case-type applies to a standalone case and needs --case ({study_note})")
        raise typer.Exit(SPEC_ERROR)
    return case_type or registry.DEFAULT_CASE_TYPE


def _echo_error(line: str) -> None:
    typer.echo(spec_module.cap_line(line), err=True)


FORCE_HELP = (f"Accept a study beyond the size limits ({spec_module.MAX_CASES} cases, "
              f"{spec_module.MAX_CASE_MEMORY / 2**30:g} GiB per case, {spec_module.MAX_CELL_STEPS:g} cell-steps in total).")
TAKE_OVER_HELP = "Run into an --out directory that holds another study: its plan and tables are replaced."


def _load(path: Path, force: bool = False) -> spec_module.LoadedStudy:
    try:
        loaded = spec_module.load_study(path, force)
    except spec_module.SpecError as error:
        for line in error.lines:
            _echo_error(line)
        raise typer.Exit(SPEC_ERROR) from None
    for line in loaded.warnings:
        _echo_error(f"warning: {line}")
    return loaded


def _solvers(values: Optional[list[str]]) -> dict[str, str]:
    solvers = {}
    for value in values or []:
        case_type, separator, reference = value.partition("=")
        if not separator:
            _echo_error(f"--solver: expected CASE_TYPE=module:function, got {value!r}")
            raise typer.Exit(SPEC_ERROR)
        solvers[case_type] = reference
    return solvers


@app.command()
def run(
    spec: Path = typer.Argument(..., help="Study YAML."),
    out: Optional[Path] = typer.Option(None, "--out", help="Study directory (default: output.directory or runs/<study name>)."),
    jobs: Optional[int] = typer.Option(None, "--jobs", min=1, help="Cases run at once (default: execution.jobs, 2)."),
    backend: Optional[str] = typer.Option(None, "--backend", help="loky (default) or dask."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address (default: a local cluster on 127.0.0.1)."),
    retry_failed: bool = typer.Option(False, "--retry-failed", help="Run failed cases again."),
    solver: Optional[list[str]] = typer.Option(None, "--solver", hidden=True, help="Override a solver: CASE_TYPE=module:function or file.py:function."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
    force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    take_over: bool = typer.Option(False, "--take-over", help=TAKE_OVER_HELP),
) -> None:
    """Run (or resume) a study: every case not yet done, in parallel.

    Example: mics-study run studies/threshold.yaml --jobs 2
    """
    loaded = _load(spec, force)
    if backend is not None and backend not in ("loky", "dask"):
        _echo_error(f"--backend: unknown backend {backend!r}; choose 'loky' or 'dask'")
        raise typer.Exit(SPEC_ERROR)
    try:
        report = runner.run_study(loaded.spec, directory=out, source=str(spec), jobs=jobs, backend=backend, scheduler=scheduler,
                                  retry_failed=retry_failed, solvers=_solvers(solver), show_progress=progress,
                                  take_over=take_over)
    except (runner.BackendUnavailable, runner.OutputDirectoryError) as error:
        _echo_error(f"error: {error}")
        raise typer.Exit(SPEC_ERROR) from None
    except OSError as error:
        _echo_error(f"error: {error.filename or ''}: {error.strerror or error}")
        raise typer.Exit(CASE_FAILED) from None
    except KeyboardInterrupt as interrupt:
        again = " ".join(["mics-study run", str(spec)] + (["--out", str(out)] if out is not None else [])
                         + (["--force"] if force else []))
        tabulated = " (and in the tables)" if getattr(interrupt, "tables_rebuilt", False) else ""
        _echo_error(f"interrupted: finished cases are kept{tabulated}, the cases that were running are left pending; "
                    f"`{again}` resumes them")
        raise typer.Exit(INTERRUPTED) from None
    for line in report.warnings:
        _echo_error(f"warning: {line}")
    if report.nothing_new:
        typer.echo(f"{report.name}: all {report.total} cases already finished ({report.already_done} done, "
                   f"{len(report.failures)} failed); nothing new to run. Directory: {report.directory}")
    else:
        typer.echo(f"{report.name}: ran {count_of(report.ran, 'case')} in {report.elapsed_seconds:.1f} s ({report.succeeded} done, "
                   f"{report.ran - report.succeeded} failed); {report.already_done} already done. Directory: {report.directory}")
    if report.tables_rebuilt_stale and not report.tables_error:
        typer.echo("the tables were out of date (or unreadable) and have been rebuilt from the case directories")
    for line in report.search_lines:
        typer.echo(f"threshold search: {line}")
    if report.busy:
        typer.echo(f"{count_of(len(report.busy), 'case')} being run by another process: {', '.join(report.busy)}")
    if report.failures:
        typer.echo(f"{count_of(len(report.failures), 'failed case')}:")
        for failure in report.failures:
            parameters = ", ".join(f"{k}={v}" for k, v in failure.parameters.items())
            parameters = f" ({parameters})" if parameters else ""
            typer.echo(spec_module.cap_line(f"  {failure.case_id} [{failure.kind}]{parameters}: {failure.message}"))
        if not retry_failed:
            typer.echo("  (run again with --retry-failed to retry them; details in <dir>/cases/<id>/status.json and run.log)")
    if report.tables_error:
        _echo_error(f"error: the tables could not be built: {report.tables_error}")
    raise typer.Exit(report.exit_code)


@app.command()
def validate(
    spec: Path = typer.Argument(..., help="Study YAML (or, with --case, a standalone case YAML)."),
    case: bool = typer.Option(False, "--case", help="SPEC is a standalone case, not a study."),
    case_type: Optional[str] = typer.Option(None, "--case-type", help=CASE_TYPE_HELP),
    force: bool = typer.Option(False, "--force", help=FORCE_HELP),
) -> None:
    """Check a study (or case) without running anything; exit code 2 if invalid.

    Example: mics-study validate studies/threshold.yaml
    """
    case_type = _standalone_case_type(case, case_type, "a study names its case type in its case_type key")
    if case:
        try:
            model = spec_module.load_case_spec(spec, case_type)
        except spec_module.SpecError as error:
            for line in error.lines:
                _echo_error(line)
            raise typer.Exit(SPEC_ERROR) from None
        for line in spec_module.case_warnings(model, str(spec)):
            _echo_error(f"warning: {line}")
        from .sweep import case_identifier

        size = spec_module.case_size(model)
        typer.echo(f"{spec}: valid case {case_identifier(model, case_type)} ({size.cells} cells, ≤ {size.steps} steps, "
                   f"≈ {spec_module._bytes(size.memory_bytes)})")
        return
    loaded = _load(spec, force)
    count = spec_module.study_case_count(loaded.spec)
    typer.echo(f"{spec}: size estimate: {_size_line(loaded.spec)}")
    if loaded.spec.study_type == "threshold_search":
        typer.echo(f"{spec}: valid threshold search '{loaded.spec.name}' over {count_of(count, 'group')}")
    else:
        typer.echo(f"{spec}: valid study '{loaded.spec.name}' with {count_of(count, 'case')}")


def _size_line(study) -> str:
    """Estimate of a study's size: largest case (cells, memory) and the total work."""
    from .sweep import combine_axes, make_case

    sizes = [spec_module.case_size(make_case(study.case, study.case_type, assignment).case) for assignment in combine_axes(study.sweep)]
    largest = max(sizes, key=lambda size: size.cells)
    per_case = "per search run" if study.study_type == "threshold_search" else "in total"
    return (f"largest case {largest.cells} cells ≈ {spec_module._bytes(largest.memory_bytes)}; "
            f"≈ {sum(size.cell_steps for size in sizes):.3g} cell-steps {per_case}")


@app.command()
def plan(
    spec: Path = typer.Argument(..., help="Study YAML."),
    out: Optional[Path] = typer.Option(None, "--out", help="Study directory to compare with (default: output.directory or runs/<study name>)."),
    force: bool = typer.Option(False, "--force", help=FORCE_HELP),
) -> None:
    """List the cases of a study: which are done, which will run.

    Example: mics-study plan studies/threshold.yaml
    """
    loaded = _load(spec, force)
    rows = runner.plan_study(loaded.spec, out)
    try:
        runner.check_directory_owner(out if out is not None else loaded.spec.output_directory(), loaded.spec)
    except runner.OutputDirectoryError as error:
        _echo_error(f"warning: run would refuse this directory: {error}")
    if loaded.spec.study_type != "threshold_search":
        from .sweep import expand_study

        for line in runner.plan_changes(out if out is not None else loaded.spec.output_directory(), loaded.spec, expand_study(loaded.spec)):
            _echo_error(f"warning: {line}")
    for row in rows:
        parameters = ", ".join(f"{k}={v}" for k, v in row["parameters"].items()) or "base case"
        typer.echo(f"{row['case_id']}  {row['state']:<8} {parameters}")
    done = sum(row["state"] == "done" for row in rows)
    failed = sum(row["state"] == "failed" for row in rows)
    note = " (threshold search: the next points of the search depend on these results)" if loaded.spec.study_type == "threshold_search" else ""
    typer.echo(f"size estimate: {_size_line(loaded.spec)}")
    typer.echo(f"{count_of(len(rows), 'case')}: {done} already done, {failed} failed, {len(rows) - done - failed} to run{note}")


@app.command()
def status(directory: Path = typer.Argument(..., help="Study directory.")) -> None:
    """Progress of a study directory: counts by state and the failed cases.

    Example: mics-study status runs/threshold
    """
    try:
        summary = runner.study_status(directory)
    except FileNotFoundError as error:
        _echo_error(f"error: {error}")
        raise typer.Exit(SPEC_ERROR) from None
    counts = summary["counts"]
    typer.echo(f"{summary['study']}: {count_of(summary['total'], 'case')} — " + ", ".join(f"{counts[k]} {k}" for k in ("done", "failed", "running", "pending")))
    for item in summary["running"]:
        worker = f"worker pid {item['pid']}" + (f", case process pid {item['case_pid']}" if item.get("case_pid") else "")
        where = (f"{item['phase'] + ' ' if item.get('phase') else ''}step {item['step']}/{item['total']}"
                 if item.get("step") is not None else "starting (no progress reported yet)")
        typer.echo(f"  running {item['case_id']} on {item['host']} ({worker}), {where}")
    for item in summary["failures"]:
        typer.echo(spec_module.cap_line(f"  failed {item['case_id']} [{item['kind']}] after {count_of(item['attempts'], 'attempt')}: {item['message']}"))
    search = summary.get("search")
    if search:
        for group in search.get("groups", []):
            typer.echo(f"  search {json.dumps(group['group'], sort_keys=True)}: {group['status']}, bracket "
                       f"[{group['lower']:.6g}, {group['upper']:.6g}], {len(group['runs'])} runs")
    if counts["failed"]:
        raise typer.Exit(CASE_FAILED)


@app.command()
def tables(directory: Path = typer.Argument(..., help="Study directory.")) -> None:
    """Rebuild the tables (in the study's output.formats, Parquet and/or CSV, with a units file) from the case directories.

    Example: mics-study tables runs/threshold
    """
    from . import tables as tables_module

    if not (directory / "plan.json").exists():
        _echo_error(f"error: {directory} is not a study directory (no plan.json)")
        raise typer.Exit(SPEC_ERROR)
    warnings: list[str] = []
    try:
        written = tables_module.build_tables(directory, warnings)
    except tables_module.TablesError as error:
        _echo_error(f"error: {error}")
        raise typer.Exit(SPEC_ERROR) from None
    except OSError as error:
        _echo_error(f"error: cannot write the tables: {error.filename or directory}: {error.strerror or error}")
        raise typer.Exit(CASE_FAILED) from None
    finally:
        for line in warnings:
            _echo_error(f"warning: {line}")
    for name, paths in written.items():
        typer.echo(f"{name}: " + ", ".join(str(path) for path in paths))


@app.command()
def report(directory: Path = typer.Argument(..., help="Study directory.")) -> None:
    """Study-level figures of the study's case type (e.g. incipient motion: onset time vs pressure-drop ratio,
    critical Shields vs the Shields curve, γ statistics; fixed cylinder: C_d and St vs Re against the published values;
    settling disc: Re(t) and Re_max against the published 17.3; walled channel: C_d, C_l, Δp against the published ranges;
    scene: the discs' trajectories).

    Example: mics-study report runs/threshold   (or: mics-study report runs/drag)
    """
    from . import report as report_module

    if not (directory / "plan.json").exists():
        _echo_error(f"error: {directory} is not a study directory (no plan.json)")
        raise typer.Exit(SPEC_ERROR)
    from . import tables as tables_module

    try:
        paths = report_module.make_report(directory)
    except tables_module.TablesError as error:
        _echo_error(f"error: {error}")
        raise typer.Exit(SPEC_ERROR) from None
    except OSError as error:
        _echo_error(f"error: cannot write the report: {error.filename or directory}: {error.strerror or error}")
        raise typer.Exit(CASE_FAILED) from None
    for path in paths:
        typer.echo(str(path))
    if not paths:
        typer.echo(f"no figures drawn: {directory} has no finished case with data to plot yet (mics-study status {directory} "
                   "shows its cases)")


@app.command()
def schema(
    case: bool = typer.Option(False, "--case", help="Print the schema of a standalone case instead of a study."),
    case_type: Optional[str] = typer.Option(None, "--case-type", help=CASE_TYPE_HELP),
) -> None:
    """Print the JSON schema of a study YAML (or of a case YAML with --case).

    Example: mics-study schema > study.schema.json   (mics-study schema --case --case-type fixed_cylinder)
    """
    case_type = _standalone_case_type(case, case_type, "the study schema covers every case type")
    if case and case_type not in registry.CASE_TYPES:
        _echo_error(f"--case-type: unknown case type {case_type!r}; choose one of {', '.join(registry.CASE_TYPES)}")
        raise typer.Exit(SPEC_ERROR)
    document = spec_module.case_json_schema(case_type) if case else spec_module.study_json_schema()
    typer.echo(json.dumps(document, indent=2, ensure_ascii=False))


if __name__ == "__main__":
    app()
