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


@pytest.fixture(scope="module", params=[c.values for c in CASES], ids=[c.id for c in CASES])
def case(request):
    alpha, k, energy, status, gait = request.param
    duration, dt = 10.0, 1e-3
    params = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy)
    traj = simulate(params, duration, dt)
    ref = reference_simulate(alpha, k, energy, duration, dt)
    return params, traj, ref, status, gait


def _common(traj, ref) -> int:
    n = min(len(traj.t), int(np.isfinite(ref.states[:, 0]).sum()))
    assert n > 0.05 * len(ref.t)
    return n


def test_matches_reference(case):
    _, traj, ref, status, gait = case
    assert traj.status == ref.status == status
    assert traj.gait == gait
    # identical event sequences, times to well below the sample spacing (measured: <= 4.3e-11 s)
    ours = [(e.kind, e.leg) for e in traj.events]
    theirs = [(kind, leg) for _, kind, leg, _ in ref.events]
    assert ours == theirs
    assert len(ours) > 0
    np.testing.assert_allclose([e.t for e in traj.events], [e[0] for e in ref.events], atol=1e-9)
    np.testing.assert_allclose(
        [e.foot_x for e in traj.events], [e[3] for e in ref.events], rtol=0, atol=1e-9
    )
    assert abs(traj.metrics.end_time - ref.end_time) < 1e-9
    # the state on every common sample (measured: x, y <= 5e-11 m; dx, dy <= 3.5e-10 m/s)
    n = _common(traj, ref)
    for j, name in enumerate(("x", "y")):
        assert np.abs(getattr(traj, name)[:n] - ref.states[:n, j]).max() < 1e-9, name
    for j, name in ((2, "dx"), (3, "dy")):
        assert np.abs(getattr(traj, name)[:n] - ref.states[:n, j]).max() < 1e-8, name


def test_samples_match_forces_and_energies_recomputed_from_the_reference(case):
    """Each leg's foot, contact, length, force (and its x, y components acting on the mass),
    the energies and the phase, recomputed from the reference's states and events."""
    p, traj, ref, _, _ = case
    n = _common(traj, ref)
    event_times = np.array([e[0] for e in ref.events])
    m, k, l0, g = p.mass, p.stiffness, p.rest_length, p.gravity
    checked = 0
    for q in range(n):
        t = ref.t[q]
        if event_times.size and np.abs(event_times - t).min() < 1e-7:
            continue  # a sample this close to an event may fall on either side of it
        x, y, dx, dy = ref.states[q]
        feet = ref.contacts(t)
        assert traj.phase[q] == len(feet)
        spring = 0.0
        for leg in traj.legs:
            if leg.leg in feet:
                rx = x - feet[leg.leg]
                length = np.hypot(rx, y)
                force = k * (l0 - length)
                assert leg.in_contact[q] and abs(leg.foot_x[q] - feet[leg.leg]) < 1e-9
                assert abs(leg.length[q] - length) < 1e-9
                assert abs(leg.force[q] - force) < 1e-5  # N (k = 1e4..3e4 N/m)
                assert abs(leg.force_x[q] - force * rx / length) < 1e-5
                assert abs(leg.force_y[q] - force * y / length) < 1e-5
                spring += 0.5 * k * (l0 - length) ** 2
            else:
                assert not leg.in_contact[q] and np.isnan(leg.foot_x[q])
                assert leg.length[q] == l0  # a swinging leg is at rest length
                assert leg.force[q] == leg.force_x[q] == leg.force_y[q] == 0.0
        assert abs(traj.energy.kinetic[q] - 0.5 * m * (dx * dx + dy * dy)) < 1e-6
        assert abs(traj.energy.gravitational[q] - m * g * y) < 1e-6
        assert abs(traj.energy.spring[q] - spring) < 1e-6
        checked += 1
    assert checked > 0.9 * n


def test_metrics_match_the_reference(case):
    """Every metric from the reference's events and states: steps, mean step duration and
    length (between consecutive touchdowns / touchdown feet), double-support and flight fractions
    of the simulated time, mean speed (x_end - x_0) / t_end."""
    p, traj, ref, _, _ = case
    mt = traj.metrics
    td = [(t, foot) for t, kind, _, foot in ref.events if kind == "touchdown"]
    assert mt.steps == len(td)
    if len(td) > 1:
        assert abs(mt.mean_step_duration - np.diff([t for t, _ in td]).mean()) < 1e-9
        assert abs(mt.mean_step_length - np.diff([f for _, f in td]).mean()) < 1e-9
    phase = ref.phase_times()
    assert abs(phase.sum() - ref.end_time) < 1e-12
    assert abs(mt.double_support_fraction - phase[2] / ref.end_time) < 1e-9
    assert abs(mt.flight_fraction - phase[0] / ref.end_time) < 1e-9
    assert abs(mt.mean_speed - ref.final[0] / ref.end_time) < 1e-9
    assert abs(mt.max_speed - np.nanmax(ref.states[: len(traj.t), 2])) < 1e-8
    # energy drift: max |E(t) - E(0)| over the samples, both directions
    total = traj.energy.total
    assert mt.energy_drift == np.abs(total - total[0]).max()
    # peak vertical force of each leg (body weights) over the samples, from the reference
    n = _common(traj, ref)
    for leg in (1, 2):
        peak = 0.0
        for q in range(n):
            feet = ref.contacts(ref.t[q])
            if leg in feet:
                x, y = ref.states[q, :2]
                length = np.hypot(x - feet[leg], y)
                peak = max(peak, p.stiffness * (p.rest_length - length) * y / length)
        got = getattr(mt, f"peak_vertical_force_leg_{leg}")
        assert abs(got - peak / p.body_weight) < 1e-6, leg
