"""Event location: double crossings inside one step, restarts on an event surface."""

import math

import numpy as np
import pytest

from walker_core import StartState, WalkerParams, simulate

P = WalkerParams(energy=1000.0)


def _flight_start(rise_above_td: float, below: float) -> tuple[StartState, float]:
    """In flight, y_td - below, rising so that the apex is rise_above_td above y_td."""
    y0 = P.touchdown_height - below
    dy0 = math.sqrt(2 * P.gravity * (below + rise_above_td))
    return StartState(x=0.0, y=y0, dy=dy0, foot_1=None, foot_2=None, next_touchdown_leg=1), dy0


@pytest.mark.parametrize("below", np.linspace(1e-4, 0.4, 40))
def test_brief_excursion_above_touchdown_height_is_seen(below):
    """y rises above l0 sin(alpha) for ~18 ms and falls back. Ballistic flight is integrated
    exactly, so steps grow to their 0.1 s cap and, for many of these starts, both ends of the step
    lie below the surface; the downward crossing must still be found at its analytic time."""
    start, dy0 = _flight_start(4e-4, below)
    traj = simulate(P, 1.0, 1e-3, start=start)
    assert traj.events, "touchdown missed"
    td = traj.events[0]
    assert td.kind == "touchdown" and td.leg == 1
    g = P.gravity
    t_exact = (dy0 + math.sqrt(dy0**2 - 2 * g * below)) / g
    assert td.t == pytest.approx(t_exact, abs=1e-10)


def test_never_triggers_twice_after_restart():
    """Running: a touchdown from flight restarts on the touchdown surface of the other leg."""
    traj = simulate(WalkerParams(touchdown_angle=74.0, stiffness=30_000.0, energy=1200.0), 3.0)
    assert traj.gait == "running"
    times = np.array([e.t for e in traj.events])
    assert np.all(np.diff(times) > 1e-4)
    for a, b in zip(traj.events, traj.events[1:], strict=False):
        assert (a.kind, a.leg) != (b.kind, b.leg)


def test_start_on_the_surface_does_not_trigger():
    """Starting exactly at the touchdown height going down is not a crossing from above."""
    start = StartState(x=0.0, y=P.touchdown_height, dy=-0.1, foot_1=0.0)
    traj = simulate(P, 0.05, 1e-3, start=start)
    assert all(e.t > 0.0 for e in traj.events)
    assert not any(e.kind == "touchdown" and e.t < 1e-9 for e in traj.events)


@pytest.mark.parametrize("dy0", [0.0, 0.5, 1.0])
def test_flight_apex_below_touchdown_height_is_a_fall_at_the_apex(dy0):
    """A flight whose apex stays below l0 sin(alpha) can never touch down on flat ground: the run
    ends "fell" at the apex (t = dy0 / g, exact parabola), not later when y reaches 0."""
    y0 = P.touchdown_height - 0.2
    assert y0 + dy0**2 / (2 * P.gravity) < P.touchdown_height
    start = StartState(x=0.0, y=y0, dy=dy0, foot_1=None, foot_2=None, next_touchdown_leg=1)
    traj = simulate(P, 2.0, 1e-3, start=start)
    assert traj.status == "fell"
    assert not traj.events
    assert traj.metrics.end_time == pytest.approx(dy0 / P.gravity, abs=1e-10)


def test_flight_apex_above_touchdown_height_still_touches_down():
    """The apex check only ends flights that cannot touch down."""
    start, _ = _flight_start(0.05, 0.1)
    traj = simulate(P, 0.6, 1e-3, start=start)
    assert traj.events and traj.events[0].kind == "touchdown"
