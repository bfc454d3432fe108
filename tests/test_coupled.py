"""Coupled step (docs/method.md §3 steps 5–8, mics_core.coupling): rest states, a disc carried by the flow,
force variants (docs/method.md §8a) and the fixed cylinder's density independence.

Measured numbers behind the tolerances are in docs/validation.md §4 (regenerate with
``python validation/coupled_measurements.py``). Fast tests run by default; ``slow`` ones with
``pytest -m slow``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))

from coupled_measurements import neutral_disc, resting_disc  # noqa: E402

from mics_core.cases.fixed_cylinder import FixedCylinderCase, run  # noqa: E402
from mics_core.coupling import CouplingScheme  # noqa: E402
from mics_core.parameters import GravityPlacement  # noqa: E402
from mics_core.rigid_constraint import CouplingSettings  # noqa: E402


# -- a disc resting on fixed discs in still water ------------------------------------------------
@pytest.mark.parametrize("scheme", list(CouplingScheme))
def test_resting_disc_particle_equation_gravity_stays_put(scheme):
    """Default gravity placement: the submerged weight is in eq. (13) only, so a disc resting in its pocket feels (next
    to) no fluid force and its two contacts carry F_G (issue criterion: drift < 1e-4 d, fluid force < 1 % of F_G).
    The bounds below are far tighter: drift and force are set by the coupling's own tolerances, not by the flow.
    Measured over 1000 steps after 0.04 s of settling, PAPER / RIGID_PREDICTOR / CONSTRAINED: drift 1.5e-11 / 4.2e-11 /
    4.1e-10 d, mean vertical fluid force 4.0e-10 / 1.3e-7 / 1.1e-5 F_G, largest flow speed 2.7e-8 / 9.6e-9 / 8.7e-5
    √(g d) (docs/validation.md §7.3)."""
    r = resting_disc(GravityPlacement.PARTICLE_EQUATION, time_step=2e-4, settle_time=0.04, hold_steps=1000,
                     scheme=scheme)
    assert r["drift"] < 1e-8
    # the constrained coupling accepts a body velocity whose residual force is below force_tolerance = 1e-4 F_G
    force_bound = 1e-4 if scheme is CouplingScheme.CONSTRAINED else 1e-6
    assert abs(r["fluid"][1]) < force_bound and abs(r["fluid"][0]) < force_bound
    assert r["contact"][1] + r["fluid"][1] == pytest.approx(1.0, abs=1e-6)  # the contacts carry the rest of F_G
    assert abs(r["contact"][0]) < force_bound
    if scheme is CouplingScheme.CONSTRAINED:
        # that residual is the same every step while the grain rests, so it stirs a slow current that grows with
        # time (8.7e-5 √(g d) after these 1000 steps, 3.5e-4 after 8000); it scales with the force tolerance, which
        # the next test shows
        assert r["max_speed"] < 2e-4
    else:
        assert r["max_speed"] < 1e-6  # spurious velocity, in √(g d)


def test_resting_disc_spurious_current_is_the_body_velocity_tolerance():
    """The constrained coupling's current around a resting grain (previous test) comes from the body-velocity
    iteration's force tolerance, not from the flow solve: at force_tolerance 1e-6 (100 times tighter) and a velocity
    tolerance of 1e-5, measured drift 4e-10 d, fluid force −4.8e-9 F_G and largest speed 4.5e-8 √(g d) (against 1.1e-5
    F_G and 8.7e-5 √(g d) at the default; 1e-5 alone gives 1.1e-6 F_G and 8.6e-6 √(g d))."""
    tight = CouplingSettings(force_tolerance=1e-6, velocity_tolerance=1e-5)
    r = resting_disc(GravityPlacement.PARTICLE_EQUATION, time_step=2e-4, settle_time=0.04, hold_steps=1000,
                     scheme=CouplingScheme.CONSTRAINED, coupling=tight)
    assert abs(r["fluid"][1]) < 1e-7 and abs(r["fluid"][0]) < 1e-7
    assert r["max_speed"] < 1e-6


@pytest.mark.pinned
def test_resting_disc_grid_gravity_balance_and_measured_spurious_support(pinned):
    """Gravity on the grid (docs/method.md §2): the disc still stays put and the forces balance, but part of its
    weight is carried by the fluid — the known flaw. This test pins the *measured* numbers of the paper's
    explicit order at 8 cells per d and Δt = 2e-4 s (docs/method.md §2's MAC probe predicted +0.17 F_G), in
    tests/data/pinned.json: the upward eq. (15) fluid force, the grid body force integrated with the eq. (15)
    weights (partially covered cells carry (1 − ρ_f/ρ_c) g < (1 − ρ_f/σ) g) and the support the contacts are
    left with, all in F_G.

    If a change moves these numbers, the flaw changed: update docs/validation.md §4 with it.
    """
    r = resting_disc(GravityPlacement.GRID, time_step=2e-4, settle_time=0.04, hold_steps=1000)
    assert r["drift"] < 1e-4
    # equilibrium: contact + fluid + body = 0 within 1 % of F_G
    assert r["contact"][1] + r["fluid"][1] + r["body"][1] == pytest.approx(0.0, abs=0.01)
    assert r["fluid"][1] > 0.05  # the flaw: the fluid carries part of the weight
    pinned.check("resting_disc.grid_gravity.paper.fluid_force_y", r["fluid"][1])
    pinned.check("resting_disc.grid_gravity.paper.body_force_y", r["body"][1])
    pinned.check("resting_disc.grid_gravity.paper.contact_force_y", r["contact"][1])


# -- a neutrally buoyant disc in uniform periodic flow -------------------------------------------
@pytest.mark.parametrize("scheme", list(CouplingScheme))
def test_neutral_disc_moving_with_the_flow_keeps_moving_with_it(scheme):
    """σ = ρ_f, fully periodic box, u = U everywhere and v = U: nothing may change (measured to 1e-14)."""
    r = neutral_disc(start_with_flow=True, steps=300, scheme=scheme)
    assert r["particle_velocity"][0] == pytest.approx(1.0, abs=1e-6)
    assert abs(r["particle_velocity"][1]) < 1e-6
    assert r["fluid_spread"] < 1e-6


@pytest.fixture(scope="module", params=list(CouplingScheme), ids=lambda scheme: scheme.value)
def neutral_disc_from_rest(request):
    """σ = ρ_f disc released at rest in u = U, 4 d × 4 d periodic box, 1500 steps (23 d/U)."""
    return request.param, neutral_disc(start_with_flow=False, steps=1500, box=4, scheme=request.param)


def test_neutral_disc_started_at_rest_is_carried_by_the_flow(neutral_disc_from_rest):
    """The disc and the fluid relax to one common velocity: |v − ū| < 1e-3 U, fluid spread < 2e-3 U (measured after
    1500 steps, 23 d/U: |v − ū| 2.1e-4 / 3.3e-4 / 2.0e-4 U, spread 4.8e-4 / 7.4e-4 / 4.6e-4 U for constrained /
    paper / rigid predictor)."""
    scheme, r = neutral_disc_from_rest
    assert r["particle_velocity"][0] == pytest.approx(r["fluid_mean"], abs=1e-3)
    assert r["fluid_spread"] < 2e-3


def test_neutral_disc_started_at_rest_moves_straight(neutral_disc_from_rest):
    """Nothing pushes the disc sideways: |v_y| < 1e-3 U. Measured after 1500 steps: constrained 2.4e-5 U (0.0019 U
    before the swept-cell exchange), paper's order 7.2e-4 U, rigid predictor 2.7e-4 U."""
    scheme, r = neutral_disc_from_rest
    assert abs(r["particle_velocity"][1]) < 1e-3


def test_neutral_disc_started_at_rest_conserves_momentum(neutral_disc_from_rest, request):
    """Physically the common velocity is U (1 − φ) (momentum conservation, φ = solid area fraction):
    0.95091 U in the 4 d box.

    * RIGID_PREDICTOR: measured 0.95106 U, momentum change +1.8e-4 — passes.
    * PAPER (the paper's order): measured 0.93537 U, momentum change −1.6 % (−0.70 % in a 6 d box). The
      fluid step loses only 1.3e-4; the rest is lost in step 8, because eq. (15) gives the particle
      Σ α σ ΔV (u_f − uⁿ) while step 8 removes Σ α ρ ΔV (u_f − v), and in partially covered cells
      uⁿ = (1 − α) u_fⁿ + α v ≠ v (docs/method.md §8a). Strict xfail with the measured gap.
    * CONSTRAINED: measured momentum change −6.8e-4 with the continuous wall shear (the default; the advective QSI
      form and the wall shear are not exactly conservative, docs/method.md §8b); −1.06e-3 with the cell wall shear,
      −1.6e-3 before the swept-cell exchange.
    """
    scheme, r = neutral_disc_from_rest
    if scheme is CouplingScheme.PAPER:
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            "measured: the paper's order loses 1.6 % of the mixture momentum (step 8 vs eq. 15, docs/method.md §8a)")))
    assert abs(r["momentum_change"]) < 1e-3
    assert r["particle_velocity"][0] == pytest.approx(r["expected"], abs=1e-3)


@pytest.mark.pinned
def test_resting_disc_grid_gravity_rigid_predictor_measured_support(pinned):
    """RIGID_PREDICTOR with gravity on the grid: the spurious upward support is smaller than the paper's order's (the
    pinned numbers, tests/data/pinned.json; Δt = 2e-4 s, 8 cells per d); forces balance, the disc stays put."""
    r = resting_disc(GravityPlacement.GRID, time_step=2e-4, settle_time=0.04, hold_steps=1000,
                     scheme=CouplingScheme.RIGID_PREDICTOR)
    assert r["drift"] < 1e-6
    assert r["contact"][1] + r["fluid"][1] + r["body"][1] == pytest.approx(0.0, abs=1e-6)
    assert 0.0 < r["fluid"][1] < pinned.value("resting_disc.grid_gravity.paper.fluid_force_y")
    pinned.check("resting_disc.grid_gravity.rigid_predictor.fluid_force_y", r["fluid"][1])


# -- fixed cylinder: force variants and density (slow) -------------------------------------------
def test_fixed_cylinder_reports_both_force_variants_at_neutral_density():
    """For σ = ρ_f the eq. (15) force and the momentum-exchange diagnostic are both finite and of the
    same sign; the exchange is larger (it includes the whole partially covered cells). Coarse and short:
    this only guards the plumbing (CoupledStepReport.momentum_exchange_force)."""
    case = FixedCylinderCase(reynolds=20, cells_per_diameter=8, upstream=3, downstream=6, height=6, density_ratio=1.0,
                             duration=2.0, averaging_window=0.5, coupling_scheme=CouplingScheme.PAPER)
    r = run(case)
    assert np.all(np.isfinite(r.drag_coefficient)) and np.all(np.isfinite(r.drag_coefficient_momentum_exchange))
    assert r.mean_drag > 0 and r.mean_drag_momentum_exchange > r.mean_drag


@pytest.fixture(scope="module")
def cylinder_density_runs():
    """Re = 40, 20 cells per d, t = 10 d/U, σ/ρ_f = 2.5, 10, 1000 (validation/drag_curve.py --group density)."""
    runs = {}
    for sigma in (2.5, 10.0, 1000.0):
        case = FixedCylinderCase(reynolds=40, cells_per_diameter=20, upstream=8, downstream=16, height=16,
                                 density_ratio=sigma, duration=10.0, averaging_window=1.0)
        runs[sigma] = run(case)
    return runs


@pytest.mark.slow
def test_fixed_cylinder_momentum_exchange_drag_does_not_depend_on_a_grain_like_density(cylinder_density_runs):
    """Over the range of natural grains and beyond (σ/ρ_f = 2.5 to 10) the validated drag of a held body, the
    momentum exchange, does not depend on the density assigned to it: measured 1.6872 and 1.6872 with the default
    constrained coupling (1.702 and 1.702 with the paper's order)."""
    mx = [cylinder_density_runs[s].drag_coefficient_momentum_exchange[-1] for s in (2.5, 10.0)]
    assert max(mx) / min(mx) - 1 < 0.01


@pytest.mark.slow
def test_fixed_cylinder_drag_does_not_depend_on_its_density(cylinder_density_runs):
    """The issue's goal: neither estimator may depend on the density (within 1 %), up to σ/ρ_f = 1000. Measured with
    the default constrained coupling (Re = 40, 20 cells/d, t = 10 d/U): C_d 1.6872 for σ/ρ_f = 2.5, 10 and 1000, equal
    to 1e-15 — its force is the fluid's surface force on the body share of the cells, in which σ does not enter
    (docs/method.md §8b). With the paper's order eq. (15) did depend on it (1.517 / 1.603 / 1.987) and at
    σ/ρ_f = 1000 the flow itself changed (momentum exchange 1.702 / 1.702 / 2.001; docs/validation.md §4)."""
    for series in ("drag_coefficient", "drag_coefficient_momentum_exchange"):
        drags = [getattr(r, series)[-1] for r in cylinder_density_runs.values()]
        assert max(drags) / min(drags) - 1 < 0.01, series
