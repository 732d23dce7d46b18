"""Compiled step maps and the periodic-gait search (numba).

The search (`search_gaits`), Newton's method (`newton`) and the Floquet Jacobian (`jacobian`) are
written once, in plain numba-compatible Python, calling the step map through the name
`step_map(par, energy, y, dy, rtol, atol) -> (outcome, y', dy', dx', duration, length,
flight_time, double_support_time)` (one vertical-leg-orientation (VLO) state to the next).
`bind(step, jit)` makes a copy of them with `step_map` bound to `step`: the compiled versions
(`*_c`) are bound to the compiled engine (`vlo_step`); the same source runs in plain Python with
any other step map (the scipy `solve_ivp` baseline of the benchmarks).

Outcome codes index `OUTCOMES`.
"""

from __future__ import annotations

import math
import types

import numpy as np

from . import _engine as eng
from ._jit import njit
from .dynamics import GRAVITY, MASS, REST_LENGTH, STIFFNESS, TOUCHDOWN_HEIGHT

OUTCOMES = (
    "ok", "fell", "reversed", "running", "no_section", "event_limit", "integration_failed",
    "invalid_start",
)  # fmt: skip
OK, FELL, REVERSED, RUNNING, NO_SECTION, EVENT_LIMIT, INTEGRATION_FAILED, INVALID = range(8)

STEP_TIME_LIMIT = 10.0  # s, a step that has not reached the section by then is "no_section"
MAX_GAITS = 16
SETTLE_SEEDS = 6  # forward iteration starts from this many seeds of smallest residual
# columns of the search output
COL_Y, COL_DY, COL_DX, COL_DURATION, COL_LENGTH, COL_DOUBLE, COL_RESIDUAL = range(7)
N_COLS = 7


@njit(cache=True)
def speed_squared(par, energy, x_rel, y, dy):
    """dx^2 (m^2/s^2) of a single-support state (stance foot at x - x_rel); < 0 if E is too low."""
    m = par[MASS]
    l0 = par[REST_LENGTH]
    length = math.sqrt(x_rel * x_rel + y * y)
    compression = l0 - length
    ke = energy - m * par[GRAVITY] * y - 0.5 * par[STIFFNESS] * compression * compression
    ke -= 0.5 * m * dy * dy
    return 2.0 * ke / m


@njit(cache=True)
def section_step(par, energy, x_rel, y, dy, section, rtol, atol):
    """From a single-support state on leg 1 (foot at 0, mass at x = x_rel) to the first crossing
    of `section` with leg 2 in stance.

    Returns (outcome, x - foot, y, dx, dy at the crossing, duration, step length (foot 2 -
    foot 1), touchdowns, flight time, double-support time).
    """
    nan = math.nan
    l0 = par[REST_LENGTH]
    v2 = speed_squared(par, energy, x_rel, y, dy)
    if y <= 0.0 or x_rel * x_rel + y * y >= l0 * l0 or not v2 > 0.0:
        return INVALID, nan, nan, nan, nan, 0.0, nan, 0, 0.0, 0.0
    s = np.array([x_rel, y, math.sqrt(v2), dy])
    feet = np.zeros(2)
    contact = np.zeros(2, dtype=np.int64)
    contact[0] = 1
    next_leg = 1
    t_total = 0.0
    touchdowns = 0
    flight = 0.0
    double = 0.0
    for _ in range(8):
        status, t, st, foot, leg, tds, pt = eng.run_to_section(
            s, feet, contact, next_leg, par, section, 1, STEP_TIME_LIMIT - t_total, rtol, atol
        )
        t_total += t
        touchdowns += tds
        flight += pt[0]
        double += pt[2]
        if status != eng.STATUS_SECTION_REACHED:
            if status == eng.STATUS_FELL:
                code = FELL
            elif status == eng.STATUS_REVERSED:
                code = REVERSED
            elif status == eng.STATUS_EVENT_LIMIT:
                code = EVENT_LIMIT
            elif status == eng.STATUS_INTEGRATION_FAILED:
                code = INTEGRATION_FAILED
            else:
                code = NO_SECTION
            if flight > 0.0 and code != INTEGRATION_FAILED:
                code = RUNNING
            return code, nan, nan, nan, nan, t_total, nan, touchdowns, flight, double
        if leg == 2:
            code = OK
            if flight > 0.0:
                code = RUNNING
            elif touchdowns != 1:
                code = NO_SECTION
            return (code, st[0] - foot, st[1], st[2], st[3], t_total, foot, touchdowns, flight,
                    double)  # fmt: skip
        # crossed the section again on leg 1: continue from there
        for j in range(4):
            s[j] = st[j]
        feet[0] = foot
        contact[0] = 1
        contact[1] = 0
    return NO_SECTION, nan, nan, nan, nan, t_total, nan, touchdowns, flight, double


@njit(cache=True)
def vlo_step(par, energy, y, dy, rtol, atol):
    """The VLO return map: (outcome, y', dy', dx', duration, length, flight, double support)."""
    o, _, y1, dx1, dy1, t, length, _, flight, double = section_step(
        par, energy, 0.0, y, dy, eng.SECTION_VLO, rtol, atol
    )
    return o, y1, dy1, dx1, t, length, flight, double


# ----------------------------------------------------------------------------------------------
# The search, written once for any step map (compiled below with the engine's `vlo_step`).
# ----------------------------------------------------------------------------------------------


def newton(par, energy, y, dy, rtol, atol, seed_rtol, res_tol, max_iter, out):
    """Broyden-Newton iteration on P(s) - s = 0 from (y, dy).

    The Jacobian starts from forward differences and is updated by Broyden's rule; it is
    recomputed (once) when a step fails. Gives up after three steps in a row that do not halve
    the residual. Iterates at `seed_rtol` until |P(s) - s| < 1e-6, then at
    (rtol, atol) until |P(s) - s| < res_tol. On success writes the fixed point row into `out`
    (see COL_*) and returns True.
    """
    tol = seed_rtol
    tol_a = seed_rtol
    fine = False
    o, y1, dy1, dx1, t1, len1, fl1, ds1 = step_map(par, energy, y, dy, tol, tol_a)
    if o != OK:
        return False
    r0 = y1 - y
    r1 = dy1 - dy
    res = math.sqrt(r0 * r0 + r1 * r1)
    need_jacobian = True
    n_jacobians = 0
    slow = 0
    j00 = j01 = j10 = j11 = 0.0
    for _ in range(max_iter):
        if not fine and res < 1e-6:
            fine = True
            tol = rtol
            tol_a = atol
            o, y1, dy1, dx1, t1, len1, fl1, ds1 = step_map(par, energy, y, dy, tol, tol_a)
            if o != OK:
                return False
            r0 = y1 - y
            r1 = dy1 - dy
            res = math.sqrt(r0 * r0 + r1 * r1)
        if fine and res < res_tol:
            out[COL_Y] = y
            out[COL_DY] = dy
            out[COL_DX] = dx1
            out[COL_DURATION] = t1
            out[COL_LENGTH] = len1
            out[COL_DOUBLE] = ds1
            out[COL_RESIDUAL] = res
            return True
        if need_jacobian:
            n_jacobians += 1
            if n_jacobians > 2:
                return False
            h = 1e-7 if fine else 1e-5
            oa, ya, dya, _, _, _, _, _ = step_map(par, energy, y + h, dy, tol, tol_a)
            ob, yb, dyb, _, _, _, _, _ = step_map(par, energy, y, dy + h, tol, tol_a)
            if oa != OK or ob != OK:
                return False
            j00 = (ya - y1) / h - 1.0
            j10 = (dya - dy1) / h
            j01 = (yb - y1) / h
            j11 = (dyb - dy1) / h - 1.0
            need_jacobian = False
        det = j00 * j11 - j01 * j10
        if det == 0.0 or not math.isfinite(det):
            return False
        d0 = -(j11 * r0 - j01 * r1) / det
        d1 = -(-j10 * r0 + j00 * r1) / det
        size = math.sqrt(d0 * d0 + d1 * d1)
        if size > 0.05:
            d0 *= 0.05 / size
            d1 *= 0.05 / size
        # backtrack: the new point must be a walking step with a smaller residual
        accepted = False
        for _ in range(4):
            on, yn1, dyn1, dxn1, tn1, lenn1, fln1, dsn1 = step_map(
                par, energy, y + d0, dy + d1, tol, tol_a
            )
            if on == OK:
                rn0 = yn1 - (y + d0)
                rn1 = dyn1 - (dy + d1)
                resn = math.sqrt(rn0 * rn0 + rn1 * rn1)
                if resn < res or resn < 1e3 * res_tol:
                    accepted = True
                    break
            d0 *= 0.5
            d1 *= 0.5
        if not accepted:
            if fine and res < 1e2 * res_tol:
                return False  # at the noise floor of the integration, above res_tol
            need_jacobian = True
            continue
        # Broyden update of the Jacobian of P(s) - s with the step taken
        dd = d0 * d0 + d1 * d1
        e0 = (rn0 - r0) - (j00 * d0 + j01 * d1)
        e1 = (rn1 - r1) - (j10 * d0 + j11 * d1)
        j00 += e0 * d0 / dd
        j01 += e0 * d1 / dd
        j10 += e1 * d0 / dd
        j11 += e1 * d1 / dd
        y += d0
        dy += d1
        r0 = rn0
        r1 = rn1
        slow = slow + 1 if resn > 0.5 * res else 0
        if slow >= 3:
            return False  # not converging: not near a fixed point
        res = resn
        y1, dy1, dx1, t1, len1, ds1 = yn1, dyn1, dxn1, tn1, lenn1, dsn1
    return False


def jacobian(par, energy, y, dy, h, rtol, atol, out):
    """Jacobian of the return map at (y, dy): central differences at h and h/2 combined by
    Richardson extrapolation (error O(h^4)). Writes out (2, 2); returns False if a perturbed step
    fails."""
    for col in range(2):
        for level in range(2):
            hh = h if level == 0 else 0.5 * h
            ey = hh if col == 0 else 0.0
            ed = hh if col == 1 else 0.0
            op, yp, dyp, _, _, _, _, _ = step_map(par, energy, y + ey, dy + ed, rtol, atol)
            om, ym, dym, _, _, _, _, _ = step_map(par, energy, y - ey, dy - ed, rtol, atol)
            if op != OK or om != OK:
                return False
            c0 = (yp - ym) / (2.0 * hh)
            c1 = (dyp - dym) / (2.0 * hh)
            if level == 0:
                a0 = c0
                a1 = c1
            else:
                out[0, col] = (4.0 * c0 - a0) / 3.0
                out[1, col] = (4.0 * c1 - a1) / 3.0
    return True


def _near(found, n, y, dy, half_y, half_dy):
    """True if one of the first n found gaits lies within (half_y, half_dy) of (y, dy)."""
    for i in range(n):
        if abs(found[i, COL_Y] - y) <= half_y and abs(found[i, COL_DY] - dy) <= half_dy:
            return True
    return False


def _add_unique(found, n, row, dedup_tol):
    for i in range(n):
        if abs(found[i, COL_Y] - row[COL_Y]) < dedup_tol and (
            abs(found[i, COL_DY] - row[COL_DY]) < dedup_tol
        ):
            return n
    if n < found.shape[0]:
        for j in range(N_COLS):
            found[n, j] = row[j]
        return n + 1
    return n


def vlo_height_range(par, energy):
    """(y_lo, y_hi): the y range of VLO states searched for gaits (see `search_gaits`)."""
    m = par[MASS]
    l0 = par[REST_LENGTH]
    k = par[STIFFNESS]
    g = par[GRAVITY]
    # dx^2 >= 0 at dy = 0: m g y + k/2 (l0 - y)^2 <= E, between the two roots of the quadratic
    a = 0.5 * k
    b = m * g - k * l0
    c = 0.5 * k * l0 * l0 - energy
    disc = b * b - 4.0 * a * c
    if disc <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(disc)
    y_min = (-b - root) / (2.0 * a)
    y_max = (-b + root) / (2.0 * a)
    y_lo = max(y_min, par[TOUCHDOWN_HEIGHT] - 0.15 * l0, 0.3 * l0)
    y_hi = min(y_max, l0)
    span = y_hi - y_lo
    return y_lo + 1e-9 * span, y_hi - 1e-9 * span


@njit(cache=True)
def coarse_point(par, energy, y_lo, y_hi, n_coarse, i, j):
    """(y, dy, dy_max(y)) of point (i, j) of the search's coarse grid."""
    y = y_lo + (y_hi - y_lo) / n_coarse * (i + 0.5)
    dmax = math.sqrt(max(speed_squared(par, energy, 0.0, y, 0.0), 0.0))
    return y, dmax * (-1.0 + 2.0 * (j + 0.5) / n_coarse), dmax


def coarse_grid(par, energy, y_lo, y_hi, n_coarse, seed_rtol, counts):
    """The search's coarse n_coarse x n_coarse grid over the region (dy scaled by dy_max(y)):
    adds [calls, flight steps, valid steps, walking steps] to `counts` and returns the box of
    the walking steps (y0, y1, dy0, dy1; inf / -inf if none) and the coarse cell (cy, cd).
    Point (i, j): `coarse_point`."""
    box_y0 = np.inf
    box_y1 = -np.inf
    box_d0 = np.inf
    box_d1 = -np.inf
    cy = (y_hi - y_lo) / n_coarse
    cd = 0.0
    for i in range(n_coarse):
        for j in range(n_coarse):
            y, dy, dmax = coarse_point(par, energy, y_lo, y_hi, n_coarse, i, j)
            cd = max(cd, 2.0 * dmax / n_coarse)
            o, y1, dy1, _, _, _, fl, _ = step_map(par, energy, y, dy, seed_rtol, seed_rtol)
            counts[0] += 1.0
            if o != INVALID:
                counts[2] += 1.0
            if fl > 0.0:
                counts[1] += 1.0
            if o == OK:
                counts[3] += 1.0
                box_y0 = min(box_y0, y)
                box_y1 = max(box_y1, y)
                box_d0 = min(box_d0, dy)
                box_d1 = max(box_d1, dy)
    return box_y0, box_y1, box_d0, box_d1, cy, cd


def symmetric_gaits(par, energy, ys, rtol, atol, seed_rtol, res_tol, found, n_found, counts,
                    edge_bisections=0):  # fmt: skip
    """Symmetric gaits (dy = 0 at VLO) from a scan of dy'(y, 0) at the points `ys` (in
    increasing order, at `seed_rtol`): each sign change between two walking steps is refined by
    Illinois root finding and kept when y' = y there (period 1), then polished by Newton and
    added to the first n_found rows of `found` (fixed points closer than 1e-7 are merged).
    With `edge_bisections` > 0, an interval between a walking step and one that is not is
    bisected that many times towards the edge of the walking steps, and a sign change of dy'
    met on the way is refined the same way (a gait close to that edge). Adds [calls, flight
    steps, valid steps, walking steps] of the scan's points (calls also count the refinement's
    and the bisection's) to `counts`; returns the new number of rows."""
    n_scan = ys.shape[0]
    g = np.empty(n_scan)
    ok = np.zeros(n_scan, dtype=np.bool_)
    row = np.empty(N_COLS)
    for i in range(n_scan):
        o, y1, dy1, _, _, _, fl, _ = step_map(par, energy, ys[i], 0.0, seed_rtol, seed_rtol)
        counts[0] += 1.0
        if o != INVALID:
            counts[2] += 1.0
        if fl > 0.0:
            counts[1] += 1.0
        ok[i] = o == OK
        if ok[i]:
            counts[3] += 1.0
        g[i] = dy1
    # brackets [a, b] of a sign change of dy' between two walking steps
    br = np.empty((2 * n_scan, 4))
    n_br = 0
    for i in range(n_scan - 1):
        if ok[i] and ok[i + 1]:
            if (g[i] > 0.0) != (g[i + 1] > 0.0):
                br[n_br, 0] = ys[i]
                br[n_br, 1] = ys[i + 1]
                br[n_br, 2] = g[i]
                br[n_br, 3] = g[i + 1]
                n_br += 1
        elif ok[i] != ok[i + 1] and edge_bisections > 0:
            good = ys[i] if ok[i] else ys[i + 1]
            g_good = g[i] if ok[i] else g[i + 1]
            bad = ys[i + 1] if ok[i] else ys[i]
            for _ in range(edge_bisections):
                mid = 0.5 * (good + bad)
                o, _, gm, _, _, _, _, _ = step_map(par, energy, mid, 0.0, seed_rtol, seed_rtol)
                counts[0] += 1.0
                if o != OK:
                    bad = mid
                elif (gm > 0.0) != (g_good > 0.0):
                    br[n_br, 0] = min(good, mid)
                    br[n_br, 1] = max(good, mid)
                    br[n_br, 2] = g_good if good < mid else gm
                    br[n_br, 3] = gm if good < mid else g_good
                    n_br += 1
                    break
                else:
                    good = mid
                    g_good = gm
    for q in range(n_br):
        a = br[q, 0]
        b = br[q, 1]
        ga = br[q, 2]
        gb = br[q, 3]
        side = 0
        good = True
        ym = a
        y1 = math.nan
        for _ in range(60):
            if b - a < 1e-10:
                break
            ym = b - gb * (b - a) / (gb - ga)
            if not (a < ym < b):
                ym = 0.5 * (a + b)
            o, y1, gm, _, _, _, _, _ = step_map(par, energy, ym, 0.0, seed_rtol, seed_rtol)
            counts[0] += 1.0
            if o != OK:
                good = False
                break
            if gm == 0.0:
                break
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
        if (
            good
            and abs(y1 - ym) < 1e-6
            and newton(par, energy, ym, 0.0, rtol, atol, seed_rtol, res_tol, 20, row)
        ):
            n_found = _add_unique(found, n_found, row, 1e-7)
    return n_found


def search_gaits(par, energy, n_coarse, n_fine, n_sym, settle_steps, rtol, atol, seed_rtol,
                 res_tol, found, stats):  # fmt: skip
    """Find the period-1 walking gaits: fixed points of `step_map` on the VLO section.

    Region: y in (y_lo, y_hi) (`vlo_height_range`: y_td - 0.15 l0 < y <= l0, where the energy
    allows dx >= 0 at dy = 0), dy in (-dy_max(y), dy_max(y)) (dx > 0).
    1. a coarse n_coarse x n_coarse grid over the region (dy scaled by dy_max(y)) finds the box
       of states whose step is a walking step (one touchdown, no flight), widened by one coarse
       cell;
    2. symmetric gaits: `n_sym` points on dy = 0 from the box's lower edge to y_hi, plus 4
       points approaching y_hi geometrically; sign changes of dy' are refined by Illinois root
       finding and kept when y' = y (period 1), then polished by Newton;
    3. a fine n_fine x n_fine grid of seeds over the box; Newton from every seed whose residual
       |P(s) - s| is a local minimum among its 8 neighbours, and from the centre of every grid
       cell (>= 3 walking corners) in which both components of P(s) - s change sign;
    4. forward iteration (`settle_steps` steps) from the SETTLE_SEEDS fine seeds of smallest
       residual, then Newton from where it settles.
    Seeds and scans are integrated at `seed_rtol`; Newton at (rtol, atol) until
    |P(s) - s| < res_tol. Fixed points closer than 1e-7 are merged. Writes rows into `found`
    (MAX_GAITS, N_COLS), and stats[0] = step-map calls outside Newton, stats[1] = seed steps
    that had a flight phase, stats[2] = seed steps from valid starts, stats[3] = walking seed
    steps. Returns the number of gaits found.
    """
    y_lo, y_hi = vlo_height_range(par, energy)
    n_found = 0
    row = np.empty(N_COLS)
    calls = 0
    flights = 0
    valid = 0
    walking = 0
    for q in range(4):
        stats[q] = 0.0
    if y_hi <= y_lo:
        return 0
    # --- 1. coarse grid: the box of walking steps ---
    counts = np.zeros(4)
    box_y0, box_y1, box_d0, box_d1, cy, cd = coarse_grid(
        par, energy, y_lo, y_hi, n_coarse, seed_rtol, counts
    )
    calls += int(counts[0])
    flights += int(counts[1])
    valid += int(counts[2])
    walking += int(counts[3])
    if walking == 0:
        # no walking step on the coarse grid: look along dy = 0 over the whole range
        box_y0 = y_lo + 0.5 * cy
        box_y1 = y_hi - 0.5 * cy
        box_d0 = 0.0
        box_d1 = 0.0
    box_y0 = max(y_lo, box_y0 - cy)
    box_y1 = min(y_hi, box_y1 + cy)
    box_d0 -= cd
    box_d1 += cd
    # --- 2. symmetric scan on dy = 0, from the box up to y_hi (denser towards y_hi) ---
    n_edge = 4
    n_scan = n_sym + n_edge
    ys = np.empty(n_scan)
    top = y_hi - box_y0
    for i in range(n_sym):
        ys[i] = box_y0 + top * (i + 0.5) / (n_sym + 0.5)
    for i in range(n_edge):
        ys[n_sym + i] = y_hi - top * 0.01 * 0.2**i
    counts[:] = 0.0
    n_found = symmetric_gaits(par, energy, ys, rtol, atol, seed_rtol, res_tol, found, n_found,
                              counts)  # fmt: skip
    calls += int(counts[0])
    flights += int(counts[1])
    valid += int(counts[2])
    walking += int(counts[3])
    # --- 3. fine grid of seeds over the box ---
    res = np.full((n_fine, n_fine), np.inf)
    f1 = np.zeros((n_fine, n_fine))
    f2 = np.zeros((n_fine, n_fine))
    gy = np.empty((n_fine, n_fine))
    gd = np.empty((n_fine, n_fine))
    hy = (box_y1 - box_y0) / (n_fine - 1)
    hd = (box_d1 - box_d0) / (n_fine - 1)
    for i in range(n_fine):
        y = box_y0 + (box_y1 - box_y0) * i / (n_fine - 1)
        for j in range(n_fine):
            dy = box_d0 + (box_d1 - box_d0) * j / (n_fine - 1)
            gy[i, j] = y
            gd[i, j] = dy
            o, y1, dy1, _, _, _, fl, _ = step_map(par, energy, y, dy, seed_rtol, seed_rtol)
            calls += 1
            if o != INVALID:
                valid += 1
            if fl > 0.0:
                flights += 1
            if o == OK:
                walking += 1
                f1[i, j] = y1 - y
                f2[i, j] = dy1 - dy
                res[i, j] = math.sqrt(f1[i, j] ** 2 + f2[i, j] ** 2)
    for i in range(n_fine):
        for j in range(n_fine):
            r = res[i, j]
            if not math.isfinite(r):
                continue
            is_min = True
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    ii = i + di
                    jj = j + dj
                    if (di == 0 and dj == 0) or ii < 0 or jj < 0 or ii >= n_fine or jj >= n_fine:
                        continue
                    if res[ii, jj] < r:
                        is_min = False
            if (
                is_min
                and not _near(found, n_found, gy[i, j], gd[i, j], hy, hd)
                and newton(par, energy, gy[i, j], gd[i, j], rtol, atol, seed_rtol,
                           res_tol, 20, row)
            ):  # fmt: skip
                n_found = _add_unique(found, n_found, row, 1e-7)
    # cells where both components of P(s) - s change sign: the zero curves may cross there
    for i in range(n_fine - 1):
        for j in range(n_fine - 1):
            n_ok = 0
            pos1 = False
            neg1 = False
            pos2 = False
            neg2 = False
            for di in range(2):
                for dj in range(2):
                    if math.isfinite(res[i + di, j + dj]):
                        n_ok += 1
                        pos1 = pos1 or f1[i + di, j + dj] > 0.0
                        neg1 = neg1 or f1[i + di, j + dj] <= 0.0
                        pos2 = pos2 or f2[i + di, j + dj] > 0.0
                        neg2 = neg2 or f2[i + di, j + dj] <= 0.0
            if n_ok >= 3 and pos1 and neg1 and pos2 and neg2:
                yc = 0.5 * (gy[i, j] + gy[i + 1, j])
                dc = 0.5 * (gd[i, j] + gd[i, j + 1])
                if not _near(found, n_found, yc, dc, 0.5 * hy, 0.5 * hd) and newton(
                    par, energy, yc, dc, rtol, atol, seed_rtol, res_tol, 20, row
                ):
                    n_found = _add_unique(found, n_found, row, 1e-7)
    # --- 4. forward iteration from the seeds of smallest residual ---
    order = np.argsort(res.ravel())
    for q in range(min(SETTLE_SEEDS, order.shape[0])):
        flat = order[q]
        if not math.isfinite(res.flat[flat]):
            break
        y = gy.flat[flat]
        dy = gd.flat[flat]
        alive = True
        for _ in range(settle_steps):
            o, y1, dy1, _, _, _, _, _ = step_map(par, energy, y, dy, seed_rtol, seed_rtol)
            calls += 1
            if o != OK:
                alive = False
                break
            y = y1
            dy = dy1
        if alive and newton(par, energy, y, dy, rtol, atol, seed_rtol, res_tol, 20, row):
            n_found = _add_unique(found, n_found, row, 1e-7)
    stats[0] = calls
    stats[1] = flights
    stats[2] = valid
    stats[3] = walking
    return n_found


def bind(step, jit=None, suffix=""):
    """The search functions (`search_gaits`, `newton`, `jacobian`) driven by the step map `step`,
    as plain Python functions, or compiled with `jit` (e.g. numba.njit) when given. `suffix` is
    appended to the copies' qualified names: each compiled binding needs its own (numba's cache
    is keyed by it)."""
    wrap = jit if jit is not None else (lambda f: f)

    def clone(fn, **bindings):
        scope = dict(fn.__globals__)
        scope.update(bindings)
        copy = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = fn.__qualname__ + suffix
        copy.__doc__ = fn.__doc__
        return wrap(copy)

    near = clone(_near)
    add_unique = clone(_add_unique)
    height_range = clone(vlo_height_range)
    coarse_b = clone(coarse_grid, step_map=step)
    newton_b = clone(newton, step_map=step)
    jacobian_b = clone(jacobian, step_map=step)
    symmetric_b = clone(symmetric_gaits, step_map=step, newton=newton_b, _add_unique=add_unique)
    search_b = clone(
        search_gaits,
        step_map=step,
        symmetric_gaits=symmetric_b,
        newton=newton_b,
        _near=near,
        _add_unique=add_unique,
        vlo_height_range=height_range,
        coarse_grid=coarse_b,
    )
    return types.SimpleNamespace(
        search_gaits=search_b,
        newton=newton_b,
        jacobian=jacobian_b,
        coarse_grid=coarse_b,
        symmetric_gaits=symmetric_b,
    )


@njit(cache=True)
def vlo_two_steps(par, energy, y, dy, rtol, atol):
    """Two steps of the VLO return map (the period-2 map): the second step's state, the sums of
    durations, lengths, flight and double-support times; the first failing step's outcome."""
    o, y1, dy1, dx1, t1, l1, f1, d1 = vlo_step(par, energy, y, dy, rtol, atol)
    if o != OK:
        return o, y1, dy1, dx1, t1, l1, f1, d1
    o, y2, dy2, dx2, t2, l2, f2, d2 = vlo_step(par, energy, y1, dy1, rtol, atol)
    return o, y2, dy2, dx2, t1 + t2, l1 + l2, f1 + f2, d1 + d2


# The compiled searches on the compiled engine: the step map and the two-step map (each binding
# has its own name suffix, so their numba caches are distinct).
step_map = vlo_step
compiled = bind(vlo_step, njit(cache=True))
search_gaits_c = compiled.search_gaits
newton_c = compiled.newton
jacobian_c = compiled.jacobian
coarse_grid_c = compiled.coarse_grid
symmetric_gaits_c = compiled.symmetric_gaits
vlo_height_range_c = njit(cache=True)(vlo_height_range)
compiled_period2 = bind(vlo_two_steps, njit(cache=True), suffix="_period2")


@njit(cache=True)
def basin_steps(par, energy, ys, dys, y_star, dy_star, max_steps, tolerance, rtol, out):
    """For each start (ys[j], dys[i]) iterate the VLO map until within `tolerance` of
    (y_star, dy_star): out[i, j] = steps taken (0 if it starts there), -1 if it did not converge
    within max_steps or a step failed, -2 if the start is not a valid VLO state."""
    for i in range(dys.shape[0]):
        for j in range(ys.shape[0]):
            y = ys[j]
            dy = dys[i]
            if y >= par[REST_LENGTH] or not speed_squared(par, energy, 0.0, y, dy) > 0.0:
                out[i, j] = -2
                continue
            result = -1
            for n in range(max_steps + 1):
                if math.sqrt((y - y_star) ** 2 + (dy - dy_star) ** 2) < tolerance:
                    result = n
                    break
                if n == max_steps:
                    break
                o, y1, dy1, _, _, _, _, _ = vlo_step(par, energy, y, dy, rtol, rtol)
                if o != OK:
                    break
                y = y1
                dy = dy1
            out[i, j] = result
