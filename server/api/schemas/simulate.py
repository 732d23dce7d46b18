"""POST /api/simulate (and the dashboard's /api/figures): the request and the trajectory."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .. import limits as L
from .common import ALLOWED, ParamsIn, ParamsOut, StartIn, StartOut
from .ground import GroundIn


class PushIn(BaseModel):
    """A push: dx, dy (m/s) added to the velocity at the first vertical leg orientation (single
    support, the mass over the stance foot) at or after `time`. It changes the energy."""

    model_config = ConfigDict(extra="forbid", strict=True)
    time: float = Field(
        ge=0, le=L.MAX_DURATION, allow_inf_nan=False, examples=[3.0],
        description=f"s, 0 <= time <= {L.MAX_DURATION:g}: the push acts at the first VLO at or "
        "after it (not at all if none follows: see the response's `pushes`).",
    )  # fmt: skip
    dx: float = Field(
        0.0, ge=-L.MAX_PUSH_SPEED, le=L.MAX_PUSH_SPEED, allow_inf_nan=False, examples=[0.1],
        description=f"m/s, forward (> 0) or backward, |dx| <= {L.MAX_PUSH_SPEED:g}.",
    )  # fmt: skip
    dy: float = Field(
        0.0, ge=-L.MAX_PUSH_SPEED, le=L.MAX_PUSH_SPEED, allow_inf_nan=False, examples=[0.0],
        description=f"m/s, up (> 0) or down, |dy| <= {L.MAX_PUSH_SPEED:g}.",
    )  # fmt: skip


class SimulateRequest(ParamsIn):
    """POST /api/simulate: parameters, duration, sampling and (optionally) the start."""

    duration: float = Field(
        10.0, gt=0, le=L.MAX_DURATION, allow_inf_nan=False, examples=[10.0],
        description=f"Simulated time, s. Accepted: {ALLOWED['duration']}.",
    )  # fmt: skip
    sample_dt: float = Field(
        0.005, ge=L.MIN_SAMPLE_DT, allow_inf_nan=False, examples=[0.005],
        description=f"Sampling interval of the returned arrays, s. Accepted: "
        f"{ALLOWED['sample_dt']}.",
    )  # fmt: skip
    start: StartIn | None = Field(
        None, description="Initial state; null or absent: the assignment's start."
    )
    ground: GroundIn | None = Field(
        None, description="The ground under the walker: {'kind': 'flat' | 'steps' | 'rough', "
        "...}; null or absent: flat at height 0. Heights in m (y is measured from height 0)."
    )  # fmt: skip
    pushes: list[PushIn] = Field(
        default_factory=list, max_length=L.MAX_PUSHES,
        description=f"At most {L.MAX_PUSHES} pushes {{time, dx, dy}}, each acting at the first "
        "vertical leg orientation at or after its time (pushes on the same one add up); a push "
        "changes the energy (E + the kinetic energy change). Empty or absent: none.",
    )  # fmt: skip

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [{"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0}]
        },
    )

    @model_validator(mode="after")
    def _bounded(self) -> SimulateRequest:
        if self.sample_dt > self.duration:
            raise ValueError(
                f"sample_dt = {self.sample_dt:g} s is out of range: need sample_dt <= duration "
                f"({self.duration:g} s)"
            )
        n = sample_count(self.duration, self.sample_dt)
        if n > L.MAX_SAMPLES:
            raise ValueError(
                f"sample_dt: duration / sample_dt asks for {n} samples; at most {L.MAX_SAMPLES} "
                f"per response (increase sample_dt to >= {self.duration / (L.MAX_SAMPLES - 1):.3g}"
                " s or shorten duration)"
            )
        period = 2.0 * math.pi * math.sqrt(self.mass / self.stiffness)
        if self.duration > L.MAX_SPRING_PERIODS * period:
            raise ValueError(
                f"duration = {self.duration:g} s is too long for this stiffness and mass: at most "
                f"{L.MAX_SPRING_PERIODS:g} spring periods 2 pi sqrt(mass / stiffness) = "
                f"{period:.3g} s, so need duration <= {L.MAX_SPRING_PERIODS * period:.4g} s"
            )
        return self


def sample_count(duration: float, sample_dt: float) -> int:
    """Samples in a run (as `walker_core.simulate` counts them)."""
    return int(math.floor(duration / sample_dt * (1.0 + 1e-12))) + 1


class LegOut(BaseModel):
    leg: int
    foot_x: list[float | None] = Field(description="m; null while the leg swings.")
    in_contact: list[bool]
    length: list[float] = Field(description="m")
    force: list[float] = Field(description="N, k (l0 - l), > 0 pushes the mass")
    force_x: list[float] = Field(description="N, on the mass")
    force_y: list[float] = Field(description="N, on the mass")
    foot_y: list[float | None] = Field(description="m, the foot's (ground's) height; null while "
                                       "the leg swings.")  # fmt: skip


class EnergyOut(BaseModel):
    kinetic: list[float]
    gravitational: list[float]
    spring: list[float]
    total: list[float]


class EventOut(BaseModel):
    t: float
    kind: Literal["touchdown", "takeoff"]
    leg: int
    foot_x: float
    foot_y: float = Field(description="m, the height of the ground under the foot.")


class PushOut(BaseModel):
    """What became of one requested push: applied at t (the VLO, s) and x (m), the velocity
    before it and the energy before and after it (J); or not applied, with the reason."""

    time: float
    dx: float
    dy: float
    applied: bool
    t: float | None
    x: float | None
    stance_leg: int
    dx_before: float | None
    dy_before: float | None
    energy_before: float | None
    energy_after: float | None
    reason: str


class MetricsOut(BaseModel):
    mean_speed: float | None
    max_speed: float | None
    steps: int
    mean_step_duration: float | None
    mean_step_length: float | None
    double_support_fraction: float | None
    flight_fraction: float | None
    energy_drift: float | None
    peak_vertical_force_leg_1: float | None
    peak_vertical_force_leg_2: float | None
    end_time: float | None


class SimulateResponse(BaseModel):
    """A trajectory: every array has one value per sample time in `t` (s)."""

    status: Literal["completed", "fell", "reversed", "tripped", "event_limit", "integration_failed"]
    gait: Literal["walking", "running", "mixed", "none"]
    params: ParamsOut
    start: StartOut
    ground: dict = Field(description="The ground profile (walker_core.ground to_dict()).")
    duration: float
    sample_dt: float
    t: list[float]
    x: list[float]
    y: list[float]
    dx: list[float]
    dy: list[float]
    legs: list[LegOut]
    energy: EnergyOut
    phase: list[Literal["flight", "single_support", "double_support"]]
    events: list[EventOut]
    metrics: MetricsOut
    pushes: list[PushOut] = Field(
        default_factory=list, description="One entry per requested push, in the request's order."
    )
