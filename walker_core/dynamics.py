"""Equations of motion and energy of the point mass on two massless leg springs (compiled).

State s = [x, y, dx, dy] (m, m, m/s, m/s). `contact[i]` is 1 while leg i+1 stands on the ground
with its foot at (`feet[i]`, `feet[2 + i]`) (m): `feet` = [foot_1_x, foot_2_x, foot_1_y,
foot_2_y], the foot heights being those of the ground where each foot was placed (0 on flat
ground). Packed parameters `par` = [m, l0, k, g, y_td, reach] (see `WalkerParams.as_array`).
A leg in contact pushes with k*(l0 - l) along the leg, l measured from its own foot.
"""

from __future__ import annotations

import math

from ._jit import njit

MASS, REST_LENGTH, STIFFNESS, GRAVITY, TOUCHDOWN_HEIGHT, TOUCHDOWN_REACH = range(6)
N_FEET_VALUES = 4  # length of `feet`: x of both feet, then y of both feet


@njit(cache=True, inline="always")
def acceleration_xy(x, y, foot_1, foot_2, foot_1_y, foot_2_y, on_1, on_2, l0, k_over_m, g):
    """Acceleration (ax, ay) of the mass at (x, y) with legs on the ground at
    (foot_1, foot_1_y) / (foot_2, foot_2_y)."""
    ax = 0.0
    ay = -g
    if on_1:
        rx = x - foot_1
        ry = y - foot_1_y
        q = k_over_m * (l0 / math.sqrt(rx * rx + ry * ry) - 1.0)
        ax += q * rx
        ay += q * ry
    if on_2:
        rx = x - foot_2
        ry = y - foot_2_y
        q = k_over_m * (l0 / math.sqrt(rx * rx + ry * ry) - 1.0)
        ax += q * rx
        ay += q * ry
    return ax, ay


@njit(cache=True, inline="always")
def acceleration_xy_flat(x, y, foot_1, foot_2, on_1, on_2, l0, k_over_m, g):
    """`acceleration_xy` with both feet at height 0 (flat ground)."""
    ax = 0.0
    ay = -g
    if on_1:
        rx = x - foot_1
        q = k_over_m * (l0 / math.sqrt(rx * rx + y * y) - 1.0)
        ax += q * rx
        ay += q * y
    if on_2:
        rx = x - foot_2
        q = k_over_m * (l0 / math.sqrt(rx * rx + y * y) - 1.0)
        ax += q * rx
        ay += q * y
    return ax, ay


@njit(cache=True)
def acceleration(s, feet, contact, par, out):
    """Write ds/dt into `out` (length 4). `feet` is [x1, x2, y1, y2], or [x1, x2] for feet at
    height 0."""
    y1 = feet[2] if feet.shape[0] >= N_FEET_VALUES else 0.0
    y2 = feet[3] if feet.shape[0] >= N_FEET_VALUES else 0.0
    ax, ay = acceleration_xy(
        s[0], s[1], feet[0], feet[1], y1, y2, contact[0], contact[1],
        par[REST_LENGTH], par[STIFFNESS] / par[MASS], par[GRAVITY],
    )  # fmt: skip
    out[0] = s[2]
    out[1] = s[3]
    out[2] = ax
    out[3] = ay
