"""Frame pacing of a tab's 3D session: the page may ask for fewer frames than FRAME_RATE."""

import contextlib

import pytest

from server.scene import FRAME_RATE, MIN_FRAME_RATE, Session
from walker_core import WalkerParams, simulate


class _Client:
    @contextlib.contextmanager
    def atomic(self):
        yield


class _Drawing:
    def __init__(self):
        self.times = []

    def draw(self, t):
        self.times.append(t)


def _session():
    s = Session("a" * 24)
    s.traj = simulate(WalkerParams(), 10.0, 0.005)
    s.client, s.drawing = _Client(), _Drawing()
    return s


def _run(session, seconds, tick):
    import time

    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        session.advance(tick)
        time.sleep(tick)
    return session.frames


def test_full_rate_by_default():
    s = _session()
    assert s.frame_rate == FRAME_RATE
    frames = _run(s, 0.3, 1.0 / 240)
    assert frames > 0.3 * FRAME_RATE * 0.6


def test_page_can_ask_for_fewer_frames():
    s = _session()
    s.control({"type": "fps", "value": 10})
    frames = _run(s, 0.5, 1.0 / 240)
    assert frames <= 0.5 * 10 + 2
    assert s.t > 0.4  # the animation clock still runs at full speed
    assert s.state()["fps"] == 10


@pytest.mark.parametrize("value", [0, MIN_FRAME_RATE - 1, FRAME_RATE + 1, "x"])
def test_fps_out_of_range(value):
    s = _session()
    with pytest.raises(ValueError):
        s.control({"type": "fps", "value": value})
