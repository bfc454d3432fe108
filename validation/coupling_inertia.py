"""How the coupling scheme handles inertia, and what that does to the paper's onset (docs/validation.md §4.5).

    python validation/coupling_inertia.py > docs/validation/coupling_inertia.md    # ≈ 1 min

1. The impulsive start of :mod:`mics_core.cases.accelerated_disc` (potential-flow answers: free disc
   b/a = 2/(s + 1), held disc F = 2 ρ_f V a), s = 2.5 and 10, 8 / 16 / 32 cells per d, both schemes.
2. The paper's incipient-motion case with the settling and the forcing phase run by either scheme
   (``SettlingSettings.coupling_scheme``): which phase makes the onset time differ between the schemes.
"""

from __future__ import annotations

import numpy as np

from mics_core.cases.accelerated_disc import HELD_FORCE_RATIO, AcceleratedDiscCase, first_step, free_acceleration_ratio
from mics_core.cases.incipient_motion import IncipientMotionCase, SettlingSettings, run
from mics_core.coupling import CouplingScheme

CELLS = (8, 16, 32)


def added_mass_table() -> list[str]:
    lines = ["| scheme | s | quantity | exact | " + " | ".join(f"{n} cells/d" for n in CELLS) + " | extrapolated (1st order) |",
             "|---|---|---|---|" + "---|" * len(CELLS) + "---|"]
    for scheme in CouplingScheme:
        for s in (2.5, 10.0):
            free = [first_step(AcceleratedDiscCase(s, n, scheme=scheme)).acceleration_ratio for n in CELLS]
            held = [first_step(AcceleratedDiscCase(s, n, held=True, scheme=scheme)).fluid_force_ratio for n in CELLS]
            for name, exact, values in (("free disc b/a", free_acceleration_ratio(s), free),
                                        ("held disc F/(ρ_f V a)", HELD_FORCE_RATIO, held)):
                cells = " | ".join(f"{v:.4f}" for v in values)
                lines.append(f"| {scheme.value} | {s:g} | {name} | {exact:.4f} | {cells} | {2 * values[-1] - values[-2]:.4f} |")
    return lines


def phase_swap_table() -> list[str]:
    lines = ["| settling | forcing | settling steps | t_D | t_D* | C1 | C2 | F_L/F_G at start | F_D/F_G at step 10 | mean D/F_G before C1 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for settle in CouplingScheme:
        for force in CouplingScheme:
            case = IncipientMotionCase(coupling_scheme=force, settling=SettlingSettings(coupling_scheme=settle))
            r = run(case)
            scale, weight, s = r.setup.time_scale, r.setup.submerged_weight, r.time_series
            e = {k: v / scale for k, v in r.events.items()}
            before = s["time"] < r.events["t_C1"] if np.isfinite(r.events["t_C1"]) else np.ones(s["time"].size, bool)
            lines.append(f"| {settle.value} | {force.value} | {r.settling.steps} | {e['t_D']:.3f} | {e['t_D_star']:.3f} | "
                         f"{e['t_C1']:.3f} | {e['t_C2']:.3f} | {s['lift'][0] / weight:+.4f} | {s['drag'][10] / weight:.3f} | "
                         f"{np.mean(s['rolling_criterion'][before]) / weight:+.4f} |")
    return lines


def main() -> None:
    print("# Coupling schemes and inertia (`python validation/coupling_inertia.py`)\n")
    print("## Impulsive start in a 12 d periodic box (first step; mics_core.cases.accelerated_disc)\n")
    print("\n".join(added_mass_table()))
    print("\n## The paper's case (8 cells per d, default placement), settling and forcing by either scheme\n")
    print("Times in √(d/g) after the forcing starts.\n")
    print("\n".join(phase_swap_table()))


if __name__ == "__main__":
    main()
