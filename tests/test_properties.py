"""Property tests over a wide parameter box: valid parameters never raise, energy is conserved,
legs follow the alternation rules, and status / gait are documented values."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from walker_core import GAITS, STATUSES, WalkerParams, simulate

P0 = WalkerParams()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    alpha=st.floats(40.0, 89.0),
    k=st.floats(1_000.0, 200_000.0),
    extra=st.floats(0.0, 600.0),
)
def test_wide_box(alpha, k, extra):
    spring = 0.5 * k * 0.03**2
    energy = P0.mass * P0.gravity * 0.97 + spring + extra
    p = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy)
    traj = simulate(p, duration=5.0, sample_dt=5e-3)
    assert traj.status in STATUSES
    assert traj.gait in GAITS
    assert traj.metrics.energy_drift <= 1e-6 * max(1.0, energy / 810.0)
    # the rules of alternation: only a swinging leg touches down; in flight it is the leg that
    # did not take off last; only a leg on the ground takes off
    on_ground = {1: True, 2: False}
    last_takeoff = 1
    for e in traj.events:
        other = 3 - e.leg
        if e.kind == "touchdown":
            assert not on_ground[e.leg]
            if not on_ground[other]:
                assert e.leg != last_takeoff
            on_ground[e.leg] = True
        else:
            assert on_ground[e.leg]
            on_ground[e.leg] = False
            last_takeoff = e.leg
    assert len(traj.t) >= 1
    assert math.isfinite(traj.metrics.mean_speed)
    if traj.status == "fell":
        assert traj.metrics.end_time < 5.0
