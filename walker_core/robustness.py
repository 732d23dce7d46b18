"""How large a disturbance a periodic gait survives: a step down or up, a push, rough ground.

Every experiment starts exactly on a periodic walking gait at its vertical leg orientation
(VLO): single support on leg 1, the mass over the stance foot at x = 0, ground height 0 there.

- Step (`max_step_down`, `max_step_up`, `max_step`): the ground is 0 for x < d and -h (down) or
  +h (up) for x >= d, d halfway between the stance foot and where the next foot lands on flat
  ground (half the gait's step length), so the next foot lands on the new level.
- Push (`max_push`, `push_limits`): at the VLO, dx or dy changes at once by the push (an
  impulse: the energy changes with it), on flat ground.
- Rough ground (`rough_ground_survival`): seeded random rough ground (`RoughGround`) from d on.

The walker survives a disturbance if it then walks on for `SURVIVAL_TIME` = 60 s without falling,
reversing or tripping (a fixed number of steps is not enough: just above the limit the walker
fails late, after 10-25 steps). The largest survivable size is found by a scan (`STEP_SCAN` /
`PUSH_SCAN`, or your own) and bisection between the last surviving and the first failing scan
value, to `resolution`. Survival need not be monotone in the size: the result reports the first
failing scan value and the smallest larger one that survives again (NaN if none).

Results are frozen dataclasses (`LimitResult`, `RunOutcome`, `SettledGait`, `PushLimits`,
`RoughGroundSurvival`); invalid arguments raise ValueError naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from . import _display
from . import _engine as eng
from . import _gait_kernels as gk
from ._parallel import run_chunks
from .gaits import (
    JACOBIAN_STEP,
    RESIDUAL_TOLERANCE,
    RTOL,
    SEED_RTOL,
    GaitRow,
    PeriodicGait,
    eigenvalues_of,
    scaled_problem,
)
from .ground import FLAT, RoughGround, StepGround
from .params import WalkerParams, check_finite, check_range
from .push import apply_push
from .simulate import DEFAULT_ATOL, DEFAULT_RTOL, event_capacity

SURVIVAL_TIME = 60.0  # s
STEP_RESOLUTION = 1e-4  # m
PUSH_RESOLUTION = 1e-4  # m/s
RECOVERY_TOLERANCE = 1e-6  # m and m/s: distance in (y, dy) at VLO that counts as recovered
#: default step heights scanned, in units of the rest length l0
STEP_SCAN = (0.0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.008, 0.01, 0.012, 0.015, 0.02,
             0.025, 0.03, 0.04, 0.05, 0.06, 0.08, 0.1, 0.15, 0.2)  # fmt: skip
#: default push sizes scanned, in units of sqrt(g l0) (3.13 m/s for the assignment's walker)
PUSH_SCAN = (0.0, 0.002, 0.004, 0.006, 0.008, 0.01, 0.0125, 0.015, 0.02, 0.025, 0.03, 0.04,
             0.05, 0.06, 0.08, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3)  # fmt: skip
PUSH_DIRECTIONS = ("forward", "backward", "up", "down")
MAX_SCAN = 200  # values per scan
MAX_SURVIVAL_TIME = 3600.0  # s
ROUGH_BLOCK_WIDTH = 0.1  # default block width of rough ground, in units of l0
MAX_VLO = 4096  # VLO states kept per run (for the settled gait)
SETTLE_EXTENSIONS = 9  # more survival times a run may be continued to see where it settles
SETTLED_CHANGE = 1e-9  # m, m/s: VLO change per step below which a run has settled


# ----- results ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RunOutcome:
    """One disturbed run. size: the disturbance (m for a step, m/s for a push); survived: walked
    on for the whole duration; status: the run's `status` ("completed", "fell", "reversed",
    "tripped", ...); mode: how it ended ("survived", or the status, prefixed "flight_then_" when
    a flight phase came before the failure); steps: touchdowns in the run; end_time (s)."""

    size: float
    survived: bool
    status: str
    mode: str
    steps: int
    end_time: float

    def to_dict(self) -> dict:
        return _clean(asdict(self))


@dataclass(frozen=True, slots=True)
class SettledGait:
    """The periodic gait a surviving run settles on, on the level it walks on.

    y, dy, dx: its VLO state relative to that level (m, m/s, m/s); energy: its energy relative
    to that level (J; E + m g h below a step down of h); eigenvalues, spectral_radius: its
    Floquet multipliers; recovery_steps: steps after the disturbance until every later VLO state
    is within `RECOVERY_TOLERANCE` of it."""

    y: float
    dy: float
    dx: float
    energy: float
    eigenvalues: tuple[complex, complex]
    spectral_radius: float
    recovery_steps: int

    def to_dict(self) -> dict:
        d = asdict(self)
        d["eigenvalues"] = [{"re": e.real, "im": e.imag} for e in self.eigenvalues]
        return _clean(d)


@dataclass(frozen=True, slots=True)
class LimitResult:
    """The largest disturbance of one kind that the gait survives.

    kind: "step_down", "step_up", "push_forward", "push_backward", "push_up", "push_down".
    limit: the largest surviving size (m or m/s, >= 0), to `resolution`; NaN if the undisturbed
    gait does not survive (an unstable gait drifting off). limit_censored: True if every scanned
    size survived (the limit is at least `limit`). first_failure: the run at the first failing
    scan value (None if none failed); survives_again_at: the smallest scanned size above it that
    survives (NaN if none: survival was monotone on the scan). failure_above_limit: the run just
    above the limit (how it fails there). settled: the gait the run at `limit` settles on (None
    if not identified). scan: every scanned run. runs: simulations done. unit: "m" or "m/s".
    """

    kind: str
    unit: str
    limit: float
    resolution: float
    limit_censored: bool
    first_failure: RunOutcome | None
    survives_again_at: float
    failure_above_limit: RunOutcome | None
    settled: SettledGait | None
    scan: tuple[RunOutcome, ...]
    runs: int
    survival_time: float

    def to_dict(self) -> dict:
        return {
            "kind": self.kind, "unit": self.unit, "limit": _num(self.limit),
            "resolution": self.resolution, "limit_censored": self.limit_censored,
            "first_failure": None if self.first_failure is None else self.first_failure.to_dict(),
            "survives_again_at": _num(self.survives_again_at),
            "failure_above_limit": (None if self.failure_above_limit is None
                                    else self.failure_above_limit.to_dict()),
            "settled": None if self.settled is None else self.settled.to_dict(),
            "scan": [o.to_dict() for o in self.scan], "runs": self.runs,
            "survival_time": self.survival_time,
        }  # fmt: skip

    def __repr__(self) -> str:  # Jupyter: walker_core._display
        return _display.text_limit(self)

    def _repr_html_(self) -> str:
        return _display.html_limit(self)


@dataclass(frozen=True, slots=True)
class PushLimits:
    """The largest push survived in each direction (dx +/-, dy +/-), m/s."""

    forward: LimitResult
    backward: LimitResult
    up: LimitResult
    down: LimitResult

    def to_dict(self) -> dict:
        return {name: getattr(self, name).to_dict() for name in PUSH_DIRECTIONS}

    def __repr__(self) -> str:  # Jupyter: walker_core._display
        return _display.text_pushes(self)

    def _repr_html_(self) -> str:
        return _display.html_pushes(self)


@dataclass(frozen=True, slots=True)
class RoughGroundSurvival:
    """Runs over `len(seeds)` seeded rough grounds of one roughness.

    roughness, block_width (m); seeds; survived (bool per seed); steps (touchdowns per run: up to
    the failure, or in the whole run); status and end_time (s) per run; probability: the
    fraction survived. Arrays are read-only."""

    roughness: float
    block_width: float
    survival_time: float
    seeds: np.ndarray
    survived: np.ndarray
    steps: np.ndarray
    end_time: np.ndarray
    status: tuple[str, ...]

    @property
    def probability(self) -> float:
        return float(self.survived.mean()) if self.survived.size else math.nan

    def steps_survived_quantiles(self, q: Sequence[float] = (0.1, 0.5, 0.9)) -> list[float]:
        """Quantiles of the steps taken before the failure, over the failing runs (NaN if none
        failed)."""
        failed = self.steps[~self.survived]
        if failed.size == 0:
            return [math.nan] * len(q)
        return [float(v) for v in np.quantile(failed, q)]

    def to_dict(self) -> dict:
        return {
            "roughness": self.roughness, "block_width": self.block_width,
            "survival_time": self.survival_time, "probability": self.probability,
            "seeds": self.seeds.tolist(), "survived": self.survived.tolist(),
            "steps": self.steps.tolist(), "end_time": self.end_time.tolist(),
            "status": list(self.status),
        }  # fmt: skip

    def __repr__(self) -> str:  # Jupyter: walker_core._display
        return _display.text_rough(self)

    def _repr_html_(self) -> str:
        return _display.html_rough(self)


def _num(v: float) -> float | None:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _clean(d: dict) -> dict:
    return {k: _num(v) if isinstance(v, float) else v for k, v in d.items()}


# ----- one disturbed run -----------------------------------------------------------------------


_STATUS = {
    eng.STATUS_COMPLETED: "completed", eng.STATUS_FELL: "fell", eng.STATUS_REVERSED: "reversed",
    eng.STATUS_TRIPPED: "tripped", eng.STATUS_EVENT_LIMIT: "event_limit",
    eng.STATUS_INTEGRATION_FAILED: "integration_failed",
}  # fmt: skip


@dataclass(frozen=True, slots=True)
class _Raw:
    outcome: RunOutcome
    vlo: np.ndarray  # (n, 4): x - stance foot, y, dx, dy at each VLO
    final: np.ndarray  # the engine's final state: x, y, dx, dy, foot x 1 and 2, contact 1 and 2


def _run(par: np.ndarray, ground: np.ndarray, state: np.ndarray, duration: float, size: float,
         cap: int, feet: np.ndarray | None = None,
         contact: np.ndarray | None = None) -> _Raw:  # fmt: skip
    """From `state` (default: single support on leg 1, foot at 0) over `ground` (packed)."""
    feet = np.zeros(2) if feet is None else feet
    contact = np.array([1, 0], dtype=np.int64) if contact is None else contact
    empty_block = np.empty((eng.N_ROWS, 0))
    empty_c = np.empty((2, 0), dtype=np.int8)
    ev_t = np.empty(cap)
    ev_kind = np.empty(cap, dtype=np.int8)
    ev_leg = np.empty(cap, dtype=np.int8)
    ev_foot = np.empty(cap)
    ev_state = np.empty((cap, 4))
    sec_t = np.empty(MAX_VLO)
    sec_state = np.empty((MAX_VLO, 4))
    sec_foot = np.empty(MAX_VLO)
    sec_leg = np.empty(MAX_VLO, dtype=np.int8)
    phase_time = np.zeros(3)
    final = np.empty(9)
    status, t_end, n_ev, n_sec, _ = eng.run(
        state, feet, contact, 1, par, ground, duration, 1.0,
        empty_block, empty_c, ev_t, ev_kind, ev_leg, ev_foot, ev_state,
        eng.SECTION_VLO, 0, sec_t, sec_state, sec_foot, sec_leg,
        phase_time, final, DEFAULT_RTOL, DEFAULT_ATOL, eng.MAX_STEP, 2_000_000_000,
    )  # fmt: skip
    name = _STATUS[int(status)]
    survived = name == "completed"
    mode = "survived" if survived else ("flight_then_" + name if phase_time[0] > 0 else name)
    steps = int(np.count_nonzero(ev_kind[:n_ev] == eng.KIND_TOUCHDOWN))
    outcome = RunOutcome(float(size), survived, name, mode, steps, float(t_end))
    vlo = sec_state[:n_sec].copy()
    vlo[:, 0] -= sec_foot[:n_sec]
    return _Raw(outcome, vlo, final)


def _settle(params: WalkerParams, par: np.ndarray, ground: np.ndarray, raw: _Raw, level: float,
            survival_time: float, cap: int) -> SettledGait | None:  # fmt: skip
    """The gait the surviving run `raw` settles on; the run is continued (up to
    `SETTLE_EXTENSIONS` more survival times) while its VLO states still move by more than
    `SETTLED_CHANGE` per step (close to a survival limit the walker lingers near an unstable gait
    for a long time before it settles)."""
    vlos = [raw.vlo]
    for _ in range(SETTLE_EXTENSIONS):
        v = vlos[-1]
        if v.shape[0] >= 2 and np.abs(v[-1, 1:] - v[-2, 1:]).max() < SETTLED_CHANGE:
            break
        f = raw.final
        raw = _run(par, ground, f[:4].copy(), survival_time, raw.outcome.size, cap,
                   f[4:6].copy(), f[6:8].astype(np.int64))  # fmt: skip
        vlos.append(raw.vlo)
        if not raw.outcome.survived:
            return None
    return settled_gait(params, np.concatenate(vlos), level)


def _gait_state(params: WalkerParams, gait: Any) -> tuple[np.ndarray, float]:
    """[x, y, dx, dy] of the gait's VLO (x = 0) and its step length, validated."""
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    if not isinstance(gait, PeriodicGait | GaitRow):
        raise ValueError(
            f"gait must be a PeriodicGait (from find_gaits) or a GaitRow, got {type(gait).__name__}"
        )
    if getattr(gait, "kind", "walking") != "walking":
        raise ValueError(
            "gait: a running gait; the experiments start at a walking gait's vertical leg "
            "orientation (use find_gaits(params, 'walking'))"
        )
    v2 = gk.speed_squared(params.as_array(), params.energy, 0.0, gait.y, gait.dy)
    if not v2 > 0.0 or not 0.0 < gait.y < params.rest_length:
        raise ValueError("gait: its VLO state is not a valid single-support state at params")
    return np.array([0.0, gait.y, math.sqrt(v2), gait.dy]), float(gait.step_length)


def _survival_time(duration: float) -> float:
    return check_range("survival_time", duration, 1e-3, MAX_SURVIVAL_TIME, "s")


def _scan_values(name: str, scan: Sequence[float] | None, default: Sequence[float],
                 unit_scale: float, top: float) -> list[float]:  # fmt: skip
    if scan is None:
        values = [v * unit_scale for v in default]
    else:
        try:
            values = [check_finite(f"{name}[{i}]", v) for i, v in enumerate(scan)]
        except TypeError:
            raise ValueError(f"{name} must be a list of numbers") from None
        if not values or len(values) > MAX_SCAN:
            raise ValueError(f"{name}: need 1 to {MAX_SCAN} values, got {len(values)}")
        if any(b <= a for a, b in zip(values, values[1:], strict=False)) or values[0] < 0.0:
            raise ValueError(f"{name}: values must be >= 0 and strictly increasing")
    return [v for v in values if v < top]


def _limit(kind: str, unit: str, run_at: Callable[[float], _Raw], scan: list[float],
           resolution: float, survival_time: float,
           settle: Callable[[_Raw], SettledGait | None] | None,
           full_scan: bool = True) -> LimitResult:  # fmt: skip
    """Scan, then bisect between the last surviving and the first failing scan value (the scan
    goes on past the first failure unless `full_scan` is False)."""
    outcomes: list[RunOutcome] = []
    runs = 0
    best: _Raw | None = None
    first_fail: int | None = None
    for i, v in enumerate(scan):
        raw = run_at(v)
        runs += 1
        outcomes.append(raw.outcome)
        if raw.outcome.survived:
            if first_fail is None:
                best = raw
        elif first_fail is None:
            first_fail = i
            if not full_scan:
                break
    again = math.nan
    if first_fail is not None:
        later = [o.size for o in outcomes[first_fail + 1 :] if o.survived]
        again = later[0] if later else math.nan
    above: RunOutcome | None = None
    if best is None:  # the first scan value already fails
        limit = math.nan
        above = outcomes[0] if outcomes else None
    elif first_fail is None:
        limit = scan[-1]
    else:
        lo, hi = scan[first_fail - 1], scan[first_fail]
        above = outcomes[first_fail]
        while hi - lo > resolution:
            mid = 0.5 * (lo + hi)
            raw = run_at(mid)
            runs += 1
            if raw.outcome.survived:
                lo, best = mid, raw
            else:
                hi, above = mid, raw.outcome
        limit = lo
    settled = settle(best) if (settle is not None and best is not None) else None
    return LimitResult(
        kind=kind, unit=unit, limit=float(limit), resolution=resolution,
        limit_censored=first_fail is None and best is not None,
        first_failure=None if first_fail is None else outcomes[first_fail],
        survives_again_at=float(again), failure_above_limit=above, settled=settled,
        scan=tuple(outcomes), runs=runs, survival_time=survival_time,
    )  # fmt: skip


def settled_gait(params: WalkerParams, vlo: np.ndarray, level: float) -> SettledGait | None:
    """The periodic gait the VLO states `vlo` ((n, 4): x - foot, y, dx, dy) settle on, on
    ground at height `level`, or None if the last state is not near one (Newton fails)."""
    if vlo.shape[0] < 2:
        return None
    x_rel, y, dx, dy = vlo[-1]
    m, g = params.mass, params.gravity
    y_rel = y - level
    energy = 0.5 * m * (dx * dx + dy * dy) + m * g * y_rel
    energy += 0.5 * params.stiffness * (params.rest_length - math.hypot(x_rel, y_rel)) ** 2
    rel = params.replace(energy=energy)
    similar, length, time = scaled_problem(rel)
    speed = length / time
    par = similar.as_array()
    row = np.empty(gk.N_COLS)
    if not gk.newton_c(par, similar.energy, y_rel / length, dy / speed, RTOL, RTOL, SEED_RTOL,
                       RESIDUAL_TOLERANCE, 20, row):  # fmt: skip
        return None
    jac = np.empty((2, 2))
    if not gk.jacobian_c(par, similar.energy, row[gk.COL_Y], row[gk.COL_DY], JACOBIAN_STEP,
                         RTOL, RTOL, jac):  # fmt: skip
        return None
    ys, dys = row[gk.COL_Y] * length, row[gk.COL_DY] * speed
    dist = np.hypot(vlo[:, 1] - level - ys, vlo[:, 3] - dys)
    far = np.flatnonzero(dist >= RECOVERY_TOLERANCE)
    recovery = int(far[-1] + 2) if far.size else 0  # VLO index n is after n + 1 steps
    if far.size and far[-1] == vlo.shape[0] - 1:
        recovery = -1  # not within the tolerance yet at the end of the run
    eig = eigenvalues_of(jac)
    return SettledGait(
        y=float(ys), dy=float(dys), dx=float(row[gk.COL_DX] * speed), energy=float(energy),
        eigenvalues=eig, spectral_radius=float(max(abs(e) for e in eig)),
        recovery_steps=recovery,
    )  # fmt: skip


# ----- steps -----------------------------------------------------------------------------------


def step_ground(gait_step_length: float, height: float) -> StepGround:
    """The step of the experiments: 0 for x < d = half the step length, `height` from d on."""
    return StepGround.single(0.5 * gait_step_length, height)


def max_step(
    params: WalkerParams,
    gait: PeriodicGait | GaitRow,
    direction: str = "down",
    *,
    survival_time: float = SURVIVAL_TIME,
    resolution: float = STEP_RESOLUTION,
    scan: Sequence[float] | None = None,
    identify_gait: bool = True,
    full_scan: bool = True,
) -> LimitResult:
    """The largest step down (direction "down") or up ("up") the gait survives, m.

    scan: the step heights tried first (m, from 0, increasing; default `STEP_SCAN` x l0).
    identify_gait: also find the gait settled on at the limit and the steps to recover.
    full_scan: go on scanning past the first failure (to see whether a larger step survives
    again); False stops there (what the robustness map does).
    """
    if direction not in ("down", "up"):
        raise ValueError(f"direction = {direction!r} is not known: use 'down' or 'up'")
    state, step_length = _gait_state(params, gait)
    survival_time = _survival_time(survival_time)
    resolution = check_range("resolution", resolution, 1e-9, 1.0, "m")
    values = _scan_values("scan", scan, STEP_SCAN, params.rest_length, 0.5 * params.rest_length)
    sign = -1.0 if direction == "down" else 1.0
    par = params.as_array()
    cap = event_capacity(survival_time, params)

    def run_at(h: float) -> _Raw:
        ground = step_ground(step_length, sign * h).packed()
        return _run(par, ground, state, survival_time, h, cap)

    def settle(raw: _Raw) -> SettledGait | None:
        h = raw.outcome.size
        ground = step_ground(step_length, sign * h).packed()
        return _settle(params, par, ground, raw, sign * h, survival_time, cap)

    return _limit(f"step_{direction}", "m", run_at, values, resolution, survival_time,
                  settle if identify_gait else None, full_scan)  # fmt: skip


def max_step_down(params: WalkerParams, gait: PeriodicGait | GaitRow, **options) -> LimitResult:
    """The largest step down (m) the gait survives; see `max_step`."""
    return max_step(params, gait, "down", **options)


def max_step_up(params: WalkerParams, gait: PeriodicGait | GaitRow, **options) -> LimitResult:
    """The largest step up (m) the gait survives (the swinging tip must clear the riser, else the
    walker trips); see `max_step`."""
    return max_step(params, gait, "up", **options)


# ----- pushes ----------------------------------------------------------------------------------


def max_push(
    params: WalkerParams,
    gait: PeriodicGait | GaitRow,
    direction: str = "forward",
    *,
    survival_time: float = SURVIVAL_TIME,
    resolution: float = PUSH_RESOLUTION,
    scan: Sequence[float] | None = None,
    identify_gait: bool = True,
) -> LimitResult:
    """The largest push (m/s) the gait survives at its VLO, on flat ground.

    direction: "forward" (dx + push), "backward" (dx - push), "up" (dy + push), "down"
    (dy - push). The push changes the energy; the gait settled on has the new energy.
    scan: push sizes tried first (m/s, default `PUSH_SCAN` x sqrt(g l0)).
    """
    if direction not in PUSH_DIRECTIONS:
        raise ValueError(
            f"direction = {direction!r} is not known: use {', '.join(PUSH_DIRECTIONS)}"
        )
    state, _ = _gait_state(params, gait)
    survival_time = _survival_time(survival_time)
    resolution = check_range("resolution", resolution, 1e-9, 10.0, "m/s")
    scale = math.sqrt(params.gravity * params.rest_length)
    top = state[2] if direction == "backward" else math.inf  # dx must stay > 0
    values = _scan_values("scan", scan, PUSH_SCAN, scale, top)
    column = 2 if direction in ("forward", "backward") else 3
    sign = 1.0 if direction in ("forward", "up") else -1.0
    par = params.as_array()
    ground = FLAT.packed()
    cap = event_capacity(survival_time, params)

    def run_at(size: float) -> _Raw:
        push = (sign * size, 0.0) if column == 2 else (0.0, sign * size)
        return _run(par, ground, apply_push(state, *push), survival_time, size, cap)

    def settle(raw: _Raw) -> SettledGait | None:
        return _settle(params, par, ground, raw, 0.0, survival_time, cap)

    return _limit(f"push_{direction}", "m/s", run_at, values, resolution, survival_time,
                  settle if identify_gait else None)  # fmt: skip


def push_limits(params: WalkerParams, gait: PeriodicGait | GaitRow, **options) -> PushLimits:
    """`max_push` in each of the four directions."""
    return PushLimits(*(max_push(params, gait, d, **options) for d in PUSH_DIRECTIONS))


# ----- rough ground ----------------------------------------------------------------------------


def rough_ground_for(
    params: WalkerParams, gait: PeriodicGait | GaitRow, roughness: float, block_width: float,
    seed: int, survival_time: float,
) -> RoughGround:  # fmt: skip
    """The rough ground of the experiment: from d (half the step length) on, long enough for
    the survival time at twice the gait's speed."""
    speed = gait.step_length / gait.step_duration
    length = max(10.0 * params.rest_length, 2.0 * speed * survival_time + 2.0 * block_width)
    return RoughGround(roughness, block_width, seed, start=0.5 * gait.step_length, length=length)


def rough_runs(params: WalkerParams, gait: PeriodicGait | GaitRow, roughness: float,
               block_width: float, seeds: Sequence[int],
               survival_time: float = SURVIVAL_TIME) -> list[RunOutcome]:  # fmt: skip
    """One run over the rough ground of each seed (in this process)."""
    state, _ = _gait_state(params, gait)
    par = params.as_array()
    cap = event_capacity(survival_time, params)
    out = []
    for seed in seeds:
        ground = rough_ground_for(params, gait, roughness, block_width, int(seed), survival_time)
        out.append(_run(par, ground.packed(), state, survival_time, float(seed), cap).outcome)
    return out


def rough_ground_survival(
    params: WalkerParams,
    gait: PeriodicGait | GaitRow,
    roughness: float,
    *,
    n_grounds: int = 100,
    block_width: float | None = None,
    first_seed: int = 0,
    survival_time: float = SURVIVAL_TIME,
    executor: Any = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Any = None,
) -> RoughGroundSurvival:
    """Survival over `n_grounds` rough grounds (seeds first_seed, first_seed + 1, ...) of
    standard deviation `roughness` (m) and blocks of `block_width` (m, default 0.1 l0; not a
    fraction of the step length, whose edges would sit exactly where the feet land), in
    parallel (the executor / workers / progress / cancel of `stability_map`; `workers=1` runs
    in this process)."""
    _gait_state(params, gait)
    roughness = check_range("roughness", roughness, 0.0, 0.1 * params.rest_length, "m")
    width = ROUGH_BLOCK_WIDTH * params.rest_length if block_width is None else block_width
    width = check_range("block_width", width, 1e-3 * params.rest_length,
                        10.0 * params.rest_length, "m")  # fmt: skip
    if (
        isinstance(n_grounds, bool)
        or not isinstance(n_grounds, int)
        or not 1 <= n_grounds <= 100_000
    ):
        raise ValueError(
            f"n_grounds = {n_grounds!r} is out of range: need 1 <= n_grounds <= 100000"
        )
    if isinstance(first_seed, bool) or not isinstance(first_seed, int) or first_seed < 0:
        raise ValueError(f"first_seed = {first_seed!r} is out of range: need an integer >= 0")
    survival_time = _survival_time(survival_time)
    seeds = list(range(first_seed, first_seed + n_grounds))
    chunk = 10
    chunks = [seeds[i : i + chunk] for i in range(0, len(seeds), chunk)]
    by_seed: dict[int, RunOutcome] = {}

    def store(result: list[RunOutcome]) -> None:
        for o in result:
            by_seed[int(o.size)] = o

    task = _RoughTask(params, _row_of(gait), roughness, width, survival_time)
    run_chunks(task, chunks, executor=executor, workers=workers, progress=progress, cancel=cancel,
               on_result=store, what="rough-ground runs",
               in_process=workers == 1 and executor is None)  # fmt: skip
    outs = [by_seed[s] for s in seeds]
    arrays = (
        np.array(seeds, dtype=np.int64), np.array([o.survived for o in outs], dtype=bool),
        np.array([o.steps for o in outs], dtype=np.int64),
        np.array([o.end_time for o in outs], dtype=float),
    )  # fmt: skip
    for a in arrays:
        a.setflags(write=False)
    return RoughGroundSurvival(roughness, width, survival_time, *arrays,
                               status=tuple(o.status for o in outs))  # fmt: skip


def _row_of(gait: PeriodicGait | GaitRow) -> GaitRow:
    """A picklable, trajectory-free copy of the gait (what the workers need)."""
    if isinstance(gait, GaitRow):
        return gait
    return GaitRow(y=gait.y, dy=gait.dy, dx=gait.dx, step_duration=gait.step_duration,
                   step_length=gait.step_length,
                   double_support_time=gait.double_support_fraction * gait.step_duration,
                   residual=gait.residual, eigenvalues=gait.eigenvalues)  # fmt: skip


@dataclass(frozen=True, slots=True)
class _RoughTask:
    params: WalkerParams
    gait: GaitRow
    roughness: float
    block_width: float
    survival_time: float

    def __call__(self, seeds: list[int]) -> list[RunOutcome]:
        return rough_runs(self.params, self.gait, self.roughness, self.block_width, seeds,
                          self.survival_time)  # fmt: skip


__all__ = [
    "LimitResult", "PushLimits", "RoughGroundSurvival", "RunOutcome", "SettledGait",
    "max_push", "max_step", "max_step_down", "max_step_up", "push_limits",
    "rough_ground_survival", "settled_gait", "step_ground",
]  # fmt: skip
