"""The DOP853 tableau satisfies the Runge-Kutta order conditions it is used for."""

import numpy as np

from walker_core._tableau import N_STAGES, A, B, C


def test_row_sums_equal_nodes():
    np.testing.assert_allclose(A[:N_STAGES, :N_STAGES].sum(axis=1), C[:N_STAGES], atol=1e-14)


def test_quadrature_conditions_to_order_8():
    # sum_i b_i c_i^(q-1) = 1/q for q = 1..8 (the bushy-tree conditions)
    c = C[:N_STAGES]
    for q in range(1, 9):
        assert abs(B @ c ** (q - 1) - 1.0 / q) < 1e-13, q


def test_some_nonlinear_conditions():
    a = A[:N_STAGES, :N_STAGES]
    c = C[:N_STAGES]
    assert abs(B @ (a @ c) - 1.0 / 6.0) < 1e-13
    assert abs(B @ (a @ (a @ c)) - 1.0 / 24.0) < 1e-13
    assert abs(B @ (c * (a @ c)) - 1.0 / 8.0) < 1e-13
