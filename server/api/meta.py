"""GET /api/health and GET /api/defaults."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter, Request
from fastapi.responses import Response

import walker_core
from walker_core import StartState, WalkerParams

from . import limits as L
from .encoding import ORJSONResponse
from .runtime import runtime
from .schemas import ALLOWED, DefaultsResponse, HealthResponse

router = APIRouter(prefix="/api", default_response_class=ORJSONResponse)


@router.get(
    "/health",
    response_model=HealthResponse,
    tags=["meta"],
    responses={503: {"model": HealthResponse, "description": "Maps cannot be computed."}},
)
async def health(request: Request) -> Response:
    """Liveness and readiness: answers at once, whatever is being computed. 200 `ok`; 503
    `degraded` (with the reason in `maps`) when stability maps cannot be computed, so Docker's
    HEALTHCHECK and a teacher see it. A map pool whose worker died is rebuilt by this check."""
    problem = runtime(request.app).maps.health()
    body = {
        "status": "ok" if problem is None else "degraded",
        "version": walker_core.__version__,
        "maps": "ok" if problem is None else f"unavailable: {problem}",
    }
    return ORJSONResponse(body, status_code=200 if problem is None else 503)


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


RUNNING_PARAMS = WalkerParams(touchdown_angle=68.0, stiffness=20_000.0, energy=1784.8)
RUNNING_START = StartState(x=0.0, y=1.0, dy=0.0, foot_1=None, foot_2=None, next_touchdown_leg=2)


def _preset(description: str, params: WalkerParams, start: StartState, gait: str) -> dict:
    return {
        "description": description, "params": asdict(params), "start": asdict(start),
        "start_dx": start.forward_speed(params), "gait": gait,
    }  # fmt: skip


@router.get("/defaults", response_model=DefaultsResponse, tags=["meta"])
async def defaults() -> dict:
    """The assignment's parameters and start, and for every input field a slider range for the
    UI (`min`, `max`, `step`) next to the range a request may use (`accepted*`); `presets`: a
    walking start (the assignment's) and a running start (the classic running case)."""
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
            "max_sessions": L.MAX_SESSIONS,
            "session_grace_seconds": L.SESSION_GRACE_SECONDS,
            "max_export_seconds": L.MAX_EXPORT_SECONDS,
        },
        "presets": {
            "walking": _preset(
                "the assignment: leg 1 in stance at VLO, y = 0.97 m", params, start, "walking"
            ),
            "running": _preset(
                "the classic running case (Seyfarth et al. 2002): flight apex y = 1 m at 5 m/s, "
                "both legs off the ground, leg 2 touches down first",
                RUNNING_PARAMS,
                RUNNING_START,
                "running",
            ),
        },
    }
