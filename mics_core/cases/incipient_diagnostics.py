"""Diagnostics of the incipient-motion case (docs/method.md §8): pure functions on arrays, SI units.

Nothing here steps the solver, reads a setting or touches a file: every function takes arrays (or a
time series, a ``dict`` of arrays keyed by the names of
:data:`mics_core.cases.incipient_motion.TIME_SERIES_UNITS`) and returns arrays or numbers, so that
events and statistics can be recomputed from stored output.

Normalisation (docs/method.md §8)
    Forces by the submerged weight per unit span |F_G| = (σ − ρ_f) g π d²/4 [N/m]; time by √(d/g);
    velocity by √(g d); vorticity by √(g/d).

Pivot geometry (docs/method.md §8, §9.7)
    A disc of diameter d resting on two touching discs of diameter K: the line from the downstream
    contact P to the mobile centre makes the angle α with the vertical, sin α = K/(d + K)
    (α = 30° for K = d). The contact point lies on the line of centres, so the angle from actual
    geometry is that of the line from the downstream bed-disc centre to the mobile centre.

Rolling criterion (paper eq. 17, missing in the text; reconstructed from statics, docs/method.md §8)
    Moment about P of the forces applied at the centre (drag F_D along +x, lift F_L along +y,
    submerged weight F_G > 0 along −y), per unit radius, positive when it tips the disc downstream:
        D = F_D cos α + (F_L − F_G) sin α .
    At rest (F_D = F_L = 0) D = −F_G sin α; D = 0 ⇔ F_D/(F_G − F_L) = tan α (0.5774 for α = 30°).
    D* is the same with the computed F_D replaced by the equilibrium drag
        F_D* = ½ ρ_f C_d(Re) U_ref |U_ref| d ,  C_d = 1 + 10 Re^(−2/3)  (eq. 16, White 1991),
        Re = |U_ref| d/ν ,
    and the computed lift kept [choice]. γ = F_D*/F_D, defined only where |F_D| > f·F_G
    (f = ``OnsetRule.gamma_min_drag_fraction``, default 0.05), NaN elsewhere.

Reference velocity U_ref (docs/method.md §8 [choice], :class:`~mics_core.cases.incipient_motion.ReferenceVelocity`)
    CENTRE_HEIGHT (default): u at the particle-centre height Y on the vertical section half a period
    upstream, x_s = X − L/2 (wrapped periodically), linearly interpolated between cell centres in x
    (periodic) and y (clamped to the first/last cell centre beyond them).
    MEAN_OVER_HEIGHT: the mean of that interpolated profile u(x_s, y) over Y − d/2 ≤ y ≤ Y + d/2,
    integrated exactly (the profile is piecewise linear).

Events (docs/method.md §8) — see :func:`upward_zero_crossing`, :func:`rolling_onset`, :func:`release`.

Bed shear stress (docs/method.md §8 [choice]; see :func:`bed_shear_stress_momentum_budget`)
    Over a domain periodic in x (length L), height H, no-slip floor, free-slip lid, with a mean
    pressure drop ΔP = G L: the mixture's x-momentum per unit span, P_x = ∫ ρ u dA over everything
    that moves (fluid and mobile particles), obeys
        dP_x/dt = ΔP H − τ_b L ,
    where τ_b L is the total x-force the bed exerts on what moves: floor shear + force on the fixed
    bed discs (fluid force on them, including their share G·A of the mean gradient, plus contact
    forces). The lid is free-slip and the periodic part of the pressure cancels across the ends, so
        τ_b = (ΔP H − dP_x/dt)/L          (momentum budget, default)
        τ_b = (F_floor + Σ F_x,fixed + Σ H_x,fixed)/L   (force on the bed, the same in the continuum).
    Steady plane Poiseuille flow with a free-slip lid: τ_b = G H. Shields number θ = τ_b/((σ − ρ_f) g d).

Shields curve (Soulsby & Whitehouse 1997; docs/method.md §9.7)
    θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055 [1 − exp(−0.020 D_gr)],  D_gr = d [g (s − 1)/ν²]^(1/3) (usually written D*;
    D_gr here, apart from the criterion D*); Galileo number Ga = √((s − 1) g d³)/ν (so D_gr = Ga^(2/3)).

Vorticity
    ω_z = ∂v/∂x − ∂u/∂y by second-order central differences on a padded velocity field whose
    ghosts the caller has filled (boundary module), evaluated on interior cells.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from ..formulas import disc_area
from ..grid import GHOST, Grid, minimum_image

__all__ = [
    "submerged_weight",
    "time_scale",
    "velocity_scale",
    "galileo_number",
    "dimensionless_grain_size",
    "shields_critical",
    "shields_number",
    "pivot_angle_closed_form",
    "pivot_angle",
    "pivot_angle_from_geometry",
    "rotation_about_pivot",
    "rolling_criterion",
    "drag_coefficient_white",
    "particle_reynolds",
    "equilibrium_drag",
    "drag_ratio",
    "rolling_columns",
    "reference_velocity",
    "vorticity",
    "domain_momentum_x",
    "floor_shear_force",
    "bed_shear_stress_momentum_budget",
    "bed_shear_stress_from_bed_forces",
    "upward_zero_crossing",
    "rolling_onset",
    "release",
    "detect_events",
    "interpolate_at",
    "OnsetStatistics",
    "onset_statistics",
]


# --------------------------------------------------------------------------------------------
# Scales and dimensionless groups
# --------------------------------------------------------------------------------------------
def submerged_weight(diameter, particle_density, fluid_density, gravity=9.8):
    """|F_G| = (σ − ρ_f) g π d²/4 [N/m], the submerged weight of a disc per unit span.

    Parameters
    ----------
    diameter : float or ndarray
        d [m].
    particle_density, fluid_density : float
        σ, ρ_f [kg/m³].
    gravity : float
        |g| [m/s²].
    """
    return (np.asarray(particle_density) - fluid_density) * gravity * disc_area(np.asarray(diameter))


def time_scale(diameter, gravity=9.8):
    """√(d/g) [s], the time unit of the paper's figures."""
    return float(np.sqrt(diameter / gravity))


def velocity_scale(diameter, gravity=9.8):
    """√(g d) [m/s], the velocity unit of the paper's figures."""
    return float(np.sqrt(gravity * diameter))


def galileo_number(diameter, specific_gravity, kinematic_viscosity, gravity=9.8):
    """Ga = √((s − 1) g d³)/ν [1]."""
    return np.sqrt((np.asarray(specific_gravity) - 1.0) * gravity * np.asarray(diameter) ** 3) / kinematic_viscosity


def dimensionless_grain_size(diameter, specific_gravity, kinematic_viscosity, gravity=9.8):
    """D* = d [g (s − 1)/ν²]^(1/3) [1] (Soulsby & Whitehouse 1997); equals Ga^(2/3)."""
    return np.asarray(diameter) * np.cbrt(gravity * (np.asarray(specific_gravity) - 1.0) / kinematic_viscosity**2)


def shields_critical(grain_size):
    """Critical Shields number θ_cr(D*) of Soulsby & Whitehouse (1997) [1].

    θ_cr = 0.30/(1 + 1.2 D*) + 0.055 [1 − exp(−0.020 D*)].
    """
    ds = np.asarray(grain_size, dtype=float)
    return 0.30 / (1.0 + 1.2 * ds) + 0.055 * (1.0 - np.exp(-0.020 * ds))


def static_pivot_shields(grain_size, domain_height: float = 5.0, bed_diameter_ratio: float = 1.0):
    """θ at which a static pivoting grain in the steady laminar channel profile starts to roll [1]
    (docs/method.md §9.7; the paper's D* idea applied to the steady profile).

    Model [choices]: the equilibrium drag F_D* = ½ ρ_f C_d(Re) U² d (eq. 16, White's C_d = 1 + 10 Re^(−2/3),
    Re = U d/ν) of the velocity U at the grain centre, no lift, balanced about the downstream contact:
    D* = F_D* cos α − F_G sin α = 0 with F_G = (s − 1) ρ_f g π d²/4 and sin α = K/(d + K). The profile is the
    steady laminar one of the periodic channel with a free-slip lid at H over a no-slip datum at the bed-disc
    crests y₀ = K: u(η) = (G/μ)(h η − η²/2), η = y − y₀, h = H − y₀, with the whole drive G H as the bed stress
    (τ = ΔP H/L, the momentum balance). Then C_d(Re) Re² = (π/2) tan α D_gr³ fixes Re, and
    θ = Re (H/d)/[(η_c/d)(h/d − η_c/(2d))] / D_gr³ depends on the grain only through D_gr. The grain centre is
    η_c = K/2 + √(((d + K)/2)² − (K/2)²) − K above the datum.

    Valid where the flow over the bed is laminar (small D_gr); it ignores the flow through the pocket, lift,
    the fluid torque and any turbulence, so it is a reference line, not a prediction.
    """
    from scipy.optimize import brentq

    k = float(bed_diameter_ratio)
    tan_alpha = math.tan(math.asin(k / (1.0 + k)))
    eta = 0.5 * k + math.sqrt((0.5 * (1.0 + k)) ** 2 - (0.5 * k) ** 2) - k  # grain centre above the datum [d]
    h = float(domain_height) - k
    geometry = float(domain_height) / (eta * (h - 0.5 * eta))

    def one(size: float) -> float:
        target = 0.5 * math.pi * tan_alpha * size**3
        reynolds = brentq(lambda re: (1.0 + 10.0 * re ** (-2.0 / 3.0)) * re * re - target, 1e-12, 1e12, xtol=1e-14, rtol=1e-13)
        return reynolds * geometry / size**3

    sizes = np.asarray(grain_size, dtype=float)
    values = np.vectorize(one, otypes=[float])(sizes)
    return float(values) if values.ndim == 0 else values


def shields_number(bed_shear_stress, diameter, particle_density, fluid_density, gravity=9.8):
    """θ = τ_b/((σ − ρ_f) g d) [1]; ``bed_shear_stress`` τ_b in Pa."""
    return np.asarray(bed_shear_stress) / ((particle_density - fluid_density) * gravity * diameter)


# --------------------------------------------------------------------------------------------
# Pivot geometry
# --------------------------------------------------------------------------------------------
def pivot_angle_closed_form(diameter, bed_diameter):
    """α = arcsin(K/(d + K)) [rad] for a disc of diameter d on two touching discs of diameter K."""
    d = np.asarray(diameter, dtype=float)
    k = np.asarray(bed_diameter, dtype=float)
    return np.arcsin(k / (d + k))


def pivot_angle(mobile_centre, pivot_point, period_x=None):
    """Angle from vertical [rad] of the line from the pivot to the mobile centre.

    Parameters
    ----------
    mobile_centre : array_like (..., 2)
        Centre of the mobile disc [m].
    pivot_point : array_like (..., 2)
        The downstream contact point, or the downstream bed-disc centre (both lie on the line of
        centres, so they give the same angle) [m].
    period_x : float, optional
        Domain length L [m] on a periodic x axis (minimum-image distance).

    Returns
    -------
    ndarray or float
        α = atan2(x_P − X, Y − y_P): positive when the pivot lies downstream (+x) of the centre,
        zero when the centre is straight above it.
    """
    c = np.asarray(mobile_centre, dtype=float)
    p = np.asarray(pivot_point, dtype=float)
    if c.shape == p.shape == (2,):  # one centre (the per-step row): the same arithmetic on plain floats
        (cx, cy), (px, py) = c.tolist(), p.tolist()
        return np.arctan2(minimum_image(px - cx, period_x), cy - py)
    dx = minimum_image(p[..., 0] - c[..., 0], period_x)
    return np.arctan2(dx, c[..., 1] - p[..., 1])


def pivot_angle_from_geometry(mobile_centre, mobile_diameter, bed_centres, bed_diameters, period_x=None):
    """Pivot angle [rad] from the actual geometry: the downstream bed disc nearest to contact.

    Among the bed discs whose centre lies downstream of the mobile centre (x_b > X after the
    minimum-image wrap), the one with the smallest surface gap |X − X_b| − (d + K_b)/2 is the pivot;
    the angle is that of the line from its centre to the mobile centre (:func:`pivot_angle`).

    Parameters
    ----------
    mobile_centre : array_like (2,)
    mobile_diameter : float
    bed_centres : array_like (n, 2)
    bed_diameters : array_like (n,) or float
    period_x : float, optional

    Returns
    -------
    float
        α [rad]; NaN if no bed disc lies downstream.
    """
    c = np.asarray(mobile_centre, dtype=float)
    b = np.asarray(bed_centres, dtype=float).reshape(-1, 2)
    k = np.broadcast_to(np.asarray(bed_diameters, dtype=float), (b.shape[0],))
    dx = minimum_image(b[:, 0] - c[0], period_x)
    dy = b[:, 1] - c[1]
    gap = np.hypot(dx, dy) - 0.5 * (mobile_diameter + k)
    downstream = dx > 0
    if not np.any(downstream):
        return float("nan")
    i = np.flatnonzero(downstream)[np.argmin(gap[downstream])]
    return float(np.arctan2(dx[i], -dy[i]))


def rotation_about_pivot(mobile_centres, pivot_point, period_x=None):
    """Rotation [rad] of the pivot→centre line since the first sample, positive downstream.

    Rolling downstream over the pivot turns the line clockwise (α decreases), so the rotation is
    α(t₀) − α(t). ``mobile_centres`` has shape (n, 2); ``pivot_point`` (2,) or (n, 2).
    """
    alpha = np.atleast_1d(pivot_angle(mobile_centres, pivot_point, period_x))
    return alpha[0] - alpha


# --------------------------------------------------------------------------------------------
# Rolling criterion, equilibrium drag, γ
# --------------------------------------------------------------------------------------------
def rolling_criterion(drag, lift, submerged_weight, pivot_angle):
    """D = F_D cos α + (F_L − F_G) sin α (eq. 17 reconstructed) [same unit as the forces].

    ``submerged_weight`` is |F_G| > 0 (acting downward); ``pivot_angle`` α in rad.
    """
    a = np.asarray(pivot_angle, dtype=float)
    return np.asarray(drag) * np.cos(a) + (np.asarray(lift) - submerged_weight) * np.sin(a)


def drag_coefficient_white(reynolds):
    """C_d = 1 + 10 Re^(−2/3) (eq. 16, White 1991) [1]; infinite at Re = 0."""
    re = np.asarray(reynolds, dtype=float)
    with np.errstate(divide="ignore"):
        return 1.0 + 10.0 * re ** (-2.0 / 3.0)


def particle_reynolds(velocity, diameter, kinematic_viscosity):
    """Re = |U| d/ν [1]."""
    return np.abs(np.asarray(velocity, dtype=float)) * diameter / kinematic_viscosity


def equilibrium_drag(velocity, diameter, fluid_density, kinematic_viscosity):
    """F_D* = ½ ρ_f C_d(Re) U|U| d [N/m] with C_d of eq. (16); finite (zero) at U = 0.

    Evaluated as ½ρ_f d U|U| + 5 ρ_f d sign(U) |U|^(4/3) (ν/d)^(2/3), which equals the definition
    for U ≠ 0 and avoids 0·∞ at U = 0.
    """
    u = np.asarray(velocity, dtype=float)
    return 0.5 * fluid_density * diameter * u * np.abs(u) + 5.0 * fluid_density * diameter * np.sign(u) * np.abs(u) ** (
        4.0 / 3.0
    ) * (kinematic_viscosity / diameter) ** (2.0 / 3.0)


def drag_ratio(equilibrium_drag, drag, submerged_weight, min_drag_fraction=0.05):
    """γ = F_D*/F_D [1], NaN where |F_D| ≤ ``min_drag_fraction`` × |F_G|."""
    fd = np.asarray(drag, dtype=float)
    fs = np.asarray(equilibrium_drag, dtype=float)
    fg = np.abs(np.asarray(submerged_weight, dtype=float))
    shape = np.broadcast(fd, fs, fg).shape
    defined = np.broadcast_to(np.abs(fd) > min_drag_fraction * fg, shape)
    out = np.full(shape, np.nan)
    np.divide(fs, fd, out=out, where=defined)
    return out if out.ndim else float(out)


def rolling_columns(
    drag,
    lift,
    reference_velocity,
    pivot_angle,
    submerged_weight,
    diameter,
    fluid_density,
    kinematic_viscosity,
    min_drag_fraction=0.05,
):
    """The derived time-series columns of docs/method.md §8 from the raw forces and U_ref.

    Returns a dict with the TIME_SERIES_UNITS names ``drag_normalised``, ``lift_normalised``,
    ``rolling_criterion`` (D/|F_G|), ``rolling_criterion_equilibrium`` (D*/|F_G|, computed lift kept),
    ``equilibrium_drag`` [N/m], ``gamma`` and ``reynolds``. Forces in N/m, U_ref in m/s, α in rad;
    ``submerged_weight`` |F_G| may be a scalar or a per-step array.
    """
    fg = np.abs(np.asarray(submerged_weight, dtype=float))
    fd = np.asarray(drag, dtype=float)
    fl = np.asarray(lift, dtype=float)
    fs = equilibrium_drag(reference_velocity, diameter, fluid_density, kinematic_viscosity)
    return {
        "drag_normalised": fd / fg,
        "lift_normalised": fl / fg,
        "rolling_criterion": rolling_criterion(fd, fl, fg, pivot_angle) / fg,
        "rolling_criterion_equilibrium": rolling_criterion(fs, fl, fg, pivot_angle) / fg,
        "equilibrium_drag": fs,
        "gamma": drag_ratio(fs, fd, fg, min_drag_fraction),
        "reynolds": particle_reynolds(reference_velocity, diameter, kinematic_viscosity),
    }


# --------------------------------------------------------------------------------------------
# Fields
# --------------------------------------------------------------------------------------------
def _interior_u(velocity, grid: Grid) -> np.ndarray:
    """The interior u (nx, ny) from a padded/interior vector field or a u-only scalar field."""
    v = np.asarray(velocity, dtype=float)
    if v.shape == (2,) + grid.padded_shape:
        return grid.interior(v[0])
    if v.shape == (2,) + grid.shape:
        return v[0]
    if v.shape == grid.padded_shape:
        return grid.interior(v)
    if v.shape == grid.shape:
        return v
    raise ValueError(
        f"velocity of shape {v.shape} fits neither the padded {grid.padded_shape} nor the interior "
        f"{grid.shape} layout of the grid (with or without a leading component axis of 2)"
    )


def _section_profile(u: np.ndarray, grid: Grid, x_section: float) -> np.ndarray:
    """u(x_s, y_j) at the cell-centre heights, linear and periodic in x."""
    xi = (x_section - grid.origin_x) / grid.dx - 0.5  # fractional cell index
    i0 = int(np.floor(xi))
    w = xi - i0
    return (1.0 - w) * u[i0 % grid.nx] + w * u[(i0 + 1) % grid.nx]


@functools.lru_cache(maxsize=16)
def _centre_heights(grid: Grid) -> np.ndarray:
    """``grid.centres(1)``, read-only and kept per grid (the reference velocity is taken every step)."""
    heights = grid.centres(1)
    heights.setflags(write=False)
    return heights


def reference_velocity(velocity, grid: Grid, centre, diameter, mode="centre_height", upstream_distance=None):
    """U_ref [m/s] for F_D* (docs/method.md §8 [choice]).

    Parameters
    ----------
    velocity : ndarray
        Velocity (2, nx+2G, ny+2G) or (2, nx, ny), or u alone (nx+2G, ny+2G) or (nx, ny) [m/s].
        Only interior cells are used.
    grid : Grid
    centre : array_like (2,)
        Particle centre (X, Y) [m].
    diameter : float
        d [m].
    mode : ReferenceVelocity or str
        ``"centre_height"`` (default): u(x_s, Y); ``"mean_over_height"``: mean of u(x_s, y) over
        Y − d/2 ≤ y ≤ Y + d/2. The enum of the case module or its value.
    upstream_distance : float, optional
        Distance upstream of the centre of the section [m]; default half a period L/2.

    Notes
    -----
    x_s = X − upstream_distance, wrapped into the periodic domain; linear interpolation between cell
    centres in x (periodic) and y. Below the first or above the last cell centre the profile is held
    constant (clamped), since ghost values are not used.
    """
    key = getattr(mode, "value", mode)
    if key not in ("centre_height", "mean_over_height"):
        raise ValueError(f"unknown reference-velocity mode {mode!r}; valid: 'centre_height', 'mean_over_height'")
    u = _interior_u(velocity, grid)
    xc, yc = float(centre[0]), float(centre[1])
    shift = 0.5 * grid.length_x if upstream_distance is None else float(upstream_distance)
    profile = _section_profile(u, grid, xc - shift)
    yj = _centre_heights(grid)
    if key == "centre_height":
        return float(np.interp(yc, yj, profile))
    lo, hi = yc - 0.5 * diameter, yc + 0.5 * diameter
    inside = yj[(yj > lo) & (yj < hi)]
    ys = np.concatenate(([lo], inside, [hi]))
    us = np.interp(ys, yj, profile)
    return float(np.sum(0.5 * (us[1:] + us[:-1]) * np.diff(ys)) / (hi - lo))


def vorticity(velocity, grid: Grid) -> np.ndarray:
    """ω_z = ∂v/∂x − ∂u/∂y [1/s] on interior cells (nx, ny).

    Second-order central differences on the padded velocity (2, nx+2G, ny+2G); the caller fills the
    ghosts (periodic copy, wall reflection) beforehand.
    """
    v = np.asarray(velocity, dtype=float)
    if v.shape != (2,) + grid.padded_shape:
        raise ValueError(f"vorticity needs the padded velocity {(2,) + grid.padded_shape}, got {v.shape}")
    g, nx, ny = GHOST, grid.nx, grid.ny
    dvdx = (v[1, g + 1 : g + nx + 1, g : g + ny] - v[1, g - 1 : g + nx - 1, g : g + ny]) / (2.0 * grid.dx)
    dudy = (v[0, g : g + nx, g + 1 : g + ny + 1] - v[0, g : g + nx, g - 1 : g + ny - 1]) / (2.0 * grid.dy)
    return dvdx - dudy


def domain_momentum_x(velocity, density, grid: Grid) -> float:
    """P_x = Σ ρ u ΔV over interior cells [kg/s], i.e. kg·m/s of x-momentum per metre of span.

    The one-fluid mixture's x-momentum per unit span on the grid, as the paper's order and the rigid predictor carry
    it: particles contribute through their density and rigid-body velocity in the covered cells (fixed discs have
    u = 0). Not the constrained coupling's momentum (:func:`mics_core.cases.incipient_motion.case_momentum_x`).
    """
    u = _interior_u(velocity, grid)
    rho = np.asarray(density, dtype=float)
    rho = grid.interior(rho) if rho.shape == grid.padded_shape else rho
    return float(np.sum(rho * u) * grid.cell_volume)


def floor_shear_force(velocity, viscosity, grid: Grid, wall_velocity=0.0) -> float:
    """x-force per unit span [N/m] the fluid exerts on the floor y = y0 (equal to the floor's drag on it).

    τ_w = μ ∂u/∂y|_wall with the one-sided second-order formula through the wall value and the first
    two cell centres (exact for a quadratic profile): ∂u/∂y ≈ (9(u₀ − u_w) − (u₁ − u_w))/(3Δy).
    The force is Σ_i τ_w,i Δx, positive when the fluid drags the floor downstream.
    ``viscosity`` is μ [Pa·s], a scalar or a (padded or interior) field; the bottom-row value is used.
    """
    u = _interior_u(velocity, grid)
    mu = np.asarray(viscosity, dtype=float)
    if mu.ndim:
        mu = grid.interior(mu) if mu.shape == grid.padded_shape else mu
        mu = mu[:, 0]
    dudy = (9.0 * (u[:, 0] - wall_velocity) - (u[:, 1] - wall_velocity)) / (3.0 * grid.dy)
    return float(np.sum(mu * dudy) * grid.dx)


def bed_shear_stress_momentum_budget(time, momentum_x, pressure_drop, height, length):
    """Total bed resistance per unit bed length from the domain momentum budget [Pa].

    τ_b = (ΔP H − dP_x/dt)/L ,

    derived for a domain periodic in x (length L [m]) with a mean pressure drop ΔP [Pa] between its
    ends, a free-slip lid at height H [m] and a no-slip floor: the mean gradient G = ΔP/L pushes the
    whole mixture with G L H = ΔP H per unit span, the periodic part of the pressure and the free-slip
    lid exert no net x-force, so what does not go into dP_x/dt (P_x = ∫ρu dA of the fluid and mobile
    particles [kg/s]) is taken by the bed: floor shear plus the force on the fixed bed discs.

    Parameters
    ----------
    time : ndarray (n,)
        [s].
    momentum_x : ndarray (n,)
        P_x(t) per unit span in the coupling's representation
        (:func:`mics_core.cases.incipient_motion.case_momentum_x`).
    pressure_drop : float or ndarray (n,)
        ΔP = G L [Pa].
    height, length : float
        H, L [m].

    Notes
    -----
    dP_x/dt by :func:`numpy.gradient` (central, second order inside; one-sided first order at the two ends, the
    first and last rows). Steady plane Poiseuille
    flow with a free-slip lid gives τ_b = G H.
    """
    t = np.asarray(time, dtype=float)
    p = np.asarray(momentum_x, dtype=float)
    dpdt = np.gradient(p, t) if t.size > 1 else np.zeros_like(p)
    return (np.asarray(pressure_drop) * height - dpdt) / length


def bed_shear_stress_from_bed_forces(floor_force, fixed_particle_forces_x, length, contact_forces_x=0.0):
    """Total bed resistance from the force on the bed [Pa].

    τ_b = (F_floor + Σ_k F_x,k + Σ_k H_x,k)/L, with F_floor the fluid's x-force on the floor
    (:func:`floor_shear_force`), F_x,k the fluid force on fixed bed disc k (eq. 15, including its
    share of the mean pressure gradient) and H_x,k the contact force the mobile particles exert on it
    [all N/m]. ``fixed_particle_forces_x`` may be (n_fixed,) or (n_steps, n_fixed); L in m.
    """
    fixed = np.sum(np.asarray(fixed_particle_forces_x, dtype=float), axis=-1)
    contact = np.asarray(contact_forces_x, dtype=float)
    contact = np.sum(contact, axis=-1) if contact.ndim else contact
    return (np.asarray(floor_force) + fixed + contact) / length


# --------------------------------------------------------------------------------------------
# Events
# --------------------------------------------------------------------------------------------
def upward_zero_crossing(time, values, hysteresis=0.0, min_duration=0.0):
    """First time ``values`` goes from negative to ≥ 0, linearly interpolated [same unit as time].

    Rule (documented choice):
      * A crossing is a pair of consecutive finite samples y_{k−1} < 0 ≤ y_k; its time is
        t_{k−1} − y_{k−1}(t_k − t_{k−1})/(y_k − y_{k−1}). NaN samples are dropped first.
      * A series that *starts* ≥ 0 is not a crossing at t₀: the first crossing after y has been
        negative is reported (NaN if it never goes negative and back).
      * ``hysteresis`` h ≥ 0: the detector is armed only once y < −h; crossings before are ignored.
      * ``min_duration`` τ ≥ 0: a crossing counts only if y stays ≥ 0 until t_k + τ or the end of
        the series (rejects noise spikes through zero). With both zero (default) the first plain
        crossing is returned — for a signal noisy near zero that is the first noise-induced one.

    Returns
    -------
    float
        The crossing time, or NaN if there is none.
    """
    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    if t.size < 2:
        return float("nan")
    armed_from = np.flatnonzero(y < -hysteresis)
    if armed_from.size == 0:
        return float("nan")
    candidates = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0)) + 1
    candidates = candidates[candidates > armed_from[0]]
    for k in candidates:
        if min_duration > 0.0:
            window = (t >= t[k]) & (t <= t[k] + min_duration)
            if np.any(y[window] < 0.0):
                continue
        return float(t[k - 1] - y[k - 1] * (t[k] - t[k - 1]) / (y[k] - y[k - 1]))
    return float("nan")


def rolling_onset(time, rotation_about_pivot, support_force_upstream, rotation_threshold=1.0, contact_tolerance=0.0):
    """t_C1 [s], rolling onset (docs/method.md §8): rotation about the pivot > threshold AND upstream contact open.

    Rule (documented choice):
      * k₁ = the first sample with rotation_about_pivot > ``rotation_threshold`` (degrees, converted
        to rad; positive downstream, no absolute value) and support_force_upstream ≤
        ``contact_tolerance`` [N/m] (0: exactly open).
      * If the upstream contact was already open at k₁ − 1 (the rotation was the last condition to
        become true), t_C1 is the linearly interpolated time at which the rotation reaches the
        threshold between k₁ − 1 and k₁; otherwise (the contact opened last, or k₁ = 0) t_C1 = t_{k₁},
        the first sample where the opening is observed (contact forces jump, they are not interpolated).

    Returns
    -------
    float
        t_C1, or NaN if the conditions never hold together.
    """
    k1 = _onset_index(rotation_about_pivot, support_force_upstream, rotation_threshold, contact_tolerance)
    if k1 is None:
        return float("nan")
    t = np.asarray(time, dtype=float)
    rot = np.asarray(rotation_about_pivot, dtype=float)
    up = np.asarray(support_force_upstream, dtype=float)
    threshold = np.deg2rad(rotation_threshold)
    if k1 > 0 and up[k1 - 1] <= contact_tolerance and rot[k1 - 1] <= threshold and rot[k1] != rot[k1 - 1]:
        return float(t[k1 - 1] + (threshold - rot[k1 - 1]) * (t[k1] - t[k1 - 1]) / (rot[k1] - rot[k1 - 1]))
    return float(t[k1])


def _onset_index(rotation_about_pivot, support_force_upstream, rotation_threshold, contact_tolerance):
    rot = np.asarray(rotation_about_pivot, dtype=float)
    up = np.asarray(support_force_upstream, dtype=float)
    hit = np.flatnonzero((rot > np.deg2rad(rotation_threshold)) & (up <= contact_tolerance))
    return int(hit[0]) if hit.size else None


def release(
    time,
    rotation_about_pivot,
    support_force_upstream,
    support_force_downstream,
    rotation_threshold=1.0,
    contact_tolerance=0.0,
    hold_steps=1,
    support_force_bed=None,
):
    """t_C2 [s], release (docs/method.md §8): no contact with any bed particle at or after C1.

    Rule (documented choice): the first sample k ≥ k₁ (the C1 sample of :func:`rolling_onset`) at
    which the support force is ≤ ``contact_tolerance`` and stays so for ``hold_steps`` consecutive
    samples (default 1: the first such sample; the series end counts as holding). t_C2 = t_k (not
    interpolated: contact forces jump). NaN if there is no C1 or no release.

    ``support_force_bed`` is the normal force summed over every bed disc; when it is given it decides
    (a disc that rolls out of its pocket straight onto the next bed disc is not released). Without it
    (older series) "no contact with any bed particle" falls back to "no contact with either pocket disc".
    """
    k1 = _onset_index(rotation_about_pivot, support_force_upstream, rotation_threshold, contact_tolerance)
    if k1 is None:
        return float("nan")
    t = np.asarray(time, dtype=float)
    if support_force_bed is not None:
        free = np.asarray(support_force_bed) <= contact_tolerance
    else:
        free = (np.asarray(support_force_upstream) <= contact_tolerance) & (
            np.asarray(support_force_downstream) <= contact_tolerance
        )
    n = free.size
    hold = max(int(hold_steps), 1)
    for k in np.flatnonzero(free[k1:]) + k1:
        if np.all(free[k : min(k + hold, n)]):
            return float(t[k])
    return float("nan")


def detect_events(series: Mapping[str, np.ndarray], rule=None, *, hysteresis=0.0, min_duration=0.0, contact_tolerance=0.0, release_hold_steps=1):
    """The four events of docs/method.md §8 from a time series (dict keyed by TIME_SERIES_UNITS names) [s].

    Parameters
    ----------
    series : mapping
        Needs ``time``, ``rolling_criterion``, ``rolling_criterion_equilibrium``,
        ``rotation_about_pivot``, ``support_force_upstream``, ``support_force_downstream``; ``support_force_bed``
        (every bed disc) is used for the release when present.
    rule : OnsetRule, optional
        Supplies ``rotation_threshold`` [deg] (default 1°); read by attribute, so any object with it.
    hysteresis, min_duration : float
        Passed to :func:`upward_zero_crossing` for t_D and t_D*.
    contact_tolerance : float
        A support force ≤ this [N/m] counts as an open contact.
    release_hold_steps : int
        See :func:`release`.

    Returns
    -------
    dict
        {"t_D", "t_D_star", "t_D_torque", "t_C1", "t_C2"} (EVENT_NAMES) in seconds after the forcing starts; NaN
        where the event did not happen.
    """
    threshold = float(getattr(rule, "rotation_threshold", 1.0)) if rule is not None else 1.0
    t = np.asarray(series["time"], dtype=float)
    rot = series["rotation_about_pivot"]
    up = series["support_force_upstream"]
    down = series["support_force_downstream"]
    return {
        "t_D": upward_zero_crossing(t, series["rolling_criterion"], hysteresis, min_duration),
        "t_D_star": upward_zero_crossing(t, series["rolling_criterion_equilibrium"], hysteresis, min_duration),
        # the moment balance including the fluid torque (an addition to the paper's eq. 17)
        "t_D_torque": (upward_zero_crossing(t, series["rolling_criterion_with_torque"], hysteresis, min_duration)
                       if "rolling_criterion_with_torque" in series else float("nan")),
        "t_C1": rolling_onset(t, rot, up, threshold, contact_tolerance),
        "t_C2": release(t, rot, up, down, threshold, contact_tolerance, release_hold_steps,
                        series.get("support_force_bed")),
    }


# --------------------------------------------------------------------------------------------
# Statistics
# --------------------------------------------------------------------------------------------
def interpolate_at(time, values, at):
    """values linearly interpolated at time ``at``; NaN if ``at`` is NaN, outside the series, or a
    bracketing sample is NaN."""
    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    if not np.isfinite(at) or t.size == 0 or at < t[0] or at > t[-1]:
        return float("nan")
    k = int(np.searchsorted(t, at, side="left"))
    if t[k] == at:
        return float(y[k])
    w = (at - t[k - 1]) / (t[k] - t[k - 1])
    return float((1.0 - w) * y[k - 1] + w * y[k])


@dataclass(frozen=True)
class OnsetStatistics:
    """Statistics of one run (docs/method.md §8). Times in s, ``*_normalised`` in √(d/g); U_ref in m/s; τ_b in Pa.

    gamma_mean, gamma_min, gamma_max, gamma_samples : γ over the pre-onset window t < t_C1 (the whole
        series if there is no C1), where γ is defined (finite).
    gamma_at_t_D, gamma_at_C1 : γ interpolated at t_D and t_C1 (NaN when undefined there).
    lag_C1_minus_D [s], lag_C1_minus_D_normalised [√(d/g)] : t_C1 − t_D.
    ratio_D_star_over_C1 : t_D*/t_C1.
    onset_reference_velocity, onset_reynolds, onset_bed_shear_stress, onset_shields :
        the flow state interpolated at t_C1.
    """

    gamma_mean: float
    gamma_min: float
    gamma_max: float
    gamma_samples: int
    gamma_at_t_D: float
    gamma_at_C1: float
    lag_C1_minus_D: float
    lag_C1_minus_D_normalised: float
    ratio_D_star_over_C1: float
    onset_reference_velocity: float
    onset_reynolds: float
    onset_bed_shear_stress: float
    onset_shields: float

    def as_dict(self) -> dict:
        """Plain dict (floats and an int)."""
        return asdict(self)


def onset_statistics(series: Mapping[str, np.ndarray], events: Mapping[str, float], time_unit=None) -> OnsetStatistics:
    """Statistics of docs/method.md §8 from a time series and its events.

    Parameters
    ----------
    series : mapping
        Needs ``time`` and ``gamma`` (NaN where undefined, :func:`drag_ratio`); uses
        ``reference_velocity``, ``reynolds``, ``bed_shear_stress``, ``shields`` when present (NaN
        otherwise).
    events : mapping
        {"t_D", "t_D_star", "t_C1", ...} in s (:func:`detect_events`).
    time_unit : float, optional
        √(d/g) [s] for ``lag_C1_minus_D_normalised``; default from ``time``/``time_normalised`` in the series.
    """
    t = np.asarray(series["time"], dtype=float)
    gamma = np.asarray(series["gamma"], dtype=float)
    t_d, t_ds, t_c1 = (float(events.get(name, np.nan)) for name in ("t_D", "t_D_star", "t_C1"))
    window = t < t_c1 if np.isfinite(t_c1) else np.ones_like(t, dtype=bool)
    g = gamma[window & np.isfinite(gamma)]
    nan = float("nan")
    if time_unit is None:
        time_unit = nan
        if "time_normalised" in series:
            tn = np.asarray(series["time_normalised"], dtype=float)
            use = (tn != 0) & np.isfinite(tn)
            if np.any(use):
                time_unit = float(np.median(t[use] / tn[use]))

    def at_onset(name):
        return interpolate_at(t, series[name], t_c1) if name in series else nan

    lag = t_c1 - t_d
    return OnsetStatistics(
        gamma_mean=float(np.mean(g)) if g.size else nan,
        gamma_min=float(np.min(g)) if g.size else nan,
        gamma_max=float(np.max(g)) if g.size else nan,
        gamma_samples=int(g.size),
        gamma_at_t_D=interpolate_at(t, gamma, t_d),
        gamma_at_C1=interpolate_at(t, gamma, t_c1),
        lag_C1_minus_D=float(lag),
        lag_C1_minus_D_normalised=float(lag / time_unit),
        ratio_D_star_over_C1=float(t_ds / t_c1) if t_c1 != 0 else nan,
        onset_reference_velocity=at_onset("reference_velocity"),
        onset_reynolds=at_onset("reynolds"),
        onset_bed_shear_stress=at_onset("bed_shear_stress"),
        onset_shields=at_onset("shields"),
    )
