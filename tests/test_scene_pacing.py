"""Frame pacing of a tab's 3D session: the page may ask for fewer frames than FRAME_RATE.

The animator is driven here with a fake clock, so the counts do not depend on the machine."""

import contextlib

import pytest

import server.dashboard.scene as scene
from server.dashboard.scene import FRAME_RATE, MIN_FRAME_RATE, Session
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


@pytest.fixture
def clock(monkeypatch):
    now = [1000.0]
    monkeypatch.setattr(scene.time, "perf_counter", lambda: now[0])
    return now


def _session():
    s = Session("a" * 24)
    s.traj = simulate(WalkerParams(), 10.0, 0.005)
    s.client, s.drawing = _Client(), _Drawing()
    return s


def _run(session, clock, seconds, tick=1.0 / FRAME_RATE):
    for _ in range(round(seconds / tick)):
        clock[0] += tick
        session.advance(tick)
    return session.frames


def test_full_rate_by_default(clock):
    s = _session()
    assert s.frame_rate == FRAME_RATE
    assert _run(s, clock, 1.0) == FRAME_RATE  # one frame per animator tick


def test_page_can_ask_for_fewer_frames(clock):
    s = _session()
    s.control({"type": "fps", "value": 10})
    frames = _run(s, clock, 1.0)
    assert 9 <= frames <= 11
    assert s.t == pytest.approx(1.0)  # the animation clock still runs at full speed
    assert s.state()["fps"] == 10
    s.control({"type": "fps", "value": FRAME_RATE})
    assert _run(s, clock, 1.0) - frames == FRAME_RATE


@pytest.mark.parametrize("value", [0, MIN_FRAME_RATE - 1, FRAME_RATE + 1, "x"])
def test_fps_out_of_range(value):
    s = _session()
    with pytest.raises(ValueError, match="fps"):
        s.control({"type": "fps", "value": value})
