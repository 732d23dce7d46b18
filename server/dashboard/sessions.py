"""One browser tab's session: its control websocket (play, pause, speed, loop, seek; the
animation time pushed back 20 times a second), its downloads (the run as CSV / JSON, the 3D
animation as one self-contained HTML file) and `GET /api/dashboard/status`. The session itself
(its scene nodes, playback, pacing) is `scene.Session`.
"""

from __future__ import annotations

import asyncio
import contextlib
import re
import threading

import orjson
import viser
from fastapi import FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, Response
from starlette.concurrency import run_in_threadpool

from . import scene

POOL_THREAD = re.compile(r".*_\d+$")  # ThreadPoolExecutor workers: shared pools, not per tab
SESSION_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
TIME_PUSH_SECONDS = 0.05  # how often a tab is told its animation time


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


def _export_html(traj) -> str:
    """The run's 3D animation as one self-contained HTML file (viser's scene serializer)."""
    with contextlib.redirect_stdout(None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        serializer = server.get_scene_serializer()
        drawing = scene.WalkerDrawing(server.scene, traj)
        frame_dt = 1.0 / 30.0
        t_end = float(traj.t[-1]) if len(traj.t) else 0.0
        for k in range(int(t_end / frame_dt) + 1):
            drawing.draw(k * frame_dt)
            serializer.insert_sleep(frame_dt)
        return serializer.as_html()
    finally:
        with contextlib.redirect_stdout(None):
            server.stop()


_EXPORT_LOCK = threading.Lock()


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
    }


def mount(app: FastAPI) -> None:
    """Add the session websocket, the downloads and the status route to app."""

    @app.websocket("/api/dashboard/sessions/{sid}")
    async def session_ws(websocket: WebSocket, sid: str) -> None:
        host = getattr(websocket.app.state, "scene_host", None)
        if host is None or not SESSION_ID.match(sid):
            await websocket.close(code=1008, reason="session: bad id or no scene server")
            return
        await websocket.accept()
        session = host.open_session(sid)

        async def push_time() -> None:
            while True:
                await websocket.send_text(
                    orjson.dumps({"type": "state", **session.state()}).decode()
                )
                await asyncio.sleep(TIME_PUSH_SECONDS)

        pusher = asyncio.create_task(push_time())
        try:
            while True:
                text = await websocket.receive_text()
                try:
                    msg = orjson.loads(text)
                    if not isinstance(msg, dict):
                        raise ValueError("a control message must be a JSON object")
                    session.control(msg)
                except (ValueError, TypeError, orjson.JSONDecodeError) as exc:
                    await websocket.send_text(
                        orjson.dumps({"type": "error", "detail": str(exc)}).decode()
                    )
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            pusher.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await pusher
            host.close_session(sid)

    def _session_traj(request: Request, sid: str):
        session = _host(request).get(_check_sid(sid))
        if session is None or session.traj is None:
            raise HTTPException(404, f"session {sid}: no run loaded (is the tab open?)")
        return session.traj

    @app.get("/api/dashboard/sessions/{sid}/trajectory.csv", tags=["dashboard"])
    async def download_csv(request: Request, sid: str) -> Response:
        traj = _session_traj(request, sid)
        return Response(
            traj.to_csv(),
            media_type="text/csv",
            headers={"Content-Disposition": 'attachment; filename="walker.csv"'},
        )

    @app.get("/api/dashboard/sessions/{sid}/trajectory.json", tags=["dashboard"])
    async def download_json(request: Request, sid: str) -> Response:
        traj = _session_traj(request, sid)
        body = orjson.dumps(traj.to_dict(arrays="numpy"), option=orjson.OPT_SERIALIZE_NUMPY)
        return Response(
            body,
            media_type="application/json",
            headers={"Content-Disposition": 'attachment; filename="walker.json"'},
        )

    @app.get("/api/dashboard/sessions/{sid}/animation.html", tags=["dashboard"])
    async def download_animation(request: Request, sid: str) -> HTMLResponse:
        traj = _session_traj(request, sid)

        def export() -> str:
            with _EXPORT_LOCK:
                return _export_html(traj)

        html = await run_in_threadpool(export)
        return HTMLResponse(
            html, headers={"Content-Disposition": 'attachment; filename="walker-3d.html"'}
        )

    @app.get("/api/dashboard/status", tags=["dashboard"])
    async def status(request: Request) -> dict:
        host = getattr(request.app.state, "scene_host", None)
        stats = getattr(request.app.state, "relay_stats", None)
        return {
            "sessions": len(host.sessions) if host else 0,
            "viser_clients": host.viser_clients() if host else 0,
            "relays": stats.open if stats else 0,
            "threads": threading.active_count(),
            "own_threads": sorted(
                t.name
                for t in threading.enumerate()
                if not (t.name.startswith("AnyIO worker") or POOL_THREAD.match(t.name))
            ),
            "session_detail": {sid: _session_detail(s) for sid, s in host.sessions.items()}
            if host
            else {},
            "frames": {sid: s.frames for sid, s in host.sessions.items()} if host else {},
        }
