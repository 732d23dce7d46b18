"""POST /api/simulate: one run of `walker_core.simulate`, cached by its exact request."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from walker_core import StartState, Trajectory, WalkerParams, simulate

from . import limits as L
from .encoding import ORJSONResponse, dumps
from .errors import BUSY, VALIDATION_ERRORS
from .flow import ChunkedResponse
from .runtime import Runtime, runtime
from .schemas import SimulateRequest, SimulateResponse, sample_count

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


def run_simulation(req: SimulateRequest) -> Trajectory:
    """The walker_core call behind POST /api/simulate (ValueError -> 422)."""
    start = StartState(**req.start.model_dump()) if req.start is not None else None
    ground = req.ground.to_ground() if req.ground is not None else None
    pushes = [p.model_dump() for p in req.pushes]  # walker_core.Push, named pushes[i]
    return simulate(WalkerParams(**req.params_dict()), req.duration, req.sample_dt, start,
                    ground=ground, pushes=pushes)  # fmt: skip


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
        **VALIDATION_ERRORS,
        **BUSY,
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
    estimate = sample_count(body.duration, body.sample_dt) * L.JSON_BYTES_PER_SAMPLE
    async with rt.responses.hold(estimate) as reservation:
        content = await rt.run(_encode, rt, body, format)
        media = "text/csv" if format == "csv" else "application/json"
        return ChunkedResponse(content, media_type=media, reservation=reservation)
