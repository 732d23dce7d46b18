"""The viser 3D scene of the walker: one session per browser tab, animated by one thread.

`SceneHost` owns one `viser.ViserServer` bound to 127.0.0.1 on a free port (reached by the
browser only through `server.dashboard.relay` on the app's own port) and one animator thread. A
browser tab is a `Session`, keyed by a random id and a server-issued secret token: it exists
while its page holds the control websocket `/api/dashboard/sessions/{id}` (and for
SESSION_GRACE_SECONDS after, so a reconnect keeps the run), at most MAX_SESSIONS at once; its
viser client connects through `/viser/ws/{id}/{token}`, which the relay forwards to viser's port
as `/session/{id}/{token}`: that is how a viser client is matched to its session (one viewer per
session; a wrong token gets no scene). Every scene node is added with `client.scene`, so a tab
only ever sees its own walker.

Scene coordinates: x forward, z up (the model's y), the walker in the plane y = 0. The world
node is shifted by -x of the mass, so the view follows the walker while the user can still orbit.
"""

from __future__ import annotations

import contextlib
import hmac
import math
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import viser

from ..api import limits as L
from ..api.cache import trim_heap
from ..figures import LEG_COLOURS

FRAME_RATE = 60.0  # animation frames per second sent to each tab
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)  # allowed playback speeds
TRAIL_SECONDS = 2.5  # length of the fading trail of the mass path
TRAIL_SEGMENTS = 120
TRAIL_UPDATE_SECONDS = 0.05  # wall time between trail updates (every 3rd frame at 60 frames/s)
EVENT_MARKER_SECONDS = 0.25  # how long a touchdown / take-off marker stays (animation time)
PUSH_MARKER_SECONDS = 0.6  # how long a push's arrow stays after it acted (animation time)
PUSH_ARROW_LENGTH = (0.25, 0.6)  # m: an arrow's length at a push of 0 m/s, added per m/s
PUSH_ARROW_MAX = 0.9  # m
MIN_FRAME_RATE = 5.0  # lowest frame rate a page may ask for (see Session.control "fps")
COIL_TURNS = 9
COIL_POINTS_PER_TURN = 10
COIL_RADIUS = 0.035  # m
MASS_RADIUS = 0.08  # m
NO_SHADOW = {"cast_shadow": False, "receive_shadow": False}  # shadows cost a lot in software GL
CAMERA_FOV_DEG = 45.0  # vertical
CAMERA_POSITION = (0.45, -2.0, 0.85)  # m, the mass is at x = 0 (the world moves under it)
CAMERA_LOOK_AT = (0.3, 0.0, 0.48)


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


LEG_RGB = {leg: _rgb(c) for leg, c in LEG_COLOURS.items()}
MASS_RGB = (31, 119, 180)
FALL_RGB = (230, 120, 0)
TOUCHDOWN_RGB = (230, 159, 0)  # Okabe-Ito orange and sky blue: apart for colour-blind eyes
TAKEOFF_RGB = (86, 180, 233)  # (tests/test_colours.py)
GROUND_RGB = (120, 90, 60)  # the profile line of a step or rough ground
# violet, the figures' push purple saturated: their #9467bd is too close to the mass blue for a
# protanope (Delta E 5.7; this one 44, tests/test_colours.py)
PUSH_RGB = (135, 0, 240)


_COIL_S = np.linspace(0.0, 1.0, COIL_TURNS * COIL_POINTS_PER_TURN + 1)
_COIL_COS = COIL_RADIUS * np.cos(2.0 * np.pi * COIL_TURNS * _COIL_S)
_COIL_SIN = COIL_RADIUS * np.sin(2.0 * np.pi * COIL_TURNS * _COIL_S)


TERRAIN_RGB = (181, 157, 128)
TERRAIN_DEPTH = 0.05  # m, how far each block of uneven ground reaches below the lowest part
MAX_TERRAIN_BLOCKS = 4_000  # blocks drawn (the ground from -5 m to past the end of the run)


def add_terrain(scene, traj, x_from: float, x_to: float) -> float:
    """Uneven ground as one mesh of blocks (each piece of ground a box down to below the lowest
    one); nothing for flat ground at height 0. Returns the height for the grid (0, or just
    below the lowest block)."""
    ground = getattr(traj, "ground", None)
    if ground is None or (ground.is_flat and ground.height_at(0.0) == 0.0):
        return 0.0
    pieces = ground.segments(x_from, x_to)[:MAX_TERRAIN_BLOCKS]
    bottom = min(h for _, _, h in pieces) - TERRAIN_DEPTH
    corners = np.array(
        [[0, -1, 0], [1, -1, 0], [1, 1, 0], [0, 1, 0], [0, -1, 1], [1, -1, 1], [1, 1, 1],
         [0, 1, 1]], dtype=np.float32,
    )  # fmt: skip
    box_faces = np.array(
        [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
         [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
    )  # fmt: skip
    vertices = np.empty((8 * len(pieces), 3), np.float32)
    faces = np.empty((12 * len(pieces), 3), np.int32)
    for q, (a, b, h) in enumerate(pieces):
        v = corners.copy()
        v[:, 0] = a + v[:, 0] * (b - a)
        v[:, 1] *= 1.5
        v[:, 2] = bottom + v[:, 2] * (h - bottom)
        vertices[8 * q : 8 * q + 8] = v
        faces[12 * q : 12 * q + 12] = box_faces + 8 * q
    scene.add_mesh_simple("/world/terrain", vertices, faces, color=TERRAIN_RGB,
                          flat_shading=True, cast_shadow=False, receive_shadow=False)  # fmt: skip
    return bottom - 0.001


def unit_icosphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) on the unit sphere and triangles (F, 3) of a subdivided icosahedron."""
    g = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g),
             (0, -1, -g), (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]  # fmt: skip
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]  # fmt: skip
    points = [np.array(v, float) / np.linalg.norm(v) for v in verts]
    middle: dict[tuple[int, int], int] = {}  # edge -> index of its midpoint

    def mid(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in middle:
            m = points[a] + points[b]
            points.append(m / np.linalg.norm(m))
            middle[key] = len(points) - 1
        return middle[key]

    for _ in range(subdivisions):
        middle.clear()
        new_faces = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(points, np.float32), np.array(faces, np.int32)


_SPHERE_VERTICES, _SPHERE_FACES = unit_icosphere(1)


def coil_segments(foot: np.ndarray, mass: np.ndarray, rest_length: float) -> np.ndarray:
    """A coil spring from foot to mass as (N, 2, 3) float32 line segments.

    The number of turns is fixed, so the coil visibly compresses as the leg shortens; straight
    end pieces of 8% of the rest length each connect it to the foot and the mass. (Called for
    every leg of every tab at the frame rate: plain arithmetic on precomputed turns.)"""
    ax, ay, az = (float(mass[i] - foot[i]) for i in range(3))
    length = math.sqrt(ax * ax + ay * ay + az * az)
    if length < 1e-9:
        return np.zeros((1, 2, 3), np.float32)
    e = np.array([ax, ay, az]) / length
    u = np.array([-e[2], 0.0, e[0]])  # e x (0, 1, 0): in the walker's plane
    norm_u = math.hypot(u[0], u[2])
    if norm_u < 1e-6:  # leg along y (never in the planar walker): any perpendicular will do
        u, norm_u = np.array([0.0, e[2], -e[1]]), math.hypot(e[1], e[2])
    u /= norm_u
    v = np.array([e[1] * u[2] - e[2] * u[1], e[2] * u[0] - e[0] * u[2], e[0] * u[1] - e[1] * u[0]])
    end = min(0.08 * rest_length, 0.3 * length)
    along = end + _COIL_S * (length - 2.0 * end)
    pts = np.empty((len(_COIL_S) + 4, 3))
    pts[0] = foot
    pts[1] = foot + end * e
    pts[2:-2] = foot + along[:, None] * e + _COIL_COS[:, None] * u + _COIL_SIN[:, None] * v
    pts[-2] = mass - end * e
    pts[-1] = mass
    segs = np.empty((len(pts) - 1, 2, 3), np.float32)
    segs[:, 0] = pts[:-1]
    segs[:, 1] = pts[1:]
    return segs


def ground_key(traj) -> tuple:
    """What the static part of the scene (grid, terrain, ground profile) depends on."""
    x_max = float(np.nanmax(traj.x)) if len(traj.x) else 1.0
    return (getattr(traj, "ground", None), max(20.0, math.ceil(x_max + 12.0)))


class WalkerDrawing:
    """The walker's scene nodes on one viser scene API (`client.scene` or `server.scene`).

    `draw(t)` shows the state at animation time t (s): mass, both legs as coils (a swinging leg
    hangs at rest length at the touchdown angle), feet, trail, touchdown / take-off markers, an
    arrow for PUSH_MARKER_SECONDS after each push that acted (at the mass where it acted, along
    the velocity it added), and the outcome label when the walker fell."""

    def __init__(self, scene, traj) -> None:
        self.scene = scene
        self.world = scene.add_frame("/world", show_axes=False)
        self.ground_key = ground_key(traj)
        width = self.ground_key[1]
        lowest = add_terrain(scene, traj, -5.0, width - 5.0)
        scene.add_grid(
            "/world/ground",
            width=width,
            height=6.0,
            plane="xy",
            position=(width / 2.0 - 5.0, 0.0, lowest),
            cell_size=0.25,
            section_size=1.0,
            plane_color=(245, 245, 240),
            plane_opacity=0.6,
            cell_color=(210, 210, 210),
            section_color=(150, 150, 150),
            shadow_opacity=0.0,
        )
        self._draw_ground_profile(scene, traj, width)
        # The mass is a mesh whose vertices move, not a sphere whose position moves: viser
        # applies positions at once but vertex and line-point updates one render later, and a
        # moved sphere ran ahead of its springs and trail when the browser lags.
        self.mass = scene.add_mesh_simple(
            "/world/mass",
            vertices=_SPHERE_VERTICES * MASS_RADIUS,
            faces=_SPHERE_FACES,
            color=MASS_RGB,
            **NO_SHADOW,
        )
        self.legs = {}
        self.feet = {}
        for leg in (1, 2):
            self.legs[leg] = scene.add_line_segments(
                f"/world/leg{leg}",
                points=np.zeros((1, 2, 3), np.float32),
                colors=LEG_RGB[leg],
                thickness=0.014,
            )
            self.feet[leg] = scene.add_box(
                f"/world/foot{leg}",
                color=LEG_RGB[leg],
                dimensions=(0.08, 0.08, 0.02),
                **NO_SHADOW,
                visible=False,
            )
        age = np.linspace(0.0, 1.0, TRAIL_SEGMENTS + 1)[:, None]  # 0 oldest, 1 newest
        colour = (np.array([250, 250, 250]) * (1 - age) + np.array(MASS_RGB) * age).astype(np.uint8)
        self.trail = scene.add_line_segments(
            "/world/trail",
            points=np.zeros((TRAIL_SEGMENTS, 2, 3), np.float32),
            colors=np.stack([colour[:-1], colour[1:]], axis=1),
            thickness=0.01,
        )
        self.touchdown_marker = scene.add_icosphere(
            "/world/touchdown", radius=0.05, color=TOUCHDOWN_RGB, visible=False, **NO_SHADOW
        )
        self.takeoff_marker = scene.add_icosphere(
            "/world/takeoff", radius=0.05, color=TAKEOFF_RGB, visible=False, **NO_SHADOW
        )
        # a push: an arrow at the mass where it acted, along the velocity it added
        self.push_arrow = scene.add_line_segments(
            "/world/push",
            points=np.zeros((3, 2, 3), np.float32),
            colors=PUSH_RGB,
            thickness=0.02,
            visible=False,
        )
        self._visible: dict[object, bool] = {}
        self.outcome = None
        self._take(traj)

    def _take(self, traj) -> None:
        """Make traj the run drawn: its parameters, events and outcome label."""
        self.traj = traj
        p = traj.params
        self.rest_length = p.rest_length
        self.swing_offset = (
            np.array(
                [
                    math.cos(math.radians(p.touchdown_angle)),
                    0.0,
                    -math.sin(math.radians(p.touchdown_angle)),
                ]
            )
            * p.rest_length
        )
        self.t_end = float(traj.t[-1]) if len(traj.t) else 0.0
        self.dt = traj.sample_dt
        if self.outcome is not None:
            self.outcome.remove()
            self._visible.pop(id(self.outcome), None)
            self.outcome = None
        if traj.status != "completed":
            m = traj.metrics
            self.outcome = self.scene.add_label(
                "/world/outcome",
                f"{traj.status} at t = {m.end_time:.2f} s after {m.steps} steps",
                position=(float(traj.x[-1]), 0.0, float(traj.y[-1]) + 0.35),
                visible=False,
                font_screen_scale=1.3,
            )
        self.event_t = np.array([e.t for e in traj.events])
        self.pushes = [p for p in getattr(traj, "pushes", ()) if p.applied]
        self._push_shown = None  # the push whose arrow the scene holds
        self._frame = 0
        self._trail_drawn = -math.inf

    def reload(self, traj) -> bool:
        """Show traj with the nodes already in the scene (a slider step: only the moving parts
        change, so the browser updates a few nodes instead of rebuilding its scene). False if
        its ground or grid differ: the caller rebuilds the scene."""
        if ground_key(traj) != self.ground_key:
            return False
        self._take(traj)
        return True

    @staticmethod
    def _draw_ground_profile(scene, traj, width: float) -> None:
        """A step or rough ground as its profile line in the walker's plane (flat: the grid)."""
        ground = getattr(traj, "ground", None)
        if ground is None or not hasattr(ground, "profile"):
            return
        x, h = (np.asarray(a, float) for a in ground.profile())
        if not len(x) or not np.any(np.abs(h) > 1e-9):
            return
        # piecewise constant (edges x, heights h: h[0] before x[0], h[i + 1] after x[i]): a
        # staircase polyline from the grid's start to its end
        x0, x1 = -5.0, width - 5.0
        xs = np.concatenate([[x0], np.repeat(np.clip(x, x0, x1), 2), [x1]])
        zs = np.repeat(h, 2)
        pts = np.stack([xs, np.zeros(len(xs)), zs], axis=1).astype(np.float32)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        scene.add_line_segments(
            "/world/ground_profile", points=segs, colors=GROUND_RGB, thickness=0.02
        )

    def _set_visible(self, handle, visible: bool) -> None:
        if self._visible.get(id(handle)) != visible:
            handle.visible = visible
            self._visible[id(handle)] = visible

    def draw(self, t: float) -> None:
        tr = self.traj
        n = len(tr.t)
        if n == 0:
            return
        i = min(max(int(round(t / self.dt)), 0), n - 1)
        mass = np.array([tr.x[i], 0.0, tr.y[i]])
        self.world.position = (-float(tr.x[i]), 0.0, 0.0)
        self.mass.vertices = _SPHERE_VERTICES * MASS_RADIUS + mass.astype(np.float32)
        for leg in tr.legs:
            if leg.in_contact[i]:
                foot_y = float(leg.foot_y[i]) if hasattr(leg, "foot_y") else 0.0
                foot = np.array([leg.foot_x[i], 0.0, foot_y if math.isfinite(foot_y) else 0.0])
                self.feet[leg.leg].position = foot
                self._set_visible(self.feet[leg.leg], True)
            else:
                foot = mass + self.swing_offset
                self._set_visible(self.feet[leg.leg], False)
            self.legs[leg.leg].points = coil_segments(foot, mass, self.rest_length)
        now = time.perf_counter()
        if now - self._trail_drawn >= TRAIL_UPDATE_SECONDS:
            self._trail_drawn = now
            self._draw_trail(i)
        self._draw_events(float(tr.t[i]))
        self._draw_push(float(tr.t[i]))
        if self.outcome is not None:
            self._set_visible(self.outcome, i == n - 1)
        self._frame += 1

    def _draw_trail(self, i: int) -> None:
        """Move the trail: TRAIL_SEGMENTS segments over the last TRAIL_SECONDS, oldest first.

        The segment count and their colours never change (a young run repeats its first point),
        so an update sends only the new points."""
        tr = self.traj
        span = max(TRAIL_SEGMENTS, int(TRAIL_SECONDS / self.dt))
        idx = np.clip(np.linspace(i - span, i, TRAIL_SEGMENTS + 1).round().astype(int), 0, i)
        pts = np.stack([tr.x[idx], np.zeros(len(idx)), tr.y[idx]], axis=1).astype(np.float32)
        segs = np.empty((TRAIL_SEGMENTS, 2, 3), np.float32)
        segs[:, 0] = pts[:-1]
        segs[:, 1] = pts[1:]
        self.trail.points = segs

    def _draw_events(self, t: float) -> None:
        lo = np.searchsorted(self.event_t, t - EVENT_MARKER_SECONDS, side="left")
        hi = np.searchsorted(self.event_t, t, side="right")
        recent = self.traj.events[lo:hi]
        for kind, marker in (
            ("touchdown", self.touchdown_marker),
            ("takeoff", self.takeoff_marker),
        ):
            events = [e for e in recent if e.kind == kind]
            if events:
                marker.position = (events[-1].foot_x, 0.0, events[-1].foot_y + 0.03)
            self._set_visible(marker, bool(events))

    def _draw_push(self, t: float) -> None:
        """The arrow of the latest push that acted within PUSH_MARKER_SECONDS before t."""
        recent = [p for p in self.pushes if p.t <= t < p.t + PUSH_MARKER_SECONDS]
        push = recent[-1] if recent else None
        if push is not None and push is not self._push_shown:
            self.push_arrow.points = push_arrow_segments(self.traj, push)
            self._push_shown = push
        self._set_visible(self.push_arrow, push is not None)


def _number(msg: dict, key: str, name: str) -> float:
    """msg[key] as a float, or a ValueError that names the field."""
    value = msg.get(key, 0)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def push_arrow_segments(traj, push) -> np.ndarray:
    """(3, 2, 3) float32: a shaft from the mass where `push` (an applied push) acted, along the
    velocity it added (x forward, z up), and two head strokes."""
    i = min(max(int(round(push.t / traj.sample_dt)), 0), len(traj.t) - 1)
    start = np.array([traj.x[i], 0.0, traj.y[i]])
    v = np.array([push.push.dx, 0.0, push.push.dy])
    speed = float(np.linalg.norm(v))
    direction = v / speed if speed > 0 else np.array([1.0, 0.0, 0.0])
    length = min(PUSH_ARROW_LENGTH[0] + PUSH_ARROW_LENGTH[1] * speed, PUSH_ARROW_MAX)
    tip = start + direction * length
    side = np.array([-direction[2], 0.0, direction[0]])  # the direction turned 90 deg in x-z
    head = 0.25 * length
    back = tip - direction * head
    return np.array(
        [[start, tip], [tip, back + side * head * 0.5], [tip, back - side * head * 0.5]],
        np.float32,
    )


@dataclass
class Session:
    """One browser tab: its trajectory, playback state and (once connected) its viser client."""

    sid: str
    traj: object | None = None
    seq: int = -1  # sequence number of the loaded trajectory; older loads are dropped
    playing: bool = True
    speed: float = 1.0
    loop: bool = True
    t: float = 0.0  # animation time, s
    client: object | None = None
    drawing: WalkerDrawing | None = None
    frames: int = 0  # frames drawn for this tab
    frame_rate: float = FRAME_RATE  # frames/s this tab asked for (its browser keeps up with)
    last_frame: float = 0.0  # perf_counter time of the last frame sent
    lock: threading.RLock = field(default_factory=threading.RLock)
    token: str = field(default_factory=lambda: secrets.token_urlsafe(24))  # the tab's secret
    owner: object | None = None  # the control connection that holds the session
    viewer: object | None = None  # the relay connection of its 3D viewer
    expires: float | None = None  # monotonic time it is deleted at (no control connection)
    exporting: bool = False  # a 3D animation export is running
    request: object | None = None  # the SimulateRequest of the loaded run (for downloads)
    on_change: Callable[[], None] = lambda: None  # wakes the animator

    def token_matches(self, token: str | None) -> bool:
        return token is not None and hmac.compare_digest(token.encode(), self.token.encode())

    def wants_frames(self) -> bool:
        """Whether the animator has anything to do for this tab (its time runs)."""
        return self.playing and self.traj is not None

    @property
    def t_end(self) -> float:
        return float(self.traj.t[-1]) if self.traj is not None and len(self.traj.t) else 0.0

    def load(self, traj, seq: int) -> bool:
        """Show a new trajectory (from the start) unless a newer one was loaded already."""
        with self.lock:
            if seq <= self.seq:
                return False
            self.traj, self.seq = traj, seq
            self.t = min(self.t, self.t_end) if self.drawing is not None else 0.0
            self._rebuild()
        self.on_change()
        return True

    def attach(self, client) -> None:
        with self.lock:
            self.client, self.drawing = client, None  # a new viewer: its scene from scratch
            self._rebuild()
        self.on_change()

    def detach(self, client) -> None:
        with self.lock:
            if self.client is client:
                self.client, self.drawing = None, None

    def _rebuild(self) -> None:
        if self.client is None or self.traj is None:
            return
        with self.client.atomic():
            if self.drawing is None or not self.drawing.reload(self.traj):
                self.client.scene.reset()
                self.drawing = WalkerDrawing(self.client.scene, self.traj)
            self.drawing.draw(self.t)

    def control(self, msg: dict) -> None:
        """Apply a playback message from the page: play, pause, speed, loop, seek, fps
        (ValueError if a value is bad).

        fps: the frame rate the page's browser keeps up with (a software-rendered WebGL canvas
        may not manage 60 frames/s; frames it cannot draw would queue up and starve the page)."""
        kind = msg.get("type")
        with self.lock:
            if kind == "fps":
                rate = _number(msg, "value", "fps")
                if not MIN_FRAME_RATE <= rate <= FRAME_RATE:
                    raise ValueError(
                        f"fps = {rate:g} is out of range: "
                        f"need {MIN_FRAME_RATE:g} <= fps <= {FRAME_RATE:g}"
                    )
                self.frame_rate = rate
            elif kind == "play":
                if self.t >= self.t_end:
                    self.t = 0.0
                self.playing = True
                self.on_change()
            elif kind == "pause":
                self.playing = False
            elif kind == "speed":
                speed = _number(msg, "value", "speed")
                if not 0.25 <= speed <= 4.0:
                    raise ValueError(f"speed = {speed:g} is out of range: need 0.25 <= speed <= 4")
                self.speed = speed
            elif kind == "loop":
                self.loop = bool(msg.get("value"))
            elif kind == "seek":
                t = _number(msg, "t", "seek t")
                if not math.isfinite(t):
                    raise ValueError("seek t must be a finite number of seconds")
                self.t = min(max(t, 0.0), self.t_end)
                self._draw()
            else:
                shown = repr(kind) if len(repr(kind)) <= 40 else repr(kind)[:37] + "..."
                raise ValueError(
                    f"type: unknown control message type {shown}: "
                    "need play, pause, speed, loop, seek or fps"
                )

    def advance(self, dt_wall: float) -> None:
        """Move the animation on by dt_wall seconds of wall time and draw the frame."""
        with self.lock:
            if self.playing and self.traj is not None:
                self.t += dt_wall * self.speed
                if self.t >= self.t_end:
                    if self.loop and self.t_end > 0:
                        self.t = 0.0
                    else:
                        self.t, self.playing = self.t_end, False
                now = time.perf_counter()
                # a tab that asked for fewer frames gets one every 1/frame_rate, to within half a
                # tick of the animator (whose own ticks jitter)
                if now - self.last_frame < 1.0 / self.frame_rate - 0.5 / FRAME_RATE:
                    return
                self.last_frame = now
                self._draw()

    def _draw(self) -> None:
        if self.drawing is None or self.client is None:
            return
        with self.client.atomic():
            self.drawing.draw(self.t)
        self.frames += 1

    def state(self) -> dict:
        return {
            "t": self.t,
            "t_end": self.t_end,
            "playing": self.playing,
            "speed": self.speed,
            "loop": self.loop,
            "fps": self.frame_rate,
            "seq": self.seq,
            "connected": self.client is not None,
        }


class SceneHost:
    """The viser server, the sessions and the animator thread (start() / stop())."""

    def __init__(
        self,
        frame_rate: float = FRAME_RATE,
        max_sessions: int = L.MAX_SESSIONS,
        grace_seconds: float = L.SESSION_GRACE_SECONDS,
    ) -> None:
        self.frame_rate = frame_rate
        self.max_sessions = max_sessions
        self.grace_seconds = grace_seconds
        self.sessions: dict[str, Session] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._wake = threading.Event()  # set when a session may have frames to draw
        self.server: viser.ViserServer | None = None
        self._thread: threading.Thread | None = None
        self.frame_seconds = 0.0  # total time spent drawing frames, s (for benchmarks)
        self.ticks = 0  # animator loop iterations (an idle server makes about one a second)

    @property
    def port(self) -> int:
        assert self.server is not None, "SceneHost not started"
        return self.server.get_port()

    def start(self) -> None:
        with contextlib.redirect_stdout(None):  # viser 1.1.1 prints a banner even when quiet
            self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.server.gui.configure_theme(show_logo=False, show_share_button=False, dark_mode=False)
        self.server.scene.set_up_direction("+z")
        self.server.gui.main_panel.minimize()
        self.server.scene.configure_default_lights(cast_shadow=False)  # software GL: keep it light
        # side view, a little from above and ahead; the walker (1 m) fills about 60% of the
        # view's height, and the world moving under it keeps it framed
        self.server.initial_camera.fov = math.radians(CAMERA_FOV_DEG)
        self.server.initial_camera.position = CAMERA_POSITION
        self.server.initial_camera.look_at = CAMERA_LOOK_AT
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._stop.clear()
        self._thread = threading.Thread(target=self._animate, name="walker-animator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self.server is not None:
            with contextlib.redirect_stdout(None):
                self.server.stop()
            self.server = None
        self.sessions.clear()

    # ----- sessions (their lifecycle) -----
    def connect(self, sid: str, token: str | None, owner: object) -> Session:
        """The session for a new control connection `owner`: a new one (with a new token), or
        the one it left within the grace time if `token` is its token. SessionRefused if the id
        is held by a live connection or by another tab's token, or MAX_SESSIONS are open."""
        with self._lock:
            session = self.sessions.get(sid)
            if (
                session is not None
                and session.expires is not None
                and (time.monotonic() >= session.expires)
            ):
                self._drop(session)
                session = None
            if session is not None:
                if session.owner is not None:
                    raise SessionRefused(4409, "session: this id is open in another connection")
                if not session.token_matches(token):
                    raise SessionRefused(4403, "session: wrong token for this id")
                session.owner, session.expires = owner, None
                return session
            if len(self.sessions) >= self.max_sessions:
                raise SessionRefused(
                    4429, f"session: the server already has {self.max_sessions} tabs open (at "
                    "most that many at once); close a tab or try again later",
                )  # fmt: skip
            session = self.sessions[sid] = Session(sid, on_change=self._wake.set)
            session.owner = owner
            return session

    def release(self, session: Session, owner: object) -> None:
        """Control connection `owner` closed: its session (only if it still owns it) is kept
        SESSION_GRACE_SECONDS for a reconnect, then deleted by `expire`."""
        with self._lock:
            if session.owner is not owner:
                return
            session.owner = None
            session.expires = time.monotonic() + self.grace_seconds

    def expire(self, sid: str) -> None:
        """Delete the session `sid` if its grace time is over (and nobody reconnected)."""
        with self._lock:
            session = self.sessions.get(sid)
            if session is None or session.expires is None or time.monotonic() < session.expires:
                return
            self._drop(session)
        trim_heap()  # its run's arrays go back to the system, not only to malloc

    def _drop(self, session: Session) -> None:
        """Forget a session and clear its viewer's scene (the lock is held)."""
        if self.sessions.get(session.sid) is session:
            del self.sessions[session.sid]
        client = session.client
        if client is not None:
            session.detach(client)
            if self.server is not None and client.client_id in self.server.get_clients():
                with contextlib.suppress(Exception):
                    client.scene.reset()

    def close_all(self) -> None:
        with self._lock:
            for session in list(self.sessions.values()):
                self._drop(session)

    def get(self, sid: str) -> Session | None:
        return self.sessions.get(sid)

    def authorised(self, sid: str, token: str | None) -> Session | None:
        """The session if `token` is its token (else None: unknown id or wrong token)."""
        session = self.sessions.get(sid)
        return session if session is not None and session.token_matches(token) else None

    def _path_of(self, client) -> tuple[str, str] | None:
        """(session id, token) from the path the relay connected with (`/session/{id}/{token}`)."""
        conn = self.server._websock_server._live_connections.get(client.client_id)
        path = getattr(getattr(conn, "request", None), "path", "") or ""
        prefix = "/session/"
        if not path.startswith(prefix):
            return None
        sid, _, token = path[len(prefix) :].split("?")[0].partition("/")
        return sid, token

    def _on_connect(self, client) -> None:
        found = self._path_of(client)
        session = self.authorised(*found) if found else None
        if session is not None:
            session.attach(client)

    def _on_disconnect(self, client) -> None:
        for session in list(self.sessions.values()):
            session.detach(client)

    def viser_clients(self) -> int:
        return len(self.server.get_clients()) if self.server is not None else 0

    # ----- animation -----
    def _animate(self) -> None:
        """Draw every tab that has something to draw, FRAME_RATE times a second; with none (no
        tab, or all paused, finished or without a viewer) sleep until one may (~0 % CPU)."""
        period = 1.0 / self.frame_rate
        last = time.perf_counter()
        while not self._stop.is_set():
            self.ticks += 1
            now = time.perf_counter()
            dt, last = now - last, now
            busy = [s for s in list(self.sessions.values()) if s.wants_frames()]
            if not busy:
                self._wake.clear()
                if not any(s.wants_frames() for s in list(self.sessions.values())):
                    self._wake.wait(1.0)
                last = time.perf_counter()
                continue
            for session in busy:
                try:
                    session.advance(dt)
                except Exception:  # a tab that vanished mid-frame: its session closes soon
                    continue
            self.frame_seconds += time.perf_counter() - now
            self._stop.wait(max(0.0, period - (time.perf_counter() - now)))


class SessionRefused(Exception):
    """A control connection that may not have the session: `code` is its websocket close code
    (4403 wrong token, 4409 id in use, 4429 too many sessions)."""

    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason
