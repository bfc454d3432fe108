"""The walled-channel cylinder benchmark (Schäfer & Turek 1996, case 2D-1) for the coupling schemes.

    python validation/channel_benchmark.py [--cells 20] [--scheme constrained] [--wall-shear cell] [--duration 30]
                                           [--viscous-number 0.0833] [--sub-grid-viscous-number 0.0833]
                                           [--advection-rate semi_lagrangian] [--advective-viscous-limit 1.8]
                                           [--report PATH]

A held cylinder (d = 0.1 m) in a 2.2 m × 0.41 m channel with no-slip walls and a parabolic inlet of mean speed
0.2 m/s (ρ = 1 kg/m³, ν = 1e-3 m²/s, Re = 20), centre 0.2 m from the inlet and the lower wall
(:class:`mics_core.cases.fixed_cylinder.FixedCylinderCase` with ``walls=NO_SLIP``). Reference values
(Schäfer & Turek 1996; the high-accuracy values of John & Matthies 2001 quoted to 4 digits):
C_d = 5.5795, C_l = 0.010619, Δp = p(0.15, 0.2) − p(0.25, 0.2) = 0.11752 Pa. The run lasts ``--duration``
convective times d/U at ν Δt/Δx² = 1/12 (``--viscous-number``) and averages the last 5. ``--wall-shear`` selects the constrained
coupling's wall-shear model(s) (:class:`mics_core.rigid_constraint.WallShearModel`; ignored for ``paper``).
``--sub-grid-viscous-number K`` sets the constrained coupling's sub-grid time scale to τ = K Δx²/ν
(:attr:`mics_core.rigid_constraint.CouplingSettings.sub_grid_time_scale`; default τ = Δt). ``--advection-rate`` selects
how the advection rate is taken from the QSI sweeps (:class:`mics_core.parameters.AdvectionRate`; default the paper's
semi-Lagrangian rate); ``--advective-viscous-limit`` raises or lowers that rate's run guard on max|u|² Δt/ν (it does
not change the numbers of a run that passes it, so it is not part of the cache key). Results are cached as JSON in
``validation/results_coupling/``; the table is ``docs/validation/channel_benchmark.md`` (``--report``; the
time-step series is ``docs/validation/channel_benchmark_time_step.md``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

from mics_core import formulas
from mics_core.cases.fixed_cylinder import ChannelWalls, FixedCylinderCase, run
from mics_core.coupling import CouplingScheme
from mics_core.parameters import ADVECTIVE_VISCOUS_LIMIT, AdvectionRate, FluidProperties
from mics_core.rigid_constraint import WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

REFERENCE = {"drag": 5.5795, "lift": 0.010619, "pressure_difference": 0.11752}
RESULTS = Path(__file__).parent / "results_coupling"
REPORT = Path(__file__).parent.parent / "docs" / "validation" / "channel_benchmark.md"


def case(cells: int, scheme: CouplingScheme, duration: float,
         wall_shear: WallShearModel = WallShearModel.CELL, viscous_number: float = 1.0 / 12.0,
         sub_grid_viscous_number: float | None = None,
         advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN,
         advective_viscous_limit: float = ADVECTIVE_VISCOUS_LIMIT) -> FixedCylinderCase:
    diameter, fluid = 0.1, FluidProperties(1.0, 1.0e-3, (0.0, 0.0))
    tau = (None if sub_grid_viscous_number is None
           else formulas.viscous_time(sub_grid_viscous_number, diameter / cells, fluid.kinematic_viscosity))
    return FixedCylinderCase(reynolds=20.0, cells_per_diameter=cells, upstream=2.0, downstream=20.0, height=4.1,
                             walls=ChannelWalls.NO_SLIP, centre_offset=(0.0, -0.05 * cells), diameter=diameter,
                             fluid=fluid, viscous_number=viscous_number,
                             courant_number=0.3, duration=duration, averaging_window=5.0, coupling_scheme=scheme,
                             wall_shear=wall_shear, sub_grid_time_scale=tau, advection_rate=advection_rate,
                             advective_viscous_limit=advective_viscous_limit)


def result_path(cells: int, scheme: CouplingScheme, duration: float, wall_shear: WallShearModel,
                viscous_number: float, sub_grid_viscous_number: float | None = None,
                advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN) -> Path:
    """The cached result of one run."""
    suffix = "" if wall_shear is WallShearModel.CELL else f"_ws-{wall_shear.value}"
    if abs(viscous_number - 1.0 / 12.0) > 1e-12:
        suffix += f"_k{viscous_number:.6g}"
    if sub_grid_viscous_number is not None:
        suffix += f"_tau{sub_grid_viscous_number:.6g}"
    if advection_rate is not AdvectionRate.SEMI_LAGRANGIAN:
        suffix += f"_{advection_rate.value}"
    return RESULTS / f"channel_{scheme.value}{suffix}_c{cells}_T{duration:g}.json"


def measure(cells: int, scheme: CouplingScheme, duration: float,
            wall_shear: WallShearModel = WallShearModel.CELL, viscous_number: float = 1.0 / 12.0,
            sub_grid_viscous_number: float | None = None,
            advection_rate: AdvectionRate = AdvectionRate.SEMI_LAGRANGIAN,
            advective_viscous_limit: float = ADVECTIVE_VISCOUS_LIMIT) -> dict:
    path = result_path(cells, scheme, duration, wall_shear, viscous_number, sub_grid_viscous_number, advection_rate)
    if json_cache.reuse(path):
        return json.loads(path.read_text())
    r = run(case(cells, scheme, duration, wall_shear, viscous_number, sub_grid_viscous_number, advection_rate,
                 advective_viscous_limit))
    row = dict(scheme=scheme.value, cells=cells, duration=duration, drag=r.mean_drag, lift=r.mean_lift,
               drag_equation_15=r.mean_drag_equation_15, drag_momentum_exchange=r.mean_drag_momentum_exchange,
               pressure_difference=r.pressure_difference, drag_drift=r.drag_drift,
               control_volume={str(k): v for k, v in r.drag_control_volume.items()},
               lift_control_volume={str(k): v for k, v in r.lift_control_volume.items()},
               pressure_difference_outside=r.pressure_difference_outside, steps=r.steps,
               wall_time=r.wall_time, viscous_number=viscous_number, time_step=r.time_step,
               sub_grid_viscous_number=sub_grid_viscous_number, advection_rate=advection_rate.value)
    json_cache.write(path, row)
    return row


def _optional(value, digits: int) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, action="append")
    parser.add_argument("--scheme", choices=[s.value for s in CouplingScheme], action="append")
    parser.add_argument("--wall-shear", choices=[m.value for m in WallShearModel], action="append")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--viscous-number", type=float, action="append", help="ν Δt/Δx² (default 1/12)")
    parser.add_argument("--sub-grid-viscous-number", type=float, default=None,
                        help="K of the sub-grid time scale τ = K Δx²/ν (constrained coupling; default τ = Δt)")
    parser.add_argument("--advection-rate", choices=[a.value for a in AdvectionRate],
                        default=AdvectionRate.SEMI_LAGRANGIAN.value, help="how A is taken from the QSI sweeps")
    parser.add_argument("--advective-viscous-limit", type=float, default=ADVECTIVE_VISCOUS_LIMIT,
                        help="the Richardson rate's run guard on max|u|² Δt/ν (default 1.8)")
    parser.add_argument("--report", type=Path, default=REPORT)
    parser.add_argument("--cached-only", action="store_true",
                        help="table only the runs already in validation/results_coupling/ (the rest are listed as not run)")
    args = parser.parse_args()
    lines = ["# Walled-channel cylinder benchmark (Schäfer & Turek 2D-1, Re = 20)", "",
             f"Regenerate: `python validation/channel_benchmark.py {' '.join(sys.argv[1:])}`.".replace(" `.", "`."),
             "Reference C_d 5.5795, C_l 0.010619, Δp 0.11752 Pa.", "",
             "Diagnostics (runs from 2026-12-16 on): the control-volume C_d and C_l of a box of half-width 1.5 d, and",
             "Δp between the points one cell outside the surface (the benchmark's Δp interpolates across it).", "",
             "| coupling | cells per d | ν Δt/Δx² | C_d | vs ref | C_l | vs ref | Δp [Pa] | vs ref | eq. (15) C_d | drift | "
             "wall [s] | CV C_d | CV C_l | Δp one cell out [Pa] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    models = [WallShearModel(m) for m in (args.wall_shear or ["cell"])]
    advection_rate = AdvectionRate(args.advection_rate)
    for scheme in [CouplingScheme(s) for s in (args.scheme or ["constrained"])]:
        for wall_shear in models if scheme is CouplingScheme.CONSTRAINED else [WallShearModel.CELL]:
            label = scheme.value if scheme is not CouplingScheme.CONSTRAINED else f"{scheme.value}, {wall_shear.value}"
            tau = args.sub_grid_viscous_number if scheme is CouplingScheme.CONSTRAINED else None
            if tau is not None:
                label += f", τ = Δx²/({1 / tau:.0f} ν)"
            if advection_rate is not AdvectionRate.SEMI_LAGRANGIAN:
                label += f", A {advection_rate.value}"
            for cells, kappa in itertools.product(args.cells or [20], args.viscous_number or [1.0 / 12.0]):
                path = result_path(cells, scheme, args.duration, wall_shear, kappa, tau, advection_rate)
                if args.cached_only and not path.exists():
                    lines.append(f"| {label} | {cells} | 1/{1 / kappa:.0f} | not run |" + " |" * 12)
                    continue
                r = (json.loads(path.read_text()) if args.cached_only else  # never a run, whatever MICS_RECOMPUTE says
                     measure(cells, scheme, args.duration, wall_shear, kappa, tau, advection_rate,
                             args.advective_viscous_limit))
                rel = {k: 100 * (r[k] / REFERENCE[k] - 1) for k in REFERENCE}
                lines.append(f"| {label} | {cells} | 1/{1 / kappa:.0f} | {r['drag']:.4f} | {rel['drag']:+.2f} % | "
                             f"{r['lift']:.5f} | {rel['lift']:+.1f} % | {r['pressure_difference']:.5f} | "
                             f"{rel['pressure_difference']:+.2f} % | {r['drag_equation_15']:.4f} | {r['drag_drift']:.1e} | "
                             f"{r['wall_time']:.0f} | {_optional(r.get('control_volume', {}).get('1.5'), 4)} | "
                             f"{_optional(r.get('lift_control_volume', {}).get('1.5'), 5)} | "
                             f"{_optional(r.get('pressure_difference_outside'), 5)} |")
                print(lines[-1], flush=True)
    args.report.parent.mkdir(parents=True, exist_ok=True)
    args.report.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.report}")


if __name__ == "__main__":
    main()
