"""Pure functions: derived groups, event normalisation, onset quantities, grid convergence, and the
fixed-cylinder (Fig. 1) quantities.

Derived groups of a case (SI units; docs/method.md §8, §9):

* ρ_s = s ρ_f [kg/m³]; ΔP = r ρ_s g d [Pa]; Δx = d/N [m] with N cells per diameter;
* time scale √(d/g) [s], velocity scale √(g d) [m/s]; |F_G| = (σ − ρ_f) g π d²/4 [N/m];
* Galileo number Ga = √((s − 1) g d³)/ν [1];
* dimensionless grain size (the sediment "D*", not the rolling criterion D*)
  D_gr = d [g (s − 1)/ν²]^(1/3) = Ga^(2/3) [1];
* Soulsby & Whitehouse (1997) critical Shields number
  θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055 [1 − exp(−0.020 D_gr)] [1].

Onset quantities missing from a result's statistics are interpolated from its time series at t_C1.

Grid convergence (Roache 1994/1998; Celik et al. 2008, J. Fluids Eng. 130, 078001): with the
three finest resolutions N₁ > N₂ > N₃ (h ∝ 1/N), r₂₁ = N₁/N₂, r₃₂ = N₂/N₃, ε₂₁ = φ₂ − φ₁,
ε₃₂ = φ₃ − φ₂:

* ε₃₂/ε₂₁ < 0 oscillatory; ε₃₂ = 0 undetermined: reported as such, no p, φ_ext or GCI. For oscillatory
  convergence the band ``oscillation_half_range`` = ½(max − min) of the three values is given instead (the
  uncertainty estimate of Stern et al. 2001, J. Fluids Eng. 123, 793, for oscillatory convergence).
* same sign: with φ_k = φ* + C h_kᵖ, ε₃₂/ε₂₁ = r₂₁ᵖ (r₃₂ᵖ − 1)/(r₂₁ᵖ − 1), which rises
  monotonically from ln r₃₂/ln r₂₁ (p → 0) without bound, so a positive observed order exists iff
  ε₃₂/ε₂₁ > ln r₃₂/ln r₂₁ (= 1 for a constant refinement ratio); otherwise the sequence is
  *divergent*. p is found by a bracketed root solve of that equation (the same p as Celik's fixed
  point p = |ln|ε₃₂/ε₂₁| + q(p)|/ln r₂₁, q(p) = ln((r₂₁ᵖ − 1)/(r₃₂ᵖ − 1)), which is not robust
  for unequal ratios). Note that a first-order quantity on N = 12, 16, 24 has ε₂₁ = ε₃₂: that is
  convergence (p = 1), not divergence.
  Richardson extrapolation φ_ext = (r₂₁ᵖ φ₁ − φ₂)/(r₂₁ᵖ − 1);
  GCI_fine = F_s e_a/(r₂₁^p_g − 1), e_a = |(φ₁ − φ₂)/φ₁|, safety factor F_s = 1.25 (and the same as
  an absolute band F_s |ε₂₁|/(r₂₁^p_g − 1), in φ's unit), with p_g = min(p, formal order) when a
  formal order is given (Roache: an observed order above the formal one comes from noise or
  cancellation and must not shrink the uncertainty band).

Fixed cylinder (:mod:`mics_core.cases.fixed_cylinder`; U = Re ν/d, Δx = d/N, blockage d/H):

* from a ``FixedCylinderResult`` (attributes read by name, missing ones → NaN): the window means of
  C_d (eq. 15 force), C_l and the momentum-exchange C_d, drift, lift amplitude, St (zero crossings
  and FFT), the control-volume C_d, Δt, steps, cells, wall time; the per-step C_d, C_l series;
* White (1991) fit C_d ≈ 1 + 10 Re^(−2/3) (paper eq. 16) and the ratio to it; the Dennis & Chang
  (1970) / Fornberg (1980) steady C_d where tabulated (Re 5, 10, 20, 40 / 20, 40); Williamson
  (1988) St = −3.3265/Re + 0.1816 + 1.6e−4 Re, reported for Re ≥ 47 only (no shedding below).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from mics_core.cases import incipient_diagnostics as _diagnostics
from mics_core.cases import fixed_cylinder as _fixed_cylinder
from mics_core.cases.incipient_motion import EVENT_NAMES

GCI_SAFETY_FACTOR = 1.25

EVENT_UNITS = {name: "s" for name in EVENT_NAMES}
EVENT_DESCRIPTIONS = {
    "t_D": "first upward zero crossing of the rolling criterion D (eq. 17)",
    "t_D_star": "first upward zero crossing of the equilibrium-drag rolling criterion D* (eq. 16-17)",
    "t_D_torque": "first upward zero crossing of D_m = D - 2 m_f/d (moment balance including the fluid torque)",
    "t_C1": "rolling onset C1 (rotation about the downstream pivot above the threshold, upstream contact open)",
    "t_C2": "release C2 (no contact with any bed disc after C1)",
}

STATISTIC_UNITS = {
    "gamma_mean": "1",
    "gamma_min": "1",
    "gamma_max": "1",
    "gamma_at_t_D": "1",
    "gamma_at_C1": "1",
    "lag_C1_minus_D": "s",
    "ratio_D_star_over_C1": "1",
    "onset_reference_velocity": "m/s",
    "onset_reynolds": "1",
    "onset_bed_shear_stress": "Pa",
    "onset_shields": "1",
    "gamma_samples": "1",
    "lag_C1_minus_D_normalised": "1",
    "ratio_at_onset": "1",
    "quasi_steady_shields_at_onset": "1",
    "onset_wave_period": "1",
    "hold_time_normalised": "1",
    "hold_shields": "1",
    "hold_stress_imbalance": "1",
    "hold_flux_drift": "1",
    "quasi_steady_shields_at_moment_balance": "1",
    "budget_shields_at_moment_balance": "1",
    "hold_drag_normalised": "1",
    "hold_lift_normalised": "1",
    "hold_torque_normalised": "1",
    "hold_rolling_criterion": "1",
    "hold_rolling_criterion_with_torque": "1",
    "hold_peak_phase": "1",
    "hold_moment_change": "1",
}
"""Units of the statistics the core is expected to report (the onset statistics and the forcing protocol's,
:data:`mics_core.cases.incipient_motion.PROTOCOL_STATISTICS`); other keys pass through as 'unknown'."""

ONSET_FROM_SERIES = {
    "onset_reference_velocity": "reference_velocity",
    "onset_reynolds": "reynolds",
    "onset_bed_shear_stress": "bed_shear_stress",
    "onset_shields": "shields",
}
"""Onset statistic → time-series column it is read from at t_C1 when the result lacks it."""

DERIVED_UNITS = {
    "particle_density": ("kg/m^3", "particle density rho_s = s rho_f"),
    "pressure_drop": ("Pa", "imposed pressure drop Delta P = r rho_s g d"),
    "grid_spacing": ("m", "grid spacing Delta x = d / cells_per_diameter"),
    "time_scale": ("s", "time scale sqrt(d/g)"),
    "velocity_scale": ("m/s", "velocity scale sqrt(g d)"),
    "submerged_weight": ("N/m", "|F_G| = (sigma - rho_f) g pi d^2/4 per metre of span"),
    "galileo": ("1", "Galileo number sqrt((s-1) g d^3)/nu"),
    "dimensionless_grain_size": ("1", "sediment dimensionless grain size D_gr = d [g (s-1)/nu^2]^(1/3) (the sediment 'D*')"),
    "shields_critical_soulsby_whitehouse": ("1", "Soulsby-Whitehouse critical Shields number at this dimensionless grain size"),
}


def soulsby_whitehouse(dimensionless_grain_size: float | np.ndarray) -> float | np.ndarray:
    """θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055 [1 − exp(−0.020 D_gr)] (Soulsby & Whitehouse 1997): the core's
    :func:`mics_core.cases.incipient_diagnostics.shields_critical`."""
    value = np.asarray(_diagnostics.shields_critical(dimensionless_grain_size))
    return float(value) if value.ndim == 0 else value


def derived_groups(case: Mapping[str, Any]) -> dict[str, float]:
    """Derived quantities of a (JSON-dumped) incipient-motion case; see the module docstring.

    One definition each: the pressure drop is the core's (:func:`mics_core.cases.incipient_motion.pressure_drop`),
    the submerged weight, scales, Galileo number and grain size are :mod:`mics_core.cases.incipient_diagnostics`'.
    """
    from mics_core.cases.incipient_motion import pressure_drop_for

    d = float(case["particle_diameter"])
    s = float(case["specific_gravity"])
    rho_f = float(case["fluid_density"])
    nu = float(case["kinematic_viscosity"])
    g = float(case["gravity"])
    rho_s = s * rho_f
    excess = max(s, 1.0)  # (s − 1) clipped at 0, as before: no NaN for a (refused) neutrally buoyant grain
    grain = float(_diagnostics.dimensionless_grain_size(d, excess, nu, g))
    return {
        "particle_density": rho_s,
        # from the values alone: a case the core now refuses (s ≤ 1, in a study folder made before) still tabulates
        "pressure_drop": pressure_drop_for(float(case["pressure_drop_ratio"]), s, rho_f, g, d),
        "grid_spacing": d / float(case["cells_per_diameter"]),
        "time_scale": _diagnostics.time_scale(d, g),
        "velocity_scale": _diagnostics.velocity_scale(d, g),
        "submerged_weight": float(_diagnostics.submerged_weight(d, rho_s, rho_f, g)),
        "galileo": float(_diagnostics.galileo_number(d, excess, nu, g)),
        "dimensionless_grain_size": grain,
        "shields_critical_soulsby_whitehouse": soulsby_whitehouse(grain),
    }


def as_float(value: Any) -> float:
    """None/missing/non-numeric → NaN."""
    try:
        return float(value) if value is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def normalised_events(events: Mapping[str, Any], time_scale: float) -> dict[str, float]:
    """Event times [s] and the same divided by √(d/g) (``<name>_normalised``)."""
    out: dict[str, float] = {}
    for name in EVENT_UNITS:
        value = as_float(events.get(name))
        out[name] = value
        out[f"{name}_normalised"] = value / time_scale
    return out


def first_upward_crossing(time: np.ndarray, values: np.ndarray) -> float:
    """Time of the first − → + zero crossing of ``values``, linearly interpolated; NaN if none."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    for index in range(1, len(values)):
        previous, current = values[index - 1], values[index]
        if np.isfinite(previous) and np.isfinite(current) and previous < 0.0 <= current:
            fraction = -previous / (current - previous)
            return float(time[index - 1] + fraction * (time[index] - time[index - 1]))
    return math.nan


def value_at(time: np.ndarray, values: np.ndarray, instant: float) -> float:
    """Linear interpolation of a series at ``instant``; NaN outside the series or for NaN instant."""
    time = np.asarray(time, dtype=float)
    if not math.isfinite(instant) or len(time) == 0 or instant < time[0] or instant > time[-1]:
        return math.nan
    return float(np.interp(instant, time, np.asarray(values, dtype=float)))


def onset_quantities(statistics: Mapping[str, Any], events: Mapping[str, Any],
                     time_series: Mapping[str, np.ndarray] | None) -> dict[str, float]:
    """Statistics as floats; onset flow quantities filled from the series at t_C1 where missing;
    ``lag_C1_minus_D``, ``lag_D_star_minus_C1`` and ``ratio_D_star_over_C1`` from the events."""
    out = {str(key): as_float(value) for key, value in statistics.items()}
    t_c1 = as_float(events.get("t_C1"))
    t_d = as_float(events.get("t_D"))
    t_d_star = as_float(events.get("t_D_star"))
    for name, column in ONSET_FROM_SERIES.items():
        if not math.isfinite(out.get(name, math.nan)) and time_series and column in time_series and "time" in time_series:
            out[name] = value_at(time_series["time"], time_series[column], t_c1)
        out.setdefault(name, math.nan)
    if not math.isfinite(out.get("lag_C1_minus_D", math.nan)):
        out["lag_C1_minus_D"] = t_c1 - t_d
    out["lag_D_star_minus_C1"] = t_d_star - t_c1
    if not math.isfinite(out.get("ratio_D_star_over_C1", math.nan)):
        out["ratio_D_star_over_C1"] = t_d_star / t_c1 if t_c1 not in (0.0,) else math.nan
    for name in STATISTIC_UNITS:
        out.setdefault(name, math.nan)
    return out


def grid_convergence(resolutions: Sequence[float], values: Sequence[float],
                     safety_factor: float = GCI_SAFETY_FACTOR, formal_order: float | None = None) -> dict[str, Any]:
    """Richardson extrapolation and GCI from the three finest resolutions (module docstring).

    ``resolutions`` are cells per diameter (larger = finer). ``formal_order``, if given, caps the
    order used in the GCI. Returns a dict with the three resolutions and values used,
    ``convergence`` (monotone | oscillatory | divergent | undetermined | insufficient | incomplete |
    exact), ``observed_order``, ``extrapolated``, ``gci_order`` (the order the GCI used),
    ``gci_fine`` (relative) and ``uncertainty_fine`` (absolute, φ's unit); for oscillatory convergence
    ``oscillation_half_range`` ½(max − min) of the three values (absolute), NaN otherwise.
    """
    from scipy.optimize import brentq

    pairs = sorted(((float(n), as_float(v)) for n, v in zip(resolutions, values)), key=lambda item: -item[0])
    out: dict[str, Any] = {"resolution_fine": math.nan, "resolution_medium": math.nan, "resolution_coarse": math.nan,
                           "value_fine": math.nan, "value_medium": math.nan, "value_coarse": math.nan,
                           "convergence": "insufficient", "observed_order": math.nan, "extrapolated": math.nan,
                           "gci_order": math.nan, "gci_fine": math.nan, "uncertainty_fine": math.nan,
                           "oscillation_half_range": math.nan}
    if len({n for n, _ in pairs}) < 3 or len(pairs) < 3:
        return out
    (n1, f1), (n2, f2), (n3, f3) = pairs[:3]
    out.update(resolution_fine=n1, resolution_medium=n2, resolution_coarse=n3, value_fine=f1, value_medium=f2, value_coarse=f3)
    if not all(math.isfinite(x) for x in (f1, f2, f3)):
        out["convergence"] = "incomplete"
        return out
    r21, r32 = n1 / n2, n2 / n3
    e21, e32 = f2 - f1, f3 - f2
    if e21 == 0.0 and e32 == 0.0:
        out.update(convergence="exact", extrapolated=f1, gci_order=formal_order if formal_order else math.nan,
                   gci_fine=0.0, uncertainty_fine=0.0)
        return out
    if e32 == 0.0:
        out["convergence"] = "undetermined"
        return out
    if e21 == 0.0:  # converged between the two finest grids
        out.update(convergence="monotone", extrapolated=f1, gci_fine=0.0, uncertainty_fine=0.0)
        return out
    ratio = e32 / e21
    if ratio < 0.0:
        out["convergence"] = "oscillatory"
        out["oscillation_half_range"] = 0.5 * (max(f1, f2, f3) - min(f1, f2, f3))
        return out
    threshold = math.log(r32) / math.log(r21)
    if ratio <= threshold:
        out["convergence"] = "divergent"
        return out

    def mismatch(p: float) -> float:  # log of model ratio minus log of observed ratio, increasing in p
        return p * math.log(r21) + math.log(math.expm1(p * math.log(r32))) - math.log(math.expm1(p * math.log(r21))) - math.log(ratio)

    low, high = 1e-9, 1.0
    while mismatch(high) < 0.0 and high < 1e3:
        high *= 2.0
    if mismatch(high) < 0.0:
        out["convergence"] = "undetermined"
        return out
    order = brentq(mismatch, low, high, xtol=1e-14, rtol=1e-14, maxiter=500)
    factor = r21**order
    gci_order = min(order, formal_order) if formal_order else order
    gci_factor = r21**gci_order
    out["convergence"] = "monotone"
    out["observed_order"] = order
    out["gci_order"] = gci_order
    out["extrapolated"] = (factor * f1 - f2) / (factor - 1.0)
    out["gci_fine"] = safety_factor * abs(e21 / f1) / (gci_factor - 1.0) if f1 != 0.0 else math.nan
    out["uncertainty_fine"] = safety_factor * abs(e21) / (gci_factor - 1.0)
    return out


def rolled_within(events: Mapping[str, Any], horizon: float) -> bool:
    """True if rolling onset C1 happened no later than ``horizon`` seconds after the forcing starts."""
    t_c1 = as_float(events.get("t_C1"))
    return math.isfinite(t_c1) and t_c1 <= horizon


# ----------------------------------------------------------------------------------------------
# Fixed cylinder (the paper's Fig. 1)
# ----------------------------------------------------------------------------------------------

DENNIS_CHANG_DRAG = {5.0: 4.116, 10.0: 2.846, 20.0: 2.045, 40.0: 1.522}
"""Dennis & Chang (1970) steady C_d of an unconfined cylinder by Re."""

FORNBERG_DRAG = {20.0: 2.00, 40.0: 1.498}
"""Fornberg (1980) steady C_d of an unconfined cylinder by Re."""

SHEDDING_ONSET_REYNOLDS = 47.0
"""Re above which the cylinder wake sheds vortices (Hopf bifurcation, Re ≈ 47); the Williamson fit is
reported only from here on."""

WHITE_BAND = 0.20
"""Relative half-width of the band drawn around the White fit in the drag figure [1]."""

CYLINDER_TIME_SERIES_UNITS = {
    "step": "1",
    "time": "s",
    "time_convective": "1",
    "drag_coefficient": "1",
    "lift_coefficient": "1",
    "drag_coefficient_momentum_exchange": "1",
    "lift_coefficient_momentum_exchange": "1",
}
"""Per-step series stored for a fixed-cylinder case (time_convective = t U/d)."""

_CYLINDER_SERIES_ATTRIBUTES = {
    "drag_coefficient": "drag_coefficient",
    "lift_coefficient": "lift_coefficient",
    "drag_coefficient_momentum_exchange": "drag_coefficient_momentum_exchange",
    "lift_coefficient_momentum_exchange": "lift_coefficient_momentum_exchange",
}

CONTROL_VOLUME_HALF_WIDTHS = (1, 2, 3)
"""Half-widths [d] of the control-volume boxes the core reports C_d for (steady runs)."""

CYLINDER_STATISTICS: dict[str, tuple[str, str]] = {
    # name: (unit, description); read from FixedCylinderResult
    "drag_coefficient": ("1", "mean C_d = 2 F_x/(rho_f U^2 d) over the averaging window, F the coupling's force (constrained: the force that moves a particle, docs/method.md §8b; paper: eq. (15), which reads 10-13 % low on a held body)"),
    "lift_coefficient": ("1", "mean C_l = 2 F_y/(rho_f U^2 d) over the averaging window, the coupling's force"),
    "drag_coefficient_equation_15": ("1", "mean C_d of the paper's eq. (15) from the same steps (NaN if the result lacks it)"),
    "drag_coefficient_momentum_exchange": ("1", "mean C_d from the momentum the rigid-motion step removes (docs/method.md §8a): the validated drag of a held body (agrees with a control-volume balance); NaN if the result lacks it"),
    "drag_drift": ("1", "relative change of C_d over the window (second half minus first half, over the mean): distance from a steady state"),
    "lift_amplitude": ("1", "(max - min)/2 of C_l over the window"),
    "strouhal": ("1", "St = f d/U from upward zero crossings of C_l over the window (NaN: no shedding or < 2 periods)"),
    "strouhal_fft": ("1", "St from the FFT peak of C_l over the window (check of strouhal)"),
    "time_step_used": ("s", "time step of the run"),
    "cells": ("1", "grid cells nx ny"),
    "wall_time": ("s", "wall-clock time of the solver's step loop"),
    "max_pressure_iterations": ("1", "largest C-HSMAC outer iteration count of the run"),
    **{f"drag_control_volume_{k}d": ("1", f"C_d of the final state from the momentum balance of a box of half-width {k} d (steady runs only)")
       for k in CONTROL_VOLUME_HALF_WIDTHS},
}

CYLINDER_DERIVED: dict[str, tuple[str, str]] = {
    "velocity": ("m/s", "free-stream speed U = Re nu/d"),
    "grid_spacing": ("m", "grid spacing Delta x = d / cells_per_diameter"),
    "convective_time": ("s", "convective time d/U"),
    "blockage": ("1", "blockage ratio d/H"),
    "domain_length": ("d", "domain length upstream + downstream, in diameters"),
    "grid_cells_x": ("1", "cells along the stream, (upstream + downstream) N"),
    "grid_cells_y": ("1", "cells across the stream, H N"),
    "white_drag": ("1", "White (1991) fit 1 + 10 Re^(-2/3) (paper eq. 16)"),
    "drag_over_white": ("1", "drag_coefficient / white_drag"),
    "drag_momentum_exchange_over_white": ("1", "drag_coefficient_momentum_exchange / white_drag"),
    "dennis_chang_drag": ("1", "Dennis & Chang (1970) C_d at this Re (tabulated at Re 5, 10, 20, 40; NaN elsewhere)"),
    "drag_over_dennis_chang": ("1", "drag_coefficient / dennis_chang_drag"),
    "drag_momentum_exchange_over_dennis_chang": ("1", "drag_coefficient_momentum_exchange / dennis_chang_drag"),
    "fornberg_drag": ("1", "Fornberg (1980) C_d at this Re (tabulated at Re 20, 40; NaN elsewhere)"),
    "drag_over_fornberg": ("1", "drag_coefficient / fornberg_drag"),
    "drag_momentum_exchange_over_fornberg": ("1", "drag_coefficient_momentum_exchange / fornberg_drag"),
    "williamson_strouhal": ("1", "Williamson (1988) fit St = -3.3265/Re + 0.1816 + 1.6e-4 Re, for Re >= 47 (NaN below)"),
    "strouhal_over_williamson": ("1", "strouhal / williamson_strouhal"),
}


def white_drag(reynolds: float) -> float:
    """White (1991) fit C_d ≈ 1 + 10 Re^(−2/3) (paper eq. 16; the core's formula)."""
    return float(_fixed_cylinder.white_drag(float(reynolds)))


def williamson_strouhal(reynolds: float) -> float:
    """Williamson (1988) St = −3.3265/Re + 0.1816 + 1.6e−4 Re for Re ≥ 47 (shedding); NaN below."""
    reynolds = float(reynolds)
    if reynolds < SHEDDING_ONSET_REYNOLDS:
        return math.nan
    return float(_fixed_cylinder.williamson_strouhal(reynolds))


def _tabulated(table: Mapping[float, float], reynolds: float) -> float:
    for key, value in table.items():
        if math.isclose(key, reynolds, rel_tol=1e-9):
            return value
    return math.nan


def cylinder_time_series(result: Any) -> dict[str, np.ndarray]:
    """Per-step series of a FixedCylinderResult: step, time [s], t U/d and the coefficients present."""
    time_convective = np.asarray(getattr(result, "time", ()), dtype=float)
    case = result.case
    convective_time = case.diameter / (case.reynolds * case.fluid.kinematic_viscosity / case.diameter)
    series: dict[str, np.ndarray] = {
        "step": np.arange(1, time_convective.size + 1, dtype=float),
        "time": time_convective * convective_time,
        "time_convective": time_convective,
    }
    for name, attribute in _CYLINDER_SERIES_ATTRIBUTES.items():
        values = getattr(result, attribute, None)
        if values is not None and np.shape(values) == time_convective.shape:
            series[name] = np.asarray(values, dtype=float)
    return series


def cylinder_statistics(result: Any) -> dict[str, float]:
    """Scalars of a FixedCylinderResult under the names of CYLINDER_STATISTICS (missing → NaN)."""
    attributes = {"drag_coefficient": "mean_drag", "lift_coefficient": "mean_lift",
                  "drag_coefficient_momentum_exchange": "mean_drag_momentum_exchange", "drag_drift": "drag_drift",
                  "drag_coefficient_equation_15": "mean_drag_equation_15",
                  "lift_amplitude": "lift_amplitude", "strouhal": "strouhal", "strouhal_fft": "strouhal_fft",
                  "time_step_used": "time_step", "cells": "cells", "wall_time": "wall_time",
                  "max_pressure_iterations": "max_pressure_iterations"}
    out = {name: as_float(getattr(result, attribute, None)) for name, attribute in attributes.items()}
    control = getattr(result, "drag_control_volume", None) or {}
    for k in CONTROL_VOLUME_HALF_WIDTHS:
        out[f"drag_control_volume_{k}d"] = as_float(control.get(float(k), control.get(k)))
    return out


def cylinder_derived(case: Mapping[str, Any], statistics: Mapping[str, Any]) -> dict[str, float]:
    """Derived quantities of a (JSON-dumped) fixed-cylinder case and its statistics (CYLINDER_DERIVED)."""
    reynolds = float(case["reynolds"])
    d = float(case["diameter"])
    nu = float(case["fluid"]["kinematic_viscosity"])
    n = float(case["cells_per_diameter"])
    velocity = reynolds * nu / d
    drag = as_float(statistics.get("drag_coefficient"))
    drag_mx = as_float(statistics.get("drag_coefficient_momentum_exchange"))
    strouhal = as_float(statistics.get("strouhal"))
    white = white_drag(reynolds)
    williamson = williamson_strouhal(reynolds)
    dennis_chang = _tabulated(DENNIS_CHANG_DRAG, reynolds)
    fornberg = _tabulated(FORNBERG_DRAG, reynolds)
    length = float(case["upstream"]) + float(case["downstream"])
    return {
        "velocity": velocity,
        "grid_spacing": d / n,
        "convective_time": d / velocity,
        "blockage": 1.0 / float(case["height"]),
        "domain_length": length,
        "grid_cells_x": float(round(length * n)),
        "grid_cells_y": float(round(float(case["height"]) * n)),
        "white_drag": white,
        "drag_over_white": drag / white,
        "drag_momentum_exchange_over_white": drag_mx / white,
        "dennis_chang_drag": dennis_chang,
        "drag_over_dennis_chang": drag / dennis_chang,
        "drag_momentum_exchange_over_dennis_chang": drag_mx / dennis_chang,
        "fornberg_drag": fornberg,
        "drag_over_fornberg": drag / fornberg,
        "drag_momentum_exchange_over_fornberg": drag_mx / fornberg,
        "williamson_strouhal": williamson,
        "strouhal_over_williamson": strouhal / williamson,
    }
