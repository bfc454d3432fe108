"""Lid-driven square cavity (docs/method.md §7: no-slip walls with a prescribed wall velocity).

Side L, no-slip on all four sides, the lid at y = L moving at U along +x; Re = U L/ν. No exact
solution; the tests check boundedness, mass conservation and the lid's momentum input (the classic
benchmark is Ghia, Ghia & Shin 1982).
"""

from __future__ import annotations

from ..boundary import BoundaryConditions, Side
from ..grid import Grid
from ..parameters import FluidProperties, PressureSettings, SolverSettings
from ..simulation import FluidCase
from ..state import FlowState


def cavity(n: int = 32, lid_velocity: float = 1.0, side: float = 1.0, reynolds: float = 100.0, density: float = 1000.0,
           courant: float = 0.3, diffusion_number: float = 0.1, time_step: float | None = None,
           pressure: PressureSettings | None = None) -> FluidCase:
    """Build an ``n × n`` lid-driven cavity.

    Parameters
    ----------
    lid_velocity : U [m/s]. side : L [m]. reynolds : U L/ν. density : ρ [kg/m³].
    time_step : default min(courant·Δx/U, diffusion_number·Δx²/ν) [s]. The explicit viscous term and the QSI
        advection limit each other (docs/method.md §3, "Viscous stability"; the scan in
        :mod:`mics_core.cases.fixed_cylinder`): at a
        local Courant number of 0.3 the largest stable diffusion number is ≈ 0.12, so the default is 0.1. (With
        0.15, ``cavity(64)`` blew up at step 196, measured.)
    pressure : default D₀ = 1e-8 U/Δx.
    """
    grid = Grid(n, n, side, side)
    nu = lid_velocity * side / reynolds
    if time_step is None:
        time_step = min(courant * grid.dx / lid_velocity, diffusion_number * grid.dx**2 / nu)
    if pressure is None:
        pressure = PressureSettings(divergence_tolerance=1e-8 * lid_velocity / grid.dx, solver_tolerance=1e-6)
    fluid = FluidProperties(density=density, kinematic_viscosity=nu, gravity=(0.0, 0.0))
    settings = SolverSettings(time_step=time_step, pressure=pressure)
    bcs = BoundaryConditions(Side.no_slip(), Side.no_slip(), Side.no_slip(), Side.no_slip(lid_velocity))
    state = FlowState.at_rest(grid, density, density * nu)
    return FluidCase(grid, bcs, state, fluid, settings, None,
                     f"lid-driven cavity {n}², U = {lid_velocity} m/s, Re = {reynolds}")
