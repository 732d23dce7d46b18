"""Periodic gaits, walking and running: fixed points of the return maps and their Floquet
multipliers.

`find_gaits(params)` runs the systematic walking search of `_gait_kernels.search_gaits`
(symmetric scan on dy = 0, a grid of Newton seeds, forward iteration) on the VLO section (on the
step map, or on the two-step map for period 2, keeping the fixed points that are not period-1
gaits, one per orbit), then for each fixed point computes the Jacobian of the (period-fold) map
by central differences at two step sizes combined by Richardson extrapolation, its two
eigenvalues (the Floquet multipliers), and the trajectory of one period; and the running search
of `running.running_gait_rows` on the flight-apex section (1-D: one multiplier; period 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _display
from . import _gait_kernels as gk
from ._engine import SECTION_APEX
from .gait_list import Gaits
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
MAX_TRAJECTORY_SAMPLES = 20_000  # per gait trajectory (a longer step is sampled more coarsely)


PERIODS = (1, 2)
PERIOD1_DISTANCE = 1e-6  # a period-2 fixed point this close to its image is a period-1 gait


@dataclass(frozen=True, slots=True)
class GaitStep:
    """One step of a periodic gait: the VLO state it starts from (y, dy, dx: m, m/s, m/s), its
    duration (s), length (m, between the stance feet) and double-support time (s)."""

    y: float
    dy: float
    dx: float
    duration: float
    length: float
    double_support_time: float

    def to_dict(self) -> dict:
        return {name: getattr(self, name) for name in self.__slots__}

    def __reduce__(self):
        return _by_fields(self)


def _by_fields(obj) -> tuple:
    """Pickle a frozen slotted dataclass as its constructor and field values: several times
    faster to load than the dataclass default (a map sends thousands of rows between
    processes)."""
    return type(obj), tuple(getattr(obj, name) for name in obj.__slots__)


@dataclass(frozen=True, slots=True)
class GaitRow:
    """The numbers of one periodic gait, without its trajectory (what the stability map keeps).
    step_duration, step_length, double_support_time: totals over the period."""

    y: float
    dy: float
    dx: float
    step_duration: float
    step_length: float
    double_support_time: float
    residual: float
    eigenvalues: tuple[complex, complex]
    period: int = 1
    steps: tuple[GaitStep, ...] = ()

    @property
    def spectral_radius(self) -> float:
        return max(abs(e) for e in self.eigenvalues)

    def __reduce__(self):
        return _by_fields(self)


KINDS = ("walking", "running")
GAIT_SELECTIONS = ("both", "walking", "running")


@dataclass(frozen=True, slots=True)
class PeriodicGait:
    """A periodic gait: `kind` "walking" (described at its vertical leg orientation (VLO) state)
    or "running" (described at its flight apex), of `period` steps (walking: 1 or 2).

    y, dy, dx: VLO state (walking; period 2: of the first step, the higher VLO) or flight-apex
    state (running, dy = 0) (m, m/s, m/s); step_duration (s) and step_length (m, between
    consecutive stance feet) of one step (VLO to VLO, or apex to apex; period 2: the mean over
    the two); mean_speed = step_length / step_duration (m/s); double_support_fraction of the step
    (0 for running); peak_vertical_force of a leg (body weights, over the 1 ms samples of the
    period); eigenvalues: the Floquet multipliers of the step-to-step map (of the two-step map
    for period 2), largest modulus first (two for walking, one real one for running: the
    running map is 1-D at fixed energy); spectral_radius = max |eigenvalue|; stable =
    spectral_radius < 1; symmetric: the step is time-reversal symmetric (walking: |dy| < 1e-8
    at VLO, at every VLO of the period; running: take-off angle = touchdown angle within 1e-7
    rad); residual = |P^period(s) - s| at the fixed point; trajectory: one period, sampled at
    1 ms (at its two ends if shorter; at most 20,000 samples: a period longer than 20 s, e.g. a
    long flight at low gravity, is sampled more coarsely). duty_factor: the fraction of a stride
    (two steps) each foot is on the ground (walking 0.5 + double_support_fraction / 2; running
    < 0.5); flight_fraction: fraction of the step with both legs off the ground (0 for walking).
    period; steps: each walking step of the period (`GaitStep`: its start state, duration,
    length; empty for running).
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
    period: int = 1
    steps: tuple[GaitStep, ...] = ()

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
            "period": self.period,
            "steps": [st.to_dict() for st in self.steps],
        }
        if include_trajectory:
            out["trajectory"] = self.trajectory.to_dict()
        return out

    def __repr__(self) -> str:  # Jupyter: walker_core._display
        return _display.text_gait(self)

    def _repr_html_(self) -> str:
        return _display.html_gait(self)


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


def gait_rows(
    params: WalkerParams, rtol: float = RTOL, period: int = 1
) -> tuple[list[GaitRow], np.ndarray]:
    """The periodic gaits' numbers at `params` (unsorted) and the search statistics
    [step-map calls outside Newton, seed steps with flight, valid seed steps, walking seed steps].

    The search runs on the dynamically similar walker of `scaled_problem`, on the step map
    (period 1) or the two-step map (period 2: fixed points that are not period-1 gaits, one per
    orbit, its higher VLO first).
    """
    similar, length, time = scaled_problem(params)
    speed = length / time
    par = similar.as_array()
    kernels = gk.compiled if period == 1 else gk.compiled_period2
    found = np.zeros((gk.MAX_GAITS, gk.N_COLS))
    stats = np.zeros(4)
    n = kernels.search_gaits(
        par, similar.energy, N_COARSE, N_FINE, N_SYMMETRIC, SETTLE_STEPS,
        rtol, rtol, SEED_RTOL, RESIDUAL_TOLERANCE, found, stats,
    )  # fmt: skip
    rows = []
    jac = np.empty((2, 2))
    kept: list[tuple[float, float]] = []
    for i in range(n):
        y, dy = found[i, gk.COL_Y], found[i, gk.COL_DY]
        steps = _steps_of(par, similar.energy, y, dy, period, rtol)
        if steps is None:
            continue
        if period > 1:
            if math.hypot(steps[1].y - y, steps[1].dy - dy) < PERIOD1_DISTANCE:
                continue  # a period-1 gait
            first = max(range(period), key=lambda q: steps[q].y)
            steps = steps[first:] + steps[:first]
            y, dy = steps[0].y, steps[0].dy
            if any(math.hypot(y - a, dy - b) < 1e-7 for a, b in kept):
                continue  # the other phase of an orbit already kept
        if not kernels.jacobian(par, similar.energy, y, dy, JACOBIAN_STEP, rtol, rtol, jac):
            continue  # on the edge of the walking region: its stability is not defined
        kept.append((y, dy))
        scaled_steps = tuple(
            GaitStep(
                y=st.y * length,
                dy=st.dy * speed,
                dx=st.dx * speed,
                duration=st.duration * time,
                length=st.length * length,
                double_support_time=st.double_support_time * time,
            )  # fmt: skip
            for st in steps
        )
        rows.append(
            GaitRow(
                y=float(y * length),
                dy=float(dy * speed),
                dx=scaled_steps[0].dx,
                step_duration=sum(st.duration for st in scaled_steps),
                step_length=sum(st.length for st in scaled_steps),
                double_support_time=sum(st.double_support_time for st in scaled_steps),
                residual=float(found[i, gk.COL_RESIDUAL] * length),
                eigenvalues=eigenvalues_of(jac),
                period=period,
                steps=scaled_steps,
            )  # fmt: skip
        )
    return rows, stats


def _steps_of(par, energy, y, dy, period, rtol) -> list[GaitStep] | None:
    """The `period` steps from (y, dy) (None if one is not a walking step)."""
    out = []
    for _ in range(period):
        o, y1, dy1, dx1, t, length, _, double = gk.vlo_step(par, energy, y, dy, rtol, rtol)
        if o != gk.OK:
            return None
        dx0 = math.sqrt(max(gk.speed_squared(par, energy, 0.0, y, dy), 0.0))
        out.append(GaitStep(float(y), float(dy), dx0, float(t), float(length), float(double)))
        y, dy = y1, dy1
    return out


def _gait_from_row(params: WalkerParams, row: GaitRow) -> PeriodicGait:
    start = StartState(x=0.0, y=row.y, dy=row.dy, foot_1=0.0, foot_2=None)
    dt = _trajectory_dt(row.step_duration)
    traj = simulate(params, duration=row.step_duration, sample_dt=dt, start=start)
    bw = params.body_weight
    peak = max(float(np.max(leg.force_y)) for leg in traj.legs) / bw
    radius = row.spectral_radius
    k = row.period
    return PeriodicGait(
        params=params, y=row.y, dy=row.dy, dx=row.dx, step_duration=row.step_duration / k,
        step_length=row.step_length / k, mean_speed=row.step_length / row.step_duration,
        double_support_fraction=row.double_support_time / row.step_duration,
        peak_vertical_force=peak, eigenvalues=row.eigenvalues, spectral_radius=radius,
        stable=bool(radius < 1.0),
        symmetric=bool(all(abs(st.dy) < SYMMETRIC_TOLERANCE for st in row.steps)),
        residual=row.residual, trajectory=traj, kind="walking",
        duty_factor=0.5 + 0.5 * row.double_support_time / row.step_duration, flight_fraction=0.0,
        period=k, steps=row.steps,
    )  # fmt: skip


def _trajectory_dt(duration: float) -> float:
    """1 ms, or the step's two ends if it is shorter, or coarser for a step longer than
    MAX_TRAJECTORY_SAMPLES ms (a long flight at low gravity)."""
    return max(min(TRAJECTORY_DT, duration), duration / MAX_TRAJECTORY_SAMPLES)


def _running_peak_force(params: WalkerParams, row: RunningGaitRow) -> float:
    """Peak vertical leg force (body weights) of a running gait's stance, from a run of the
    stance alone sampled at 1 ms (or 1/200 of the stance): it starts falling 1e-9 l0 above the
    touchdown height with the gait's speed, so however long the flight, the stance is sampled
    finely."""
    g = params.gravity
    y0 = params.touchdown_height + 1e-9 * params.rest_length
    start = StartState(x=0.0, y=y0, dy=-math.sqrt(2.0 * g * max(row.y - y0, 0.0)), foot_1=None,
                       foot_2=None, next_touchdown_leg=2)  # fmt: skip
    dt = min(TRAJECTORY_DT, row.stance_time / 200.0)
    traj = simulate(params, duration=row.stance_time + 2.0 * dt, sample_dt=dt, start=start)
    return max(float(np.max(leg.force_y)) for leg in traj.legs) / params.body_weight


def _running_gait_from_row(params: WalkerParams, row: RunningGaitRow) -> PeriodicGait:
    start = StartState(x=0.0, y=row.y, dy=0.0, foot_1=None, foot_2=None, next_touchdown_leg=2)
    traj = simulate(params, duration=row.step_duration, sample_dt=_trajectory_dt(row.step_duration),
                    start=start)  # fmt: skip
    peak = _running_peak_force(params, row)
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


def find_gaits(params: WalkerParams, kind: str = "both", period: int = 1) -> Gaits:
    """Every period-`period` gait the searches find at `params`: kind "both" (default),
    "walking" or "running". Walking gaits come first, then running gaits, each most stable
    first. period 2 (walking only): fixed points of the two-step map that are not period-1
    gaits, one per orbit. A `Gaits`: a list of PeriodicGait that also knows `params` and shows
    itself as a table.

    See the README ("Gait analysis and stability maps") for the search regions and what they can
    miss. An empty list means no periodic gait of the asked kind was found.
    """
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    if kind not in GAIT_SELECTIONS:
        raise ValueError(f"kind = {kind!r} is not known: use one of {', '.join(GAIT_SELECTIONS)}")
    if isinstance(period, bool) or period not in PERIODS:
        raise ValueError(f"period = {period!r} is out of range: need 1 or 2")
    if period == 2 and kind == "running":
        raise ValueError("period = 2 is searched for walking gaits only: use kind='walking'")
    out: list[PeriodicGait] = []
    if kind in ("both", "walking"):
        rows, _ = gait_rows(params, period=period)
        rows.sort(key=lambda r: (r.spectral_radius, r.y, r.dy))
        out += [_gait_from_row(params, r) for r in rows]
    if kind in ("both", "running") and period == 1:
        running, _ = running_gait_rows(params)
        running.sort(key=lambda r: (r.spectral_radius, r.y))
        out += [_running_gait_from_row(params, r) for r in running]
    return Gaits(out, params)
