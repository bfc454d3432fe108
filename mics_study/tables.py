"""Case records → tidy tables (pandas) → Parquet with a CSV twin, units recorded.

Tables (in ``<study>/tables/``), each written as ``<name>.parquet`` and/or ``<name>.csv`` plus
``<name>.units.json`` (column → unit, dtype, description). The Parquet file also carries the
units in its schema metadata (``mics.units``, JSON) and in every field's metadata (``unit``).
:func:`read_table` reads either twin back with the recorded dtypes, so both give the same frame.

Which tables a study gets is its case type's (:mod:`mics_study.registry`): the *primary* table, one row
per case (``summary`` for incipient motion, ``drag`` for the fixed cylinder, ``settling`` for the settling
disc, ``channel`` for the walled channel; the columns are documented in each case-type module), the
long-format ``time_series`` table [choice: one row per (case, step, variable), one schema for every
case and variable set; pivot with ``frame.pivot_table(index=["case_id", "step"], columns="variable")``],
and the type's extra tables (incipient motion: ``onset``, ``threshold``, ``convergence``). A threshold
search adds ``threshold_search`` (bracket, runs and status per group, from ``search.json``).

The primary table is written last; its units sidecar records ``built_from`` (case id → state), which
makes the tables stale when a case finishes or fails later (:func:`tables_up_to_date`).
"""

from __future__ import annotations

import io
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any, Mapping, Sequence

import pandas as pd

from . import extract, registry
from .case_types.fixed_cylinder import (  # noqa: F401 - re-exported
    CYLINDER_TIME_SERIES_COLUMNS,
    cylinder_time_series_frame,
    drag_columns,
    drag_frame,
)
from .case_types.incipient_motion import (  # noqa: F401 - re-exported
    CONVERGENCE_QUANTITIES,
    ONSET_FORMAL_ORDER,
    ONSET_VALUES,
    TIME_SERIES_COLUMNS,
    convergence_frame,
    onset_frame,
    summary_frame,
    threshold_frame,
    time_series_frame,
)
from .columns import (  # noqa: F401 - re-exported
    IDENTITY_COLUMNS,
    STRING,
    TABLES_DIRECTORY,
    UNITS_METADATA_KEY,
    apply_dtypes as _apply_dtypes,
    first_line as _first_line,
    flatten as _flatten,
    identity_row as _identity_row,
    long_frame as _long_frame,
    parameter_columns as _parameter_columns,
)
from .files import CaseFiles, atomic_write_bytes, atomic_write_json, case_directory, case_state, load_time_series, read_case_record, read_json

PRIMARY_TABLES = {name: entry.primary_table for name, entry in registry.CASE_TYPES.items()}
"""Case type → the one-row-per-case table of its studies."""


def primary_table(case_type: str) -> str:
    """Name of the one-row-per-case table of a study of ``case_type`` ('summary' if the type is unknown)."""
    return PRIMARY_TABLES.get(case_type, "summary")


def parameter_columns(case_type: str = "incipient_motion") -> dict[str, tuple[str, str, str]]:
    """Case parameter → (dtype, unit, description) of a case type's spec model (:func:`mics_study.columns.parameter_columns`)."""
    return _parameter_columns(registry.case_type(case_type).model)


SEARCH_COLUMNS = {
    "group": (STRING, "", "swept values that define the search group (JSON)"),
    "status": (STRING, "", "converged | onset_at_lower | no_onset_at_upper | failed | max_runs | non_monotone | running"),
    "parameter": (STRING, "", "the bisected parameter (pressure_drop_ratio or forcing.oscillation_amplitude)"),
    "criterion": (STRING, "", "left_pocket (held protocols: C1 and C2 within the release window) | held_moment (the held "
                              "grain's moment balance D_m >= 0; hold_oscillatory: its largest value over a period) | "
                              "onset_within_horizon (C1 within the horizon)"),
    "lower": ("float64", "1", "largest value found at which the grain does not move (criterion)"),
    "upper": ("float64", "1", "smallest value found at which the grain moves"),
    "width": ("float64", "1", "upper - lower"),
    "relative_width": ("float64", "1", "(upper - lower) / upper"),
    "critical_ratio_estimate": ("float64", "1", "midpoint of the final bracket"),
    "critical_shields_lower": ("float64", "1", "pressure_drop_ratio searches: lower x s/(s-1) H/L (exact steady theta for hold_release; NaN for the wave protocols, whose ratio is a mean)"),
    "critical_shields_upper": ("float64", "1", "upper x s/(s-1) H/L"),
    "critical_shields_estimate": ("float64", "1", "midpoint x s/(s-1) H/L"),
    "critical_ratio_interpolated": ("float64", "1", "held_moment: the searched value (ratio r, or wave amplitude a) where D_m, linear between the bracket ends, is 0 (NaN otherwise)"),
    "critical_shields_interpolated": ("float64", "1", "critical_ratio_interpolated x s/(s-1) H/L"),
    "protocol": (STRING, "", "forcing protocol of the group's cases"),
    "grain_size": ("float64", "1", "dimensionless grain size D_gr = d (g (s - 1)/nu^2)^(1/3)"),
    "domain_height": ("float64", "1", "channel height H over d (enters theta = r s/(s-1) H/L and the static model)"),
    "soulsby_whitehouse": ("float64", "1", "critical Shields number of Soulsby & Whitehouse (1997) at D_gr"),
    "static_pivot_shields": ("float64", "1", "static pivoting grain in the steady laminar profile at D_gr (docs/method.md §9.7)"),
    "tolerance": ("float64", "1", "requested bracket width (absolute)"),
    "relative_tolerance": ("float64", "1", "requested bracket width as a fraction of the upper end"),
    "horizon": ("float64", "s", "onset counts only within this time (NaN: the release window of the held protocols)"),
    "sub_grid_viscous_number_min": ("float64", "1", "smallest tau nu/Delta x^2 of the group's runs: the constrained "
                                    "coupling's sub-grid constant, on which the result depends (docs/validation.md "
                                    "§7.2a); with tau = Delta t it follows each run's time step. NaN: no run uses the "
                                    "constrained coupling, or none is readable"),
    "sub_grid_viscous_number_max": ("float64", "1", "largest tau nu/Delta x^2 of the group's runs (= the smallest when "
                                    "every run has the same)"),
    "runs": ("int64", "1", "runs made for this group"),
    "case_ids": (STRING, "", "case ids of the runs, in order (space separated)"),
    "message": (STRING, "", "explanation when not converged (a failed run's kind and message)"),
}


def _grain_of(group: Mapping[str, Any], cases: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Protocol, D_gr, H/d and K/d of a search group, from the case of its first readable run (empty if none)."""
    from mics_core.cases.incipient_diagnostics import dimensionless_grain_size

    for run in group.get("runs", []):
        case = cases.get(run.get("case_id"))
        if case:
            s = extract.as_float(case.get("specific_gravity"))
            size = float(dimensionless_grain_size(extract.as_float(case.get("particle_diameter")), s,
                                                  extract.as_float(case.get("kinematic_viscosity")),
                                                  extract.as_float(case.get("gravity")))) if s > 1.0 else math.nan
            return {"protocol": (case.get("forcing") or {}).get("protocol", "impulsive"), "grain_size": size,
                    "domain_height": extract.as_float(case.get("domain_height")),
                    "bed_diameter_ratio": extract.as_float(case.get("bed_diameter_ratio"))}
    return {}


def _sub_grid_range(group: Mapping[str, Any], cases: Mapping[str, Mapping[str, Any]], model: type) -> tuple[float, float]:
    """Smallest and largest τ ν/Δx² over the readable runs of a search group whose cases are of spec ``model`` (NaN,
    NaN if none or all NaN)."""
    from .case_types.base import recorded_sub_grid_used

    values = [recorded_sub_grid_used(model, cases[run["case_id"]])["sub_grid_viscous_number_used"]
              for run in group.get("runs", []) if cases.get(run.get("case_id"))]
    values = [value for value in values if math.isfinite(value)]
    return (min(values), max(values)) if values else (math.nan, math.nan)


def threshold_search_frame(groups: Sequence[Mapping[str, Any]], cases: Mapping[str, Mapping[str, Any]] | None = None,
                           case_model: type | None = None) -> tuple[pd.DataFrame, dict]:
    """One row per search group (``cases``: case id → case values, for the grain's numbers; ``case_model``: their
    spec, default the incipient-motion case's)."""
    if case_model is None:
        from .case_types.incipient_motion import IncipientMotionCaseSpec as case_model
    rows = []
    for group in groups:
        lower, upper = extract.as_float(group.get("lower")), extract.as_float(group.get("upper"))
        factor = extract.as_float(group.get("shields_factor"))
        if group.get("parameter", "pressure_drop_ratio") != "pressure_drop_ratio":
            factor = float("nan")
        grain = _grain_of(group, cases or {})
        sub_grid_min, sub_grid_max = _sub_grid_range(group, cases or {}, case_model)
        size = extract.as_float(grain.get("grain_size"))
        static = math.nan
        if math.isfinite(size):
            from mics_core.cases.incipient_diagnostics import static_pivot_shields

            static = static_pivot_shields(size, extract.as_float(grain.get("domain_height")), extract.as_float(grain.get("bed_diameter_ratio")))
        rows.append({"protocol": grain.get("protocol"), "grain_size": size, "domain_height": extract.as_float(grain.get("domain_height")),
                     "soulsby_whitehouse": float(extract.soulsby_whitehouse(size)) if math.isfinite(size) else math.nan,
                     "static_pivot_shields": static,
                     "group": json.dumps(group.get("group", {}), sort_keys=True), "status": group.get("status"),
                     "parameter": group.get("parameter", "pressure_drop_ratio"), "criterion": group.get("criterion", "onset_within_horizon"),
                     "lower": lower, "upper": upper, "width": upper - lower, "relative_width": (upper - lower) / upper,
                     "critical_ratio_estimate": 0.5 * (upper + lower),
                     "critical_shields_lower": lower * factor, "critical_shields_upper": upper * factor,
                     "critical_shields_estimate": 0.5 * (upper + lower) * factor,
                     "critical_ratio_interpolated": extract.as_float(group.get("interpolated")),
                     "critical_shields_interpolated": extract.as_float(group.get("interpolated")) * factor,
                     "tolerance": group.get("tolerance"), "relative_tolerance": group.get("relative_tolerance"),
                     "horizon": group.get("horizon"), "sub_grid_viscous_number_min": sub_grid_min,
                     "sub_grid_viscous_number_max": sub_grid_max, "runs": len(group.get("runs", [])),
                     "case_ids": " ".join(run["case_id"] for run in group.get("runs", [])), "message": group.get("message")})
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(SEARCH_COLUMNS))
    for name in ("lower", "upper", "tolerance", "relative_tolerance", "horizon"):
        frame[name] = pd.to_numeric(frame[name], errors="coerce")
    return _apply_dtypes(frame, SEARCH_COLUMNS), dict(SEARCH_COLUMNS)


CONVERGENCE_KEYS = {"cells_per_diameter": "threshold_convergence", "forcing.release_window": "threshold_window_convergence"}
"""Search-group key → the table of the critical value's Richardson extrapolation in it: over the resolution N
(error ∝ N^-p) and over the release window W of hold_release (the threshold of a window W approaches the
infinite-window one as W^-p; measured p ≈ 1.2, docs/validation.md §9)."""

THRESHOLD_CONVERGENCE_COLUMNS = {
    "group": (STRING, "", "the search group without the refined key (JSON)"),
    "key": (STRING, "", "the refined key: cells_per_diameter (grid convergence) or forcing.release_window (W-convergence)"),
    "quantity": (STRING, "", "critical_shields_estimate (or critical_ratio_estimate when no Shields factor applies; the "
                             "_interpolated root for held_moment searches)"),
    **{name: ("float64", "1", f"Richardson/GCI: {name}") for name in (
        "resolution_fine", "resolution_medium", "resolution_coarse", "value_fine", "value_medium", "value_coarse")},
    "convergence": (STRING, "", "monotone | oscillatory | divergent | undetermined | insufficient | incomplete | exact"),
    "observed_order": ("float64", "1", "observed order of convergence p"),
    "extrapolated": ("float64", "1", "Richardson-extrapolated critical value"),
    "gci_fine": ("float64", "1", "grid convergence index of the finest grid (relative, safety factor 1.25)"),
    "uncertainty_fine": ("float64", "1", "GCI x |value_fine| (absolute)"),
    "bracket_width_fine": ("float64", "1", "width of the finest grid's bracket, in the same unit: compare with the GCI band"),
    "oscillation_half_range": ("float64", "1", "oscillatory convergence: 1/2 (max - min) of the three values (Stern et al. 2001), "
                               "the uncertainty band when no GCI exists"),
    "sub_grid_viscous_number_min": ("float64", "1", "smallest tau nu/Delta x^2 over the runs of the converged groups: "
                                    "the constrained coupling's sub-grid constant. Where it differs from the largest "
                                    "(tau = Delta t with a Delta t not proportional to Delta x^2, e.g. a fixed time_step), "
                                    "the extrapolation runs across model constants, and results on every grid depend on "
                                    "that constant (docs/validation.md §7.2a). NaN: paper coupling or no readable run"),
    "sub_grid_viscous_number_max": ("float64", "1", "largest tau nu/Delta x^2 over the same runs"),
}


def threshold_convergence_frame(search_frame: pd.DataFrame, key: str = "cells_per_diameter") -> tuple[pd.DataFrame, dict]:
    """Richardson extrapolation and GCI of the critical value over ``key`` (the resolution, or the release window:
    larger is "finer"), per group of the other swept values; only groups with three or more converged values of the
    key give a number (the three largest are used)."""
    rows = []
    parsed = [(json.loads(text), row) for text, row in zip(search_frame["group"], search_frame.to_dict("records"))]
    buckets: dict[str, list] = {}
    for group, row in parsed:
        if key not in group:
            continue
        rest = json.dumps({k: v for k, v in group.items() if k != key}, sort_keys=True)
        buckets.setdefault(rest, []).append((group[key], row))
    for rest, members in buckets.items():
        use_shields = all(math.isfinite(extract.as_float(row["critical_shields_estimate"])) for _, row in members)
        quantity = "critical_shields_estimate" if use_shields else "critical_ratio_estimate"
        done = [(n, row) for n, row in members if row["status"] == "converged"]
        if done and all(math.isfinite(extract.as_float(row.get("critical_shields_interpolated" if use_shields else
                                                                  "critical_ratio_interpolated"))) for _, row in done):
            quantity = quantity.replace("_estimate", "_interpolated")  # held_moment: the interpolated root
        result = extract.grid_convergence([n for n, _ in done], [row[quantity] for _, row in done])
        finest = max(done, key=lambda item: item[0])[1] if done else None
        width = math.nan
        if finest is not None:
            width = finest["width"] * (extract.as_float(finest["critical_shields_estimate"]) / finest["critical_ratio_estimate"] if use_shields else 1.0)
        constants = [extract.as_float(row.get(name)) for _, row in done
                     for name in ("sub_grid_viscous_number_min", "sub_grid_viscous_number_max")]
        constants = [value for value in constants if math.isfinite(value)]
        rows.append({"group": rest, "key": key, "quantity": quantity, **{k: result[k] for k in THRESHOLD_CONVERGENCE_COLUMNS if k in result},
                     "bracket_width_fine": width, "sub_grid_viscous_number_min": min(constants, default=math.nan),
                     "sub_grid_viscous_number_max": max(constants, default=math.nan)})
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(THRESHOLD_CONVERGENCE_COLUMNS))
    return _apply_dtypes(frame, THRESHOLD_CONVERGENCE_COLUMNS), dict(THRESHOLD_CONVERGENCE_COLUMNS)


# ----------------------------------------------------------------------------------------------
# Writing and reading
# ----------------------------------------------------------------------------------------------


def units_document(table: str, columns: Mapping[str, tuple[str, str, str]], extra: Mapping[str, Any] | None = None) -> dict:
    return {"table": table, **(extra or {}),
            "columns": [{"name": name, "dtype": dtype, "unit": unit, "description": description}
                        for name, (dtype, unit, description) in columns.items()]}


def write_table(frame: pd.DataFrame, columns: Mapping[str, tuple[str, str, str]], stem: Path, formats: Sequence[str],
                table: str, extra: Mapping[str, Any] | None = None) -> list[Path]:
    """Write ``<stem>.parquet`` / ``<stem>.csv`` and ``<stem>.units.json`` atomically; returns the paths."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    stem = Path(stem)
    written = []
    units = {name: unit for name, (_, unit, _) in columns.items()}
    if "parquet" in formats:
        arrow = pa.Table.from_pandas(frame, preserve_index=False)
        fields = [arrow.schema.field(i).with_metadata({"unit": units.get(arrow.schema.field(i).name, "")}) for i in range(len(arrow.schema))]
        metadata = dict(arrow.schema.metadata or {})
        metadata[UNITS_METADATA_KEY] = json.dumps(units).encode()
        metadata[b"mics.table"] = table.encode()
        arrow = arrow.cast(pa.schema(fields, metadata=metadata))
        buffer = io.BytesIO()
        pq.write_table(arrow, buffer)
        path = stem.with_suffix(".parquet")
        atomic_write_bytes(path, buffer.getvalue())
        written.append(path)
    if "csv" in formats:
        path = stem.with_suffix(".csv")
        atomic_write_bytes(path, frame.to_csv(index=False).encode("utf-8"))
        written.append(path)
    path = stem.with_name(stem.name + ".units.json")
    atomic_write_json(path, units_document(table, columns, extra))
    written.append(path)
    return written


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a table written by :func:`write_table` (Parquet or CSV) with the recorded dtypes."""
    path = Path(path)
    stem = path.with_suffix("")
    sidecar = json.loads(stem.with_name(stem.name + ".units.json").read_text())
    dtypes = {column["name"]: column["dtype"] for column in sidecar["columns"]}
    if path.suffix == ".parquet":
        frame = pd.read_parquet(path)
    else:
        read_types = {name: ("boolean" if dtype == "bool" else dtype) for name, dtype in dtypes.items() if dtype != "float64"}
        frame = pd.read_csv(path, dtype=read_types, keep_default_na=True)
    for name, dtype in dtypes.items():
        frame[name] = frame[name].astype(dtype)
    return frame[list(dtypes)]


def read_units(path: str | Path) -> dict[str, str]:
    """Column → unit of a table, from its sidecar."""
    stem = Path(path).with_suffix("")
    sidecar = json.loads(stem.with_name(stem.name + ".units.json").read_text())
    return {column["name"]: column["unit"] for column in sidecar["columns"]}


class TablesError(RuntimeError):
    """The tables cannot be built from this study directory (e.g. plan.json is unreadable); nothing was written."""


def read_plan(study_directory: str | Path) -> dict[str, Any]:
    """plan.json of a study directory, checked; raises :class:`TablesError` if missing or unreadable."""
    path = Path(study_directory) / "plan.json"
    plan = read_json(path)
    cases = plan.get("cases") if isinstance(plan, dict) else None
    if not isinstance(cases, list) or not all(isinstance(entry, dict) and isinstance(entry.get("case_id"), str) for entry in cases):
        state = "missing" if not path.exists() else "unreadable (not a plan document)"
        raise TablesError(f"{path} is {state}; the tables were left as they are (run the study again to rewrite the plan)")
    return plan


def case_states(study_directory: str | Path, plan: Mapping[str, Any]) -> dict[str, str]:
    """case id → state (done, failed, pending, running) of every case in the plan."""
    states = {}
    for entry in plan.get("cases", []):
        directory = case_directory(study_directory, entry["case_id"])
        states[entry["case_id"]] = case_state(directory) if directory.exists() else "pending"
    return states


def tables_up_to_date(study_directory: str | Path) -> bool:
    """True if the primary table exists, is readable and was built from the cases' current states.

    The primary table's units sidecar records ``built_from`` (case id → state at build time); a case
    finished (or failed) since, a torn or deleted table, or another plan makes the tables stale.
    """
    study_directory = Path(study_directory)
    try:
        plan = read_plan(study_directory)
    except TablesError:
        return False
    stem = study_directory / TABLES_DIRECTORY / primary_table(plan.get("case_type", "incipient_motion"))
    sidecar = read_json(stem.with_name(stem.name + ".units.json"))
    if not isinstance(sidecar, dict) or sidecar.get("built_from") != case_states(study_directory, plan):
        return False
    try:
        read_table(stem.with_suffix(".parquet") if stem.with_suffix(".parquet").exists() else stem.with_suffix(".csv"))
    except Exception:  # noqa: BLE001 - any unreadable table is stale
        return False
    return True


def _existing_rows(stem: Path) -> int | None:
    """Rows of an existing table (None if there is none or it cannot be read)."""
    for path in (stem.with_suffix(".parquet"), stem.with_suffix(".csv")):
        if path.exists():
            try:
                return len(read_table(path))
            except Exception:  # noqa: BLE001
                return None
    return None


def _usable_records(study_directory: Path, plan: Mapping[str, Any], kind: registry.CaseType, warnings: list[str]) -> list[dict]:
    """Case records of the plan; a case whose case.json or time series cannot be read is reported, not fatal."""
    records = []
    for entry in plan.get("cases", []):
        directory = case_directory(study_directory, entry["case_id"])
        if not directory.exists():
            continue
        record = read_case_record(directory)
        if record is None or not isinstance(record.get("case"), dict) or not isinstance(record.get("parameters"), dict):
            warnings.append(f"case {entry['case_id']}: case.json is unreadable; left out of the tables (run the study again to rewrite it)")
            continue
        if record["state"] != "done" and CaseFiles(directory).result.exists():
            warnings.append(f"case {entry['case_id']}: result.json is unreadable or incomplete; its results are left out "
                            f"and it counts as not finished (run the study again to recompute it)")
        if record["time_series_path"]:
            try:
                record["time_series"] = load_time_series(Path(record["time_series_path"]))
            except Exception as error:  # noqa: BLE001 - a truncated or foreign file
                record["time_series"] = None
                warnings.append(f"case {entry['case_id']}: time_series.npz is unreadable ({type(error).__name__}); its time series are left out")
        try:
            kind.primary_frame([record])
        except Exception as error:  # noqa: BLE001 - one bad case must not break every table
            warnings.append(f"case {entry['case_id']}: its files cannot be tabulated ({type(error).__name__}: {_first_line(str(error), 200)}); left out of the tables")
            continue
        records.append(record)
    return records


def _warn_mixed_code_versions(records: list[dict], warnings: list[str]) -> None:
    """One line in ``warnings`` when the finished cases were produced by more than one code version (a study resumed
    after the code changed): a threshold or a convergence table across them would mix two solvers' numbers. The
    ``code_version`` column says which case ran on which."""
    versions: Counter[str] = Counter()
    for record in records:
        version = (record.get("result") or {}).get("code_version")
        if record.get("state") == "done" and version is not None:
            versions[str(version)] += 1
    if len(versions) > 1:
        listed = ", ".join(f"{version} ({count} case{'s' if count > 1 else ''})"
                           for version, count in sorted(versions.items()))
        warnings.append(f"the tables mix results of {len(versions)} code versions: {listed}; see the code_version "
                        "column, and for results of one version delete the older cases' directories (they run again) "
                        "or run into a fresh --out")


def build_tables(study_directory: str | Path, warnings: list[str] | None = None) -> dict[str, list[Path]]:
    """Rebuild every table of a study directory from its case directories (plan.json lists them).

    Raises :class:`TablesError` (and writes nothing) if plan.json is missing or unreadable. Problems of
    single cases, finished cases of more than one code version and a primary table that shrinks are appended to
    ``warnings`` (one line each).
    """
    warnings = [] if warnings is None else warnings
    study_directory = Path(study_directory)
    plan = read_plan(study_directory)
    study = read_json(study_directory / "study.json") or {}
    formats = (study.get("output") or {}).get("formats") or ["parquet", "csv"]
    want_series = (study.get("output") or {}).get("time_series", True)
    swept = list(plan.get("swept", []))
    try:
        entry = registry.case_type(plan.get("case_type", registry.DEFAULT_CASE_TYPE))
    except registry.UnknownCaseType as error:
        raise TablesError(f"{study_directory / 'plan.json'}: {error}; the tables were left as they are") from None
    primary = entry.primary_table
    states = case_states(study_directory, plan)
    records = _usable_records(study_directory, plan, entry, warnings)
    output = study_directory / TABLES_DIRECTORY
    extra = {"study": study.get("name"), "swept": swept}
    included = {record["case_id"] for record in records}
    built_from = {case_id: (state if case_id in included or state == "pending" else "unreadable") for case_id, state in states.items()}
    primary_extra = {**extra, "built_from": built_from}  # a case left out (unreadable) makes the tables stale
    _warn_mixed_code_versions(records, warnings)
    previous_rows = _existing_rows(output / primary)
    if previous_rows is not None and len(records) < previous_rows:
        warnings.append(f"the {primary} table shrinks from {previous_rows} to {len(records)} rows "
                        f"(the plan lists {len(states)} cases; see the lines above)")
    # The primary table is written last: its built_from then vouches for every other table.
    written: dict[str, list[Path]] = {}
    frame_primary, columns_primary = entry.primary_frame(records)
    if want_series:
        frame, columns = entry.time_series_frame((r["case_id"], r.get("time_series")) for r in records if r.get("time_series"))
        written["time_series"] = write_table(frame, columns, output / "time_series", formats, "time_series", extra)
    for name, (frame, columns) in entry.extra_tables(frame_primary, columns_primary, swept).items():
        written[name] = write_table(frame, columns, output / name, formats, name, extra)
    search = read_json(study_directory / "search.json")
    if isinstance(search, dict):
        cases = {record["case_id"]: record.get("case") or {} for record in records}
        frame, columns = threshold_search_frame(search.get("groups", []), cases, entry.model)
        written["threshold_search"] = write_table(frame, columns, output / "threshold_search", formats, "threshold_search", extra)
        for key, name in CONVERGENCE_KEYS.items():
            if any(key in (group.get("group") or {}) for group in search.get("groups", [])):
                convergence, columns = threshold_convergence_frame(frame, key)
                written[name] = write_table(convergence, columns, output / name, formats, name, extra)
    written[primary] = write_table(frame_primary, columns_primary, output / primary, formats, primary, primary_extra)
    # A table this build did not write is left from an earlier plan of the directory (another sweep or study):
    # removed, so that report and readers never mix it with the current study.
    for units in sorted(output.glob("*.units.json")):
        name = units.name.removesuffix(".units.json")
        if name not in written:
            for stale in (units, output / f"{name}.parquet", output / f"{name}.csv"):
                stale.unlink(missing_ok=True)
            warnings.append(f"removed the table {name}, left from an earlier plan of this study directory")
    return {primary: written.pop(primary), **written}
