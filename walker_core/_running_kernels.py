"""Compiled running return map and the period-1 running-gait search (numba).

Section: the apex of a flight phase (both legs off the ground, dy crosses 0 going down,
`_engine.SECTION_FLIGHT_APEX`). At fixed energy E the section state is the apex height y alone
(dy = 0, dx = sqrt(2 (E - m g y) / m)), so the running return map P is 1-D, defined for
l0 sin(alpha) < y < E / (m g).

One step: ballistic descent from the apex to the touchdown height (exact parabola, no
integration), touchdown of the next leg at y = l0 sin(alpha) with its foot l0 cos(alpha) ahead,
stance, take-off, flight up to the next apex (integrated by `_engine.run_to_section`). A step
whose stance has a second touchdown (double support) is not a period-1 running step: "mixed".

Outcome codes index `OUTCOMES`.
"""

from __future__ import annotations

import math

import numpy as np

from . import _engine as eng
from ._jit import njit
from .dynamics import GRAVITY, MASS, TOUCHDOWN_HEIGHT, TOUCHDOWN_REACH

OUTCOMES = (
    "ok", "fell", "reversed", "mixed", "no_section", "event_limit", "integration_failed",
    "invalid_start",
)  # fmt: skip
OK, FELL, REVERSED, MIXED, NO_SECTION, EVENT_LIMIT, INTEGRATION_FAILED, INVALID = range(8)

STEP_TIME_LIMIT = 10.0  # s, a step that has not reached the next flight apex by then: no_section
MAX_GAITS = 16
# columns of the search output
COL_Y, COL_DX, COL_DURATION, COL_LENGTH, COL_STANCE, COL_FLIGHT, COL_RESIDUAL = range(7)
N_COLS = 7
EDGE_BISECTIONS = 12  # halvings towards the edge of the region where the next apex is reached
ISLAND_BISECTIONS = 8  # halvings looking for usable steps between two different failures


@njit(cache=True)
def apex_speed_squared(par, energy, y):
    """dx^2 (m^2/s^2) at a flight apex of height y (dy = 0, no leg compressed); < 0 if E is too
    low."""
    return 2.0 * (energy - par[MASS] * par[GRAVITY] * y) / par[MASS]


@njit(cache=True)
def running_step(par, energy, y, rtol, atol):
    """From a flight apex at height y (x = 0) to the next flight apex.

    Returns (outcome, y', dx', duration, length (x' - x), stance time, flight time, touchdowns,
    double-support time, take-off angle (rad, between the ground behind the foot and the leg;
    equal to alpha when the stance is time-symmetric)).
    y' and dx' are finite when the next apex was reached: for "ok" and for "fell" at an apex below
    the touchdown height (the next step cannot touch down); NaN otherwise.
    """
    nan = math.nan
    g = par[GRAVITY]
    y_td = par[TOUCHDOWN_HEIGHT]
    v2 = apex_speed_squared(par, energy, y)
    if not (y > y_td) or not v2 > 0.0:
        return INVALID, nan, nan, 0.0, nan, 0.0, 0.0, 0, 0.0, nan
    dx = math.sqrt(v2)
    drop = y - y_td
    t_down = math.sqrt(2.0 * drop / g)
    s = np.array([0.0, y_td, dx, -g * t_down])
    feet = np.zeros(2)
    feet[1] = par[TOUCHDOWN_REACH]
    contact = np.zeros(2, dtype=np.int64)
    contact[1] = 1  # leg 2 has just touched down
    status, t, st, _, _, touchdowns, pt = eng.run_to_section(
        s, feet, contact, 0, par, eng.SECTION_FLIGHT_APEX, 1, STEP_TIME_LIMIT, rtol, atol
    )
    duration = t_down + t
    stance = pt[1] + pt[2]
    flight = t_down + pt[0]
    double = pt[2]
    if status != eng.STATUS_SECTION_REACHED:
        if touchdowns > 0 or double > 0.0:
            code = MIXED
        elif status == eng.STATUS_FELL:
            code = FELL
        elif status == eng.STATUS_REVERSED:
            code = REVERSED
        elif status == eng.STATUS_EVENT_LIMIT:
            code = EVENT_LIMIT
        elif status == eng.STATUS_INTEGRATION_FAILED:
            code = INTEGRATION_FAILED
        else:
            code = NO_SECTION
        return code, nan, nan, duration, nan, stance, flight, 1 + touchdowns, double, nan
    if touchdowns > 0 or double > 0.0:
        return MIXED, nan, nan, duration, nan, stance, flight, 1 + touchdowns, double, nan
    # take-off state from the flight parabola back from the apex: y_to = y' - dy_to^2 / (2 g)
    t_up = pt[0]
    y_to = st[1] - 0.5 * g * t_up * t_up
    x_to = st[0] - st[2] * t_up
    takeoff = math.atan2(y_to, x_to - feet[1])  # = alpha for a time-symmetric stance
    code = OK if st[1] > y_td else FELL
    return (code, st[1], st[2], duration, dx * t_down + st[0], stance, flight, 1, double,
            takeoff)  # fmt: skip


@njit(cache=True)
def _residual(par, energy, y, rtol):
    """(usable, P(y) - y): usable when the next apex was reached (ok, or fell at that apex)."""
    o, y1, _, _, _, _, _, _, _, _ = running_step(par, energy, y, rtol, rtol)
    if (o == OK or o == FELL) and math.isfinite(y1):
        return True, y1 - y
    return False, math.nan


@njit(cache=True)
def running_height_range(par, energy):
    """(y_lo, y_hi): the open interval of admissible flight-apex heights, l0 sin(alpha) < y <
    E / (m g), pulled in by 1e-9 of its width; (0, 0) if it is empty."""
    y_lo = par[TOUCHDOWN_HEIGHT]
    y_hi = energy / (par[MASS] * par[GRAVITY])
    if y_hi <= y_lo:
        return 0.0, 0.0
    span = y_hi - y_lo
    return y_lo + 1e-9 * span, y_hi - 1e-9 * span


@njit(cache=True)
def _bracket(par, energy, a, b, ga, gb, rtol, tol):
    """Illinois root finding of P(y) - y on [a, b] (ga, gb of opposite signs) to |b - a| < tol.
    Returns (ok, y): ok is False if a point inside is not usable."""
    side = 0
    ym = a
    for _ in range(100):
        if b - a < tol:
            break
        ym = b - gb * (b - a) / (gb - ga)
        if not (a < ym < b):
            ym = 0.5 * (a + b)
        good, gm = _residual(par, energy, ym, rtol)
        if not good:
            return False, ym
        if gm == 0.0:
            return True, ym
        if (gm > 0.0) == (ga > 0.0):
            a = ym
            ga = gm
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b = ym
            gb = gm
            if side == -1:
                ga *= 0.5
            side = -1
    return True, a if abs(ga) < abs(gb) else b


@njit(cache=True)
def polish(par, energy, y, rtol, res_tol, out, max_step=1e-3):
    """Secant iteration on P(y) - y from y at rtol until |P(y) - y| < res_tol, giving up on a
    step longer than max_step (m); writes the fixed point row (COL_*) into out and returns
    True on success."""
    h = 1e-7
    good, g0 = _residual(par, energy, y, rtol)
    if not good:
        return False
    y_prev = y + h
    good, g_prev = _residual(par, energy, y_prev, rtol)
    if not good:
        y_prev = y - h
        good, g_prev = _residual(par, energy, y_prev, rtol)
        if not good:
            return False
    for _ in range(30):
        if abs(g0) < res_tol:
            o, y1, dx1, t, length, stance, flight, _, _, _ = running_step(par, energy, y, rtol,
                                                                           rtol)  # fmt: skip
            if o != OK:
                return False
            out[COL_Y] = y
            out[COL_DX] = dx1
            out[COL_DURATION] = t
            out[COL_LENGTH] = length
            out[COL_STANCE] = stance
            out[COL_FLIGHT] = flight
            out[COL_RESIDUAL] = abs(y1 - y)
            return True
        if g0 == g_prev:
            return False
        y_new = y - g0 * (y - y_prev) / (g0 - g_prev)
        if not math.isfinite(y_new) or abs(y_new - y) > max_step:
            return False
        good, g_new = _residual(par, energy, y_new, rtol)
        if not good:
            return False
        y_prev = y
        g_prev = g0
        y = y_new
        g0 = g_new
    return False


@njit(cache=True)
def _add(found, n, row, dedup_tol):
    for i in range(n):
        if abs(found[i, COL_Y] - row[COL_Y]) < dedup_tol:
            return n
    if n < found.shape[0]:
        for j in range(N_COLS):
            found[n, j] = row[j]
        return n + 1
    return n


@njit(cache=True)
def _edge(par, energy, good_y, good_g, bad_y, seed_rtol, brackets, n_br):
    """Bisect from a usable height (good_y, P - y = good_g) towards an unusable one (bad_y),
    EDGE_BISECTIONS times; a sign change met on the way is appended to `brackets`. Returns the
    new bracket count."""
    edge_y, edge_g = good_y, good_g
    for _ in range(EDGE_BISECTIONS):
        mid = 0.5 * (edge_y + bad_y)
        good, gm = _residual(par, energy, mid, seed_rtol)
        if good:
            if (gm > 0.0) != (edge_g > 0.0):
                lo_y, hi_y, lo_g, hi_g = edge_y, mid, edge_g, gm
                if lo_y > hi_y:
                    lo_y, hi_y, lo_g, hi_g = hi_y, lo_y, hi_g, lo_g
                brackets[n_br, 0] = lo_y
                brackets[n_br, 1] = hi_y
                brackets[n_br, 2] = lo_g
                brackets[n_br, 3] = hi_g
                return n_br + 1
            edge_y, edge_g = mid, gm
        else:
            bad_y = mid
    return n_br


@njit(cache=True)
def search_running(par, energy, n_scan, rtol, seed_rtol, res_tol, found, stats):
    """Every period-1 running gait: the zeros of P(y) - y on the admissible apex range.

    1. scan: n_scan heights from y_lo to y_hi (`running_height_range`), uniform in
       sqrt(y - y_lo) (in the touchdown speed: denser at low apexes, short flights), at
       seed_rtol; every sign change of P(y) - y between two neighbours whose next apex was
       reached is bracketed by Illinois root finding to 1e-9 m;
    2. edges: between a scan point whose next apex was reached and a neighbour whose was not, 12
       bisections towards the edge of that region; a sign change met on the way is bracketed
       (a fixed point next to the edge, e.g. where the walker starts to bounce backwards);
       islands: between two neighbours whose steps failed differently (e.g. "fell" and
       "reversed"), 8 bisections look for a step that reaches its next apex, and both edges of
       that island are searched the same way;
    3. dips: at every interior local minimum of |P(y) - y| among the scan points (no sign change
       on either side), successive parabolic interpolation (up to 8 steps) looks for a dip
       through zero between its neighbours (two close fixed points, e.g. near a fold) and
       brackets both zeros if it finds one;
    4. each bracketed zero is polished by the secant method at rtol until |P(y) - y| < res_tol.
    Fixed points closer than 1e-7 m are merged. Writes rows (COL_*) into `found` (MAX_GAITS,
    N_COLS); stats[0] = step-map calls (each bracket counted as 20), stats[1] = scan points whose
    step was a running step ("ok"), stats[2] = scan points whose step was "mixed". Returns the
    number of gaits found.
    """
    for q in range(3):
        stats[q] = 0.0
    y_lo, y_hi = running_height_range(par, energy)
    if y_hi <= y_lo:
        return 0
    ys = np.empty(n_scan)
    gs = np.empty(n_scan)
    usable = np.zeros(n_scan, dtype=np.bool_)
    codes = np.zeros(n_scan, dtype=np.int64)
    calls = 0
    n_ok = 0
    n_mixed = 0
    for i in range(n_scan):
        u = i / (n_scan - 1)
        ys[i] = y_lo + (y_hi - y_lo) * u * u
        o, y1, _, _, _, _, _, _, _, _ = running_step(par, energy, ys[i], seed_rtol, seed_rtol)
        calls += 1
        codes[i] = o
        if o == OK:
            n_ok += 1
        elif o == MIXED:
            n_mixed += 1
        usable[i] = (o == OK or o == FELL) and math.isfinite(y1)
        gs[i] = y1 - ys[i] if usable[i] else math.nan
    n_found = 0
    row = np.empty(N_COLS)
    brackets = np.empty((5 * n_scan, 4))
    n_br = 0
    for i in range(n_scan - 1):
        if usable[i] and usable[i + 1] and (gs[i] > 0.0) != (gs[i + 1] > 0.0):
            brackets[n_br, 0] = ys[i]
            brackets[n_br, 1] = ys[i + 1]
            brackets[n_br, 2] = gs[i]
            brackets[n_br, 3] = gs[i + 1]
            n_br += 1
    # edges: between a usable scan point and an unusable neighbour, bisect towards the edge of
    # the usable region and bracket a sign change next to the edge
    for i in range(n_scan - 1):
        if usable[i] and not usable[i + 1]:
            n_br = _edge(par, energy, ys[i], gs[i], ys[i + 1], seed_rtol, brackets, n_br)
            calls += EDGE_BISECTIONS
        elif usable[i + 1] and not usable[i]:
            n_br = _edge(par, energy, ys[i + 1], gs[i + 1], ys[i], seed_rtol, brackets, n_br)
            calls += EDGE_BISECTIONS
    # islands: between two unusable neighbours that fail differently, look for a usable point
    # by bisection (ISLAND_BISECTIONS); if one is found, search its two edges
    for i in range(n_scan - 1):
        if usable[i] or usable[i + 1] or codes[i] == codes[i + 1]:
            continue
        a, code_a, b = ys[i], codes[i], ys[i + 1]
        for _ in range(ISLAND_BISECTIONS):
            mid = 0.5 * (a + b)
            om, y1, _, _, _, _, _, _, _, _ = running_step(par, energy, mid, seed_rtol, seed_rtol)
            calls += 1
            if (om == OK or om == FELL) and math.isfinite(y1):
                g_mid = y1 - mid
                n_br = _edge(par, energy, mid, g_mid, a, seed_rtol, brackets, n_br)
                n_br = _edge(par, energy, mid, g_mid, b, seed_rtol, brackets, n_br)
                calls += 2 * EDGE_BISECTIONS
                break
            if om == code_a:
                a = mid
            else:
                b = mid
    # dips through zero between scan points
    for i in range(1, n_scan - 1):
        if not (usable[i - 1] and usable[i] and usable[i + 1]):
            continue
        sg = 1.0 if gs[i] > 0.0 else -1.0
        if (gs[i - 1] > 0.0) != (gs[i] > 0.0) or (gs[i + 1] > 0.0) != (gs[i] > 0.0):
            continue
        if not (abs(gs[i]) <= abs(gs[i - 1]) and abs(gs[i]) <= abs(gs[i + 1])):
            continue
        # minimise sg * g on [ys[i-1], ys[i+1]] by successive parabolic interpolation
        xa, xb, xc = ys[i - 1], ys[i], ys[i + 1]
        fa, fb, fc = sg * gs[i - 1], sg * gs[i], sg * gs[i + 1]
        for _ in range(8):
            den = (xb - xa) * (fb - fc) - (xb - xc) * (fb - fa)
            if den <= 0.0:
                break
            xv = xb - 0.5 * ((xb - xa) ** 2 * (fb - fc) - (xb - xc) ** 2 * (fb - fa)) / den
            if not (xa < xv < xc) or abs(xv - xb) < 1e-12:
                break
            good, gv = _residual(par, energy, xv, seed_rtol)
            calls += 1
            if not good:
                break
            fv = sg * gv
            if fv <= 0.0:
                # zero crossing: brackets on both sides of xv
                brackets[n_br, 0] = xa
                brackets[n_br, 1] = xv
                brackets[n_br, 2] = sg * fa
                brackets[n_br, 3] = gv
                n_br += 1
                brackets[n_br, 0] = xv
                brackets[n_br, 1] = xc
                brackets[n_br, 2] = gv
                brackets[n_br, 3] = sg * fc
                n_br += 1
                break
            if fv >= fb:
                if xv < xb:
                    xa, fa = xv, fv
                else:
                    xc, fc = xv, fv
            else:
                if xv < xb:
                    xc, fc = xb, fb
                else:
                    xa, fa = xb, fb
                xb, fb = xv, fv
    for q in range(n_br):
        good, yr = _bracket(par, energy, brackets[q, 0], brackets[q, 1], brackets[q, 2],
                            brackets[q, 3], seed_rtol, 1e-9)  # fmt: skip
        calls += 20
        if good and polish(par, energy, yr, rtol, res_tol, row):
            n_found = _add(found, n_found, row, 1e-7)
    stats[0] = calls
    stats[1] = n_ok
    stats[2] = n_mixed
    return n_found


@njit(cache=True)
def multiplier(par, energy, y, h, rtol):
    """dP/dy at y; returns (ok, multiplier, plain central difference at h/2).

    P has a square-root singularity at the touchdown height (the touchdown speed is
    sqrt(2 g (y - y_td))) but is smooth in u = sqrt(y - y_td): central differences in u at steps
    hu and hu/2 combined by Richardson extrapolation (error O(hu^4)), hu = h / (2 u) (a step of
    about h in y) and at most u / 4, then dP/dy = (dP/du) / (2 u). P is smooth wherever the next
    apex is reached, also when it is below the touchdown height ("fell" there); ok is False if a
    perturbed step does not reach its next apex."""
    y_td = par[TOUCHDOWN_HEIGHT]
    u = math.sqrt(max(y - y_td, 0.0))
    if u == 0.0:
        return False, math.nan, math.nan
    hu = min(h / (2.0 * u), 0.25 * u)
    d = np.empty(2)
    for level in range(2):
        hh = hu if level == 0 else 0.5 * hu
        good_p, gp = _residual(par, energy, y_td + (u + hh) ** 2, rtol)
        good_m, gm = _residual(par, energy, y_td + (u - hh) ** 2, rtol)
        if not (good_p and good_m):
            return False, math.nan, math.nan
        # P(y) = g(y) + y, with y(u) = y_td + u^2
        p_p = gp + y_td + (u + hh) ** 2
        p_m = gm + y_td + (u - hh) ** 2
        d[level] = (p_p - p_m) / (2.0 * hh) / (2.0 * u)
    return True, (4.0 * d[1] - d[0]) / 3.0, d[1]
