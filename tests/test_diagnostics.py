"""Diagnostics of the incipient-motion case (docs/method.md §8): geometry, criterion, eq. (16), Shields,
U_ref, bed shear stress, vorticity, events and statistics on synthetic data."""

import numpy as np
import pytest

from mics_core.cases import incipient_diagnostics as dg
from mics_core.cases.incipient_motion import EVENT_NAMES, OnsetRule, ReferenceVelocity
from mics_core.grid import Grid


# -- pivot geometry ---------------------------------------------------------------------------
def test_pivot_angle_equal_discs_is_30_degrees():
    assert np.degrees(dg.pivot_angle_closed_form(0.01, 0.01)) == pytest.approx(30.0, abs=1e-12)


def _pocket(d, k):
    """Mobile centre and two bed centres for a disc d in the pocket of touching discs k."""
    bed = np.array([[0.0, k / 2], [k, k / 2]])
    centre = np.array([k / 2, k / 2 + np.sqrt(((d + k) / 2) ** 2 - (k / 2) ** 2)])
    return centre, bed


@pytest.mark.parametrize("ratio", [0.25, 0.5, 1.0, 2.0, 4.0])
def test_pivot_angle_general_ratio_and_from_geometry(ratio):
    d = 0.01
    k = ratio * d
    alpha = dg.pivot_angle_closed_form(d, k)
    assert np.sin(alpha) == pytest.approx(k / (d + k), rel=1e-14)
    centre, bed = _pocket(d, k)
    assert dg.pivot_angle_from_geometry(centre, d, bed, k) == pytest.approx(alpha, abs=1e-12)
    # contact point on the line of centres gives the same angle as the bed centre
    contact = bed[1] + (centre - bed[1]) * (k / 2) / ((d + k) / 2)
    assert dg.pivot_angle(centre, contact) == pytest.approx(alpha, abs=1e-12)
    assert dg.pivot_angle(centre, bed[1]) == pytest.approx(alpha, abs=1e-12)


def test_pivot_angle_periodic_wrap():
    d = 0.01
    length = 0.06
    centre, bed = _pocket(d, d)
    shift = length - 0.002 - centre[0]  # centre near x = L, its downstream disc across the periodic end
    centre = centre + [shift, 0.0]
    bed = bed + [shift, 0.0]
    bed[1, 0] -= length
    assert 0 < bed[1, 0] < centre[0] < length
    assert dg.pivot_angle_from_geometry(centre, d, bed, d, period_x=length) == pytest.approx(np.pi / 6)
    assert dg.pivot_angle(centre, bed[1], period_x=length) == pytest.approx(np.pi / 6)
    assert np.isnan(dg.pivot_angle_from_geometry(centre, d, bed, d))  # without the wrap: no downstream disc


def test_pivot_angle_of_one_centre_is_the_batch_value_bit_for_bit():
    """The per-step call (one centre, plain floats) and the batch call (many centres) give the same numbers."""
    rng = np.random.default_rng(3)
    centres = rng.uniform(0.0, 0.06, size=(50, 2))
    pivots = rng.uniform(0.0, 0.06, size=(50, 2))
    for period in (None, 0.06):
        batch = dg.pivot_angle(centres, pivots, period_x=period)
        single = [dg.pivot_angle(c, p, period_x=period) for c, p in zip(centres, pivots)]
        assert np.array_equal(batch, np.array(single))


def test_rotation_about_pivot_positive_downstream():
    d = 0.01
    centre, bed = _pocket(d, d)
    r = d  # distance centre–pivot centre
    alphas = np.radians([30.0, 25.0, 10.0])
    centres = np.stack([bed[1, 0] - r * np.sin(alphas), bed[1, 1] + r * np.cos(alphas)], axis=1)
    rot = dg.rotation_about_pivot(centres, bed[1])
    assert np.degrees(rot) == pytest.approx([0.0, 5.0, 20.0])


# -- rolling criterion ------------------------------------------------------------------------
def test_rolling_criterion_at_rest_and_static_threshold():
    fg = 1.8
    alpha = np.pi / 6
    assert dg.rolling_criterion(0.0, 0.0, fg, alpha) == pytest.approx(-fg * np.sin(alpha))
    assert dg.rolling_criterion(0.0, 0.0, 1.0, alpha) == pytest.approx(-0.5)
    for lift in (0.0, 0.3, -0.2):
        threshold = (fg - lift) * np.tan(alpha)
        assert threshold / (fg - lift) == pytest.approx(0.5774, abs=5e-5)
        assert dg.rolling_criterion(threshold, lift, fg, alpha) == pytest.approx(0.0, abs=1e-14)
        assert dg.rolling_criterion(1.01 * threshold, lift, fg, alpha) > 0
        assert dg.rolling_criterion(0.99 * threshold, lift, fg, alpha) < 0


def test_white_drag_coefficient_reference_values():
    reynolds = [1, 5, 10, 20, 40, 100, 200]
    expected = [11.0, 4.42, 3.154, 2.357, 1.855, 1.464, 1.292]
    got = dg.drag_coefficient_white(reynolds)
    for value, ref in zip(got, expected):
        decimals = len(str(ref).split(".")[1])
        assert round(float(value), decimals) == pytest.approx(ref)


def test_equilibrium_drag_matches_definition_and_is_zero_at_rest():
    d, rho, nu = 0.01, 1000.0, 1e-6
    u = np.array([-0.05, 0.001, 0.02, 0.1])
    re = np.abs(u) * d / nu
    expected = 0.5 * rho * dg.drag_coefficient_white(re) * u * np.abs(u) * d
    assert dg.equilibrium_drag(u, d, rho, nu) == pytest.approx(expected, rel=1e-12)
    assert dg.equilibrium_drag(0.0, d, rho, nu) == 0.0


def test_drag_ratio_undefined_below_threshold():
    gamma = dg.drag_ratio([0.5, 0.5, 0.5], [0.01, -1.0, 2.0], 1.0, 0.05)
    assert np.isnan(gamma[0])
    assert gamma[1:] == pytest.approx([-0.5, 0.25])


def test_rolling_columns_consistent():
    fg = 1.1545
    cols = dg.rolling_columns([0.0, 0.5], [0.0, 0.1], [0.0, 0.05], np.pi / 6, fg, 0.01, 1000.0, 1e-6)
    assert cols["rolling_criterion"][0] == pytest.approx(-0.5)
    assert np.isnan(cols["gamma"][0])
    fs = dg.equilibrium_drag(0.05, 0.01, 1000.0, 1e-6)
    assert cols["gamma"][1] == pytest.approx(fs / 0.5)
    assert cols["rolling_criterion_equilibrium"][1] == pytest.approx(dg.rolling_criterion(fs, 0.1, fg, np.pi / 6) / fg)


# -- Shields ----------------------------------------------------------------------------------
def test_shields_curve_reference_table():
    grain = [1, 2, 5, 10, 20, 50, 100, 200]
    expected = [0.1375, 0.0904, 0.0481, 0.0330, 0.0301, 0.0397, 0.0500, 0.0552]
    assert dg.shields_critical(grain) == pytest.approx(expected, abs=5e-5)


def test_grain_size_galileo_and_scales():
    d, s, nu, g = 0.01, 2.5, 1e-6, 9.8
    ds = dg.dimensionless_grain_size(d, s, nu, g)
    assert ds == pytest.approx(d * (g * (s - 1) / nu**2) ** (1 / 3))
    assert dg.galileo_number(d, s, nu, g) ** (2 / 3) == pytest.approx(ds)
    assert dg.submerged_weight(d, 2500.0, 1000.0, g) == pytest.approx(1500 * g * np.pi * d**2 / 4)
    assert dg.shields_number(14.7, d, 2500.0, 1000.0, g) == pytest.approx(0.1)
    assert dg.time_scale(d, g) == pytest.approx(np.sqrt(d / g))
    assert dg.velocity_scale(d, g) == pytest.approx(np.sqrt(g * d))


# -- reference velocity -----------------------------------------------------------------------
@pytest.fixture
def grid():
    return Grid(12, 10, 0.06, 0.05)


def test_reference_velocity_linear_shear(grid):
    a = 3.0
    x, y = grid.centre_mesh()
    u = grid.pad(a * y)
    velocity = np.stack([u, np.zeros_like(u)])
    centre = (0.035, 0.0187)
    assert dg.reference_velocity(velocity, grid, centre, 0.01) == pytest.approx(a * centre[1], rel=1e-12)
    assert dg.reference_velocity(grid.interior(velocity), grid, centre, 0.01) == pytest.approx(a * centre[1])
    mean = dg.reference_velocity(velocity, grid, centre, 0.01, ReferenceVelocity.MEAN_OVER_HEIGHT)
    assert mean == pytest.approx(a * centre[1], rel=1e-12)
    with pytest.raises(ValueError, match="centre_height"):
        dg.reference_velocity(velocity, grid, centre, 0.01, "bogus")


def test_reference_velocity_periodic_wrap(grid):
    # columns carry a·y + b·i; the section half a period upstream falls between the last and first column
    a, b = 2.0, 0.1
    x, y = grid.centre_mesh()
    column = np.arange(grid.nx)[:, None] * np.ones((1, grid.ny))
    u = a * y + b * column
    centre_x = 0.03 - grid.dx / 4  # section at x = −Δx/4 ≡ L − Δx/4
    expected_column = 0.75 * (grid.nx - 1) + 0.25 * 0.0
    got = dg.reference_velocity(u, grid, (centre_x, 0.02), 0.01)
    assert got == pytest.approx(a * 0.02 + b * expected_column, rel=1e-12)
    got = dg.reference_velocity(u, grid, (centre_x + grid.length_x, 0.02), 0.01)
    assert got == pytest.approx(a * 0.02 + b * expected_column, rel=1e-12)


# -- fields and bed shear stress --------------------------------------------------------------
def test_vorticity_solid_body_rotation(grid):
    omega = 1.7
    x, y = grid.padded_centre_mesh()
    velocity = np.stack([-omega * y, omega * x])
    w = dg.vorticity(velocity, grid)
    assert w.shape == grid.shape
    assert w == pytest.approx(np.full(grid.shape, 2 * omega), rel=1e-12)


def test_bed_shear_stress_steady_poiseuille_free_slip_lid():
    length, height, mu, rho = 0.06, 0.05, 1e-3, 1000.0
    grid = Grid(8, 16, length, height)
    g_drop = 0.2  # G [Pa/m]
    x, y = grid.centre_mesh()
    u = g_drop * y * (2 * height - y) / (2 * mu)
    velocity = np.stack([u, np.zeros_like(u)])
    p = dg.domain_momentum_x(velocity, np.full(grid.shape, rho), grid)
    t = np.linspace(0.0, 1.0, 5)
    tau = dg.bed_shear_stress_momentum_budget(t, np.full(5, p), g_drop * length, height, length)
    assert tau == pytest.approx(np.full(5, g_drop * height), rel=1e-12)
    floor = dg.floor_shear_force(velocity, mu, grid)
    assert dg.bed_shear_stress_from_bed_forces(floor, np.zeros(6), length) == pytest.approx(g_drop * height, rel=1e-12)


def test_bed_shear_stress_accelerating_slug_is_zero():
    # frictionless uniform acceleration: all of ΔP H goes into dP_x/dt, nothing to the bed
    length, height, rho, accel = 0.06, 0.05, 1000.0, 0.3
    t = np.linspace(0.0, 0.4, 9)
    momentum = rho * accel * t * length * height
    tau = dg.bed_shear_stress_momentum_budget(t, momentum, rho * accel * length, height, length)
    assert tau == pytest.approx(np.zeros_like(t), abs=1e-12)


# -- events -----------------------------------------------------------------------------------
def test_crossing_linear_ramp_exact():
    t = np.arange(0.0, 1.0, 0.07)
    assert dg.upward_zero_crossing(t, t - 0.3) == pytest.approx(0.3, abs=1e-14)


def test_crossing_sinusoid():
    t = np.linspace(0.0, 1.0, 1001)
    got = dg.upward_zero_crossing(t, np.sin(2 * np.pi * t) - 0.5)  # first upward crossing at 1/12
    assert got == pytest.approx(1.0 / 12.0, abs=1e-5)


def test_crossing_none_gives_nan():
    t = np.linspace(0.0, 1.0, 50)
    assert np.isnan(dg.upward_zero_crossing(t, -1.0 - t))
    assert np.isnan(dg.upward_zero_crossing(t, 1.0 + t))  # never negative


def test_crossing_starting_positive_reports_the_first_after_being_negative():
    t = np.linspace(0.0, 1.0, 2001)
    got = dg.upward_zero_crossing(t, np.cos(2 * np.pi * t))  # ≥0, down at 1/4, back up at 3/4
    assert got == pytest.approx(0.75, abs=1e-6)


def test_crossing_noisy_near_zero_and_persistence():
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 1.0, 1001)
    y = (t - 0.5) + 0.01 * rng.standard_normal(t.size)
    first = dg.upward_zero_crossing(t, y)
    assert 0.45 < first < 0.55  # default: the first crossing, possibly a noise-induced one
    sticky = dg.upward_zero_crossing(t, y, min_duration=2.0)  # must stay ≥ 0 to the end
    assert sticky >= first
    k = np.searchsorted(t, sticky)
    assert np.all(y[k:] >= 0) and np.any(y[k - 1 : k] < 0)


def test_crossing_hysteresis_ignores_small_dip():
    t = np.linspace(0.0, 3.0, 301)
    y = np.where(t < 1.0, -0.001 + 0.002 * t, np.where(t < 2.0, -1.0, t - 2.5))
    assert dg.upward_zero_crossing(t, y) == pytest.approx(0.5, abs=1e-9)
    assert dg.upward_zero_crossing(t, y, hysteresis=0.1) == pytest.approx(2.5, abs=1e-9)


def _rolling_series(t_open, t_start=0.2, rate_deg=100.0, t_release=0.6, bounce=None):
    t = np.linspace(0.0, 1.0, 101)  # Δt = 0.01
    rot = np.radians(np.clip(rate_deg * (t - t_start), 0.0, None))
    up = np.where(t < t_open, 0.3, 0.0)
    down = np.where(t < t_release, 0.5, 0.0)
    if bounce is not None:
        down[bounce] = 0.0
    return t, rot, up, down


def test_rolling_onset_interpolates_rotation_when_contact_already_open():
    t, rot, up, down = _rolling_series(t_open=0.1)
    # 1° at 100°/s from 0.2 s: 0.21 s — exactly on a sample, use a non-sample threshold too
    assert dg.rolling_onset(t, rot, up, 1.0) == pytest.approx(0.21, abs=1e-12)
    assert dg.rolling_onset(t, rot, up, 1.55) == pytest.approx(0.2155, abs=1e-12)


def test_rolling_onset_waits_for_upstream_opening():
    t, rot, up, down = _rolling_series(t_open=0.355)
    assert dg.rolling_onset(t, rot, up, 1.0) == pytest.approx(0.36, abs=1e-12)  # first open sample
    t, rot, up, down = _rolling_series(t_open=2.0)  # never opens
    assert np.isnan(dg.rolling_onset(t, rot, up, 1.0))


def test_release_after_onset_and_bounce_rule():
    t, rot, up, down = _rolling_series(t_open=0.1, t_release=0.605)
    assert dg.release(t, rot, up, down) == pytest.approx(0.61, abs=1e-12)
    t, rot, up, down = _rolling_series(t_open=0.1, t_release=0.605, bounce=[40])
    assert dg.release(t, rot, up, down) == pytest.approx(0.40, abs=1e-12)  # hold 1: a bounce counts
    assert dg.release(t, rot, up, down, hold_steps=3) == pytest.approx(0.61, abs=1e-12)


def test_release_needs_no_contact_with_any_bed_disc():
    """A disc that leaves both pocket discs at 0.61 s but touches the next bed disc until 0.80 s is released
    at 0.80 s; without the bed series the pocket discs decide (the fallback of older series)."""
    t, rot, up, down = _rolling_series(t_open=0.1, t_release=0.605)
    next_disc = np.where((t >= 0.55) & (t < 0.795), 0.3, 0.0)  # overlaps the pocket contact, then alone
    bed = up + down + next_disc
    assert dg.release(t, rot, up, down, support_force_bed=bed) == pytest.approx(0.80, abs=1e-12)
    assert dg.release(t, rot, up, down) == pytest.approx(0.61, abs=1e-12)
    series = {"time": t, "rolling_criterion": t - 0.18, "rolling_criterion_equilibrium": t - 0.8,
              "rotation_about_pivot": rot, "support_force_upstream": up, "support_force_downstream": down,
              "support_force_bed": bed}
    assert dg.detect_events(series)["t_C2"] == pytest.approx(0.80, abs=1e-12)


def test_detect_events_keys_and_values():
    t, rot, up, down = _rolling_series(t_open=0.1)
    series = {
        "time": t,
        "rolling_criterion": t - 0.18,
        "rolling_criterion_equilibrium": t - 0.8,
        "rotation_about_pivot": rot,
        "support_force_upstream": up,
        "support_force_downstream": down,
    }
    events = dg.detect_events(series, OnsetRule(rotation_threshold=2.0))
    assert tuple(events) == EVENT_NAMES
    assert events["t_D"] == pytest.approx(0.18)
    assert events["t_D_star"] == pytest.approx(0.8)
    assert events["t_C1"] == pytest.approx(0.22)
    assert events["t_C2"] == pytest.approx(0.6)


# -- statistics -------------------------------------------------------------------------------
def test_onset_statistics_hand_computed():
    t = np.arange(10.0)
    gamma = np.array([np.nan, np.nan, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2])
    series = {
        "time": t,
        "time_normalised": t / 0.5,
        "gamma": gamma,
        "reference_velocity": 0.1 * t,
        "reynolds": 1000 * t,
        "bed_shear_stress": 0.2 * t,
        "shields": 0.01 * t,
    }
    events = {"t_D": 3.5, "t_D_star": 8.0, "t_C1": 5.5, "t_C2": 7.0}
    s = dg.onset_statistics(series, events)
    assert s.gamma_samples == 4
    assert s.gamma_mean == pytest.approx(0.65)
    assert (s.gamma_min, s.gamma_max) == pytest.approx((0.5, 0.8))
    assert s.gamma_at_t_D == pytest.approx(0.65)
    assert s.gamma_at_C1 == pytest.approx(0.85)
    assert s.lag_C1_minus_D == pytest.approx(2.0) and s.lag_C1_minus_D_normalised == pytest.approx(4.0)
    assert s.ratio_D_star_over_C1 == pytest.approx(8.0 / 5.5)
    assert s.onset_reference_velocity == pytest.approx(0.55)
    assert s.onset_reynolds == pytest.approx(5500.0)
    assert s.onset_bed_shear_stress == pytest.approx(1.1)
    assert s.onset_shields == pytest.approx(0.055)
    # γ undefined at t_D when a bracketing sample is NaN; no C1 → whole series, NaN onset state
    s = dg.onset_statistics(series, {"t_D": 1.5, "t_D_star": np.nan, "t_C1": np.nan})
    assert np.isnan(s.gamma_at_t_D) and s.gamma_samples == 8 and np.isnan(s.onset_shields)


def test_static_pivot_shields_balances_the_equilibrium_drag_on_the_laminar_profile():
    """At the returned θ the laminar channel profile gives D* = F_D* cos α − F_G sin α = 0 at the grain centre
    (recomputed here from the dimensional quantities, for two grains with the same D_gr), and θ depends on D_gr only."""
    import math

    for diameter, specific_gravity, nu in ((0.01, 2.5, 1e-3), (0.002, 1.8, 1.6e-4)):
        g, rho = 9.8, 1000.0
        size = float(dg.dimensionless_grain_size(diameter, specific_gravity, nu, g))
        theta = dg.static_pivot_shields(size)
        tau = theta * (specific_gravity - 1.0) * rho * g * diameter  # = G H
        height = 5.0 * diameter
        gradient = tau / height
        eta = (0.5 + math.sqrt(1.0 - 0.25) - 1.0) * diameter  # centre above the crest, K = d
        h = height - diameter
        u = gradient / (rho * nu) * (h * eta - 0.5 * eta**2)
        drag = float(dg.equilibrium_drag(u, diameter, rho, nu))
        weight = (specific_gravity - 1.0) * rho * g * math.pi * diameter**2 / 4.0
        alpha = math.asin(0.5)
        assert drag * math.cos(alpha) - weight * math.sin(alpha) == pytest.approx(0.0, abs=1e-9 * weight)
    sizes = np.array([1.0, 3.0, 10.0, 30.0])
    values = dg.static_pivot_shields(sizes)
    assert np.all(np.diff(values) < 0)  # the laminar profile's speed grows with θ: bigger grains need less
