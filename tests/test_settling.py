"""A disc settling in a closed box (:mod:`mics_core.cases.settling_disc`, the standard 2-D sedimentation benchmark).

The grid and time-step studies are ``validation/settling_benchmark.py`` (docs/validation.md §7); here the quick
8-cells-per-d run: symmetry (a start on the box's symmetry line must fall straight, without spin) and the
measured gap to the published Re_max ≈ 17.3.
"""

from __future__ import annotations

import pytest

from mics_core.cases.settling_disc import PUBLISHED_MAXIMUM_REYNOLDS, SettlingDiscCase, run
from mics_core.coupling import CouplingScheme
from mics_core.rigid_constraint import WallShearModel


@pytest.fixture(scope="module", params=[CouplingScheme.CONSTRAINED, CouplingScheme.PAPER], ids=lambda s: s.value)
def settling(request):
    return request.param, run(SettlingDiscCase(cells_per_diameter=8, coupling_scheme=request.param))


def test_symmetric_release_falls_straight_without_spin(settling):
    """A start on the symmetry line must fall straight: lateral drift < 0.01 d, |ω| d/|v| < 1e-3. Measured at 8
    cells per d: paper's order drift 1e-5 d, spin 2e-5. The constrained coupling's spin grew from round-off to
    1.4e-3 until the swept-cell exchange made the moving body pay for the fluid momentum its geometry update
    creates (docs/method.md §8b step 5); measured then 1.5e-6, drift 4e-7 d (with the cell wall shear, the default
    at the time; the continuous default passes the same bounds)."""
    scheme, r = settling
    assert r.lateral_drift < 0.01
    assert r.maximum_spin < 1e-3
    assert 0.3 < r.time_of_maximum < 0.7


def test_maximum_reynolds_number_against_the_benchmark(settling, request):
    """Measured at 8 cells per d, ν Δt/Δx² = 1/12: constrained 13.95 (continuous wall shear, the default;
    13.95 / 13.96 / 13.95 / 13.94 at 8 / 12 / 16 / 24 cells per d; the cell wall shear 14.36 / 14.21 / 14.13 / 14.04),
    paper 17.16, published ≈ 17.3. The paper's order falls under refinement (≈ 15.6), so its 8-cell agreement is not
    a validation. The constrained values equal the terminal Reynolds number of the disc held in its own frame to
    0.35 / 0.16 % at 8 / 12 cells per d, and 17.3 would need a drag coefficient below the unconfined cylinder's
    (docs/validation.md §7.4; read with the particle's density, an unverified reading, 17.3 is 13.84 in this Re:
    +0.8 % at 8 cells per d). The xfail stays against the value as published."""
    scheme, r = settling
    if scheme is CouplingScheme.CONSTRAINED:
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            "measured: Re_max 13.95 at 8 cells per d against the published 17.3; the disc's own held frame gives the "
            "same (docs/validation.md §7.4)")))
    assert r.maximum_reynolds == pytest.approx(PUBLISHED_MAXIMUM_REYNOLDS, rel=0.02)


@pytest.fixture(scope="module")
def held_frame():
    from mics_core.cases.settling_frames import ChannelFrameCase, terminal_reynolds

    return terminal_reynolds(ChannelFrameCase(cells_per_diameter=8))


def test_free_disc_reaches_the_terminal_reynolds_number_of_its_held_frame(held_frame):
    """The disc held in the frame of steady settling along the 8 d channel (walls and inflow at U) carries its weight
    at Re_t; the free disc in the closed box (constrained coupling, the default) must reach it on its plateau.
    Measured at 8 cells per d: Re_t 14.002, box 13.953 (−0.35 %; −0.16 % at 12 cells per d). With the cell wall
    shear Re_t 14.391, box 14.361 (−0.21 %); before the swept-cell exchange the box gave 15.02 (+4.4 %)."""
    reynolds, _ = held_frame
    r = run(SettlingDiscCase(cells_per_diameter=8))
    assert r.maximum_reynolds == pytest.approx(reynolds, rel=0.01)


def _frame_stokes_error(cells: int, wall_shear: WallShearModel | None = None) -> float:
    """F/(μ U) of the held frame disc at Re = 0.1 against Faxén's closed form, minus 1 [1]; ``wall_shear`` None: the
    core's default."""
    from mics_core.cases.settling_frames import ChannelFrameCase, faxen_error, frame_drag_coefficient

    case = ChannelFrameCase(cells_per_diameter=cells, reynolds=0.1, duration=2.0,
                            **({} if wall_shear is None else {"wall_shear": wall_shear}))
    drag, _ = frame_drag_coefficient(case)
    return faxen_error(case, drag)


def test_held_frame_has_the_stokes_drag_of_a_cylinder_between_walls():
    """The frame behind the terminal Reynolds number (walls and inflow at U, d/H = 1/8) has, as Re → 0, a closed
    form: Faxén's drag of a cylinder translating midway between two walls, F/(μ U) = 10.558. It checks the frame's
    walls and confinement without any drag table. Measured at Re = 0.1, 8 cells per d: −0.22 % with the continuous
    wall shear (the default); −2.1 % with the cell wall shear, converging at second order (−0.94 % at 12, −0.51 % at
    16, Richardson limit +0.05 %; docs/validation.md §7.4). The inertial correction at Re = 0.1 is ≈ +0.03 %. The
    bound, 0.5 %, is the default model's accuracy at this resolution, not a looser one that the cell model would pass."""
    assert abs(_frame_stokes_error(8)) < 0.005


@pytest.mark.slow
@pytest.mark.parametrize("wall_shear", list(WallShearModel), ids=lambda m: m.value)
def test_held_frame_stokes_drag_converges_to_faxen(wall_shear, request):
    """8 / 12 / 16 cells per d at Re = 0.1: the error against Faxén's closed form shrinks at an observed order
    above 1.5 and is below 1 % at 16 cells per d. Cell wall shear: the 3 s runs of validation/settling_frames.py give
    −2.15 / −0.94 / −0.51 %, order 2.05 / 2.14 (these 2 s runs differ from them by ≈ 0.03 %). Continuous wall shear
    (the default): −0.22 / +0.25 / +0.43 % at the last step (measured with the held solve that skipped, so ring samples;
    means over 1.8–2 s −0.21 / +0.26 / +0.43 %), and +0.54 %
    at 24 cells per d (mean): within 0.6 % at every resolution, but moving away from Faxén's value towards a limit
    ≈ +0.6 % above it at the default sub-grid constant τ ν/Δx² = 1/12, on which the drag depends on every grid
    (docs/validation.md §7.0, §7.2a): strict xfail with the measured numbers."""
    import math

    if wall_shear is WallShearModel.CONTINUOUS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            "measured: the continuous wall shear's Stokes drag error is −0.22 / +0.25 / +0.43 % at 8 / 12 / 16 cells "
            "per d (last steps; means over 1.8–2 s −0.21 / +0.26 / +0.43 %), small but converging to ≈ +0.6 % at the "
            "default τ ν/Δx² = 1/12 (docs/validation.md §7.2a)")))
    errors = [_frame_stokes_error(n, wall_shear) for n in (8, 12, 16)]
    assert abs(errors[2]) < 0.01
    for (n0, e0), (n1, e1) in zip(zip((8, 12), errors), zip((12, 16), errors[1:])):
        assert abs(e1) < abs(e0)
        assert math.log(abs(e0 / e1)) / math.log(n1 / n0) > 1.5