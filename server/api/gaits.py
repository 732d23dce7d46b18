"""POST /api/gaits: `walker_core.find_gaits` and, optionally, which gait the default start
converges to (`walker_core.gait_of`)."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

import walker_core
from walker_core import WalkerParams, simulate

from . import limits as L
from .encoding import ORJSONResponse, dumps
from .errors import VALIDATION_ERRORS
from .runtime import ANALYSES_BUSY, Runtime, runtime
from .schemas import GaitsRequest, GaitsResponse

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


def run_gaits(req: GaitsRequest) -> dict[str, Any]:
    """find_gaits (and gait_of for the default-start run) -> the GaitsResponse body. A default
    start that does not fit these parameters leaves `convergence` null, with the reason."""
    params = WalkerParams(**req.params_dict())
    gaits = walker_core.find_gaits(params, kind=req.kind)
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


@router.post(
    "/gaits",
    response_model=GaitsResponse,
    tags=["gaits"],
    responses=VALIDATION_ERRORS | ANALYSES_BUSY,
)
async def gaits_route(body: GaitsRequest, request: Request) -> Response:
    """The periodic gaits at these parameters, walking (fixed points of the step map from VLO to
    VLO) and running (of the map from flight apex to flight apex), with their multipliers and
    stability; optionally which one the default start converges to."""
    rt = runtime(request.app)
    content = await rt.analyse(request, _cached_gaits, rt, body)
    return Response(content, media_type="application/json")
