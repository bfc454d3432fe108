"""Grid convergence of the rolling onset in the paper's case (issue 4; docs/method.md §8, §8a).

Runs the paper's case (r = 1.02, Δt = 2e-4 s fixed so that only the space discretisation changes)
at 8, 12, 16 and 24 cells per diameter with the constrained coupling (the default) and with the paper's order
(both gravity placements, docs/method.md §2), and writes a markdown
table of t_D, t_D*, C1, C2 (normalised by √(d/g)), γ statistics and the onset state, with the
Richardson extrapolation / GCI (Celik et al. 2008, safety factor 1.25) from the three finest grids.

    python validation/onset_convergence.py [--out docs/validation/onset_convergence.md]
    python validation/onset_convergence.py --resolutions 8 12 16 24 32 48 64 --scheme constrained \
        --out docs/validation/onset_convergence_fine.md
    python validation/onset_convergence.py --resolutions 16 24 32 48 64 --scheme constrained \
        --settling-hold-time 10 --out docs/validation/onset_convergence_settled.md
    python validation/onset_convergence.py --resolutions 8 12 16 24 32 48 64 --scheme constrained \
        --settling-hold-time 10 --asperity-height 0.025 --out docs/validation/onset_convergence_asperities.md

Time step (both limits: the same resolutions at several Δt, with the default τ = Δt and with the sub-grid time scale
fixed, ``CouplingSettings.sub_grid_time_scale``, docs/method.md §8b):

    python validation/onset_convergence.py --resolutions 8 16 --scheme constrained --settling-hold-time 10 \
        --asperity-height 0.025 --time-steps 2e-4 1e-4 5e-5 [--sub-grid-time-scale 2e-4] \
        --out docs/validation/onset_time_step[_sub_grid].md

``--wall-shear continuous`` runs the core's default wall shear (docs/validation.md §7.0); the committed tables are
the cell model's, this script's default. ``--settling-hold-time`` is how long [√(d/g)] the grain must stay at rest before the forcing starts (default 1, the
case's). ``--asperity-height`` [d] gives the contacts an asperity height h (``ContactParameters.asperity_height``,
docs/method.md §6): the grain then rests 2h clear of its supports, and the pore under it is open. Each run is cached as JSON in ``validation/results_coupling/`` (``onset_*.json``), so resolutions can be run
by separate processes and tabled together.

About 5 minutes on one core for the default set; the finer constrained series about 15 minutes more.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np

from mics_core.cases.incipient_motion import IncipientMotionCase, SettlingSettings, run
from mics_core.coupling import CouplingScheme
from mics_core.parameters import ContactParameters
from mics_core.parameters import GravityPlacement
from mics_core.rigid_constraint import CouplingSettings, WallShearModel
from mics_study.extract import grid_convergence

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

RESOLUTIONS = (8, 12, 16, 24)
VARIANTS = ((CouplingScheme.CONSTRAINED, GravityPlacement.PARTICLE_EQUATION),
            (CouplingScheme.PAPER, GravityPlacement.PARTICLE_EQUATION),
            (CouplingScheme.PAPER, GravityPlacement.GRID))


def _lift_before_onset(result) -> tuple[float, float]:
    """(min F_L/F_G before C1, first time after that minimum at which F_L turns positive [√(d/g)])."""
    ts = result.time_series
    t = np.asarray(ts["time"]) / result.setup.time_scale
    lift = np.asarray(ts["lift_normalised"])
    c1 = result.events_normalised["t_C1"]
    before = t <= c1 if math.isfinite(c1) else np.ones_like(t, dtype=bool)
    k = int(np.argmin(np.where(before, lift, np.inf)))
    later = np.nonzero((np.arange(t.size) > k) & (lift > 0.0))[0]
    return float(lift[k]), (float(t[later[0]]) if later.size else math.nan)
EVENTS = ("t_D", "t_D_star", "t_C1", "t_C2")
DEFAULT_TIME_STEP = IncipientMotionCase().time_step
"""Δt of the paper's case [s] (2e-4); other values run the same forcing duration (2000 steps of it)."""
RESULTS = Path(__file__).parent / "results_coupling"


def measure(cells: int, scheme: CouplingScheme, placement: GravityPlacement, hold_time: float,
            asperity_height: float = 0.0, time_step: float = DEFAULT_TIME_STEP,
            sub_grid_time_scale: float | None = None, wall_shear: WallShearModel = WallShearModel.CELL) -> dict:
    """Events, γ statistics and the onset state of one run (cached); ``asperity_height`` in d, ``time_step`` [s],
    ``sub_grid_time_scale`` τ [s] and ``wall_shear`` of the constrained coupling (None: τ = Δt; the tables of
    docs/validation.md §7.5 are the cell model's, the default when they were made, so CELL stays this script's
    default and names the files without a suffix; the continuous default of the core adds ``_continuous``)."""
    tag = f"_asperity{asperity_height:g}" if asperity_height else ""
    if time_step != DEFAULT_TIME_STEP:
        tag += f"_dt{time_step:g}"
    if sub_grid_time_scale is not None:
        tag += f"_tau{sub_grid_time_scale:g}"
    if wall_shear is not WallShearModel.CELL:
        tag += f"_{wall_shear.value}"
    path = RESULTS / f"onset_{scheme.value}_{placement.value}_c{cells}_hold{hold_time:g}{tag}.json"
    if json_cache.reuse(path):
        return json.loads(path.read_text())
    contact = ContactParameters(asperity_height=asperity_height * IncipientMotionCase().particle_diameter)
    result = run(IncipientMotionCase(cells_per_diameter=cells, gravity_placement=placement, coupling_scheme=scheme,
                                     settling=SettlingSettings(hold_time=hold_time), contact=contact,
                                     time_step=time_step, forcing_steps=round(2000 * DEFAULT_TIME_STEP / time_step),
                                     coupling=CouplingSettings(sub_grid_time_scale=sub_grid_time_scale,
                                                               wall_shear=wall_shear)))
    lift_min, lift_positive = _lift_before_onset(result)
    st = result.statistics
    row = dict(events={e: result.events_normalised[e] for e in EVENTS},
               statistics={k: st[k] for k in ("gamma_mean", "gamma_max", "onset_reference_velocity", "onset_reynolds",
                                              "onset_shields")},
               settled_criterion=float(result.time_series["rolling_criterion"][0]),
               settled_lift=float(result.time_series["lift_normalised"][0]), lift_min=lift_min,
               lift_positive=lift_positive)
    json_cache.write(path, row)
    return row


def _fmt(value: float, digits: int = 3) -> str:
    return "—" if not math.isfinite(value) else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/validation/onset_convergence.md"))
    parser.add_argument("--resolutions", type=int, nargs="+", default=list(RESOLUTIONS), help="cells per diameter")
    parser.add_argument("--scheme", choices=[s.value for s in CouplingScheme], action="append",
                        help="only these couplings (default: all variants)")
    parser.add_argument("--settling-hold-time", type=float, default=SettlingSettings().hold_time,
                        help="time at rest before the forcing [√(d/g)]")
    parser.add_argument("--asperity-height", type=float, default=0.0,
                        help="contact asperity height h [d] (default 0: the discs touch)")
    parser.add_argument("--time-steps", type=float, nargs="+", default=[DEFAULT_TIME_STEP],
                        help="Δt [s], each at every resolution (default the paper's 2e-4; the forcing lasts as long as "
                             "2000 of its steps)")
    parser.add_argument("--sub-grid-time-scale", type=float, default=None,
                        help="τ [s] of the constrained coupling's sub-grid terms (default τ = Δt)")
    parser.add_argument("--wall-shear", choices=[m.value for m in WallShearModel], default=WallShearModel.CELL.value,
                        help="the constrained coupling's wall-shear model (default cell, the model of the committed "
                             "tables; the core's default is continuous, docs/validation.md §7.0)")
    args = parser.parse_args()
    resolutions = sorted(args.resolutions)
    variants = [v for v in VARIANTS if not args.scheme or v[0].value in args.scheme]
    lines = ["| coupling | placement | d/Δx | Δt [s] | t_D | t_D* | C1 | C2 | γ mean | γ max | U_ref at C1 [m/s] | Re at C1 | Shields at C1 | settled D/F_G | settled F_L/F_G | min F_L/F_G before C1 | F_L > 0 again at |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    gci_lines = ["| coupling | placement | Δt [s] | event | observed order | extrapolated | GCI (fine, order ≤ 1) | convergence |", "|---|---|---|---|---|---|---|---|"]
    for (scheme, placement), dt in itertools.product(variants, args.time_steps):
        table = {}
        for n in resolutions:
            r = measure(n, scheme, placement, args.settling_hold_time, args.asperity_height, dt,
                        args.sub_grid_time_scale, WallShearModel(args.wall_shear))
            ev, st = r["events"], r["statistics"]
            table[n] = ev
            lines.append(
                f"| {scheme.value} | {placement.value} | {n} | {dt:g} | " + " | ".join(_fmt(ev[e]) for e in EVENTS)
                + f" | {_fmt(st['gamma_mean'], 4)} | {_fmt(st['gamma_max'], 4)} | {_fmt(st['onset_reference_velocity'])}"
                f" | {_fmt(st['onset_reynolds'], 0)} | {_fmt(st['onset_shields'])} | {_fmt(r['settled_criterion'])}"
                f" | {_fmt(r['settled_lift'], 4)} | {_fmt(r['lift_min'])} | {_fmt(r['lift_positive'])} |")
            print(lines[-1], flush=True)
        for event in EVENTS:
            gc = grid_convergence(resolutions, [table[n][event] for n in resolutions], formal_order=1.0)
            gci_lines.append(f"| {scheme.value} | {placement.value} | {dt:g} | {event} | {_fmt(gc['observed_order'], 2)} | {_fmt(gc['extrapolated'])}"
                             f" | {_fmt(100 * gc['gci_fine'], 1)} % | {gc['convergence']} |")
            print(gci_lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    finest = ", ".join(str(n) for n in resolutions[-3:])
    tau = "τ = Δt" if args.sub_grid_time_scale is None else f"τ = {args.sub_grid_time_scale:g} s"
    header = (f"Event times in t/√(d/g); each Δt at every resolution; sub-grid time scale {tau}; the grain at rest for "
              f"{args.settling_hold_time:g} √(d/g) before the forcing; contact asperity height {args.asperity_height:g} d"
              + (f"; Richardson/GCI from {finest} cells per diameter." if len(resolutions) >= 3 else "."))
    command = " ".join(["python validation/onset_convergence.py"] + sys.argv[1:])
    text = f"Regenerate: `{command}`.\n\n" + header + "\n\n" + "\n".join(lines) + "\n"
    if len(resolutions) >= 3:  # Richardson needs three grids
        text += "\n" + "\n".join(gci_lines) + "\n"
    args.out.write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
