"""Initial conditions of a run (`StartState`) and their consistency with the system energy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ground import Ground
from .params import WalkerParams, check_finite


@dataclass(frozen=True, slots=True)
class StartState:
    """Where a run starts. The forward speed dx > 0 follows from the system energy.

    x, y: position of the mass, m (y > 0). dy: vertical speed, m/s.
    foot_1, foot_2: foot position (m) of each leg on the ground, or None for a swinging leg.
    next_touchdown_leg: in flight (both feet None), the leg that touches down first (1 or 2).
    The default is the assignment's start: leg 1 in stance at x = 0, y = 0.97 m, dy = 0.
    On uneven ground a standing foot is on the ground under it (its height is the ground's at
    the foot's x); y is measured from height 0, like the ground.
    """

    x: float = 0.0
    y: float = 0.97
    dy: float = 0.0
    foot_1: float | None = 0.0
    foot_2: float | None = None
    next_touchdown_leg: int = 2

    def __post_init__(self) -> None:
        for name in ("x", "y", "dy"):
            object.__setattr__(self, name, check_finite(f"start.{name}", getattr(self, name)))
        for name in ("foot_1", "foot_2"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_finite(f"start.{name}", value))
        if self.y <= 0.0:
            raise ValueError(f"start.y = {self.y:g} m is out of range: need y > 0")
        if self.next_touchdown_leg not in (1, 2):
            raise ValueError(
                f"start.next_touchdown_leg = {self.next_touchdown_leg!r} is out of range: "
                "need 1 or 2"
            )

    @property
    def feet(self) -> tuple[float | None, float | None]:
        return (self.foot_1, self.foot_2)

    def leg_length(self, leg: int, ground: Ground | None = None) -> float | None:
        """Length (m) of leg 1 or 2 if it stands on the ground, else None."""
        foot = self.feet[leg - 1]
        if foot is None:
            return None
        foot_y = 0.0 if ground is None else ground.height_at(foot)
        return math.hypot(self.x - foot, self.y - foot_y)

    def spring_energy(self, params: WalkerParams, ground: Ground | None = None) -> float:
        total = 0.0
        for leg in (1, 2):
            length = self.leg_length(leg, ground)
            if length is not None:
                total += 0.5 * params.stiffness * (params.rest_length - length) ** 2
        return total

    def forward_speed(self, params: WalkerParams, ground: Ground | None = None) -> float:
        """dx (m/s, >= 0) that gives the system energy `params.energy`; ValueError if none does.

        On uneven `ground` the mass must be above the ground under it and the spring energy of
        a standing leg counts from its own foot's height."""
        if ground is not None and self.y <= ground.height_at(self.x):
            raise ValueError(
                f"start.y = {self.y:g} m is out of range: the ground under the mass is at "
                f"{ground.height_at(self.x):g} m; need y above it"
            )
        for leg in (1, 2):
            length = self.leg_length(leg, ground)
            if length is not None and length > params.rest_length:
                raise ValueError(
                    f"start.foot_{leg}: leg {leg} would be {length:.6g} m long, longer than its "
                    f"rest length {params.rest_length:g} m; a stance leg must be compressed "
                    f"(need |x - foot_{leg}|^2 + (y - ground height at the foot)^2 <= "
                    "rest_length^2)"
                )
        potential = params.mass * params.gravity * self.y + self.spring_energy(params, ground)
        kinetic = params.energy - potential - 0.5 * params.mass * self.dy**2
        if -1e-12 * max(1.0, abs(params.energy)) <= kinetic < 0.0:
            kinetic = 0.0  # rounding: the energy exactly balances the potential
        if kinetic < 0.0:
            need = potential + 0.5 * params.mass * self.dy**2
            raise ValueError(
                f"energy = {params.energy:.10g} J is too low for this start: the position and dy "
                f"alone hold {need:.10g} J, so need energy >= {need:.10g} J"
            )
        return math.sqrt(2.0 * kinetic / params.mass)

    def packed(
        self, params: WalkerParams, ground: Ground | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """(state [x, y, dx, dy], feet x, contact flags, index of the next touchdown leg)."""
        dx = self.forward_speed(params, ground)
        state = np.array([self.x, self.y, dx, self.dy])
        feet = np.array([0.0 if f is None else f for f in self.feet])
        contact = np.array([0 if f is None else 1 for f in self.feet], dtype=np.int64)
        if contact.sum() == 1:
            next_leg = 1 if contact[0] else 0
        else:
            next_leg = self.next_touchdown_leg - 1
        return state, feet, contact, next_leg


ASSIGNMENT_START = StartState()
