"""What one output sample holds: the state, each leg's foot, length and force, and the energies
(compiled). The hybrid loop calls `write_sample` for every grid time it passes.
"""

from __future__ import annotations

import math

from ._jit import njit
from .dynamics import GRAVITY, MASS, REST_LENGTH, STIFFNESS

# rows of the sample block
T, X, Y, DX, DY = 0, 1, 2, 3, 4
LEG_ROWS = ("foot_x", "length", "force", "force_x", "force_y", "foot_y")
LEG_1, LEG_2 = 5, 11  # first row of each leg's LEG_ROWS
KINETIC, GRAVITATIONAL, SPRING, TOTAL = 17, 18, 19, 20
N_ROWS = 21


@njit(cache=True, inline="always")
def write_sample(block, in_contact, q, t, s, feet, contact, par):
    """Fill column q of block (N_ROWS, n) and in_contact (2, n) for state s at time t.

    The gravitational energy is m g y (y from height 0, whatever the ground); a leg's spring
    energy uses its length from its own foot (`feet` = [x1, x2, y1, y2])."""
    m = par[MASS]
    l0 = par[REST_LENGTH]
    k = par[STIFFNESS]
    x = s[0]
    y = s[1]
    block[T, q] = t
    block[X, q] = x
    block[Y, q] = y
    block[DX, q] = s[2]
    block[DY, q] = s[3]
    spring = 0.0
    for i in range(2):
        r = LEG_1 + 6 * i
        in_contact[i, q] = contact[i]
        if contact[i]:
            rx = x - feet[i]
            ry = y - feet[2 + i]
            length = math.sqrt(rx * rx + ry * ry)
            force = k * (l0 - length)
            block[r, q] = feet[i]
            block[r + 1, q] = length
            block[r + 2, q] = force
            block[r + 3, q] = force * rx / length
            block[r + 4, q] = force * ry / length
            block[r + 5, q] = feet[2 + i]
            spring += 0.5 * k * (l0 - length) * (l0 - length)
        else:
            block[r, q] = math.nan
            block[r + 1, q] = l0
            block[r + 2, q] = 0.0
            block[r + 3, q] = 0.0
            block[r + 4, q] = 0.0
            block[r + 5, q] = math.nan
    kinetic = 0.5 * m * (s[2] * s[2] + s[3] * s[3])
    gravitational = m * par[GRAVITY] * y
    block[KINETIC, q] = kinetic
    block[GRAVITATIONAL, q] = gravitational
    block[SPRING, q] = spring
    block[TOTAL, q] = kinetic + gravitational + spring
