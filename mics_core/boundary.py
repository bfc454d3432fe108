"""Boundary conditions per side (docs/method.md §7) — the types.

Each of the four sides of the rectangle has one :class:`Side`. The kinds:

* ``PERIODIC``  — both sides of an axis must be periodic. A mean pressure drop ΔP [Pa] may be
  imposed along a periodic axis (docs/method.md §2: p' = p_per − G x, G = ΔP / L); it lives in
  :attr:`BoundaryConditions.pressure_drop`.
* ``NO_SLIP``   — wall; normal velocity 0, tangential velocity ``wall_velocity`` [m/s]
  (positive along +x for a horizontal wall, +y for a vertical wall): a driven lid.
* ``FREE_SLIP`` — wall; normal velocity 0, zero tangential stress.
* ``INLET``     — prescribed inflow velocity normal to the side. ``inlet_velocity`` [m/s] is the
  speed *into* the domain; for ``InletProfile.PARABOLIC`` it is the centreline (maximum) value of
  the profile u(s) = 4 U s (1 − s) with s ∈ [0, 1] along the side; tangential velocity 0.
* ``OUTFLOW``   — zero normal gradient of velocity (do-nothing), dynamic pressure 0 at the side.

Walls and inlets fix the normal face velocity and give ∂φ/∂n = 0 in the pressure equation; an
outflow side is a Dirichlet side for the pressure. All non-periodic sides are DEM contact planes.

Ghost filling for cell-centre arrays (how each kind acts in QSI stencils and the viscous
stencil, docs/method.md §7) is implemented in :mod:`mics_core.ghosts`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum

from .parameters import require_enums


class BoundaryKind(Enum):
    """What a side of the domain is."""

    PERIODIC = "periodic"
    NO_SLIP = "no_slip"
    FREE_SLIP = "free_slip"
    INLET = "inlet"
    OUTFLOW = "outflow"

    @property
    def is_wall(self) -> bool:
        """True for impermeable walls (no-slip or free-slip)."""
        return self in (BoundaryKind.NO_SLIP, BoundaryKind.FREE_SLIP)

    @property
    def fixes_normal_velocity(self) -> bool:
        """True where the normal face velocity is prescribed (walls and inlets): ∂φ/∂n = 0."""
        return self in (BoundaryKind.NO_SLIP, BoundaryKind.FREE_SLIP, BoundaryKind.INLET)


class Edge(Enum):
    """Which side of the rectangle: the low or high end of the x or y axis."""

    X_LOW = "x_low"
    X_HIGH = "x_high"
    Y_LOW = "y_low"
    Y_HIGH = "y_high"

    @property
    def axis(self) -> int:
        """0 for the x sides, 1 for the y sides."""
        return 0 if self in (Edge.X_LOW, Edge.X_HIGH) else 1

    @property
    def high(self) -> bool:
        """True at the high end of the axis."""
        return self in (Edge.X_HIGH, Edge.Y_HIGH)


class InletProfile(Enum):
    """Shape of the inflow profile along an inlet side."""

    UNIFORM = "uniform"
    PARABOLIC = "parabolic"


@dataclass(frozen=True)
class Side:
    """One side of the domain.

    Parameters
    ----------
    kind : BoundaryKind
    wall_velocity : float
        Tangential velocity of a no-slip wall [m/s] (positive along +x on a horizontal wall,
        along +y on a vertical wall).
    inlet_velocity : float
        Inflow speed into the domain [m/s] (centreline value for a parabolic profile).
    inlet_profile : InletProfile
    """

    kind: BoundaryKind
    wall_velocity: float = 0.0
    inlet_velocity: float = 0.0
    inlet_profile: InletProfile = InletProfile.UNIFORM

    def __post_init__(self) -> None:
        require_enums(self)

    @classmethod
    def periodic(cls) -> "Side":
        return cls(BoundaryKind.PERIODIC)

    @classmethod
    def no_slip(cls, wall_velocity: float = 0.0) -> "Side":
        return cls(BoundaryKind.NO_SLIP, wall_velocity=wall_velocity)

    @classmethod
    def free_slip(cls) -> "Side":
        return cls(BoundaryKind.FREE_SLIP)

    @classmethod
    def inlet(cls, velocity: float, profile: InletProfile = InletProfile.UNIFORM) -> "Side":
        return cls(BoundaryKind.INLET, inlet_velocity=velocity, inlet_profile=profile)

    @classmethod
    def outflow(cls) -> "Side":
        return cls(BoundaryKind.OUTFLOW)


@dataclass(frozen=True)
class BoundaryConditions:
    """The four sides, plus the mean pressure drop along periodic axes.

    Parameters
    ----------
    x_low, x_high, y_low, y_high : Side
        Sides at x = x0, x = x0 + L_x, y = y0 (floor), y = y0 + L_y (lid).
    pressure_drop : tuple of float
        (ΔP_x, ΔP_y) [Pa]: p(low end) − p(high end) of the dynamic pressure over one period.
        Non-zero only along a periodic axis. A positive ΔP_x drives flow towards +x.
    """

    x_low: Side
    x_high: Side
    y_low: Side
    y_high: Side
    pressure_drop: tuple[float, float] = field(default=(0.0, 0.0))

    def __post_init__(self) -> None:
        for axis in (0, 1):
            low, high = self.side(axis, high=False), self.side(axis, high=True)
            if (low.kind is BoundaryKind.PERIODIC) != (high.kind is BoundaryKind.PERIODIC):
                raise ValueError(
                    f"axis {'xy'[axis]}: periodic sides come in pairs, got {low.kind.value} and {high.kind.value}"
                )
            if self.pressure_drop[axis] != 0.0 and low.kind is not BoundaryKind.PERIODIC:
                raise ValueError(
                    f"axis {'xy'[axis]}: a pressure drop needs a periodic axis, got {low.kind.value}"
                )

    def side(self, axis: int, high: bool) -> Side:
        """The side at the low or high end of ``axis``."""
        return ((self.x_low, self.x_high), (self.y_low, self.y_high))[axis][int(high)]

    def at(self, edge: Edge) -> Side:
        """The side at ``edge``."""
        return getattr(self, edge.value)

    def with_side(self, edge: Edge, side: Side) -> "BoundaryConditions":
        """A copy with ``side`` at ``edge`` (the pressure drop kept)."""
        return replace(self, **{edge.value: side})

    def periodic(self, axis: int) -> bool:
        """True if ``axis`` is periodic."""
        return self.x_low.kind is BoundaryKind.PERIODIC if axis == 0 else self.y_low.kind is BoundaryKind.PERIODIC

    @property
    def kinds(self) -> tuple[tuple[BoundaryKind, InletProfile], ...]:
        """(kind, inlet profile) of the four sides: what the discrete operators (face coefficients, Poisson matrix,
        side codes) depend on. The boundary *data* — the pressure drop, wall and inlet speeds — may change with time
        (:mod:`mics_core.forcing`); the ghost values use them."""
        return tuple((side.kind, side.inlet_profile) for side in (self.x_low, self.x_high, self.y_low, self.y_high))

    def with_pressure_drop(self, pressure_drop_x: float, pressure_drop_y: float = 0.0) -> "BoundaryConditions":
        """A copy with another mean pressure drop [Pa]."""
        return BoundaryConditions(self.x_low, self.x_high, self.y_low, self.y_high, (pressure_drop_x, pressure_drop_y))

    @classmethod
    def periodic_channel(cls, lid: Side | None = None, pressure_drop: float = 0.0) -> "BoundaryConditions":
        """Periodic in x, no-slip floor, and ``lid`` (default no-slip) at the top."""
        return cls(Side.periodic(), Side.periodic(), Side.no_slip(), lid or Side.no_slip(), (pressure_drop, 0.0))

    @classmethod
    def fully_periodic(cls) -> "BoundaryConditions":
        return cls(Side.periodic(), Side.periodic(), Side.periodic(), Side.periodic())
