"""POST /api/robustness: how large a step, push or roughness a periodic gait survives."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .. import limits as L
from .common import ParamsIn, ParamsOut

Experiment = Literal[
    "step_down", "step_up", "push_forward", "push_backward", "push_up", "push_down",
    "rough_ground",
]  # fmt: skip
DEFAULT_EXPERIMENTS = ["step_down", "step_up", "push_forward", "push_backward"]


class RobustnessRequest(ParamsIn):
    """Parameters, which gait (index into the gaits of POST /api/gaits, most stable first) and
    which experiments. Every run lasts 60 s (the survival rule); limits to 1e-4 m or m/s."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [{"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0}]
        },
    )
    gait_index: int = Field(0, ge=0, le=15, description="Which gait (0: the most stable).")
    experiments: list[Experiment] = Field(
        default_factory=lambda: list(DEFAULT_EXPERIMENTS), min_length=1, max_length=7,
        description="Any of step_down, step_up, push_forward, push_backward, push_up, "
        "push_down, rough_ground (default: the first four).",
    )  # fmt: skip
    roughness: float = Field(
        0.001, ge=0, le=L.MAX_ROUGHNESS_EXPERIMENT, allow_inf_nan=False,
        description=f"rough_ground: standard deviation of the block heights, m (<= "
        f"{L.MAX_ROUGHNESS_EXPERIMENT:g}).",
    )  # fmt: skip
    n_grounds: int = Field(
        50, ge=1, le=L.MAX_ROUGH_GROUNDS,
        description=f"rough_ground: number of seeded grounds (<= {L.MAX_ROUGH_GROUNDS}).",
    )  # fmt: skip
    block_width: float | None = Field(
        None, gt=0, le=10.0, allow_inf_nan=False,
        description="rough_ground: block width, m (default: 0.1 rest_length).",
    )  # fmt: skip


class RobustnessResponse(BaseModel):
    """`gait` is null (with `reason`) when there is no such periodic gait. Each experiment is a
    `walker_core.LimitResult.to_dict()` (limit, first_failure, survives_again_at,
    failure_above_limit, settled, scan) or, for rough_ground, a
    `RoughGroundSurvival.to_dict()` (probability, survived, steps, ...)."""

    params: ParamsOut
    gait_index: int
    gait: dict | None
    reason: str | None = None
    results: dict[str, dict]
