"""`simulate`: run the compiled hybrid integrator and assemble a `Trajectory`."""

from __future__ import annotations

import math

import numpy as np

from . import _engine as eng
from . import _samples
from .ground import FLAT, FlatGround, Ground, as_ground
from .limits import MAX_DURATION, MAX_SAMPLES, MAX_TOLERANCE, MIN_SAMPLE_DT, MIN_TOLERANCE
from .params import WalkerParams, check_range
from .start import ASSIGNMENT_START, StartState
from .trajectory import (
    PHASE_NAMES,
    EnergySamples,
    Event,
    LegSamples,
    Metrics,
    SectionCrossings,
    Trajectory,
)

DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-12

_STATUS_NAMES = {
    eng.STATUS_COMPLETED: "completed",
    eng.STATUS_FELL: "fell",
    eng.STATUS_REVERSED: "reversed",
    eng.STATUS_EVENT_LIMIT: "event_limit",
    eng.STATUS_INTEGRATION_FAILED: "integration_failed",
    eng.STATUS_TRIPPED: "tripped",
}


def event_capacity(duration: float, params: WalkerParams) -> int:
    """Room for events: generous for any gait (stance lasts at least ~ sqrt(m/k) / 2)."""
    stance = math.sqrt(params.mass / params.stiffness)
    return int(min(50_000_000, 1000 + 8.0 * duration / stance))


def simulate(
    params: WalkerParams,
    duration: float = 10.0,
    sample_dt: float = 1e-3,
    start: StartState | None = None,
    *,
    ground: Ground | dict | None = None,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> Trajectory:
    """Simulate the walker for `duration` seconds, sampled every `sample_dt` seconds.

    `ground`: the ground profile (`walker_core.ground`; a dict is read by `ground_from_dict`;
    None is flat ground at height 0). A fall, a reversal, a trip or another failure ends the run
    early and is reported in `status`; invalid arguments raise ValueError naming the argument
    and its allowed range.
    """
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    start = ASSIGNMENT_START if start is None else start
    if not isinstance(start, StartState):
        raise ValueError(f"start must be a StartState or None, got {type(start).__name__}")
    duration = check_range("duration", duration, 0.0, MAX_DURATION, "s")
    if duration <= 0.0:
        raise ValueError(
            f"duration = {duration:g} s is out of range: need 0 < duration <= {MAX_DURATION:g}"
        )
    sample_dt = check_range(
        "sample_dt", sample_dt, MIN_SAMPLE_DT, max(duration, MIN_SAMPLE_DT), "s"
    )
    rtol = check_range("rtol", rtol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    atol = check_range("atol", atol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    n_samples = int(math.floor(duration / sample_dt * (1.0 + 1e-12))) + 1
    if n_samples > MAX_SAMPLES:
        raise ValueError(
            f"duration / sample_dt asks for {n_samples} samples; at most {MAX_SAMPLES} are allowed "
            f"(increase sample_dt or shorten duration)"
        )
    ground = as_ground(ground)
    flat_zero = isinstance(ground, FlatGround) and ground.height == 0.0
    state, feet, contact, next_leg = start.packed(params, None if flat_zero else ground)
    par = params.as_array()
    packed = FLAT.packed() if flat_zero else ground.packed()

    raw = _run(state, feet, contact, next_leg, par, packed, duration, sample_dt, n_samples, rtol,
               atol, event_capacity(duration, params))  # fmt: skip
    return _assemble(params, start, duration, sample_dt, raw, FLAT if flat_zero else ground)


def _run(state, feet, contact, next_leg, par, ground, duration, sample_dt, n_samples, rtol, atol,
         cap):  # fmt: skip
    block = np.empty((_samples.N_ROWS, n_samples))
    sample_contact = np.empty((2, n_samples), dtype=np.int8)
    ev_t = np.empty(cap)
    ev_kind = np.empty(cap, dtype=np.int8)
    ev_leg = np.empty(cap, dtype=np.int8)
    ev_foot = np.empty(cap)
    ev_state = np.empty((cap, 4))
    sec_t = np.empty(cap)
    sec_state = np.empty((cap, 4))
    sec_foot = np.empty(cap)
    sec_leg = np.empty(cap, dtype=np.int8)
    phase_time = np.zeros(3)
    final = np.empty(9)
    status, t_end, n_ev, n_sec, n_written = eng.run(
        state, feet, contact, next_leg, par, ground, duration, sample_dt,
        block, sample_contact,
        ev_t, ev_kind, ev_leg, ev_foot, ev_state,
        eng.SECTION_VLO, 0, sec_t, sec_state, sec_foot, sec_leg,
        phase_time, final, rtol, atol, eng.MAX_STEP, 2_000_000_000,
    )  # fmt: skip
    return {
        "status": int(status),
        "t_end": float(t_end),
        # a run that stopped early keeps a copy of what was written, not its full-length buffers
        "block": block if n_written == n_samples else block[:, :n_written].copy(),
        "contact": sample_contact[:, :n_written].copy(),
        "events": (ev_t[:n_ev], ev_kind[:n_ev], ev_leg[:n_ev], ev_foot[:n_ev], ev_state[:n_ev]),
        "sections": (sec_t[:n_sec], sec_state[:n_sec], sec_leg[:n_sec]),
        "phase_time": phase_time,
        "final": final,
    }


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _assemble(params, start, duration, sample_dt, raw, ground=FLAT) -> Trajectory:
    block = raw["block"]
    block.setflags(write=False)
    S = _samples
    t, x, y, dx, dy = (block[r] for r in (S.T, S.X, S.Y, S.DX, S.DY))
    on = _frozen(raw["contact"].view(np.bool_))
    legs = [LegSamples(i + 1, block[r], on[i], *block[r + 1 : r + 6])
            for i, r in enumerate((S.LEG_1, S.LEG_2))]  # fmt: skip
    energy = EnergySamples(*block[S.KINETIC : S.TOTAL + 1])
    total = energy.total
    phase = _frozen(raw["contact"][0] + raw["contact"][1])

    ev_t, ev_kind, ev_leg, ev_foot, ev_state = raw["events"]
    kinds = ["touchdown" if kind == eng.KIND_TOUCHDOWN else "takeoff" for kind in ev_kind.tolist()]
    foot_y = np.zeros(len(ev_foot)) if ground is FLAT else np.asarray(
        ground.height_at(ev_foot), dtype=float).reshape(-1)  # fmt: skip
    events = tuple(
        map(Event, ev_t.tolist(), kinds, ev_leg.tolist(), ev_foot.tolist(), *ev_state.T.tolist(),
            foot_y.tolist())
    )  # fmt: skip
    sec_t, sec_state, sec_leg = raw["sections"]
    vlo = SectionCrossings(
        _frozen(sec_t.copy()), *(_frozen(sec_state[:, j].copy()) for j in range(4)),
        _frozen(sec_leg.copy()),
    )  # fmt: skip

    t_end = raw["t_end"]
    final_x = raw["final"][0]
    touchdowns = [e for e in events if e.kind == "touchdown"]
    td_t = np.array([e.t for e in touchdowns])
    td_foot = np.array([e.foot_x for e in touchdowns])
    pt = raw["phase_time"]
    total_time = max(t_end, 1e-300)
    bw = params.body_weight
    metrics = Metrics(
        mean_speed=float((final_x - start.x) / t_end) if t_end > 0 else float(dx[0]),
        max_speed=float(dx.max()),
        steps=len(touchdowns),
        mean_step_duration=float(np.diff(td_t).mean()) if len(td_t) > 1 else math.nan,
        mean_step_length=float(np.diff(td_foot).mean()) if len(td_t) > 1 else math.nan,
        double_support_fraction=float(pt[2] / total_time),
        flight_fraction=float(pt[0] / total_time),
        energy_drift=float(max(total.max() - total[0], total[0] - total.min())),
        peak_vertical_force_leg_1=float(legs[0].force_y.max() / bw),
        peak_vertical_force_leg_2=float(legs[1].force_y.max() / bw),
        end_time=t_end,
    )
    return Trajectory(
        params=params, start=start, duration=duration, sample_dt=sample_dt,
        t=t, x=x, y=y, dx=dx, dy=dy,
        legs=(legs[0], legs[1]), energy=energy, phase=phase, events=events, vlo=vlo,
        status=_STATUS_NAMES[raw["status"]], gait=classify_gait(pt, len(touchdowns)),
        metrics=metrics, ground=ground,
    )  # fmt: skip


def classify_gait(phase_time: np.ndarray, touchdowns: int) -> str:
    """walking: single/double support only; running: flight, no double support; mixed: both;
    none: no touchdown happened."""
    if touchdowns == 0:
        return "none"
    flight, double = phase_time[0] > 0.0, phase_time[2] > 0.0
    if flight and double:
        return "mixed"
    return "running" if flight else "walking"


__all__ = ["simulate", "classify_gait", "PHASE_NAMES"]
