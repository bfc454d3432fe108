"""Threshold search: bisect the forcing for the smallest value at which the grain moves (docs/method.md §8d).

For every case of the sweep (the swept values define a *group*; the searched parameter itself is not swept)
the search looks for the smallest value of ``search.parameter`` — the pressure-drop ratio r = ΔP/(ρ_s g d) by
default, or the wave amplitude ``forcing.oscillation_amplitude`` — at which the grain moves:

* the held protocols ``hold_release`` and ``hold_oscillatory`` (horizon-free): the released grain **leaves its
  pocket** — onset C1 *and* release C2 within the release window W (the run's length; ``horizon`` [s], if given,
  shortens it);
* ``hold_release`` with ``search.criterion: held_moment`` (horizon- and window-free): the **held grain's steady
  moment balance** about its downstream contact tips it, D_m = D − 2 m_f/d ≥ 0 at the end of the hold (the
  statistic ``hold_rolling_criterion_with_torque``); the limit W → ∞ of ``left_pocket``. The bracket's two D_m
  values also give a linearly interpolated root (``interpolated`` in ``search.json``);
* ``hold_oscillatory`` with ``held_moment``: the same for the periodic flow of a wave — the largest D_m of the held
  grain over a period ≥ 0 (horizon-free: the hold runs until the flow repeats from period to period);
* the other protocols: rolling onset C1 within ``horizon`` seconds of the forcing start (the threshold then
  depends on the horizon: under a constant ΔP the flow keeps accelerating).

1. run the bracket ends (every group's in parallel); the lower end moves → status ``onset_at_lower``; the upper
   end does not → ``no_onset_at_upper`` (no bracket);
2. while the bracket is wider than ``tolerance`` (absolute) or ``relative_tolerance`` × upper: run the midpoint;
   it becomes the new upper end if the grain moves, else the new lower end.

``search.method: interpolation`` (held_moment only) replaces the midpoint by the root r* of D_m interpolated
linearly between the bracket ends and runs r* ± δ side by side (δ = 0.4 × the tolerance at r*, so a straddle
closes the bracket to 0.8 × tolerance in one round); a point outside the bracket is dropped. With a D_m(r) close
to linear this converges in one or two rounds after the ends instead of ⌈log₂(width/tolerance)⌉. Either way the
bracket ends move only inwards; a larger value that stays while a smaller one moves ends the group with status
``non_monotone``.

Runs per converging group (bisection): 2 + ⌈log₂(width/tolerance)⌉. Every run is an ordinary case directory named by its
content hash, so an interrupted search resumes by running it again (the bisection is deterministic; finished
cases are reused). A failed run (including a hold that never became steady, ``not_steady``) stops its group with
status ``failed`` and the run's reason. With ``parameter: pressure_drop_ratio`` the bracket is also given as a
Shields number, θ = r s/(s − 1) · H/L — exact for hold_release (steady bed stress ΔP H/L), the quasi-steady
value otherwise; not for the wave protocols, whose r is only the mean. ``search.json`` in the study directory records every group's bracket and runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from .extract import as_float, rolled_within
from .spec import HELD_PROTOCOLS, WAVE_PROTOCOLS, StudySpec
from .sweep import PlannedCase, combine_axes, make_case


def expected_runs(lower: float, upper: float, tolerance: float) -> int:
    """Runs a converging search makes: two endpoints plus ⌈log₂(width/tolerance)⌉ midpoints."""
    width = upper - lower
    return 2 + (max(0, math.ceil(math.log2(width / tolerance) - 1e-12)) if width > tolerance else 0)


LEFT_POCKET = "left_pocket"
"""Criterion of the held protocols: C1 and C2 within the release window (and within the horizon, if given)."""
ONSET_WITHIN_HORIZON = "onset_within_horizon"
"""Criterion of the other protocols: C1 within the horizon."""
HELD_MOMENT = "held_moment"
"""Held protocols, on request: the held grain's moment balance D_m ≥ 0 (no release window; module docstring)."""
BISECTION = "bisection"
"""Search method: the bracket's midpoint each round."""
INTERPOLATION = "interpolation"
"""Search method (held_moment only): the interpolated root of D_m ± δ each round (module docstring)."""
HELD_MOMENT_STATISTIC = "hold_rolling_criterion_with_torque"
"""The run statistic the held-moment criterion reads: D_m/|F_G| of the held grain's force and torque (the steady
hold's; a wave hold's largest over a period) [1]."""


def moved(events: Mapping[str, Any], criterion: str, horizon: float | None,
          statistics: Mapping[str, Any] | None = None) -> bool:
    """Whether a finished run counts as "the grain moved" under ``criterion`` (module docstring)."""
    if criterion == HELD_MOMENT:
        margin = as_float((statistics or {}).get(HELD_MOMENT_STATISTIC))
        if not math.isfinite(margin):
            raise ValueError(f"criterion {HELD_MOMENT}: the run reports no finite {HELD_MOMENT_STATISTIC}: only "
                             "hold_release (hold_oscillatory) runs of a version that records the held moment do (a case finished by an "
                             "older version: delete its case directory, or use a fresh output directory)")
        return margin >= 0.0
    t_c1, t_c2 = as_float(events.get("t_C1")), as_float(events.get("t_C2"))
    limit = math.inf if horizon is None else horizon
    if criterion == LEFT_POCKET:
        return math.isfinite(t_c1) and math.isfinite(t_c2) and t_c2 <= limit
    return rolled_within(events, limit)


def interpolated_root(runs: list[Mapping[str, Any]], lower: float, upper: float) -> float:
    """Linear interpolation of the held moment D_m between the bracket ends' runs: the searched value (r or a) with
    D_m = 0 (NaN when an end has no finite D_m) [1]."""
    margins = {run["value"]: as_float(run.get("held_moment")) for run in runs if run.get("state") == "done"}
    low, high = margins.get(lower, math.nan), margins.get(upper, math.nan)
    if not (math.isfinite(low) and math.isfinite(high)) or high == low:
        return math.nan
    return lower + (upper - lower) * (0.0 - low) / (high - low)


@dataclass
class SearchGroup:
    """Bracket state of one search group."""

    group: dict[str, Any]
    lower: float
    upper: float
    tolerance: float | None
    horizon: float | None
    max_runs: int
    parameter: str = "pressure_drop_ratio"
    criterion: str = ONSET_WITHIN_HORIZON
    relative_tolerance: float | None = None
    shields_factor: float = math.nan
    status: str = "running"
    message: str | None = None
    runs: list[dict[str, Any]] = field(default_factory=list)
    lower_checked: bool = False
    upper_checked: bool = False
    method: str = BISECTION

    def converged(self) -> bool:
        width = self.upper - self.lower
        absolute = self.tolerance is not None and width <= self.tolerance
        relative = self.relative_tolerance is not None and width <= self.relative_tolerance * self.upper
        return absolute or relative

    def pending_ratios(self) -> list[float]:
        """Ratios to run in the next round (empty when the group is finished)."""
        if self.status != "running":
            return []
        if not (self.lower_checked and self.upper_checked):
            return [r for r, checked in ((self.lower, self.lower_checked), (self.upper, self.upper_checked)) if not checked]
        if self.converged():
            self.status = "converged"
            return []
        if len(self.runs) >= self.max_runs:
            self.status = "max_runs"
            self.message = f"stopped after {len(self.runs)} runs with the bracket [{self.lower:.6g}, {self.upper:.6g}]"
            return []
        if self.method == INTERPOLATION:
            proposals = self._interpolation_proposals()
            if proposals:
                return proposals
        return [0.5 * (self.lower + self.upper)]

    def _interpolation_proposals(self) -> list[float]:
        """r* ± δ inside the bracket, r* the interpolated root of D_m; empty when there is no usable r*."""
        root = interpolated_root(self.runs, self.lower, self.upper)
        if not (math.isfinite(root) and self.lower < root < self.upper):
            return []
        tolerances = [t for t in (self.tolerance, None if self.relative_tolerance is None else self.relative_tolerance * root)
                      if t is not None]
        step = 0.4 * min(tolerances)
        return [value for value in (root - step, root + step) if self.lower < value < self.upper]

    def record(self, ratio: float, case_id: str, state: str, result: Mapping[str, Any] | None,
               reason: str | None = None) -> None:
        events = (result or {}).get("events") or {}
        statistics = (result or {}).get("statistics") or {}
        rolled = None
        if state == "done":
            try:
                rolled = moved(events, self.criterion, self.horizon, statistics)
            except ValueError as error:
                state, reason = "unusable", str(error)
        self.runs.append({"value": ratio, self.parameter: ratio, "case_id": case_id, "state": state, "rolled": rolled,
                          "t_C1": as_float(events.get("t_C1")), "t_C2": as_float(events.get("t_C2")),
                          "held_moment": as_float(statistics.get(HELD_MOMENT_STATISTIC))})
        if state != "done":
            self.status = "failed"
            self.message = f"run at {self.parameter} = {ratio:.6g} ({case_id}) did not finish: {state}" + (f" ({reason})" if reason else "")
            return
        if not self.lower_checked and ratio == self.lower:
            self.lower_checked = True
            if rolled:
                self.status = "onset_at_lower"
                self.message = f"the grain already moves at the lower end {self.parameter} = {ratio:.6g}: lower the bracket"
        elif not self.upper_checked and ratio == self.upper:
            self.upper_checked = True
            if not rolled and self.status == "running":
                self.status = "no_onset_at_upper"
                if self.criterion == HELD_MOMENT:
                    what = "the held grain's steady moment balance D_m is negative (the flow does not tip it)"
                elif self.criterion == LEFT_POCKET:
                    what = "no leaving its pocket within the release window"
                else:
                    what = f"no rolling within {self.horizon:g} s"
                self.message = f"{what} at the upper end {self.parameter} = {ratio:.6g}: raise the bracket"
        elif rolled:
            self.upper = min(self.upper, ratio)
        else:
            self.lower = max(self.lower, ratio)
        if self.status == "running" and self.lower_checked and self.upper_checked and self.lower >= self.upper:
            self.status = "non_monotone"
            self.message = (f"the grain moves at {self.parameter} = {self.upper:.6g} but not at the larger {self.lower:.6g}: "
                            "no single threshold in the bracket")

    def document(self) -> dict[str, Any]:
        return {"group": self.group, "status": self.status, "message": self.message, "lower": self.lower, "upper": self.upper,
                "tolerance": self.tolerance, "relative_tolerance": self.relative_tolerance, "horizon": self.horizon,
                "parameter": self.parameter, "criterion": self.criterion, "shields_factor": self.shields_factor,
                "method": self.method, "interpolated": self.interpolated(), "runs": self.runs}

    def interpolated(self) -> float:
        """held_moment: the linearly interpolated root of D_m in the final bracket (NaN otherwise) [1]."""
        if self.criterion != HELD_MOMENT or self.status != "converged":
            return math.nan
        return interpolated_root(self.runs, self.lower, self.upper)


def _criterion_and_factor(study: StudySpec, assignment: Mapping[str, Any]) -> tuple[str, float]:
    """The search criterion of a group's case (held protocols → left_pocket) and θ/r = s/(s − 1) H/L (NaN for the wave
    protocols: their r is a mean, not the flow's θ). (The grain's D_gr and protocol for the tables are read from the
    runs' cases by :mod:`mics_study.tables`.)"""
    planned = make_case(study.case, study.case_type, dict(assignment))
    case = planned.case.model_dump(mode="json") if hasattr(planned.case, "model_dump") else dict(planned.case)
    forcing = (case.get("forcing") or {}).get("protocol", "impulsive")
    criterion = LEFT_POCKET if forcing in HELD_PROTOCOLS else ONSET_WITHIN_HORIZON
    if study.search is not None and study.search.criterion is not None:
        if forcing not in HELD_PROTOCOLS:
            raise ValueError(f"search.criterion '{study.search.criterion}' needs forcing.protocol 'hold_release' or "
                             f"'hold_oscillatory', group {dict(assignment)} has '{forcing}'")
        criterion = study.search.criterion
    s = as_float(case.get("specific_gravity"))
    factor = s / (s - 1.0) * as_float(case.get("domain_height")) / as_float(case.get("domain_length")) if s > 1.0 else math.nan
    if forcing in WAVE_PROTOCOLS:
        factor = math.nan
    return criterion, factor


def initial_groups(study: StudySpec) -> list[SearchGroup]:
    assert study.search is not None
    search = study.search
    groups = []
    for assignment in combine_axes(study.sweep):
        criterion, factor = _criterion_and_factor(study, assignment)
        groups.append(SearchGroup(assignment, search.lower, search.upper, search.tolerance, search.horizon, search.max_runs,
                                  search.parameter, criterion, search.relative_tolerance, factor, method=search.method))
    return groups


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
                planned = make_case(study.case, study.case_type, {**group.group, group.parameter: ratio})
                batch.append((group, ratio, planned))
        if not batch:
            break
        unique = list({planned.case_id: planned for _, _, planned in batch}.values())
        outcomes = execute(unique)
        for group, ratio, planned in batch:
            state, result, reason = (tuple(outcomes.get(planned.case_id, ("missing", None))) + (None,))[:3]
            group.record(ratio, planned.case_id, state, result, reason)
        if on_round is not None:
            on_round(groups, unique)
    return groups


def search_document(study: StudySpec, groups: list[SearchGroup]) -> dict[str, Any]:
    return {"study": study.name, "parameter": study.search.parameter if study.search else "pressure_drop_ratio",
            "groups": [group.document() for group in groups]}


def describe(groups: list[SearchGroup]) -> list[str]:
    """One line per group for the CLI."""
    lines = []
    for group in groups:
        label = json.dumps(group.group, sort_keys=True) if group.group else "base case"
        if group.status == "converged":
            shields = ""
            if group.parameter == "pressure_drop_ratio" and math.isfinite(group.shields_factor):
                shields = f", θ_c in [{group.lower * group.shields_factor:.4g}, {group.upper * group.shields_factor:.4g}]"
            name = {"pressure_drop_ratio": "pressure-drop ratio", "forcing.oscillation_amplitude": "wave amplitude"}.get(group.parameter, group.parameter)
            root = group.interpolated()
            if math.isfinite(root):
                shields += f"; D_m = 0 interpolated at {root:.6g}" + (
                    f" (θ_c {root * group.shields_factor:.4g})"
                    if group.parameter == "pressure_drop_ratio" and math.isfinite(group.shields_factor) else "")
            lines.append(f"{label}: critical {name} in [{group.lower:.6g}, {group.upper:.6g}]{shields} "
                         f"(width {group.upper - group.lower:.3g}, {100 * (group.upper - group.lower) / group.upper:.2g} % of the upper end; "
                         f"criterion {group.criterion}) after {len(group.runs)} runs")
        else:
            lines.append(f"{label}: {group.status} after {len(group.runs)} runs — {group.message}")
    return lines


def search_path(study_directory: Path) -> Path:
    return Path(study_directory) / "search.json"
