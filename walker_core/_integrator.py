"""One adaptive DOP853 step of the walker's equations of motion, and its dense output (compiled).

This follows the algorithm of SciPy's `DOP853` (same tableau, error norm and step-size control),
specialised to the 4-dimensional walker state. The step and the dense-output stages themselves
(`rk_step`, `build_dense`) are unrolled in the generated `_dop853_kernel.py`; this module adds
the step-size controller and the evaluation of the interpolant.
"""

from __future__ import annotations

from ._dop853_kernel import build_dense, build_dense_flat, rk_step, rk_step_flat
from ._jit import njit

__all__ = ["build_dense", "build_dense_flat", "dense_eval", "rk_step", "rk_step_flat",
           "step_factor"]  # fmt: skip

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0  # 1 / (order of the error estimator + 1)


@njit(cache=True)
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


@njit(cache=True)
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
