"""Pure functions: derived groups, event normalisation, onset quantities and grid convergence.

Derived groups of a case (SI units; SPEC §8, §9):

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

* ε₃₂/ε₂₁ < 0 oscillatory; ε₃₂ = 0 undetermined: reported as such, no p, φ_ext or GCI.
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
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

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
}
"""Units of the statistics the core is expected to report; other keys pass through as 'unknown'."""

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
    """θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055 [1 − exp(−0.020 D_gr)] (Soulsby & Whitehouse 1997)."""
    d = np.asarray(dimensionless_grain_size, dtype=float)
    value = 0.30 / (1.0 + 1.2 * d) + 0.055 * (1.0 - np.exp(-0.020 * d))
    return float(value) if value.ndim == 0 else value


def derived_groups(case: Mapping[str, Any]) -> dict[str, float]:
    """Derived quantities of a (JSON-dumped) incipient-motion case; see the module docstring."""
    d = float(case["particle_diameter"])
    s = float(case["specific_gravity"])
    rho_f = float(case["fluid_density"])
    nu = float(case["kinematic_viscosity"])
    g = float(case["gravity"])
    rho_s = s * rho_f
    galileo = math.sqrt(max(s - 1.0, 0.0) * g * d**3) / nu
    grain = d * (g * max(s - 1.0, 0.0) / nu**2) ** (1.0 / 3.0)
    return {
        "particle_density": rho_s,
        "pressure_drop": float(case["pressure_drop_ratio"]) * rho_s * g * d,
        "grid_spacing": d / float(case["cells_per_diameter"]),
        "time_scale": math.sqrt(d / g),
        "velocity_scale": math.sqrt(g * d),
        "submerged_weight": (rho_s - rho_f) * g * math.pi * d**2 / 4.0,
        "galileo": galileo,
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
    ``gci_fine`` (relative) and ``uncertainty_fine`` (absolute, φ's unit).
    """
    from scipy.optimize import brentq

    pairs = sorted(((float(n), as_float(v)) for n, v in zip(resolutions, values)), key=lambda item: -item[0])
    out: dict[str, Any] = {"resolution_fine": math.nan, "resolution_medium": math.nan, "resolution_coarse": math.nan,
                           "value_fine": math.nan, "value_medium": math.nan, "value_coarse": math.nan,
                           "convergence": "insufficient", "observed_order": math.nan, "extrapolated": math.nan,
                           "gci_order": math.nan, "gci_fine": math.nan, "uncertainty_fine": math.nan}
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
