"""The constrained coupling's sub-grid time scale τ (``CouplingSettings.sub_grid_time_scale``, docs/method.md §8b).

With τ = Δt (None, the default) the face–centre pressure coupling and the wall-shear relaxation are re-derived from
each step's Δt, and a held body's surface pressure and lift have no Δt → 0 limit on a fixed grid
(docs/validation.md §7.2: in the walled channel at 10 cells per d the surface Δp grows by 3 % per halving of Δt with
no sign of settling). With τ fixed they converge at first order in Δt.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mics_core import formulas
from mics_core.cases.fixed_cylinder import ChannelWalls, FixedCylinderCase, run
from mics_core.cases.settling_disc import SettlingDiscCase, run as run_settling
from mics_core.parameters import FluidProperties
from mics_core.rigid_constraint import CouplingSettings, face_memory_weight, sub_grid_time

FLUID = FluidProperties(1.0, 1.0e-3, (0.0, 0.0))


def _channel(cells: int, kappa: float, duration: float, tau_kappa: float | None) -> FixedCylinderCase:
    """Schäfer & Turek's 2D-1 channel (validation/channel_benchmark.py) at ν Δt/Δx² = ``kappa``; τ = ``tau_kappa``
    Δx²/ν (None: τ = Δt). Its height 4.1 d is the nearest whole number of cells (4.125 d = 33 cells at 8 cells per d,
    which the core used to round 4.1 d to silently; 4.1 d itself at 10 and 20)."""
    return FixedCylinderCase(reynolds=20.0, cells_per_diameter=cells, upstream=2.0, downstream=20.0,
                             height=round(4.1 * cells) / cells,
                             walls=ChannelWalls.NO_SLIP, centre_offset=(0.0, -0.05 * cells), diameter=0.1, fluid=FLUID,
                             viscous_number=kappa, courant_number=0.3, duration=duration, averaging_window=min(5.0, duration),
                             sub_grid_time_scale=(None if tau_kappa is None
                                                  else formulas.viscous_time(tau_kappa, 0.1 / cells, FLUID.kinematic_viscosity)))


def test_a_sub_grid_time_scale_must_be_a_positive_time_not_shorter_than_the_time_step():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="sub_grid_time_scale"):
            CouplingSettings(sub_grid_time_scale=bad)
    assert sub_grid_time(CouplingSettings(), 0.01) == 0.01
    assert face_memory_weight(CouplingSettings(), 0.01) == 0.0
    assert face_memory_weight(CouplingSettings(sub_grid_time_scale=0.04), 0.01) == pytest.approx(0.75)
    # a τ that is Δt up to rounding is Δt: the default scheme, no face memory
    assert sub_grid_time(CouplingSettings(sub_grid_time_scale=0.01 * (1.0 + 1e-12)), 0.01) == 0.01
    assert face_memory_weight(CouplingSettings(sub_grid_time_scale=0.01 * (1.0 - 1e-12)), 0.01) == 0.0
    # τ = K Δx²/ν is the time whose viscous number is K
    assert formulas.viscous_number(1e-3, formulas.viscous_time(1.0 / 12.0, 0.01, 1e-3), 0.01) == pytest.approx(1.0 / 12.0)
    with pytest.raises(ValueError, match="shorter than the time step"):
        sub_grid_time(CouplingSettings(sub_grid_time_scale=0.005), 0.01)
    with pytest.raises(ValueError, match="shorter than the time step"):
        run(_channel(8, 1.0 / 12.0, 0.5, 1.0 / 24.0))


def test_a_sub_grid_time_scale_equal_to_the_time_step_is_the_default_scheme_bit_for_bit():
    """τ = Δt keeps no face memory (λ = 0) and the wall-shear factor of the default: same numbers, held and free."""
    held = [run(_channel(8, 1.0 / 12.0, 3.0, k)) for k in (None, 1.0 / 12.0)]
    assert np.array_equal(held[0].drag_coefficient, held[1].drag_coefficient)
    assert np.array_equal(held[0].lift_coefficient, held[1].lift_coefficient)
    base = SettlingDiscCase(cells_per_diameter=8, duration=0.05)
    free = [run_settling(c) for c in (base, dataclasses.replace(base, sub_grid_time_scale=base.resolved_time_step()))]
    assert np.array_equal(free[0].velocity, free[1].velocity)
    assert np.array_equal(free[0].angular_velocity, free[1].angular_velocity)


def test_held_cylinder_force_and_surface_pressure_converge_in_the_time_step_with_a_fixed_sub_grid_time_scale():
    """The walled channel at 8 cells per d, τ = Δx²/(12 ν), ν Δt/Δx² = 1/12, 1/24, 1/48 (≈ 10 s). (The channel is 33
    cells, 4.125 d, at this resolution; only the time step is studied here.)

    First-order convergence: each quantity moves monotonically and halving Δt halves its change, so the increment
    ratio (Q₃ − Q₂)/(Q₂ − Q₁) must lie in (0, 0.7). Measured with the default (continuous) wall shear: C_d 5.6910 /
    5.6572 / 5.6402 (ratio 0.50), C_l 0.04587 / 0.04619 / 0.04641 (0.69), surface Δp 0.11551 / 0.11536 / 0.11528 Pa
    (0.56), whose κ = 1/12 value lies +0.30 % from its Δt → 0 limit extrapolated geometrically with that ratio
    (issue 9 item 5: < 1 %). C_l's ratio, 0.69, is slower than first order and close to the bound. With
    τ = Δt the same runs give C_l 0.04587 / 0.05518 / 0.06692 (ratio 1.26) and Δp 0.11551 / 0.11798 / 0.12076 (1.12:
    growing, 4.5 % in all). The cell wall shear, for comparison: C_d ratio 0.50, C_l 0.52, Δp 0.60 with τ fixed
    (Δp +0.15 % from its limit); with τ = Δt −0.47, −0.86, 1.12.
    """
    runs = [run(_channel(8, kappa, 20.0, 1.0 / 12.0)) for kappa in (1.0 / 12.0, 1.0 / 24.0, 1.0 / 48.0)]
    for quantity in ("mean_drag", "mean_lift", "pressure_difference"):
        a, b, c = (getattr(r, quantity) for r in runs)
        assert 0.0 < (c - b) / (b - a) < 0.7, (quantity, a, b, c)
    a, b, c = (r.pressure_difference for r in runs)
    ratio = (c - b) / (b - a)
    limit = c + (c - b) * ratio / (1.0 - ratio)
    assert abs(a / limit - 1.0) < 0.01, (a, b, c, limit)


@pytest.mark.slow
def test_settling_disc_converges_in_the_time_step_with_a_fixed_sub_grid_time_scale():
    """The closed-box settling disc at 8 cells per d, τ = Δx²/(12 ν), ν Δt/Δx² = 1/12, 1/24, 1/48 (≈ 45 s).
    Measured with the continuous wall shear (the default): Re_max 13.9531 / 13.9807 / 13.9959 (increment ratio 0.55;
    κ = 1/12 lies −0.41 % from the limit 14.011); with τ = Δt 13.9531 / 13.9578 / 13.9445 (not monotone, ratio −2.8,
    within 0.1 %). The cell wall shear: 14.3607 / 14.3896 / 14.4056 (ratio 0.55), with τ = Δt 14.361 / 14.347 / 14.315
    (ratio 2.3)."""
    base = SettlingDiscCase(cells_per_diameter=8)
    tau = formulas.viscous_time(1.0 / 12.0, base.spacing, base.fluid.kinematic_viscosity)
    re = [run_settling(dataclasses.replace(base, viscous_number=kappa, sub_grid_time_scale=tau)).maximum_reynolds
          for kappa in (1.0 / 12.0, 1.0 / 24.0, 1.0 / 48.0)]
    assert 0.0 < (re[2] - re[1]) / (re[1] - re[0]) < 0.7, re
    limit = 2.0 * re[2] - re[1]
    assert abs(re[0] / limit - 1.0) < 0.01, re


@pytest.mark.slow
def test_held_disc_stokes_drag_converges_in_the_time_step_with_a_fixed_sub_grid_time_scale():
    """The settling frame's held disc at Re = 0.1 (Faxén's confined Stokes drag, d/H = 1/8), 8 cells per d, 2 s,
    τ = Δx²/(12 ν), ν Δt/Δx² = 1/12, 1/24, 1/48 (≈ 2 min): F/(μ U) moves by less than 0.1 % over the three steps.
    Measured with the continuous wall shear (the default): −0.224 / −0.217 / −0.244 % from Faxén; with τ = Δt it has no
    Δt → 0 limit in sight: −0.224 / +0.308 / +0.769 % (the cell wall shear: −2.12 / −1.34 / −0.64 %, τ fixed
    −2.121 / −2.119 / −2.119 %). `python validation/sub_grid_time_scale.py`, docs/validation.md §7.2a."""
    from mics_core.cases.settling_frames import ChannelFrameCase, faxen_error, frame_drag_coefficient

    base = ChannelFrameCase(cells_per_diameter=8, reynolds=0.1, duration=2.0)
    tau = formulas.viscous_time(1.0 / 12.0, base.diameter / base.cells_per_diameter, base.fluid.kinematic_viscosity)
    cases = [dataclasses.replace(base, viscous_number=kappa, sub_grid_time_scale=tau)
             for kappa in (1.0 / 12.0, 1.0 / 24.0, 1.0 / 48.0)]
    errors = [faxen_error(case, frame_drag_coefficient(case)[0]) for case in cases]
    assert max(errors) - min(errors) < 1e-3, errors


def test_the_face_memory_survives_a_restarted_clock_and_is_dropped_when_particles_are_placed():
    """With τ > Δt the next step adds λ (û − interp u) of the last one. Restarting the clock between phases only
    relabels t and the step counter, so the step after it must be the one it would have been, bit for bit; placing
    the particles by hand starts from the new geometry, with no memory (as the first step of a run)."""
    from mics_core.cases.settling_disc import build
    from mics_core.coupled_simulation import CoupledSimulation

    base = SettlingDiscCase(cells_per_diameter=8, duration=0.05)
    case = dataclasses.replace(base, sub_grid_time_scale=4.0 * base.resolved_time_step())
    runs = [CoupledSimulation(build(case)) for _ in range(3)]
    for simulation in runs:
        simulation.run(steps=6)
    assert runs[0].workspace.constraint.face_memory_step == runs[0].state.step == 6
    runs[1].restart_clock()
    runs[2].place()
    assert runs[2].workspace.constraint.face_memory_step == -1
    for simulation in runs:
        simulation.run(steps=1)
    assert np.array_equal(runs[0].state.velocity, runs[1].state.velocity)
    assert np.array_equal(runs[0].particles.velocity, runs[1].particles.velocity)
    assert runs[1].state.step == 1 and runs[1].workspace.constraint.face_memory_step == 1
    # without the memory the step differs (the memory is in use in this test), by the measure of one step's λ D
    assert not np.array_equal(runs[0].state.velocity, runs[2].state.velocity)
