"""Pushes: an instantaneous change of the mass's velocity at a vertical leg orientation (VLO).

A `Push(time, dx, dy)` acts at the first VLO (single support, the mass passing over the stance
foot) at or after `time`: dx and dy (m/s) are added to the velocity there, the position, feet
and contacts stay. It is an impulse, so the energy changes with it: after the push the system
energy is E + dKE, dKE = m/2 ((dx_0 + dx)^2 + (dy_0 + dy)^2 - dx_0^2 - dy_0^2). Pushes that
fall on the same VLO act together (their changes add up). A push whose VLO never comes (it is
timed after the end of the run, or the run ends first, or no VLO follows) is reported as not
applied (`AppliedPush.applied` False), not an error. A push that leaves dx <= 0 ends the run
there with status "reversed".

`apply_push` is the one place a push changes a state: `simulate(..., pushes=...)` and the
push experiments of `walker_core.robustness` both use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from .limits import MAX_DURATION
from .params import check_range

MAX_PUSHES = 20  # pushes per run
MAX_PUSH_SPEED = 10.0  # m/s, the largest |dx| and |dy| of one push


@dataclass(frozen=True, slots=True)
class Push:
    """A push at the first VLO at or after `time` (s, >= 0): dx, dy (m/s) are added to the
    velocity of the mass there (|dx|, |dy| <= `MAX_PUSH_SPEED`)."""

    time: float = 0.0
    dx: float = 0.0
    dy: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", check_range("push.time", self.time, 0.0,
                                                     MAX_DURATION, "s"))  # fmt: skip
        for name in ("dx", "dy"):
            value = check_range(f"push.{name}", getattr(self, name), -MAX_PUSH_SPEED,
                                MAX_PUSH_SPEED, "m/s")  # fmt: skip
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True, slots=True)
class AppliedPush:
    """What became of one requested push.

    applied: whether it acted; t (s), x (m): the time and position of the VLO it acted at
    (NaN if not applied); stance_leg: 1 or 2 (0 if not applied); dx_before, dy_before (m/s):
    the velocity just before it; energy_before, energy_after (J): the system energy just before
    and after it (after = before + the kinetic energy change); reason: why it did not act ("" if
    it did)."""

    push: Push
    applied: bool
    t: float = math.nan
    x: float = math.nan
    stance_leg: int = 0
    dx_before: float = math.nan
    dy_before: float = math.nan
    energy_before: float = math.nan
    energy_after: float = math.nan
    reason: str = ""

    @property
    def energy_change(self) -> float:
        """J, energy_after - energy_before (NaN if not applied)."""
        return self.energy_after - self.energy_before

    def label(self) -> str:
        """A short description for figures: "push +0.30 m/s forward" (and up / down)."""
        parts = []
        if self.push.dx != 0.0:
            parts.append(f"{self.push.dx:+.2f} m/s {'forward' if self.push.dx > 0 else 'backward'}")
        if self.push.dy != 0.0:
            parts.append(f"{self.push.dy:+.2f} m/s {'up' if self.push.dy > 0 else 'down'}")
        return "push " + (", ".join(parts) if parts else "0 m/s")

    def to_dict(self) -> dict:
        out = {"time": self.push.time, "dx": self.push.dx, "dy": self.push.dy}
        for name in ("applied", "t", "x", "stance_leg", "dx_before", "dy_before",
                     "energy_before", "energy_after", "reason"):  # fmt: skip
            value = getattr(self, name)
            out[name] = None if isinstance(value, float) and not math.isfinite(value) else value
        return out


def as_pushes(pushes: object) -> tuple[Push, ...]:
    """`pushes` (a sequence of `Push` or {"time", "dx", "dy"} dicts) validated, in the given
    order; ValueError naming the field (pushes[i].dx, ...) and its range."""
    if pushes is None:
        return ()
    if isinstance(pushes, Push | Mapping | str | bytes) or not isinstance(pushes, Sequence):
        raise ValueError(
            "pushes must be a list of Push (or {time, dx, dy} dicts), got "
            f"{type(pushes).__name__}"
        )
    if len(pushes) > MAX_PUSHES:
        raise ValueError(f"pushes: at most {MAX_PUSHES} pushes per run, got {len(pushes)}")
    out = []
    for i, p in enumerate(pushes):
        if isinstance(p, Mapping):
            unknown = sorted(set(p) - {"time", "dx", "dy"})
            if unknown:
                raise ValueError(f"pushes[{i}]: unknown field {unknown[0]!r}; use time, dx, dy")
            try:
                p = Push(**p)
            except ValueError as exc:
                raise ValueError(str(exc).replace("push.", f"pushes[{i}].")) from None
        elif not isinstance(p, Push):
            raise ValueError(f"pushes[{i}] must be a Push or a dict, got {type(p).__name__}")
        out.append(p)
    return tuple(out)


def apply_push(state: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """A copy of the state [x, y, dx, dy] with the push (dx, dy) (m/s) added to its velocity."""
    pushed = np.array(state, dtype=float, copy=True)
    pushed[2] += dx
    pushed[3] += dy
    return pushed


def kinetic_energy_change(mass: float, dx0: float, dy0: float, dx: float, dy: float) -> float:
    """J, the change of the kinetic energy m/2 |v|^2 when (dx, dy) is added to (dx0, dy0)."""
    return 0.5 * mass * ((dx0 + dx) ** 2 - dx0**2 + (dy0 + dy) ** 2 - dy0**2)


__all__ = ["MAX_PUSHES", "MAX_PUSH_SPEED", "AppliedPush", "Push", "apply_push", "as_pushes",
           "kinetic_energy_change"]  # fmt: skip
