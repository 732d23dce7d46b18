"""The REST API's contract: pydantic request and response models, one module per resource
(`common`: parameters, start, errors, defaults; `simulate`; `gaits`; `branches`; `maps`), with
bounds, units, descriptions and examples on every field. Validation errors and the OpenAPI
document both come from here; the routes in `server.api` only translate these to `walker_core`
calls and back.
"""

from .branches import BranchesRequest, BranchesResponse
from .common import (
    ALLOWED,
    STRICT,
    DefaultsResponse,
    ErrorResponse,
    FieldError,
    FieldInfo,
    HealthResponse,
    ParamsIn,
    ParamsOut,
    StartIn,
    StartOut,
)
from .gaits import Complex, ConvergenceOut, GaitOut, GaitsRequest, GaitsResponse
from .ground import FlatGroundIn, GroundIn, RoughGroundIn, StepGroundIn, StepIn
from .maps import GridAxis, MapJob, StabilityMapRequest, StabilityMapResult
from .simulate import (
    EnergyOut,
    EventOut,
    LegOut,
    MetricsOut,
    PushIn,
    PushOut,
    SimulateRequest,
    SimulateResponse,
    sample_count,
)

__all__ = [
    "ALLOWED",
    "BranchesRequest",
    "BranchesResponse",
    "STRICT",
    "Complex",
    "ConvergenceOut",
    "DefaultsResponse",
    "EnergyOut",
    "ErrorResponse",
    "EventOut",
    "FieldError",
    "FieldInfo",
    "GaitOut",
    "GaitsRequest",
    "GaitsResponse",
    "GridAxis",
    "FlatGroundIn",
    "GroundIn",
    "RoughGroundIn",
    "StepGroundIn",
    "StepIn",
    "HealthResponse",
    "LegOut",
    "MapJob",
    "MetricsOut",
    "ParamsIn",
    "ParamsOut",
    "PushIn",
    "PushOut",
    "SimulateRequest",
    "SimulateResponse",
    "StabilityMapRequest",
    "StabilityMapResult",
    "StartIn",
    "StartOut",
    "sample_count",
]
