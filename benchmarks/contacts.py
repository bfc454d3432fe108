"""Cost of the DEM sub-cycling (mics_core.contacts.advance).

1. The paper's incipient-motion geometry without fluid: six fixed bed discs, one mobile disc
   (d = 10 mm, s = 2.5) dropped into its pocket under its submerged weight, 2000 fluid steps of
   Δt = 2e-4 s with the default contact parameters (7 sub-steps per step).
2. Scaling of the candidate search: cell lists vs all pairs for growing N.

Run: ``python benchmarks/contacts.py``
"""

from __future__ import annotations

import math
import time

import numpy as np

from mics_core.boundary import BoundaryConditions, Side
from mics_core.contacts import ContactState, advance, find_candidates
from mics_core.grid import Grid
from mics_core.parameters import ContactParameters
from mics_core.state import ParticleSet


def paper_case(steps: int = 2000, dt: float = 2e-4) -> None:
    d, s, rho_f, g = 0.01, 2.5, 1000.0, 9.8
    grid = Grid(48, 40, 6 * d, 5 * d)
    bc = BoundaryConditions.periodic_channel(lid=Side.free_slip())
    bed = [[(k + 0.5) * d, 0.5 * d] for k in range(6)]
    mobile = [3.0 * d, 0.5 * d + d * math.cos(math.radians(30)) + 0.05 * d]
    p = ParticleSet.from_discs(bed + [mobile], d, s * rho_f, fixed=[True] * 6 + [False])
    w = (s - 1) * rho_f * g * math.pi * d**2 / 4
    fext = np.zeros((7, 2))
    fext[6, 1] = -w
    par = ContactParameters()
    state = ContactState()
    advance(p, state, fext, np.zeros(7), dt, par, grid, bc)  # compile / warm up
    t0 = time.perf_counter()
    for _ in range(steps):
        rep = advance(p, state, fext, np.zeros(7), dt, par, grid, bc)
    el = time.perf_counter() - t0
    c = rep.contacts
    print(f"paper geometry: {steps} fluid steps x {rep.substeps} sub-steps in {el:.3f} s "
          f"({1e6 * el / steps:.1f} us per fluid step)")
    print(f"  final: touching {c.partners(6)}, f_n = {c.normal_force_between(2, 6) / w:.4f}, "
          f"{c.normal_force_between(3, 6) / w:.4f} F_G (W/(2 cos 30) = {1 / (2 * math.cos(math.radians(30))):.4f}), "
          f"|v| = {np.linalg.norm(p.velocity[6]):.2e} m/s, max delta/d = {rep.max_overlap_ratio:.2e}")


def search_scaling() -> None:
    rng = np.random.default_rng(0)
    for n in (1000, 4000, 16000):
        side = math.sqrt(n) * 0.01 * 1.3
        grid = Grid(8, 8, side, side)
        bc = BoundaryConditions.fully_periodic()
        p = ParticleSet.from_discs(rng.uniform(0, side, (n, 2)), rng.uniform(0.5, 1.0, n) * 0.01, 2500.0)
        find_candidates(p, grid, bc, 1e-3)
        find_candidates(p, Grid(8, 8, 1, 1), bc, 1e-3, brute_force=True) if n == 1000 else None
        t0 = time.perf_counter()
        a = find_candidates(p, grid, bc, 1e-3)
        t1 = time.perf_counter()
        line = f"N = {n:6d}: cell list {1e3 * (t1 - t0):8.2f} ms ({len(a[0])} pairs)"
        if n <= 4000:
            b = find_candidates(p, grid, bc, 1e-3, brute_force=True)
            t2 = time.perf_counter()
            line += f", all pairs {1e3 * (t2 - t1):8.2f} ms, equal: {np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])}"
        print(line)


if __name__ == "__main__":
    paper_case()
    search_scaling()
