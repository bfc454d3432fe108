"""Particle–grid coupling of the one-fluid (MICS) model: docs/method.md §5, §3 steps 5, 7, 8, §8a; paper eq. (15).

Particles are discs k with centre X_k, diameter d_k (radius R_k), density σ_k, velocity v_k and
angular velocity ω_k (counter-clockwise positive). Cells c have centre x_c, area ΔV = Δx Δy, and
r_kc = x_c − X_k is taken in the periodic image of the cell next to the disc.

Volume fractions (§5.1, step 7)
    α_kc = area(cell c ∩ disc k) / ΔV, computed **exactly** with the closed-form disc–rectangle
    intersection of :mod:`mics_core.kernels.particle_kernels` (inclusion–exclusion of the
    integral Φ(x, y) of the clamped chord function), so Σ_c α_kc ΔV = π d_k²/4 to round-off.
    A cell entirely inside a disc gets α_kc = 1 exactly. On a periodic axis a disc straddling the
    boundary covers wrapped cells. On a non-periodic axis the part of a disc outside the domain is
    simply not on the grid (it is lost to the sums); the fixed bed discs of the incipient-motion
    case touch the floor tangentially (y = d/2), so nothing is lost there. A disc must be smaller
    than the period along a periodic axis (checked). The coverage is stored CSR-like in a
    :class:`Coverage`, allocated once and refilled in place every step.

    α_c = min(1, s_c),  s_c = Σ_k α_kc.

Mixture properties (§5.1)
    ρ_c = (1 − α_c) ρ_f + (α_c / s_c) Σ_k α_kc σ_k.
    **[choice] overlapping discs**: where DEM overlaps make s_c > 1 the particle part is scaled by
    α_c/s_c = 1/s_c, i.e. the cell holds only particle material, with the α-weighted mean density of
    the discs that cover it. For s_c ≤ 1 the factor is 1 and this is docs/method.md §5.1 verbatim. The same
    factor is used in the rigid-motion step, so density and momentum stay consistent.
    μ_c = μ_f everywhere **[choice]** (rigidity comes from step 8).

Fluid force and torque (§5.3, eq. 15, step 5)
    f_k = Σ_c α_kc ΔV σ_k a_c,   m_k = Σ_c (r_kc × α_kc ΔV σ_k a_c)·ẑ = Σ_c (r_x f_y − r_y f_x)_kc,
    a_c = A_c − ((1/ρ)∇p)_c + V_c the cell-centre acceleration from surface forces, formed by the
    caller (interior, (2, nx, ny)). Per unit span: force N/m, torque N. Fixed particles included.
    Note: the torque arm is the cell centre (paper eq. 15), so under a *uniform* acceleration the
    torque is Σ_c α_kc ΔV σ_k r_kc × a — zero by symmetry for a disc centred on a cell centre or a
    node, and a small discretisation residue (the discrete first moment, O(Δ²) relative to m a R)
    for a general position.

Rigid motion on the grid (§5.2, step 8)
    Centres: u_c ← (1 − α_c) u_c + (α_c/s_c) Σ_k α_kc U_k(x_c),  U_k(x) = v_k + ω_k ẑ × (x − X_k),
    ẑ × r = (−r_y, r_x).
    **[choice] faces**: face fraction α_f = ½(α_L + α_R), the mean of the two adjacent cells, and the
    rigid velocity evaluated at the face centre x_f:

        û_f ← û_f + ½ Σ_{c ∈ {L, R}} (α_c/s_c) Σ_k α_kc [U_k(x_f)·n_f − û_f]

    which for one disc (s ≤ 1) is û_f ← (1 − α_f) û_f + α_f U_k(x_f)·n_f. Because x_f − x_c is along
    n_f, U_k(x_f)·n_f equals the normal component of U_k(x_c). Boundary faces of non-periodic axes
    (walls, inlets, outflows) are not changed: their normal velocity belongs to the boundary
    condition. On a periodic axis the first and last faces stay equal.

Momentum exchange of the imposition (§8a)
    :func:`rigid_momentum_exchange` returns, per particle, the momentum the rigid-motion step removes
    from the grid in the particle's cells, P_k = Σ_c (α_c/s_c) α_kc ρ_c ΔV (u_f,c − U_k(x_c)) (and the
    matching angular momentum), or, with the weight eq. (15) uses, Σ_c α_kc σ_k ΔV (u_f,c − U_k(x_c)).
    In fully covered cells ρ_c = σ_k and both agree; they differ in partially covered cells.

Submerged weight (eq. 13, gravity in the particle equation, docs/method.md §2)
    F_G,k = (σ_k − ρ_f) π d_k²/4 g  [N/m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .boundary import BoundaryConditions
from .grid import GHOST, Grid
from .kernels import particle_kernels as kernels
from .parameters import FluidProperties
from .state import ParticleSet


_NO_DENSITY = np.zeros((1, 1))  # placeholder argument when the eq. (15) weight σ_k is used (never read)


@dataclass
class Coverage:
    """Sparse cell coverage of every particle, CSR-like, with preallocated buffers.

    Entries of particle k are ``offsets[k] : offsets[k + 1]``.

    Attributes
    ----------
    offsets : ndarray (n + 1,) int64
    cell_index : ndarray (capacity, 2) int64
        Interior cell (i, j) of each entry (wrapped on periodic axes).
    fraction : ndarray (capacity,)
        α_kc ∈ (0, 1].
    offset : ndarray (capacity, 2)
        r = x_c − X_k [m], cell centre in the periodic image next to the disc.
    grid : Grid
    periodic : tuple of bool
        Whether cells wrap along x and y.
    """

    offsets: np.ndarray
    cell_index: np.ndarray
    fraction: np.ndarray
    offset: np.ndarray
    grid: Grid
    periodic: tuple[bool, bool]
    _columns: np.ndarray
    _rows: np.ndarray
    _nodes: np.ndarray
    _cell_scratch: np.ndarray
    _cell_scratch_2: np.ndarray
    _vector_scratch: np.ndarray
    _face_scratch: np.ndarray

    @classmethod
    def allocate(cls, grid: Grid, boundaries: BoundaryConditions, diameters: np.ndarray) -> "Coverage":
        """Buffers for discs of the given diameters [m] (at most (⌊d/Δx⌋ + 2)(⌊d/Δy⌋ + 2) cells each)."""
        diameters = np.asarray(diameters, dtype=np.float64).reshape(-1)
        periodic = (bool(boundaries.periodic(0)), bool(boundaries.periodic(1)))
        for axis in (0, 1):
            if periodic[axis] and diameters.size and diameters.max() >= grid.length(axis):
                raise ValueError(
                    f"a disc of diameter {diameters.max()} m does not fit in the period {grid.length(axis)} m along {'xy'[axis]}"
                )
        # +3 rather than +2: a floor() of rounded coordinates may add one column
        columns = (np.floor(diameters / grid.dx).astype(np.int64) + 3) if diameters.size else np.zeros(0, np.int64)
        rows = (np.floor(diameters / grid.dy).astype(np.int64) + 3) if diameters.size else np.zeros(0, np.int64)
        capacity = int(np.sum(columns * rows))
        max_columns = int(columns.max()) if diameters.size else 1
        max_rows = int(rows.max()) if diameters.size else 1
        n = diameters.size
        return cls(
            offsets=np.zeros(n + 1, dtype=np.int64),
            cell_index=np.zeros((max(capacity, 1), 2), dtype=np.int64),
            fraction=np.zeros(max(capacity, 1)),
            offset=np.zeros((max(capacity, 1), 2)),
            grid=grid,
            periodic=periodic,
            _columns=np.zeros((max_columns + 1, 2)),
            _rows=np.zeros((max_rows + 1, 4)),
            _nodes=np.zeros((max_columns + 1) * (max_rows + 1)),
            _cell_scratch=np.zeros(grid.shape),
            _cell_scratch_2=np.zeros(grid.shape),
            _vector_scratch=np.zeros((2,) + grid.shape),
            _face_scratch=np.zeros(grid.face_shape),
        )

    @classmethod
    def build(cls, grid: Grid, boundaries: BoundaryConditions, particles: ParticleSet) -> "Coverage":
        """Allocate for ``particles`` and fill at their current positions."""
        coverage = cls.allocate(grid, boundaries, particles.diameter)
        coverage.update(particles)
        return coverage

    @property
    def count(self) -> int:
        """Number of particles."""
        return self.offsets.shape[0] - 1

    @property
    def entries(self) -> int:
        """Number of (particle, cell) entries in use."""
        return int(self.offsets[-1])

    def update(self, particles: ParticleSet) -> "Coverage":
        """Refill the coverage in place at the particles' current positions (step 7). Returns self."""
        if particles.count != self.count:
            raise ValueError(f"coverage was allocated for {self.count} particles, got {particles.count}")
        g = self.grid
        result = kernels.build_coverage(
            particles.position, particles.radius, g.origin_x, g.origin_y, g.dx, g.dy, g.nx, g.ny,
            self.periodic[0], self.periodic[1], self.offsets, self.cell_index, self.fraction, self.offset,
            self._columns, self._rows, self._nodes,
        )
        if result < 0:
            raise ValueError("coverage capacity exceeded: were the particle diameters changed after allocation?")
        return self

    def particle_entries(self, k: int) -> slice:
        """The entry range of particle ``k``."""
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))


def volume_fraction(coverage: Coverage, out: np.ndarray | None = None) -> np.ndarray:
    """α_c = min(1, Σ_k α_kc) on the interior cells, shape (nx, ny)."""
    if out is None:
        out = np.zeros(coverage.grid.shape)
    kernels.total_fraction(coverage.offsets, coverage.cell_index, coverage.fraction, out)
    return out


def update_mixture_density(coverage: Coverage, particles: ParticleSet, fluid_density: float, density: np.ndarray) -> np.ndarray:
    """Write ρ_c = (1 − α_c) ρ_f + (α_c/s_c) Σ_k α_kc σ_k into the interior of the padded ``density``
    [kg/m³] (ghosts untouched: the caller fills them). Returns ``density``."""
    g = coverage.grid
    kernels.mixture_density(
        coverage.offsets, coverage.cell_index, coverage.fraction, particles.density, float(fluid_density),
        GHOST, g.nx, g.ny, density, coverage._cell_scratch, coverage._cell_scratch_2,
    )
    return density


def update_mixture_properties(coverage: Coverage, particles: ParticleSet, fluid: FluidProperties,
                              density: np.ndarray, viscosity: np.ndarray) -> None:
    """Step 7 after :meth:`Coverage.update`: mixture density (see :func:`update_mixture_density`) and
    μ_c = μ_f on the interior of the padded ``viscosity`` [Pa·s] **[choice]**. Ghosts untouched."""
    update_mixture_density(coverage, particles, fluid.density, density)
    coverage.grid.interior(viscosity)[...] = fluid.dynamic_viscosity


def fluid_force(coverage: Coverage, particles: ParticleSet, acceleration: np.ndarray,
                force: np.ndarray | None = None, torque: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (15): fluid force [N/m] (n, 2) and torque [N] (n,) on every particle (fixed ones too).

    Parameters
    ----------
    acceleration : ndarray (2, nx, ny)
        Cell-centre acceleration a = A − (1/ρ)∇p + V [m/s²] on the interior cells (a padded
        (2, nx+2G, ny+2G) array is accepted and its interior used).
    force, torque : optional output buffers.
    """
    g = coverage.grid
    if acceleration.shape[1:] == g.padded_shape:
        acceleration = g.interior(acceleration)
    elif acceleration.shape != (2,) + g.shape:
        raise ValueError(f"acceleration must have shape (2, {g.nx}, {g.ny}), got {acceleration.shape}")
    n = coverage.count
    if force is None:
        force = np.empty((n, 2))
    if torque is None:
        torque = np.empty(n)
    kernels.fluid_force(coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset, particles.density,
                        g.cell_volume, acceleration, force, torque)
    return force, torque


def impose_rigid_motion(coverage: Coverage, particles: ParticleSet, velocity: np.ndarray) -> np.ndarray:
    """Step 8 at cell centres, in place on the padded ``velocity`` (2, nx+2G, ny+2G) [m/s]:
    u_c ← (1 − α_c) u_c + (α_c/s_c) Σ_k α_kc [v_k + ω_k ẑ × r_kc]. Ghosts untouched. Particles are
    imposed with their stored velocities (zero for fixed ones by the ParticleSet contract)."""
    kernels.impose_rigid_centres(
        coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset, particles.velocity,
        particles.angular_velocity, GHOST, velocity, coverage._cell_scratch, coverage._vector_scratch,
    )
    return velocity


def impose_rigid_face_velocity(coverage: Coverage, particles: ParticleSet, face_velocity: np.ndarray) -> np.ndarray:
    """Step 8 on the face-normal velocities (2, nx+1, ny+1) [m/s], in place **[choice]**:
    α_f = ½(α_L + α_R), û_f ← (1 − α_f) û_f + α_f U_k(x_f)·n_f (general form with several discs in the
    module docstring). Boundary faces of non-periodic axes are left unchanged."""
    g = coverage.grid
    kernels.impose_rigid_faces(
        coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset, particles.velocity,
        particles.angular_velocity, g.nx, g.ny, coverage.periodic[0], coverage.periodic[1], face_velocity,
        coverage._cell_scratch, coverage._face_scratch,
    )
    return face_velocity


def rigid_momentum_exchange(coverage: Coverage, particles: ParticleSet, velocity: np.ndarray,
                            density: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Momentum that the rigid-motion step removes from the grid in each particle's cells (docs/method.md §8a).

    P_k = Σ_c w_kc ΔV (u_c − U_k(x_c)) [kg·m/s per m], L_k = Σ_c r_kc × w_kc ΔV (u_c − U_k(x_c))
    [kg·m²/s per m], with the velocity *before* imposition.

    Parameters
    ----------
    velocity : padded cell velocity (2, nx+2G, ny+2G) before :func:`impose_rigid_motion`.
    density : padded mixture density, or None.
        Given: w_kc = (α_c/s_c) α_kc ρ_c — exactly what :func:`impose_rigid_motion` removes
        (Σ_c ρ_c ΔV Δu_c over a disc's cells is −P_k when discs do not share cells).
        None: w_kc = α_kc σ_k — the weight eq. (15) attributes to the particle.

    Returns
    -------
    momentum : (n, 2); angular_momentum : (n,)
    """
    g = coverage.grid
    n = coverage.count
    momentum = np.empty((n, 2))
    angular = np.empty(n)
    use_mixture = density is not None
    density_array = density if use_mixture else _NO_DENSITY
    kernels.momentum_exchange(
        coverage.offsets, coverage.cell_index, coverage.fraction, coverage.offset, particles.velocity,
        particles.angular_velocity, GHOST, velocity, density_array, use_mixture, particles.density,
        g.cell_volume, coverage._cell_scratch, momentum, angular,
    )
    return momentum, angular


def submerged_weight(particles: ParticleSet, fluid_density: float, gravity) -> np.ndarray:
    """(σ_k − ρ_f) π d_k²/4 g [N/m] per particle, shape (n, 2) (eq. 13, gravity in the particle equation)."""
    g = np.asarray(gravity, dtype=np.float64).reshape(2)
    return ((particles.density - fluid_density) * particles.area)[:, None] * g[None, :]


def mixture_momentum(coverage: Coverage, particles: ParticleSet, velocity: np.ndarray, fluid_density: float) -> np.ndarray:
    """Linear momentum of fluid and particles together [N s/m], per metre of span, shape (2,):

        P = ρ_f Σ_c (u_c − α_c R_c) ΔV + Σ_k σ_k V_k v_k,

    u the padded centre velocity (2, nx+2G, ny+2G) [m/s], α_c R_c the body part of the grid velocity (the rigid
    motion of the covering discs, :func:`impose_rigid_motion` on a zero field), so the first sum is the fluid parts'
    momentum and the second the discs'. Under external forces F_ext it changes at dP/dt = F_ext (a periodic mean
    pressure drop gives G × domain area; the submerged weights Σ (σ_k − ρ_f) V_k g) — the check of
    tests/test_moving_body_consistency.py. The coverage must be that of the particles' positions."""
    grid = coverage.grid
    rigid = np.zeros_like(velocity)
    impose_rigid_motion(coverage, particles, rigid)
    fluid = grid.interior(velocity) - grid.interior(rigid)
    return (fluid_density * grid.cell_volume * fluid.sum(axis=(1, 2))
            + (particles.mass[:, None] * particles.velocity).sum(axis=0))
