"""POST /api/gaits: the request and the periodic gaits with their stability."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .. import limits as L
from .common import ALLOWED, ParamsIn, ParamsOut


class GaitsRequest(ParamsIn):
    """POST /api/gaits: the periodic gaits at these parameters."""

    kind: Literal["both", "walking", "running"] = Field(
        "both", description="Which periodic gaits: 'both' (default: walking gaits first, then "
        "running gaits), 'walking' or 'running'.",
    )  # fmt: skip
    include_trajectory: bool = Field(
        False, description="Also return each gait's one-step trajectory (samples of one period)."
    )
    convergence: bool = Field(
        True,
        description="Also simulate from the assignment's start and report which gait the run "
        "converges to, and after how many steps.",
    )
    convergence_duration: float = Field(
        60.0, gt=0, le=L.MAX_CONVERGENCE_DURATION, allow_inf_nan=False,
        description=f"Length of that run, s. Accepted: {ALLOWED['convergence_duration']}.",
    )  # fmt: skip

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [{"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0}]
        },
    )


class Complex(BaseModel):
    re: float
    im: float


class GaitOut(BaseModel):
    """A periodic gait: walking, described at its vertical leg orientation (VLO) state, or
    running, described at its flight apex; and its step."""

    model_config = ConfigDict(extra="allow")

    kind: Literal["walking", "running"] = Field(
        "walking", description="'walking' (VLO section) or 'running' (flight-apex section)."
    )
    y: float = Field(description="Height at VLO (walking) or at the flight apex (running), m.")
    dy: float = Field(description="Vertical speed there, m/s (0 for running).")
    dx: float = Field(description="Forward speed there, m/s.")
    step_duration: float = Field(description="Period of one step, s.")
    step_length: float = Field(description="m")
    mean_speed: float = Field(description="m/s")
    double_support_fraction: float = Field(description="Of the step (0 for running).")
    duty_factor: float | None = Field(
        None, description="Fraction of a stride each foot is on the ground."
    )
    flight_fraction: float | None = Field(None, description="Of the step (0 for walking).")
    peak_vertical_force: float = Field(description="Body weights.")
    eigenvalues: list[Complex] = Field(
        description="Floquet multipliers of the step map: two for walking, one (real) for running."
    )
    spectral_radius: float
    stable: bool
    symmetric: bool
    residual: float | None = Field(None, description="|P(s) - s| at the fixed point.")
    trajectory: dict | None = Field(None, description="One step, if include_trajectory.")


class ConvergenceOut(BaseModel):
    model_config = ConfigDict(extra="allow")

    gait_index: int | None = Field(description="Index into `gaits`, or null.")
    converged: bool
    converged_after_steps: int | None = Field(
        description="VLO crossings until the run stays within `tolerance` of the gait."
    )
    distances: list[float] = Field(
        description="Distance of each VLO state of the run from that gait (m, m/s)."
    )
    tolerance: float
    duration: float = Field(
        description="Length of the checked run, s (convergence_duration, or less if that would "
        "exceed the spring-period limit)."
    )
    status: str = Field(description="How that run ended.")


class GaitsResponse(BaseModel):
    params: ParamsOut
    gaits: list[GaitOut]
    convergence: ConvergenceOut | None = Field(
        None, description="Where the run from the assignment's start goes (if requested)."
    )
    convergence_error: str | None = Field(
        None, description="Why `convergence` is null although requested (e.g. the default start "
        "does not fit these parameters).",
    )  # fmt: skip
