"""The dashboard's routes: the page, its static files, the same-origin viser scene and the
dashboard-only API (figures for given parameters, per-tab sessions, downloads, 3D export).

Routes (all on the app's one port):
- `GET /` the page (`webui/index.html`); `GET /ui/...` its CSS and ES modules;
  `GET /vendor/plotly.min.js` plotly.js from the installed plotly package.
- `GET /viser/` viser's prebuilt client; websocket `/viser/ws/{session}` relayed to viser.
- websocket `/api/dashboard/sessions/{session}`: playback control of one tab (play, pause,
  speed, loop, seek) and its animation time, sent back 20 times a second. Closing it (the tab
  closes) ends the session.
- `POST /api/figures?session=&seq=`: simulate (body: `server.schemas.SimulateRequest`), return
  `server.figures.build_figures` output, metrics and a time-cursor table; with `session`, the
  tab's 3D scene shows the run too (a load with an older `seq` than the shown one is dropped).
- `POST /api/figures/gaits`: the periodic gaits and which one the run converges to, with
  Figure 7 redrawn around it. `POST /api/figures/stability-map`: a heat-map figure for a
  finished `/api/stability-maps` result.
- `GET /api/dashboard/sessions/{session}/trajectory.{csv,json}` and `/animation.html` (the 3D
  animation as one self-contained HTML file); `GET /api/dashboard/status` (sessions, clients,
  relays, threads: used by the tests to check that sessions end cleanly).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import re
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import orjson
import viser
from fastapi import FastAPI, HTTPException, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from walker_core import WalkerParams, simulate

from . import figures, relay, scene
from .encoding import ORJSONResponse
from .schemas import SimulateRequest

WEBUI_DIR = (Path(__file__).parent / "webui").resolve()  # server/webui -> ../webui (package data)
PLOTLY_JS = Path(__import__("plotly").__file__).parent / "package_data" / "plotly.min.js"
VISER_CLIENT = Path(viser.__file__).parent / "client" / "build" / "index.html"
MAX_FIGURE_POINTS = 500  # samples per time series sent to the page (plot cost)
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


def _float32(obj):
    """Figures with float32 arrays: half the JSON, and enough digits for a plot."""
    if isinstance(obj, dict):
        return {k: _float32(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_float32(v) for v in obj]
    if isinstance(obj, np.ndarray) and obj.dtype == np.float64:
        return obj.astype(np.float32)
    return obj


def _cursor_table(traj) -> dict:
    s = slice(None, None, max(1, math.ceil(len(traj.t) / MAX_FIGURE_POINTS)))
    return {
        k: np.ascontiguousarray(getattr(traj, k)[s], dtype=np.float32)
        for k in ("t", "x", "y", "dy")
    }


def _summary(traj) -> dict:
    return {
        "status": traj.status,
        "gait": traj.gait,
        "metrics": traj.metrics.to_dict(),
        "duration": traj.duration,
        "t_end": float(traj.t[-1]) if len(traj.t) else 0.0,
    }


def _simulate(req: SimulateRequest):
    start = None
    if req.start is not None:
        from walker_core import StartState

        start = StartState(**req.start.model_dump())
    return simulate(
        WalkerParams(**req.params_dict()),
        duration=req.duration,
        sample_dt=req.sample_dt,
        start=start,
    )


def _figures_answer(req: SimulateRequest, host: scene.SceneHost | None, sid, seq) -> bytes:
    traj = _simulate(req)
    loaded = None
    if host is not None and sid is not None:
        loaded = host.open_session(sid).load(traj, seq)
    body = {
        **_summary(traj),
        "params": req.params_dict(),
        "seq": seq,
        "scene_loaded": loaded,
        "figures": _float32(figures.build_figures(traj, max_points=MAX_FIGURE_POINTS)),
        "cursor": _cursor_table(traj),
    }
    return orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY)


def _gaits_available() -> bool:
    try:
        from walker_core import find_gaits, gait_of  # noqa: F401
    except ImportError:
        return False
    return True


def _gait_dict(g) -> dict:
    return {
        "y": float(g.y),
        "dy": float(g.dy),
        "dx": float(g.dx),
        "spectral_radius": float(g.spectral_radius),
        "stable": bool(g.stable),
        "symmetric": bool(g.symmetric),
        "eigenvalues": [{"re": float(np.real(e)), "im": float(np.imag(e))} for e in g.eigenvalues],
        "step_duration": float(getattr(g, "step_duration", float("nan"))),
        "mean_speed": float(getattr(g, "mean_speed", float("nan"))),
    }


def _gaits_answer(req: SimulateRequest) -> bytes:
    from walker_core import find_gaits, gait_of

    params = WalkerParams(**req.params_dict())
    traj = _simulate(req)
    gaits = find_gaits(params)
    convergence = gait_of(traj, gaits) if gaits else None
    conv = None
    if convergence is not None:
        conv = {
            "gait_index": convergence.gait_index,
            "converged_after_steps": convergence.converged_after_steps,
        }
    fig7 = figures.build_figures(
        traj, gaits=gaits, convergence=convergence, max_points=MAX_FIGURE_POINTS
    )["fig7"]
    body = {"gaits": [_gait_dict(g) for g in gaits], "convergence": conv, "fig7": _float32(fig7)}
    return orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY)


def _map_from_result(result: dict) -> SimpleNamespace:
    """A StabilityMap-like object from its `to_dict()` JSON (as `/api/stability-maps` gives)."""
    if not isinstance(result, dict):
        raise HTTPException(422, "body: must be a stability map result object")
    for key in ("x_values", "y_values", "spectral_radius"):
        if key not in result:
            raise HTTPException(422, f"{key}: required (a finished /api/stability-maps result)")
    rho = np.array(
        [[np.nan if v is None else v for v in row] for row in result["spectral_radius"]],
        dtype=float,
    )
    return SimpleNamespace(
        x_values=np.asarray(result["x_values"], dtype=float),
        y_values=np.asarray(result["y_values"], dtype=float),
        spectral_radius=rho,
        x_name=result.get("x_name"),
        y_name=result.get("y_name"),
        energy=result.get("fixed_value") if result.get("fixed_name") == "energy" else None,
    )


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
    """Add the dashboard's routes to app."""

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        return FileResponse(WEBUI_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_js() -> FileResponse:
        return FileResponse(
            PLOTLY_JS,
            media_type="text/javascript",
            headers={"Cache-Control": "public, max-age=86400"},
        )

    @app.get("/viser", include_in_schema=False)
    async def viser_redirect(request: Request) -> RedirectResponse:
        query = request.url.query
        return RedirectResponse("/viser/" + (f"?{query}" if query else ""))

    @app.get("/viser/", include_in_schema=False)
    async def viser_client() -> FileResponse:
        return FileResponse(VISER_CLIENT, headers={"Cache-Control": "public, max-age=3600"})

    @app.websocket("/viser/ws/{sid}")
    async def viser_ws(websocket: WebSocket, sid: str) -> None:
        host = getattr(websocket.app.state, "scene_host", None)
        if host is None or not SESSION_ID.match(sid):
            await websocket.close(code=1008, reason="unknown session or no scene server")
            return
        url = f"ws://127.0.0.1:{host.port}/session/{sid}"
        await relay.relay(websocket, url, websocket.app.state.relay_stats)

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

    @app.post(
        "/api/figures",
        tags=["dashboard"],
        response_class=ORJSONResponse,
        summary="Simulate and return the assignment's Figures 3-9 (Plotly JSON)",
    )
    async def figures_route(
        req: SimulateRequest,
        request: Request,
        session: str | None = Query(None, description="Tab session whose 3D scene shows the run."),
        seq: int = Query(0, ge=0, description="Sequence number; older loads are dropped."),
    ) -> Response:
        host = getattr(request.app.state, "scene_host", None)
        sid = _check_sid(session) if session is not None else None
        try:
            body = await run_in_threadpool(_figures_answer, req, host, sid, seq)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from exc
        return Response(body, media_type="application/json")

    @app.post(
        "/api/figures/gaits",
        tags=["dashboard"],
        summary="Periodic gaits, the one the run converges to, Figure 7 around it",
    )
    async def gaits_route(req: SimulateRequest) -> Response:
        if not _gaits_available():
            raise HTTPException(503, "gait analysis (walker_core.find_gaits) is not available")
        try:
            body = await run_in_threadpool(_gaits_answer, req)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from exc
        return Response(body, media_type="application/json")

    @app.post(
        "/api/figures/stability-map",
        tags=["dashboard"],
        summary="Heat-map figure of a finished /api/stability-maps result",
    )
    async def map_figure_route(
        request: Request,
        marker_x: float | None = Query(None, description="Marker: touchdown angle, deg."),
        marker_y: float | None = Query(None, description="Marker: stiffness in kN/m (or J)."),
    ) -> Response:
        try:
            result = orjson.loads(await request.body())
        except orjson.JSONDecodeError as exc:
            raise HTTPException(422, f"body: malformed JSON: {exc}") from exc
        result = result.get("result", result) if isinstance(result, dict) else result
        m = _map_from_result(result)
        marker = None if marker_x is None or marker_y is None else (marker_x, marker_y)
        fig = figures.stability_map_figure(m, marker=marker)
        return Response(
            orjson.dumps(fig, option=orjson.OPT_SERIALIZE_NUMPY), media_type="application/json"
        )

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
            "gaits_available": _gaits_available(),
            "frames": {sid: s.frames for sid, s in host.sessions.items()} if host else {},
        }

    app.mount("/ui", StaticFiles(directory=WEBUI_DIR), name="ui")


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Start the viser scene server and animator; stop them (and every session) on shutdown."""
    host = scene.SceneHost()
    await run_in_threadpool(host.start)
    app.state.scene_host = host
    app.state.relay_stats = relay.RelayStats()
    try:
        yield
    finally:
        app.state.scene_host = None
        await run_in_threadpool(host.stop)
