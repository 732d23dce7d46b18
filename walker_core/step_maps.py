"""Step maps as values (`StepMap`, `MapStep`, `WALKING_VLO`): what the gait analysis needs from a
model, and nothing more.

A step map takes a section state and the parameters to the next section state. The continuation
(`walker_core.continuation`) and the period-k gait tools are written against `StepMap` only, so a
new model or section (e.g. running on the flight-apex section) plugs in by defining one more
`StepMap`.

State scales: `scales(params)` gives one length or speed per state coordinate; tolerances and
finite-difference steps of the analysis are relative to them. For the walking VLO map they are
(l0, sqrt(g l0 / 9.81 m/s^2)), i.e. m and m/s on the reference walker of
`walker_core.gaits.scaled_problem` (l0 = 1 m, g = 9.81 m/s^2).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _gait_kernels as gk
from . import _running_kernels as rk
from .params import WalkerParams

STEP_RTOL = 1e-12  # integration tolerance (relative and absolute) of the analysis' steps


@dataclass(frozen=True, slots=True)
class MapStep:
    """One application of a step map: outcome ("ok" or why not, see `return_map`), the next
    state (NaN unless ok), the step's duration (s) and length (m, between stance feet, or the
    horizontal distance travelled), and the horizontal speed at the section (m/s)."""

    outcome: str
    state: tuple[float, ...]
    duration: float
    length: float
    speed: float

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"


@dataclass(frozen=True, slots=True)
class StepMap:
    """A return map of the walker on a Poincare section.

    name: short id ("walking_vlo"); state_names / state_units: the section coordinates;
    step(params, state) -> MapStep; scales(params) -> one scale per coordinate (m or m/s);
    gait: the `gait` name of the steps it follows ("walking" or "running").
    """

    name: str
    gait: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    step: Callable[[WalkerParams, np.ndarray], MapStep]
    scales: Callable[[WalkerParams], np.ndarray]

    @property
    def dimension(self) -> int:
        return len(self.state_names)


def _walking_vlo_step(params: WalkerParams, state: np.ndarray) -> MapStep:
    o, y1, dy1, dx1, t, length, _, _ = gk.vlo_step(
        params.as_array(), params.energy, float(state[0]), float(state[1]), STEP_RTOL, STEP_RTOL
    )
    return MapStep(gk.OUTCOMES[o], (float(y1), float(dy1)), float(t), float(length), float(dx1))


def _walking_vlo_scales(params: WalkerParams) -> np.ndarray:
    return np.array(
        [params.rest_length, math.sqrt(params.gravity * params.rest_length / 9.81)], dtype=float
    )


#: The walking step map on the vertical-leg-orientation section: state (y, dy), one touchdown,
#: double support, one take-off (any flight phase is the outcome "running").
WALKING_VLO = StepMap(
    name="walking_vlo",
    gait="walking",
    state_names=("y", "dy"),
    state_units=("m", "m/s"),
    step=_walking_vlo_step,
    scales=_walking_vlo_scales,
)


def _running_apex_step(params: WalkerParams, state: np.ndarray) -> MapStep:
    o, y1, dx1, t, length, *_ = rk.running_step(
        params.as_array(), params.energy, float(state[0]), STEP_RTOL, STEP_RTOL
    )
    return MapStep(rk.OUTCOMES[o], (float(y1),), float(t), float(length), float(dx1))


def _running_apex_scales(params: WalkerParams) -> np.ndarray:
    return np.array([params.rest_length], dtype=float)


#: The running step map on the flight-apex section: state (y,) (the apex height; dx from E),
#: flight, one stance without double support, flight up to the next apex.
RUNNING_APEX = StepMap(
    name="running_apex",
    gait="running",
    state_names=("y",),
    state_units=("m",),
    step=_running_apex_step,
    scales=_running_apex_scales,
)

STEP_MAPS = {m.name: m for m in (WALKING_VLO, RUNNING_APEX)}


def step_map_of(gait) -> StepMap:
    """The step map a `PeriodicGait` is a fixed point of (by its `kind`)."""
    return RUNNING_APEX if getattr(gait, "kind", "walking") == "running" else WALKING_VLO


def iterate(step_map: StepMap, params: WalkerParams, state, period: int) -> list[MapStep]:
    """`period` steps from `state`; stops at the first step that is not ok (it is the last)."""
    steps = []
    s = np.asarray(state, dtype=float)
    for _ in range(period):
        r = step_map.step(params, s)
        steps.append(r)
        if not r.ok:
            break
        s = np.asarray(r.state)
    return steps
