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


def test_generated_kernel_is_current():
    """walker_core/_dop853_kernel.py is exactly what tools/gen_dop853_kernel.py makes."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, str(root / "tools" / "gen_dop853_kernel.py"), "--check"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout


def test_kernel_step_matches_scipy_dop853():
    """One step of the compiled kernel equals SciPy's DOP853 step from the same state."""
    import numpy as np
    from scipy.integrate import DOP853

    from walker_core import WalkerParams
    from walker_core._dop853_kernel import rk_step
    from walker_core.dynamics import acceleration

    p = WalkerParams()
    par = p.as_array()
    feet = np.array([0.0, 0.0, 0.0, 0.0])  # x of both feet, then their heights
    contact = np.array([1, 0])
    s = np.array([0.01, 0.969, 1.05, -0.05])

    def fun(_t, y):
        out = np.empty(4)
        acceleration(y, feet, contact, par, out)
        return out

    solver = DOP853(fun, 0.0, s, 1.0, rtol=1e-12, atol=1e-12, first_step=0.01)
    solver.step()
    h = solver.t
    K = np.empty((16, 4))
    s_new = np.empty(4)
    rk_step(s, fun(0.0, s), h, feet, contact, par, K, s_new, 1e-12, 1e-12)
    np.testing.assert_allclose(s_new, solver.y, rtol=0, atol=1e-15)
