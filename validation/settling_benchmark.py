"""The 2-D settling benchmark (a disc falling in a closed box) for the coupling schemes: grid, Δt, alignment.

    python validation/settling_benchmark.py [--group grid|time|sub_grid_time|richardson|alignment|all]
                                            [--scheme constrained|paper]

Case :mod:`mics_core.cases.settling_disc` with the benchmark's parameters (Glowinski et al. 2001; Wan & Turek
2006): box 2 cm × 6 cm, d = 0.25 cm, σ/ρ_f = 1.25, ν = 1e-5 m²/s, released at rest at (1, 4) cm; published
Re_max ≈ 17.3. Runs last 0.7 s (the maximum is at ≈ 0.53 s). Groups:

* ``grid`` — 8 / 12 / 16 / 24 cells per d at ν Δt/Δx² = 1/12, centre on a node;
* ``time`` — 8 and 16 cells per d at ν Δt/Δx² = 1/12, 1/24, 1/48 (Richardson to Δt → 0, first order);
* ``sub_grid_time`` — the ``time`` runs of the constrained coupling with its sub-grid time scale fixed at
  τ = Δx²/(12 ν) (:attr:`mics_core.rigid_constraint.CouplingSettings.sub_grid_time_scale`; ν Δt/Δx² = 1/12 is then
  the default scheme itself);
* ``richardson`` — the ``sub_grid_time`` runs with the Richardson advection rate
  (:class:`mics_core.parameters.AdvectionRate`, docs/method.md §4.1a);
* ``alignment`` — 8, 12 and 16 cells per d started on a node and on a cell centre;
* ``wall_shear`` — the grid series (8 / 12 / 16 / 24) and the alignment of both wall-shear models
  (:class:`mics_core.rigid_constraint.WallShearModel`), against 17.3 and against its particle-density reading.

Each finished run is cached as JSON in ``validation/results_settling/`` (delete to recompute); the tables go to
``docs/validation/settling_benchmark.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from mics_core import formulas
from mics_core.cases.settling_disc import (PUBLISHED_MAXIMUM_REYNOLDS, PUBLISHED_MAXIMUM_REYNOLDS_PARTICLE_DENSITY_READING,
                                           SettlingDiscCase, run)
from mics_core.coupling import CouplingScheme
from mics_core.parameters import AdvectionRate
from mics_core.rigid_constraint import WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

RESULTS = Path(__file__).parent / "results_settling"
REPORT = Path(__file__).parent.parent / "docs" / "validation" / "settling_benchmark.md"
REFERENCE = PUBLISHED_MAXIMUM_REYNOLDS
PARTICLE_DENSITY_READING = PUBLISHED_MAXIMUM_REYNOLDS_PARTICLE_DENSITY_READING


def case(cells: int, kappa: float, offset: float, scheme: CouplingScheme,
         sub_grid_kappa: float | None = None,
         advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN,
         wall_shear: WallShearModel = WallShearModel.CELL) -> SettlingDiscCase:
    """The benchmark at d/Δx = ``cells``, ν Δt/Δx² = ``kappa``, started ``offset`` cells off the node in x and y;
    ``sub_grid_kappa`` K sets τ = K Δx²/ν (None: τ = Δt); ``advection_rate`` and ``wall_shear`` as in
    :class:`~mics_core.cases.settling_disc.SettlingDiscCase`."""
    base = SettlingDiscCase(cells_per_diameter=cells, viscous_number=kappa, start_offset=(offset, offset),
                            coupling_scheme=scheme, advection_rate=advection_rate, wall_shear=wall_shear)
    if sub_grid_kappa is None:
        return base
    return dataclasses.replace(base, sub_grid_time_scale=formulas.viscous_time(sub_grid_kappa, base.spacing,
                                                                                 base.fluid.kinematic_viscosity))


def measure(cells: int, kappa: float, offset: float, scheme: CouplingScheme,
            sub_grid_kappa: float | None = None,
            advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN,
            wall_shear: WallShearModel = WallShearModel.CELL) -> dict:
    suffix = "" if sub_grid_kappa is None else f"_tau{round(1 / sub_grid_kappa)}"
    if advection_rate is not AdvectionRate.SEMI_LAGRANGIAN:
        suffix += f"_{advection_rate.value}"
    if wall_shear is not WallShearModel.CELL:
        suffix += f"_{wall_shear.value}"
    name = f"{scheme.value}_c{cells}_k{round(1 / kappa)}_o{offset:g}{suffix}.json"
    path = RESULTS / name
    if json_cache.reuse(path):
        return json.loads(path.read_text())
    r = run(case(cells, kappa, offset, scheme, sub_grid_kappa, advection_rate, wall_shear))
    row = dict(scheme=scheme.value, cells=cells, kappa=kappa, offset=offset, maximum_reynolds=r.maximum_reynolds,
               time_of_maximum=r.time_of_maximum, lateral_drift=r.lateral_drift, maximum_spin=r.maximum_spin,
               iterations=r.iterations, steps=r.steps, grid_cells=r.cells, wall_time=r.wall_time,
               advection_rate=advection_rate.value, wall_shear=wall_shear.value)
    json_cache.write(path, row)
    print(name, f"Re_max {r.maximum_reynolds:.4f}", f"{r.wall_time:.0f} s", flush=True)
    return row


def _pct(value: float, reference: float = REFERENCE) -> str:
    """``value`` against ``reference`` as a signed percentage."""
    return f"{100 * (value / reference - 1):+.2f} %"


def _change(node: dict, centre: dict) -> str:
    """The cell-centre start's Re_max against the node start's."""
    return _pct(centre["maximum_reynolds"], node["maximum_reynolds"])


def grid_table(scheme: CouplingScheme) -> list[str]:
    rows = [measure(n, 1 / 12, 0.0, scheme) for n in (8, 12, 16, 24)]
    out = [f"### Grid convergence ({scheme.value}, ν Δt/Δx² = 1/12, start on a node)", "",
           f"| cells per d | Re_max | vs {REFERENCE} | vs {PARTICLE_DENSITY_READING:.2f} | t at max [s] | lateral drift [d] "
           "| max |ω| d/|v| | iterations/step | wall [s] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['cells']} | {r['maximum_reynolds']:.4f} | {_pct(r['maximum_reynolds'])} | "
                   f"{_pct(r['maximum_reynolds'], PARTICLE_DENSITY_READING)} | {r['time_of_maximum']:.3f}"
                   f" | {r['lateral_drift']:.2e} | {r['maximum_spin']:.2e} | {r['iterations']:.2f} | {r['wall_time']:.0f} |")
    f = [r["maximum_reynolds"] for r in rows]
    if len(f) >= 3 and (f[1] - f[2]) * (f[0] - f[1]) > 0:
        # observed order from 8/16/24 is awkward; use 8, 12, 16 → ratio 1.5 and 4/3: solve numerically
        order = _observed_order([8, 12, 16], f[:3])
        out += ["", f"Observed order (8/12/16): {order:.2f}; Richardson extrapolation from 16 and 24: "
                    f"{_extrapolate(16, 24, f[2], f[3], order):.4f}."]
    return out


def _observed_order(n, f):
    lo, hi = 0.1, 6.0
    def g(p):
        return (f[0] - f[1]) / (f[1] - f[2]) - (n[0] ** -p - n[1] ** -p) / (n[1] ** -p - n[2] ** -p)
    if g(lo) * g(hi) > 0:
        return math.nan
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def _extrapolate(n1, n2, f1, f2, order):
    if not math.isfinite(order):
        return math.nan
    r = (n2 / n1) ** order
    return f2 + (f2 - f1) / (r - 1)


def time_table(scheme: CouplingScheme, sub_grid_kappa: float | None = None,
               advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN) -> list[str]:
    title = "" if sub_grid_kappa is None else f", sub-grid time scale τ = Δx²/({round(1 / sub_grid_kappa)} ν)"
    if advection_rate is not AdvectionRate.SEMI_LAGRANGIAN:
        title += f", advection rate {advection_rate.value}"
    out = [f"### Time-step dependence ({scheme.value}{title})", "",
           "| cells per d | ν Δt/Δx² | Re_max | vs the Δt → 0 extrapolation |", "|---|---|---|---|"]
    for n in (8, 16):
        rows = [measure(n, k, 0.0, scheme, sub_grid_kappa, advection_rate) for k in (1 / 12, 1 / 24, 1 / 48)]
        limit = 2 * rows[2]["maximum_reynolds"] - rows[1]["maximum_reynolds"]
        for r in rows:
            out.append(f"| {n} | 1/{round(1 / r['kappa'])} | {r['maximum_reynolds']:.4f} | {100 * (r['maximum_reynolds'] / limit - 1):+.2f} % |")
        out.append(f"| {n} | → 0 | {limit:.4f} | |")
    return out


def sub_grid_time_table(scheme: CouplingScheme) -> list[str]:
    """:func:`time_table` with τ = Δx²/(12 ν) (constrained coupling only)."""
    return time_table(scheme, 1.0 / 12.0) if scheme is CouplingScheme.CONSTRAINED else []


def richardson_table(scheme: CouplingScheme) -> list[str]:
    """:func:`sub_grid_time_table` with the Richardson advection rate (constrained coupling only)."""
    return (time_table(scheme, 1.0 / 12.0, AdvectionRate.RICHARDSON) if scheme is CouplingScheme.CONSTRAINED
            else [])


def alignment_table(scheme: CouplingScheme) -> list[str]:
    out = [f"### Grid alignment ({scheme.value}, ν Δt/Δx² = 1/12)", "",
           "| cells per d | Re_max on a node | on a cell centre | change | drift node / centre [d] | max |ω| d/|v| node / centre |",
           "|---|---|---|---|---|---|"]
    for n in (8, 12, 16):
        a, b = measure(n, 1 / 12, 0.0, scheme), measure(n, 1 / 12, 0.5, scheme)
        out.append(f"| {n} | {a['maximum_reynolds']:.4f} | {b['maximum_reynolds']:.4f} | "
                   f"{_change(a, b)} | {a['lateral_drift']:.1e} / {b['lateral_drift']:.1e}"
                   f" | {a['maximum_spin']:.1e} / {b['maximum_spin']:.1e} |")
    return out


def wall_shear_table(scheme: CouplingScheme) -> list[str]:
    """Grid series and alignment of both wall-shear models (constrained coupling only; ν Δt/Δx² = 1/12)."""
    if scheme is not CouplingScheme.CONSTRAINED:
        return []
    out = [f"### Wall-shear models ({scheme.value}, ν Δt/Δx² = 1/12; 24 cells per d: node start only)", "",
           f"| wall shear | cells per d | Re_max on a node | on a cell centre | change | node vs {REFERENCE} | "
           f"node vs {PARTICLE_DENSITY_READING:.2f} | centre vs {PARTICLE_DENSITY_READING:.2f} | drift node / centre [d] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for model in WallShearModel:
        for n in (8, 12, 16, 24):
            a = measure(n, 1 / 12, 0.0, scheme, wall_shear=model)
            b = measure(n, 1 / 12, 0.5, scheme, wall_shear=model) if n < 24 else None
            centre = f"{b['maximum_reynolds']:.4f} | {_change(a, b)}" if b else "– | –"
            centre_drift = f"{b['lateral_drift']:.1e}" if b else "–"
            out.append(f"| {model.value} | {n} | {a['maximum_reynolds']:.4f} | {centre} | {_pct(a['maximum_reynolds'])} | "
                       f"{_pct(a['maximum_reynolds'], PARTICLE_DENSITY_READING)} | "
                       f"{_pct(b['maximum_reynolds'], PARTICLE_DENSITY_READING) if b else '–'} | "
                       f"{a['lateral_drift']:.1e} / {centre_drift} |")
    return out


TABLES = {"grid": grid_table, "time": time_table, "sub_grid_time": sub_grid_time_table, "richardson": richardson_table,
          "alignment": alignment_table, "wall_shear": wall_shear_table}
"""The report's groups, in report order."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--group", choices=[*TABLES, "all"], default="all")
    parser.add_argument("--scheme", choices=[s.value for s in CouplingScheme], action="append")
    args = parser.parse_args()
    schemes = [CouplingScheme(s) for s in (args.scheme or ["constrained", "paper"])]
    lines = ["# Settling benchmark (a disc falling in a closed box)", "",
             f"Regenerate: `{' '.join(['python validation/settling_benchmark.py'] + sys.argv[1:])}` (cached runs in "
             "`validation/results_settling/`).",
             f"Published Re_max ≈ {REFERENCE} (Glowinski et al. 2001; Wan & Turek 2006); {PARTICLE_DENSITY_READING:.2f} is the same "
             "number read as σ U d/μ (the particle's density), expressed as ρ_f U d/μ: an unverified reading "
             "(docs/validation.md §7.4).", ""]
    groups = list(TABLES) if args.group == "all" else [args.group]
    for scheme in schemes:
        for group in groups:
            table = TABLES[group](scheme)
            if table:
                lines += table + [""]
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text("\n".join(lines) + "\n")
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
