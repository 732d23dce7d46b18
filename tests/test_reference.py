"""walker_core.simulate against the independent solve_ivp reference (tests/reference_solver.py)."""

import numpy as np
import pytest

from walker_core import WalkerParams, simulate

from .reference_solver import reference_simulate

CASES = [
    pytest.param(68.0, 10_000.0, 810.0, "completed", "walking", id="assignment"),
    pytest.param(69.0, 14_000.0, 816.0, "completed", "walking", id="walk-69deg-14kN"),
    pytest.param(60.0, 10_000.0, 810.0, "completed", "walking", id="walk-60deg"),
    pytest.param(75.0, 10_000.0, 810.0, "fell", "mixed", id="falls"),
    pytest.param(74.0, 30_000.0, 1200.0, "reversed", "running", id="runs"),
    pytest.param(65.0, 15_000.0, 830.0, "reversed", "mixed", id="mixed-reverses"),
]


@pytest.mark.parametrize(("alpha", "k", "energy", "status", "gait"), CASES)
def test_matches_reference(alpha, k, energy, status, gait):
    duration, dt = 10.0, 1e-3
    traj = simulate(WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy), duration, dt)
    ref = reference_simulate(alpha, k, energy, duration, dt)
    assert traj.status == ref.status == status
    assert traj.gait == gait
    # identical event sequences, times to well below the sample spacing
    ours = [(e.kind, e.leg) for e in traj.events]
    theirs = [(kind, leg) for _, kind, leg, _ in ref.events]
    assert ours == theirs
    assert len(ours) > 0
    np.testing.assert_allclose([e.t for e in traj.events], [e[0] for e in ref.events], atol=1e-9)
    np.testing.assert_allclose(
        [e.foot_x for e in traj.events], [e[3] for e in ref.events], atol=1e-8
    )
    assert abs(traj.metrics.end_time - ref.end_time) < 1e-8
    # positions within 1e-7 m on every common sample
    n = min(len(traj.t), np.isfinite(ref.states[:, 0]).sum())
    assert n > 0.05 * len(ref.t)
    assert np.abs(traj.x[:n] - ref.states[:n, 0]).max() < 1e-7
    assert np.abs(traj.y[:n] - ref.states[:n, 1]).max() < 1e-7
    assert np.abs(traj.dx[:n] - ref.states[:n, 2]).max() < 1e-6
