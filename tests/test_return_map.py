"""The VLO / apex return map: agreement with `simulate`, outcomes, and input validation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from walker_core import StartState, StepResult, WalkerParams, return_map, simulate
from walker_core.return_map import OUTCOMES

P = WalkerParams()


def test_vlo_step_matches_the_first_vlo_of_a_simulation():
    traj = simulate(P, duration=2.0)
    r = return_map(P, 0.97, 0.0)
    assert isinstance(r, StepResult) and r.outcome == "ok" and r.ok
    assert r.touchdowns == 1 and r.flight_time == 0.0 and r.double_support_time > 0.0
    assert abs(r.y - traj.vlo.y[0]) < 1e-9
    assert abs(r.dy - traj.vlo.dy[0]) < 1e-9
    assert abs(r.dx - traj.vlo.dx[0]) < 1e-9
    assert abs(r.duration - traj.vlo.t[0]) < 1e-9
    touchdown = traj.events[0]
    assert touchdown.kind == "touchdown" and abs(r.length - touchdown.foot_x) < 1e-12
    assert r.x_rel == 0.0 or abs(r.x_rel) < 1e-9


def test_two_steps_chain_like_the_simulation():
    traj = simulate(P, duration=3.0)
    r1 = return_map(P, 0.97, 0.0)
    r2 = return_map(P, r1.y, r1.dy)
    assert abs(r2.y - traj.vlo.y[1]) < 1e-9 and abs(r2.dy - traj.vlo.dy[1]) < 1e-9


def test_energy_is_conserved_across_the_step():
    r = return_map(P, 0.965, 0.1)
    assert r.ok
    m, g, k, l0 = P.mass, P.gravity, P.stiffness, P.rest_length
    energy = 0.5 * m * (r.dx**2 + r.dy**2) + m * g * r.y + 0.5 * k * (l0 - r.y) ** 2
    assert abs(energy - P.energy) < 1e-8


def test_apex_section_lands_on_an_apex():
    r = return_map(P, 0.97, 0.0, section="apex")
    assert r.ok and abs(r.dy) < 1e-9 and r.x_rel != 0.0
    again = return_map(P, r.y, 0.0, section="apex", x_rel=r.x_rel)
    assert again.ok and abs(again.dy) < 1e-9


def test_a_flight_step_is_running_and_a_fall_is_a_result():
    running = return_map(P, 0.99, 0.5)
    assert running.outcome == "running" and running.flight_time > 0.0
    fell = return_map(P.replace(stiffness=2000.0), 0.9, -0.5)
    assert fell.outcome in ("fell", "reversed")
    assert fell.outcome != "ok" and math.isnan(fell.y)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"y": 1.2, "dy": 0.0}, "rest_length"),
        ({"y": -0.1, "dy": 0.0}, "y = "),
        ({"y": 0.97, "dy": 5.0}, "energy"),
        ({"y": math.nan, "dy": 0.0}, "y must be a finite number"),
        ({"y": 0.97, "dy": 0.0, "section": "top"}, "section"),
        ({"y": 0.97, "dy": 0.0, "rtol": 1.0}, "rtol"),
    ],
)
def test_invalid_states_raise_value_error_naming_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        return_map(P, **kwargs)


def test_params_must_be_walker_params():
    with pytest.raises(ValueError, match="WalkerParams"):
        return_map({"energy": 810}, 0.97, 0.0)


@settings(max_examples=60, deadline=None)
@given(
    alpha=st.floats(55.0, 85.0),
    k=st.floats(3000.0, 40000.0),
    y=st.floats(0.5, 0.999),
    s=st.floats(-0.99, 0.99),
)
def test_never_raises_for_valid_states(alpha, k, y, s):
    p = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=816.0)
    v2 = 2.0 / p.mass * (p.energy - p.mass * p.gravity * y - 0.5 * k * (1.0 - y) ** 2)
    if v2 <= 1e-6:
        with pytest.raises(ValueError):
            return_map(p, y, 0.0 if v2 <= 0 else 2.0 * math.sqrt(v2))
        return
    dy = s * math.sqrt(v2)
    r = return_map(p, y, dy)
    assert r.outcome in OUTCOMES
    if r.outcome in ("fell", "reversed", "no_section"):
        assert np.isnan(r.y) and np.isnan(r.dy)
    if r.outcome == "ok":
        assert 0.0 < r.y < p.rest_length and r.dx > 0.0 and r.duration > 0.0


def test_return_map_agrees_with_simulate_from_other_starts():
    for y, dy in ((0.96, 0.2), (0.975, -0.1)):
        r = return_map(P, y, dy)
        traj = simulate(P, duration=2.0, start=StartState(x=0.0, y=y, dy=dy))
        if r.ok:
            assert abs(r.y - traj.vlo.y[0]) < 1e-9 and abs(r.dy - traj.vlo.dy[0]) < 1e-9
        else:
            assert r.outcome in OUTCOMES


def test_to_dict_is_json_safe():
    import json

    d = return_map(P.replace(stiffness=2000.0), 0.9, -0.5).to_dict()
    assert d["outcome"] in ("fell", "reversed") and d["y"] is None
    json.dumps(d, allow_nan=False)
