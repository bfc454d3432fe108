"""Pressure in the pore under the grain of the paper's case, with touching discs and with contact asperities.

The three discs of the paper's pocket (the grain and the two bed discs under it) touch pairwise, so in 2-D the pore
between them is closed in the exact geometry (docs/method.md §6 "Asperities"). This script runs the paper's case
(constrained coupling, r = 1.02, the grain at rest for 10 √(d/g) before the forcing, as in
``validation/onset_convergence.py --settling-hold-time 10``) with field snapshots every 10 steps and measures, in
each snapshot, the pore pressure relative to the flow above the grain,

    Δp_pore = (mean p over the pore's fluid cells − mean p over the fluid cells of a d/2 × d/2 box centred 1 d
               above the grain's centre) · d / |F_G| ,

the pore's fluid cells being the cells with no particle coverage inside the triangle of the three discs' centres.
Δp_pore < 0 is suction that pulls the grain down into its pocket. Writes a markdown table of its minimum before C1 and
of its mean over 0.3 ≤ t/√(d/g) ≤ 0.6, next to C1, for each resolution and asperity height.

    python validation/pocket_pore.py [--resolutions 16 32 48] [--asperity-heights 0 0.025] \\
        [--out docs/validation/pocket_pore.md]

Each run's series is cached as JSON in ``validation/results_coupling/pore_*.json`` (its HDF5 snapshots are deleted once
measured). About 15 minutes on one core for the default set.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from mics_core.cases.incipient_motion import IncipientMotionCase, SettlingSettings, build, run
from mics_core.io import read_run
from mics_core.parameters import ContactParameters
from mics_core.rigid_constraint import CouplingSettings, WallShearModel

import json_cache  # validation/json_cache.py: the script's own directory is on sys.path

RESULTS = Path(__file__).parent / "results_coupling"
WINDOW = (0.3, 0.6)  # [√(d/g)] the mean suction is taken over this part of the forcing


def _case(cells: int, asperity_height: float) -> IncipientMotionCase:
    d = IncipientMotionCase().particle_diameter
    return IncipientMotionCase(cells_per_diameter=cells, settling=SettlingSettings(hold_time=10.0), snapshot_interval=10,
                               contact=ContactParameters(asperity_height=asperity_height * d),
                               coupling=CouplingSettings(wall_shear=WallShearModel.CELL))  # the cached runs' model


def pore_series(cells: int, asperity_height: float) -> dict:
    """Run (or read the cached result) and return t/√(d/g), Δp_pore per snapshot and C1."""
    cache = RESULTS / f"pore_c{cells}_asperity{asperity_height:g}.json"
    if json_cache.reuse(cache):
        return json.loads(cache.read_text())
    case = _case(cells, asperity_height)
    path = RESULTS / f"pore_c{cells}_asperity{asperity_height:g}.h5"
    RESULTS.mkdir(parents=True, exist_ok=True)
    run(case, output_path=path)
    result = _measure(case, path)
    json_cache.write(cache, result, indent=None)
    for written in (path, path.with_suffix(".time_series.csv"), path.with_suffix(".xmf")):
        written.unlink(missing_ok=True)  # the snapshots are large (≈ 100 MB at 48 cells per d); the cache suffices
    return result


def _inside_triangle(x: np.ndarray, y: np.ndarray, a, b, c) -> np.ndarray:
    """Mask of the points (x, y) strictly inside the triangle a, b, c (the signs of the three edge cross products)."""
    def side(p, q):
        return (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])
    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    return ((s1 > 0) & (s2 > 0) & (s3 > 0)) | ((s1 < 0) & (s2 < 0) & (s3 < 0))


def _measure(case: IncipientMotionCase, path: Path) -> dict:
    data = read_run(path)
    setup = build(case)
    d, weight = case.particle_diameter, setup.submerged_weight
    snapshots = data.snapshots
    x, y = np.meshgrid(snapshots.x, snapshots.y, indexing="ij")
    up, down, mobile = setup.upstream_index, setup.downstream_index, setup.mobile_index
    times, suction = [], []
    for k in range(len(snapshots)):
        snap = snapshots.snapshot(k)
        position = snap["particle_position"]
        a, b, c = position[up], position[down], position[mobile]
        fluid = snap["volume_fraction"] <= 0.0
        pore = fluid & _inside_triangle(x, y, a, b, c)
        above = fluid & (np.abs(x - c[0]) <= 0.25 * d) & (np.abs(y - (c[1] + d)) <= 0.25 * d)
        p = snap["pressure"]
        times.append(snap["time"])
        suction.append(float((p[pore].mean() - p[above].mean()) * d / weight) if pore.any() else math.nan)
    return dict(time=(np.asarray(times) / setup.time_scale).tolist(), suction=suction,
                t_C1=data.events_normalised["t_C1"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[16, 32, 48], help="cells per diameter")
    parser.add_argument("--asperity-heights", type=float, nargs="+", default=[0.0, 0.025], help="h [d]")
    parser.add_argument("--out", type=Path, default=Path("docs/validation/pocket_pore.md"))
    args = parser.parse_args()
    lines = ["| asperity height h [d] | d/Δx | min Δp_pore d/F_G before C1 | mean Δp_pore d/F_G, "
             f"{WINDOW[0]:g}–{WINDOW[1]:g} √(d/g) | C1 [√(d/g)] |", "|---|---|---|---|---|"]
    for h in args.asperity_heights:
        for n in sorted(args.resolutions):
            r = pore_series(n, h)
            t, s = np.asarray(r["time"]), np.asarray(r["suction"], dtype=float)
            window = (t >= WINDOW[0]) & (t <= WINDOW[1])
            before = t <= r["t_C1"] if math.isfinite(r["t_C1"]) else np.ones_like(t, dtype=bool)
            lines.append(f"| {h:g} | {n} | {np.nanmin(s[before]):.3f} | {np.nanmean(s[window]):.3f} | "
                         f"{r['t_C1']:.3f} |")
            print(lines[-1], flush=True)
    header = ("Pore pressure under the grain of the paper's case (constrained coupling, r = 1.02, Δt = 2e-4 s, the grain "
              "at rest for 10 √(d/g) before the forcing; snapshots every 10 steps). Regenerate: "
              f"`python validation/pocket_pore.py --resolutions {' '.join(map(str, sorted(args.resolutions)))} "
              f"--asperity-heights {' '.join(f'{h:g}' for h in args.asperity_heights)} --out {args.out}`.")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(header + "\n\n" + "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
