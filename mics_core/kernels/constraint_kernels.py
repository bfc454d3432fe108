"""Numba kernels of the constrained coupling's held-particle step (docs/method.md §8b; driver
:mod:`mics_core.rigid_constraint`, which documents the equations).

When every particle is fixed the body velocity is known (zero) and the geometry does not change, so the step
reduces to the predictor on the fluid part, one projection and the force integral. These kernels fuse the
element-wise array expressions of the general step into single passes; each evaluates its expression in the
same order as the general step's numpy code, so the results agree bit for bit (no fast-math, no reassociation).

Layouts: padded centre arrays with ``g`` ghost layers (interior (i, j) at ``[.., g + i, g + j]``), unpadded
(2, nx, ny) centre fields, face arrays (2, nx + 1, ny + 1) (:mod:`mics_core.grid`). SI units.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def held_predictor(velocity, advection, viscous, density, fraction, friction_factor, inside, rigid, rho_f, dt,
                   g, nx, ny, predicted, viscous_force, friction_density):
    """Predictor on the fluid part, wall shear included, for fixed bodies (module docstring of
    :mod:`mics_core.rigid_constraint`, step 1), per component a and interior cell c:

        ∇·τ = V ρ_c,    Δu = (1 − α_c) Δt (A + ∇·τ/ρ_f) + F_c (u_c − 0) χ_c,
        u*_c = ((u_c + Δu) + αR_c) − αR_c,    friction density ρ_f F_c u_c χ_c / (Δt α_c) (0 where α_c = 0),

    with F_c = −(1 − e^{−k_c Δt}) and χ_c = 1 where the wall shear acts (``friction_factor``, ``inside``),
    αR the (zero) rigid field of the fixed bodies (``rigid``, unpadded).

    Writes the interior of the padded ``predicted`` (ghosts untouched), ``viscous_force`` [N/m³] and
    ``friction_density`` [N/m³].
    """
    for a in range(2):
        for i in range(nx):
            for j in range(ny):
                al = fraction[i, j]
                u = velocity[a, g + i, g + j]
                vf = viscous[a, i, j] * density[g + i, g + j]
                viscous_force[a, i, j] = vf
                increment = ((1.0 - al) * dt) * (advection[a, i, j] + vf / rho_f)
                friction = (friction_factor[i, j] * (u - 0.0)) * inside[i, j]
                increment = increment + friction
                if al > 0.0:
                    friction_density[a, i, j] = rho_f * friction / (dt * al)
                else:
                    friction_density[a, i, j] = 0.0
                r = rigid[a, i, j]
                predicted[a, g + i, g + j] = ((u + increment) + r) - r


@njit(cache=True)
def held_force_density(advection, viscous_force, pressure_centre, friction_density, rho_f, out):
    """Surface-force density on the body part, ((ρ_f A + ∇·τ) + P) − friction density [N/m³], (2, nx, ny)."""
    n0, n1 = out.shape[1], out.shape[2]
    for a in range(2):
        for i in range(n0):
            for j in range(n1):
                out[a, i, j] = ((advection[a, i, j] * rho_f + viscous_force[a, i, j]) + pressure_centre[a, i, j]
                                - friction_density[a, i, j])


@njit(cache=True)
def held_centre_update(face_acceleration, face_fluid, fraction, predicted, dt, g, nx, ny, centre, velocity):
    """Centres of the held step (step 2 of the constrained coupling) and its geometry update (step 5) with nothing
    moving: per axis a, ``centre`` = ½(a_low · min(1 − α_low face, 1 − α_c) + a_high · min(…)), then
    u_c = u*_c + Δt centre in a cell that is not fully covered, 0 in a fully covered one (the rigid velocity of a
    fixed body). Writes the interior of the padded ``velocity`` (ghosts untouched) and ``centre``."""
    for i in range(nx):
        for j in range(ny):
            open_cell = 1.0 - fraction[i, j]
            low = face_acceleration[0, i, j] * min(face_fluid[0, i, j], open_cell)
            high = face_acceleration[0, i + 1, j] * min(face_fluid[0, i + 1, j], open_cell)
            centre[0, i, j] = 0.5 * (low + high)
            low = face_acceleration[1, i, j] * min(face_fluid[1, i, j], open_cell)
            high = face_acceleration[1, i, j + 1] * min(face_fluid[1, i, j + 1], open_cell)
            centre[1, i, j] = 0.5 * (low + high)
    for a in range(2):
        for i in range(nx):
            for j in range(ny):
                value = predicted[a, g + i, g + j] + dt * centre[a, i, j]
                velocity[a, g + i, g + j] = value if fraction[i, j] < 1.0 else 0.0


@njit(cache=True)
def sum_three(a, b, c, out):
    """out = (a + b) + c element-wise, (2, nx, ny)."""
    n0, n1 = out.shape[1], out.shape[2]
    for k in range(2):
        for i in range(n0):
            for j in range(n1):
                out[k, i, j] = (a[k, i, j] + b[k, i, j]) + c[k, i, j]
