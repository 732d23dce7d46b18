"""Model parameters of the spring-mass walker (`WalkerParams`), validated on construction.

Angles are in degrees at this edge (the touchdown angle is measured from the ground); every
other quantity is in SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Allowed range of each field, as (low, high, unit, open-interval description).
PARAM_RANGES: dict[str, tuple[float, float, str, str]] = {
    "touchdown_angle": (0.0, 90.0, "deg", "0 < touchdown_angle < 90"),
    "stiffness": (0.0, math.inf, "N/m", "stiffness > 0"),
    "energy": (-math.inf, math.inf, "J", "any finite number"),
    "mass": (0.0, math.inf, "kg", "mass > 0"),
    "rest_length": (0.0, math.inf, "m", "rest_length > 0"),
    "gravity": (0.0, math.inf, "m/s^2", "gravity > 0"),
}


def check_finite(name: str, value: object) -> float:
    """Return `value` as a float, or raise ValueError naming `name` if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return value


def check_range(name: str, value: object, low: float, high: float, unit: str) -> float:
    """Finite float in [low, high], else ValueError naming the field and the range."""
    value = check_finite(name, value)
    if not low <= value <= high:
        raise ValueError(
            f"{name} = {value:g} {unit} is out of range: need {low:g} <= {name} <= {high:g}"
        )
    return value


@dataclass(frozen=True, slots=True)
class WalkerParams:
    """Parameters of the bipedal spring-mass walker.

    touchdown_angle: leg angle at touchdown, degrees measured from the ground, in (0, 90).
    stiffness: leg spring stiffness k, N/m, > 0.
    energy: total system energy E, J (kinetic + m*g*y + spring energy of compressed legs).
    mass: point mass m, kg, > 0.
    rest_length: leg rest length l0, m, > 0.
    gravity: magnitude of gravitational acceleration g, m/s^2, > 0.
    """

    touchdown_angle: float = 68.0
    stiffness: float = 10_000.0
    energy: float = 810.0
    mass: float = 80.0
    rest_length: float = 1.0
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for name, (low, high, unit, allowed) in PARAM_RANGES.items():
            value = check_finite(name, getattr(self, name))
            if not low < value < high:
                raise ValueError(f"{name} = {value:g} {unit} is out of range: need {allowed}")
            object.__setattr__(self, name, value)

    @property
    def touchdown_angle_rad(self) -> float:
        """Touchdown angle in radians."""
        return math.radians(self.touchdown_angle)

    @property
    def touchdown_height(self) -> float:
        """Height y at which a swinging leg touches down, l0*sin(alpha), m."""
        return self.rest_length * math.sin(self.touchdown_angle_rad)

    @property
    def touchdown_reach(self) -> float:
        """Horizontal distance from the mass to a newly placed foot, l0*cos(alpha), m."""
        return self.rest_length * math.cos(self.touchdown_angle_rad)

    @property
    def body_weight(self) -> float:
        """m*g, N."""
        return self.mass * self.gravity

    def as_array(self) -> np.ndarray:
        """Packed parameters for the compiled kernels: [m, l0, k, g, y_td, reach]."""
        return np.array(
            [
                self.mass,
                self.rest_length,
                self.stiffness,
                self.gravity,
                self.touchdown_height,
                self.touchdown_reach,
            ]
        )

    def replace(self, **changes: float) -> WalkerParams:
        """A copy with some fields changed (validated again)."""
        fields = {name: getattr(self, name) for name in PARAM_RANGES}
        fields.update(changes)
        return WalkerParams(**fields)
