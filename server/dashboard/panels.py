"""The dashboard's panels: `POST /api/figures` (simulate; Figures 3-9, metrics, a time-cursor
table; with `session`, the run goes into that tab's 3D scene), `POST /api/figures/gaits` (the
periodic gaits, the one the run converges to, Figure 7 around it) and `POST
/api/figures/stability-map` (a heat-map figure of a finished `/api/stability-maps` result). The
figures themselves come from `server.figures`.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import orjson
from fastapi import FastAPI, HTTPException, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from walker_core import StartState, WalkerParams, find_gaits, gait_of, simulate

from .. import figures
from ..api.encoding import ORJSONResponse
from ..api.schemas import SimulateRequest
from . import scene
from .decimate import decimate_figure
from .sessions import _check_sid

MAX_FIGURE_POINTS = 500  # samples of the time-cursor table sent to the page
DEFAULT_PIXELS = 1200  # plot width the line traces are decimated for when the page does not say
PIXELS_QUERY = Query(
    DEFAULT_PIXELS,
    ge=50,
    le=8000,
    description="Largest plot side in device pixels: line traces are decimated per pixel "
    "(first, last, min and max sample of each column), exact at that size.",
)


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
        start = StartState(**req.start.model_dump())
    return simulate(
        WalkerParams(**req.params_dict()),
        duration=req.duration,
        sample_dt=req.sample_dt,
        start=start,
    )


def _panel_figures(traj, pixels: int, gaits=None, convergence=None, keys=None) -> dict:
    """The figures (all, or those in keys) with their line traces decimated to pixels."""
    figs = figures.build_figures(traj, gaits=gaits, convergence=convergence)
    return {
        k: _float32(decimate_figure(f, pixels))
        for k, f in figs.items()
        if keys is None or k in keys
    }


def _figures_answer(
    req: SimulateRequest, host: scene.SceneHost | None, sid, seq, pixels: int
) -> bytes:
    traj = _simulate(req)
    loaded = None
    if host is not None and sid is not None:
        loaded = host.open_session(sid).load(traj, seq)
    body = {
        **_summary(traj),
        "params": req.params_dict(),
        "seq": seq,
        "scene_loaded": loaded,
        "figures": _panel_figures(traj, pixels),
        "cursor": _cursor_table(traj),
    }
    return orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY)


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


def _gaits_answer(req: SimulateRequest, pixels: int) -> bytes:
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
    fig7 = _panel_figures(traj, pixels, gaits, convergence, keys=("fig7",))["fig7"]
    body = {"gaits": [_gait_dict(g) for g in gaits], "convergence": conv, "fig7": fig7}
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


def mount(app: FastAPI) -> None:
    """Add the figure routes to app."""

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
        px: int = PIXELS_QUERY,
    ) -> Response:
        host = getattr(request.app.state, "scene_host", None)
        sid = _check_sid(session) if session is not None else None
        try:
            body = await run_in_threadpool(_figures_answer, req, host, sid, seq, px)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from exc
        return Response(body, media_type="application/json")

    @app.post(
        "/api/figures/gaits",
        tags=["dashboard"],
        summary="Periodic gaits, the one the run converges to, Figure 7 around it",
    )
    async def gaits_route(req: SimulateRequest, px: int = PIXELS_QUERY) -> Response:
        try:
            body = await run_in_threadpool(_gaits_answer, req, px)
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
