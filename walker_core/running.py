"""Running: the flight-apex return map (`running_return_map`, `RunningStep`) and the period-1
running-gait search (`running_gait_rows`, `RunningGaitRow`, `running_multiplier`).

Section: the apex of a flight phase (both legs off the ground, dy = 0 going down). At fixed
energy the section state is the apex height y alone, l0 sin(alpha) < y < E / (m g); dx follows
from E. One step: flight down to the touchdown height, one stance, flight up to the next apex
(`_running_kernels.running_step`). A period-1 running gait is a fixed point y* = P(y*); its one
Floquet multiplier is P'(y*), its modulus the spectral radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _running_kernels as rk
from .limits import MAX_TOLERANCE, MIN_TOLERANCE
from .params import WalkerParams, check_finite, check_range
from .similarity import scaled_problem

#: every value of `RunningStep.outcome`
OUTCOMES = rk.OUTCOMES[:-1]
DEFAULT_RTOL = 1e-12
# search settings (see `_running_kernels.search_running`)
N_SCAN = 64
RTOL = 1e-12  # integration tolerance of the fixed points and of the multiplier
SEED_RTOL = 1e-9  # integration tolerance of the scan and of the brackets
RESIDUAL_TOLERANCE = 1e-11  # |P(y) - y| at an accepted fixed point, m
MULTIPLIER_STEP = 1e-4  # central-difference step (and half of it, for Richardson), m
SYMMETRIC_TOLERANCE = 1e-7  # |take-off angle - touchdown angle| of a symmetric stance, rad


@dataclass(frozen=True, slots=True)
class RunningStep:
    """One step of the running (flight-apex) return map.

    y, dx: height (m) and forward speed (m/s) at the next flight apex (NaN unless it was
    reached); duration (s): apex to apex; length (m): horizontal distance apex to apex (the
    distance between consecutive footprints on a periodic gait); stance_time, flight_time (s);
    outcome: "ok" (one stance on one leg, then flight to an apex above the touchdown height),
    "fell" (the mass reached the ground, or the next apex is below the touchdown height: y is
    then that apex, where the fall becomes certain), "reversed" (dx crossed 0), "mixed" (the
    other leg touched down during the stance: double support, not a running step),
    "no_section" (no flight apex within 10 s), "event_limit", "integration_failed";
    touchdowns: touchdowns in the step (1 for a running step); double_support_time (s);
    takeoff_angle (deg): between the ground behind the foot and the leg at take-off (equal to
    the touchdown angle when the stance is time-symmetric; NaN unless the next apex was reached).
    """

    y: float
    dx: float
    duration: float
    length: float
    stance_time: float
    flight_time: float
    outcome: str
    touchdowns: int
    double_support_time: float
    takeoff_angle: float

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"

    def to_dict(self) -> dict:
        return {
            name: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for name in self.__slots__
            for v in (getattr(self, name),)
        }


def check_apex_height(params: WalkerParams, y: float) -> float:
    """y as a float if it is an admissible flight-apex height, else ValueError naming y and
    the range l0 sin(alpha) < y < E / (m g)."""
    y = check_finite("y", y)
    lo = params.touchdown_height
    hi = params.energy / params.body_weight
    if not lo < y < hi:
        if hi <= lo:
            raise ValueError(
                f"y = {y:g} m: there is no flight apex at energy = {params.energy:g} J; a "
                f"running apex needs l0 sin(alpha) = {lo:.6g} m < y < E / (m g) = {hi:.6g} m, so "
                f"need energy > {params.body_weight * lo:.6g} J"
            )
        raise ValueError(
            f"y = {y:g} m is out of range: a flight apex needs l0 sin(alpha) = {lo:.6g} m < y < "
            f"E / (m g) = {hi:.6g} m"
        )
    return y


def running_return_map(
    params: WalkerParams, y: float, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_RTOL
) -> RunningStep:
    """The next flight apex from a flight apex of height y (m) (both legs off the ground, dy = 0,
    dx > 0 from the energy). An inadmissible y raises ValueError; a failed step is reported in
    `outcome`."""
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    y = check_apex_height(params, y)
    rtol = check_range("rtol", rtol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    atol = check_range("atol", atol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    o, y1, dx1, t, length, stance, flight, tds, double, takeoff = rk.running_step(
        params.as_array(), params.energy, y, rtol, atol
    )
    return RunningStep(
        y=float(y1), dx=float(dx1), duration=float(t), length=float(length),
        stance_time=float(stance), flight_time=float(flight), outcome=rk.OUTCOMES[o],
        touchdowns=int(tds), double_support_time=float(double),
        takeoff_angle=float(math.degrees(takeoff)),
    )  # fmt: skip


@dataclass(frozen=True, slots=True)
class RunningGaitRow:
    """The numbers of one period-1 running gait, without its trajectory: apex height y (m) and
    speed dx (m/s), step_duration (s, apex to apex), step_length (m), stance_time and
    flight_time (s) of one step, residual |P(y) - y| (m), multiplier P'(y) and takeoff_angle
    (deg)."""

    y: float
    dx: float
    step_duration: float
    step_length: float
    stance_time: float
    flight_time: float
    residual: float
    multiplier: float
    takeoff_angle: float

    @property
    def eigenvalues(self) -> tuple[complex]:
        return (complex(self.multiplier),)

    @property
    def spectral_radius(self) -> float:
        return abs(self.multiplier)

    @property
    def mean_speed(self) -> float:
        return self.step_length / self.step_duration


def running_multiplier(
    params: WalkerParams, y: float, h: float = MULTIPLIER_STEP, rtol: float = RTOL
) -> float:
    """P'(y) of the running return map by central differences at h and h/2 (m) combined by
    Richardson extrapolation; NaN if a perturbed step is not a running step."""
    ok, value, _ = rk.multiplier(params.as_array(), params.energy, float(y), float(h), rtol)
    return float(value) if ok else math.nan


def running_gait_rows(
    params: WalkerParams, rtol: float = RTOL
) -> tuple[list[RunningGaitRow], np.ndarray]:
    """The period-1 running gaits at `params` (unsorted) and the search statistics [step-map
    calls, scan steps that were running steps, scan steps that were mixed]. The search runs on
    the dynamically similar walker of `scaled_problem` (tolerances relative to l0)."""
    similar, length, time = scaled_problem(params)
    par = similar.as_array()
    energy = similar.energy
    found = np.zeros((rk.MAX_GAITS, rk.N_COLS))
    stats = np.zeros(3)
    n = rk.search_running(par, energy, N_SCAN, rtol, SEED_RTOL, RESIDUAL_TOLERANCE, found, stats)
    return rows_of(par, energy, length, time, found, n, rtol), stats


def rows_of(par, energy, length, time, found, n, rtol: float = RTOL) -> list[RunningGaitRow]:
    """`RunningGaitRow`s (in the walker's own units, scales `length` and `time`) of the first n
    fixed-point rows of `found` of the similar walker (par, energy); a gait whose multiplier is
    not defined (on the edge of the running region) is left out."""
    speed = length / time
    rows = []
    for i in range(n):
        y = found[i, rk.COL_Y]
        ok, lam, _ = rk.multiplier(par, energy, y, MULTIPLIER_STEP, rtol)
        if not ok:  # next to the edge of the running region: try a smaller step
            ok, lam, _ = rk.multiplier(par, energy, y, 0.1 * MULTIPLIER_STEP, rtol)
        if not ok:
            continue  # on the edge of the running region: its stability is not defined
        takeoff = rk.running_step(par, energy, y, rtol, rtol)[9]
        rows.append(
            RunningGaitRow(
                y=float(y * length),
                dx=float(found[i, rk.COL_DX] * speed),
                step_duration=float(found[i, rk.COL_DURATION] * time),
                step_length=float(found[i, rk.COL_LENGTH] * length),
                stance_time=float(found[i, rk.COL_STANCE] * time),
                flight_time=float(found[i, rk.COL_FLIGHT] * time),
                residual=float(found[i, rk.COL_RESIDUAL] * length),
                multiplier=float(lam),
                takeoff_angle=float(math.degrees(takeoff)),
            )  # fmt: skip
        )
    return rows
