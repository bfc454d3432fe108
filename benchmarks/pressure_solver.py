"""Cost of the pressure solve: Bi-CGSTAB with each preconditioner on 48×40, 96×80, 192×160.

    python benchmarks/pressure_solver.py [--repeats N] [--boundaries channel|inlet-outflow]

Density field: water (1000 kg/m³) holding eight discs of 2500 kg/m³ (density ratio 2.5), domain 60 mm × 50 mm,
either a periodic channel (periodic x, no-slip floor and lid; the default) or an inlet–outflow channel (uniform inlet
of 0.1 m/s at x = 0, outflow at x = L, no-slip floor and lid: a Dirichlet pressure side). Prints, per grid and
preconditioner:

* one solve of ∇·(β∇φ) = b (random b) from φ = 0 to the relative residual 1e-3 (the default ε_φ)
  and 1e-8: iterations, time per solve [ms], time per cell and iteration [ns];
* one C-HSMAC projection (``pressure.project``, default settings but D₀ = 1e-6 · U/Δx with
  U = 0.1 m/s) of face velocities from a smooth centre field plus 1 % noise, including the
  per-step coefficient re-coarsening: outer / inner iterations and time [ms].

Timings are the minimum over ``--repeats`` runs after a warm-up (numba compilation excluded). The
machine is shared: treat them as noisy, the iteration counts as exact.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mics_core import pressure as P
from mics_core.boundary import BoundaryConditions, Side
from mics_core.grid import Grid
from mics_core.linear.poisson import PoissonSolver
from mics_core.parameters import FaceInterpolation, Preconditioner, PressureSettings

SHAPES = ((48, 40), (96, 80), (192, 160))


def blob_density(grid: Grid) -> np.ndarray:
    x, y = grid.centre_mesh()
    rng = np.random.default_rng(0)
    rho = np.full(grid.shape, 1000.0)
    radius = 0.1 * grid.length_y
    for _ in range(8):
        cx, cy = rng.uniform(0, grid.length_x), rng.uniform(0, grid.length_y)
        rho = np.where((x - cx) ** 2 + (y - cy) ** 2 < radius**2, 2500.0, rho)
    padded = grid.new_scalar(1000.0)
    grid.interior(padded)[...] = rho
    return padded


def best_time(function, repeats: int) -> float:
    function()
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--boundaries", choices=("channel", "inlet-outflow"), default="channel")
    args = parser.parse_args()
    boundaries = (BoundaryConditions.periodic_channel() if args.boundaries == "channel" else
                  BoundaryConditions(Side.inlet(0.1), Side.outflow(), Side.no_slip(), Side.no_slip()))
    print("boundaries:", args.boundaries)
    dt = 2e-4
    print("machine shared: timings are noisy (minimum of", args.repeats, "runs); iteration counts exact")
    print(f"{'grid':>9} {'precond':>9} | {'it@1e-3':>7} {'ms':>7} | {'it@1e-8':>7} {'ms':>7} {'ns/cell/it':>10} |"
          f" {'project out/in':>14} {'ms':>7}")
    for nx, ny in SHAPES:
        grid = Grid(nx, ny, 0.06, 0.05)
        rho = blob_density(grid)
        beta = P.face_coefficients(rho, grid, boundaries)
        rhs = np.random.default_rng(1).standard_normal(grid.shape)
        x, y = grid.centre_mesh()
        velocity = grid.new_vector()
        grid.interior(velocity)[0] = 0.1 * np.sin(2 * np.pi * x / grid.length_x) * np.sin(np.pi * y / grid.length_y)
        grid.interior(velocity)[1] = 0.1 * np.cos(2 * np.pi * y / grid.length_y) * np.cos(2 * np.pi * x / grid.length_x)
        grid.interior(velocity)[...] += 1e-3 * np.random.default_rng(2).standard_normal((2, nx, ny))
        start_faces = P.interpolate_to_faces(velocity, grid, boundaries, 0.0, FaceInterpolation.LINEAR)
        for preconditioner in Preconditioner:
            solver = PoissonSolver(grid, boundaries, preconditioner)
            solver.set_coefficients(beta)
            results = []
            for tolerance in (1e-3, 1e-8):
                phi = np.zeros(grid.shape)
                stats = {}

                def run():
                    phi[...] = 0.0  # every solve starts from φ = 0
                    _, stats["s"] = solver.solve(rhs, phi, tolerance=tolerance, max_iterations=5000)

                seconds = best_time(run, args.repeats)
                results.append((stats["s"].iterations, seconds))
            settings = PressureSettings(divergence_tolerance=1e-6 * 0.1 / grid.dx, preconditioner=preconditioner,
                                        max_inner_iterations=5000)
            workspace = P.PressureWorkspace(grid, boundaries, preconditioner)
            report = {}

            def run_project():
                face = start_faces.copy()
                p = grid.new_scalar()
                report["r"] = P.project(face, p, beta, grid, boundaries, dt, settings, workspace=workspace)

            project_seconds = best_time(run_project, args.repeats)
            (it3, t3), (it8, t8) = results
            r = report["r"]
            per_cell = t8 / max(it8, 1) / grid.cells * 1e9
            print(f"{nx:>4}×{ny:<4} {preconditioner.name:>9} | {it3:>7} {t3 * 1e3:7.3f} | {it8:>7} {t8 * 1e3:7.3f}"
                  f" {per_cell:10.1f} | {r.outer_iterations:>6}/{r.inner_iterations:<7} {project_seconds * 1e3:7.3f}")


if __name__ == "__main__":
    main()
