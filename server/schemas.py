"""The REST API's contract: pydantic request and response models, with bounds, units,
descriptions and examples on every field. Validation errors and the OpenAPI document both come
from here; routes in `server.api` only translate these to `walker_core` calls and back.

Angles are in degrees, everything else in SI units. Each bounded field accepts the whole valid
physics range (capped in `server.limits` so that a request stays bounded); `GET /api/defaults`
also gives a narrower, UI-friendly slider range for each.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from . import limits as L

_STRICT = ConfigDict(extra="forbid", strict=True)

# ----- accepted ranges, by field name (also quoted in validation errors) -----
ALLOWED: dict[str, str] = {
    "touchdown_angle": "0 < touchdown_angle < 90 deg",
    "stiffness": f"{L.MIN_STIFFNESS:g} <= stiffness <= {L.MAX_STIFFNESS:g} N/m",
    "energy": f"-{L.MAX_ABS_ENERGY:g} <= energy <= {L.MAX_ABS_ENERGY:g} J",
    "mass": f"{L.MIN_MASS:g} <= mass <= {L.MAX_MASS:g} kg",
    "rest_length": f"{L.MIN_REST_LENGTH:g} <= rest_length <= {L.MAX_REST_LENGTH:g} m",
    "gravity": f"{L.MIN_GRAVITY:g} <= gravity <= {L.MAX_GRAVITY:g} m/s^2",
    "duration": f"0 < duration <= {L.MAX_DURATION:g} s",
    "sample_dt": f"{L.MIN_SAMPLE_DT:g} <= sample_dt <= duration s, "
    f"with floor(duration / sample_dt) + 1 <= {L.MAX_SAMPLES} samples",
    "x": f"|x| <= {L.MAX_ABS_POSITION:g} m",
    "y": f"0 < y <= {L.MAX_START_HEIGHT:g} m",
    "dy": f"|dy| <= {L.MAX_ABS_SPEED:g} m/s",
    "foot_1": f"null (swinging) or |foot_1| <= {L.MAX_ABS_POSITION:g} m",
    "foot_2": f"null (swinging) or |foot_2| <= {L.MAX_ABS_POSITION:g} m",
    "next_touchdown_leg": "1 or 2",
    "include_trajectory": "true or false",
    "convergence": "true or false",
    "convergence_duration": f"0 < convergence_duration <= {L.MAX_CONVERGENCE_DURATION:g} s",
    "start": "a number (first cell)",
    "stop": "a number (last cell)",
    "num": f"1 <= num <= {L.MAX_MAP_AXIS}",
    "kind": "'angle_stiffness' or 'angle_energy'",
}


def _number(name: str, description: str, example: float | None, default=..., **bounds: float):
    """A finite float field with bounds; `description` gets the accepted range appended."""
    return Field(
        default,
        description=f"{description} Accepted: {ALLOWED[name]}.",
        examples=[example],
        allow_inf_nan=False,
        **bounds,
    )


TouchdownAngle = Annotated[
    float,
    _number("touchdown_angle", "Leg angle at touchdown, deg, from the ground.", 68.0, gt=0, lt=90),
]
Stiffness = Annotated[
    float,
    _number(
        "stiffness",
        "Leg spring stiffness k, N/m.",
        10_000.0,
        ge=L.MIN_STIFFNESS,
        le=L.MAX_STIFFNESS,
    ),
]
Energy = Annotated[
    float,
    _number(
        "energy",
        "System energy E, J: kinetic + m g y + spring energy of compressed legs.",
        810.0,
        ge=-L.MAX_ABS_ENERGY,
        le=L.MAX_ABS_ENERGY,
    ),
]
Mass = Annotated[float, _number("mass", "Point mass m, kg.", 80.0, ge=L.MIN_MASS, le=L.MAX_MASS)]
RestLength = Annotated[
    float,
    _number(
        "rest_length", "Leg rest length l0, m.", 1.0, ge=L.MIN_REST_LENGTH, le=L.MAX_REST_LENGTH
    ),
]
Gravity = Annotated[
    float,
    _number(
        "gravity", "Gravitational acceleration g, m/s^2.", 9.81, ge=L.MIN_GRAVITY, le=L.MAX_GRAVITY
    ),
]


# ======================= requests =======================
class StartIn(BaseModel):
    """Where the run starts; dx > 0 follows from the energy. Default: the assignment's start."""

    model_config = _STRICT

    x: float = _number(
        "x", "Horizontal position of the mass, m.", 0.0, 0.0, ge=-L.MAX_ABS_POSITION,
        le=L.MAX_ABS_POSITION,
    )  # fmt: skip
    y: float = _number("y", "Height of the mass, m.", 0.97, 0.97, gt=0, le=L.MAX_START_HEIGHT)
    dy: float = _number(
        "dy", "Vertical speed, m/s.", 0.0, 0.0, ge=-L.MAX_ABS_SPEED, le=L.MAX_ABS_SPEED
    )
    foot_1: float | None = _number(
        "foot_1", "Foot of leg 1 on the ground, m, or null if it swings.", 0.0, 0.0,
        ge=-L.MAX_ABS_POSITION, le=L.MAX_ABS_POSITION,
    )  # fmt: skip
    foot_2: float | None = _number(
        "foot_2", "Foot of leg 2 on the ground, m, or null if it swings.", None, None,
        ge=-L.MAX_ABS_POSITION, le=L.MAX_ABS_POSITION,
    )  # fmt: skip
    next_touchdown_leg: Literal[1, 2] = Field(
        2, description="In flight (both feet null): the leg that touches down first. Accepted: 1 "
        "or 2.",
    )  # fmt: skip


class ParamsIn(BaseModel):
    """Model parameters: touchdown_angle, stiffness and energy are required; the rest default to
    the assignment's values."""

    model_config = _STRICT

    touchdown_angle: TouchdownAngle
    stiffness: Stiffness
    energy: Energy
    mass: Mass = 80.0
    rest_length: RestLength = 1.0
    gravity: Gravity = 9.81

    def params_dict(self) -> dict[str, float]:
        """The WalkerParams fields."""
        return {
            "touchdown_angle": self.touchdown_angle,
            "stiffness": self.stiffness,
            "energy": self.energy,
            "mass": self.mass,
            "rest_length": self.rest_length,
            "gravity": self.gravity,
        }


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


class GaitsRequest(ParamsIn):
    """POST /api/gaits: the periodic gaits at these parameters."""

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


class GridAxis(BaseModel):
    """`num` evenly spaced values from `start` to `stop` inclusive (numpy.linspace)."""

    model_config = _STRICT

    start: float = Field(allow_inf_nan=False, description="First value.", examples=[60.0])
    stop: float = Field(allow_inf_nan=False, description="Last value.", examples=[80.0])
    num: int = Field(
        ge=1, le=L.MAX_MAP_AXIS, examples=[50],
        description=f"Number of cells. Accepted: {ALLOWED['num']}.",
    )  # fmt: skip

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        return [self.start + i * step for i in range(self.num)]


class StabilityMapRequest(BaseModel):
    """POST /api/stability-maps. kind 'angle_stiffness' (default): a touchdown_angles x
    stiffnesses grid at one `energy`; kind 'angle_energy': touchdown_angles x energies at one
    `stiffness`. Each axis value must lie in that field's accepted range."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [
                {
                    "energy": 810.0,
                    "touchdown_angles": {"start": 60.0, "stop": 80.0, "num": 21},
                    "stiffnesses": {"start": 5000.0, "stop": 30000.0, "num": 26},
                }
            ]
        },
    )

    kind: Literal["angle_stiffness", "angle_energy"] = "angle_stiffness"
    touchdown_angles: GridAxis
    stiffnesses: GridAxis | None = Field(None, description="Required for 'angle_stiffness'.")
    energy: Energy | None = Field(None, description="Required for 'angle_stiffness'.")
    energies: GridAxis | None = Field(None, description="Required for 'angle_energy'.")
    stiffness: Stiffness | None = Field(None, description="Required for 'angle_energy'.")
    mass: Mass = 80.0
    rest_length: RestLength = 1.0
    gravity: Gravity = 9.81

    @model_validator(mode="after")
    def _consistent(self) -> StabilityMapRequest:
        pairs = {
            "angle_stiffness": ("stiffnesses", "energy"),
            "angle_energy": ("energies", "stiffness"),
        }
        need = pairs[self.kind]
        other = pairs["angle_energy" if self.kind == "angle_stiffness" else "angle_stiffness"]
        for name in need:
            if getattr(self, name) is None:
                raise ValueError(f"{name}: required for kind = '{self.kind}'")
        for name in other:
            if getattr(self, name) is not None:
                raise ValueError(f"{name}: not allowed for kind = '{self.kind}'")
        # axis: (field, low, high, closed interval?)
        axes = {"touchdown_angles": ("touchdown_angle", 0.0, 90.0, False)}
        if self.kind == "angle_stiffness":
            axes["stiffnesses"] = ("stiffness", L.MIN_STIFFNESS, L.MAX_STIFFNESS, True)
        else:
            axes["energies"] = ("energy", -L.MAX_ABS_ENERGY, L.MAX_ABS_ENERGY, True)
        for axis, (field, low, high, closed) in axes.items():
            grid: GridAxis = getattr(self, axis)
            for end in ("start", "stop"):
                v = getattr(grid, end)
                if not ((low <= v <= high) if closed else (low < v < high)):
                    raise ValueError(f"{axis}.{end} = {v:g} is out of range: need {ALLOWED[field]}")
        return self

    def base_params(self) -> dict[str, float]:
        return {"mass": self.mass, "rest_length": self.rest_length, "gravity": self.gravity}


# ======================= responses =======================
class FieldError(BaseModel):
    field: str = Field(description="Dotted path of the offending field ('' for the whole body).")
    message: str = Field(description="What is wrong, with the allowed range.")
    type: str = Field(description="Error class, e.g. 'greater_than', 'missing', 'json_invalid'.")


class ErrorResponse(BaseModel):
    """Every 4xx answer."""

    detail: str = Field(description="One-line summary naming the field and its allowed range.")
    errors: list[FieldError] = Field(default_factory=list)


class HealthResponse(BaseModel):
    status: Literal["ok"] = "ok"
    version: str = Field(examples=["0.1.0"])


class FieldInfo(BaseModel):
    """One input field for the UI: `min`/`max` is a sensible slider range, `accepted_min` /
    `accepted_max` what a request may send."""

    value: float | None
    min: float
    max: float
    step: float
    unit: str
    description: str
    accepted: str = Field(description="Accepted range in words (bounds open or closed).")
    accepted_min: float | None = Field(description="Lowest accepted value (null: unbounded).")
    accepted_max: float | None = Field(description="Highest accepted value (null: unbounded).")


class StartOut(BaseModel):
    x: float
    y: float
    dy: float
    foot_1: float | None
    foot_2: float | None
    next_touchdown_leg: int


class ParamsOut(BaseModel):
    touchdown_angle: float
    stiffness: float
    energy: float
    mass: float
    rest_length: float
    gravity: float


class DefaultsResponse(BaseModel):
    params: ParamsOut
    start: StartOut
    start_dx: float = Field(description="Forward speed of the default start, m/s (from energy).")
    duration: float
    sample_dt: float
    fields: dict[str, FieldInfo]
    limits: dict[str, float] = Field(description="The server's limits (see the README).")


class LegOut(BaseModel):
    leg: int
    foot_x: list[float | None] = Field(description="m; null while the leg swings.")
    in_contact: list[bool]
    length: list[float] = Field(description="m")
    force: list[float] = Field(description="N, k (l0 - l), > 0 pushes the mass")
    force_x: list[float] = Field(description="N, on the mass")
    force_y: list[float] = Field(description="N, on the mass")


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

    status: Literal["completed", "fell", "reversed", "event_limit", "integration_failed"]
    gait: Literal["walking", "running", "mixed", "none"]
    params: ParamsOut
    start: StartOut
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


class Complex(BaseModel):
    re: float
    im: float


class GaitOut(BaseModel):
    """A periodic gait: its state at vertical leg orientation (VLO) and its step."""

    model_config = ConfigDict(extra="allow")

    y: float = Field(description="Height at VLO, m.")
    dy: float = Field(description="Vertical speed at VLO, m/s.")
    dx: float = Field(description="Forward speed at VLO, m/s.")
    step_duration: float = Field(description="Period of one step, s.")
    step_length: float = Field(description="m")
    mean_speed: float = Field(description="m/s")
    double_support_fraction: float
    peak_vertical_force: float = Field(description="Body weights.")
    eigenvalues: list[Complex] = Field(description="Of the step map's Jacobian.")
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


class MapJob(BaseModel):
    """A stability-map job. `result` is set when status is 'finished'."""

    id: str
    status: Literal["queued", "running", "finished", "cancelled", "failed"]
    done: int = Field(description="Cells computed.")
    total: int = Field(description="Cells in the grid.")
    request: StabilityMapRequest
    error: str | None = None
    result: dict | None = None
