"""POST /api/branches: gait branches and their bifurcations along one parameter."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .. import limits as L
from .common import ParamsIn


class BranchesRequest(ParamsIn):
    """The walking gait branches along `parameter` from `low` to `high` (the other two of
    touchdown_angle, stiffness, energy fixed at the values given; the given value of
    `parameter` itself is ignored). Bounded: the range at most MAX_BRANCH_SPAN of the parameter
    (30 deg; a factor 4 in stiffness; 200 J), at most 24 branches of at most 600 points each
    way."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [{"touchdown_angle": 70.0, "stiffness": 20000.0, "energy": 816.0,
                          "parameter": "touchdown_angle", "low": 60.0, "high": 80.0}]
        },
    )  # fmt: skip

    parameter: Literal["touchdown_angle", "stiffness", "energy"] = Field(
        "touchdown_angle", description="The diagram's axis."
    )
    low: float = Field(allow_inf_nan=False, description="Start of the range (its unit).")
    high: float = Field(allow_inf_nan=False, description="End of the range, > low.")
    period_two: bool = Field(
        False, description="Also start the period-2 branch at every period doubling and the "
        "asymmetric branch at every symmetry-breaking point (slower).",
    )  # fmt: skip

    @model_validator(mode="after")
    def _range(self) -> BranchesRequest:
        if not self.low < self.high:
            raise ValueError(f"high = {self.high:g} must be greater than low = {self.low:g}")
        if self.parameter == "touchdown_angle":
            if not (self.low > 0.0 and self.high < 90.0):
                raise ValueError("low, high: need 0 < low < high < 90 deg for touchdown_angle")
            if self.high - self.low > L.MAX_BRANCH_SPAN_ANGLE:
                raise ValueError(f"high - low: at most {L.MAX_BRANCH_SPAN_ANGLE:g} deg")
        elif self.parameter == "stiffness":
            if not (self.low > 0.0 and self.high <= L.MAX_STIFFNESS):
                raise ValueError(f"low, high: need 0 < low < high <= {L.MAX_STIFFNESS:g} N/m")
            if self.high > L.MAX_BRANCH_FACTOR_STIFFNESS * self.low:
                raise ValueError(f"high / low: at most {L.MAX_BRANCH_FACTOR_STIFFNESS:g}")
        else:
            if max(abs(self.low), abs(self.high)) > L.MAX_ABS_ENERGY:
                raise ValueError(f"low, high: |energy| <= {L.MAX_ABS_ENERGY:g} J")
            if self.high - self.low > L.MAX_BRANCH_SPAN_ENERGY:
                raise ValueError(f"high - low: at most {L.MAX_BRANCH_SPAN_ENERGY:g} J")
        return self


class BranchesResponse(BaseModel):
    """`branches`: each `walker_core.GaitBranch.to_dict()` (parameter_values, states [y, dy],
    multipliers, spectral_radius, stable, step_duration, speed, bifurcations with kind,
    parameter_value, state, multipliers, index, smooth; ends with reason and outcome)."""

    parameter: str
    low: float
    high: float
    branches: list[dict[str, Any]]
