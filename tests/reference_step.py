"""An independent VLO step map of the walker, written only with SciPy's `solve_ivp` (DOP853,
rtol = atol = 1e-10, terminal directional events), phase by phase: single support on leg 1 until
leg 2 touches down, double support until leg 1 takes off, single support on leg 2 until the mass
passes over foot 2 (VLO). It restates the model's rules and shares no physics with `walker_core`
(only the integer outcome codes of `walker_core._gait_kernels`, so that the gait search source can
be driven by it: `gk.bind(scipy_vlo_step)`, see `benchmarks/bench_gaits.py`).

`scipy_vlo_step(par, energy, y, dy, rtol, atol) -> (outcome, y', dy', dx', duration, length,
flight_time, double_support_time)`, the contract of `walker_core._gait_kernels.vlo_step`;
`rtol`/`atol` are ignored (fixed at 1e-10). A step with a flight phase stops at take-off as
"running" (the search treats every non-"ok" step alike).

`scipy_fixed_point` (Newton on this map) and `scipy_multipliers` (central differences of this map)
give the tests expected gait values that do not come from the project's own search.
"""

from __future__ import annotations

import math

import numpy as np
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
    # energy at VLO (stance leg vertical, length y): kinetic + m g y + spring
    v2 = 2.0 * (energy - m * g * y - 0.5 * k * (l0 - y) ** 2) / m - dy * dy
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


def _vlo_pair(par, energy, y, dy):
    r = scipy_vlo_step(par, energy, y, dy)
    if r[0] != gk.OK:
        raise ValueError(f"the scipy step from (y={y!r}, dy={dy!r}) is not a walking step: {r}")
    return np.array([r[1], r[2]])


def scipy_fixed_point(par, energy, y, dy, tol=1e-9, max_iter=12):
    """Newton on P(s) - s = 0 of the scipy map from (y, dy), forward-difference Jacobian
    (h = 1e-6). Returns (y*, dy*, the scipy step from there)."""
    s = np.array([y, dy], dtype=float)
    h = 1e-6
    for _ in range(max_iter):
        f = _vlo_pair(par, energy, *s) - s
        if np.hypot(*f) < tol:
            return float(s[0]), float(s[1]), scipy_vlo_step(par, energy, *s)
        jac = np.empty((2, 2))
        for col in range(2):
            e = np.zeros(2)
            e[col] = h
            jac[:, col] = (_vlo_pair(par, energy, *(s + e)) - (s + e) - f) / h
        s = s - np.linalg.solve(jac, f)
    raise ValueError(f"Newton on the scipy map did not converge from (y={y!r}, dy={dy!r})")


def scipy_multipliers(par, energy, y, dy, h=3e-4):
    """Both eigenvalues of the scipy map's Jacobian at (y, dy), largest modulus first: central
    differences at steps h and h/2 combined by Richardson extrapolation (the O(h^2) error of
    plain central differences is ~1e-5 at h = 1e-4 here)."""
    s = np.array([y, dy])

    def central(hh):
        jac = np.empty((2, 2))
        for col in range(2):
            e = np.zeros(2)
            e[col] = hh
            jac[:, col] = (_vlo_pair(par, energy, *(s + e)) - _vlo_pair(par, energy, *(s - e))) / (
                2 * hh
            )
        return jac

    jac = (4.0 * central(0.5 * h) - central(h)) / 3.0
    ev = np.linalg.eigvals(jac)
    return sorted((complex(v) for v in ev), key=lambda v: -abs(v))


def vlo_box(par, energy):
    """(y_lo, y_hi, dy_max(y)): the VLO states a gait can have, restated from the model: the
    stance leg vertical and shorter than l0, y above y_td - 0.15 l0 (the search's region), and
    dx^2 > 0 from the energy."""
    m, l0, k, g, y_td, _ = (float(v) for v in par)

    def dy_max(y):
        return math.sqrt(max(2.0 * (energy - m * g * y - 0.5 * k * (l0 - y) ** 2) / m, 0.0))

    ys = np.linspace(max(y_td - 0.15 * l0, 0.3 * l0), l0, 2001)[:-1]
    inside = ys[[dy_max(y) > 0.0 for y in ys]]
    if inside.size == 0:
        return math.nan, math.nan, dy_max
    return float(inside[0]), float(inside[-1]), dy_max


def scipy_outcomes(par, energy, n=9):
    """The scipy step's outcome from an n x n grid of VLO states over `vlo_box` (dy scaled by
    dy_max(y)): a list of (y, dy, outcome code, flight time)."""
    y_lo, y_hi, dy_max = vlo_box(par, energy)
    out = []
    if not math.isfinite(y_lo):
        return out
    for y in np.linspace(y_lo, y_hi, n + 2)[1:-1]:
        top = dy_max(y)
        for dy in np.linspace(-top, top, n + 2)[1:-1]:
            r = scipy_vlo_step(par, energy, float(y), float(dy))
            out.append((float(y), float(dy), r[0], r[6]))
    return out


def scipy_brute_force_gaits(par, energy, n=8):
    """Fixed points of the scipy map found by Newton from every walking state of an n x n grid
    over `vlo_box` (merged within 1e-6): a brute force that shares nothing with the search."""
    found = []
    for y, dy, code, _ in scipy_outcomes(par, energy, n):
        if code != gk.OK:
            continue
        try:
            fy, fdy, _ = scipy_fixed_point(par, energy, y, dy)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if not any(abs(fy - a) < 1e-6 and abs(fdy - b) < 1e-6 for a, b in found):
            found.append((fy, fdy))
    return found


def scipy_symmetric_gaits(par, energy, n=60):
    """Symmetric fixed points (dy = 0) of the scipy map: sign changes of dy' along dy = 0 over
    `vlo_box`, refined by bisection, kept when y' = y."""
    y_lo, y_hi, _ = vlo_box(par, energy)
    ys = np.linspace(y_lo, y_hi, n)
    vals = []
    for y in ys:
        r = scipy_vlo_step(par, energy, float(y), 0.0)
        vals.append(r[2] if r[0] == gk.OK else math.nan)
    found = []
    for a, b, fa, fb in zip(ys, ys[1:], vals, vals[1:], strict=False):
        if not (math.isfinite(fa) and math.isfinite(fb)) or (fa > 0) == (fb > 0):
            continue
        for _ in range(60):
            mid = 0.5 * (a + b)
            r = scipy_vlo_step(par, energy, float(mid), 0.0)
            if r[0] != gk.OK:
                break
            if (r[2] > 0) == (fa > 0):
                a, fa = mid, r[2]
            else:
                b = mid
        r = scipy_vlo_step(par, energy, float(a), 0.0)
        if r[0] == gk.OK and abs(r[1] - a) < 1e-6:
            fy, fdy, _ = scipy_fixed_point(par, energy, float(a), 0.0)
            found.append((fy, fdy))
    return found


def scipy_attractor(par, energy, y, dy, steps=200):
    """Where forward iteration of the scipy map from (y, dy) settles, polished by Newton."""
    s = (y, dy)
    for _ in range(steps):
        s = tuple(_vlo_pair(par, energy, *s))
    fy, fdy, _ = scipy_fixed_point(par, energy, *s)
    return fy, fdy


def scipy_gait(par, energy, y, dy):
    """A gait's numbers from the scipy map at the fixed point (y, dy): a dict with y, dy, dx,
    step_duration, step_length, double_support_fraction, eigenvalues, spectral_radius."""
    r = scipy_vlo_step(par, energy, y, dy)
    ev = scipy_multipliers(par, energy, y, dy)
    return {
        "y": y, "dy": dy, "dx": r[3], "step_duration": r[4], "step_length": float(r[5]),
        "double_support_fraction": float(r[7] / r[4]), "eigenvalues": ev,
        "spectral_radius": abs(ev[0]),
    }  # fmt: skip
