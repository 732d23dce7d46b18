"""The `ground` of a request: flat, steps or seeded rough ground (`walker_core.ground`), bounded
by `server.api.limits` (steps per profile, blocks of rough ground, heights)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from walker_core.ground import FlatGround, RoughGround, StepGround

from .. import limits as L
from .common import STRICT

_HEIGHT = {"ge": -L.MAX_GROUND_HEIGHT, "le": L.MAX_GROUND_HEIGHT, "allow_inf_nan": False}
_X = {"ge": -L.MAX_ABS_POSITION, "le": L.MAX_ABS_POSITION, "allow_inf_nan": False}


class FlatGroundIn(BaseModel):
    """Flat ground at `height` (the default: 0)."""

    model_config = STRICT
    kind: Literal["flat"]
    height: float = Field(0.0, description=f"m, |height| <= {L.MAX_GROUND_HEIGHT:g}.", **_HEIGHT)

    def to_ground(self) -> FlatGround:
        return FlatGround(self.height)


class StepIn(BaseModel):
    model_config = STRICT
    x_edge: float = Field(description="m: from here on the ground is at `height`.", **_X)
    height: float = Field(description=f"m, |height| <= {L.MAX_GROUND_HEIGHT:g}.", **_HEIGHT)


class StepGroundIn(BaseModel):
    """Steps: `start_height` before the first edge, then each step's `height` from its `x_edge`
    on (edges strictly increasing)."""

    model_config = STRICT
    kind: Literal["steps"]
    start_height: float = Field(0.0, description="m, before the first edge.", **_HEIGHT)
    steps: list[StepIn] = Field(
        max_length=L.MAX_GROUND_STEPS,
        description=f"At most {L.MAX_GROUND_STEPS} steps, x_edge strictly increasing.",
        examples=[[{"x_edge": 0.27, "height": -0.005}]],
    )  # fmt: skip

    @model_validator(mode="after")
    def _sorted(self) -> StepGroundIn:
        for i in range(1, len(self.steps)):
            if not self.steps[i].x_edge > self.steps[i - 1].x_edge:
                raise ValueError(
                    f"ground.steps[{i}].x_edge = {self.steps[i].x_edge:g} m is out of order: "
                    f"edges must be strictly increasing (need x_edge > "
                    f"{self.steps[i - 1].x_edge:g} m)"
                )
        return self

    def to_ground(self) -> StepGround:
        return StepGround(tuple((s.x_edge, s.height) for s in self.steps), self.start_height)


class RoughGroundIn(BaseModel):
    """Seeded random rough ground: 0 before `start`, blocks of `block_width` with normal heights
    of standard deviation `roughness` up to start + length, then 0."""

    model_config = STRICT
    kind: Literal["rough"]
    roughness: float = Field(ge=0, le=L.MAX_ROUGHNESS, allow_inf_nan=False,
                             description=f"m, 0 <= roughness <= {L.MAX_ROUGHNESS:g}.")  # fmt: skip
    block_width: float = Field(gt=0, le=100.0, allow_inf_nan=False, description="m, > 0.")
    seed: int = Field(ge=0, lt=2**63, description="Seed of the heights (same seed, same ground).")
    start: float = Field(0.0, description="m, where the rough stretch begins.", **_X)
    length: float = Field(100.0, gt=0, le=L.MAX_ABS_POSITION, allow_inf_nan=False,
                          description="m, of the rough stretch.")  # fmt: skip

    @model_validator(mode="after")
    def _bounded(self) -> RoughGroundIn:
        blocks = self.length / self.block_width
        if blocks > L.MAX_GROUND_BLOCKS:
            raise ValueError(
                f"ground.block_width: length / block_width = {blocks:.0f} blocks; at most "
                f"{L.MAX_GROUND_BLOCKS} are allowed (wider blocks or a shorter length)"
            )
        return self

    def to_ground(self) -> RoughGround:
        return RoughGround(self.roughness, self.block_width, self.seed, self.start, self.length)


GroundIn = Annotated[FlatGroundIn | StepGroundIn | RoughGroundIn, Field(discriminator="kind")]
