"""The constrained coupling's sub-grid time scale τ (docs/method.md §8b) against Δt and under grid refinement.

    python validation/sub_grid_time_scale.py [--cells 8 12] [--refined 16 24] [--constant-cells 8 12 16 24]
                                             [--small-step-cells 8] [--paper-case]

* **Held disc in Stokes flow** — the channel frame of ``mics_core.cases.settling_frames`` at Re = 0.1 (the disc held
  midway between two walls moving at U, d/H = 1/8, 2 s), F/(μ U) against Faxén's closed form, on each grid at
  ν Δt/Δx² = κ = 1/12, 1/24, 1/48 with the default τ = Δt and with τ fixed at Δx²/(12 ν) (the κ = 1/12 step), for
  the continuous wall shear (the default) and, at 8 cells per d, the cell one (``--cells``). The ``--refined`` grids
  (default 16 and 24) run κ = 1/12 and 1/24 with τ = Δt only; the ``--constant-cells`` grids (default 8, 12, 16, 24)
  run κ = 1/12 with the larger constants τ ν/Δx² = 1/6 and 1/3; the ``--small-step-cells`` grids (default 8)
  κ = 1/96 and 1/192 with τ = Δt. The committed caches were made before 2026-12-18, when the held path's exact pressure
  solve skipped the solve whenever the predicted faces already met D₀; their drag rings (a period-4-step mode driven
  by that residue, docs/validation.md §7.2a). The exact solve now solves every step and leaves no ring; re-run, four
  of these cases gave the same window means to four decimals. Each value is the **mean over the run's last 10 % of steps,
  rounded down to whole 4-step periods** (1.8–2 s), not the last step; a sampling table gives, for every run, the
  last step, last − mean, the ring's standard deviation about the straight line fitted over that window, and the
  line's change across it (the transient left at 2 s, ≈ −0.027 % of C_d in every run). A cached run of the older
  last-step-only format is recomputed.
  Measured on one core (Dec 2026): 6–84 s per run at 8 cells per d, 32–123 s at 12, 99–187 s at 16, 8.6–9.3 min for
  each κ = 1/12 run at 24 and 17 min for κ = 1/24 there; all 29 runs from scratch 65 min, the 8–16-cell ones 21 min.
* **The paper's case** (``--paper-case``; constrained coupling, 8 cells per d, Δt = 2e-4 s) with τ = Δt, τ = 10 Δt
  and τ = Δx²/(12 ν): the events in √(d/g) and γ_max.

Each finished run is cached as JSON in ``validation/results_sub_grid_time_scale/`` (delete to recompute); the tables go
to ``docs/validation/sub_grid_time_scale.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from mics_core.cases.incipient_motion import IncipientMotionCase, run as run_incipient
from mics_core.cases.settling_frames import (RING_PERIOD, ChannelFrameCase, faxen_drag, faxen_error,
                                             frame_drag_history, trailing_window)
from mics_core.formulas import viscous_time
from mics_core.rigid_constraint import CouplingSettings, WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

HERE = Path(__file__).parent
RESULTS = HERE / "results_sub_grid_time_scale"
REPORT = HERE.parent / "docs" / "validation" / "sub_grid_time_scale.md"
VISCOUS_NUMBERS = (1.0 / 12.0, 1.0 / 24.0, 1.0 / 48.0)
FIXED_TAU_NUMBER = 1.0 / 12.0
"""τ ν/Δx² of the fixed sub-grid time scale: the κ = 1/12 step of each grid."""
UNSTEADY_DRIFT = 1e-3
"""A run whose C_d changed by more than this fraction over its last 10 % is listed as not steady."""
SMALL_VISCOUS_NUMBERS = (1.0 / 96.0, 1.0 / 192.0)
"""Smaller ν Δt/Δx², run with τ = Δt only (``--small-step-cells``): the default scheme as Δt → 0."""
LARGER_TAU_NUMBERS = (1.0 / 6.0, 1.0 / 3.0)
"""Larger sub-grid constants τ ν/Δx², run at κ = 1/12 (``--constant-cells``)."""


def _cached(name: str, compute, current=None) -> dict:
    """``compute()`` with its wall time, cached as ``<name>.json`` (:func:`json_cache.cached_timed`; recomputed when
    ``current(row)`` fails)."""
    return json_cache.cached_timed(RESULTS / f"{name}.json", compute, current=current)


WINDOW_FRACTION = 0.1
"""The Stokes drag is the mean over the run's last 10 % of steps, rounded down to whole ring periods (RING_PERIOD)."""
MEAN_KEY = "error_window_mean"
"""The cache key of that mean; a cached run without it (a last step only, as before) is recomputed."""


def stokes_error(cells: int, viscous_number: float, fixed_tau: bool, wall_shear: WallShearModel,
                 tau_number: float = FIXED_TAU_NUMBER) -> dict:
    """F/(μ U)/Faxén − 1 of the held frame disc at Re = 0.1 over 2 s: its mean over the trailing window
    (``error_window_mean``; :func:`~mics_core.cases.settling_frames.trailing_window`, the last 10 % of the steps
    rounded down to a multiple of RING_PERIOD = 4, whole periods of the drag's ring), the last step's value
    (``error_last_step``); over the window, the slope of the straight line fitted to C_d times the window's N steps
    (``window_trend``, the line's change over N steps — across the window's N − 1 intervals it is (N − 1)/N of that —:
    the window's mean lags the end of the run by about half of it), the ring's standard deviation
    about that line (``ring_std``) and C_d's plain standard deviation (``window_std``, ring and trend), all fractions
    of the mean C_d; and the change of C_d over the last 10 % as a fraction of the last C_d (``drift``), all [1],
    from one run;
    ``fixed_tau``: τ = ``tau_number`` Δx²/ν instead of Δt."""
    suffix = "tau_dt" if not fixed_tau else ("tau_fixed" if tau_number == FIXED_TAU_NUMBER
                                             else f"tau_k{round(1.0 / tau_number)}")
    name = f"stokes_{wall_shear.value}_c{cells}_k{round(1.0 / viscous_number)}_{suffix}"

    def compute():
        spacing = ChannelFrameCase().diameter / cells
        tau = viscous_time(tau_number, spacing, ChannelFrameCase().fluid.kinematic_viscosity) if fixed_tau else None
        case = ChannelFrameCase(cells_per_diameter=cells, reynolds=0.1, duration=2.0, viscous_number=viscous_number,
                                wall_shear=wall_shear, sub_grid_time_scale=tau)
        history = frame_drag_history(case)
        window = trailing_window(history, WINDOW_FRACTION, RING_PERIOD)
        last, change = history[-1], history[-1] - history[int(0.9 * len(history))]
        steps = np.arange(len(window))
        line = np.polyfit(steps, window, 1)  # C_d per step and at the window's first step
        mean = window.mean()
        return {"cells": cells, "viscous_number": viscous_number, "fixed_tau": fixed_tau,
                "wall_shear": wall_shear.value, MEAN_KEY: float(faxen_error(case, mean)),
                "ring_std": float((window - np.polyval(line, steps)).std() / mean),
                "window_std": float(window.std() / mean), "error_last_step": float(faxen_error(case, last)),
                "window_trend": float(line[0] * len(window) / mean),
                "drift": float(change / last), "steps": int(len(history)), "window_steps": int(len(window))}
    return _cached(name, compute, lambda r: MEAN_KEY in r and "window_std" in r)


def _value(row: dict | None) -> str:
    """A table entry [%]: the window mean."""
    return "–" if row is None else f"{100 * row[MEAN_KEY]:+.3f}"


def paper_case(label: str, tau_steps: float | None) -> dict:
    """The paper's case at 8 cells per d with τ = ``tau_steps`` Δt (None: Δx²/(12 ν))."""
    def compute():
        base = IncipientMotionCase()
        spacing = base.particle_diameter / base.cells_per_diameter
        tau = (viscous_time(FIXED_TAU_NUMBER, spacing, base.kinematic_viscosity) if tau_steps is None
               else (None if tau_steps == 1 else tau_steps * base.time_step))
        result = run_incipient(dataclasses.replace(base, coupling=CouplingSettings(sub_grid_time_scale=tau)))
        return {"tau": tau if tau is not None else base.time_step, "events": result.events_normalised,
                "gamma_max": float(result.statistics["gamma_max"])}
    return _cached(f"paper_case_{label}", compute)


def _stokes_table(rows: dict, wall_shear: WallShearModel, cells_list) -> list[str]:
    blockage = 1.0 / ChannelFrameCase().width
    lines = [f"Wall shear `{wall_shear.value}`: F/(μ U) against Faxén's {faxen_drag(blockage):.4f}, minus 1, in %.", "",
             "| cells per d | κ = 1/12 | 1/24, τ = Δt | 1/48, τ = Δt | 1/24, τ = Δx²/(12 ν) | 1/48, τ = Δx²/(12 ν) |",
             "|---|---|---|---|---|---|"]
    for cells in cells_list:
        cols = []
        for kappa, fixed in ((1 / 12, False), (1 / 24, False), (1 / 48, False), (1 / 24, True), (1 / 48, True)):
            row = rows.get((wall_shear, cells, kappa, fixed))
            cols.append(_value(row))
        if any(c != "–" for c in cols):
            lines.append(f"| {cells} | " + " | ".join(cols) + " |")
    return lines + [""]


def _options(args: argparse.Namespace) -> str:
    """The command-line options that reproduce ``args``."""
    grids = [f"--{name.replace('_', '-')} " + " ".join(str(n) for n in getattr(args, name))
             for name in ("cells", "refined", "constant_cells", "small_step_cells")]
    return " ".join(grids + (["--paper-case"] if args.paper_case else []))


def _tau_label(key: tuple) -> str:
    """τ of a run's key (wall shear or "constant", cells, κ or τ ν/Δx², fixed)."""
    if key[0] == "constant":
        return f"Δx²/({round(1 / key[2])} ν)"
    return "Δx²/(12 ν)" if key[3] else "Δt"


def _sampling_table(rows: dict) -> list[str]:
    """Every run's window mean, last step, their difference and the ring's standard deviation."""
    lines = ["Sampling of the drag's ring: each value above is the mean of F/(μ U)/Faxén − 1 over the run's last "
             f"{100 * WINDOW_FRACTION:g} % of steps, rounded down to whole {RING_PERIOD}-step periods of the ring (1.8–2 s). "
             "Here also the last step and the difference last − mean (points of %); the trend, the change across the "
             "window of the straight line fitted to C_d over it (% of the mean C_d: the mean lags the run's end by "
             "about half of it, what is left of the start-up transient at 2 s); and the ring's standard deviation "
             "about that line (% of the mean C_d), what a single step's sample is off by.", "",
             "| wall shear | cells per d | κ | τ | window mean | last step | last − mean | ring std | trend | "
             "window [steps] | wall time [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    order = sorted(rows, key=lambda k: (k[1], k[0] == WallShearModel.CELL, k[0] == "constant", -k[2] if k[0] == "constant"
                                        else 0, -k[2], k[3]))
    for key in order:
        r = rows[key]
        wall = key[0].value if isinstance(key[0], WallShearModel) else "continuous"
        kappa = f"1/{round(1 / r['viscous_number'])}"
        cols = [_value(r), f"{100 * r['error_last_step']:+.3f}", f"{100 * (r['error_last_step'] - r[MEAN_KEY]):+.3f}",
                f"{100 * r['ring_std']:.3f}", f"{100 * r['window_trend']:+.3f}", str(r["window_steps"])]
        lines.append(f"| {wall} | {key[1]} | {kappa} | {_tau_label(key)} | " + " | ".join(cols)
                     + f" | {r.get('wall_time', float('nan')):.0f} |")
    return lines + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[8, 12])
    parser.add_argument("--refined", type=int, nargs="*", default=[16, 24],
                        help="grids run at κ = 1/12 and 1/24 with τ = Δt only (default 16 24)")
    parser.add_argument("--paper-case", action="store_true", help="also the paper's case with three τ")
    parser.add_argument("--small-step-cells", type=int, nargs="*", default=[8],
                        help="grids run with τ = Δt at the smaller κ of SMALL_VISCOUS_NUMBERS (default 8)")
    parser.add_argument("--constant-cells", type=int, nargs="*", default=[8, 12, 16, 24],
                        help="grids run at κ = 1/12 with the larger sub-grid constants τ ν/Δx² of LARGER_TAU_NUMBERS")
    args = parser.parse_args()
    plan = []  # (wall shear or "constant", cells, κ or τ ν/Δx², fixed τ)
    for cells in args.cells:
        for kappa in VISCOUS_NUMBERS:
            plan.append((WallShearModel.CONTINUOUS, cells, kappa, False))
            if kappa != VISCOUS_NUMBERS[0]:
                plan.append((WallShearModel.CONTINUOUS, cells, kappa, True))
    for cells in args.refined:
        plan += [(WallShearModel.CONTINUOUS, cells, 1 / 12, False), (WallShearModel.CONTINUOUS, cells, 1 / 24, False)]
    for cells in args.small_step_cells:
        plan += [(WallShearModel.CONTINUOUS, cells, kappa, False) for kappa in SMALL_VISCOUS_NUMBERS]
    for cells in args.constant_cells:
        plan += [("constant", cells, number, True) for number in LARGER_TAU_NUMBERS]
    for kappa in VISCOUS_NUMBERS:
        plan.append((WallShearModel.CELL, 8, kappa, False))
        if kappa != VISCOUS_NUMBERS[0]:
            plan.append((WallShearModel.CELL, 8, kappa, True))
    # the cheap runs first: by grid, then by step count (a κ = 1/12 run with a larger constant costs one at κ = 1/12)
    plan = sorted(dict.fromkeys(plan), key=lambda k: (k[1], 12 if k[0] == "constant" else round(1 / k[2])))
    rows, constants = {}, {}
    for key in plan:
        kind, cells, number, fixed = key
        if kind == "constant":
            constants[(cells, number)] = rows[key] = stokes_error(cells, 1 / 12, True, WallShearModel.CONTINUOUS,
                                                                  number)
        else:
            rows[key] = stokes_error(cells, number, fixed, kind)
    all_cells = sorted(set(args.cells) | set(args.refined))
    lines = ["# The sub-grid time scale τ: held-disc Stokes drag and the paper's onset",
             "", "Generated by `python validation/sub_grid_time_scale.py " + _options(args) + "` (docs/validation.md §7.2a).",
             "",
             "## Held disc in Stokes flow (channel frame, Re = 0.1, d/H = 1/8, 2 s)", "",
             f"Each value is the mean over the run's last {100 * WINDOW_FRACTION:g} % of steps (whole {RING_PERIOD}-step periods "
             "of the drag's ring, 1.8–2 s), not its last step; the sampling table below gives both. The caches committed with "
             "this report (2026-12-18) were made with the held exact solve skipping the solve when the predicted faces "
             "already met D₀, as it did then (hence the ring); it now solves every step, so runs made from scratch show "
             "no ring; re-run so, four of the cases gave the same window means to four decimals (docs/validation.md "
             "§7.2a).", ""]
    lines += _stokes_table(rows, WallShearModel.CONTINUOUS, all_cells)
    lines += _stokes_table(rows, WallShearModel.CELL, [8])
    small = [(cells, [rows.get((WallShearModel.CONTINUOUS, cells, k, False)) for k in (*VISCOUS_NUMBERS, *SMALL_VISCOUS_NUMBERS)])
             for cells in args.small_step_cells]
    if small:
        numbers = (*VISCOUS_NUMBERS, *SMALL_VISCOUS_NUMBERS)
        lines += ["The default τ = Δt as Δt → 0, wall shear `continuous` (F/(μ U) against Faxén, minus 1, in %):", "",
                  "| cells per d | " + " | ".join(f"κ = 1/{round(1 / k)}" for k in numbers) + " |",
                  "|---|" + "---|" * len(numbers)]
        for cells, found in small:
            lines.append(f"| {cells} | " + " | ".join(_value(r) for r in found) + " |")
        lines.append("")
    if constants:
        lines += ["Sub-grid constant τ ν/Δx² at κ = 1/12, wall shear `continuous` (F/(μ U) against Faxén, minus 1, "
                  "in %; the 1/12 column is the κ = 1/12 run above):", "",
                  "| cells per d | 1/12 | " + " | ".join(f"1/{round(1 / k)}" for k in LARGER_TAU_NUMBERS) + " |",
                  "|---|---|" + "---|" * len(LARGER_TAU_NUMBERS)]
        for cells in args.constant_cells:
            cols = [_value(rows.get((WallShearModel.CONTINUOUS, cells, 1 / 12, False)))]
            cols += [_value(constants[(cells, k)]) for k in LARGER_TAU_NUMBERS]
            lines.append(f"| {cells} | " + " | ".join(cols) + " |")
        lines.append("")
    lines += _sampling_table(rows)
    unsteady = [(key, r) for key, r in rows.items() if abs(r["drift"]) > UNSTEADY_DRIFT]
    lines += ["At κ = 1/12 the two τ are the same scheme (τ = Δt = Δx²/(12 ν)). Largest change of C_d over the last 10 % "
              "of a run (last step against the step at 90 %, so partly the ring): "
              f"{max(abs(r['drift']) for r in rows.values()):.1e} of C_d; above {UNSTEADY_DRIFT:.0e}: "
              + ("; ".join(f"{r['cells']} cells per d, κ = 1/{round(1 / r['viscous_number'])}, τ = {_tau_label(key)}"
                           + f" ({r['drift']:+.1e})" for key, r in unsteady) or "none") + ".", ""]
    if args.paper_case:
        lines += ["## The paper's case (constrained coupling, 8 cells per d, Δt = 2e-4 s)", "",
                  "| τ [s] | t_D | t_D* | t_C1 | t_C2 [√(d/g)] | γ_max |", "|---|---|---|---|---|---|"]
        for label, steps in (("tau_dt", 1), ("tau_10dt", 10), ("tau_grid", None)):
            row = paper_case(label, steps)
            e = row["events"]
            lines.append(f"| {row['tau']:.4g} | {e['t_D']:.4f} | {e['t_D_star']:.4f} | {e['t_C1']:.4f} | "
                         f"{e['t_C2']:.4f} | {row['gamma_max']:.4f} |")
        lines.append("")
    REPORT.write_text("\n".join(lines))
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
