"""POST /api/stability-maps (start a job), GET (progress and result) and DELETE (cancel)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from .encoding import ORJSONResponse
from .errors import VALIDATION_ERRORS
from .jobs import TooManyJobs
from .runtime import runtime
from .schemas import ErrorResponse, MapJob, StabilityMapRequest

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


@router.post(
    "/stability-maps",
    response_model=MapJob,
    status_code=202,
    tags=["stability maps"],
    responses={
        **VALIDATION_ERRORS,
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
