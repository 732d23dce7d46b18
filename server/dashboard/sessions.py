"""One browser tab's session: its control websocket (the session lives while it is open, plus
SESSION_GRACE_SECONDS; the first message gives the page its secret token; play, pause, speed,
loop, seek; the animation time pushed back 20 times a second), its downloads (the run as CSV /
JSON, the 3D animation as one self-contained HTML file, bounded and on its own small pool) and
`GET /api/dashboard/status` (counts only). Every per-session route needs the session's token:
the `X-Walker-Session-Token` header, a `token` query parameter, or the `walker_session_{id}`
cookie that `POST /api/figures` sets for the session's own paths. The session itself (its scene
nodes, playback, pacing) is `scene.Session`.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import math
import re
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import orjson
import viser
from fastapi import FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ..api import limits as L
from ..api.cache import held_bytes
from ..api.flow import ChunkedResponse
from ..api.runtime import runtime
from ..api.schemas import SimulateRequest
from ..api.simulate import run_simulation
from . import scene

POOL_THREAD = re.compile(r".*_\d+$")  # ThreadPoolExecutor workers: shared pools, not per tab
SESSION_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
TIME_PUSH_SECONDS = 0.05  # how often a tab is told its animation time
IDLE_PUSH_SECONDS = 0.25  # ... while it has no 3D viewer attached
TOKEN_HEADER = "x-walker-session-token"
COOKIE_PREFIX = "walker_session_"


def _host(app_or_request) -> scene.SceneHost:
    app = getattr(app_or_request, "app", app_or_request)
    host = getattr(app.state, "scene_host", None)
    if host is None:
        raise HTTPException(503, "the 3D scene server is not running")
    return host


def _check_sid(sid: str) -> str:
    if not SESSION_ID.match(sid):
        raise HTTPException(422, "session: must be 8 to 64 letters, digits, '-' or '_'")
    return sid


def request_token(request: Request, sid: str) -> str | None:
    """The session token a request carries: header, `token` query parameter, or cookie."""
    return (
        request.headers.get(TOKEN_HEADER)
        or request.query_params.get("token")
        or request.cookies.get(COOKIE_PREFIX + sid)
    )


def authorised_session(request: Request, sid: str) -> scene.Session:
    """The tab's session if the request carries its token: 404 for an unknown id (or one whose
    tab closed), 403 for a wrong or missing token."""
    host = _host(request)
    session = host.get(_check_sid(sid))
    if session is None:
        raise HTTPException(
            404, f"session: no open tab has session {sid} (it lives while its page is connected)"
        )
    if not session.token_matches(request_token(request, sid)):
        raise HTTPException(
            403, "session: missing or wrong token (X-Walker-Session-Token header, token query "
            "parameter or the session cookie); only the tab that opened a session may use it",
        )  # fmt: skip
    return session


def session_cookie(sid: str, token: str) -> str:
    """Set-Cookie value that lets the tab's own downloads carry its token (no other path)."""
    return (
        f"{COOKIE_PREFIX}{sid}={token}; Path=/api/dashboard/sessions/{sid}/; HttpOnly; "
        "SameSite=Strict"
    )


def scene_copy(traj, max_bytes: int = L.SESSION_MAX_BYTES):
    """The run as the 3D scene keeps it: itself if it holds <= max_bytes, else every k-th sample
    (copied, sample_dt k times larger), so a session's memory stays bounded whatever it loads."""
    size = held_bytes(traj)
    if size <= max_bytes:
        return traj
    step = math.ceil(size / max_bytes)

    def thin(obj):
        changes = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, np.ndarray) and f.name != "vlo":
                value = np.ascontiguousarray(value[::step])
                value.setflags(write=False)
                changes[f.name] = value
        return dataclasses.replace(obj, **changes)

    thinned = thin(traj)
    return dataclasses.replace(
        thinned,
        legs=tuple(thin(leg) for leg in traj.legs),
        energy=thin(traj.energy),
        sample_dt=traj.sample_dt * step,
    )


def simulate_request(req: SimulateRequest):
    """The run of the request, as POST /api/simulate makes it (ground and pushes included)."""
    return run_simulation(req)


def _export_html(traj, cancel: threading.Event) -> str | None:
    """The run's first MAX_EXPORT_SECONDS as one self-contained HTML file (viser's scene
    serializer), or None if `cancel` was set (the client left)."""
    if cancel.is_set():
        return None
    with contextlib.redirect_stdout(None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        serializer = server.get_scene_serializer()
        drawing = scene.WalkerDrawing(server.scene, traj)
        frame_dt = 1.0 / L.EXPORT_FRAME_RATE
        t_end = min(float(traj.t[-1]) if len(traj.t) else 0.0, L.MAX_EXPORT_SECONDS)
        for k in range(int(t_end / frame_dt) + 1):
            if cancel.is_set():
                return None
            drawing.draw(k * frame_dt)
            serializer.insert_sleep(frame_dt)
        return serializer.as_html()
    finally:
        with contextlib.redirect_stdout(None):
            server.stop()


class Exports:
    """The 3D-animation exports: their own small thread pool (never the simulations'), at
    most MAX_EXPORTS running or queued, one per session, cancelled when the client goes."""

    def __init__(self, threads: int = L.EXPORT_THREADS, max_exports: int = L.MAX_EXPORTS):
        self.pool = ThreadPoolExecutor(threads, thread_name_prefix="walker-export")
        self.max_exports = max_exports
        self.active = 0
        self._lock = threading.Lock()

    async def run(self, request: Request, session: scene.Session, traj) -> str:
        with self._lock:
            if session.exporting:
                raise HTTPException(429, "animation: this tab's export is still running")
            if self.active >= self.max_exports:
                raise HTTPException(
                    429, f"animation: {self.active} exports are running (at most "
                    f"{self.max_exports} at once); try again in a few seconds",
                    headers={"Retry-After": "5"},
                )  # fmt: skip
            self.active += 1
            session.exporting = True
        cancel = threading.Event()
        try:
            future = asyncio.wrap_future(self.pool.submit(_export_html, traj, cancel))
            while True:
                done, _ = await asyncio.wait({future}, timeout=0.25)
                if done:
                    html = future.result()
                    break
                if await request.is_disconnected():
                    cancel.set()
                    raise HTTPException(499, "animation: the client left; export cancelled")
        finally:
            cancel.set()
            with self._lock:
                self.active -= 1
                session.exporting = False
        if html is None:
            raise HTTPException(499, "animation: export cancelled")
        return html

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


def _exports(request: Request) -> Exports:
    exports = getattr(request.app.state, "exports", None)
    if exports is None:
        exports = request.app.state.exports = Exports()
    return exports


def _session_detail(session: scene.Session) -> dict:
    traj = session.traj
    params = (
        None
        if traj is None
        else {
            "touchdown_angle": traj.params.touchdown_angle,
            "stiffness": traj.params.stiffness,
            "energy": traj.params.energy,
            "duration": traj.duration,
        }
    )
    outcome = getattr(session.drawing, "outcome", None)
    return {
        **session.state(),
        "params": params,
        "status": None if traj is None else traj.status,
        "outcome_label": outcome is not None,
        "frames": session.frames,
    }


async def _control_text(websocket: WebSocket) -> str | None:
    """The next text message; None when the page left. A binary frame is answered with an
    error and skipped."""
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return None
        text = message.get("text")
        if text is not None:
            return text
        await websocket.send_text(
            orjson.dumps(
                {"type": "error", "detail": "control messages are JSON text, not binary frames"}
            ).decode()
        )


def mount(app: FastAPI) -> None:
    """Add the session websocket, the downloads and the status routes to app."""

    @app.websocket("/api/dashboard/sessions/{sid}")
    async def session_ws(websocket: WebSocket, sid: str, token: str | None = None) -> None:
        host = getattr(websocket.app.state, "scene_host", None)
        if host is None or not SESSION_ID.match(sid):
            await websocket.close(code=1008, reason="session: bad id or no scene server")
            return
        owner = object()
        try:
            session = host.connect(sid, token, owner)
        except scene.SessionRefused as exc:
            await websocket.accept()
            await websocket.close(code=exc.code, reason=exc.reason)
            return
        try:
            await websocket.accept()
            await websocket.send_text(
                orjson.dumps(
                    {
                        "type": "session",
                        "id": sid,
                        "token": session.token,
                        "grace_seconds": host.grace_seconds,
                    }  # fmt: skip
                ).decode()
            )
        except (WebSocketDisconnect, RuntimeError, OSError):
            host.release(session, owner)
            _schedule_expiry(host, sid)
            return

        async def push_time() -> None:
            last = None
            while True:
                state = session.state()
                if state != last:
                    await websocket.send_text(orjson.dumps({"type": "state", **state}).decode())
                    last = state
                # a tab without its 3D viewer (yet) needs the time less often
                await asyncio.sleep(
                    TIME_PUSH_SECONDS if session.client is not None else IDLE_PUSH_SECONDS
                )

        pusher = asyncio.create_task(push_time())
        try:
            while True:
                text = await _control_text(websocket)
                if text is None:
                    break
                try:
                    msg = orjson.loads(text)
                    if not isinstance(msg, dict):
                        raise ValueError("a control message must be a JSON object")
                    session.control(msg)
                except (ValueError, TypeError, orjson.JSONDecodeError) as exc:
                    await websocket.send_text(
                        orjson.dumps({"type": "error", "detail": str(exc)[:300]}).decode()
                    )
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass
        finally:
            pusher.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await pusher
            host.release(session, owner)
            _schedule_expiry(host, sid)

    async def _download_traj(request: Request, sid: str):
        """The session's run at full resolution (re-simulated if the scene keeps a thinned
        copy; runs are deterministic)."""
        session = authorised_session(request, sid)
        traj, req = session.traj, session.request
        if traj is None:
            raise HTTPException(404, f"session {sid}: no run loaded yet")
        if req is not None and traj.sample_dt != req.sample_dt:  # the scene's thinned copy
            traj = await run_in_threadpool(simulate_request, req)
        return traj

    async def _budgeted(request: Request, traj, encode, media: str, name: str) -> Response:
        rt = runtime(request.app)
        estimate = len(traj.t) * L.JSON_BYTES_PER_SAMPLE
        async with rt.responses.hold(estimate) as reservation:
            body = await run_in_threadpool(encode, traj)
            return ChunkedResponse(
                body, media_type=media, reservation=reservation,
                headers={"Content-Disposition": f'attachment; filename="{name}"'},
            )  # fmt: skip

    @app.get("/api/dashboard/sessions/{sid}/trajectory.csv", tags=["dashboard"])
    async def download_csv(request: Request, sid: str) -> Response:
        traj = await _download_traj(request, sid)
        return await _budgeted(request, traj, lambda tr: tr.to_csv(), "text/csv", "walker.csv")

    @app.get("/api/dashboard/sessions/{sid}/trajectory.json", tags=["dashboard"])
    async def download_json(request: Request, sid: str) -> Response:
        traj = await _download_traj(request, sid)

        def encode(tr) -> bytes:
            return orjson.dumps(tr.to_dict(arrays="numpy"), option=orjson.OPT_SERIALIZE_NUMPY)

        return await _budgeted(request, traj, encode, "application/json", "walker.json")

    @app.get("/api/dashboard/sessions/{sid}/animation.html", tags=["dashboard"])
    async def download_animation(request: Request, sid: str) -> Response:
        """The 3D animation of the tab's run (its first MAX_EXPORT_SECONDS s at
        EXPORT_FRAME_RATE) as one HTML file: one export per tab at a time, MAX_EXPORTS over
        all tabs (429 beyond), on its own thread, cancelled if the client leaves."""
        session = authorised_session(request, sid)
        if session.traj is None:
            raise HTTPException(404, f"session {sid}: no run loaded yet")
        html = await _exports(request).run(request, session, session.traj)
        return Response(
            html, media_type="text/html; charset=utf-8",
            headers={"Content-Disposition": 'attachment; filename="walker-3d.html"'},
        )  # fmt: skip

    @app.get("/api/dashboard/sessions/{sid}/state", tags=["dashboard"])
    async def session_state(request: Request, sid: str) -> dict:
        """This tab's own session: playback, the loaded run's parameters and outcome, frames
        drawn (needs the session's token)."""
        return _session_detail(authorised_session(request, sid))

    @app.get("/api/dashboard/status", tags=["dashboard"])
    async def status(request: Request) -> dict:
        """Counts only (no session ids, no parameters): open tabs, viewers, relays, threads."""
        host = getattr(request.app.state, "scene_host", None)
        stats = getattr(request.app.state, "relay_stats", None)
        sessions = list(host.sessions.values()) if host else []
        return {
            "sessions": len(sessions),
            "max_sessions": host.max_sessions if host else L.MAX_SESSIONS,
            "connected": sum(s.owner is not None for s in sessions),
            "playing": sum(s.wants_frames() for s in sessions),
            "viser_clients": host.viser_clients() if host else 0,
            "relays": stats.open if stats else 0,
            "threads": threading.active_count(),
            "own_threads": sorted(
                t.name
                for t in threading.enumerate()
                if not (t.name.startswith("AnyIO worker") or POOL_THREAD.match(t.name))
            ),
        }


def _schedule_expiry(host: scene.SceneHost, sid: str) -> None:
    loop = asyncio.get_running_loop()
    loop.call_later(host.grace_seconds + 0.05, host.expire, sid)
