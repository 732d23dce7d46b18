"""Period-1 gaits, walking and running: fixed points of the return maps and their Floquet
multipliers.

`find_gaits(params)` runs the systematic walking search of `_gait_kernels.search_gaits`
(symmetric scan on dy = 0, a grid of Newton seeds, forward iteration) on the VLO section, then
for each fixed point computes the Jacobian of the return map by central differences at two step
sizes combined by Richardson extrapolation, its two eigenvalues (the step-to-step Floquet
multipliers), and the one-step trajectory; and the running search of `running.running_gait_rows`
on the flight-apex section (1-D: one multiplier).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _gait_kernels as gk
from ._engine import SECTION_APEX
from .params import WalkerParams
from .running import SYMMETRIC_TOLERANCE as RUNNING_SYMMETRIC_TOLERANCE
from .running import RunningGaitRow, running_gait_rows
from .similarity import scaled_problem
from .simulate import simulate
from .start import StartState
from .trajectory import Trajectory

# search settings (see `_gait_kernels.search_gaits`)
N_COARSE = 9
N_FINE = 16
N_SYMMETRIC = 24
SETTLE_STEPS = 40
RTOL = 1e-12  # integration tolerance of the fixed points and of the Jacobian
SEED_RTOL = 1e-9  # integration tolerance of the seed grids and scans
RESIDUAL_TOLERANCE = 1e-11  # |P(s) - s| at an accepted fixed point, m and m/s
JACOBIAN_STEP = 1e-4  # central-difference step (and half of it, for Richardson), m and m/s
SYMMETRIC_TOLERANCE = 1e-8  # |dy| at VLO below which a gait counts as symmetric, m/s
TRAJECTORY_DT = 1e-3  # s


@dataclass(frozen=True, slots=True)
class GaitRow:
    """The numbers of one periodic gait, without its trajectory (what the stability map keeps)."""

    y: float
    dy: float
    dx: float
    step_duration: float
    step_length: float
    double_support_time: float
    residual: float
    eigenvalues: tuple[complex, complex]

    @property
    def spectral_radius(self) -> float:
        return max(abs(e) for e in self.eigenvalues)


KINDS = ("walking", "running")
GAIT_SELECTIONS = ("both", "walking", "running")


@dataclass(frozen=True, slots=True)
class PeriodicGait:
    """A period-1 gait: `kind` "walking" (described at its vertical leg orientation (VLO) state)
    or "running" (described at its flight apex).

    y, dy, dx: VLO state (walking) or flight-apex state (running, dy = 0) (m, m/s, m/s);
    step_duration (s) and step_length (m, between consecutive stance feet) of one step (VLO to
    VLO, or apex to apex); mean_speed = step_length / step_duration (m/s);
    double_support_fraction of the step (0 for running); peak_vertical_force of a leg (body
    weights, over the 1 ms samples of the step); eigenvalues: the Floquet multipliers of the
    step-to-step map, largest modulus first (two for walking, one real one for running: the
    running map is 1-D at fixed energy); spectral_radius = max |eigenvalue|; stable =
    spectral_radius < 1; symmetric: the step is time-reversal symmetric (walking: |dy| < 1e-8
    at VLO; running: take-off angle = touchdown angle within 1e-7 rad); residual = |P(s) - s| at
    the fixed point; trajectory: one step, sampled at 1 ms (at its two ends if the step is
    shorter). duty_factor: the fraction of a stride (two steps) each foot is on the ground
    (walking 0.5 + double_support_fraction / 2; running < 0.5); flight_fraction: fraction of the
    step with both legs off the ground (0 for walking).
    """

    params: WalkerParams
    y: float
    dy: float
    dx: float
    step_duration: float
    step_length: float
    mean_speed: float
    double_support_fraction: float
    peak_vertical_force: float
    eigenvalues: tuple[complex, ...]
    spectral_radius: float
    stable: bool
    symmetric: bool
    residual: float
    trajectory: Trajectory = field(repr=False, compare=False)
    kind: str = "walking"
    duty_factor: float = math.nan
    flight_fraction: float = 0.0

    @property
    def start(self) -> StartState:
        """The gait's section state as a StartState: walking, the VLO state (leg 1 in stance at
        x = 0); running, the flight apex at x = 0 (both legs off the ground, leg 2 next)."""
        if self.kind == "running":
            return StartState(x=0.0, y=self.y, dy=0.0, foot_1=None, foot_2=None,
                              next_touchdown_leg=2)  # fmt: skip
        return StartState(x=0.0, y=self.y, dy=self.dy, foot_1=0.0, foot_2=None)

    def to_dict(self, include_trajectory: bool = False) -> dict:
        """JSON-safe dict; eigenvalues as [{"re": .., "im": ..}, ..]."""
        out = {
            "kind": self.kind,
            "y": self.y,
            "dy": self.dy,
            "dx": self.dx,
            "step_duration": self.step_duration,
            "step_length": self.step_length,
            "mean_speed": self.mean_speed,
            "double_support_fraction": self.double_support_fraction,
            "duty_factor": self.duty_factor,
            "flight_fraction": self.flight_fraction,
            "peak_vertical_force": self.peak_vertical_force,
            "eigenvalues": [{"re": float(e.real), "im": float(e.imag)} for e in self.eigenvalues],
            "spectral_radius": self.spectral_radius,
            "stable": self.stable,
            "symmetric": self.symmetric,
            "residual": self.residual,
        }
        if include_trajectory:
            out["trajectory"] = self.trajectory.to_dict()
        return out


def eigenvalues_of(jac: np.ndarray) -> tuple[complex, complex]:
    """Both eigenvalues of a 2 x 2 matrix, largest modulus first."""
    ev = np.linalg.eigvals(jac)
    ev = sorted((complex(e) for e in ev), key=lambda e: (-abs(e), -e.imag))
    return ev[0], ev[1]


def floquet_jacobian(
    params: WalkerParams, y: float, dy: float, h: float = JACOBIAN_STEP, rtol: float = RTOL
) -> np.ndarray:
    """Jacobian (2 x 2) of the VLO return map at (y, dy) by Richardson-extrapolated central
    differences (steps h and h/2). NaN if a perturbed step is not a walking step."""
    jac = np.empty((2, 2))
    ok = gk.jacobian_c(params.as_array(), params.energy, y, dy, h, rtol, rtol, jac)
    if not ok:
        jac[:] = np.nan
    return jac


def section_multipliers(
    params: WalkerParams, gait: PeriodicGait, section: str = "apex", h: float = JACOBIAN_STEP
) -> tuple[complex, complex]:
    """Floquet multipliers of `gait` computed on another Poincare section.

    section "apex": the return map of (x - foot, y) at the single-support apex (dy = 0 going
    down), at the gait's first apex with the other leg in stance; section "vlo": the VLO map.
    The multipliers do not depend on the section (the fixed point's coordinates do).
    """
    if gait.kind != "walking":
        raise ValueError(
            "section_multipliers is for walking gaits; a running gait's multiplier is "
            "walker_core.running.running_multiplier(params, gait.y)"
        )
    if section == "vlo":
        return eigenvalues_of(floquet_jacobian(params, gait.y, gait.dy, h))
    if section != "apex":
        raise ValueError(f"section = {section!r} is not known: use 'vlo' or 'apex'")
    par = params.as_array()
    apex = gk.section_step(par, params.energy, 0.0, gait.y, gait.dy, SECTION_APEX, RTOL, RTOL)
    if apex[0] != gk.OK:
        raise ValueError("this gait has no single-support apex with the other leg in stance")
    u, y = apex[1], apex[2]

    def step(du: float, dyy: float) -> np.ndarray:
        r = gk.section_step(par, params.energy, u + du, y + dyy, 0.0, SECTION_APEX, RTOL, RTOL)
        if r[0] != gk.OK:
            raise ValueError("a perturbed apex step is not a walking step")
        return np.array([r[1], r[2]])

    jac = np.empty((2, 2))
    for col in range(2):
        levels = []
        for hh in (h, 0.5 * h):
            e = (hh, 0.0) if col == 0 else (0.0, hh)
            levels.append((step(*e) - step(-e[0], -e[1])) / (2.0 * hh))
        jac[:, col] = (4.0 * levels[1] - levels[0]) / 3.0
    return eigenvalues_of(jac)


def gait_rows(params: WalkerParams, rtol: float = RTOL) -> tuple[list[GaitRow], np.ndarray]:
    """The periodic gaits' numbers at `params` (unsorted) and the search statistics
    [step-map calls outside Newton, seed steps with flight, valid seed steps, walking seed steps].

    The search runs on the dynamically similar walker of `scaled_problem`.
    """
    similar, length, time = scaled_problem(params)
    speed = length / time
    par = similar.as_array()
    found = np.zeros((gk.MAX_GAITS, gk.N_COLS))
    stats = np.zeros(4)
    n = gk.search_gaits_c(
        par, similar.energy, N_COARSE, N_FINE, N_SYMMETRIC, SETTLE_STEPS,
        rtol, rtol, SEED_RTOL, RESIDUAL_TOLERANCE, found, stats,
    )  # fmt: skip
    rows = []
    jac = np.empty((2, 2))
    for i in range(n):
        y, dy = found[i, gk.COL_Y], found[i, gk.COL_DY]
        if not gk.jacobian_c(par, similar.energy, y, dy, JACOBIAN_STEP, rtol, rtol,
                             jac):  # fmt: skip
            continue  # on the edge of the walking region: its stability is not defined
        rows.append(
            GaitRow(
                y=float(y * length),
                dy=float(dy * speed),
                dx=float(found[i, gk.COL_DX] * speed),
                step_duration=float(found[i, gk.COL_DURATION] * time),
                step_length=float(found[i, gk.COL_LENGTH] * length),
                double_support_time=float(found[i, gk.COL_DOUBLE] * time),
                residual=float(found[i, gk.COL_RESIDUAL] * length),
                eigenvalues=eigenvalues_of(jac),
            )  # fmt: skip
        )
    return rows, stats


def _gait_from_row(params: WalkerParams, row: GaitRow) -> PeriodicGait:
    start = StartState(x=0.0, y=row.y, dy=row.dy, foot_1=0.0, foot_2=None)
    dt = min(TRAJECTORY_DT, row.step_duration)  # a step shorter than 1 ms: its two ends
    traj = simulate(params, duration=row.step_duration, sample_dt=dt, start=start)
    bw = params.body_weight
    peak = max(float(np.max(leg.force_y)) for leg in traj.legs) / bw
    radius = row.spectral_radius
    return PeriodicGait(
        params=params, y=row.y, dy=row.dy, dx=row.dx, step_duration=row.step_duration,
        step_length=row.step_length, mean_speed=row.step_length / row.step_duration,
        double_support_fraction=row.double_support_time / row.step_duration,
        peak_vertical_force=peak, eigenvalues=row.eigenvalues, spectral_radius=radius,
        stable=bool(radius < 1.0), symmetric=bool(abs(row.dy) < SYMMETRIC_TOLERANCE),
        residual=row.residual, trajectory=traj, kind="walking",
        duty_factor=0.5 + 0.5 * row.double_support_time / row.step_duration, flight_fraction=0.0,
    )  # fmt: skip


def _running_gait_from_row(params: WalkerParams, row: RunningGaitRow) -> PeriodicGait:
    start = StartState(x=0.0, y=row.y, dy=0.0, foot_1=None, foot_2=None, next_touchdown_leg=2)
    dt = min(TRAJECTORY_DT, row.step_duration)
    traj = simulate(params, duration=row.step_duration, sample_dt=dt, start=start)
    peak = max(float(np.max(leg.force_y)) for leg in traj.legs) / params.body_weight
    radius = row.spectral_radius
    asymmetry = abs(math.radians(row.takeoff_angle) - params.touchdown_angle_rad)
    return PeriodicGait(
        params=params, y=row.y, dy=0.0, dx=row.dx, step_duration=row.step_duration,
        step_length=row.step_length, mean_speed=row.mean_speed, double_support_fraction=0.0,
        peak_vertical_force=peak, eigenvalues=row.eigenvalues, spectral_radius=radius,
        stable=bool(radius < 1.0), symmetric=bool(asymmetry < RUNNING_SYMMETRIC_TOLERANCE),
        residual=row.residual, trajectory=traj, kind="running",
        duty_factor=0.5 * row.stance_time / row.step_duration,
        flight_fraction=row.flight_time / row.step_duration,
    )  # fmt: skip


def find_gaits(params: WalkerParams, kind: str = "both") -> list[PeriodicGait]:
    """Every period-1 gait the searches find at `params`: kind "both" (default), "walking" or
    "running". Walking gaits come first, then running gaits, each most stable first.

    See the README ("Gait analysis and stability maps") for the search regions and what they can
    miss. An empty list means no periodic gait of the asked kind was found.
    """
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    if kind not in GAIT_SELECTIONS:
        raise ValueError(f"kind = {kind!r} is not known: use one of {', '.join(GAIT_SELECTIONS)}")
    out: list[PeriodicGait] = []
    if kind in ("both", "walking"):
        rows, _ = gait_rows(params)
        rows.sort(key=lambda r: (r.spectral_radius, r.y, r.dy))
        out += [_gait_from_row(params, r) for r in rows]
    if kind in ("both", "running"):
        running, _ = running_gait_rows(params)
        running.sort(key=lambda r: (r.spectral_radius, r.y))
        out += [_running_gait_from_row(params, r) for r in running]
    return out
