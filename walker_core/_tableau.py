"""Butcher tableau of Dormand and Prince's DOP853 (order 8, error estimators of orders 5 and 3,
dense output of order 7), taken as data from SciPy so both integrators share one source.

`tests/test_tableau.py` checks the weights against the Runge-Kutta order conditions.
"""

from scipy.integrate._ivp import dop853_coefficients as _coefficients

N_STAGES: int = _coefficients.N_STAGES  # 12 stages of the main method
N_STAGES_EXTENDED: int = _coefficients.N_STAGES_EXTENDED  # 16 with the dense-output stages
INTERPOLATOR_POWER: int = _coefficients.INTERPOLATOR_POWER  # 7

A = _coefficients.A.copy()  # (16, 16) stage coefficients, rows 13..15 are the extra stages
B = _coefficients.B.copy()  # (12,) weights of the 8th-order solution
C = _coefficients.C.copy()  # (16,) stage times
E3 = _coefficients.E3.copy()  # (13,) 3rd-order error estimator
E5 = _coefficients.E5.copy()  # (13,) 5th-order error estimator
D = _coefficients.D.copy()  # (4, 16) dense-output coefficients
