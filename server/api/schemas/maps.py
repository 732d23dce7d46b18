"""POST/GET/DELETE /api/stability-maps: the grid request and the job."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .. import limits as L
from .common import ALLOWED, STRICT, Energy, Gravity, Mass, RestLength, Stiffness


class GridAxis(BaseModel):
    """`num` evenly spaced values from `start` to `stop` inclusive (numpy.linspace)."""

    model_config = STRICT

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
    `stiffness`; kind 'robustness': the robustness map (largest step down survived by the most
    stable walking gait, `walker_core.robustness_map`; `gaits` does not apply) over
    touchdown_angles x stiffnesses at one `energy`, each axis at most 100 cells. gaits: 'both'
    (default), 'walking' or 'running'. Each axis value must lie in that field's accepted
    range."""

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

    kind: Literal["angle_stiffness", "angle_energy", "robustness"] = "angle_stiffness"
    gaits: Literal["both", "walking", "running"] = Field(
        "both", description="The kinds of periodic gait searched in each cell. Accepted: 'both' "
        "(default), 'walking' or 'running'.",
    )  # fmt: skip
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
            "robustness": ("stiffnesses", "energy"),
        }
        need = pairs[self.kind]
        other = pairs["angle_stiffness" if self.kind == "angle_energy" else "angle_energy"]
        if self.kind == "robustness":
            for name in ("touchdown_angles", "stiffnesses"):
                num = getattr(self, name).num if getattr(self, name) is not None else 0
                if num > L.MAX_ROBUSTNESS_MAP_AXIS:
                    raise ValueError(
                        f"{name}.num = {num} is out of range for kind = 'robustness': need "
                        f"num <= {L.MAX_ROBUSTNESS_MAP_AXIS} (each cell runs a step-down "
                        "experiment)"
                    )
        for name in need:
            if getattr(self, name) is None:
                raise ValueError(f"{name}: required for kind = '{self.kind}'")
        for name in other:
            if getattr(self, name) is not None:
                raise ValueError(f"{name}: not allowed for kind = '{self.kind}'")
        # axis: (field, low, high, closed interval?)
        axes = {"touchdown_angles": ("touchdown_angle", 0.0, 90.0, False)}
        if self.kind != "angle_energy":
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


class MapJob(BaseModel):
    """A stability-map job. `result` is set when status is 'finished'."""

    id: str = Field(
        description="This POST's own ticket of the job (identical requests share the job, "
        "never a ticket): GET and DELETE /api/stability-maps/{id} take it; unguessable, "
        "'<job hash>.<random>'."
    )
    status: Literal["queued", "running", "finished", "cancelled", "failed"]
    done: int = Field(description="Cells computed.")
    total: int = Field(description="Cells in the grid.")
    request: StabilityMapRequest
    error: str | None = None
    result: dict | None = None


class StabilityMapResult(BaseModel):
    """A finished map's `result` (as GET /api/stability-maps/{id} gives it), enough to draw it:
    the two axes and the spectral radius on the grid, shaped [x][y] (as the API gives it) or
    [y][x]; null cells have no gait. Other fields of the result are accepted and ignored."""

    model_config = ConfigDict(extra="ignore", strict=True)

    x_values: list[float] = Field(
        min_length=1, max_length=L.MAX_MAP_AXIS, description="First axis (touchdown angle, deg)."
    )
    y_values: list[float] = Field(
        min_length=1, max_length=L.MAX_MAP_AXIS, description="Second axis (N/m or J)."
    )
    spectral_radius: list[list[float | None]] = Field(
        min_length=1, max_length=L.MAX_MAP_AXIS,
        description="Per cell; len(x_values) rows of len(y_values) (or the transpose).",
    )  # fmt: skip
    running_spectral_radius: list[list[float | None]] | None = Field(
        None, max_length=L.MAX_MAP_AXIS,
        description="Running gaits' radius per cell, the same shape (absent: walking only).",
    )  # fmt: skip
    x_name: Literal["touchdown_angle"] = "touchdown_angle"
    y_name: Literal["stiffness", "energy"] = "stiffness"
    fixed_name: Literal["stiffness", "energy"] | None = None
    fixed_value: float | None = Field(None, allow_inf_nan=False)

    @model_validator(mode="after")
    def _shape(self) -> StabilityMapResult:
        nx, ny = len(self.x_values), len(self.y_values)
        for name in ("spectral_radius", "running_spectral_radius"):
            grid = getattr(self, name)
            if grid is None:
                continue
            rows = len(grid)
            widths = {len(row) for row in grid}
            if (rows, widths) not in ((nx, {ny}), (ny, {nx})):
                got = f"{rows} rows of {sorted(widths)} values"
                raise ValueError(
                    f"{name}: shape must be len(x_values) x len(y_values) = {nx} x {ny} "
                    f"(or {ny} x {nx}); got {got}"
                )
        return self
