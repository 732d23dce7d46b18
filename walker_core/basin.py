"""Basin of attraction of a stable gait on the VLO section (`basin_of_attraction`, `Basin`).

A grid of VLO states (y, dy) around the gait's fixed point is iterated with the return map; a
start belongs to the basin when it comes within `tolerance` of the fixed point in at most
`max_steps` steps (walking steps only: a fall or a flight phase ends it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _gait_kernels as gk
from .gaits import PeriodicGait
from .params import WalkerParams, check_finite

BASIN_RTOL = 1e-10
MAX_POINTS = 250_000


@dataclass(frozen=True, slots=True)
class Basin:
    """y_values (m) and dy_values (m/s): the grid; steps (len(dy_values), len(y_values)): steps
    to come within `tolerance` of the gait (-1: did not converge in max_steps or failed, -2: not
    a valid VLO state at this energy); converged: steps >= 0; fraction: converged / valid
    starts."""

    gait: PeriodicGait = field(repr=False)
    y_values: np.ndarray
    dy_values: np.ndarray
    steps: np.ndarray = field(repr=False)
    max_steps: int
    tolerance: float
    fraction: float

    @property
    def converged(self) -> np.ndarray:
        return self.steps >= 0

    def to_dict(self) -> dict:
        return {
            "fraction": self.fraction,
            "max_steps": self.max_steps,
            "tolerance": self.tolerance,
            "gait": {"y": self.gait.y, "dy": self.gait.dy},
            "y_values": self.y_values.tolist(),
            "dy_values": self.dy_values.tolist(),
            "steps": self.steps.tolist(),
        }

    def save_png(self, path: str | Path) -> None:
        """Image of the basin: steps to converge (colour), not converging (grey), invalid
        (white), the fixed point (red cross). Needs matplotlib."""
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError as exc:  # pragma: no cover - matplotlib is in the server extra
            raise ValueError("save_png needs matplotlib (pip install '.[server]')") from exc
        fig, ax = plt.subplots(figsize=(6, 4.5), dpi=120)
        steps = np.ma.masked_less(self.steps.astype(float), 0)
        extent = (self.y_values[0], self.y_values[-1], self.dy_values[0], self.dy_values[-1])
        failed = np.where(self.steps == -1, 1.0, np.nan)
        ax.imshow(failed, origin="lower", extent=extent, aspect="auto", cmap="Greys", vmin=0,
                  vmax=2)  # fmt: skip
        im = ax.imshow(steps, origin="lower", extent=extent, aspect="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label="steps to converge")
        ax.plot([self.gait.y], [self.gait.dy], "r+", markersize=12, mew=2)
        p = self.gait.params
        ax.set_title(
            f"basin {100 * self.fraction:.1f}%  (alpha {p.touchdown_angle:g} deg, "
            f"k {p.stiffness:g} N/m, E {p.energy:g} J)",
            fontsize=9,
        )
        ax.set_xlabel("y at VLO (m)")
        ax.set_ylabel("dy at VLO (m/s)")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)


def basin_of_attraction(
    params: WalkerParams,
    gait: PeriodicGait,
    *,
    y_radius: float = 0.02,
    dy_radius: float = 0.2,
    n: int = 41,
    max_steps: int = 100,
    tolerance: float = 1e-4,
) -> Basin:
    """The basin of `gait` on an n x n grid of VLO states (gait.y +- y_radius m, gait.dy +-
    dy_radius m/s)."""
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    if not isinstance(gait, PeriodicGait):
        raise ValueError(f"gait must be a PeriodicGait, got {type(gait).__name__}")
    if gait.kind != "walking":
        raise ValueError(
            f"gait.kind = {gait.kind!r}: the basin is computed on the VLO section of a walking "
            "gait (a running gait's map is 1-D: iterate walker_core.running_return_map)"
        )
    y_radius = check_finite("y_radius", y_radius)
    dy_radius = check_finite("dy_radius", dy_radius)
    tolerance = check_finite("tolerance", tolerance)
    if y_radius <= 0 or dy_radius <= 0:
        raise ValueError("y_radius and dy_radius are out of range: need > 0")
    if tolerance <= 0:
        raise ValueError(f"tolerance = {tolerance:g} is out of range: need tolerance > 0")
    for name, value, low in (("n", n, 2), ("max_steps", max_steps, 1)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"{name} = {value!r} is out of range: need an integer >= {low}")
    if n * n > MAX_POINTS:
        raise ValueError(f"n = {n} asks for {n * n} starts; at most {MAX_POINTS} are allowed")
    if max_steps > 10_000:
        raise ValueError(f"max_steps = {max_steps} is out of range: need max_steps <= 10000")
    ys = np.linspace(gait.y - y_radius, gait.y + y_radius, n)
    dys = np.linspace(gait.dy - dy_radius, gait.dy + dy_radius, n)
    steps = np.empty((n, n), dtype=np.int64)
    gk.basin_steps(params.as_array(), params.energy, ys, dys, gait.y, gait.dy, int(max_steps),
                   tolerance, BASIN_RTOL, steps)  # fmt: skip
    valid = steps != -2
    fraction = float((steps >= 0).sum() / max(1, valid.sum()))
    for a in (ys, dys, steps):
        a.setflags(write=False)
    return Basin(gait, ys, dys, steps, int(max_steps), tolerance, fraction)
