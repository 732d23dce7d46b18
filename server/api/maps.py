"""POST /api/stability-maps (start a job, or share an identical request's), GET (progress and
result) and DELETE (withdraw). Each POST answers its own ticket as the job's `id`; only that
ticket reads or withdraws it, and the job is cancelled when its last ticket is withdrawn
(`jobs.MapJobs`)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from .encoding import ORJSONResponse
from .errors import VALIDATION_ERRORS
from .jobs import Job, TicketsUnavailable, TooManyJobs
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
            "description": "An identical request was already finished or is running: a new "
            "ticket of that job (with its result if finished).",
        },
        202: {"model": MapJob, "description": "Started; poll GET /api/stability-maps/{id}."},
        429: {
            "model": ErrorResponse,
            "description": "Too many map jobs running, or too many live tickets of this one.",
        },
        503: {"model": ErrorResponse, "description": "The shared job directory takes no ticket."},
    },  # fmt: skip
)
async def start_map(body: StabilityMapRequest, request: Request) -> Response:
    """Start computing a stability map, or join an identical request's job; returns at once
    with this POST's own ticket as `id` (for GET and DELETE)."""
    rt = runtime(request.app)
    try:
        job, ticket, new = rt.maps.submit(body)
    except TooManyJobs as exc:
        raise HTTPException(429, str(exc)) from exc
    except TicketsUnavailable as exc:
        raise HTTPException(503, str(exc)) from exc
    return ORJSONResponse(job.view(ticket), status_code=202 if new else 200)


_MAP_404 = {404: {"model": ErrorResponse, "description": "No such ticket (or job)."}}


def _job_or_404(request: Request, job_id: str, withdraw: bool = False) -> Job:
    maps = runtime(request.app).maps
    job = maps.withdraw(job_id) if withdraw else maps.get(job_id)
    if job is None:
        raise HTTPException(404, f"id: no stability map job {job_id!r} (unknown or expired)")
    return job


@router.get(
    "/stability-maps/{job_id}", response_model=MapJob, tags=["stability maps"], responses=_MAP_404
)
async def get_map(job_id: str, request: Request) -> Response:
    """Progress (`done` of `total` cells) and, once `finished`, the map in `result`; `job_id`
    is the ticket (`id`) a POST answered."""
    return ORJSONResponse(_job_or_404(request, job_id).view(job_id))


@router.delete(
    "/stability-maps/{job_id}", response_model=MapJob, tags=["stability maps"], responses=_MAP_404
)
async def cancel_map(job_id: str, request: Request) -> Response:
    """Withdraw this ticket (a later GET of it is 404). The map is cancelled when no other
    ticket of it is live and it is queued or running; a finished map stays cached."""
    return ORJSONResponse(_job_or_404(request, job_id, withdraw=True).view(job_id))
