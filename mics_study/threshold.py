"""Threshold search: bisect the pressure-drop ratio for the smallest value with rolling onset.

For every case of the sweep (the swept values define a *group*; pressure_drop_ratio itself is not
swept), the search looks for the smallest r = ΔP/(ρ_s g d) at which rolling onset C1 happens within
``horizon`` seconds of the forcing start ("rolls"):

1. run r = lower and r = upper (both groups' endpoints run in parallel);
   lower rolls → status ``onset_at_lower``; upper does not roll → ``no_onset_at_upper`` (no bracket);
2. while upper − lower > tolerance: run the midpoint; it becomes the new upper if it rolls, else the
   new lower (the midpoints of all active groups of one round run in parallel).

Runs needed per group when it converges: 2 + ⌈log₂((upper − lower)/tolerance)⌉. Every run is an
ordinary case directory named by its content hash, so an interrupted search resumes by running it
again: the same midpoints are computed (the bisection is deterministic) and finished cases are
reused. A failed run stops its group with status ``failed``. ``search.json`` in the study directory
records every group's bracket and runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from .extract import as_float, rolled_within
from .spec import StudySpec
from .sweep import PlannedCase, combine_axes, make_case


def expected_runs(lower: float, upper: float, tolerance: float) -> int:
    """Runs a converging search makes: two endpoints plus ⌈log₂(width/tolerance)⌉ midpoints."""
    width = upper - lower
    return 2 + (max(0, math.ceil(math.log2(width / tolerance) - 1e-12)) if width > tolerance else 0)


@dataclass
class SearchGroup:
    """Bracket state of one search group."""

    group: dict[str, Any]
    lower: float
    upper: float
    tolerance: float
    horizon: float
    max_runs: int
    status: str = "running"
    message: str | None = None
    runs: list[dict[str, Any]] = field(default_factory=list)
    lower_checked: bool = False
    upper_checked: bool = False

    def pending_ratios(self) -> list[float]:
        """Ratios to run in the next round (empty when the group is finished)."""
        if self.status != "running":
            return []
        if not (self.lower_checked and self.upper_checked):
            return [r for r, checked in ((self.lower, self.lower_checked), (self.upper, self.upper_checked)) if not checked]
        if self.upper - self.lower <= self.tolerance:
            self.status = "converged"
            return []
        if len(self.runs) >= self.max_runs:
            self.status = "max_runs"
            self.message = f"stopped after {len(self.runs)} runs with the bracket [{self.lower:.6g}, {self.upper:.6g}]"
            return []
        return [0.5 * (self.lower + self.upper)]

    def record(self, ratio: float, case_id: str, state: str, result: Mapping[str, Any] | None) -> None:
        events = (result or {}).get("events") or {}
        rolled = rolled_within(events, self.horizon) if state == "done" else None
        self.runs.append({"pressure_drop_ratio": ratio, "case_id": case_id, "state": state, "rolled": rolled,
                          "t_C1": as_float(events.get("t_C1"))})
        if state != "done":
            self.status = "failed"
            self.message = f"run at pressure_drop_ratio = {ratio:.6g} ({case_id}) did not finish: {state}"
            return
        if not self.lower_checked and ratio == self.lower:
            self.lower_checked = True
            if rolled:
                self.status = "onset_at_lower"
                self.message = f"rolling onset already at the lower end r = {ratio:.6g}: lower the bracket"
        elif not self.upper_checked and ratio == self.upper:
            self.upper_checked = True
            if not rolled and self.status == "running":
                self.status = "no_onset_at_upper"
                self.message = f"no rolling onset within {self.horizon:g} s at the upper end r = {ratio:.6g}: raise the bracket"
        elif rolled:
            self.upper = ratio
        else:
            self.lower = ratio

    def document(self) -> dict[str, Any]:
        return {"group": self.group, "status": self.status, "message": self.message, "lower": self.lower, "upper": self.upper,
                "tolerance": self.tolerance, "horizon": self.horizon, "runs": self.runs}


def initial_groups(study: StudySpec) -> list[SearchGroup]:
    assert study.search is not None
    search = study.search
    return [SearchGroup(assignment, search.lower, search.upper, search.tolerance, search.horizon, search.max_runs)
            for assignment in combine_axes(study.sweep)]


Execute = Callable[[list[PlannedCase]], Mapping[str, tuple[str, Mapping[str, Any] | None]]]
"""Runs cases; returns case id → (state, result.json document or None)."""


def run_threshold_search(study: StudySpec, execute: Execute,
                         on_round: Callable[[list[SearchGroup], list[PlannedCase]], None] | None = None) -> list[SearchGroup]:
    """Bisect every group until converged or stopped; ``execute`` runs one round of cases."""
    groups = initial_groups(study)
    while True:
        batch: list[tuple[SearchGroup, float, PlannedCase]] = []
        for group in groups:
            for ratio in group.pending_ratios():
                planned = make_case(study.case, study.case_type, {**group.group, "pressure_drop_ratio": ratio})
                batch.append((group, ratio, planned))
        if not batch:
            break
        unique = list({planned.case_id: planned for _, _, planned in batch}.values())
        outcomes = execute(unique)
        for group, ratio, planned in batch:
            state, result = outcomes.get(planned.case_id, ("missing", None))
            group.record(ratio, planned.case_id, state, result)
        if on_round is not None:
            on_round(groups, unique)
    return groups


def search_document(study: StudySpec, groups: list[SearchGroup]) -> dict[str, Any]:
    return {"study": study.name, "parameter": "pressure_drop_ratio", "groups": [group.document() for group in groups]}


def describe(groups: list[SearchGroup]) -> list[str]:
    """One line per group for the CLI."""
    lines = []
    for group in groups:
        label = json.dumps(group.group, sort_keys=True) if group.group else "base case"
        if group.status == "converged":
            lines.append(f"{label}: critical pressure-drop ratio in [{group.lower:.6g}, {group.upper:.6g}] "
                         f"(width {group.upper - group.lower:.3g} ≤ {group.tolerance:g}) after {len(group.runs)} runs")
        else:
            lines.append(f"{label}: {group.status} after {len(group.runs)} runs — {group.message}")
    return lines


def search_path(study_directory: Path) -> Path:
    return Path(study_directory) / "search.json"
