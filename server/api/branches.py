"""POST /api/branches: `walker_core.continuation.branches_along` (gait branches and their
bifurcations along one parameter), computed off the event loop. The diagram itself is drawn by
`server.figures.branch_diagram_figure` (dashboard, report, `walker branches`) from the same
branches."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from walker_core import WalkerParams
from walker_core.continuation import branches_along

from .encoding import ORJSONResponse, dumps
from .errors import VALIDATION_ERRORS
from .runtime import ANALYSES_BUSY, Runtime, runtime
from .schemas import BranchesRequest, BranchesResponse

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


def run_branches(req: BranchesRequest) -> dict[str, Any]:
    """The BranchesResponse body."""
    values = {**req.params_dict(), req.parameter: 0.5 * (req.low + req.high)}
    params = WalkerParams(**values)
    branches = branches_along(params, req.parameter, (req.low, req.high),
                              period_two=req.period_two)  # fmt: skip
    return {
        "parameter": req.parameter,
        "low": req.low,
        "high": req.high,
        "branches": [b.to_dict() for b in branches],
    }


def cached_branches(rt: Runtime, req: BranchesRequest) -> bytes:
    """The encoded BranchesResponse of `req`, from the runtime's gait cache or computed (and
    kept there): shared by this route and the dashboard's `POST /api/figures/branches`."""
    key = "branches:" + req.model_dump_json()
    body = rt.gaits.get(key)
    if body is None:
        body = dumps(run_branches(req))
        rt.gaits.put(key, body)
    return body


@router.post(
    "/branches",
    response_model=BranchesResponse,
    tags=["gaits"],
    responses=VALIDATION_ERRORS | ANALYSES_BUSY,
)
async def branches_route(body: BranchesRequest, request: Request) -> Response:
    """Every walking gait branch along `parameter` in [low, high] at the other parameters given,
    with stability and bifurcations (fold, period_doubling, neimark_sacker, symmetry_breaking,
    branch_point) and where each branch ends."""
    rt = runtime(request.app)
    content = await rt.analyse(request, cached_branches, rt, body)
    return Response(content, media_type="application/json")
