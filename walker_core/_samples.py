"""Per-sample leg and energy quantities from sampled states (compiled, one pass)."""

from __future__ import annotations

import math

from numba import njit

from .dynamics import GRAVITY, MASS, REST_LENGTH, STIFFNESS

# rows of the block written by `derive`
LEG_ROWS = ("foot_x", "length", "force", "force_x", "force_y")  # leg 1 rows 0..4, leg 2 rows 5..9
KINETIC, GRAVITATIONAL, SPRING, TOTAL = 10, 11, 12, 13
N_ROWS = 14


@njit(cache=True)
def derive(samples, contact, feet, par, out):
    """Fill out (N_ROWS, n) from samples (4, n), contact (2, n) and feet (2, n)."""
    m = par[MASS]
    l0 = par[REST_LENGTH]
    k = par[STIFFNESS]
    g = par[GRAVITY]
    n = samples.shape[1]
    for q in range(n):
        x = samples[0, q]
        y = samples[1, q]
        vx = samples[2, q]
        vy = samples[3, q]
        spring = 0.0
        for i in range(2):
            r = 5 * i
            if contact[i, q]:
                rx = x - feet[i, q]
                length = math.sqrt(rx * rx + y * y)
                force = k * (l0 - length)
                out[r, q] = feet[i, q]
                out[r + 1, q] = length
                out[r + 2, q] = force
                out[r + 3, q] = force * rx / length
                out[r + 4, q] = force * y / length
                spring += 0.5 * k * (l0 - length) * (l0 - length)
            else:
                out[r, q] = math.nan
                out[r + 1, q] = l0
                out[r + 2, q] = 0.0
                out[r + 3, q] = 0.0
                out[r + 4, q] = 0.0
        kinetic = 0.5 * m * (vx * vx + vy * vy)
        gravitational = m * g * y
        out[KINETIC, q] = kinetic
        out[GRAVITATIONAL, q] = gravitational
        out[SPRING, q] = spring
        out[TOTAL, q] = kinetic + gravitational + spring
