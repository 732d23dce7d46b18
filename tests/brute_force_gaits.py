"""An independent brute force for period-1 walking gaits: Newton from a dense set of seeds over
the whole VLO section, every root re-verified. Shares no seed selection with the library's
search (`_gait_kernels.search_gaits`) or its grid method (`walker_core.gait_grid`): only the
step map and a Newton iteration.

Seeds: an n x n grid over y in (max(y_min(E), 0.3 l0), min(y_max(E), l0)) and
|dy| < dy_max(y) (dx > 0), plus n_line points on dy = 0 (y_min, y_max: where E allows dx >= 0 at
dy = 0). Newton: the Broyden-Newton of `_gait_kernels` (rtol 1e-12, |P(s) - s| < 1e-11). A root
is kept if the return map (rtol 1e-12) maps it to itself within 1e-10 and its Jacobian (central
differences at 1e-4) exists, i.e. exactly the gaits `find_gaits` could report. Roots closer
than 1e-6 are one gait.
"""

from __future__ import annotations

import math

import numpy as np

from walker_core import WalkerParams
from walker_core import _gait_kernels as gk
from walker_core.gaits import eigenvalues_of


def brute_force_gaits(
    params: WalkerParams, n: int = 40, n_line: int = 200
) -> list[tuple[float, float, float]]:
    """[(y, dy, spectral radius)] of every period-1 walking gait found (reference walker units:
    call with m = 80 kg, l0 = 1 m, g = 9.81 m/s^2)."""
    par = params.as_array()
    energy = params.energy
    m, l0, k, g = params.mass, params.rest_length, params.stiffness, params.gravity
    a, b, c = 0.5 * k, m * g - k * l0, 0.5 * k * l0 * l0 - energy
    disc = b * b - 4 * a * c
    if disc <= 0:
        return []
    y_min, y_max = (-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)
    lo, hi = max(y_min, 0.3 * l0), min(y_max, l0)
    if hi <= lo:
        return []
    seeds = []
    for y in np.linspace(lo, hi, n + 2)[1:-1]:
        dmax = math.sqrt(max(gk.speed_squared(par, energy, 0.0, y, 0.0), 0.0))
        for dy in np.linspace(-dmax, dmax, n + 2)[1:-1]:
            seeds.append((y, dy))
    seeds += [(y, 0.0) for y in np.linspace(lo, hi, n_line + 2)[1:-1]]
    row = np.empty(gk.N_COLS)
    jac = np.empty((2, 2))
    found: list[tuple[float, float, float]] = []
    for y, dy in seeds:
        if not gk.newton_c(par, energy, y, dy, 1e-12, 1e-12, 1e-9, 1e-11, 40, row):
            continue
        ys, dys = row[gk.COL_Y], row[gk.COL_DY]
        if any(math.hypot(ys - f[0], dys - f[1]) < 1e-6 for f in found):
            continue
        o, y1, dy1, *_ = gk.vlo_step(par, energy, ys, dys, 1e-12, 1e-12)
        if o != gk.OK or math.hypot(y1 - ys, dy1 - dys) > 1e-10:
            continue
        if not gk.jacobian_c(par, energy, ys, dys, 1e-4, 1e-12, 1e-12, jac):
            continue
        found.append((float(ys), float(dys), max(abs(e) for e in eigenvalues_of(jac))))
    return found
