"""The hybrid (phase-switching) integration loop of the walker (compiled).

Owns the phase logic: which legs stand on the ground, where their feet are, which swinging leg
touches down next, and what happens at each event. Events are located by bracketing on the
step's 7th-order interpolant (checked every `SCAN_SPACING` seconds inside each step, so two sign
changes in one step are not missed) and Illinois root finding to `EVENT_TIME_TOLERANCE`.

The ground is a packed profile `ground` (3, n + 1) (see `walker_core.ground`): row 0 the n
edges (sorted, then +inf), row 1 the height of each of the n + 1 segments (segment i is
edges[i-1] <= x < edges[i]), row 2 the lowest height from each segment on. The touchdown event
is the swinging tip's height above the ground under it and the fall event the mass's height
above the ground under it; both are smooth between edges, and each edge crossing (of the tip,
and of the mass) is an event of its own, so no located event straddles a discontinuity. On flat
ground (no edges) the two edge events are not even scanned: the loop is the flat-ground one.

Event ids (`EVENT_*`) and status codes (`STATUS_*`) are the contract with `simulate.py` and
`return_map.py`.
"""

from __future__ import annotations

import math
import types

import numpy as np

from ._integrator import (
    build_dense,
    build_dense_flat,
    dense_eval,
    rk_step,
    rk_step_flat,
    step_factor,
)
from ._jit import njit
from ._samples import N_ROWS, write_sample
from .dynamics import REST_LENGTH, TOUCHDOWN_HEIGHT, TOUCHDOWN_REACH, acceleration

EVENT_TOUCHDOWN = 0
EVENT_TAKEOFF_1 = 1
EVENT_TAKEOFF_2 = 2
EVENT_FALL = 3
EVENT_REVERSE = 4
EVENT_SECTION = 5
EVENT_FLIGHT_APEX = 6  # both legs off the ground, dy: + to - (checks that a touchdown can happen)
N_FLAT_EVENT_FUNCTIONS = 7  # the events that exist on flat ground
EVENT_TIP_EDGE = 7  # the swinging leg's tip passes the next edge of the ground (x + reach: - to +)
EVENT_MASS_EDGE = 8  # the mass passes the next edge of the ground (x: - to +)
N_EVENT_FUNCTIONS = 9
HAS_EDGES = True  # (bound per compiled specialisation of `_run`, see `_specialise`)
N_FUNCS = N_EVENT_FUNCTIONS

KIND_TOUCHDOWN = 0
KIND_TAKEOFF = 1

SECTION_NONE = 0
SECTION_VLO = 1  # single support, mass passes over the stance foot (x - foot: - to +)
SECTION_APEX = 2  # single support, top of the arc (dy: + to -)
SECTION_FLIGHT_APEX = 3  # flight (both legs off the ground), top of the arc (dy: + to -)

STATUS_COMPLETED = 0
STATUS_FELL = 1
STATUS_REVERSED = 2
STATUS_SECTION_REACHED = 3
STATUS_EVENT_LIMIT = 4
STATUS_INTEGRATION_FAILED = 5
STATUS_TRIPPED = 6  # the swinging tip (not below the ground) met the riser of a step up

# rows of a packed ground profile, and the state of the ground under the tip and the mass (gs)
GROUND_EDGE, GROUND_HEIGHT, GROUND_LOWEST_AHEAD = 0, 1, 2
GS_TIP_HEIGHT, GS_MASS_HEIGHT, GS_TIP_EDGE, GS_MASS_EDGE = 0, 1, 2, 3

SCAN_SPACING = 0.01  # s, event functions are checked on the interpolant at most this far apart
EVENT_TIME_TOLERANCE = 1e-13  # s
MAX_STEP = 0.1  # s, cap on the integrator step (event functions are also scanned inside steps)


@njit(cache=True)
def flat_ground():
    """The packed profile of flat ground at height 0 (no edges)."""
    ground = np.empty((3, 1))
    ground[GROUND_EDGE, 0] = np.inf
    ground[GROUND_HEIGHT, 0] = 0.0
    ground[GROUND_LOWEST_AHEAD, 0] = 0.0
    return ground


@njit(cache=True)
def segment_of(ground, x):
    """Index of the ground segment holding x (the number of edges <= x)."""
    lo = 0
    hi = ground.shape[1] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if ground[GROUND_EDGE, mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _event_values(s, feet, contact, par, gs, out):
    if HAS_EDGES:
        out[EVENT_TOUCHDOWN] = s[1] - par[TOUCHDOWN_HEIGHT] - gs[GS_TIP_HEIGHT]
        for i in range(2):
            rx = s[0] - feet[i]
            ry = s[1] - feet[2 + i]
            out[EVENT_TAKEOFF_1 + i] = math.sqrt(rx * rx + ry * ry) - par[REST_LENGTH]
        out[EVENT_FALL] = s[1] - gs[GS_MASS_HEIGHT]
        out[EVENT_TIP_EDGE] = s[0] + par[TOUCHDOWN_REACH] - gs[GS_TIP_EDGE]
        out[EVENT_MASS_EDGE] = s[0] - gs[GS_MASS_EDGE]
    else:  # flat ground at height 0: the feet are at height 0
        out[EVENT_TOUCHDOWN] = s[1] - par[TOUCHDOWN_HEIGHT]
        for i in range(2):
            rx = s[0] - feet[i]
            out[EVENT_TAKEOFF_1 + i] = math.sqrt(rx * rx + s[1] * s[1]) - par[REST_LENGTH]
        out[EVENT_FALL] = s[1]
    out[EVENT_REVERSE] = s[2]
    out[EVENT_FLIGHT_APEX] = s[3]
    if contact[0] + contact[1] == 1:
        stance = 0 if contact[0] else 1
        out[EVENT_SECTION] = s[0] - feet[stance]
    else:
        out[EVENT_SECTION] = 0.0


@njit(cache=True)
def _active(eid, contact, section):
    n = contact[0] + contact[1]
    if eid == EVENT_TOUCHDOWN:
        return n < 2
    if eid == EVENT_TAKEOFF_1:
        return contact[0] == 1
    if eid == EVENT_TAKEOFF_2:
        return contact[1] == 1
    if eid == EVENT_SECTION:
        if section == SECTION_FLIGHT_APEX:
            return n == 0
        return section != SECTION_NONE and n == 1
    if eid == EVENT_FLIGHT_APEX:
        return n == 0
    if eid == EVENT_TIP_EDGE:
        return n < 2
    return True


@njit(cache=True)
def _rising(eid, section):
    if eid == EVENT_TAKEOFF_1 or eid == EVENT_TAKEOFF_2:
        return True
    if eid == EVENT_TIP_EDGE or eid == EVENT_MASS_EDGE:
        return True
    if eid == EVENT_SECTION:
        return section == SECTION_VLO
    return False


@njit(cache=True)
def _crossed(rising, a, b):
    if rising:
        return a < 0.0 and b >= 0.0
    return a > 0.0 and b <= 0.0


def _values(s, feet, contact, par, gs, section, out):
    _event_values(s, feet, contact, par, gs, out)
    if section == SECTION_APEX or section == SECTION_FLIGHT_APEX:
        out[EVENT_SECTION] = s[3]


def _locate(eid, section, s, F, h, feet, contact, par, gs, a, b, ga, gb, tmp, vals):
    """Illinois root finding of event eid on the interpolant in theta in [a, b].

    ga lies before the surface and gb on or past it; returns the theta on the far side.
    """
    side = 0
    for _ in range(200):
        if (b - a) * h <= EVENT_TIME_TOLERANCE:
            break
        m = b - gb * (b - a) / (gb - ga)
        if not (a < m < b):
            m = 0.5 * (a + b)
        dense_eval(s, F, m, tmp)
        _values(tmp, feet, contact, par, gs, section, vals)
        gm = vals[eid]
        if _crossed(_rising(eid, section), ga, gm):
            b = m
            gb = gm
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a = m
            ga = gm
            if side == 1:
                gb *= 0.5
            side = 1
    return b


def _run(
    s0,
    feet0,
    contact0,
    next_leg0,
    par,
    ground,
    t_end,
    sample_dt,
    block,
    sample_contact,
    ev_t,
    ev_kind,
    ev_leg,
    ev_foot,
    ev_state,
    section,
    stop_after_sections,
    sec_t,
    sec_state,
    sec_foot,
    sec_leg,
    phase_time,
    final_state,
    rtol,
    atol,
    h_max,
    max_steps,
):
    """Integrate from s0 until t_end, a terminal event, or the requested section crossing
    (compiled twice by `_specialise`: `run_flat` and `run_ground`; call `run`).

    feet0: the x of both feet (m); a foot stands on the ground under it (its height is taken
    from `ground`, the packed profile: `flat_ground()` for flat ground). Writes uniform
    samples (`block` (N_ROWS, n) and `sample_contact` (2, n), see `_samples`),
    events, section crossings, the time spent in flight / single / double support
    (`phase_time`) and the final [x, y, dx, dy, foot1, foot2, contact1, contact2, attempted
    steps] (`final_state`). Returns (status, t_final, n_events, n_sections, n_samples_written).
    """
    s = s0.copy()
    feet = np.empty(4)
    for i in range(2):
        feet[i] = feet0[i]
        feet[2 + i] = ground[GROUND_HEIGHT, segment_of(ground, feet0[i])]
    contact = contact0.copy()
    next_leg = next_leg0
    reach = par[TOUCHDOWN_REACH]
    gs = np.empty(4)
    tip_seg = segment_of(ground, s[0] + reach)
    mass_seg = segment_of(ground, s[0])
    gs[GS_TIP_HEIGHT] = ground[GROUND_HEIGHT, tip_seg]
    gs[GS_TIP_EDGE] = ground[GROUND_EDGE, tip_seg]
    gs[GS_MASS_HEIGHT] = ground[GROUND_HEIGHT, mass_seg]
    gs[GS_MASS_EDGE] = ground[GROUND_EDGE, mass_seg]
    f = np.empty(4)
    acceleration(s, feet, contact, par, f)
    K = np.empty((16, 4))
    F = np.empty((7, 4))
    s_new = np.empty(4)
    tmp = np.empty(4)
    g_prev = np.empty(N_EVENT_FUNCTIONS)
    g_a = np.empty(N_EVENT_FUNCTIONS)
    g_b = np.empty(N_EVENT_FUNCTIONS)
    vals = np.empty(N_EVENT_FUNCTIONS)
    _values(s, feet, contact, par, gs, section, g_prev)

    n_samples = block.shape[1]
    cap_events = ev_t.shape[0]
    cap_sections = sec_t.shape[0]
    k = 0
    if n_samples > 0:
        write_sample(block, sample_contact, 0, 0.0, s, feet, contact, par)
        k = 1
    t = 0.0
    t_phase = 0.0
    h = min(1e-3, h_max)
    n_events = 0
    n_sections = 0
    status = STATUS_COMPLETED
    rejected = False
    steps = 0
    tip_y = s[1] - par[TOUCHDOWN_HEIGHT]
    if (
        contact[0] + contact[1] == 0
        and s[3] <= 0.0
        and tip_y < ground[GROUND_LOWEST_AHEAD, tip_seg]
    ):
        status = STATUS_FELL  # starts at or past a flight apex below every ground ahead
        t_end = 0.0
    while t < t_end:
        steps += 1
        if steps > max_steps or h < 1e-14 * max(1.0, t):
            status = STATUS_INTEGRATION_FAILED
            break
        last = False
        if t + h >= t_end:
            h = t_end - t
            last = True
        err = rk_step(s, f, h, feet, contact, par, K, s_new, rtol, atol)
        if not (err <= 1.0):
            if not math.isfinite(err):
                err = 1e10
            h *= step_factor(err, True)
            rejected = True
            continue
        build_dense(s, s_new, h, feet, contact, par, K, F)
        # --- event scan on the interpolant ---
        found = -1
        theta_e = 2.0
        theta_a = 0.0
        for e in range(N_FUNCS):
            g_a[e] = g_prev[e]
        n_sub = max(2, int(math.ceil(h / SCAN_SPACING)))
        for sub in range(1, n_sub + 1):
            theta_b = sub / n_sub
            if sub == n_sub:
                _values(s_new, feet, contact, par, gs, section, g_b)
            else:
                dense_eval(s, F, theta_b, tmp)
                _values(tmp, feet, contact, par, gs, section, g_b)
            for e in range(N_FUNCS):
                if _active(e, contact, section) and _crossed(_rising(e, section), g_a[e], g_b[e]):
                    th = _locate(
                        e, section, s, F, h, feet, contact, par, gs, theta_a, theta_b,
                        g_a[e], g_b[e], tmp, vals,
                    )  # fmt: skip
                    if th < theta_e:
                        theta_e = th
                        found = e
            if found >= 0:
                break
            for e in range(N_FUNCS):
                g_a[e] = g_b[e]
            theta_a = theta_b
        if found < 0:
            t_new = t_end if last else t + h
            while k < n_samples and (k * sample_dt <= t_new or last):
                th = min(1.0, (k * sample_dt - t) / h)
                dense_eval(s, F, th, tmp)
                write_sample(block, sample_contact, k, k * sample_dt, tmp, feet, contact, par)
                k += 1
            t = t_new
            for j in range(4):
                s[j] = s_new[j]
                f[j] = K[12, j]
            for e in range(N_FUNCS):
                g_prev[e] = g_b[e]
            h *= step_factor(err, rejected)
            h = min(h, h_max)
            rejected = False
            continue
        # --- an event at theta_e ---
        t_e = t + theta_e * h
        while k < n_samples and k * sample_dt < t_e:
            dense_eval(s, F, (k * sample_dt - t) / h, tmp)
            write_sample(block, sample_contact, k, k * sample_dt, tmp, feet, contact, par)
            k += 1
        dense_eval(s, F, theta_e, s)
        t = t_e
        terminal = False
        if found == EVENT_TOUCHDOWN or found == EVENT_TAKEOFF_1 or found == EVENT_TAKEOFF_2:
            phase_time[contact[0] + contact[1]] += t - t_phase
            t_phase = t
            if n_events >= cap_events:
                status = STATUS_EVENT_LIMIT
                break
            if found == EVENT_TOUCHDOWN:
                if contact[0] + contact[1] == 1:
                    leg = 1 if contact[0] else 0
                else:
                    leg = next_leg
                feet[leg] = s[0] + reach
                feet[2 + leg] = gs[GS_TIP_HEIGHT]
                contact[leg] = 1
                kind = KIND_TOUCHDOWN
            else:
                leg = found - EVENT_TAKEOFF_1
                contact[leg] = 0
                if contact[0] + contact[1] == 0:
                    next_leg = 1 - leg
                if HAS_EDGES:  # a leg swings again: its tip is over this part of the ground
                    tip_seg = segment_of(ground, s[0] + reach)
                    gs[GS_TIP_HEIGHT] = ground[GROUND_HEIGHT, tip_seg]
                    gs[GS_TIP_EDGE] = ground[GROUND_EDGE, tip_seg]
                kind = KIND_TAKEOFF
            ev_t[n_events] = t
            ev_kind[n_events] = kind
            ev_leg[n_events] = leg + 1
            ev_foot[n_events] = feet[leg]
            for j in range(4):
                ev_state[n_events, j] = s[j]
            n_events += 1
        elif found == EVENT_FALL:
            status = STATUS_FELL
            terminal = True
        elif found == EVENT_REVERSE:
            status = STATUS_REVERSED
            terminal = True
        elif found == EVENT_FLIGHT_APEX:
            # From a flight apex on, the swinging leg's tip only goes down (and forward, dx > 0):
            # below every ground height from its segment on, no leg can ever touch down.
            if s[1] - par[TOUCHDOWN_HEIGHT] < ground[GROUND_LOWEST_AHEAD, tip_seg]:
                status = STATUS_FELL
                terminal = True
        elif found == EVENT_TIP_EDGE:
            new = tip_seg + 1
            top = ground[GROUND_HEIGHT, new]
            tip_y = s[1] - par[TOUCHDOWN_HEIGHT]
            if top > gs[GS_TIP_HEIGHT] and gs[GS_TIP_HEIGHT] <= tip_y < top:
                # the tip, not below the ground it was over, meets the riser below its top
                status = STATUS_TRIPPED
                terminal = True
            else:
                tip_seg = new
                gs[GS_TIP_HEIGHT] = top
                gs[GS_TIP_EDGE] = ground[GROUND_EDGE, new]
        elif found == EVENT_MASS_EDGE:
            new = mass_seg + 1
            if s[1] <= ground[GROUND_HEIGHT, new]:
                status = STATUS_FELL  # the mass meets the riser of a step up
                terminal = True
            else:
                mass_seg = new
                gs[GS_MASS_HEIGHT] = ground[GROUND_HEIGHT, new]
                gs[GS_MASS_EDGE] = ground[GROUND_EDGE, new]
        else:
            if n_sections < cap_sections:
                sec_t[n_sections] = t
                for j in range(4):
                    sec_state[n_sections, j] = s[j]
                sec_foot[n_sections] = feet[0] if contact[0] else feet[1]
                sec_leg[n_sections] = 1 if contact[0] else 2
                n_sections += 1
            if stop_after_sections > 0 and n_sections >= stop_after_sections:
                status = STATUS_SECTION_REACHED
                terminal = True
        if terminal:
            break
        acceleration(s, feet, contact, par, f)
        _values(s, feet, contact, par, gs, section, g_prev)
        if found < N_FLAT_EVENT_FUNCTIONS:  # an edge event moved on to the next edge instead
            g_prev[found] = 0.0
        if found == EVENT_TOUCHDOWN:
            g_prev[EVENT_TAKEOFF_1 + leg] = 0.0
        rejected = False
    phase_time[contact[0] + contact[1]] += t - t_phase
    for j in range(4):
        final_state[j] = s[j]
    final_state[4] = feet[0]
    final_state[5] = feet[1]
    final_state[6] = contact[0]
    final_state[7] = contact[1]
    final_state[8] = steps
    return status, t, n_events, n_sections, k


def _specialise(has_edges: bool):
    """`_run` compiled for flat ground at height 0 (has_edges False: the flat-ground loop of
    7 event functions, bit for bit and as fast as before ground existed) or for any profile."""
    tag = "ground" if has_edges else "flat"

    def clone(fn, **bindings):
        scope = dict(fn.__globals__)
        scope.update(bindings)
        copy = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = f"{fn.__qualname__}_{tag}"  # its own numba cache entry
        copy.__doc__ = fn.__doc__
        return njit(cache=True)(copy)

    n_funcs = N_EVENT_FUNCTIONS if has_edges else N_FLAT_EVENT_FUNCTIONS
    events = clone(_event_values, HAS_EDGES=has_edges)
    values = clone(_values, _event_values=events)
    locate = clone(_locate, _values=values)
    kernel = {} if has_edges else {"rk_step": rk_step_flat, "build_dense": build_dense_flat}
    return clone(_run, _values=values, _locate=locate, HAS_EDGES=has_edges, N_FUNCS=n_funcs,
                 **kernel)  # fmt: skip


run_flat = _specialise(False)
run_ground = _specialise(True)


@njit(cache=True)
def run(
    s0, feet0, contact0, next_leg0, par, ground, t_end, sample_dt, block, sample_contact,
    ev_t, ev_kind, ev_leg, ev_foot, ev_state, section, stop_after_sections,
    sec_t, sec_state, sec_foot, sec_leg, phase_time, final_state, rtol, atol, h_max, max_steps,
):  # fmt: skip
    """Integrate from s0 until t_end, a terminal event, or the requested section crossing, over
    the packed ground profile `ground` (`flat_ground()` for flat ground). See `_run`."""
    if ground.shape[1] == 1 and ground[GROUND_HEIGHT, 0] == 0.0:
        return run_flat(
            s0, feet0, contact0, next_leg0, par, ground, t_end, sample_dt, block,
            sample_contact, ev_t, ev_kind, ev_leg, ev_foot, ev_state, section,
            stop_after_sections, sec_t, sec_state, sec_foot, sec_leg, phase_time, final_state,
            rtol, atol, h_max, max_steps,
        )  # fmt: skip
    return run_ground(
        s0, feet0, contact0, next_leg0, par, ground, t_end, sample_dt, block,
        sample_contact, ev_t, ev_kind, ev_leg, ev_foot, ev_state, section,
        stop_after_sections, sec_t, sec_state, sec_foot, sec_leg, phase_time, final_state,
        rtol, atol, h_max, max_steps,
    )  # fmt: skip


@njit(cache=True)
def run_to_section(s0, feet0, contact0, next_leg0, par, section, crossings, t_max, rtol, atol):
    """Integrate on flat ground without samples until the `crossings`-th crossing of `section`
    (or a failure).

    Returns (status, t, state_at_crossing (4,), stance foot, stance leg (1/2), touchdowns,
    phase_time (3,)). status is STATUS_SECTION_REACHED on success. Callable from compiled code.
    """
    return run_to_section_on(s0, feet0, contact0, next_leg0, par, flat_ground(), section,
                             crossings, t_max, rtol, atol)  # fmt: skip


@njit(cache=True)
def run_to_section_on(s0, feet0, contact0, next_leg0, par, ground, section, crossings, t_max,
                      rtol, atol):  # fmt: skip
    """`run_to_section` over the packed ground profile `ground`."""
    empty_block = np.empty((N_ROWS, 0))
    empty_c = np.empty((2, 0), dtype=np.int8)
    cap = 64 + 8 * crossings
    ev_t = np.empty(cap)
    ev_kind = np.empty(cap, dtype=np.int8)
    ev_leg = np.empty(cap, dtype=np.int8)
    ev_foot = np.empty(cap)
    ev_state = np.empty((cap, 4))
    sec_t = np.empty(crossings)
    sec_state = np.empty((crossings, 4))
    sec_foot = np.empty(crossings)
    sec_leg = np.empty(crossings, dtype=np.int8)
    phase_time = np.zeros(3)
    final = np.empty(9)
    status, t, n_ev, n_sec, _ = run(
        s0, feet0, contact0, next_leg0, par, ground, t_max, 1.0, empty_block, empty_c,
        ev_t, ev_kind, ev_leg, ev_foot, ev_state, section, crossings,
        sec_t, sec_state, sec_foot, sec_leg, phase_time, final, rtol, atol, MAX_STEP, 10_000_000,
    )  # fmt: skip
    touchdowns = 0
    for i in range(n_ev):
        if ev_kind[i] == KIND_TOUCHDOWN:
            touchdowns += 1
    out = np.empty(4)
    foot = np.nan
    leg = 0
    if n_sec > 0:
        for j in range(4):
            out[j] = sec_state[n_sec - 1, j]
        foot = sec_foot[n_sec - 1]
        leg = sec_leg[n_sec - 1]
    else:
        for j in range(4):
            out[j] = final[j]
    return status, t, out, foot, leg, touchdowns, phase_time
