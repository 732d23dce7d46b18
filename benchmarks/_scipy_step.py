"""Reference step map for the gait benchmark: the VLO return map integrated with scipy's
`solve_ivp` (DOP853, rtol = atol = 1e-10, terminal events), phase by phase.

Same contract as `walker_core._gait_kernels.vlo_step`:
`scipy_vlo_step(par, energy, y, dy, rtol, atol) -> (outcome, y', dy', dx', duration, length,
flight_time, double_support_time)`. `rtol`/`atol` are ignored (fixed at 1e-10). A step with a
flight phase stops at take-off as "running" (the search treats every non-"ok" step alike).
"""

from __future__ import annotations

import math

from scipy.integrate import solve_ivp

from walker_core import _gait_kernels as gk

TOL = 1e-10
NAN = math.nan


def _event(fn, direction):
    fn.terminal = True
    fn.direction = direction
    return fn


def scipy_vlo_step(par, energy, y, dy, rtol=TOL, atol=TOL):
    m, l0, k, g, y_td, reach = (float(v) for v in par)
    fail = (gk.INVALID, NAN, NAN, NAN, 0.0, NAN, 0.0, 0.0)
    v2 = gk.speed_squared(par, energy, 0.0, y, dy)
    if y <= 0.0 or y >= l0 or not v2 > 0.0:
        return fail
    feet = [0.0, NAN]

    def rhs_factory(legs):
        def rhs(t, s):
            x, yy, vx, vy = s
            ax = 0.0
            ay = -g
            for i in legs:
                rx = x - feet[i]
                length = math.sqrt(rx * rx + yy * yy)
                f = k * (l0 - length) / (m * length)
                ax += f * rx
                ay += f * yy
            return [vx, vy, ax, ay]

        return rhs

    def leg_length(i):
        return lambda t, s: math.hypot(s[0] - feet[i], s[1]) - l0

    touchdown = _event(lambda t, s: s[1] - y_td, -1)
    fall = _event(lambda t, s: s[1], -1)
    reverse = _event(lambda t, s: s[2], -1)
    vlo2 = _event(lambda t, s: s[0] - feet[1], 1)
    off1 = _event(leg_length(0), 1)
    off2 = _event(leg_length(1), 1)

    t = 0.0
    s = [0.0, y, math.sqrt(v2), dy]
    double = 0.0
    # phase 1: single support on leg 1 until touchdown of leg 2
    sol = solve_ivp(rhs_factory((0,)), (t, 10.0), s, method="DOP853", rtol=TOL, atol=TOL,
                    events=[touchdown, off1, fall, reverse])  # fmt: skip
    which = [i for i, e in enumerate(sol.t_events) if len(e)]
    if not which:
        return (gk.NO_SECTION, NAN, NAN, NAN, 10.0, NAN, 0.0, 0.0)
    e = which[0]
    t, s = sol.t_events[e][0], sol.y_events[e][0]
    if e == 1:
        return (gk.RUNNING, NAN, NAN, NAN, t, NAN, 1.0, 0.0)
    if e == 2:
        return (gk.FELL, NAN, NAN, NAN, t, NAN, 0.0, 0.0)
    if e == 3:
        return (gk.REVERSED, NAN, NAN, NAN, t, NAN, 0.0, 0.0)
    feet[1] = s[0] + reach
    t_td = t
    # phase 2: double support until leg 1 takes off
    sol = solve_ivp(rhs_factory((0, 1)), (t, 10.0), s, method="DOP853", rtol=TOL, atol=TOL,
                    events=[off1, off2, fall, reverse])  # fmt: skip
    which = [i for i, e in enumerate(sol.t_events) if len(e)]
    if not which or which[0] != 0:
        code = {2: gk.FELL, 3: gk.REVERSED}.get(which[0] if which else -1, gk.NO_SECTION)
        return (code, NAN, NAN, NAN, t, NAN, 0.0, 0.0)
    t, s = sol.t_events[0][0], sol.y_events[0][0]
    double = t - t_td
    # phase 3: single support on leg 2 until VLO
    sol = solve_ivp(rhs_factory((1,)), (t, 10.0), s, method="DOP853", rtol=TOL, atol=TOL,
                    events=[vlo2, touchdown, off2, fall, reverse])  # fmt: skip
    which = [i for i, e in enumerate(sol.t_events) if len(e)]
    if not which or which[0] != 0:
        first = which[0] if which else -1
        code = {1: gk.NO_SECTION, 2: gk.RUNNING, 3: gk.FELL, 4: gk.REVERSED}.get(
            first, gk.NO_SECTION
        )
        return (code, NAN, NAN, NAN, t, NAN, 1.0 if code == gk.RUNNING else 0.0, double)
    t, s = sol.t_events[0][0], sol.y_events[0][0]
    return (gk.OK, float(s[1]), float(s[3]), float(s[2]), float(t), feet[1], 0.0, double)
