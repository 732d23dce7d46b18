"""The dashboard's panels: `POST /api/figures` (simulate; Figures 3-9, metrics, a time-cursor
table; with `session`, the run goes into that tab's 3D scene), `POST /api/figures/gaits` (the
periodic gaits, the one the run converges to, Figure 7 around it) and `GET
/api/figures/stability-map/{job_id}` (the heat-map figure of a finished `/api/stability-maps`
job, asked for by the ticket its POST answered as `id`; `POST /api/figures/stability-map` draws
a result posted back, validated). The figures themselves come from `server.figures`.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Annotated

import numpy as np
import orjson
from fastapi import FastAPI, HTTPException, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from walker_core import WalkerParams, find_gaits, gait_of

from .. import figures
from ..api import limits as L
from ..api.encoding import ORJSONResponse
from ..api.runtime import ANALYSES_BUSY, runtime
from ..api.schemas import ErrorResponse, SimulateRequest, StabilityMapResult
from ..api.simulate import run_simulation
from . import scene
from .decimate import decimate_figure
from .sessions import authorised_session, scene_copy, session_cookie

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
        "pushes": [p.to_dict() for p in traj.pushes],  # what became of each requested push
    }


def _simulate(req: SimulateRequest):
    return run_simulation(req)  # the same call as POST /api/simulate (ground included)


def _panel_figures(traj, pixels: int, gaits=None, convergence=None, keys=None) -> dict:
    """The figures (all, or those in keys) with their line traces decimated to pixels."""
    figs = figures.build_figures(traj, gaits=gaits, convergence=convergence)
    return {
        k: _float32(decimate_figure(f, pixels))
        for k, f in figs.items()
        if keys is None or k in keys
    }


def _figures_answer(req: SimulateRequest, session: scene.Session | None, seq, pixels: int) -> bytes:
    traj = _simulate(req)
    loaded = None
    if session is not None:
        session.request = req
        loaded = session.load(scene_copy(traj), seq)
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
        "kind": getattr(g, "kind", "walking"),
        "duty_factor": float(getattr(g, "duty_factor", float("nan"))),
        "flight_fraction": float(getattr(g, "flight_fraction", 0.0)),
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


def _map_from_result(result: StabilityMapResult) -> SimpleNamespace:
    """A StabilityMap-like object from a validated map result."""

    def grid(rows: list[list[float | None]] | None) -> np.ndarray | None:
        if rows is None:
            return None
        return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)

    return SimpleNamespace(
        x_values=np.asarray(result.x_values, dtype=float),
        y_values=np.asarray(result.y_values, dtype=float),
        spectral_radius=grid(result.spectral_radius),
        running_spectral_radius=grid(result.running_spectral_radius),
        x_name=result.x_name,
        y_name=result.y_name,
        energy=result.fixed_value if result.fixed_name == "energy" else None,
    )


def _map_figure(result: StabilityMapResult, marker_x, marker_y) -> Response:
    m = _map_from_result(result)
    marker = None if marker_x is None or marker_y is None else (marker_x, marker_y)
    fig = figures.stability_map_figure(m, marker=marker)
    return Response(
        orjson.dumps(fig, option=orjson.OPT_SERIALIZE_NUMPY), media_type="application/json"
    )


MarkerX = Annotated[
    float | None,
    Query(description="Marker: touchdown angle, deg.", allow_inf_nan=False, ge=-1e9, le=1e9),
]
MarkerY = Annotated[
    float | None,
    Query(description="Marker: stiffness in kN/m (or J).", allow_inf_nan=False, ge=-1e9, le=1e9),
]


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
        session: str | None = Query(
            None,
            description="Tab session whose 3D scene shows the run (needs its token in the "
            "X-Walker-Session-Token header).",
        ),  # fmt: skip
        seq: int = Query(
            0,
            ge=0,
            le=L.MAX_SEQ,
            description="Sequence number; older loads are dropped. Accepted: 0 <= seq <= 2^53.",
        ),  # fmt: skip
        px: int = PIXELS_QUERY,
    ) -> Response:
        tab = authorised_session(request, session) if session is not None else None
        try:
            body = await run_in_threadpool(_figures_answer, req, tab, seq, px)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from exc
        response = Response(body, media_type="application/json")
        if tab is not None:
            response.headers["Set-Cookie"] = session_cookie(tab.sid, tab.token)
        return response

    @app.post(
        "/api/figures/gaits",
        tags=["dashboard"],
        summary="Periodic gaits, the one the run converges to, Figure 7 around it",
        responses=ANALYSES_BUSY,
    )
    async def gaits_route(
        req: SimulateRequest, request: Request, px: int = PIXELS_QUERY
    ) -> Response:
        try:  # a gait search: an analysis thread, not one of Starlette's 40
            body = await runtime(request.app).analyse(request, _gaits_answer, req, px)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from exc
        return Response(body, media_type="application/json")

    @app.get(
        "/api/figures/stability-map/{job_id}",
        tags=["dashboard"],
        summary="Heat-map figure of a finished /api/stability-maps job",
        responses={
            404: {"model": ErrorResponse, "description": "No such job."},
            409: {"model": ErrorResponse, "description": "The job has not finished."},
        },
    )
    async def map_job_figure_route(
        job_id: str, request: Request, marker_x: MarkerX = None, marker_y: MarkerY = None
    ) -> Response:
        """The figure of map job `job_id`, a live ticket (the `id` its POST answered; the
        page asks for it by that id, nothing is posted back, so any map the API computes, up
        to 200 x 200, can be drawn)."""
        job = runtime(request.app).maps.get(job_id)
        if job is None:
            raise HTTPException(
                404, f"job_id: no stability map job {job_id!r} (unknown or expired)"
            )
        if job.status != "finished" or job.result is None:
            raise HTTPException(409, f"job_id: job {job_id!r} is {job.status}, not finished")
        result = StabilityMapResult.model_validate(job.result, strict=False)
        return await run_in_threadpool(_map_figure, result, marker_x, marker_y)

    @app.post(
        "/api/figures/stability-map",
        tags=["dashboard"],
        summary="Heat-map figure of a stability map result posted back (<= 64 KiB)",
    )
    async def map_figure_route(
        result: StabilityMapResult, marker_x: MarkerX = None, marker_y: MarkerY = None
    ) -> Response:
        return await run_in_threadpool(_map_figure, result, marker_x, marker_y)
