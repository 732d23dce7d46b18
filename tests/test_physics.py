"""Physics invariants of `simulate`: energy, event conditions, phases, symmetry of the rules."""

import math

import numpy as np
import pytest

from walker_core import StartState, WalkerParams, simulate

from .reference_solver import reference_simulate

ASSIGNMENT = WalkerParams()


@pytest.fixture(scope="module")
def long_run():
    return simulate(ASSIGNMENT, duration=100.0, sample_dt=1e-3)


def test_initial_speed_from_energy():
    traj = simulate(ASSIGNMENT, duration=0.1)
    assert traj.dx[0] == pytest.approx(1.0517128885, abs=1e-9)
    assert traj.energy.total[0] == pytest.approx(810.0, abs=1e-9)


def test_energy_conserved_over_100_s(long_run):
    assert long_run.status == "completed"
    assert long_run.metrics.energy_drift <= 1e-6
    assert np.abs(long_run.energy.total - 810.0).max() <= 1e-6


def test_event_conditions_hold_at_event_times(long_run):
    p = ASSIGNMENT
    for e in long_run.events:
        if e.kind == "touchdown":
            assert abs(e.y - p.touchdown_height) < 1e-11
            assert abs(e.foot_x - (e.x + p.touchdown_reach)) < 1e-12
            assert e.dy < 0  # touchdown only going down
        else:
            assert abs(math.hypot(e.x - e.foot_x, e.y) - p.rest_length) < 1e-11
            # the leg is lengthening at take-off
            assert (e.x - e.foot_x) * e.dx + e.y * e.dy > 0


def test_event_times_over_100_s_match_the_reference(long_run):
    """Every touchdown and take-off of the 100 s run at the time, leg and foot of the
    independent solve_ivp reference (tests/reference_solver.py), within 1e-9 s (measured:
    4.3e-11 s over the six 10 s cases of test_reference.py)."""
    ref = reference_simulate(68.0, 10_000.0, 810.0, 100.0, 1e-3)
    assert ref.status == "completed" and len(ref.events) == len(long_run.events) > 400
    assert [(e.kind, e.leg) for e in long_run.events] == [(k, leg) for _, k, leg, _ in ref.events]
    dt = np.array([e.t for e in long_run.events]) - np.array([e[0] for e in ref.events])
    assert np.abs(dt).max() < 1e-9
    foot = np.array([e.foot_x for e in long_run.events]) - np.array([e[3] for e in ref.events])
    assert np.abs(foot).max() < 1e-8


def test_legs_alternate_and_phases(long_run):
    touchdowns = [e.leg for e in long_run.events if e.kind == "touchdown"]
    assert touchdowns[0] == 2
    assert all(a != b for a, b in zip(touchdowns, touchdowns[1:], strict=False))
    # walking: each touchdown followed by a take-off of the other leg
    kinds = [e.kind for e in long_run.events]
    assert all(a != b for a, b in zip(kinds, kinds[1:], strict=False))
    assert set(np.unique(long_run.phase)) == {1, 2}
    assert long_run.gait == "walking"


def test_forces_consistent(long_run):
    for leg in long_run.legs:
        on = leg.in_contact
        assert np.all(np.isnan(leg.foot_x[~on]))
        assert np.all(leg.force[~on] == 0)
        assert np.all(leg.force[on] >= -1e-9)  # legs only push
        np.testing.assert_allclose(np.hypot(leg.force_x, leg.force_y), np.abs(leg.force), atol=1e-9)
        assert np.all(leg.length[on] <= ASSIGNMENT.rest_length + 1e-12)


def test_newton_second_law_on_samples(long_run):
    """Finite-difference acceleration of the samples equals the sum of leg forces / m, in x and
    in y (where gravity pulls too)."""
    p = ASSIGNMENT
    dt = long_run.sample_dt
    fx = long_run.legs[0].force_x + long_run.legs[1].force_x
    fy = long_run.legs[0].force_y + long_run.legs[1].force_y
    ax = np.gradient(long_run.dx, dt)
    ay = np.gradient(long_run.dy, dt)
    smooth = long_run.phase[1:-1] == long_run.phase[:-2]
    smooth &= long_run.phase[1:-1] == long_run.phase[2:]
    idx = np.nonzero(smooth)[0] + 1
    np.testing.assert_allclose(ax[idx], fx[idx] / p.mass, atol=2e-3)
    np.testing.assert_allclose(ay[idx], fy[idx] / p.mass - p.gravity, atol=2e-3)
    # ... and the vertical force holds the mass up: on average over whole steps it carries mg
    assert abs(fy.mean() / p.body_weight - 1.0) < 1e-2


def test_metrics_of_assignment(long_run):
    m = long_run.metrics
    assert m.mean_speed == pytest.approx((long_run.x[-1] - long_run.x[0]) / 100.0, rel=1e-9)
    assert m.max_speed == pytest.approx(long_run.dx.max())
    assert m.steps == sum(e.kind == "touchdown" for e in long_run.events)
    assert 0.0 < m.double_support_fraction < 1.0
    assert m.flight_fraction == 0.0
    # the assignment reports 1.1002 m/s mean and 1.1662 m/s max over 100 s
    assert m.mean_speed == pytest.approx(1.1002, abs=5e-4)
    assert m.max_speed == pytest.approx(1.1662, abs=3e-3)


def test_mirror_start_mirrors_legs():
    """Swapping which leg starts in stance swaps the legs and nothing else."""
    a = simulate(ASSIGNMENT, 5.0)
    b = simulate(ASSIGNMENT, 5.0, start=StartState(foot_1=None, foot_2=0.0, next_touchdown_leg=1))
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.legs[0].force, b.legs[1].force, rtol=0, atol=1e-8)
    assert [e.leg for e in a.events] == [3 - e.leg for e in b.events]


def test_translation_invariance():
    """Moving the start and the foot by the same distance moves the whole run by it."""
    a = simulate(ASSIGNMENT, 5.0)
    b = simulate(ASSIGNMENT, 5.0, start=StartState(x=5.0, foot_1=5.0))
    np.testing.assert_allclose(b.x - 5.0, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-9)
    assert [(e.kind, e.leg) for e in a.events] == [(e.kind, e.leg) for e in b.events]
    # the metrics do not depend on where the walk starts
    assert b.metrics.mean_speed == pytest.approx(a.metrics.mean_speed, abs=1e-9)
    assert b.metrics.mean_step_length == pytest.approx(a.metrics.mean_step_length, abs=1e-9)


def test_flight_is_ballistic():
    """A start in flight (both legs swinging) follows the parabola until touchdown."""
    start = StartState(x=0.0, y=1.2, dy=0.0, foot_1=None, foot_2=None, next_touchdown_leg=1)
    p = WalkerParams(energy=1200.0)
    traj = simulate(p, 0.5, 1e-3, start=start)
    t_td = traj.events[0].t
    assert traj.events[0].leg == 1
    mask = traj.t < t_td
    y_exact = 1.2 - 0.5 * p.gravity * traj.t[mask] ** 2
    np.testing.assert_allclose(traj.y[mask], y_exact, atol=1e-12)
    np.testing.assert_allclose(np.diff(traj.dx[mask]), 0.0, atol=1e-12)
    assert t_td == pytest.approx(math.sqrt(2 * (1.2 - p.touchdown_height) / p.gravity), abs=1e-11)


def test_fall_is_a_result():
    p = WalkerParams(touchdown_angle=80.0, stiffness=40_000.0, energy=1200.0)
    traj = simulate(p, 10.0)
    assert traj.status == "fell"
    assert traj.metrics.end_time < 10.0
    assert traj.y[-1] >= -1e-9
    assert traj.t[-1] <= traj.metrics.end_time
