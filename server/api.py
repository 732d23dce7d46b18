"""The REST API under /api/ (plus the offline docs page at /docs): thin routes that validate with
the models in `server.schemas`, call `walker_core` off the event loop, and encode with orjson.

`mount(app)` adds the routes, error handlers and request guard; `lifespan(app)` owns the thread
pool for simulations and gaits, the simulation cache and the stability-map jobs (each is also
created lazily, so the routes work in an app whose lifespan was not run).
"""

from __future__ import annotations

import asyncio
import math
import os
from collections.abc import AsyncIterator, Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from dataclasses import asdict
from typing import Any, Literal, TypeVar

from fastapi import APIRouter, FastAPI, HTTPException, Query, Request
from fastapi.responses import Response

import walker_core
from walker_core import StartState, Trajectory, WalkerParams, simulate

from . import docs, errors
from . import limits as L
from .cache import LRUCache
from .encoding import ORJSONResponse, dumps
from .jobs import SHARED_DIR_ENV, MapJobs, TooManyJobs
from .schemas import (
    ALLOWED,
    DefaultsResponse,
    ErrorResponse,
    GaitsRequest,
    GaitsResponse,
    HealthResponse,
    MapJob,
    SimulateRequest,
    SimulateResponse,
    StabilityMapRequest,
)

T = TypeVar("T")
# (400 / 413 / 415 from the request guard are added to every /api/ POST by errors.document_errors)
_ERRORS = {
    422: {"model": ErrorResponse, "description": "A field is missing, malformed or out of range."},
}


class Runtime:
    """Per-app resources: worker threads, caches, map jobs."""

    def __init__(self) -> None:
        self.threads = ThreadPoolExecutor(L.SIMULATION_THREADS, thread_name_prefix="walker-sim")
        self.simulations: LRUCache[Trajectory] = LRUCache(
            L.CACHE_MAX_ENTRIES, L.CACHE_MAX_SAMPLES, lambda tr: len(tr.t)
        )
        self.gaits: LRUCache[bytes] = LRUCache(64, 64, lambda _: 1)  # encoded responses
        self.maps = MapJobs(shared_dir=os.environ.get(SHARED_DIR_ENV) or None)

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        return await asyncio.get_running_loop().run_in_executor(self.threads, fn, *args)

    def close(self) -> None:
        self.maps.shutdown()
        self.threads.shutdown(wait=True, cancel_futures=True)


def runtime(app: FastAPI) -> Runtime:
    rt = getattr(app.state, "walker_api", None)
    if rt is None:
        rt = app.state.walker_api = Runtime()
    return rt


def warm_up() -> None:
    """Load the compiled kernels (numba's cache) before the first request needs them."""
    simulate(WalkerParams(), 1.0, 0.01)
    walker_core.find_gaits(WalkerParams())


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    rt = runtime(app)
    await rt.run(warm_up)
    rt.maps.warm()
    try:
        yield
    finally:
        app.state.walker_api = None
        await asyncio.get_running_loop().run_in_executor(None, rt.close)


def mount(app: FastAPI) -> None:
    """Add the API routes, the error handlers, the request guard and /docs to `app`."""
    errors.install_handlers(app)
    app.include_router(router)
    docs.mount(app)


router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


# ----- health and defaults -----
@router.get("/health", response_model=HealthResponse, tags=["meta"])
async def health() -> dict:
    """Liveness: answers at once, whatever is being computed."""
    return {"status": "ok", "version": walker_core.__version__}


_UI_RANGES: dict[str, tuple[float, float, float, str, str, float | None, float | None]] = {
    # name: (slider min, slider max, step, unit, description, accepted min, accepted max)
    "touchdown_angle": (55.0, 85.0, 0.5, "deg", "leg angle at touchdown, from the ground",
                        0.0, 90.0),
    "stiffness": (2_000.0, 50_000.0, 500.0, "N/m", "leg spring stiffness k",
                  L.MIN_STIFFNESS, L.MAX_STIFFNESS),
    "energy": (780.0, 900.0, 1.0, "J", "system energy E", -L.MAX_ABS_ENERGY, L.MAX_ABS_ENERGY),
    "mass": (40.0, 120.0, 1.0, "kg", "point mass m", L.MIN_MASS, L.MAX_MASS),
    "rest_length": (0.5, 1.5, 0.01, "m", "leg rest length l0",
                    L.MIN_REST_LENGTH, L.MAX_REST_LENGTH),
    "gravity": (1.0, 25.0, 0.01, "m/s^2", "gravitational acceleration g",
                L.MIN_GRAVITY, L.MAX_GRAVITY),
    "duration": (1.0, 100.0, 1.0, "s", "simulated time", 0.0, L.MAX_DURATION),
    "sample_dt": (0.001, 0.05, 0.001, "s", "sampling interval of the returned arrays",
                  L.MIN_SAMPLE_DT, L.MAX_DURATION),
}  # fmt: skip


@router.get("/defaults", response_model=DefaultsResponse, tags=["meta"])
async def defaults() -> dict:
    """The assignment's parameters and start, and for every input field a slider range for the
    UI (`min`, `max`, `step`) next to the range a request may use (`accepted*`)."""
    params = WalkerParams()
    start = StartState()
    values = {**asdict(params), "duration": 10.0, "sample_dt": 0.005}
    fields = {
        name: {"value": values[name], "min": lo, "max": hi, "step": step, "unit": unit,
               "description": text, "accepted": ALLOWED[name], "accepted_min": amin,
               "accepted_max": amax}
        for name, (lo, hi, step, unit, text, amin, amax) in _UI_RANGES.items()
    }  # fmt: skip
    return {
        "params": asdict(params),
        "start": asdict(start),
        "start_dx": start.forward_speed(params),
        "duration": 10.0,
        "sample_dt": 0.005,
        "fields": fields,
        "limits": {
            "max_duration": L.MAX_DURATION,
            "max_samples": L.MAX_SAMPLES,
            "max_spring_periods": L.MAX_SPRING_PERIODS,
            "max_map_axis": L.MAX_MAP_AXIS,
            "max_map_jobs": L.MAX_MAP_JOBS,
            "max_body_bytes": L.MAX_BODY_BYTES,
        },
    }


# ----- simulate -----
def run_simulation(req: SimulateRequest) -> Trajectory:
    """The walker_core call behind POST /api/simulate (ValueError -> 422)."""
    start = StartState(**req.start.model_dump()) if req.start is not None else None
    return simulate(WalkerParams(**req.params_dict()), req.duration, req.sample_dt, start)


def _cached_simulation(rt: Runtime, req: SimulateRequest) -> Trajectory:
    key = req.model_dump_json()
    traj = rt.simulations.get(key)
    if traj is None:
        traj = run_simulation(req)
        rt.simulations.put(key, traj)
    return traj


def _encode(rt: Runtime, req: SimulateRequest, fmt: str) -> bytes | str:
    traj = _cached_simulation(rt, req)
    return traj.to_csv() if fmt == "csv" else dumps(traj.to_dict(arrays="numpy"))


@router.post(
    "/simulate",
    response_model=SimulateResponse,
    tags=["simulation"],
    responses={
        **_ERRORS,
        200: {
            "content": {"text/csv": {"schema": {"type": "string"}}},
            "description": "The trajectory (JSON, or CSV with ?format=csv).",
        },
    },  # fmt: skip
)
async def simulate_route(
    body: SimulateRequest,
    request: Request,
    format: Literal["json", "csv"] = Query(
        "json", description="json (default) or csv: one row per sample, empty cell for null."
    ),
) -> Response:
    """Simulate the walker. A fall is a result (`status`), not an error."""
    rt = runtime(request.app)
    content = await rt.run(_encode, rt, body, format)
    if format == "csv":
        return Response(content, media_type="text/csv")
    return Response(content, media_type="application/json")


# ----- gaits -----
def run_gaits(req: GaitsRequest) -> dict[str, Any]:
    """find_gaits (and gait_of for the default-start run) -> the GaitsResponse body. A default
    start that does not fit these parameters leaves `convergence` null, with the reason."""
    params = WalkerParams(**req.params_dict())
    gaits = walker_core.find_gaits(params)
    out: dict[str, Any] = {
        "params": asdict(params),
        "gaits": [g.to_dict(include_trajectory=req.include_trajectory) for g in gaits],
        "convergence": None,
        "convergence_error": None,
    }
    if req.convergence:
        period = 2.0 * math.pi * math.sqrt(params.mass / params.stiffness)
        duration = min(req.convergence_duration, L.MAX_SPRING_PERIODS * period)
        try:
            traj = simulate(params, duration, sample_dt=min(0.01, duration))
        except ValueError as exc:
            out["convergence_error"] = f"the default start: {exc}"
            return out
        conv = walker_core.gait_of(traj, gaits).to_dict()
        conv.pop("gait", None)  # the gait itself is gaits[gait_index]
        out["convergence"] = {**conv, "duration": duration, "status": traj.status}
    return out


def _cached_gaits(rt: Runtime, req: GaitsRequest) -> bytes:
    key = req.model_dump_json()
    body = rt.gaits.get(key)
    if body is None:
        body = dumps(run_gaits(req))
        rt.gaits.put(key, body)
    return body


@router.post("/gaits", response_model=GaitsResponse, tags=["gaits"], responses=_ERRORS)
async def gaits_route(body: GaitsRequest, request: Request) -> Response:
    """The periodic gaits (fixed points of the step map from VLO to VLO) at these parameters,
    with their eigenvalues and stability; optionally which one the default start converges to."""
    rt = runtime(request.app)
    content = await rt.run(_cached_gaits, rt, body)
    return Response(content, media_type="application/json")


# ----- stability maps -----
@router.post(
    "/stability-maps",
    response_model=MapJob,
    status_code=202,
    tags=["stability maps"],
    responses={
        **_ERRORS,
        200: {
            "model": MapJob,
            "description": "An identical request was already finished or is "
            "running: that job (with its result if finished).",
        },
        202: {"model": MapJob, "description": "Started; poll GET /api/stability-maps/{id}."},
        429: {"model": ErrorResponse, "description": "Too many map jobs running."},
    },  # fmt: skip
)
async def start_map(body: StabilityMapRequest, request: Request) -> Response:
    """Start computing a stability map (returns at once with the job id)."""
    rt = runtime(request.app)
    try:
        job, new = rt.maps.submit(body)
    except TooManyJobs as exc:
        raise HTTPException(429, str(exc)) from exc
    return ORJSONResponse(job.view(), status_code=202 if new else 200)


_MAP_404 = {404: {"model": ErrorResponse, "description": "No such job."}}


def _job_or_404(request: Request, job_id: str, cancel: bool = False):
    maps = runtime(request.app).maps
    job = maps.cancel(job_id) if cancel else maps.get(job_id)
    if job is None:
        raise HTTPException(404, f"id: no stability map job {job_id!r} (unknown or expired)")
    return job


@router.get(
    "/stability-maps/{job_id}", response_model=MapJob, tags=["stability maps"], responses=_MAP_404
)
async def get_map(job_id: str, request: Request) -> Response:
    """Progress (`done` of `total` cells) and, once `finished`, the map in `result`."""
    return ORJSONResponse(_job_or_404(request, job_id).view())


@router.delete(
    "/stability-maps/{job_id}", response_model=MapJob, tags=["stability maps"], responses=_MAP_404
)
async def cancel_map(job_id: str, request: Request) -> Response:
    """Cancel a queued or running map (a finished one is left as it is)."""
    return ORJSONResponse(_job_or_404(request, job_id, cancel=True).view())
