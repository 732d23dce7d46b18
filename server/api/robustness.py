"""POST /api/robustness: `walker_core.robustness` (largest step down / up, pushes, rough-ground
survival) for one gait, bounded (60 s runs, at most `MAX_ROUGH_GROUNDS` grounds) and cached."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

import walker_core
from walker_core import WalkerParams

from .encoding import ORJSONResponse, dumps
from .errors import VALIDATION_ERRORS
from .runtime import ANALYSES_BUSY, Runtime, runtime
from .schemas.robustness import RobustnessRequest, RobustnessResponse

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


def run_robustness(req: RobustnessRequest) -> dict[str, Any]:
    """find_gaits, then each requested experiment on gaits[gait_index]."""
    params = WalkerParams(**req.params_dict())
    gaits = walker_core.find_gaits(params, "walking")
    out: dict[str, Any] = {"params": asdict(params), "gait_index": req.gait_index, "gait": None,
                           "reason": None, "results": {}}  # fmt: skip
    if req.gait_index >= len(gaits):
        out["reason"] = (f"gait_index: there are {len(gaits)} periodic walking gaits at these "
                         "parameters")  # fmt: skip
        return out
    gait = gaits[req.gait_index]
    out["gait"] = gait.to_dict()
    for name in dict.fromkeys(req.experiments):
        if name == "rough_ground":
            result = walker_core.rough_ground_survival(
                params, gait, req.roughness, n_grounds=req.n_grounds,
                block_width=req.block_width, workers=1,
            )  # fmt: skip
        elif name.startswith("step_"):
            result = walker_core.max_step(params, gait, name.removeprefix("step_"))
        else:
            result = walker_core.max_push(params, gait, name.removeprefix("push_"))
        out["results"][name] = result.to_dict()
    return out


def _cached(rt: Runtime, req: RobustnessRequest) -> bytes:
    key = req.model_dump_json()
    body = rt.robustness.get(key)
    if body is None:
        body = dumps(run_robustness(req))
        rt.robustness.put(key, body)
    return body


@router.post(
    "/robustness", response_model=RobustnessResponse, tags=["robustness"],
    responses=VALIDATION_ERRORS | ANALYSES_BUSY,
)  # fmt: skip
async def robustness_route(body: RobustnessRequest, request: Request) -> Response:
    """How large a disturbance the gait survives (60 s without falling, reversing or tripping):
    the largest step down / up (m) and push (m/s), to 1e-4, and the survival probability over
    seeded rough grounds. About 0.1-1 s per request; identical requests are cached."""
    rt = runtime(request.app)
    content = await rt.analyse(request, _cached, rt, body)
    return Response(content, media_type="application/json")
