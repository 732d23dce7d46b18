"""Perturbation experiments: step down / up, pushes, rough ground (walker_core.robustness).

Each limit is checked against plain `simulate` runs (the public path, not the experiment's own
engine calls): the walker survives the limit and fails just above it."""

import math
import threading

import numpy as np
import pytest

from walker_core import (
    MapCancelled,
    StartState,
    StepGround,
    WalkerParams,
    find_gaits,
    max_push,
    max_step_down,
    max_step_up,
    rough_ground_survival,
    simulate,
)
from walker_core.robustness import RoughGround, rough_ground_for

P = WalkerParams()


@pytest.fixture(scope="module")
def gait():
    return find_gaits(P)[0]  # the assignment's stable (asymmetric) gait


def _start(g):
    return StartState(y=g.y, dy=g.dy)


def _step_run(g, h):
    ground = StepGround.single(0.5 * g.step_length, h)
    return simulate(P, 60.0, 0.01, start=_start(g), ground=ground)


@pytest.fixture(scope="module")
def down(gait):
    return max_step_down(P, gait)


def test_max_step_down_survives_its_limit_and_fails_just_above(gait, down):
    assert down.kind == "step_down" and down.unit == "m"
    assert 1e-3 < down.limit < 0.05  # millimetres to centimetres (README: 5.75 mm)
    assert not down.limit_censored
    assert _step_run(gait, -down.limit).status == "completed"
    above = down.failure_above_limit
    assert above is not None and not above.survived
    assert 0 < above.size - down.limit <= down.resolution == 1e-4
    run = _step_run(gait, -above.size)
    assert run.status == above.status != "completed"
    assert run.metrics.steps == above.steps
    assert above.mode in ("fell", "reversed", "tripped", "flight_then_fell", "flight_then_reversed")
    assert above.mode.endswith(above.status)
    assert (run.metrics.flight_fraction > 0) == above.mode.startswith("flight_then_")


def test_scan_reports_first_failure_and_non_monotone_survival(down):
    sizes = [o.size for o in down.scan]
    assert sizes[0] == 0.0 and down.scan[0].survived
    first = next(o for o in down.scan if not o.survived)
    assert down.first_failure == first
    later = [o.size for o in down.scan if o.size > first.size and o.survived]
    if later:
        assert down.survives_again_at == later[0]
    else:
        assert math.isnan(down.survives_again_at)
    assert down.runs >= len(down.scan)


def test_gait_settled_on_below_the_step_is_the_lower_levels_find_gaits_gait(down):
    s = down.settled
    assert s is not None and s.recovery_steps > 0
    h = down.limit
    assert abs(s.energy - (P.energy + P.mass * P.gravity * h)) < 1e-6
    lower = find_gaits(P.replace(energy=s.energy))
    best = min(lower, key=lambda g: math.hypot(g.y - s.y, g.dy - s.dy))
    assert math.hypot(best.y - s.y, best.dy - s.dy) < 1e-8
    assert abs(best.spectral_radius - s.spectral_radius) < 1e-6


def test_max_step_up(gait):
    up = max_step_up(P, gait, identify_gait=False)
    assert up.kind == "step_up" and 0 < up.limit < 0.05
    assert up.settled is None
    assert _step_run(gait, up.limit).status == "completed"
    assert _step_run(gait, up.failure_above_limit.size).status != "completed"


@pytest.mark.parametrize("direction", ["forward", "up"])
def test_max_push_matches_simulate_with_the_pushed_state(gait, direction):
    r = max_push(P, gait, direction, identify_gait=False)
    assert r.unit == "m/s" and r.limit > 0

    def run(size):
        dx, dy = gait.dx, gait.dy
        if direction == "forward":
            dx += size
        else:
            dy += size
        energy = P.energy + 0.5 * P.mass * (dx**2 + dy**2 - gait.dx**2 - gait.dy**2)
        return simulate(P.replace(energy=energy), 60.0, 0.01, start=StartState(y=gait.y, dy=dy))

    assert run(r.limit).status == "completed"
    assert run(r.failure_above_limit.size).status != "completed"


def test_backward_push_scan_stays_below_the_forward_speed(gait):
    r = max_push(P, gait, "backward", identify_gait=False, scan=[0.0, 0.5, 1.0, 2.0])
    assert max(o.size for o in r.scan) < gait.dx


def test_rough_ground_survival_is_reproducible_and_parallel_equals_serial(gait):
    serial = rough_ground_survival(P, gait, 0.001, n_grounds=12, workers=1)
    parallel = rough_ground_survival(P, gait, 0.001, n_grounds=12, workers=2)
    np.testing.assert_array_equal(serial.survived, parallel.survived)
    np.testing.assert_array_equal(serial.steps, parallel.steps)
    assert serial.status == parallel.status
    assert 0.0 <= serial.probability <= 1.0
    # each run is the plain simulation over that seed's ground
    ground = rough_ground_for(P, gait, 0.001, serial.block_width, 3, 60.0)
    assert isinstance(ground, RoughGround) and ground.start == 0.5 * gait.step_length
    run = simulate(P, 60.0, 0.01, start=_start(gait), ground=ground)
    assert run.status == serial.status[3] and run.metrics.steps == serial.steps[3]
    flat = rough_ground_survival(P, gait, 0.0, n_grounds=3, workers=1)
    assert flat.probability == 1.0


def test_rough_ground_cancel_and_progress(gait):
    seen = []
    cancel = threading.Event()

    def progress(done, total):
        seen.append((done, total))
        if done > 0:
            cancel.set()

    with pytest.raises(MapCancelled):
        rough_ground_survival(P, gait, 0.002, n_grounds=40, workers=1, progress=progress,
                              cancel=cancel)  # fmt: skip
    assert seen[0] == (0, 40)


def test_bad_arguments_name_the_field(gait):
    with pytest.raises(ValueError, match="direction = 'sideways'"):
        max_push(P, gait, "sideways")
    with pytest.raises(ValueError, match="survival_time"):
        max_step_down(P, gait, survival_time=0.0)
    with pytest.raises(ValueError, match="resolution"):
        max_step_down(P, gait, resolution=-1.0)
    with pytest.raises(ValueError, match=r"scan\[1\] must be a finite number"):
        max_step_down(P, gait, scan=[0.0, math.nan])
    with pytest.raises(ValueError, match="scan: values must be >= 0 and strictly increasing"):
        max_step_down(P, gait, scan=[0.0, 0.02, 0.01])
    with pytest.raises(ValueError, match="gait must be a PeriodicGait"):
        max_step_down(P, {"y": 0.97})
    with pytest.raises(ValueError, match="roughness"):
        rough_ground_survival(P, gait, -0.1)
    with pytest.raises(ValueError, match="n_grounds"):
        rough_ground_survival(P, gait, 0.001, n_grounds=0)


def test_results_serialise(down):
    d = down.to_dict()
    assert d["limit"] == down.limit
    assert d["settled"]["recovery_steps"] == down.settled.recovery_steps
    assert isinstance(d["settled"]["eigenvalues"][0]["re"], float)
    assert len(d["scan"]) == len(down.scan)
