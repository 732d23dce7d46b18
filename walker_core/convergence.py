"""Which periodic gait a simulated run converges to (`gait_of`, `GaitConvergence`).

The run's states at each vertical leg orientation (VLO) are compared with the VLO states of the
periodic gaits (a running gait's VLO state is its mid-stance, the VLO crossing of its one-step
trajectory); the distance is the Euclidean norm of (y - y*, dy - dy*) in m and m/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .gaits import PeriodicGait, find_gaits
from .trajectory import Trajectory

CONVERGENCE_TOLERANCE = 1e-6  # m, m/s: a VLO state this close to a gait's counts as on it


@dataclass(frozen=True, slots=True)
class GaitConvergence:
    """gait: the periodic gait the run ends closest to (None if there is no gait or the run
    has no VLO crossing); gait_index: its index in the gaits list; distances: its distance from
    each VLO state of the run (one per step, m / m/s); converged: the last VLO state is within
    `tolerance`; converged_after_steps: number of VLO crossings up to the first one from which
    every later one is within `tolerance` (None if not converged)."""

    gait: PeriodicGait | None
    gait_index: int | None
    distances: np.ndarray = field(repr=False)
    converged: bool
    converged_after_steps: int | None
    tolerance: float = CONVERGENCE_TOLERANCE

    def to_dict(self) -> dict:
        return {
            "gait": None if self.gait is None else self.gait.to_dict(),
            "gait_index": self.gait_index,
            "distances": [float(d) for d in self.distances],
            "converged": self.converged,
            "converged_after_steps": self.converged_after_steps,
            "tolerance": self.tolerance,
        }


def _vlo_state(gait: PeriodicGait) -> tuple[float, float]:
    """(y, dy) of the gait at VLO: its section state (walking) or its mid-stance (running)."""
    if gait.kind == "walking":
        return gait.y, gait.dy
    vlo = gait.trajectory.vlo
    return (float(vlo.y[0]), float(vlo.dy[0])) if len(vlo.y) else (np.inf, np.inf)


def gait_of(
    trajectory: Trajectory,
    gaits: list[PeriodicGait] | None = None,
    tolerance: float = CONVERGENCE_TOLERANCE,
) -> GaitConvergence:
    """Which of `gaits` (default: `find_gaits(trajectory.params)`) the run converges to."""
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance = {tolerance!r} is out of range: need tolerance > 0")
    if gaits is None:
        gaits = find_gaits(trajectory.params)
    y = np.asarray(trajectory.vlo.y)
    dy = np.asarray(trajectory.vlo.dy)
    empty = np.zeros(0)
    empty.setflags(write=False)
    if not gaits or len(y) == 0:
        return GaitConvergence(None, None, empty, False, None, tolerance)
    dist = np.array([np.hypot(y - gy, dy - gdy) for gy, gdy in map(_vlo_state, gaits)])
    index = int(np.argmin(dist[:, -1]))
    d = dist[index]
    d.setflags(write=False)
    converged = bool(d[-1] < tolerance)
    after = None
    if converged:
        outside = np.flatnonzero(d >= tolerance)
        after = int(outside[-1] + 2) if len(outside) else 1
    return GaitConvergence(gaits[index], index, d, converged, after, tolerance)
