"""DEM contacts and rigid-body motion of the discs without fluid (Cundall & Strack 1979; docs/method.md §3 step 6, §6).

Force laws (per metre of span; a contact between particle i and its partner j, or a wall)
------------------------------------------------------------------------------------------
Geometry. n is the unit normal from the centre of i towards the partner (for a wall: minus the
wall's inward normal), t = ẑ × n = (−n_y, n_x). Overlap δ = R_i + R_j − |X_j − X_i| (minimum
image on periodic axes), or δ = R_i − ℓ for a wall at distance ℓ from the centre. R is the contact radius: the
disc radius plus the asperity height h (``ContactParameters.asperity_height``, default 0; roughness that carries
the load, not the flow). The contact point is c = X_i + (R_i − δ/2) n, the lever arms are R_i − δ/2 and
R_j − δ/2 (both forces act at the same point, so angular momentum is conserved exactly).

Normal force (compressive positive), applied as −f_n n on i and +f_n n on j::

    f_n = k_n δ + η_n δ̇,   δ̇ = (v_i − v_j)·n,   η_n = 2ζ √(m_eff k_n),   ζ = −ln e / √(π² + ln² e)

with m_eff = m_i m_j /(m_i + m_j), or m_eff = m_i for a fixed partner or a wall.

Tangential force, applied as +f_t t on i and −f_t t on j, torque (R − δ/2) f_t on *both*::

    s = (v_j − v_i)·t − ω_j (R_j − δ/2) − ω_i (R_i − δ/2)        (slip of j's contact point past i's)
    ξ ← ξ + s Δt_s                                               (incremental spring history)
    f_t = k_t ξ + η_t s,   k_t = (k_t/k_n) k_n,   η_t = η_n √(k_t/k_n) if tangential_damping else 0
    Coulomb: if |f_t| > μ_c max(f_n, 0):  f_t = ±μ_c max(f_n, 0)  and  ξ = f_t / k_t  (k_t|ξ| = μ_c f_n)

In 2D the tangent plane is one line, so ξ is stored as a scalar along t: the component follows the
rotation of the contact frame exactly ("rotate onto the current tangent plane" is implicit).
ξ is reset to 0 whenever the contact opens.

Which rule ends a contact (``ContactParameters.contact_end``, docs/method.md §6) — choices
--------------------------------------------------------------------------------
* ``ContactEnd.OVERLAP``: a contact is active while δ > 0 and ends when δ returns to 0.
  The linear law above holds over the *whole* contact, **including its last phase, where the
  dashpot makes f_n slightly tensile** (f_n < 0 is possible only while kδ < η|δ̇|, i.e. during
  unloading). This is the classical model whose restitution is exactly the parameter e,
  e = exp(−πζ/√(1−ζ²)), with duration t_c = π/(ω₀√(1−ζ²)), ω₀ = √(k_n/m_eff)
  (docs/method.md §9.6, the zero-overlap columns). The friction limit is μ_c max(f_n, 0), so no tangential
  force acts during the tensile phase.
* ``ContactEnd.FORCE`` (default, docs/method.md §6 ``force``): no attraction ever. The contact ends the first time f_n = k_nδ + η_nδ̇
  returns to 0 while δ > 0 (on unloading); the pair is then marked *separated*: no force, ξ reset,
  not reported as active. A separated pair re-engages (f_n = k_nδ + η_nδ̇ > 0) only when the
  particles approach again (δ̇ > 0) while still overlapping, or as a new contact once δ has gone
  back to ≤ 0 and becomes positive again. (Re-engaging only after δ ≤ 0 would let a disc whose
  support force vanished for an instant sink through its support without resistance.) In a
  binary collision this gives the zero-force columns of docs/method.md §9.6 (e = 0.450975 for
  ζ = 0.3, …): the measured restitution is larger than the nominal e.

Integrator (sub-cycling, docs/method.md §6)
---------------------------------
One call of :func:`advance` advances the mobile particles over one fluid step Δt in N sub-steps
of Δt_s = Δt/N, N = ``ContactParameters.substeps`` or the smallest N with
Δt_s ≤ t_c,min/``substeps_per_contact`` (default 50), t_c,min the duration of the lightest
possible pair (lightest two mobile masses, or the lightest mobile mass when only one moves).
External force and torque (fluid force + submerged weight, supplied by the caller) are frozen over
the fluid step. Scheme: velocity Verlet (kick–drift–kick), which conserves linear and angular
momentum to round-off (all contact forces are pairwise equal and opposite and act at one point);
the dashpots use the predicted end-of-sub-step velocity v^{n+½} + (Δt_s/2)aⁿ; ξ is incremented
with the mid-step slip; θ += Δt_s ω^{n+½}. **[choice] Contact events inside a sub-step:** the
force jumps by η_n δ̇ when a contact starts (and, under OVERLAP, when it ends); a fixed-step
trapezoid would make the restitution depend on where the event falls within the sub-step
(an O(Δt_s) impulse error of up to ±η_n v Δt_s/2; estimated, not measured: up to ~20 % in e at
t_c/20 for e = 0.3). The closing half-kick of a sub-step in which a
contact starts (ends) therefore uses the exact dashpot impulse η_n Δδ plus the spring impulse of a
linear δ(t) over the time in contact, τ found by linear interpolation of δ. This keeps the scheme
second order through the events and keeps the conservation properties. Measured restitution
error (OVERLAP, impact speeds 0.1–1 m/s, three entry phases): e = 0.9 / 0.5 / 0.3 → −0.1 / −0.8 /
−1.9 % at Δt_s = t_c/20 and −0.02 / −0.14 / −0.29 % at t_c/50 (second order); hence the default
``substeps_per_contact = 50`` (the study service accepts ≥ 20, docs/method.md §6). **Free flight:** a fluid step with no
candidate pair at its start in which no mobile particle can move half the skin (|v| Δt + |a| Δt²/2, a the frozen
external acceleration) cannot form a contact and is taken as one kick–drift–kick step of Δt — what its N sub-steps
compute in exact arithmetic (round-off only; the report then gives 1 sub-step of Δt).

Fixed particles never move (v = ω = 0) but receive their contact forces (reported). Pairs of two
fixed particles are not evaluated. Walls are the non-periodic sides of the domain (every
non-periodic :class:`~mics_core.boundary.BoundaryKind` is a contact plane); a no-slip wall with a
``wall_velocity`` moves tangentially. On periodic axes contacts use the minimum image and mobile
centres are wrapped into the domain.

Contact search: cell lists with a Verlet skin (candidates with gap < skin, rebuilt inside the
kernel whenever twice the largest displacement since the last build exceeds the skin); the history
is carried across rebuilds, sub-steps and fluid steps in a :class:`ContactState` keyed by pair.

Default parameters (:class:`~mics_core.parameters.ContactParameters`): k_n = 1e6 N/m per m of
span, e = 0.3 (ζ = 0.3579), μ_c = 0.5, k_t/k_n = 2/7, tangential dashpot on. For a 10 mm disc of
s = 2.5 (m = 0.19635 kg/m): disc–disc pair (m_eff = m/2) t_c = 1.054e-3 s → Δt_s ≤ t_c/50 = 2.11e-5 s
(10 sub-steps per fluid step of 2e-4 s); disc–wall or disc–fixed disc (m_eff = m) t_c = 1.491e-3 s
(7 sub-steps per 2e-4 s when only one disc moves, as in the incipient-motion case). With the
study service's minimum of t_c/20 (docs/method.md §6) it would be 4 and 3.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .boundary import BoundaryConditions, BoundaryKind
from .grid import Grid, minimum_image
from .kernels import contact_kernels as ck
from .parameters import ContactEnd, ContactParameters
from .state import ParticleSet, same_values

WALL_X_LOW = -1
"""Partner id of the wall at x = x0 (the partner id of wall w = 2·axis + high is −1 − w)."""
WALL_X_HIGH = -2
WALL_Y_LOW = -3
"""Partner id of the floor (y = y0)."""
WALL_Y_HIGH = -4

ACTIVE = ck.ACTIVE
SEPARATED = ck.SEPARATED


def wall_id(axis: int, high: bool) -> int:
    """Partner id (negative) of the wall on the ``high`` / low side of ``axis``."""
    return -1 - (2 * axis + int(high))


def damping_ratio(restitution: float) -> float:
    """ζ = −ln e / √(π² + ln² e) for the restitution coefficient e ∈ (0, 1]."""
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution must lie in (0, 1], got {restitution}")
    le = math.log(restitution)
    return -le / math.sqrt(math.pi**2 + le**2)


def contact_duration(normal_stiffness: float, effective_mass: float, restitution: float) -> float:
    """t_c = π / √(k_n/m_eff − (η_n/2m_eff)²) [s] of the OVERLAP rule."""
    zeta = damping_ratio(restitution)
    omega0 = math.sqrt(normal_stiffness / effective_mass)
    return math.pi / (omega0 * math.sqrt(1.0 - zeta**2))


@dataclass
class ContactState:
    """Contact history between calls of :func:`advance`, keyed by pair (sorted by key).

    Attributes
    ----------
    first : ndarray (k,) of int64
        Particle index i.
    second : ndarray (k,) of int64
        Partner: particle index j > i, or −1 − w for wall w = 2·axis + high.
    tangential_displacement : ndarray (k,)
        ξ [m], the tangential spring history along t = ẑ × n.
    status : ndarray (k,) of int64
        1 = active, 2 = separated by the FORCE rule while still overlapping.
    """

    first: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    second: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tangential_displacement: np.ndarray = field(default_factory=lambda: np.zeros(0))
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @classmethod
    def empty(cls) -> "ContactState":
        return cls()

    def __len__(self) -> int:
        return int(self.first.shape[0])

    def copy(self) -> "ContactState":
        return ContactState(self.first.copy(), self.second.copy(), self.tangential_displacement.copy(), self.status.copy())


@dataclass(frozen=True)
class ContactList:
    """Contacts at the end of a fluid step (active and FORCE-separated pairs), one row each.

    Attributes
    ----------
    first, second : ndarray of int64
        i and its partner (j ≥ 0 particle, < 0 wall; see :func:`wall_id`).
    status : ndarray of int64
        1 active, 2 separated (FORCE rule; its forces are 0).
    normal_force : ndarray
        f_n [N/m], compressive positive (on i along −n); negative only in the tensile end phase of
        the OVERLAP rule.
    tangential_force : ndarray
        f_t [N/m] on i along t = ẑ × n.
    normal : ndarray (k, 2)
        Unit normal from i towards the partner.
    point : ndarray (k, 2)
        Contact point c = X_i + (R_i − δ/2) n [m] (may lie outside the domain near a periodic end).
    overlap : ndarray
        δ [m].
    """

    first: np.ndarray
    second: np.ndarray
    status: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    overlap: np.ndarray

    def __len__(self) -> int:
        return int(self.first.shape[0])

    @property
    def active(self) -> np.ndarray:
        """Mask of the active contacts."""
        return self.status == ACTIVE

    def force_on_first(self) -> np.ndarray:
        """Contact force vector on i of every row, −f_n n + f_t t [N/m], shape (k, 2)."""
        t = np.stack([-self.normal[:, 1], self.normal[:, 0]], axis=1)
        return -self.normal_force[:, None] * self.normal + self.tangential_force[:, None] * t

    def _row(self, i: int, j: int) -> int | None:
        """The first row of the active contact between i and j, or None (a per-step look-up on a short list: plain
        Python on the list's values instead of four array operations)."""
        a, b = (i, j) if (j < 0 or i < j) else (j, i)
        for row, (first, second, status) in enumerate(zip(self.first.tolist(), self.second.tolist(),
                                                          self.status.tolist())):
            if first == a and second == b and status == ACTIVE:
                return row
        return None

    def partners(self, i: int) -> list[int]:
        """Partners (particle ids, or negative wall ids) in active contact with particle i."""
        act = self.active
        out = [int(j) for j in self.second[(self.first == i) & act]]
        out += [int(j) for j in self.first[(self.second == i) & act]]
        return sorted(out)

    def touching(self, i: int, others=None) -> bool:
        """True if particle i is in active contact with any of ``others`` (default: anything)."""
        p = self.partners(i)
        if others is None:
            return bool(p)
        others = set(int(o) for o in np.atleast_1d(others))
        return any(j in others for j in p)

    def normal_force_between(self, i: int, j: int) -> float:
        """f_n [N/m] between i and j (j < 0: a wall); 0 if they are not in active contact."""
        row = self._row(i, j)
        return 0.0 if row is None else float(self.normal_force[row])

    def normal_force_with(self, i: int, partners: np.ndarray) -> float:
        """Σ f_n [N/m] over the active contacts of particle i with the particles selected by the boolean
        mask ``partners`` (one entry per particle; walls never count); 0 if there is none."""
        first, second, active = self.first.tolist(), self.second.tolist(), (self.status == ACTIVE).tolist()
        total = 0.0
        # the rows where i is first, then those where it is second, each group summed as one array in row order;
        # a partner is a particle (walls have negative ids and are always ``second``)
        for mine, other in ((first, second), (second, first)):
            rows = [row for row, (me, you, on) in enumerate(zip(mine, other, active))
                    if on and me == i and you >= 0 and partners[you]]
            if rows:
                total += float(self.normal_force[rows].sum())
        return total

    def tangential_force_between(self, i: int, j: int) -> float:
        """Tangential force [N/m] on i along ẑ × n(i → j) (the same number seen from either side);
        0 if not in active contact."""
        row = self._row(i, j)
        return 0.0 if row is None else float(self.tangential_force[row])


@dataclass(frozen=True)
class ContactReport:
    """What one call of :func:`advance` did.

    Attributes
    ----------
    substeps : int
        Number of contact sub-steps taken: N, or 1 in a free-flight step (no candidate pair, and no particle can move
        half the skin within Δt; see the module docstring).
    substep : float
        Δt_s = Δt / substeps [s].
    contact_duration : float
        t_c of the lightest possible pair [s] (OVERLAP rule), used to choose N.
    active_contacts : int
        Active contacts at the end of the step.
    max_overlap_ratio : float
        Largest δ/d over all sub-steps (d: the smaller contact diameter of the pair, 2(a + h) with asperities of
        height h; the disc's against a wall).
    contact_force : ndarray (n, 2)
        Total contact force on each particle averaged over the fluid step (impulse / Δt) [N/m];
        fixed particles included.
    contact_torque : ndarray (n,)
        Same for the torque about each centre [N·m/m = N].
    contacts : ContactList
        Per-contact forces at the end of the step.
    rebuilds : int
        Candidate-list rebuilds inside the step.
    """

    substeps: int
    substep: float
    contact_duration: float
    active_contacts: int
    max_overlap_ratio: float
    contact_force: np.ndarray
    contact_torque: np.ndarray
    contacts: ContactList
    rebuilds: int


@dataclass(frozen=True)
class _Walls:
    on: np.ndarray
    axis: np.ndarray
    coord: np.ndarray
    sign: np.ndarray
    velocity: np.ndarray


def contact_walls(grid: Grid, boundaries: BoundaryConditions) -> _Walls:
    """The DEM contact planes: every non-periodic side (4 slots indexed by w = 2·axis + high)."""
    on = np.zeros(4, dtype=np.bool_)
    axis = np.array([0, 0, 1, 1], dtype=np.int64)
    coord = np.zeros(4)
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    velocity = np.zeros((4, 2))
    origin = (grid.origin_x, grid.origin_y)
    for a in (0, 1):
        for high in (False, True):
            w = 2 * a + int(high)
            side = boundaries.side(a, high)
            if side.kind is BoundaryKind.PERIODIC:
                continue
            on[w] = True
            coord[w] = origin[a] + (grid.length(a) if high else 0.0)
            if side.kind is BoundaryKind.NO_SLIP:
                velocity[w, 1 - a] = side.wall_velocity  # tangential: +x on horizontal, +y on vertical walls
    return _Walls(on, axis, coord, sign, velocity)


def _domain(grid: Grid, boundaries: BoundaryConditions):
    origin = np.array([grid.origin_x, grid.origin_y])
    length = np.array([grid.length_x, grid.length_y])
    periodic = np.array([boundaries.periodic(0), boundaries.periodic(1)], dtype=np.bool_)
    return origin, length, periodic


def deepest_overlap(particles: ParticleSet, movable: np.ndarray, parameters: ContactParameters, grid: Grid,
                    boundaries: BoundaryConditions) -> tuple[float, str]:
    """The deepest contact overlap δ/d of a ``movable`` particle (boolean per particle) with another particle or a
    contact plane, and what it is between (``"discs 3 and 6"``, ``"disc 6 and the wall y = 0 m"``); (0, "") when
    nothing overlaps. δ and d as :class:`ContactReport` measures them (contact radii, minimum image on periodic axes;
    d the smaller contact diameter of the pair, the disc's for a wall). Pairs of two immovable particles are not
    contacts of the DEM and are not looked at. The pairs come from the DEM's cell-list search with no skin (linear in
    the number of particles)."""
    if particles.count == 0:
        return 0.0, ""
    radius = np.ascontiguousarray(particles.radius + parameters.asperity_height, dtype=np.float64)
    walls = contact_walls(grid, boundaries)
    origin, length, periodic = _domain(grid, boundaries)
    position = particles.position.copy()
    immovable = np.ascontiguousarray(~np.asarray(movable, dtype=np.bool_))
    ck.wrap_positions(position, immovable, origin, length, periodic)
    first, second, _ = ck.build_candidates(position, radius, immovable, walls.on, walls.axis, walls.coord, walls.sign,
                                           origin, length, periodic, 0.0)
    worst, between = 0.0, ""
    for i, j in zip(first.tolist(), second.tolist()):
        if j >= 0:
            dx, dy = (minimum_image(position[j, a] - position[i, a], length[a] if periodic[a] else None) for a in (0, 1))
            ratio = (radius[i] + radius[j] - math.hypot(dx, dy)) / (2.0 * min(radius[i], radius[j]))
            where = f"discs {min(i, j)} and {max(i, j)}"
        else:
            w = -1 - j
            a = int(walls.axis[w])
            ratio = (radius[i] - (position[i, a] - walls.coord[w]) * walls.sign[w]) / (2.0 * radius[i])
            where = f"disc {i} and the wall {'xy'[a]} = {walls.coord[w]:g} m"
        if ratio > worst:
            worst, between = float(ratio), where
    return worst, between


def lightest_pair_mass(particles: ParticleSet) -> float:
    """Smallest m_eff of any pair a mobile particle can form [kg/m] (inf if none moves)."""
    m = np.sort(particles.mass[particles.mobile])
    if m.size == 0:
        return math.inf
    if m.size == 1:
        return float(m[0])
    return float(m[0] * m[1] / (m[0] + m[1]))


def substep_count(particles: ParticleSet, time_step: float, parameters: ContactParameters) -> tuple[int, float]:
    """(N, t_c,min): number of sub-steps for one fluid step and the contact duration behind it."""
    meff = lightest_pair_mass(particles)
    tc = math.inf if not math.isfinite(meff) else contact_duration(parameters.normal_stiffness, meff, parameters.restitution)
    if parameters.substeps is not None:
        if parameters.substeps < 1:
            raise ValueError(f"substeps must be ≥ 1, got {parameters.substeps}")
        return int(parameters.substeps), tc
    if not math.isfinite(tc):
        return 1, tc
    return max(1, math.ceil(time_step * parameters.substeps_per_contact / tc - 1e-9)), tc


def default_skin(particles: ParticleSet) -> float:
    """Verlet skin of the candidate search [m]: 0.1 × the largest diameter."""
    return 0.1 * float(np.max(particles.diameter)) if particles.count else 0.0


def find_candidates(particles: ParticleSet, grid: Grid, boundaries: BoundaryConditions, skin: float,
                    brute_force: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Candidate contact pairs (first, second) with gap < ``skin`` [m], sorted by key.

    Cell lists by default; ``brute_force=True`` checks all pairs (reference for tests).
    """
    walls = contact_walls(grid, boundaries)
    origin, length, periodic = _domain(grid, boundaries)
    pos = particles.position.copy()
    ck.wrap_positions(pos, particles.fixed, origin, length, periodic)
    fn = ck.brute_force_candidates if brute_force else ck.build_candidates
    first, second, _ = fn(pos, particles.radius, particles.fixed, walls.on, walls.axis, walls.coord, walls.sign,
                          origin, length, periodic, float(skin))
    return first, second


class ContactPlan:
    """What :func:`advance` derives from the particles' sizes, densities and fixed flags, Δt, the contact parameters,
    the grid and the boundaries (sub-step count, contact planes, domain, skin, stiffnesses, m, I, R), checked once and
    kept while :meth:`matches` holds (the constrained coupling calls :func:`advance_planned_deferred` once per
    body-velocity iteration, with the same particles each time).

    Attributes (besides the arguments it keeps for :meth:`matches`)
    ----------
    substeps : int — DEM sub-steps N per fluid step; substep : float — Δt/N [s]; contact_duration : float — the
        shortest contact duration t_c behind N [s] (:func:`substep_count`).
    walls, origin, length, periodic : the contact planes and the domain; skin : float — candidate-search skin [m].
    normal_stiffness : float — k_n [N/m per m]; stiffness_ratio : float — k_t/k_n [1]; tangential_damping_factor :
        float — η_t/η_n, √(k_t/k_n) with tangential damping, else 0 [1]; damping_ratio : float — of the normal
        dashpot, from the restitution [1]; friction : float — Coulomb μ [1]; force_rule : bool — ContactEnd.FORCE.
    radius, mass, inertia : contact radii (asperity included) [m], m [kg/m] and I [kg·m] per particle;
    all_fixed : bool — every particle fixed (:func:`advance_all_fixed` applies).
    """

    def __init__(self, particles: ParticleSet, time_step: float, parameters: ContactParameters, grid: Grid,
                 boundaries: BoundaryConditions) -> None:
        n = particles.count
        if not time_step > 0.0:
            raise ValueError(f"time_step must be positive, got {time_step}")
        self.time_step = time_step
        self.parameters = parameters
        self.grid = grid
        self.boundaries = boundaries
        self.diameter = particles.diameter.copy()
        self.density = particles.density.copy()
        self.fixed = np.ascontiguousarray(particles.fixed, dtype=np.bool_).copy()
        self.substeps, self.contact_duration = substep_count(particles, time_step, parameters)
        self.substep = time_step / self.substeps
        self.walls = contact_walls(grid, boundaries)
        self.origin, self.length, self.periodic = _domain(grid, boundaries)
        self.skin = float(default_skin(particles))
        if n:
            reach = 2.0 * (float(np.max(particles.diameter)) + self.skin)
            for a in (0, 1):
                if self.periodic[a] and self.length[a] <= reach:
                    raise ValueError(
                        f"periodic length along {'xy'[a]} ({self.length[a]} m) must exceed 2 (d_max + skin) = "
                        f"{reach} m for minimum-image contacts"
                    )
        self.normal_stiffness = float(parameters.normal_stiffness)
        self.stiffness_ratio = float(parameters.tangential_stiffness_ratio)
        self.tangential_damping_factor = math.sqrt(self.stiffness_ratio) if parameters.tangential_damping else 0.0
        self.friction = float(parameters.friction)
        self.force_rule = parameters.contact_end is ContactEnd.FORCE
        self.damping_ratio = damping_ratio(parameters.restitution)
        self.radius = particles.radius + parameters.asperity_height  # contact radii (+ 0.0 leaves them bit for bit)
        self.mass = particles.mass
        self.inertia = particles.inertia
        self.all_fixed = _every_particle_fixed(particles)

    def matches(self, particles: ParticleSet, time_step: float, parameters: ContactParameters, grid: Grid,
                boundaries: BoundaryConditions) -> bool:
        """Whether this plan is that of these arguments."""
        return (time_step == self.time_step
                and (parameters is self.parameters or parameters == self.parameters)
                and (grid is self.grid or grid == self.grid)
                and (boundaries is self.boundaries or boundaries == self.boundaries)
                and same_values(particles.diameter, self.diameter)
                and same_values(particles.density, self.density)
                and same_values(particles.fixed, self.fixed))


def advance(particles: ParticleSet, contact_state: ContactState, external_force: np.ndarray,
            external_torque: np.ndarray, time_step: float, parameters: ContactParameters, grid: Grid,
            boundaries: BoundaryConditions) -> ContactReport:
    """Advance the mobile particles over one fluid step with sub-cycled DEM contacts.

    Parameters
    ----------
    particles : ParticleSet
        Updated in place (position, velocity, angle, angular_velocity); fixed particles keep v = ω = 0.
    contact_state : ContactState
        Contact history; updated in place.
    external_force : ndarray (n, 2)
        Frozen non-contact force on each particle [N/m] (fluid force + submerged weight).
    external_torque : ndarray (n,)
        Frozen non-contact torque about each centre [N].
    time_step : float
        Fluid step Δt [s].
    parameters : ContactParameters
    grid : Grid
        Domain extent (walls and periodic lengths).
    boundaries : BoundaryConditions
        Non-periodic sides are contact planes; periodic axes use the minimum image.

    Returns
    -------
    ContactReport
    """
    return advance_planned(particles, contact_state, external_force, external_torque,
                           ContactPlan(particles, time_step, parameters, grid, boundaries))


def advance_planned(particles: ParticleSet, contact_state: ContactState, external_force: np.ndarray,
                    external_torque: np.ndarray, plan: ContactPlan) -> ContactReport:
    """:func:`advance` with its ``plan`` (:class:`ContactPlan`, which must match the particles and settings)."""
    return advance_planned_deferred(particles, contact_state, external_force, external_torque, plan)()


def advance_planned_deferred(particles: ParticleSet, contact_state: ContactState, external_force: np.ndarray,
                             external_torque: np.ndarray, plan: ContactPlan) -> Callable[[], ContactReport]:
    """:func:`advance_planned` without building its :class:`ContactReport`: returns the function that builds it.

    The particles and ``contact_state`` are advanced here; the report (the contact list and the impulses of this
    call) is built only when asked for — an iteration that advances many candidates reports only the one it keeps.
    """
    n = particles.count
    time_step = plan.time_step
    fext = np.ascontiguousarray(external_force, dtype=np.float64).reshape(n, 2)
    text = np.ascontiguousarray(external_torque, dtype=np.float64).reshape(n)
    for name in ("position", "velocity", "angle", "angular_velocity"):
        arr = getattr(particles, name)
        if arr.dtype != np.float64 or not arr.flags.c_contiguous:
            setattr(particles, name, np.ascontiguousarray(arr, dtype=np.float64))
    if plan.all_fixed:
        fixed_report = advance_all_fixed(particles, contact_state, time_step, plan.contact_duration)
        return lambda: fixed_report
    walls = plan.walls
    stiffness = plan.normal_stiffness
    out = ck.advance_contacts(
        particles.position, particles.velocity, particles.angle, particles.angular_velocity,
        plan.radius, plan.mass, plan.inertia, plan.fixed,
        fext, text, walls.on, walls.axis, walls.coord, walls.sign, walls.velocity,
        plan.origin, plan.length, plan.periodic,
        stiffness, plan.damping_ratio, plan.stiffness_ratio * stiffness, plan.friction, plan.tangential_damping_factor,
        plan.force_rule, plan.substeps, plan.substep, plan.skin,
        contact_state.first, contact_state.second, contact_state.tangential_displacement, contact_state.status,
    )
    (h_first, h_second, h_xi, h_status, c_fn, c_ft, c_nx, c_ny, c_delta, c_arm, impulse, ang_impulse,
     max_ratio, rebuilds, taken) = out
    contact_state.first, contact_state.second = h_first, h_second
    contact_state.tangential_displacement, contact_state.status = h_xi, h_status
    position = particles.position.copy()  # the positions the contact points are reported at

    def report() -> ContactReport:
        normal = np.empty((c_nx.shape[0], 2))
        normal[:, 0] = c_nx
        normal[:, 1] = c_ny
        point = position[h_first] + c_arm[:, None] * normal
        contacts = ContactList(h_first.copy(), h_second.copy(), h_status.copy(), c_fn, c_ft, normal, point, c_delta)
        return ContactReport(
            substeps=int(taken),
            substep=time_step / int(taken),
            contact_duration=plan.contact_duration,
            active_contacts=int(np.count_nonzero(h_status == ACTIVE)),
            max_overlap_ratio=float(max_ratio),
            contact_force=impulse / time_step,
            contact_torque=ang_impulse / time_step,
            contacts=contacts,
            rebuilds=int(rebuilds),
        )

    return report


def _every_particle_fixed(particles: ParticleSet) -> bool:
    return bool(particles.count) and bool(particles.fixed.all())


def advance_all_fixed(particles: ParticleSet, contact_state: ContactState, time_step: float,
                      tc: float) -> ContactReport:
    """:func:`advance` when every particle is fixed, without the kernel and with its result: the candidate search
    skips fixed–fixed pairs and fixed particles' walls, so no contact exists, nothing moves (v = ω = 0), the history
    is emptied and the impulses are zero — the kernel's free flight, reported as one sub-step of Δt. Saves the kernel
    call in a held phase (every particle fixed).

    ``time_step``: Δt [s]; ``tc``: the contact duration :func:`advance` reports (a caller that has it from an earlier
    :func:`advance` of the same particles and parameters may call this directly).
    """
    n = particles.count
    particles.velocity[...] = 0.0
    particles.angular_velocity[...] = 0.0
    empty_index = np.zeros(0, dtype=np.int64)
    contact_state.first, contact_state.second = empty_index, empty_index.copy()
    contact_state.tangential_displacement, contact_state.status = np.zeros(0), empty_index.copy()
    contacts = ContactList(empty_index.copy(), empty_index.copy(), empty_index.copy(), np.zeros(0), np.zeros(0),
                           np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    return ContactReport(
        substeps=1,
        substep=float(time_step),
        contact_duration=tc,
        active_contacts=0,
        max_overlap_ratio=0.0,
        contact_force=np.zeros((n, 2)),
        contact_torque=np.zeros(n),
        contacts=contacts,
        rebuilds=0,
    )
