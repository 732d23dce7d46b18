"""walker_core: exact, fast simulation and gait analysis of the bipedal spring-mass walker.

Public API::

    from walker_core import WalkerParams, simulate
    traj = simulate(WalkerParams(touchdown_angle=68.0, stiffness=10_000.0, energy=810.0), 100.0)
"""

from .basin import Basin, basin_of_attraction
from .continuation import Bifurcation, BranchEnd, GaitBranch, continue_gait, switch_branch
from .convergence import GaitConvergence, gait_of
from .gait_list import Gaits
from .gaits import GaitStep, PeriodicGait, find_gaits
from .ground import FLAT, FlatGround, Ground, RoughGround, StepGround, ground_from_dict
from .params import PARAM_RANGES, WalkerParams
from .push import MAX_PUSHES, AppliedPush, Push
from .return_map import StepResult, return_map
from .robustness import (
    LimitResult,
    PushLimits,
    RoughGroundSurvival,
    RunOutcome,
    SettledGait,
    max_push,
    max_step,
    max_step_down,
    max_step_up,
    push_limits,
    rough_ground_survival,
)
from .robustness_map import RobustnessMap, robustness_map
from .running import RunningStep, running_return_map
from .simulate import simulate
from .stability_map import (
    CLASSIFICATIONS,
    MapCancelled,
    StabilityMap,
    stability_map,
    stability_map_energy,
)
from .start import ASSIGNMENT_START, StartState
from .step_maps import WALKING_VLO, MapStep, StepMap
from .trajectory import (
    GAITS,
    PHASE_NAMES,
    STATUSES,
    EnergySamples,
    Event,
    LegSamples,
    Metrics,
    SectionCrossings,
    Trajectory,
)

__version__ = "0.1.0"

__all__ = [
    "ASSIGNMENT_START",
    "AppliedPush",
    "GAITS",
    "MAX_PUSHES",
    "Push",
    "PARAM_RANGES",
    "PHASE_NAMES",
    "STATUSES",
    "EnergySamples",
    "Event",
    "LegSamples",
    "Metrics",
    "SectionCrossings",
    "StartState",
    "Trajectory",
    "WalkerParams",
    "__version__",
    "simulate",
    "Basin",
    "Bifurcation",
    "BranchEnd",
    "CLASSIFICATIONS",
    "GaitBranch",
    "GaitStep",
    "MapStep",
    "StepMap",
    "WALKING_VLO",
    "continue_gait",
    "switch_branch",
    "GaitConvergence",
    "Gaits",
    "MapCancelled",
    "PeriodicGait",
    "RunningStep",
    "StabilityMap",
    "StepResult",
    "basin_of_attraction",
    "find_gaits",
    "gait_of",
    "return_map",
    "running_return_map",
    "stability_map",
    "stability_map_energy",
    "FLAT",
    "FlatGround",
    "Ground",
    "RoughGround",
    "StepGround",
    "ground_from_dict",
    "LimitResult",
    "PushLimits",
    "RoughGroundSurvival",
    "RunOutcome",
    "SettledGait",
    "max_push",
    "max_step",
    "max_step_down",
    "max_step_up",
    "push_limits",
    "rough_ground_survival",
    "RobustnessMap",
    "robustness_map",
]
