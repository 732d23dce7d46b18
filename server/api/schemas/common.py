"""Shared pieces of the REST contract: accepted ranges (`ALLOWED`), the model-parameter and start
models every request uses, and the error, health and defaults responses.

Angles are in degrees, everything else in SI units. Each bounded field accepts the whole valid
physics range (capped in `server.api.limits` so that a request stays bounded); `GET
/api/defaults` also gives a narrower, UI-friendly slider range for each.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from .. import limits as L

STRICT = ConfigDict(extra="forbid", strict=True)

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

    model_config = STRICT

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

    model_config = STRICT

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
    status: Literal["ok", "degraded"] = Field(
        "ok", description="'degraded' (HTTP 503) when a part of the server cannot work."
    )
    version: str = Field(examples=["0.1.0"])
    maps: str = Field(
        "ok", description="'ok', or 'unavailable: <why>' when stability maps cannot be computed."
    )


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


class PresetOut(BaseModel):
    """Parameters and a start that belong together (POST them to /api/simulate as they are)."""

    description: str
    params: ParamsOut
    start: StartOut
    start_dx: float = Field(description="Forward speed of this start, m/s (from energy).")
    gait: Literal["walking", "running"] = Field(description="The kind of gait the start is on.")


class DefaultsResponse(BaseModel):
    params: ParamsOut
    start: StartOut
    start_dx: float = Field(description="Forward speed of the default start, m/s (from energy).")
    duration: float
    sample_dt: float
    fields: dict[str, FieldInfo]
    limits: dict[str, float] = Field(description="The server's limits (see the README).")
    presets: dict[str, PresetOut] = Field(
        description="'walking': the assignment's parameters and start (single support at VLO); "
        "'running': the classic running case (k = 20 kN/m, alpha = 68 deg, E = 1784.8 J: a "
        "flight apex of 1 m at 5 m/s, both legs off the ground)."
    )
