"""Fixed-cylinder validation: the paper's Fig. 1 (C_d vs Re), blockage, grid and density studies.

One command regenerates everything (runs that already have a result file are skipped)::

    python validation/drag_curve.py --out docs/                      # all groups, then the report
    python validation/drag_curve.py --out docs/ --group density      # one group
    python validation/drag_curve.py --out docs/ --report-only        # tables + figure from what finished

Each run is a :class:`mics_core.cases.fixed_cylinder.FixedCylinderCase`; its summary and (sub-sampled)
C_d, C_l time series go to ``validation/results/<name>.json``. The report writes
``<out>/validation_drag_tables.md`` (all tables; the key ones are in docs/validation.md §4) and
``<out>/figures/fig1_drag.png``.

Groups (see docs/validation.md §4 for why these sizes):

* ``density``  — Re = 40, σ/ρ_f = 2.5, 10, 1000, 20 and 10 cells per d, 10 d/U (docs/method.md §8a).
* ``scheme``   — the same with ``CouplingScheme.RIGID_PREDICTOR``.
* ``blockage`` — Re = 20 and 40 at 10 cells per d, H = 16, 32, 64 d (upstream 8 d, downstream 16 d),
  plus the inlet distance (upstream 16 d) at Re = 40, H = 32 d.
* ``steady``   — Re = 20, 40 at 20 cells per d in H = 24 d (upstream 8 d, downstream 16 d).
* ``shedding``, ``shedding200`` — Re = 100, 200 at 20 cells per d, H = 24 d (downstream 20 d), with a
  one-off transverse velocity kick behind the cylinder to start the shedding.
* ``low``      — Re = 10 at 10 cells per d in a 32 d × 32 d box (upstream 16 d); Re = 1, 2, 5 at 10 cells
  per d in the 8+16 × 16 d box (shorter runs: at κ = 0.1 one d/U costs 1000 steps at Re = 1).
* ``lowdomain`` — Re = 1, 2 in a 16+16 × 32 d box: the domain effect at low Re.
* ``inlet``    — the inlet distance: Re = 40 and 20 with upstream 16 d at 20 cells per d (H = 24 d), and at
  10 cells per d upstream 16 d (Re = 20) and 24 d (Re = 40) with H = 32 d.
* ``grid``     — Re = 40 at 15 cells per d in the 8+16 × 24 d domain; with the 10 and 20 cells per d
  runs of the same domain this is the grid-convergence table.
* ``grid40``   — the same at 40 cells per d (0.92 M cells, 20 d/U; 43 min on one core).
* ``domain40``, ``domain20`` — at 10 cells per d, the inlet (24, 32, 48 d), outflow (16, 32 d) and wall (H = 32,
  48, 64, 96 d) distances one at a time: what the final box leaves out.
* ``final``    — Re = 40 and 20 at 20 cells per d in the 24+16 × 48 d box (0.77 M cells; 26 and 35 min on one
  core): the runs compared with Dennis & Chang and Fornberg (``--only`` runs one of them, e.g. one per core).

Time steps: Δt = min(C Δx/U, κ Δx²/ν), C = 0.3, κ = 0.1 (mics_core.cases.fixed_cylinder explains the
combined stability limit; κ = 0.2 was tried for Re < 10 and blew up within 30 steps).

Coupling: every run uses the paper's order (``CouplingScheme.PAPER``; ``scheme``: RIGID_PREDICTOR), as all the
cached results in ``validation/results/`` do — these tables are the paper's Fig. 1, its eq. (15) beside the
momentum exchange. The cases' default is now the constrained coupling (docs/validation.md §7), whose held-body
force is checked against the control-volume balance and the walled-channel benchmark there; the cache names do
not carry the scheme, so the scheme is pinned here rather than taken from the default.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from mics_core.cases.fixed_cylinder import FixedCylinderCase, run, white_drag, williamson_strouhal
from mics_core.coupling import CouplingScheme
from mics_core.rigid_constraint import WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

# published references (docs/method.md §9.4 names them; their values are the table of docs/validation.md §4.2;
# Williamson 1988 fit)
DENNIS_CHANG = {5: 4.116, 10: 2.846, 20: 2.045, 40: 1.522}
FORNBERG = {20: 2.00, 40: 1.498}


def _case(re, cells, up, down, height, **kw) -> FixedCylinderCase:
    kappa = 0.1  # κ = 0.2 at Re < 10 blew up within 30 steps (Courant guard), see docs/validation.md §4
    duration = kw.pop("duration")
    kw.setdefault("coupling_scheme", CouplingScheme.PAPER)  # the cached runs' scheme (module docstring)
    kw.setdefault("wall_shear", WallShearModel.CELL)  # the cached constrained runs' model (docs/validation.md §7.0)
    return FixedCylinderCase(reynolds=float(re), cells_per_diameter=cells, upstream=up, downstream=down,
                             height=height, viscous_number=kappa, courant_number=0.3, duration=duration,
                             averaging_window=kw.pop("window", 5.0), **kw)


def groups() -> dict[str, dict[str, FixedCylinderCase]]:
    """Named runs per group, in run order."""
    g: dict[str, dict[str, FixedCylinderCase]] = {}
    g["density"] = {f"density_re40_c{c}_s{s:g}": _case(40, c, 8, 16, 16, density_ratio=s, duration=10.0, window=1.0)
                    for c in (10, 20) for s in (2.5, 10.0, 1000.0)}
    g["scheme"] = {f"density_rp_re40_c{c}_s{s:g}": _case(40, c, 8, 16, 16, density_ratio=s, duration=10.0, window=1.0,
                                                       coupling_scheme=CouplingScheme.RIGID_PREDICTOR)
                   for c in (10, 20) for s in (2.5, 10.0, 1000.0)}
    g["blockage"] = {f"blockage_re{re}_c10_h{h}": _case(re, 10, 8, 16, h, duration=40.0 if re == 40 else 30.0)
                     for re in (40, 20) for h in (16, 24, 32, 64)}
    g["blockage"]["blockage_re40_c10_h32_up16"] = _case(40, 10, 16, 16, 32, duration=40.0)
    g["steady"] = {f"curve_re{re}_c20_h24": _case(re, 20, 8, 16, 24, duration=40.0 if re == 40 else 25.0)
                   for re in (40, 20)}
    g["shedding"] = {"curve_re100_c20_h24": _case(100, 20, 8, 20, 24, duration=80.0, window=30.0,
                                                  initial_perturbation=0.5)}
    low = {"curve_re10_c10_h32": _case(10, 10, 16, 16, 32, duration=30.0, window=2.0)}
    for re, dur in ((5, 12.0), (2, 8.0), (1, 6.0)):  # smaller box: κ = 0.1 makes low Re expensive
        low[f"curve_re{re}_c10_h16"] = _case(re, 10, 8, 16, 16, duration=dur, window=1.0)
    g["low"] = low
    g["lowdomain"] = {f"lowre_re{re}_c10_up16_h32": _case(re, 10, 16, 16, 32, duration=dur, window=1.0)
                      for re, dur in ((2, 8.0), (1, 6.0))}
    g["shedding200"] = {"curve_re200_c20_h24": _case(200, 20, 8, 20, 24, duration=60.0, window=20.0,
                                                     initial_perturbation=0.5)}
    g["inlet"] = {"inlet_re40_c20_up16_h24": _case(40, 20, 16, 16, 24, duration=40.0),
                  "inlet_re20_c10_up16_h32": _case(20, 10, 16, 16, 32, duration=30.0),
                  "inlet_re20_c20_up16_h24": _case(20, 20, 16, 16, 24, duration=25.0),
                  "inlet_re40_c10_up24_h32": _case(40, 10, 24, 16, 32, duration=40.0)}
    # grid convergence on the 8+16 × 24 d domain: 10 and 20 cells/d are blockage_re40_c10_h24, curve_re40_c20_h24
    g["grid"] = {"grid_re40_c15_h24": _case(40, 15, 8, 16, 24, duration=40.0)}
    # 40 cells/d: 0.92 M cells, 43 min on one core (measured) for 20 d/U. Not steady by then (C_d(mx) still
    # falls ≈ 0.1 % per 4 d/U at 36 d/U in the 20-cell run), so the grid table compares all at t = 20 d/U
    g["grid40"] = {"grid_re40_c40_h24": _case(40, 40, 8, 16, 24, duration=20.0)}
    # Re 20 and 40 at 20 cells per d in the domain the 10-cell domain study calls for (docs/validation.md §4)
    g["final"] = {f"final_re{re}_c20_up24_dn16_h48": _case(re, 20, 24, 16, 48, duration=dur)
                  for re, dur in ((40, 40.0), (20, 30.0))}
    # the remaining domain effects at 10 cells per d, beyond the 24+16 × 32 d box (inlet_re40_c10_up24_h32):
    # inlet distance 32 d, outflow distance 32 d, height 48 d — one at a time
    for re, dur in ((40, 40.0), (20, 30.0)):  # 30 d/U at Re 20: same 1500 steps as 20 d/U at Re 40
        g[f"domain{re}"] = {f"domain_re{re}_c10_up{up}_dn{dn}_h{h}": _case(re, 10, up, dn, h, duration=dur)
                            for up, dn, h in ((24, 16, 32), (32, 16, 32), (24, 32, 32), (24, 16, 48),
                                              (24, 16, 64), (24, 16, 96), (48, 16, 96))
                            if not (re == 40 and (up, dn, h) == (24, 16, 32))}
    return g


def _save(name: str, result) -> None:
    stride = max(1, result.steps // 4000)
    data = dict(name=name, summary=result.summary(), grid=[result.grid.nx, result.grid.ny],
                max_pressure_iterations=result.max_pressure_iterations,
                time=result.time[::stride].tolist(), drag=result.drag_coefficient[::stride].tolist(),
                lift=result.lift_coefficient[::stride].tolist(),
                drag_momentum_exchange=result.drag_coefficient_momentum_exchange[::stride].tolist())
    json_cache.write(RESULTS / f"{name}.json", data, indent=None)


def load() -> dict[str, dict]:
    """All finished results by name."""
    return {p.stem: json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))}


def run_groups(names: list[str], only: list[str] | None = None) -> None:
    """Run every case of the named groups that has no result yet (``only``: just these run names)."""
    all_groups = groups()
    for gname in names:
        for name, case in all_groups[gname].items():
            if only and name not in only:
                continue
            if json_cache.reuse(RESULTS / f"{name}.json"):
                print(f"[skip] {name}", flush=True)
                continue
            print(f"[run ] {name}: {case.steps()} steps, Δt = {case.resolved_time_step():.4g} s", flush=True)
            t0 = time.perf_counter()
            try:
                result = run(case)
            except Exception as exc:  # record the failure, go on with the others
                print(f"[FAIL] {name}: {exc}", flush=True)
                RESULTS.mkdir(parents=True, exist_ok=True)
                (RESULTS / f"{name}.failed").write_text(str(exc))
                continue
            _save(name, result)
            s = result.summary()
            print(f"[done] {name}: C_d = {s['drag']:.4f} (mx {s['drag_momentum_exchange']:.4f}), drift "
                  f"{s['drag_drift']:.2e}, St = {s['strouhal']:.4f}, {time.perf_counter() - t0:.0f} s", flush=True)


# ------------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------------
def _fmt(x, digits=4):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def report(out: Path) -> str:
    res = load()
    lines: list[str] = []

    def row(cells):
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")

    def table(title, header, rows):
        lines.append(f"\n**{title}**\n")
        row(header)
        row(["---"] * len(header))
        for r in rows:
            row(r)

    def ref(re):
        return DENNIS_CHANG.get(re), FORNBERG.get(re)

    # main curve
    curve = sorted((v for k, v in res.items()
                    if k.startswith(("curve_", "inlet_re40_c20", "inlet_re20_c20", "lowre_", "final_"))),
                   key=lambda v: (v["summary"]["reynolds"], v["summary"]["upstream"]))
    rows = []
    for v in curve:
        s = v["summary"]
        re = int(round(s["reynolds"]))
        dc, fb = ref(re)
        w = float(white_drag(re))
        rows.append([re, s["cells_per_diameter"], f"{s['upstream']:g}+{s['downstream']:g} × {s['height']:g}",
                     _fmt(s["blockage"], 3), _fmt(s["drag"]), _fmt(s["drag_momentum_exchange"]),
                     _fmt(s.get("drag_control_volume_2d")), _fmt(dc), _fmt(fb),
                     _fmt(100 * (s["drag"] / dc - 1), 3) if dc else "–",
                     _fmt(100 * (s["drag"] / fb - 1), 3) if fb else "–",
                     _fmt(100 * (s["drag_momentum_exchange"] / dc - 1), 3) if dc else "–",
                     _fmt(100 * (s["drag_momentum_exchange"] / fb - 1), 3) if fb else "–",
                     _fmt(w), _fmt(100 * (s["drag"] / w - 1), 3), _fmt(100 * (s["drag_momentum_exchange"] / w - 1), 3),
                     _fmt(s["drag_drift"], 2),
                     _fmt(s["strouhal"]), f"{s['wall_time']:.0f}"])
    table("C_d vs Re (eq. 15 force; mx = momentum-exchange force, docs/method.md §8a)",
          ["Re", "cells/d", "domain (up+down × H) [d]", "d/H", "C_d", "C_d (mx)", "C_d (cv, 2 d box)", "Dennis & Chang", "Fornberg",
           "vs D&C [%]", "vs Fornberg [%]", "mx vs D&C [%]", "mx vs Fornberg [%]", "White", "vs White [%]",
           "mx vs White [%]", "drift", "St", "wall [s]"], rows)

    # unsteady
    rows = []
    for v in curve:
        s = v["summary"]
        if s["reynolds"] >= 60:
            st_ref = float(williamson_strouhal(s["reynolds"]))
            rows.append([int(s["reynolds"]), _fmt(s["drag"]), _fmt(s["lift_amplitude"]), _fmt(s["strouhal"]),
                         _fmt(s["strouhal_fft"]), _fmt(st_ref), _fmt(100 * (s["strouhal"] / st_ref - 1), 3)])
    if rows:
        table("Shedding (averaging window at the end of the run)",
              ["Re", "mean C_d", "C_l amplitude", "St (zero crossings)", "St (FFT)", "Williamson", "gap [%]"], rows)

    # blockage
    rows = []
    for k, v in sorted(res.items()):
        if k.startswith(("blockage_", "lowre_", "curve_", "inlet_", "grid_", "domain_", "final_")):
            s = v["summary"]
            rows.append([k, int(s["reynolds"]), s["cells_per_diameter"], s["upstream"], s["downstream"], s["height"],
                         _fmt(s["blockage"], 3), _fmt(s["drag"]), _fmt(s["drag_momentum_exchange"]),
                         _fmt(s.get("drag_control_volume_2d")), _fmt(s["drag_drift"], 2)])
    table("Domain-size (blockage) study", ["run", "Re", "cells/d", "upstream [d]", "downstream [d]", "H [d]", "d/H",
                                           "C_d", "C_d (mx)", "C_d (cv)", "drift"], rows)

    # the remaining domain effects at 10 cells per d, one distance at a time, against the 24+16 × 32 d box
    rows = []
    for re in (20, 40):
        base_name = "domain_re20_c10_up24_dn16_h32" if re == 20 else "inlet_re40_c10_up24_h32"
        if base_name not in res:
            continue
        base = res[base_name]["summary"]["drag_momentum_exchange"]
        for k, v in sorted(res.items(), key=lambda kv: (kv[1]["summary"]["upstream"], kv[1]["summary"]["downstream"],
                                                        kv[1]["summary"]["height"])):
            s = v["summary"]
            if (k.startswith("domain_") or k == base_name) and int(s["reynolds"]) == re and s["cells_per_diameter"] == 10:
                rows.append([re, f"{s['upstream']:g}+{s['downstream']:g} × {s['height']:g}", _fmt(s["drag"]),
                             _fmt(s["drag_momentum_exchange"]), _fmt(100 * (s["drag_momentum_exchange"] / base - 1), 3),
                             _fmt(s["drag_drift"], 2)])
    if rows:
        table("Domain effects at 10 cells per d (inlet, outflow and wall distances, one at a time)",
              ["Re", "domain (up+down × H) [d]", "C_d", "C_d (mx)", "mx vs 24+16 × 32 [%]", "drift"], rows)

    # grid: compared at one time, t = 20 d/U (the 40-cell run's length), because the approach to the steady
    # state is slow (C_d(mx) still falls by ≈ 0.1 % per 4 d/U at 36 d/U); the longer runs' final values alongside
    names = ("blockage_re40_c10_h24", "grid_re40_c15_h24", "curve_re40_c20_h24", "grid_re40_c40_h24")
    rows = []
    for k in (k for k in names if k in res):
        v, s = res[k], res[k]["summary"]
        t = np.asarray(v["time"])
        at20 = [float(np.interp(20.0, t, np.asarray(v[key]))) for key in ("drag", "drag_momentum_exchange")]
        rows.append([s["cells_per_diameter"], _fmt(at20[0]), _fmt(at20[1]), f"{t[-1]:.0f}", _fmt(s["drag"]),
                     _fmt(s["drag_momentum_exchange"]), _fmt(s.get("drag_control_volume_2d")),
                     _fmt(s["drag_drift"], 2), f"{s['wall_time']:.0f}"])
    if rows:
        table("Grid convergence at Re = 40 (upstream 8 d + downstream 16 d, H = 24 d): C_d at t = 20 d/U, and the "
              "window mean at the end of each run",
              ["cells/d", "C_d at 20 d/U", "C_d (mx) at 20 d/U", "run length [d/U]", "C_d (end)", "C_d (mx, end)",
               "C_d (cv, 2 d box, end)", "drift", "wall [s]"], rows)

    # density
    rows = []
    for k, v in sorted(res.items(), key=lambda kv: (kv[1]["summary"]["scheme"], kv[1]["summary"]["cells_per_diameter"],
                                                    kv[1]["summary"]["density_ratio"])):
        if k.startswith("density_"):
            s = v["summary"]
            lift = np.asarray(v["lift"][-200:])
            rows.append([s["scheme"], s["cells_per_diameter"], _fmt(s["density_ratio"]), _fmt(v["drag"][-1]),
                         _fmt(v["drag_momentum_exchange"][-1]), _fmt(float(lift.mean()), 3),
                         _fmt(float(np.abs(np.diff(lift)).max()), 2)])
    if rows:
        table("C_d at t = 10 d/U vs the density assigned to the fixed cylinder (Re = 40, 8+16 × 16 d). "
              "For RIGID_PREDICTOR the fluid force is the momentum exchange, so both columns agree",
              ["scheme", "cells/d", "σ/ρ_f", "C_d (fluid force)", "C_d momentum exchange", "C_l (last 200 steps)",
               "max step-to-step jump of C_l"], rows)

    text = "\n".join(lines) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / "validation_drag_tables.md").write_text(text)
    _figure(curve, out / "figures" / "fig1_drag.png")
    return text


def _figure(curve, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    re = np.logspace(np.log10(0.7), np.log10(300), 200)
    w = white_drag(re)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.fill_between(re, 0.8 * w, 1.2 * w, color="0.85", label="White fit ±20 %")
    ax.plot(re, w, "k-", lw=1, label="White (1991), eq. (16)")
    ax.plot(list(DENNIS_CHANG), list(DENNIS_CHANG.values()), "s", mfc="none", mec="C0", label="Dennis & Chang (1970)")
    ax.plot(list(FORNBERG), list(FORNBERG.values()), "^", mfc="none", mec="C2", label="Fornberg (1980)")
    for cells, marker, color in ((20, "o", "C3"), (10, "D", "C1")):
        chosen = {}
        for v in curve:  # sorted by upstream distance: keep the largest per Re
            if v["summary"]["cells_per_diameter"] == cells:
                chosen[v["summary"]["reynolds"]] = v
        pts = sorted((re, v["summary"]["drag"], v["summary"]["drag_momentum_exchange"]) for re, v in chosen.items())
        if pts:
            x, y, ymx = zip(*pts)
            ax.plot(x, ymx, marker, color=color, label=f"mics, momentum exchange, {cells} cells/d")
            ax.plot(x, y, marker, mfc="none", mec=color, label=f"mics, paper's eq. (15), {cells} cells/d")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Re = U d / ν")
    ax.set_ylabel("C_d = 2 F_x / (ρ U² d)")
    ax.set_title("Fixed cylinder: drag coefficient (paper Fig. 1)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder for the tables and figures/")
    parser.add_argument("--group", action="append", choices=list(groups()), help="run only these groups (repeatable)")
    parser.add_argument("--only", action="append", metavar="RUN",
                        help="run only these runs of the chosen groups (repeatable; e.g. to spread a group over cores)")
    parser.add_argument("--report-only", action="store_true", help="skip the runs, write the report")
    args = parser.parse_args(argv)
    if not args.report_only:
        run_groups(args.group or list(groups()), args.only)
    print(report(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
