"""`simulate`: run the compiled hybrid integrator and assemble a `Trajectory`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from . import _engine as eng
from . import _samples
from .ground import FLAT, FlatGround, Ground, as_ground
from .limits import MAX_DURATION, MAX_SAMPLES, MAX_TOLERANCE, MIN_SAMPLE_DT, MIN_TOLERANCE
from .params import WalkerParams, check_range
from .push import AppliedPush, Push, apply_push, as_pushes, kinetic_energy_change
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
    pushes: Sequence[Push | dict] = (),
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> Trajectory:
    """Simulate the walker for `duration` seconds, sampled every `sample_dt` seconds.

    `ground`: the ground profile (`walker_core.ground`; a dict is read by `ground_from_dict`;
    None is flat ground at height 0). `pushes`: at most `MAX_PUSHES` `Push(time, dx, dy)` (or
    {time, dx, dy} dicts), each acting at the first vertical leg orientation at or after its
    time (`walker_core.push`); what became of each is in `Trajectory.pushes`. A fall, a
    reversal, a trip or another failure ends the run early and is reported in `status`; invalid
    arguments raise ValueError naming the argument and its allowed range.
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
    pushes = as_pushes(pushes)
    flat_zero = isinstance(ground, FlatGround) and ground.height == 0.0
    state, feet, contact, next_leg = start.packed(params, None if flat_zero else ground)
    par = params.as_array()
    packed = FLAT.packed() if flat_zero else ground.packed()

    ground = FLAT if flat_zero else ground
    if pushes:
        raw, applied = _run_pushed(params, ground, pushes, state, feet, contact, next_leg, par,
                                   packed, duration, sample_dt, n_samples, rtol, atol)  # fmt: skip
        return _assemble(params, start, duration, sample_dt, raw, ground, applied)
    raw = _run(state, feet, contact, next_leg, par, packed, duration, sample_dt, n_samples, rtol,
               atol, event_capacity(duration, params))  # fmt: skip
    return _assemble(params, start, duration, sample_dt, raw, ground)


def _run(state, feet, contact, next_leg, par, ground, duration, sample_dt, n_samples, rtol, atol,
         cap, stop_after_sections=0):  # fmt: skip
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
        eng.SECTION_VLO, stop_after_sections, sec_t, sec_state, sec_foot, sec_leg,
        phase_time, final, rtol, atol, eng.MAX_STEP, 2_000_000_000,
    )  # fmt: skip
    return {
        "status": int(status),
        "t_end": float(t_end),
        # a run that stopped early keeps a copy of what was written, not its full-length buffers
        "block": block if n_written == n_samples else block[:, :n_written].copy(),
        "contact": sample_contact[:, :n_written].copy(),
        "events": (ev_t[:n_ev], ev_kind[:n_ev], ev_leg[:n_ev], ev_foot[:n_ev], ev_state[:n_ev]),
        "sections": (sec_t[:n_sec], sec_state[:n_sec], sec_leg[:n_sec], sec_foot[:n_sec]),
        "phase_time": phase_time,
        "final": final,
    }


def _state_energy(state, feet, contact, par, ground) -> float:
    """J, the system energy of the state [x, y, dx, dy] (`_samples.write_sample`'s sum)."""
    heights = [0.0 if ground is FLAT else float(ground.height_at(f)) for f in feet]
    block = np.empty((_samples.N_ROWS, 1))
    _samples.write_sample(block, np.empty((2, 1), dtype=np.int8), 0, 0.0, state,
                          np.array([feet[0], feet[1], *heights]), contact, par)  # fmt: skip
    return float(block[_samples.TOTAL, 0])


def _run_pushed(params, ground, pushes, state, feet, contact, next_leg, par, packed, duration,
                sample_dt, n_samples, rtol, atol):  # fmt: skip
    """The run as segments between pushes, spliced: (merged raw result, `AppliedPush` per push).

    Each segment is the engine's run from the exact state where the previous one stopped: up to
    the VLO a pending push acts at (found by a probe run without samples, then run again with
    samples, stopping at that crossing: the same steps, so the run before a push is the
    unpushed run bit for bit), then without samples up to the next sample time, then on the
    sample grid. The samples stay on the grid t = k sample_dt."""
    order = sorted(range(len(pushes)), key=lambda i: pushes[i].time)
    records: dict[int, AppliedPush] = {}
    pieces = []  # (start time s, first sample index, raw)
    t0, k0, aligned = 0.0, 0, True
    # the first reference energy of each energy segment: (first sample index, energy)
    references: list[tuple[int, float]] = []
    status_override = None

    def push_now(t_push: float, state: np.ndarray) -> np.ndarray:
        """Apply every pending push due at the VLO at t_push (they add up)."""
        leg = 1 if contact[0] else 2
        energy = _state_energy(state, feet, contact, par, ground)
        while order and pushes[order[0]].time <= t_push:
            i = order.pop(0)
            p = pushes[i]
            after = energy + kinetic_energy_change(params.mass, state[2], state[3], p.dx, p.dy)
            records[i] = AppliedPush(p, True, t_push, float(state[0]), leg, float(state[2]),
                                     float(state[3]), energy, after)  # fmt: skip
            state = apply_push(state, p.dx, p.dy)
            energy = after
        references.append((k0, energy))
        return state

    # a start in single support with the mass over the stance foot is a VLO at t = 0 (the
    # engine records a crossing only when the mass passes over the foot)
    at_vlo = contact.sum() == 1 and state[0] == feet[0 if contact[0] else 1]
    if order and pushes[order[0]].time == 0.0 and at_vlo:
        state = push_now(0.0, state)
    if references and not state[2] > 0.0:  # pushed backwards at the start: one sample
        pieces.append((0.0, 0, _run(state, feet, contact, next_leg, par, packed, 0.0, sample_dt,
                                    1, rtol, atol, event_capacity(0.0, params))))  # fmt: skip
        status_override, t_end = eng.STATUS_REVERSED, 0.0
    while status_override is None:
        remaining = duration - t0
        span = remaining if aligned else min(k0 * sample_dt - t0, remaining)
        n_local = n_samples - k0 if aligned else 0
        cap = event_capacity(span, params)
        stop = 0
        if order and pushes[order[0]].time <= t0 + span:
            stop = _crossing_at_or_after(pushes[order[0]].time - t0, span, state, feet,
                                         contact, next_leg, par, packed, sample_dt, rtol, atol,
                                         cap)  # fmt: skip
        raw = _run(state, feet, contact, next_leg, par, packed, span, sample_dt, n_local, rtol,
                   atol, cap, stop)  # fmt: skip
        pieces.append((t0, k0, raw))
        k_next = k0 + raw["block"].shape[1]
        final = raw["final"]
        state, feet = final[:4].copy(), final[4:6].copy()
        contact = final[6:8].astype(np.int64)
        if raw["status"] == eng.STATUS_SECTION_REACHED:
            t0, k0 = t0 + raw["t_end"], k_next
            state = push_now(t0, state)
            if not state[2] > 0.0:  # pushed backwards: the walker reverses at once
                status_override, t_end = eng.STATUS_REVERSED, t0
                break
            aligned = k0 * sample_dt <= t0 or k0 >= n_samples
            continue
        if raw["status"] == eng.STATUS_COMPLETED and not aligned and span < remaining:
            if contact.sum() == 0:  # in flight: the leg that did not take off last lands next
                takeoffs = raw["events"][2][raw["events"][1] == eng.KIND_TAKEOFF]
                next_leg = 2 - int(takeoffs[-1]) if takeoffs.size else next_leg
            t0, aligned = k0 * sample_dt, True
            continue
        t_end = duration if raw["status"] == eng.STATUS_COMPLETED else t0 + raw["t_end"]
        break
    status = pieces[-1][2]["status"] if status_override is None else status_override
    for i in order:
        p = pushes[i]
        if p.time > t_end:
            why = f"the run ended ({_STATUS_NAMES[status]}) at t = {t_end:.6g} s, before it"
        else:
            why = f"no vertical leg orientation between t = {p.time:.6g} s and the end"
        records[i] = AppliedPush(p, False, reason=why)
    return _splice(pieces, status, t_end, sample_dt, references), tuple(
        records[i] for i in range(len(pushes))
    )


PROBE_WINDOW = 2.0  # s past a push's time a probe run first looks for its VLO


def _crossing_at_or_after(t_push, span, state, feet, contact, next_leg, par, packed, sample_dt,
                          rtol, atol, cap) -> int:  # fmt: skip
    """How many VLO crossings a run from `state` makes up to the first one at or after t_push
    (s, from the run's start) within `span`, or 0 if there is none: probe runs without samples,
    to t_push + `PROBE_WINDOW` first, then further (the steps before the last are those of the
    full run, so the count is the full run's)."""
    window = PROBE_WINDOW
    while True:
        probe_span = min(span, max(t_push, 0.0) + window)
        probe = _run(state, feet, contact, next_leg, par, packed, probe_span, sample_dt, 0, rtol,
                     atol, cap)  # fmt: skip
        hits = np.flatnonzero(probe["sections"][0] >= t_push)
        if hits.size:
            return int(hits[0]) + 1
        if probe_span >= span or probe["status"] != eng.STATUS_COMPLETED:
            return 0
        window *= 4.0


def _splice(pieces, status, t_end, sample_dt, references) -> dict:
    """One raw result (as `_run` returns) from the segments of a pushed run."""
    block = np.concatenate([raw["block"] for _, _, raw in pieces], axis=1)
    block[_samples.T] = np.arange(block.shape[1]) * sample_dt  # the grid t = k sample_dt
    events = [
        np.concatenate([raw["events"][j] + (t0 if j == 0 else 0) for t0, _, raw in pieces])
        for j in range(5)
    ]
    sections = [
        np.concatenate([raw["sections"][j] + (t0 if j == 0 else 0) for t0, _, raw in pieces])
        for j in range(4)
    ]
    return {
        "status": status,
        "t_end": t_end,
        "block": block,
        "contact": np.concatenate([raw["contact"] for _, _, raw in pieces], axis=1),
        "events": tuple(events),
        "sections": tuple(sections),
        "phase_time": np.sum([raw["phase_time"] for _, _, raw in pieces], axis=0),
        "final": pieces[-1][2]["final"],
        "references": references,
    }


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _energy_drift(total: np.ndarray, references: list[tuple[int, float]]) -> float:
    """J, max |E(t) - E_ref| over the samples, E_ref the energy at the start of each segment
    between pushes (E(0) before the first: a push changes the energy, so the drift is measured
    per segment, not across the jump)."""
    bounds = [(0, float(total[0]))] + [(k, e) for k, e in references if k < len(total)]
    drift = 0.0
    for j, (k, ref) in enumerate(bounds):
        part = total[k : bounds[j + 1][0] if j + 1 < len(bounds) else len(total)]
        if len(part):
            drift = max(drift, float(part.max() - ref), float(ref - part.min()))
    return drift


def _assemble(params, start, duration, sample_dt, raw, ground=FLAT, pushes=()) -> Trajectory:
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
    sec_t, sec_state, sec_leg = raw["sections"][:3]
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
        energy_drift=_energy_drift(total, raw.get("references", [])),
        peak_vertical_force_leg_1=float(legs[0].force_y.max() / bw),
        peak_vertical_force_leg_2=float(legs[1].force_y.max() / bw),
        end_time=t_end,
    )
    return Trajectory(
        params=params, start=start, duration=duration, sample_dt=sample_dt,
        t=t, x=x, y=y, dx=dx, dy=dy,
        legs=(legs[0], legs[1]), energy=energy, phase=phase, events=events, vlo=vlo,
        status=_STATUS_NAMES[raw["status"]], gait=classify_gait(pt, len(touchdowns)),
        metrics=metrics, ground=ground, pushes=tuple(pushes),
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
