"""Inertial (added-mass) forces in an impulsively accelerated flow: the coupling schemes against potential flow.

The case is :mod:`mics_core.cases.accelerated_disc` (12 d periodic box at rest, a mean pressure gradient switched
on at t = 0, one step). Over that step the boundary layer is far thinner than a cell (√(ν Δt) = 0.014 mm
against Δx ≥ 0.3 mm), so the exact answer is potential flow: a free disc accelerates at b/a = 2/(s + 1), a held
disc feels 2 ρ_f V a. The ratios do not depend on Δt or G (measured: Δt = 1e-4 … 4e-4 s, G = 10 … 100 Pa/m), as
an impulsive response should not, nor on the box (24 d gives the same four digits).

What this shows (docs/validation.md §4.5):

* The paper's order (``CouplingScheme.PAPER``) gets the free disc right: b/a converges at first order to
  2/(s + 1), Richardson-extrapolated within 0.2 %.
* For a **held** disc, the paper's order reports the *free* disc's inertial force, 2 s/(s + 1) ρ_f V a, not
  2 ρ_f V a. During the projection the disc region is heavy fluid that is free to accelerate, and step 8 stops
  it only afterwards; both eq. (15) and the momentum exchange converge to 2 s/(s + 1). The inertial part of
  the force on a disc held by its contacts in an accelerating flow is therefore low by the factor
  s/(s + 1): 0.71 at s = 2.5.
* ``RIGID_PREDICTOR`` imposes the held motion before the projection but lets the projection move the disc's
  faces again, and lands in between: 1.70–1.71 ρ_f V a for the held disc, and b/a = 0.68 instead of 0.571 for
  the free disc, at every resolution. It is not the better option for accelerating flows.
"""

from __future__ import annotations

import pytest

from mics_core.cases.accelerated_disc import (HELD_FORCE_RATIO, AcceleratedDiscCase, first_step,
                                              free_acceleration_ratio)
from mics_core.coupling import CouplingScheme


def _richardson(values):
    """First-order Richardson extrapolation of the last two of a halving sequence."""
    return 2.0 * values[-1] - values[-2]


def test_free_disc_gets_the_potential_flow_added_mass_in_the_papers_order():
    """b/a → 2/(s + 1) = 0.5714 at s = 2.5. Measured 0.6049 / 0.5891 / 0.5806 at 8 / 16 / 32 cells per d (errors
    5.9 / 3.1 / 1.6 %, first order), extrapolated 0.5721."""
    exact = free_acceleration_ratio(2.5)
    ratios = [first_step(AcceleratedDiscCase(2.5, n)).acceleration_ratio for n in (8, 16, 32)]
    errors = [r / exact - 1 for r in ratios]
    assert errors[0] > errors[1] > errors[2] > 0
    assert 1.6 < errors[0] / errors[1] < 2.4 and 1.6 < errors[1] / errors[2] < 2.4  # first order
    assert _richardson(ratios) == pytest.approx(exact, rel=2e-3)


def test_a_held_disc_gets_the_free_discs_inertial_force_in_the_papers_order():
    """The measured limitation, pinned: both force estimates of a held disc converge to the free disc's
    2 s/(s + 1) ρ_f V a = 1.4286 (s = 2.5), not 2. Measured eq. (15) 1.5122 / 1.4727 / 1.4515, momentum exchange
    1.4345 / 1.4320 / 1.4307 at 8 / 16 / 32 cells per d; extrapolated 1.4303 and 1.4294."""
    free_body = 2.5 * free_acceleration_ratio(2.5)
    runs = [first_step(AcceleratedDiscCase(2.5, n, held=True)) for n in (8, 16, 32)]
    assert _richardson([r.fluid_force_ratio for r in runs]) == pytest.approx(free_body, rel=3e-3)
    assert _richardson([r.momentum_exchange_ratio for r in runs]) == pytest.approx(free_body, rel=3e-3)
    assert runs[-1].fluid_force_ratio < 0.75 * HELD_FORCE_RATIO  # 27 % below the held-body value


@pytest.mark.xfail(strict=True, reason="measured at 16 cells per d, s = 2.5: held disc F/(2 ρ_f V a) − 1 = −26.4 % "
                   "(paper's order) and −14.6 % (rigid predictor) (docs/validation.md §4.5)")
@pytest.mark.parametrize("scheme", [CouplingScheme.PAPER, CouplingScheme.RIGID_PREDICTOR], ids=lambda s: s.value)
def test_held_disc_gets_the_potential_flow_inertia(scheme):
    """What a coupling that treats held particles as rigid in the projection gives; these two schemes do not."""
    held = first_step(AcceleratedDiscCase(2.5, 16, held=True, scheme=scheme))
    assert held.fluid_force_ratio == pytest.approx(HELD_FORCE_RATIO, rel=0.05)


@pytest.mark.xfail(strict=True, reason="measured at 16 cells per d, s = 2.5: free disc (b/a)/(2/(s + 1)) − 1 = +19.5 % "
                   "with the rigid predictor (docs/validation.md §4.5)")
def test_free_disc_gets_the_potential_flow_inertia_with_the_rigid_predictor():
    """The rigid predictor's free disc. (The paper's order's free disc, +3.1 % at 16 cells per d, converges to the
    potential-flow value at first order: the test above.)"""
    free = first_step(AcceleratedDiscCase(2.5, 16, scheme=CouplingScheme.RIGID_PREDICTOR))
    assert free.acceleration_ratio == pytest.approx(free_acceleration_ratio(2.5), rel=0.05)


@pytest.mark.parametrize("specific_gravity", [1.5, 2.5, 10.0])
def test_constrained_coupling_gives_held_and_free_discs_the_potential_flow_inertia(specific_gravity):
    """The constrained coupling (rigid constraint in the projection, body velocity iterated) against potential
    flow, with the force that moves the particle. Measured held F/(2 ρ_f V a) − 1 = −1.72 / −0.37 / −0.04 % and
    free (b/a)/(2/(s + 1)) − 1 = −0.34 / −0.07 / −0.00 % (s = 1.5), −0.74 / −0.15 / −0.02 % (2.5),
    −1.41 / −0.30 / −0.03 % (10) at 8 / 16 / 32 cells per d: within 3 % everywhere, converging."""
    scheme = CouplingScheme.CONSTRAINED
    exact_free = free_acceleration_ratio(specific_gravity)
    held_errors, free_errors = [], []
    for cells in (8, 16, 32):
        held = first_step(AcceleratedDiscCase(specific_gravity, cells, held=True, scheme=scheme))
        free = first_step(AcceleratedDiscCase(specific_gravity, cells, scheme=scheme))
        held_errors.append(abs(held.fluid_force_ratio / HELD_FORCE_RATIO - 1))
        free_errors.append(abs(free.acceleration_ratio / exact_free - 1))
    assert max(held_errors) < 0.03 and max(free_errors) < 0.03
    assert held_errors[0] > held_errors[1] > held_errors[2]
    assert free_errors[0] > free_errors[1] > free_errors[2]
    assert held_errors[-1] < 0.002 and free_errors[-1] < 0.002
