"""A slider step reloads a tab's 3D scene in place: the same nodes, only the moving parts
updated (the browser then applies a few node updates instead of rebuilding its scene), and
what is drawn is what a scene built from scratch for the new run draws. A run on other
ground (or whose grid must be wider) rebuilds the scene."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

import server.dashboard.scene as scene_module
from server.dashboard.scene import Session, WalkerDrawing
from walker_core import StepGround, WalkerParams, simulate


class _Handle:
    """A scene node: records the values set on it."""

    def __init__(self, scene: _Scene, path: str, props: dict) -> None:
        self.__dict__.update(props)
        self._scene, self._path = scene, path

    def remove(self) -> None:
        self._scene.removed.append(self._path)


class _Scene:
    """viser's scene API as WalkerDrawing uses it, recording what is added and removed."""

    def __init__(self) -> None:
        self.added: list[str] = []
        self.removed: list[str] = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def __getattr__(self, name: str):
        if not name.startswith("add_"):
            raise AttributeError(name)

        def add(path: str, *args, **props) -> _Handle:
            self.added.append(path)
            return _Handle(self, path, props)

        return add


class _Client:
    def __init__(self) -> None:
        self.scene = _Scene()

    @contextlib.contextmanager
    def atomic(self):
        yield


def _run(stiffness: float = 10_000.0, angle: float = 68.0, ground=None):
    return simulate(WalkerParams(touchdown_angle=angle, stiffness=stiffness), 10.0, 0.005,
                    ground=ground)  # fmt: skip


def _drawn(drawing: WalkerDrawing) -> dict:
    """What a drawing shows now: the mass, both legs, the trail, feet and markers (a hidden
    node's position is not compared)."""
    out = {
        "world": np.asarray(drawing.world.position),
        "mass": np.asarray(drawing.mass.vertices),
        "trail": np.asarray(drawing.trail.points),
    }
    for leg in (1, 2):
        out[f"leg{leg}"] = np.asarray(drawing.legs[leg].points)
        foot = drawing.feet[leg]
        out[f"foot{leg}"] = (foot.visible, np.asarray(getattr(foot, "position", (0.0, 0.0, 0.0))))
    for name in ("touchdown_marker", "takeoff_marker", "push_arrow"):
        marker = getattr(drawing, name)
        where = "points" if name == "push_arrow" else "position"
        out[name] = (marker.visible, np.asarray(getattr(marker, where, (0.0, 0.0, 0.0))))
    return out


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], tuple):
            assert a[key][0] == b[key][0], key
            if a[key][0]:
                np.testing.assert_array_equal(a[key][1], b[key][1], err_msg=key)
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.fixture
def session():
    s = Session("r" * 24)
    s.client = _Client()
    s.playing = False
    return s


def test_a_slider_step_keeps_the_nodes_and_draws_what_a_new_scene_draws(session, monkeypatch):
    wall = iter(range(10**6))  # the trail is redrawn at most every 50 ms of wall time: 1 s a call
    monkeypatch.setattr(scene_module.time, "perf_counter", lambda: float(next(wall)))
    assert session.load(_run(10_000.0), 1)
    scene = session.client.scene
    first, added = session.drawing, len(scene.added)
    assert scene.resets == 1 and added > 5
    session.t = 3.217
    step = _run(10_500.0)
    assert session.load(step, 2)
    assert session.drawing is first and session.drawing.traj is step
    assert scene.resets == 1 and len(scene.added) == added  # no node added, none rebuilt
    fresh = WalkerDrawing(_Scene(), step)
    for t in (0.0, 1.234, 3.217, 7.5, 10.0):  # the same picture at every time
        first.draw(t)
        fresh.draw(t)
        _assert_same(_drawn(first), _drawn(fresh))
    assert first.t_end == fresh.t_end and first.dt == fresh.dt
    np.testing.assert_array_equal(first.event_t, fresh.event_t)
    np.testing.assert_array_equal(first.swing_offset, fresh.swing_offset)


def test_a_fall_gets_its_label_and_a_completed_run_loses_it(session):
    short = simulate(WalkerParams(), 5.0, 0.005)  # 5 m: the same 20 m grid as the fall
    session.load(short, 1)
    scene = session.client.scene
    fell = simulate(WalkerParams(touchdown_angle=75.0), 5.0, 0.005)
    assert fell.status == "fell"
    session.load(fell, 2)
    assert scene.resets == 1  # in place
    assert session.drawing.outcome is not None and scene.added[-1] == "/world/outcome"
    session.load(simulate(WalkerParams(stiffness=10_200.0), 5.0, 0.005), 3)
    assert scene.resets == 1
    assert session.drawing.outcome is None and scene.removed == ["/world/outcome"]


def test_other_ground_or_a_wider_grid_rebuilds_the_scene(session):
    session.load(_run(), 1)
    scene = session.client.scene
    first = session.drawing
    session.load(_run(ground=StepGround.single(2.0, 0.02)), 2)
    assert scene.resets == 2 and session.drawing is not first
    again = session.drawing
    longer = simulate(WalkerParams(), 30.0, 0.005)  # walks three times as far: a wider grid
    session.load(longer, 3)
    assert scene.resets == 3 and session.drawing is not again


def test_a_new_viewer_gets_a_scene_from_scratch(session):
    session.load(_run(), 1)
    old = session.drawing
    session.attach(_Client())
    assert session.drawing is not old and session.client.scene.resets == 1


def test_a_push_shows_its_arrow_where_it_acted_then_hides_it(session):
    pushed = simulate(WalkerParams(), 10.0, 0.005, pushes=[{"time": 3.0, "dx": 0.3, "dy": -0.2}])
    (push,) = pushed.pushes
    assert push.applied and push.t >= 3.0
    session.load(_run(), 1)
    session.load(pushed, 2)
    drawing = session.drawing
    drawing.draw(push.t - 0.05)
    assert not drawing.push_arrow.visible
    drawing.draw(push.t + 0.1)
    assert drawing.push_arrow.visible
    shaft = np.asarray(drawing.push_arrow.points)[0]
    i = int(round(push.t / pushed.sample_dt))
    np.testing.assert_allclose(shaft[0], [pushed.x[i], 0.0, pushed.y[i]], atol=1e-6)
    along = shaft[1] - shaft[0]  # along the velocity the push added: (0.3, -0.2) m/s in x-z
    np.testing.assert_allclose(along[[0, 2]] / np.linalg.norm(along), np.array([0.3, -0.2]) /
                               np.hypot(0.3, -0.2), atol=1e-6)  # fmt: skip
    short, per_speed = scene_module.PUSH_ARROW_LENGTH
    length = min(short + per_speed * np.hypot(0.3, 0.2), scene_module.PUSH_ARROW_MAX)
    assert np.linalg.norm(along) == pytest.approx(length, rel=1e-5)
    drawing.draw(push.t + scene_module.PUSH_MARKER_SECONDS + 0.05)
    assert not drawing.push_arrow.visible
    # the next step without the push: no arrow at any time
    session.load(_run(10_200.0), 3)
    for t in (push.t, push.t + 0.1):
        session.drawing.draw(t)
        assert not session.drawing.push_arrow.visible
