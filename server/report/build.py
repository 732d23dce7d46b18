"""The report's content: a fresh run, the numbers beside the assignment's, the gaits, the
stability map around the parameters and the figures (`build_report` -> `Report`, `numbers`)."""

from __future__ import annotations

import base64
import datetime as _dt
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

import walker_core
from walker_core import Trajectory, WalkerParams, simulate

from ..figures import build_figures, stability_map_figure

#: The assignment's own numbers (assignment.txt, "Results"), with where each comes from.
ASSIGNMENT = {
    "max_speed": (1.1662, "m/s", "max(velocity), 100 s run (text under Figure 4)"),
    "mean_speed": (1.1002, "m/s", "mean(velocity), 100 s run (text under Figure 4)"),
    "total_energy": (809.86, "J", "kinetic + potential, read off Figure 8"),
    "stride_period": (1.0, "s", '"period of the pattern is close to 1", read off Figure 3'),
    "step_period": (0.5, "s", '"period of the motion is close to 0.5", read off Figures 5 and 6'),
}

#: Figures drawn from the first SHORT_WINDOW seconds, as the assignment's Figure 3 ("10 seconds");
#: the others show the whole run (Figure 4 is the assignment's 100 s run).
SHORT_WINDOW = 10.0
SHORT_FIGURES = ("fig3", "fig5", "fig6")
FIGURE_KEYS = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9")
MAX_POINTS = 20_000  # samples per time series in the HTML (the run itself is not thinned)

#: Stability-map window around the parameters: touchdown angle +- ANGLE_SPAN deg, stiffness
#: times (1 +- STIFFNESS_SPAN).
ANGLE_SPAN = 4.0
STIFFNESS_SPAN = 0.5
MAX_MAP_SIZE = 101

CAPTIONS = {
    "fig3": "Trajectory of the mass in (x, y) and the horizontal and vertical spring force of each "
    "leg (leg 1 red, leg 2 black), first {short} of the run.",
    "fig4": "Forward speed of the mass over the whole run ({full}), mean and maximum marked.",
    "fig5": "Total spring force on the mass in the horizontal direction, first {short}.",
    "fig6": "Total spring force on the mass in the vertical direction, first {short}.",
    "fig7": "Phase plot dy against y over the whole run ({full}); the periodic gait the run "
    "converges to is the limit cycle, its vertical-leg-orientation state is marked.",
    "fig8": "Kinetic, potential (gravitational + spring) and total energy over the whole run.",
    "fig9": "Deviation of the kinetic and potential energy from their means over one step (the "
    "run's last complete step).",
    "map": "Smallest spectral radius of the periodic walking gaits around the parameters (the "
    "star); green cells are stable walking (spectral radius < 1); cells with running gaits but "
    "no walking gait are coloured by the running gaits' radius (oranges), stable running cells "
    "are crossed.",
}


@dataclass(frozen=True)
class ComparisonRow:
    """One line of the reproduction table; `assignment` is None where the assignment has none."""

    key: str
    label: str
    unit: str
    ours: float | None
    assignment: float | None = None
    source: str = ""

    @property
    def difference(self) -> float | None:
        if self.assignment is None or self.ours is None or not math.isfinite(self.ours):
            return None
        return self.ours - self.assignment

    @property
    def relative_difference(self) -> float | None:
        d = self.difference
        return None if d is None or self.assignment == 0 else d / self.assignment

    def to_dict(self) -> dict[str, Any]:
        return {
            **asdict(self),
            "difference": self.difference,
            "relative_difference": self.relative_difference,
        }


@dataclass(frozen=True)
class Report:
    """Everything the HTML shows, computed once."""

    params: WalkerParams
    duration: float
    sample_dt: float
    version: str
    created: str
    trajectory: Trajectory
    comparison: list[ComparisonRow]
    gaits: list
    convergence: Any
    stability_map: Any
    figures: dict[str, dict]
    timings: dict[str, float] = field(default_factory=dict)


def _finite(value: float | None) -> float | int | None:
    if value is None:
        return None
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return int(value)
    value = float(value)
    return value if math.isfinite(value) else None


def stride_period(traj: Trajectory) -> float | None:
    """Mean time between consecutive touchdowns of the same leg (one stride), s."""
    intervals = []
    for leg in (1, 2):
        times = [e.t for e in traj.events if e.kind == "touchdown" and e.leg == leg]
        intervals.extend(np.diff(times))
    return float(np.mean(intervals)) if intervals else None


def comparison_rows(traj: Trajectory) -> list[ComparisonRow]:
    """Our numbers for the run beside the assignment's (ASSIGNMENT), then ours alone."""
    m = traj.metrics

    def row(key: str, label: str, ours: float | None, unit: str = "") -> ComparisonRow:
        if key in ASSIGNMENT:
            value, unit, source = ASSIGNMENT[key]
            return ComparisonRow(key, label, unit, _finite(ours), value, source)
        return ComparisonRow(key, label, unit, _finite(ours))

    total = np.asarray(traj.energy.total)
    return [
        row("max_speed", "maximum forward speed", m.max_speed),
        row("mean_speed", "average forward speed", m.mean_speed),
        row("total_energy", "total mechanical energy (mean over the run)", float(total.mean())),
        row("stride_period", "stride period (same leg, touchdown to touchdown)",
            stride_period(traj)),
        row("step_period", "step period (touchdown to touchdown)", m.mean_step_duration),
        row("energy_drift", "energy drift, max |E(t) - E(0)|", m.energy_drift, "J"),
        row("steps", "steps (touchdowns)", m.steps),
        row("mean_step_length", "mean step length", m.mean_step_length, "m"),
        row("double_support_fraction", "double-support fraction of the time",
            m.double_support_fraction),
        row("peak_vertical_force_leg_1", "peak vertical force, leg 1", m.peak_vertical_force_leg_1,
            "body weights"),
        row("peak_vertical_force_leg_2", "peak vertical force, leg 2", m.peak_vertical_force_leg_2,
            "body weights"),
    ]  # fmt: skip


def map_axes(params: WalkerParams, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Touchdown angles (deg) and stiffnesses (N/m) of the map window around the parameters."""
    lo = max(params.touchdown_angle - ANGLE_SPAN, 1.0)
    hi = min(params.touchdown_angle + ANGLE_SPAN, 89.0)
    k = params.stiffness
    stiffnesses = np.linspace(k * (1 - STIFFNESS_SPAN), k * (1 + STIFFNESS_SPAN), size)
    return np.linspace(lo, hi, size), stiffnesses


def build_report(
    params: WalkerParams,
    duration: float = 100.0,
    sample_dt: float = 1e-3,
    map_size: int = 21,
    progress: Callable[[str], None] | None = None,
) -> Report:
    """Simulate, find the gaits, map the neighbourhood, and build every figure.

    map_size: cells per side of the stability map (0 leaves the map out), at most MAX_MAP_SIZE.
    Raises ValueError naming the field for out-of-range arguments.
    """
    if (
        isinstance(map_size, bool)
        or not isinstance(map_size, int)
        or not (map_size == 0 or 2 <= map_size <= MAX_MAP_SIZE)
    ):
        raise ValueError(f"map_size = {map_size!r} is out of range: need 0 or 2..{MAX_MAP_SIZE}")
    say = progress or (lambda _msg: None)
    timings: dict[str, float] = {}

    t0 = time.perf_counter()
    traj = simulate(params, duration=duration, sample_dt=sample_dt)  # validates the arguments
    short = traj
    if traj.duration > SHORT_WINDOW:
        short = simulate(params, duration=SHORT_WINDOW, sample_dt=sample_dt)
    timings["simulate"] = time.perf_counter() - t0
    say(f"simulated {traj.duration:g} s: {traj.status}, {traj.gait} ({timings['simulate']:.1f} s)")

    t0 = time.perf_counter()
    gaits = list(walker_core.find_gaits(params))
    convergence = walker_core.gait_of(traj, gaits) if gaits else None
    timings["gaits"] = time.perf_counter() - t0
    say(f"found {len(gaits)} periodic gaits ({timings['gaits']:.1f} s)")

    smap = None
    if map_size:
        t0 = time.perf_counter()
        angles, stiffnesses = map_axes(params, map_size)
        smap = walker_core.stability_map(params.energy, angles, stiffnesses, base_params=params)
        timings["stability_map"] = time.perf_counter() - t0
        say(f"stability map, {map_size} x {map_size} cells ({timings['stability_map']:.1f} s)")

    t0 = time.perf_counter()
    figures = build_figures(traj, gaits=gaits, convergence=convergence, max_points=MAX_POINTS)
    if short is not traj:
        short_figs = build_figures(short, gaits=gaits, convergence=None, max_points=MAX_POINTS)
        figures.update({key: short_figs[key] for key in SHORT_FIGURES})
    if smap is not None:
        figures["map"] = stability_map_figure(
            smap, marker=(params.touchdown_angle, params.stiffness / 1000.0)
        )
    timings["figures"] = time.perf_counter() - t0

    return Report(
        params=params,
        duration=float(traj.duration),
        sample_dt=float(traj.sample_dt),
        version=walker_core.__version__,
        created=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        trajectory=traj,
        comparison=comparison_rows(traj),
        gaits=gaits,
        convergence=convergence,
        stability_map=smap,
        figures=figures,
        timings=timings,
    )


# ----- serialisation -----
def json_ready(value: Any, compact: bool) -> Any:
    """JSON-ready copy: numpy arrays become lists, or (compact) base64 typed arrays for plotly.js;
    non-finite floats become None; complex numbers become [re, im]."""
    if isinstance(value, dict):
        return {str(k): json_ready(v, compact) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v, compact) for v in value]
    if isinstance(value, np.ndarray):
        if compact and value.ndim == 1 and value.dtype.kind == "f":
            data = np.ascontiguousarray(value, dtype="<f4")
            return {"dtype": "f4", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}
        return json_ready(value.tolist(), compact)
    if isinstance(value, np.generic):
        return json_ready(value.item(), compact)
    if isinstance(value, complex):
        return [json_ready(value.real, compact), json_ready(value.imag, compact)]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


def script_json(value: Any) -> str:
    """JSON safe inside a <script> element."""
    text = json.dumps(value, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _gait_dict(gait) -> dict[str, Any]:
    """`PeriodicGait.to_dict()` (eigenvalues as [{"re": .., "im": ..}, ..]), no trajectory."""
    return gait.to_dict(include_trajectory=False)


def numbers(report: Report) -> dict[str, Any]:
    """The report's numbers as plain data (what the JSON block in the HTML holds)."""
    conv = report.convergence
    return json_ready(
        {
            "version": report.version,
            "created": report.created,
            "params": asdict(report.params),
            "duration": report.duration,
            "sample_dt": report.sample_dt,
            "status": report.trajectory.status,
            "gait": report.trajectory.gait,
            "metrics": report.trajectory.metrics.to_dict(),
            "comparison": [r.to_dict() for r in report.comparison],
            "gaits": [_gait_dict(g) for g in report.gaits],
            "convergence": {
                "gait_index": getattr(conv, "gait_index", None),
                "converged_after_steps": getattr(conv, "converged_after_steps", None),
            },
            "stability_map": _map_summary(report.stability_map),
            "timings": report.timings,
        },
        compact=False,
    )


def _map_summary(smap) -> dict[str, Any] | None:
    if smap is None:
        return None
    rho = np.asarray(smap.spectral_radius, dtype=float)
    rho_r = np.asarray(smap.running_spectral_radius, dtype=float)
    return {
        "touchdown_angles": np.asarray(smap.x_values, dtype=float),
        "stiffnesses": np.asarray(smap.y_values, dtype=float),
        "cells": int(rho.size),
        "stable_cells": int(np.sum(np.isfinite(rho) & (rho < 1.0))),
        "stable_running_cells": int(np.sum(np.isfinite(rho_r) & (rho_r < 1.0))),
    }
