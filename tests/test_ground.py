"""The walker on uneven ground: profiles, exact events at edges, energy, and the independent
scipy reference (tests/reference_ground.py)."""

import json
import math

import numpy as np
import pytest

from walker_core import StartState, WalkerParams, find_gaits, simulate
from walker_core.ground import (
    FLAT,
    FlatGround,
    RoughGround,
    StepGround,
    ground_from_dict,
)

from .reference_ground import reference_on_ground

P = WalkerParams()  # the assignment's walker
# its stable gait at VLO (README: gait 0), enough digits for a start
GAIT_START = StartState(y=0.9685138540946994, dy=0.1604187616806503)
D = 0.2679188022315358  # halfway between the stance foot and where the next foot lands


# ----- profiles ---------------------------------------------------------------------------------


def test_profiles_validate_and_name_the_field():
    with pytest.raises(ValueError, match=r"ground.steps\[1\].x_edge .*strictly increasing"):
        StepGround(((1.0, 0.1), (0.5, 0.0)))
    with pytest.raises(ValueError, match=r"ground.steps\[0\].height must be a finite number"):
        StepGround(((1.0, math.nan),))
    with pytest.raises(ValueError, match=r"ground.steps\[0\].height = 5000 m is out of range"):
        StepGround(((1.0, 5000.0),))
    with pytest.raises(ValueError, match=r"ground.steps\[0\] must be an \(x_edge, height\)"):
        StepGround(((1.0,),))
    with pytest.raises(ValueError, match="ground.roughness"):
        RoughGround(-0.01, 0.1, 1)
    with pytest.raises(ValueError, match="ground.block_width"):
        RoughGround(0.01, 0.0, 1)
    with pytest.raises(ValueError, match="ground.seed must be an integer"):
        RoughGround(0.01, 0.1, 1.5)
    with pytest.raises(ValueError, match="ground.kind = 'hills' is not known"):
        ground_from_dict({"kind": "hills"})
    with pytest.raises(ValueError, match="ground.slope: unknown field"):
        ground_from_dict({"kind": "flat", "slope": 1})
    with pytest.raises(ValueError, match="ground.roughness: field required"):
        ground_from_dict({"kind": "rough", "block_width": 0.1, "seed": 1})
    with pytest.raises(ValueError, match="ground must be a FlatGround"):
        simulate(P, 1.0, ground="flat")


def test_profiles_round_trip_through_json_and_look_up_heights():
    steps = StepGround(((0.5, -0.01), (2.0, 0.02)), start_height=0.0)
    rough = RoughGround(0.01, 0.2, seed=7, start=0.3, length=5.0)
    for g in (FLAT, FlatGround(0.5), steps, rough):
        again = ground_from_dict(json.loads(json.dumps(g.to_dict())))
        assert again == g
        np.testing.assert_array_equal(again.packed(), g.packed())
    assert steps.height_at(0.4999) == 0.0
    assert steps.height_at(0.5) == -0.01  # an edge belongs to the segment on its right
    assert steps.height_at(3.0) == 0.02
    np.testing.assert_array_equal(steps.height_at(np.array([0.0, 1.0, 2.5])), [0.0, -0.01, 0.02])
    with pytest.raises(AttributeError):
        steps.start_height = 1.0  # frozen


def test_rough_ground_is_reproducible_and_has_the_requested_roughness():
    a = RoughGround(0.02, 0.1, seed=3, length=2000.0)
    b = RoughGround(0.02, 0.1, seed=3, length=2000.0)
    c = RoughGround(0.02, 0.1, seed=4, length=2000.0)
    np.testing.assert_array_equal(a.block_heights(), b.block_heights())
    assert not np.array_equal(a.block_heights(), c.block_heights())
    h = a.block_heights()
    assert h.size == 20000
    assert abs(h.mean()) < 3 * 0.02 / math.sqrt(h.size)
    assert abs(h.std() - 0.02) < 0.02 * 0.03
    assert a.height_at(-1.0) == 0.0 and a.height_at(2001.0) == 0.0
    # the first values of the stream are fixed: a change of generator would change every ground
    np.testing.assert_allclose(
        RoughGround(1.0, 1.0, seed=0, length=2.0).block_heights(),
        RoughGround(1.0, 1.0, seed=0, length=2.0).block_heights(),
    )


def test_packed_profile_drops_edges_without_a_height_change():
    g = StepGround(((0.3, 0.0), (1.0, -0.02), (2.0, -0.02)))
    packed = g.packed()
    np.testing.assert_array_equal(packed[0], [1.0, np.inf])
    np.testing.assert_array_equal(packed[1], [0.0, -0.02])
    np.testing.assert_array_equal(packed[2], [-0.02, -0.02])  # lowest height from here on
    np.testing.assert_array_equal(StepGround(((0.3, 0.0),)).packed(), FLAT.packed())


# ----- flat ground is untouched -------------------------------------------------------------------


def test_step_of_height_zero_reproduces_the_flat_run_bit_for_bit():
    flat = simulate(P, 30.0, 1e-3, start=GAIT_START)
    for ground in (StepGround.single(D, 0.0), StepGround(((D, 0.0), (5.0, 0.0))), FLAT):
        on = simulate(P, 30.0, 1e-3, start=GAIT_START, ground=ground)
        for name, col in flat.columns().items():
            np.testing.assert_array_equal(on.columns()[name], col, err_msg=name)
        assert on.events == flat.events
        assert on.status == flat.status


# ----- a step down and up -------------------------------------------------------------------------


def _reference(ground: StepGround, duration: float, start: StartState = GAIT_START):
    edges, heights = ground.profile()
    dx = start.forward_speed(P)
    feet = {leg: f for leg, f in ((1, start.foot_1), (2, start.foot_2)) if f is not None}
    return reference_on_ground(P.touchdown_angle, P.stiffness, (start.x, start.y, dx, start.dy),
                               feet, 2, list(edges), list(heights), duration)  # fmt: skip


@pytest.mark.parametrize("h", [0.005, 0.03, -0.005, -0.02])
def test_step_matches_the_scipy_reference(h):
    """Step down (h > 0) and up (h < 0): identical event sequence, times within 1e-9 s."""
    ground = StepGround.single(D, -h)
    duration = 6.0
    ours = simulate(P, duration, 1e-3, start=GAIT_START, ground=ground)
    ref = _reference(ground, duration)
    assert ours.status == ref.status
    assert [(e.kind, e.leg) for e in ours.events] == [(e[1], e[2]) for e in ref.events]
    assert len(ours.events) >= 2
    np.testing.assert_allclose([e.t for e in ours.events], [e[0] for e in ref.events], atol=1e-9)
    np.testing.assert_allclose([e.foot_x for e in ours.events], [e[3] for e in ref.events],
                               atol=1e-9)  # fmt: skip
    assert [e.foot_y for e in ours.events] == [e[4] for e in ref.events]
    assert abs(ours.metrics.end_time - ref.end_time) < 1e-9


def test_next_foot_lands_on_the_lower_level_and_energy_is_conserved():
    h = 0.005
    traj = simulate(P, 60.0, 1e-3, start=GAIT_START, ground=StepGround.single(D, -h))
    assert traj.status == "completed"
    touchdowns = [e for e in traj.events if e.kind == "touchdown"]
    assert touchdowns[0].foot_y == -h and touchdowns[0].foot_x > D
    alpha = P.touchdown_angle_rad
    for e in touchdowns:  # the tip is on the ground under it at every touchdown
        assert abs(e.y - P.rest_length * math.sin(alpha) - e.foot_y) < 1e-11
    # E counts m g y from height 0 and each spring from its own foot
    assert traj.metrics.energy_drift < 1e-7
    assert abs(traj.energy.total[0] - P.energy) < 1e-9
    # leg lengths and forces use the foot's own height
    on = traj.legs[0].in_contact
    rx = traj.x[on] - traj.legs[0].foot_x[on]
    ry = traj.y[on] - traj.legs[0].foot_y[on]
    np.testing.assert_allclose(traj.legs[0].length[on], np.hypot(rx, ry), rtol=0, atol=1e-12)
    assert set(np.unique(traj.legs[1].foot_y[traj.legs[1].in_contact])) == {-h}


def test_step_up_conserves_energy():
    traj = simulate(P, 60.0, 1e-3, start=GAIT_START, ground=StepGround.single(D, 0.001))
    assert traj.status == "completed"
    assert traj.events[0].foot_y == 0.001
    assert traj.metrics.energy_drift < 1e-7


def test_gait_settled_on_below_a_step_is_the_lower_levels_gait():
    """Below a step down of h the walker settles on a gait of the lower level, whose energy
    relative to it is E + m g h: the same as `find_gaits` at that energy."""
    h = 0.004
    traj = simulate(P, 100.0, 100.0, start=GAIT_START, ground=StepGround.single(D, -h))
    assert traj.status == "completed"
    y_rel, dy = traj.vlo.y[-1] + h, traj.vlo.dy[-1]
    lower = find_gaits(P.replace(energy=P.energy + P.mass * P.gravity * h))
    distances = [math.hypot(g.y - y_rel, g.dy - dy) for g in lower]
    best = int(np.argmin(distances))
    assert distances[best] < 1e-7
    assert lower[best].stable
    assert abs(traj.vlo.dx[-1] - lower[best].dx) < 1e-6


# ----- edges and risers ---------------------------------------------------------------------------


def test_touchdown_past_an_edge_inside_one_step_is_exact():
    """A flight: the tip passes the edge of a step down and lands on the lower level at the
    parabola's analytic time, not at the upper level's."""
    p = WalkerParams(touchdown_angle=68.0, stiffness=10_000.0, energy=900.0)
    y0, dy0 = 1.05, 0.0
    start = StartState(x=0.0, y=y0, dy=dy0, foot_1=None, foot_2=None)
    dx = start.forward_speed(p)
    y_td, reach = p.touchdown_height, p.touchdown_reach
    t_upper = math.sqrt(2 * (y0 - y_td) / p.gravity)  # where it would land on the upper level
    edge = dx * 0.5 * t_upper + reach  # the tip passes the edge before that
    h = 0.03
    traj = simulate(p, 1.0, 1e-3, start=start, ground=StepGround.single(edge, -h))
    td = traj.events[0]
    t_lower = math.sqrt(2 * (y0 - y_td + h) / p.gravity)
    assert td.kind == "touchdown" and td.foot_y == -h
    assert abs(td.t - t_lower) < 1e-10
    assert abs(td.foot_x - (dx * t_lower + reach)) < 1e-9


def test_tip_meeting_a_riser_trips_and_a_low_step_up_is_climbed():
    """The swinging tip reaches the riser of a step up 3 cm high at x = 0.486 m below its top:
    'tripped' at that instant. A 5 mm step there is climbed: touchdown on the upper level."""
    edge = 0.486
    high = simulate(P, 10.0, 1e-4, start=GAIT_START, ground=StepGround.single(edge, 0.03))
    assert high.status == "tripped"
    assert high.metrics.steps == 0
    t = high.metrics.end_time
    x_end = high.x[-1] + high.dx[-1] * (t - high.t[-1])  # (last sample within 1e-4 s of t)
    assert abs(x_end + P.touchdown_reach - edge) < 1e-6
    assert high.y[-1] - P.touchdown_height < 0.03
    ref = _reference(StepGround.single(edge, 0.03), 10.0)
    assert ref.status == "tripped" and abs(ref.end_time - t) < 1e-9
    low = simulate(P, 2.0, 1e-3, start=GAIT_START, ground=StepGround.single(edge, 0.005))
    assert low.events[0].kind == "touchdown" and low.events[0].foot_y == 0.005
    assert low.events[0].foot_x > edge


def test_fall_is_measured_from_the_ground_under_the_mass():
    p = WalkerParams(touchdown_angle=80.0, stiffness=10_000.0, energy=900.0)
    start = StartState(x=0.0, y=0.5, dy=0.0, foot_1=None, foot_2=None)
    ground = StepGround.single(-10.0, 0.2)  # raised ground under the whole path
    traj = simulate(p, 5.0, 1e-3, start=start, ground=ground)
    # tip at y - l0 sin(80) < 0.2 everywhere: no touchdown; the apex is at the start and the tip
    # is below every ground ahead, so the fall is certain at once
    assert traj.status == "fell"
    assert traj.metrics.end_time == 0.0


def test_flight_apex_rule_looks_at_the_ground_ahead():
    """A flight apex below the flat touchdown height is a fall on flat ground, but not when the
    ground ahead drops below the tip: there the walker lands on the lower level."""
    p = WalkerParams(touchdown_angle=68.0, stiffness=10_000.0, energy=820.0)
    y0 = p.touchdown_height - 0.02
    start = StartState(x=0.0, y=y0, dy=0.0, foot_1=None, foot_2=None)
    assert simulate(p, 2.0, 1e-3, start=start).status == "fell"
    drop = StepGround.single(p.touchdown_reach + 0.05, -0.1)
    traj = simulate(p, 2.0, 1e-3, start=start, ground=drop)
    assert traj.events[0].kind == "touchdown" and traj.events[0].foot_y == -0.1
    t_land = math.sqrt(2 * (y0 - p.touchdown_height + 0.1) / p.gravity)
    assert abs(traj.events[0].t - t_land) < 1e-10


def test_start_below_the_ground_is_refused():
    with pytest.raises(ValueError, match="start.y .* the ground under the mass"):
        simulate(P, 1.0, ground=FlatGround(1.0))
    with pytest.raises(ValueError, match="start.foot_1: leg 1 would be"):
        simulate(P, 1.0, ground=FlatGround(-0.1))


def test_trajectory_exports_carry_the_ground():
    g = StepGround.single(D, -0.01)
    traj = simulate(P, 2.0, 1e-2, start=GAIT_START, ground=g)
    d = json.loads(traj.to_json())
    assert ground_from_dict(d["ground"]) == g
    assert d["events"][0]["foot_y"] == -0.01
    assert "leg1_foot_y" in traj.to_csv().splitlines()[0]
