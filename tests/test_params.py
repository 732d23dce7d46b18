"""Validation of WalkerParams, StartState and simulate's arguments: clear ValueErrors."""

import math

import pytest

from walker_core import StartState, WalkerParams, simulate


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("touchdown_angle", 0.0, "0 < touchdown_angle < 90"),
        ("touchdown_angle", 90.0, "0 < touchdown_angle < 90"),
        ("touchdown_angle", math.nan, "finite"),
        ("stiffness", -1.0, "stiffness > 0"),
        ("stiffness", math.inf, "finite"),
        ("mass", 0.0, "mass > 0"),
        ("rest_length", -1.0, "rest_length > 0"),
        ("gravity", 0.0, "gravity > 0"),
        ("energy", "810", "finite number"),
        ("energy", True, "finite number"),
    ],
)
def test_bad_params_name_the_field(field, value, needle):
    with pytest.raises(ValueError) as err:
        WalkerParams(**{field: value})
    assert field in str(err.value)
    assert needle in str(err.value)


def test_params_are_immutable_and_replace_validates():
    p = WalkerParams()
    with pytest.raises(AttributeError):
        p.stiffness = 1.0  # type: ignore[misc]
    assert p.replace(stiffness=12_000.0).stiffness == 12_000.0
    with pytest.raises(ValueError, match="stiffness"):
        p.replace(stiffness=0.0)


def test_energy_too_low_for_start():
    with pytest.raises(ValueError, match="energy = 700 J is too low"):
        simulate(WalkerParams(energy=700.0), 1.0)


def test_stance_leg_longer_than_rest_length():
    with pytest.raises(ValueError, match="start.foot_1"):
        simulate(WalkerParams(), 1.0, start=StartState(x=0.5, y=0.97, foot_1=0.0))


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"y": 0.0}, "start.y"),
        ({"dy": math.nan}, "start.dy"),
        ({"next_touchdown_leg": 3}, "start.next_touchdown_leg"),
        ({"foot_2": "a"}, "start.foot_2"),
    ],
)
def test_bad_start(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        StartState(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"duration": 0.0}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 1e9}, "duration"),
        ({"duration": math.inf}, "duration"),
        ({"sample_dt": 0.0}, "sample_dt"),
        ({"sample_dt": 1e-7}, "sample_dt"),
        ({"duration": 100_000.0, "sample_dt": 1e-6}, "samples"),
        ({"rtol": 1.0}, "rtol"),
    ],
)
def test_bad_simulate_arguments(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        simulate(WalkerParams(), **kwargs)
