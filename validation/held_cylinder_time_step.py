"""Time-step dependence of the held cylinder's force, paper's coupling vs the constrained coupling.

    python validation/held_cylinder_time_step.py

(one run at a time; runs whose JSON already exists in validation/results_coupling/ are loaded, not re-run;
writes validation/results_coupling/held_cylinder_time_step.md).

Case: :class:`mics_core.cases.fixed_cylinder.FixedCylinderCase` at Re = 20, 10 cells per d, upstream 8 d,
downstream 16 d, height 16 d (the case defaults for the domain, density ratio 2.5, no perturbation), run for
30 convective times d/U with the averaging window the last 10. The time step is set by the viscous number
κ = ν Δt/Δx² ∈ {1/12, 1/24, 1/48} (``viscous_number``; the script checks that the viscous limit is the smaller
of :meth:`FixedCylinderCase.time_step_limits`, i.e. that it binds), for both ``CouplingScheme.PAPER`` and
``CouplingScheme.CONSTRAINED``.

Reported per run (window means over the last ``--window`` convective times):
    * C_d of the coupled step's ``fluid_force`` (PAPER: eq. 15; CONSTRAINED: the coupling's own force);
    * C_d of the momentum exchange (``drag_coefficient_momentum_exchange``; for CONSTRAINED the coupled step
      reports the same numbers as its fluid force);
    * C_d of eq. (15) (for CONSTRAINED taken from ``CoupledStepReport.equation_15_force`` by wrapping
      ``coupled_step`` where the run loop calls it, :mod:`mics_core.coupled_simulation` —
      :func:`mics_core.cases.fixed_cylinder.run` itself is used unchanged);
    * the control-volume C_d of the final state (box half-widths 1, 2, 3 d; ``drag_control_volume``);
    * C_l (fluid force), and the step-to-step relative change of C_d at the end of the run,
      |C_d^N − C_d^(N−1)| / |C_d^N| (last step), plus its maximum over the last convective time.
Then, per scheme and quantity, the first-order Richardson extrapolation to Δt → 0 from the two smallest Δt,
Q₀ = Q₂ + (Q₂ − Q₁) Δt₂ / (Δt₁ − Δt₂), and the difference of κ = 1/12 from Q₀ (relative for C_d, absolute for C_l).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import mics_core.cases.fixed_cylinder as fc
import mics_core.coupled_simulation as loop
from mics_core import formulas
from mics_core.coupling import CouplingScheme
from mics_core.rigid_constraint import WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

HERE = Path(__file__).resolve().parent
OUT = HERE / "results_coupling"

# estimate keys -> label in the table
DRAG_KEYS = [("fluid_force", "C_d fluid force"), ("momentum_exchange", "C_d mom. exchange"),
             ("equation_15", "C_d eq. (15)"), ("control_volume_1d", "C_d CV 1d"),
             ("control_volume_2d", "C_d CV 2d"), ("control_volume_3d", "C_d CV 3d")]


def make_case(scheme: CouplingScheme, kappa: float, args) -> fc.FixedCylinderCase:
    case = fc.FixedCylinderCase(reynolds=args.reynolds, cells_per_diameter=args.cells, upstream=args.upstream,
                                downstream=args.downstream, height=args.height, viscous_number=kappa,
                                courant_number=args.courant, duration=args.duration,
                                averaging_window=min(args.window, args.duration), coupling_scheme=scheme,
                                wall_shear=WallShearModel(args.wall_shear))
    if args.sub_grid_viscous_number is not None:  # τ = K Δx²/ν (CouplingSettings.sub_grid_time_scale)
        case = dataclasses.replace(case, sub_grid_time_scale=formulas.viscous_time(
            args.sub_grid_viscous_number, case.spacing, case.fluid.kinematic_viscosity))
    courant_dt, viscous_dt = case.time_step_limits()
    if not viscous_dt < courant_dt:
        raise SystemExit(f"viscous limit does not bind at kappa={kappa}: C dx/U = {courant_dt:.4g} s, "
                         f"kappa dx^2/nu = {viscous_dt:.4g} s; raise --courant")
    return case


def run_name(scheme: CouplingScheme, kappa_den: int, args) -> str:
    tau = "" if args.sub_grid_viscous_number is None else f"_tau{args.sub_grid_viscous_number:.6g}"
    if scheme is CouplingScheme.CONSTRAINED and args.wall_shear != WallShearModel.CELL.value:
        tau += f"_{args.wall_shear}"  # the cached runs without a suffix are the cell model's
    return (f"held_dt_re{args.reynolds:g}_c{args.cells}_up{args.upstream:g}_dn{args.downstream:g}_h{args.height:g}"
            f"_T{args.duration:g}_w{min(args.window, args.duration):g}_{scheme.value}_k1over{kappa_den}{tau}")


def flip(series: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """(|C^N − C^(N−1)|/|C^N| at the last step, its max over the last convective time)."""
    rel = np.abs(np.diff(series)) / np.abs(series[1:])
    last = t[1:] >= t[-1] - 1.0 - 1e-9
    return float(rel[-1]), float(rel[last].max())


def execute(scheme: CouplingScheme, kappa_den: int, args) -> dict:
    kappa = 1.0 / kappa_den
    case = make_case(scheme, kappa, args)
    eq15: list[np.ndarray] = []
    original = loop.coupled_step

    def recording_step(*a, **k):
        report = original(*a, **k)
        e = report.equation_15_force
        eq15.append(np.array(e[0]) if e.size else np.full(2, np.nan))
        return report

    loop.coupled_step = recording_step
    try:
        t0 = time.perf_counter()
        r = fc.run(case)
        elapsed = time.perf_counter() - t0
    finally:
        loop.coupled_step = original
    U, d, rho = case.velocity, case.diameter, case.fluid.density
    scale = 2.0 / (rho * U * U * d)
    e15 = scale * np.array(eq15)
    t = r.time
    window = t >= t[-1] - case.averaging_window - 1e-9
    series = {"fluid_force": (r.drag_coefficient, r.lift_coefficient),
              "momentum_exchange": (r.drag_coefficient_momentum_exchange, r.lift_coefficient_momentum_exchange),
              "equation_15": (e15[:, 0], e15[:, 1])}
    # sanity: our window agrees with the result's own means
    assert abs(float(r.drag_coefficient[window].mean()) - r.mean_drag) < 1e-12 * max(1.0, abs(r.mean_drag))
    rec = dict(name=run_name(scheme, kappa_den, args), scheme=scheme.value, kappa=kappa, kappa_denominator=kappa_den,
               time_step_s=r.time_step, time_step_convective=r.time_step / case.convective_time,
               time_step_limits_s=list(case.time_step_limits()), steps=r.steps, cells=r.cells,
               solver_wall_time_s=r.wall_time, total_wall_time_s=elapsed,
               max_pressure_iterations=r.max_pressure_iterations, drag_drift=r.drag_drift,
               lift_amplitude=r.lift_amplitude, summary=r.summary(), estimates={}, series={})
    for key, (cd, cl) in series.items():
        f_last, f_max = flip(cd, t)
        rec["estimates"][key] = dict(drag=float(cd[window].mean()), lift=float(cl[window].mean()),
                                     flip_last=f_last, flip_max_last_convective_time=f_max,
                                     drag_final=float(cd[-1]))
        rec["series"][key] = dict(drag=cd.tolist(), lift=cl.tolist())
    for half, v in r.drag_control_volume.items():
        rec["estimates"][f"control_volume_{half:g}d"] = dict(drag=float(v))
    rec["series"]["time"] = t.tolist()
    rec["case"] = dict(reynolds=case.reynolds, cells_per_diameter=case.cells_per_diameter, upstream=case.upstream,
                       downstream=case.downstream, height=case.height, density_ratio=case.density_ratio,
                       courant_number=case.courant_number, viscous_number=case.viscous_number,
                       duration=case.duration, averaging_window=case.averaging_window,
                       coupling_scheme=case.coupling_scheme.value)
    return rec


def richardson(dts: list[float], values: list[float]) -> float:
    """First order in Δt from the two smallest Δt."""
    (d1, q1), (d2, q2) = sorted(zip(dts, values), reverse=True)[-2:]
    return q2 + (q2 - q1) * d2 / (d1 - d2)


def alternation(rec: dict) -> float:
    """Fraction of the last 100 steps at which the fluid-force ΔC_d changes sign (1 = pure even/odd flip)."""
    d = np.diff(np.asarray(rec["series"]["fluid_force"]["drag"][-102:]))
    return float(np.mean(np.sign(d[:-1]) != np.sign(d[1:])))


def fmt(x, spec=".5f") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def report(records: dict, args) -> str:
    lines = ["# Held cylinder: time-step dependence of the force, PAPER vs CONSTRAINED",
             "",
             f"Generated by `python validation/held_cylinder_time_step.py"
             f"{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}`.",
             "",
             f"Re = {args.reynolds:g}, {args.cells} cells per d, upstream {args.upstream:g} d, downstream "
             f"{args.downstream:g} d, height {args.height:g} d, density ratio 2.5, duration {args.duration:g} d/U, "
             f"window = last {min(args.window, args.duration):g} d/U. Δt = κ Δx²/ν (viscous limit binding, "
             f"Courant number setting C = {args.courant:g}). "
             "Window means. `fluid force` = the coupled step's fluid force (PAPER: eq. 15; CONSTRAINED: the "
             "coupling's own force); `mom. exchange` = docs/method.md §8a momentum exchange (CONSTRAINED reports the same numbers "
             "as its fluid force); `eq. (15)` = the paper's estimator from the same step; CV = control-volume balance "
             "of the final state, box half-width 1/2/3 d. C_l is the fluid-force lift. flip = |C_d^N − C_d^(N−1)|/|C_d^N| "
             "of the fluid-force C_d at the last step (max over the last convective time in brackets).",
             "",
             "| scheme | κ | Δt U/d | steps | " + " | ".join(lab for _, lab in DRAG_KEYS)
             + " | C_l | flip (last [max last d/U]) | drift | solver s |",
             "|---|---|---|---|" + "---|" * len(DRAG_KEYS) + "---|---|---|---|"]
    for scheme in args.schemes:
        for den in args.kappas:
            rec = records.get((scheme, den))
            if rec is None:
                lines.append(f"| {scheme} | 1/{den} | not run |" + " |" * (len(DRAG_KEYS) + 6))
                continue
            est = rec["estimates"]
            drags = " | ".join(fmt(est.get(k, {}).get("drag")) for k, _ in DRAG_KEYS)
            ff = est["fluid_force"]
            lines.append(f"| {scheme} | 1/{den} | {rec['time_step_convective']:.5f} | {rec['steps']} | {drags} | "
                         f"{ff['lift']:+.2e} | {ff['flip_last']:.2e} [{ff['flip_max_last_convective_time']:.2e}] | "
                         f"{rec['drag_drift']:+.1e} | {rec['solver_wall_time_s']:.1f} |")
    lines += ["", "Step-to-step relative change of C_d at the last step, per estimate (max over the last d/U in "
              "brackets); `alternating` = fraction of the last 100 steps where ΔC_d changes sign (1 = even/odd flip):", "",
              "| scheme | κ | fluid force | mom. exchange | eq. (15) | alternating (fluid force) |",
              "|---|---|---|---|---|---|"]
    for scheme in args.schemes:
        for den in args.kappas:
            rec = records.get((scheme, den))
            if rec is None:
                continue
            e = rec["estimates"]
            lines.append(f"| {scheme} | 1/{den} | " + " | ".join(
                f"{e[k]['flip_last']:.2e} [{e[k]['flip_max_last_convective_time']:.2e}]"
                for k in ("fluid_force", "momentum_exchange", "equation_15")) + f" | {alternation(rec):.2f} |")
    lines += ["", "## Richardson extrapolation to Δt → 0 (first order, two smallest Δt) and κ = 1/12 vs it", "",
              "C_d: relative difference (Q(1/12) − Q₀)/Q₀; C_l: absolute difference Q(1/12) − Q₀.", "",
              "`diff ratio` = (Q(1/48) − Q(1/24)) / (Q(1/24) − Q(1/12)), the observed ratio of successive differences "
              "(first order in Δt → 0.5, second → 0.25; near 1 or negative = not in the first-order range, so Q₀ is "
              "not trustworthy); `order` = −log₂(diff ratio).", "",
              "| scheme | quantity | Δt used (κ) | Q(1/12) | Q₀ (extrapolated) | κ=1/12 − Q₀ | diff ratio | order |",
              "|---|---|---|---|---|---|---|---|"]
    quantities = [(k, lab, "drag") for k, lab in DRAG_KEYS] + [("fluid_force", "C_l fluid force", "lift"),
                                                                ("momentum_exchange", "C_l mom. exchange", "lift"),
                                                                ("equation_15", "C_l eq. (15)", "lift")]
    for scheme in args.schemes:
        have = [den for den in args.kappas if (scheme, den) in records]
        if len(have) < 2 or 12 not in have:
            lines.append(f"| {scheme} | (fewer than two runs or no κ=1/12) | | | | |")
            continue
        for key, lab, field in quantities:
            vals, dts, used = [], [], []
            for den in have:
                v = records[(scheme, den)]["estimates"].get(key, {}).get(field)
                if v is None or not math.isfinite(v):
                    continue
                vals.append(v)
                dts.append(records[(scheme, den)]["time_step_s"])
                used.append(den)
            if len(vals) < 2 or 12 not in used:
                continue
            q0 = richardson(dts, vals)
            q12 = vals[used.index(12)]
            two = sorted(used)[-2:]
            ratio = order = math.nan
            if all(m in used for m in (12, 24, 48)):
                q24, q48 = vals[used.index(24)], vals[used.index(48)]
                ratio = (q48 - q24) / (q24 - q12) if q24 != q12 else math.nan
                order = -math.log2(ratio) if ratio > 0 else math.nan
            tail = f" | {fmt(ratio, '.3f')} | {fmt(order, '.2f')} |"
            if field == "drag":
                diff = f"{(q12 - q0) / q0:+.3%}"
                lines.append(f"| {scheme} | {lab} | 1/{two[0]}, 1/{two[1]} | {q12:.5f} | {q0:.5f} | {diff}" + tail)
            else:
                lines.append(f"| {scheme} | {lab} | 1/{two[0]}, 1/{two[1]} | {q12:+.3e} | {q0:+.3e} | {q12 - q0:+.3e}" + tail)
    total = sum(r["solver_wall_time_s"] for r in records.values())
    lines += ["", f"Solver time of the runs in the table: {total:.0f} s ({total / 60:.1f} min).", ""]
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kappas", type=int, nargs="+", default=[12, 24, 48],
                   help="denominators m of the viscous numbers κ = 1/m (default 12 24 48)")
    p.add_argument("--schemes", nargs="+", default=["paper", "constrained"], choices=[s.value for s in CouplingScheme])
    p.add_argument("--reynolds", type=float, default=20.0)
    p.add_argument("--cells", type=int, default=10)
    p.add_argument("--upstream", type=float, default=8.0)
    p.add_argument("--downstream", type=float, default=16.0)
    p.add_argument("--height", type=float, default=16.0)
    p.add_argument("--duration", type=float, default=30.0, help="convective times d/U")
    p.add_argument("--window", type=float, default=10.0, help="averaging window, convective times d/U")
    p.add_argument("--courant", type=float, default=0.3,
                   help="Courant number C of the Courant limit (must not bind; checked)")
    p.add_argument("--sub-grid-viscous-number", type=float, default=None,
                   help="K of the constrained coupling's sub-grid time scale τ = K Δx²/ν (default τ = Δt)")
    p.add_argument("--wall-shear", choices=[m.value for m in WallShearModel], default=WallShearModel.CELL.value,
                   help="the constrained coupling's wall-shear model (default cell, the model of the committed table; "
                        "the core's default is continuous, docs/validation.md §7.0)")
    p.add_argument("--output", type=Path, default=OUT / "held_cylinder_time_step.md")
    args = p.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    records = {}
    for scheme_name in args.schemes:
        scheme = CouplingScheme(scheme_name)
        for den in args.kappas:
            path = OUT / (run_name(scheme, den, args) + ".json")
            if json_cache.reuse(path):
                rec = json.loads(path.read_text())
                print(f"loaded {path.name}", flush=True)
            else:
                print(f"running {path.name} ...", flush=True)
                rec = execute(scheme, den, args)
                json_cache.write(path, rec)
                print(f"  {rec['steps']} steps, solver {rec['solver_wall_time_s']:.1f} s, "
                      f"C_d {rec['estimates']['fluid_force']['drag']:.5f}", flush=True)
            records[(scheme_name, den)] = rec
            args.output.write_text(report(records, args))
    text = report(records, args)
    args.output.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
