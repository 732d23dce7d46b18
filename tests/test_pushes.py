"""Pushes in `simulate` (walker_core.push): a push at a VLO is `max_push`'s experiment, the energy
jumps by exactly the kinetic energy change, the run before a push is the unpushed run bit for
bit, pushes that never act are reported, and bad pushes are refused naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from walker_core import (
    MAX_PUSHES,
    Push,
    StartState,
    StepGround,
    WalkerParams,
    find_gaits,
    max_push,
    simulate,
)

PARAMS = WalkerParams()  # the assignment: 68 deg, 10 kN/m, 810 J


@pytest.fixture(scope="module")
def gait():
    return find_gaits(PARAMS, "walking")[0]  # the stable gait


@pytest.fixture(scope="module")
def plain():
    return simulate(PARAMS, 10.0, 0.005)


def _gait_start(gait) -> StartState:
    return StartState(x=0.0, y=gait.y, dy=gait.dy, foot_1=0.0)


def _same_run(a, b) -> None:
    for name, col in a.columns().items():
        assert np.array_equal(col, b.columns()[name], equal_nan=True), name
    assert a.events == b.events
    assert a.status == b.status and a.metrics == b.metrics
    for f in ("t", "x", "y", "dx", "dy", "stance_leg"):
        assert np.array_equal(getattr(a.vlo, f), getattr(b.vlo, f)), f


def test_no_pushes_is_the_plain_run_bit_for_bit(plain):
    _same_run(simulate(PARAMS, 10.0, 0.005, pushes=()), plain)
    assert plain.pushes == ()


def test_a_push_that_never_acts_leaves_the_run_bit_for_bit_and_is_reported(plain):
    late = simulate(PARAMS, 10.0, 0.005, pushes=[Push(time=12.0, dx=0.2)])
    _same_run(late, plain)
    (rec,) = late.pushes
    assert not rec.applied and math.isnan(rec.t) and rec.stance_leg == 0
    assert "ended" in rec.reason and "completed" in rec.reason
    # at the very end: no vertical leg orientation follows before the run ends
    last = simulate(PARAMS, 10.0, 0.005, pushes=[{"time": 9.999, "dx": 0.2}])
    assert not last.pushes[0].applied and "no vertical leg orientation" in last.pushes[0].reason
    assert last.to_dict()["pushes"][0]["applied"] is False


@pytest.mark.parametrize("size, direction", [(0.05, "forward"), (0.4, "forward"),
                                             (0.05, "backward")])  # fmt: skip
def test_a_push_at_the_start_vlo_is_max_pushs_experiment(gait, size, direction):
    limit = max_push(PARAMS, gait, direction, scan=[size], survival_time=20.0,
                     identify_gait=False)  # fmt: skip
    expected = limit.scan[0]
    dx = size if direction == "forward" else -size
    traj = simulate(PARAMS, 20.0, 0.01, _gait_start(gait), pushes=[Push(0.0, dx=dx)])
    rec = traj.pushes[0]
    assert rec.applied and rec.t == 0.0 and rec.stance_leg == 1
    assert traj.status == expected.status
    assert traj.metrics.steps == expected.steps
    assert traj.metrics.end_time == pytest.approx(expected.end_time, abs=1e-6)
    assert traj.dx[0] == pytest.approx(rec.dx_before + dx, abs=1e-12)


def test_a_later_push_acts_at_the_next_vlo_as_max_push_from_there(gait):
    size = 0.4  # falls
    expected = max_push(PARAMS, gait, "forward", scan=[size], survival_time=20.0,
                        identify_gait=False).scan[0]  # fmt: skip
    traj = simulate(PARAMS, 20.0 + gait.step_duration, 0.01, _gait_start(gait),
                    pushes=[Push(time=0.01, dx=size)])  # fmt: skip
    rec = traj.pushes[0]
    # the first VLO after t = 0.01 s is one step on, with the mass over the new stance foot
    assert rec.applied and rec.t == pytest.approx(gait.step_duration, abs=1e-7)
    assert rec.stance_leg == 2 and rec.x == pytest.approx(gait.step_length, abs=1e-7)
    assert rec.dx_before == pytest.approx(gait.dx, abs=1e-7)
    assert traj.status == expected.status
    assert traj.metrics.steps == expected.steps + 1
    assert traj.metrics.end_time - rec.t == pytest.approx(expected.end_time, abs=1e-5)


def test_energy_after_the_push_is_e_plus_the_kinetic_energy_change(plain):
    traj = simulate(PARAMS, 10.0, 0.005, pushes=[Push(time=3.0, dx=0.1, dy=-0.05)])
    rec = traj.pushes[0]
    assert rec.applied and rec.t >= 3.0
    m = PARAMS.mass
    d_ke = 0.5 * m * ((rec.dx_before + 0.1) ** 2 - rec.dx_before**2
                      + (rec.dy_before - 0.05) ** 2 - rec.dy_before**2)  # fmt: skip
    assert rec.energy_after - rec.energy_before == pytest.approx(d_ke, abs=1e-9)
    assert rec.energy_before == pytest.approx(PARAMS.energy, abs=1e-7)
    total = traj.energy.total
    k = int(np.searchsorted(traj.t, rec.t))  # first sample at or after the push
    assert np.all(np.abs(total[:k] - PARAMS.energy) < 1e-7)
    assert np.all(np.abs(total[k:] - rec.energy_after) < 1e-7)
    assert abs(d_ke) > 1.0  # a real jump, which the drift does not count
    assert traj.metrics.energy_drift < 1e-7
    # the run before the push is the unpushed run, on the same sample grid
    assert np.array_equal(traj.t, plain.t[: len(traj.t)]) and len(traj.t) > k
    assert np.array_equal(traj.x[:k], plain.x[:k]) and np.array_equal(traj.dx[:k], plain.dx[:k])
    assert traj.x[-1] != plain.x[-1]
    assert [e for e in traj.events if e.t < rec.t] == [e for e in plain.events if e.t < rec.t]


def test_pushes_on_one_vlo_add_up_and_are_reported_in_the_given_order(plain):
    vlo = plain.vlo.t[4]  # both pushes are timed after the VLO before it
    one = simulate(PARAMS, 6.0, 0.005, pushes=[Push(vlo - 0.05, dx=0.1)])
    two = simulate(PARAMS, 6.0, 0.005, pushes=[Push(vlo - 0.01, dx=0.04),
                                              Push(vlo - 0.05, dx=0.06)])  # fmt: skip
    assert [p.push.dx for p in two.pushes] == [0.04, 0.06]
    assert two.pushes[0].t == two.pushes[1].t == one.pushes[0].t
    assert two.pushes[0].energy_after - two.pushes[1].energy_before == pytest.approx(
        one.pushes[0].energy_after - one.pushes[0].energy_before, abs=1e-9
    )
    assert one.pushes[0].t == vlo
    assert two.x[-1] == pytest.approx(one.x[-1], abs=1e-8)


def test_pushes_at_coarse_sampling_act_at_successive_vlos():
    # samples 2 s apart: the second push's VLO comes before the next sample time
    vt = simulate(PARAMS, 8.0, 2.0).vlo.t
    times = [0.5 * (vt[1] + vt[2]), 0.5 * (vt[2] + vt[3])]
    traj = simulate(PARAMS, 8.0, 2.0, pushes=[Push(times[0], dx=0.02), Push(times[1], dx=-0.02)])
    a, b = traj.pushes
    assert a.applied and b.applied and times[0] <= a.t < times[1] <= b.t
    assert a.t == pytest.approx(vt[2], abs=1e-9)
    assert np.array_equal(traj.t, np.arange(5) * 2.0)
    vlo_t = traj.vlo.t.tolist()
    assert a.t in vlo_t and b.t in vlo_t and vlo_t == sorted(vlo_t)
    assert len(set(vlo_t)) == len(vlo_t)  # no crossing counted twice at a push
    assert traj.metrics.energy_drift < 1e-7


def test_a_push_that_stops_the_walker_is_a_reversal():
    traj = simulate(PARAMS, 10.0, 0.005, pushes=[Push(2.0, dx=-5.0)])
    rec = traj.pushes[0]
    assert rec.applied and traj.status == "reversed"
    assert traj.metrics.end_time == rec.t and traj.t[-1] < rec.t


def test_pushes_work_on_uneven_ground():
    ground = StepGround.single(2.0, -0.002)
    plain = simulate(PARAMS, 10.0, 0.005, ground=ground)
    traj = simulate(PARAMS, 10.0, 0.005, ground=ground, pushes=[Push(4.0, dx=0.05)])
    rec = traj.pushes[0]
    assert rec.applied and rec.x > 2.0  # on the lower level
    # E stays the total with y from height 0 through the step; the push adds dKE to it
    assert rec.energy_before == pytest.approx(PARAMS.energy, abs=1e-7)
    k = int(np.searchsorted(traj.t, rec.t))
    assert np.all(np.abs(traj.energy.total[k:] - rec.energy_after) < 1e-7)
    assert np.array_equal(traj.x[:k], plain.x[:k])
    assert traj.ground == ground


def test_push_figures_and_json_carry_the_push():
    traj = simulate(PARAMS, 6.0, 0.005, pushes=[Push(2.0, dx=0.3)])
    d = traj.to_dict()["pushes"][0]
    assert d["applied"] is True and d["dx"] == 0.3 and d["t"] == traj.pushes[0].t
    assert traj.pushes[0].label() == "push +0.30 m/s forward"


@pytest.mark.parametrize("kwargs, words", [
    ({"time": -1.0}, ["push.time", "0 <= push.time"]),
    ({"time": math.inf}, ["push.time", "finite"]),
    ({"dx": math.nan}, ["push.dx", "finite"]),
    ({"dx": 10.5}, ["push.dx", "-10 <= push.dx <= 10"]),
    ({"dy": -11.0}, ["push.dy", "-10 <= push.dy <= 10"]),
    ({"dy": "up"}, ["push.dy", "finite number"]),
    ({"dx": True}, ["push.dx", "finite number"]),
])  # fmt: skip
def test_a_bad_push_is_refused_naming_the_field(kwargs, words):
    with pytest.raises(ValueError) as err:
        Push(**kwargs)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("pushes, words", [
    ([{"time": 1.0, "dx": 12.0}], ["pushes[0].dx = 12 m/s", "-10 <= pushes[0].dx <= 10"]),
    ([Push(1.0), {"time": -2.0}], ["pushes[1].time"]),
    ([{"time": 1.0, "speed": 1.0}], ["pushes[0]", "unknown field 'speed'"]),
    ([3.0], ["pushes[0] must be a Push"]),
    (Push(1.0), ["pushes must be a list"]),
    ([Push(float(i)) for i in range(MAX_PUSHES + 1)], ["at most 20 pushes", "21"]),
])  # fmt: skip
def test_bad_pushes_in_simulate_are_refused_naming_the_field(pushes, words):
    with pytest.raises(ValueError) as err:
        simulate(PARAMS, 1.0, 0.01, pushes=pushes)
    for w in words:
        assert w in str(err.value)


def test_max_pushes_are_accepted():
    traj = simulate(PARAMS, 2.0, 0.01, pushes=[Push(0.05 * i, dx=0.001) for i in range(20)])
    assert len(traj.pushes) == MAX_PUSHES and all(p.applied for p in traj.pushes)


def test_samples_after_a_push_are_at_their_grid_times():
    # the same pushed run sampled at 5 ms and at 1 ms: every 5th fine sample is a coarse one
    pushes = [Push(2.0, dx=0.04), Push(5.0, dy=0.03)]
    coarse = simulate(PARAMS, 8.0, 0.005, pushes=pushes)
    fine = simulate(PARAMS, 8.0, 0.001, pushes=pushes)
    assert [p.t for p in coarse.pushes] == pytest.approx([p.t for p in fine.pushes], abs=1e-10)
    assert len(coarse.t) == len(fine.t[::5]) == 1601
    for name in ("x", "y", "dx", "dy"):
        np.testing.assert_allclose(getattr(coarse, name), getattr(fine, name)[::5], atol=1e-8,
                                   rtol=0, err_msg=name)  # fmt: skip
