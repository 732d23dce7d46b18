"""One adaptive DOP853 step of the walker's equations of motion, and its dense output (compiled).

This follows the algorithm of SciPy's `DOP853` (same tableau, error norm and step-size control),
specialised to the 4-dimensional walker state so that it runs without Python overhead.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._tableau import E3, E5, N_STAGES, N_STAGES_EXTENDED, A, B, C, D
from .dynamics import acceleration

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0  # 1 / (order of the error estimator + 1)

_A = np.ascontiguousarray(A)
_B = np.ascontiguousarray(B)
_C = np.ascontiguousarray(C)
_D = np.ascontiguousarray(D)
_E3 = np.ascontiguousarray(E3)
_E5 = np.ascontiguousarray(E5)
_NS = N_STAGES
_NSE = N_STAGES_EXTENDED


@njit(cache=True, fastmath=True)
def _combine(s, h, weights, n, K, out):
    """out = s + h * sum_{q < n} weights[q] * K[q] (zero weights skipped)."""
    for j in range(4):
        out[j] = 0.0
    for q in range(n):
        c = weights[q]
        if c != 0.0:
            for j in range(4):
                out[j] += c * K[q, j]
    for j in range(4):
        out[j] = s[j] + h * out[j]


@njit(cache=True, fastmath=True)
def rk_step(s, f, h, feet, contact, par, K, s_new, rtol, atol, tmp):
    """Attempt a step of size h from state s with slope f.

    Fills K[0..12] with the stages, s_new with the 8th-order solution (K[12] = its slope), and
    returns the scaled error norm (accept the step when it is <= 1). `tmp` is scratch (4,).
    """
    for j in range(4):
        K[0, j] = f[j]
    for st in range(1, _NS):
        _combine(s, h, _A[st], st, K, tmp)
        acceleration(tmp, feet, contact, par, K[st])
    _combine(s, h, _B, _NS, K, s_new)
    acceleration(s_new, feet, contact, par, K[_NS])
    err5 = 0.0
    err3 = 0.0
    for j in range(4):
        scale = atol + rtol * max(abs(s[j]), abs(s_new[j]))
        e5 = 0.0
        e3 = 0.0
        for q in range(_NS + 1):
            e5 += _E5[q] * K[q, j]
            e3 += _E3[q] * K[q, j]
        e5 /= scale
        e3 /= scale
        err5 += e5 * e5
        err3 += e3 * e3
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * 4.0)


@njit(cache=True, fastmath=True)
def step_factor(error_norm, rejected_before):
    """Step-size multiplier after a step with this error norm (SciPy's controller)."""
    if error_norm < 1.0:
        if error_norm == 0.0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * error_norm**ERROR_EXPONENT)
        if rejected_before:
            factor = min(1.0, factor)
        return factor
    return max(MIN_FACTOR, SAFETY * error_norm**ERROR_EXPONENT)


@njit(cache=True, fastmath=True)
def build_dense(s, s_new, h, feet, contact, par, K, F, tmp):
    """Fill F (7 x 4) with the 7th-order interpolant of the accepted step s -> s_new."""
    for st in range(_NS + 1, _NSE):
        _combine(s, h, _A[st], st, K, tmp)
        acceleration(tmp, feet, contact, par, K[st])
    for j in range(4):
        delta = s_new[j] - s[j]
        F[0, j] = delta
        F[1, j] = h * K[0, j] - delta
        F[2, j] = 2.0 * delta - h * (K[_NS, j] + K[0, j])
        for r in range(4):
            acc = 0.0
            for q in range(_NSE):
                acc += _D[r, q] * K[q, j]
            F[3 + r, j] = h * acc


@njit(cache=True, fastmath=True)
def dense_eval(s, F, theta, out):
    """Interpolated state at fraction theta in [0, 1] of the step that starts at s."""
    for j in range(4):
        y = 0.0
        for i in range(7):
            y += F[6 - i, j]
            if i % 2 == 0:
                y *= theta
            else:
                y *= 1.0 - theta
        out[j] = y + s[j]
