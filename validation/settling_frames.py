"""Galilean checks of the moving-body force (docs/method.md §9.8), and the settling benchmark against its own frame.

    python validation/settling_frames.py [--cells 8 12 16]

* **Periodic box** — a free disc settling in a doubly periodic 5 d box whose mean pressure drop carries its weight,
  and the same disc held: mixture-momentum drift |P|/(W t), and the relative velocities free vs held.
* **Channel frame** — the held disc in the frame of steady settling along an 8 d channel: C_d(Re) and the terminal
  Reynolds number Re_t (secant on C_d(Re) = 2W/(ρ_f U² d)), against the free disc's Re_max in the closed
  sedimentation box at the same resolution (``validation/settling_benchmark.py``'s cached run if present).
* **Stokes limit of the channel frame** — the same frame at Re = 0.1 and 0.2, F/(μ U) = C_d Re/2 against Faxén's
  closed form for a cylinder translating midway between two walls (``--stokes-cells``, default 8 12 16).

Each finished run is cached as JSON in ``validation/results_settling_frames/`` (delete to recompute); the tables go
to ``docs/validation/settling_frames.md``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from mics_core.cases.settling_disc import PUBLISHED_MAXIMUM_REYNOLDS, SettlingDiscCase, run as run_box
from mics_core.cases.settling_frames import (ChannelFrameCase, PeriodicSettlingCase, faxen_drag, faxen_error,
                                             frame_drag_coefficient, required_drag_coefficient, run_periodic,
                                             terminal_reynolds)
from mics_core.rigid_constraint import WallShearModel
from mics_core.scene import Motion

CELL = WallShearModel.CELL
"""The wall shear of every run here: the cached runs and the committed table are the cell model's (the core's default
before docs/validation.md §7.0)."""

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

HERE = Path(__file__).parent
RESULTS = HERE / "results_settling_frames"
BOX_RESULTS = HERE / "results_settling"
REPORT = HERE.parent / "docs" / "validation" / "settling_frames.md"


def _cached(name: str, compute) -> dict:
    """``compute()`` with its wall time, cached as ``<name>.json`` (:func:`json_cache.cached_timed`)."""
    return json_cache.cached_timed(RESULTS / f"{name}.json", compute)


def periodic_pair(cells: int) -> dict:
    def compute():
        free = run_periodic(PeriodicSettlingCase(wall_shear=CELL, cells_per_diameter=cells, motion=Motion.FREE,
                                                 duration=3.0))
        held = run_periodic(PeriodicSettlingCase(wall_shear=CELL, cells_per_diameter=cells, motion=Motion.FIXED,
                                                 duration=8.0, initial_velocity=(0.0, 0.081)))
        drift = [float(np.hypot(*free.momentum[int(np.argmin(np.abs(free.time - t)))]) / (free.weight * t))
                 for t in (1.0, 2.0, 3.0)]
        settling = np.abs(free.relative_velocity[:, 1]) > 0.5 * free.relative_velocity[-1, 1]
        spin = float((np.abs(free.angular_velocity[settling]) * free.case.diameter
                      / np.abs(free.relative_velocity[settling, 1])).max())
        tail = held.relative_velocity[-len(held.time) // 5, 1]
        return dict(cells=cells, drift=drift, free=float(free.relative_velocity[-1, 1]),
                    held=float(held.relative_velocity[-1, 1]),
                    held_change=float(abs(held.relative_velocity[-1, 1] - tail) / held.relative_velocity[-1, 1]),
                    spin=spin, lateral=float(np.abs(free.velocity[:, 0]).max() / free.relative_velocity[-1, 1]))
    return _cached(f"periodic_c{cells}", compute)


def channel_frame(cells: int) -> dict:
    def compute():
        case = ChannelFrameCase(wall_shear=CELL, cells_per_diameter=cells)
        reynolds, runs = terminal_reynolds(case)
        at_published, _ = frame_drag_coefficient(ChannelFrameCase(wall_shear=CELL, cells_per_diameter=cells,
                                                                  reynolds=PUBLISHED_MAXIMUM_REYNOLDS))
        return dict(cells=cells, terminal_reynolds=reynolds, runs=runs, drag_at_published=at_published)
    return _cached(f"channel_frame_c{cells}", compute)


def stokes_limit(cells: int, reynolds: float, duration: float = 3.0) -> dict:
    def compute():
        drag, change = frame_drag_coefficient(ChannelFrameCase(wall_shear=CELL, cells_per_diameter=cells,
                                                               reynolds=reynolds, duration=duration))
        return dict(cells=cells, reynolds=reynolds, duration=duration, drag=drag, change=change)
    return _cached(f"stokes_c{cells}_re{reynolds:g}", compute)


def closed_box(cells: int) -> dict:
    cached = BOX_RESULTS / f"constrained_c{cells}_k12_o0.json"
    if json_cache.reuse(cached):
        return json.loads(cached.read_text())

    def compute():
        r = run_box(SettlingDiscCase(wall_shear=CELL, cells_per_diameter=cells))
        return dict(cells=cells, maximum_reynolds=r.maximum_reynolds, time_of_maximum=r.time_of_maximum)
    return _cached(f"closed_box_c{cells}", compute)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[8, 12, 16])
    parser.add_argument("--stokes-cells", type=int, nargs="+", default=[8, 12, 16])
    args = parser.parse_args()
    lines = ["# The moving-body force in its own frame (docs/method.md §9.8)", "",
             "Regenerate: `python validation/settling_frames.py` (cached runs in `validation/results_settling_frames/`).",
             "Disc and fluid of the sedimentation benchmark (d = 2.5 mm, σ = 1250 kg/m³, ρ_f = 1000 kg/m³, "
             "ν = 1e-5 m²/s), ν Δt/Δx² = 1/12, constrained coupling.", "",
             "### Periodic box (5 d × 5 d, ΔP_y L_x = W)", "",
             "| cells per d | |P|/(W t) at 1 / 2 / 3 s | w free (3 s) [m/s] | w held (8 s) [m/s] | free / held − 1 "
             "| held change, last 20 % | max |ω| d/|w| | max |v_x|/|w| | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n in args.cells:
        r = periodic_pair(n)
        lines.append(f"| {n} | {' / '.join(f'{100 * x:.2f} %' for x in r['drift'])} | {r['free']:.5f} | {r['held']:.5f} "
                     f"| {100 * (r['free'] / r['held'] - 1):+.2f} % | {r['held_change']:.1e} | {r['spin']:.1e} "
                     f"| {r['lateral']:.1e} | {r['wall_time']:.0f} |")
    lines += ["", "### Channel frame (held disc, walls and inflow at U, 8 d wide, inlet 8 d below, outflow 16 d above)",
              "", "Terminal Reynolds number Re_t where C_d(Re) ½ ρ_f U² d = W, against the free disc's Re_max in the "
              f"closed box (published {PUBLISHED_MAXIMUM_REYNOLDS}).", "",
              "| cells per d | C_d @ Re tried | Re_t (frame) | Re_max (closed box, free) | box / frame − 1 "
              f"| frame C_d at Re {PUBLISHED_MAXIMUM_REYNOLDS} | wall [s] |",
              "|---|---|---|---|---|---|---|"]
    frames = []
    for n in args.cells:
        f = channel_frame(n)
        b = closed_box(n)
        frames.append(f["terminal_reynolds"])
        tried = ", ".join(f"{c:.4f} @ {r:.3g}" for r, c in f["runs"])
        lines.append(f"| {n} | {tried} | {f['terminal_reynolds']:.3f} | {b['maximum_reynolds']:.3f} | "
                     f"{100 * (b['maximum_reynolds'] / f['terminal_reynolds'] - 1):+.2f} % | {f['drag_at_published']:.4f} "
                     f"| {f['wall_time']:.0f} |")
    implied = required_drag_coefficient(ChannelFrameCase(reynolds=PUBLISHED_MAXIMUM_REYNOLDS))
    lines += ["", f"The published Re_max = {PUBLISHED_MAXIMUM_REYNOLDS} would need C_d = {implied:.3f} at Re "
                  f"{PUBLISHED_MAXIMUM_REYNOLDS} (drag = submerged weight at the speed maximum)."]
    if len(frames) >= 3:
        a, b, c = frames[-3:]
        if (a - b) * (b - c) > 0:
            lines.append(f"Re_t increments {b - a:+.3f} / {c - b:+.3f} between the last three resolutions.")
    frame = ChannelFrameCase()
    blockage = 1.0 / frame.width
    reference = faxen_drag(blockage)
    lines += ["", f"### Stokes limit of the channel frame (Re → 0, d/H = 1/{frame.width})", "",
              f"F/(μ U) = C_d Re/2 of the held disc against Faxén's closed form {reference:.5f} for a cylinder "
              "translating midway between two walls in fluid at rest (`mics_core.cases.settling_frames.faxen_drag`). "
              "By the fore–aft symmetry the inertial correction is O(Re²): compare Re = 0.1 and 0.2.", "",
              "| cells per d | Re | F/(μ U) | against Faxén | C_d change, last 10 % | wall [s] |",
              "|---|---|---|---|---|---|"]
    errors = []
    for n in args.stokes_cells:
        for reynolds in ((0.1, 0.2) if n == args.stokes_cells[0] else (0.1,)):
            r = stokes_limit(n, reynolds)
            value = r["drag"] * reynolds / 2.0
            error = faxen_error(ChannelFrameCase(reynolds=reynolds), r["drag"])  # the frame's width: the default's
            if reynolds == 0.1:
                errors.append((n, error))
            lines.append(f"| {n} | {reynolds:g} | {value:.5f} | {100 * error:+.2f} % "
                         f"| {r['change'] / r['drag']:+.1e} | {r['wall_time']:.0f} |")
    if len(errors) >= 2:
        orders = [math.log(abs(e0 / e1)) / math.log(n1 / n0) for (n0, e0), (n1, e1) in zip(errors, errors[1:])
                  if e0 * e1 > 0]
        if orders:
            lines.append("")
            lines.append("Observed order of the error at Re = 0.1: " + " / ".join(f"{p:.2f}" for p in orders) + ".")
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text("\n".join(lines) + "\n")
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
