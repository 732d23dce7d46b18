"""Gait branches: pseudo-arclength continuation of periodic gaits and their bifurcations
(`continue_gait`, `switch_branch`, `GaitBranch`, `Bifurcation`, `BranchEnd`).

A period-k gait is a zero of F(s, p) = P^k(s; p) - s, where P is a `StepMap` (the walking VLO
map by default) and p one of the parameters touchdown_angle, stiffness or energy. The branch of
zeros through a gait is followed by pseudo-arclength continuation in scaled coordinates
z = (s / state scales, p / parameter scale): predictor along the tangent, Newton corrector on
[F(z) = 0, t . (z - z_pred) = 0], adaptive step (grows on fast convergence, halves on failure,
on a turn of the tangent or on a fast change of the multipliers), so it passes through folds.

Along the branch the monodromy matrix M = D_s P^k (Richardson-extrapolated central differences)
gives the multipliers, and three test functions:
- det(M - I): a real multiplier through +1. A fold when dp/ds also changes sign (the branch
  turns back), otherwise a branch point: "symmetry_breaking" on a branch of symmetric gaits
  (where an asymmetric branch leaves it), "branch_point" elsewhere;
- det(M + I): a real multiplier through -1, "period_doubling";
- prod_{i<j} (lambda_i lambda_j - 1): a complex pair through |lambda| = 1, "neimark_sacker".
Each sign change is located by Illinois root finding along the arc until the bracket is below
1e-11 in scaled arclength (about 1e-10 in the parameter's units), and kept only if it satisfies
the definition there (`verified`: a multiplier within 1e-6 of +1 or -1, or a complex pair within
1e-6 of |lambda| = 1; a sign change through a pole of the multipliers, at a non-smooth point of
the map, is dropped; one within 1e-2 is listed in `GaitBranch.unresolved`). The located point
is inserted in the branch. A branch ends at the requested bounds, at the parameter's allowed
range, or where the gait stops being a step of the map (the step flies, misses its touchdown,
falls...; the end is then located by bisection to the same precision and its `outcome` says
why), or where it becomes singular (see `BranchEnd`).

`switch_branch` starts the period-2k branch at a period doubling and the new branch at a
symmetry-breaking or branch point (the second direction of the two-dimensional null space of
DF there, orthogonal to the old branch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _display
from .params import WalkerParams
from .step_maps import STEP_MAPS, WALKING_VLO, MapStep, StepMap, iterate, step_map_of

PARAMETERS = ("touchdown_angle", "stiffness", "energy")
UNITS = {"touchdown_angle": "deg", "stiffness": "N/m", "energy": "J"}
KINDS = ("fold", "period_doubling", "neimark_sacker", "symmetry_breaking", "branch_point")
END_REASONS = (
    "stop", "max_points", "parameter_range", "not_a_step", "not_converging", "singular",
)  # fmt: skip
SINGULAR_POINTS = 30  # this many points in a row at the minimum step: the branch is "singular"

RESIDUAL_TOLERANCE = 1e-11  # |F| (scaled) at an accepted point
NOISE_RESIDUAL = 1e-10  # accepted when Newton stalls below this
JACOBIAN_STEP = 1e-4  # scaled; Richardson with h and h/2 (as `gaits.floquet_jacobian`)
FALLBACK_STEP = 1e-6  # plain central differences when a state 1e-4 away is not a step
PARAMETER_STEP = 1e-5  # scaled step of dF/dp
NEWTON_STEP = 1e-7  # forward differences of the corrector's Jacobian
LOCATE_TOLERANCE = 1e-11  # scaled arclength bracket of a located bifurcation or end
VERIFY_TOLERANCE = 1e-6  # a located bifurcation's multiplier is this close to its definition
UNRESOLVED_TOLERANCE = 1e-2  # ... else, if this close, it is listed in `GaitBranch.unresolved`
SYMMETRIC_TOLERANCE = 1e-8  # |dy| (scaled) below which a walking gait is symmetric
MAX_POINTS = 5000
MAX_CORRECTOR = 12


def parameter_scale(params: WalkerParams, parameter: str) -> float:
    """The unit of the parameter in the scaled coordinates: 10 deg, 10 m g / l0, 0.1 m g l0."""
    if parameter == "touchdown_angle":
        return 10.0
    weight = params.mass * params.gravity
    if parameter == "stiffness":
        return 10.0 * weight / params.rest_length
    return 0.1 * weight * params.rest_length


def _check_parameter(parameter: str) -> str:
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter = {parameter!r} is not known: use one of {PARAMETERS}")
    return parameter


@dataclass(frozen=True, slots=True)
class Bifurcation:
    """A bifurcation on a branch: kind (one of KINDS), parameter_value (in the parameter's
    unit), state (section state there), multipliers there (largest modulus first), index (its
    position in the branch's arrays), test_value (the test function there, ~0). smooth: False
    when the multipliers there depend on the difference step by more than 1e-6 (Richardson at
    1e-4 and at 5e-5 disagree, or a state 1e-4 away is not a step of the map and central
    differences at 1e-6 were used): next to a grazing contact or a branch end the map is barely
    smooth, and such a point is located by the test function of those multipliers, not to 1e-6
    of the exact derivative."""

    kind: str
    parameter_value: float
    state: tuple[float, ...]
    multipliers: tuple[complex, ...]
    index: int
    test_value: float
    smooth: bool = True

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "smooth": self.smooth,
            "parameter_value": self.parameter_value,
            "state": list(self.state),
            "multipliers": [{"re": m.real, "im": m.imag} for m in self.multipliers],
            "index": self.index,
        }


@dataclass(frozen=True, slots=True)
class BranchEnd:
    """Where a branch stops: reason (one of END_REASONS: "stop" = the requested bound,
    "max_points", "parameter_range" = the parameter's allowed range, "not_a_step" = the gait
    stops being a step of the map, "not_converging" = Newton fails with every state a step,
    "singular" = the multipliers or the tangent change faster than the minimum step resolves,
    typically where they diverge at a grazing contact: the map is not smooth beyond),
    outcome (the step map's outcome just beyond a "not_a_step" end: "running" = a flight phase,
    "no_section" = missing or extra touchdown, "fell", ...; "" otherwise), and the last point."""

    reason: str
    outcome: str
    parameter_value: float
    state: tuple[float, ...]

    def to_dict(self) -> dict:
        return {
            "reason": self.reason,
            "outcome": self.outcome,
            "parameter_value": self.parameter_value,
            "state": list(self.state),
        }


@dataclass(frozen=True, slots=True)
class GaitBranch:
    """A branch of period-`period` gaits of `step_map` along `parameter`, the other parameters
    those of `base_params`.

    Arrays (length N, in order along the branch): parameter_values (unit `unit`), states
    (N, dimension; `state_names`), multipliers (N, dimension, complex, largest modulus first),
    spectral_radius, stable (spectral radius < 1), step_duration (mean over the period, s),
    speed (mean horizontal speed over the period, m/s). bifurcations: located and inserted
    points (see `Bifurcation.index`); ends: (start end, finish end). unresolved: sign changes
    of a test function whose located point is within 1e-2 but not 1e-6 of the definition
    (typically a branch point approached along the crossing branch, where the corrector is
    singular; the branch it crosses names it), listed for information, not inserted.
    """

    parameter: str
    unit: str
    period: int
    step_map: str
    state_names: tuple[str, ...]
    base_params: WalkerParams
    parameter_values: np.ndarray
    states: np.ndarray
    multipliers: np.ndarray
    spectral_radius: np.ndarray
    stable: np.ndarray
    step_duration: np.ndarray
    speed: np.ndarray
    bifurcations: tuple[Bifurcation, ...]
    ends: tuple[BranchEnd, BranchEnd]
    unresolved: tuple[Bifurcation, ...] = ()

    def __len__(self) -> int:
        return len(self.parameter_values)

    def params_at(self, index: int) -> WalkerParams:
        return self.base_params.replace(**{self.parameter: float(self.parameter_values[index])})

    def stable_intervals(self) -> list[tuple[float, float]]:
        """(low, high) parameter values of each run of stable points along the branch; a run
        next to a located bifurcation (where the spectral radius is 1) extends to it."""
        at = {b.index for b in self.bifurcations}
        out = []
        stable = self.stable.tolist()
        i = 0
        while i < len(stable):
            if not stable[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(stable) and stable[j + 1]:
                j += 1
            lo = i - 1 if i - 1 in at else i
            hi = j + 1 if j + 1 in at else j
            ends = (float(self.parameter_values[lo]), float(self.parameter_values[hi]))
            out.append((min(ends), max(ends)))
            i = j + 1
        return out

    def __repr__(self) -> str:  # Jupyter: walker_core._display
        return _display.text_branch(self)

    def _repr_html_(self) -> str:
        return _display.html_branch(self)

    def to_dict(self) -> dict:
        def clean(values) -> list:
            return [None if not math.isfinite(v) else v for v in values]

        return {
            "parameter": self.parameter,
            "unit": self.unit,
            "period": self.period,
            "step_map": self.step_map,
            "state_names": list(self.state_names),
            "parameter_values": clean(self.parameter_values.tolist()),
            "states": [clean(row) for row in self.states.tolist()],
            "multipliers": [
                [{"re": m.real, "im": m.imag} for m in row] for row in self.multipliers.tolist()
            ],
            "spectral_radius": clean(self.spectral_radius.tolist()),
            "stable": self.stable.tolist(),
            "step_duration": clean(self.step_duration.tolist()),
            "speed": clean(self.speed.tolist()),
            "bifurcations": [b.to_dict() for b in self.bifurcations],
            "ends": [e.to_dict() for e in self.ends],
            "unresolved": [b.to_dict() for b in self.unresolved],
        }


# ----- the problem F(z) = 0 in scaled coordinates ------------------------------------------------


def multipliers_of(monodromy: np.ndarray) -> tuple[complex, ...]:
    """Eigenvalues of a square matrix, largest modulus first (conjugates: positive imag first)."""
    ev = np.linalg.eigvals(monodromy)
    return tuple(sorted((complex(e) for e in ev), key=lambda e: (-abs(e), -e.imag)))


def test_functions(monodromy: np.ndarray) -> tuple[float, float, float]:
    """(det(M - I), det(M + I), prod_{i<j}(l_i l_j - 1)) of a monodromy matrix M."""
    n = monodromy.shape[0]
    eye = np.eye(n)
    lam = np.linalg.eigvals(monodromy)
    ns = 1.0 + 0j
    for i in range(n):
        for j in range(i + 1, n):
            ns *= lam[i] * lam[j] - 1.0
    return (float(np.linalg.det(monodromy - eye)), float(np.linalg.det(monodromy + eye)),
            float(ns.real))  # fmt: skip


@dataclass
class _Point:
    z: np.ndarray
    jac: np.ndarray  # dF/dz, (n, n + 1), scaled
    tangent: np.ndarray
    steps: list[MapStep]
    smooth: bool = True  # the Jacobian's Richardson steps (1e-4) were all steps of the map

    @property
    def monodromy(self) -> np.ndarray:
        n = self.jac.shape[0]
        return self.jac[:, :n] + np.eye(n)


class _Problem:
    def __init__(self, step_map: StepMap, params: WalkerParams, parameter: str, period: int):
        self.map = step_map
        self.base = params
        self.parameter = parameter
        self.period = period
        self.n = step_map.dimension
        self.s_scale = np.asarray(step_map.scales(params), dtype=float)
        self.p_scale = parameter_scale(params, parameter)

    def z_of(self, state, p: float) -> np.ndarray:
        return np.append(np.asarray(state, dtype=float) / self.s_scale, p / self.p_scale)

    def state(self, z: np.ndarray) -> np.ndarray:
        return z[: self.n] * self.s_scale

    def value(self, z: np.ndarray) -> float:
        return float(z[self.n] * self.p_scale)

    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray | None, str, list[MapStep]]:
        """(F(z) scaled, "ok", steps) or (None, why not, steps)."""
        try:
            params = self.base.replace(**{self.parameter: self.value(z)})
        except ValueError:
            return None, "parameter_range", []
        s = self.state(z)
        steps = iterate(self.map, params, s, self.period)
        if not steps[-1].ok:
            return None, steps[-1].outcome, steps
        return (np.asarray(steps[-1].state) - s) / self.s_scale, "ok", steps

    def _column(self, z, col, h, f0=None):
        e = np.zeros(self.n + 1)
        e[col] = h
        fp, op, _ = self.evaluate(z + e)
        if fp is None:
            return None, op
        if f0 is not None:
            return (fp - f0) / h, "ok"
        fm, om, _ = self.evaluate(z - e)
        if fm is None:
            return None, om
        return (fp - fm) / (2.0 * h), "ok"

    def jacobian(self, z: np.ndarray) -> tuple[np.ndarray | None, str]:
        """dF/dz and "ok" (Richardson at 1e-4), "fallback" (central at 1e-6) or why not."""
        jac, why = self._jacobian(z)
        return jac, why

    def _jacobian(self, z: np.ndarray) -> tuple[np.ndarray | None, str]:
        """dF/dz (n, n + 1): state columns by Richardson-extrapolated central differences at
        h = 1e-4 and 5e-5 (plain central at 1e-6 if a state 1e-4 away is not a step), the
        parameter column the same way at 1e-5."""
        jac = np.empty((self.n, self.n + 1))
        how = "ok"
        for col in range(self.n + 1):
            h = JACOBIAN_STEP if col < self.n else PARAMETER_STEP
            a, why = self._column(z, col, h)
            b, why_b = self._column(z, col, 0.5 * h) if a is not None else (None, why)
            if a is not None and b is not None:
                jac[:, col] = (4.0 * b - a) / 3.0
                continue
            c, why_c = self._column(z, col, FALLBACK_STEP if col < self.n else PARAMETER_STEP)
            if c is None:
                return None, why_c
            jac[:, col] = c
            how = "fallback"
        return jac, how

    def multipliers_agree(self, pt: _Point, step: float = 0.5 * JACOBIAN_STEP) -> bool:
        """True if the multipliers from Richardson differences at `step` (and step / 2) agree
        with pt's within VERIFY_TOLERANCE (relative to max(1, |lambda|))."""
        m0 = multipliers_of(pt.monodromy)
        mono = np.empty((self.n, self.n))
        for col in range(self.n):
            a, _ = self._column(pt.z, col, step)
            b, _ = self._column(pt.z, col, 0.5 * step) if a is not None else (None, "")
            if a is None or b is None:
                return False
            mono[:, col] = (4.0 * b - a) / 3.0
        m1 = multipliers_of(mono + np.eye(self.n))
        return all(
            abs(x - y) < VERIFY_TOLERANCE * max(1.0, abs(x)) for x, y in zip(m0, m1, strict=True)
        )

    def newton_jacobian(self, z: np.ndarray, f0: np.ndarray) -> np.ndarray | None:
        jac = np.empty((self.n, self.n + 1))
        for col in range(self.n + 1):
            c, _ = self._column(z, col, NEWTON_STEP, f0)
            if c is None:
                c, _ = self._column(z, col, -NEWTON_STEP, f0)
                if c is None:
                    return None
            jac[:, col] = c
        return jac

    def correct(
        self, z0: np.ndarray, row: np.ndarray, target: float, jac: np.ndarray | None
    ) -> tuple[np.ndarray | None, str, int, list[MapStep]]:
        """Newton on [F(z) = 0, row . z = target] from z0: `jac` (or forward differences when
        None or when the residual stalls) updated by Broyden's rule after every step. Returns
        (z, "ok", iterations, steps) or (None, why not, iterations, steps)."""
        z = z0.copy()
        jac = None if jac is None else jac.copy()
        last = math.inf
        f_prev = dz = None
        for it in range(MAX_CORRECTOR):
            f, why, steps = self.evaluate(z)
            if f is None:
                return None, why, it, steps
            g = float(row @ z - target)
            res = float(np.linalg.norm(f))
            if res < RESIDUAL_TOLERANCE and abs(g) < 1e-12:
                return z, "ok", it, steps
            if dz is not None and res < NOISE_RESIDUAL and np.linalg.norm(dz) < 1e-13:
                return z, "ok", it, steps  # at the noise floor of the integration
            if jac is None or res > 0.5 * last:
                jac = self.newton_jacobian(z, f)
                if jac is None:
                    return None, "not_converging", it, steps
            elif f_prev is not None:
                jac += np.outer(f - f_prev - jac @ dz, dz) / float(dz @ dz)
            last = res
            try:
                dz = np.linalg.solve(np.vstack([jac, row]), -np.append(f, g))
            except np.linalg.LinAlgError:
                return None, "not_converging", it, steps
            if not np.all(np.isfinite(dz)) or np.linalg.norm(dz) > 0.2:
                return None, "not_converging", it, steps
            f_prev = f
            z = z + dz
        f, why, steps = self.evaluate(z)
        if f is not None and np.linalg.norm(f) < NOISE_RESIDUAL:
            return z, "ok", MAX_CORRECTOR, steps
        return None, "not_converging", MAX_CORRECTOR, steps

    def point(self, z: np.ndarray, steps, previous_tangent: np.ndarray | None):
        """The branch point at z with its Jacobian and tangent (None, why if no Jacobian)."""
        jac, why = self.jacobian(z)
        if jac is None:
            return None, why
        smooth = why == "ok"
        if previous_tangent is None:
            t = np.linalg.svd(jac)[2][-1]
        else:
            try:
                t = np.linalg.solve(
                    np.vstack([jac, previous_tangent]), np.append(np.zeros(self.n), 1.0)
                )
            except np.linalg.LinAlgError:
                t = np.linalg.svd(jac)[2][-1]
            if t @ previous_tangent < 0:
                t = -t
        return _Point(z, jac, t / np.linalg.norm(t), steps, smooth), "ok"


# ----- following the branch ----------------------------------------------------------------------


@dataclass
class _Run:
    points: list[_Point]
    bifurcations: list[tuple[str, _Point, float, int]]  # kind, point, test value, index
    end: tuple[str, str, _Point]


def _kind_of_sign_changes(prob: _Problem, a: _Point, b: _Point) -> list[tuple[str, int]]:
    ta, tb = test_functions(a.monodromy), test_functions(b.monodromy)
    kinds = []
    if ta[0] * tb[0] < 0:
        if a.tangent[prob.n] * b.tangent[prob.n] < 0:
            kinds.append(("fold", 0))
        else:
            sym = prob.map.name == WALKING_VLO.name and all(
                abs(p.z[1]) < SYMMETRIC_TOLERANCE for p in (a, b)
            )
            kinds.append(("symmetry_breaking" if sym else "branch_point", 0))
    if ta[1] * tb[1] < 0:
        kinds.append(("period_doubling", 1))
    if ta[2] * tb[2] < 0:
        complex_pair = any(abs(m.imag) > 1e-9 for p in (a, b) for m in multipliers_of(p.monodromy))
        if complex_pair:
            kinds.append(("neimark_sacker", 2))
    return kinds


def _along(prob: _Problem, a: _Point, sigma: float):
    """The corrected point at scaled arclength sigma from a along a's tangent."""
    row = a.tangent
    target = float(row @ a.z) + sigma
    z, why, _, steps = prob.correct(a.z + sigma * row, row, target, a.jac)
    if z is None:  # near a branch point: Newton with a fresh Jacobian at every iteration
        z, why, _, steps = _correct_full(prob, a.z + sigma * row, row, target)
    if z is None:
        return None, why
    return prob.point(z, steps, a.tangent)


def _locate(prob: _Problem, a: _Point, b: _Point, which: int) -> tuple[_Point, float]:
    """Illinois root finding of test function `which` on the arc from a to b: the point with
    the smallest |test function| found."""
    lo, hi = 0.0, float(a.tangent @ (b.z - a.z))
    f_lo = test_functions(a.monodromy)[which]
    f_hi = test_functions(b.monodromy)[which]
    best = (a, f_lo) if abs(f_lo) < abs(f_hi) else (b, f_hi)
    side = 0
    for _ in range(80):
        if hi - lo < LOCATE_TOLERANCE:
            break
        mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        pt, _ = _along(prob, a, mid)
        if pt is None and mid != 0.5 * (lo + hi):
            mid = 0.5 * (lo + hi)
            pt, _ = _along(prob, a, mid)
        if pt is None:
            break  # e.g. at a branch point the corrector is singular: keep the best so far
        f = test_functions(pt.monodromy)[which]
        if abs(f) < abs(best[1]):
            best = (pt, f)
        if f == 0.0:
            break
        if (f > 0) == (f_lo > 0):
            lo, f_lo = mid, f
            if side == 1:
                f_hi *= 0.5
            side = 1
        else:
            hi, f_hi = mid, f
            if side == -1:
                f_lo *= 0.5
            side = -1
    return best


def verified(kind: str, multipliers, tolerance: float = VERIFY_TOLERANCE) -> bool:
    """True if `multipliers` satisfy the definition of `kind` within `tolerance`: a real
    multiplier at +1 (fold, branch points), at -1 (period doubling), a complex pair on the unit
    circle (Neimark-Sacker)."""
    real = [m.real for m in multipliers if abs(m.imag) <= 1e-9]
    if kind in ("fold", "symmetry_breaking", "branch_point"):
        return any(abs(m - 1.0) < tolerance for m in real)
    if kind == "period_doubling":
        return any(abs(m + 1.0) < tolerance for m in real)
    return any(abs(m.imag) > 1e-9 and abs(abs(m) - 1.0) < tolerance for m in multipliers)


def _locate_end(prob: _Problem, a: _Point, sigma_fail: float) -> tuple[_Point, str]:
    """Bisection between a (a step) and sigma_fail (not) along a's tangent."""
    lo, hi = 0.0, sigma_fail
    best = a
    why = "not_converging"
    while hi - lo > LOCATE_TOLERANCE:
        mid = 0.5 * (lo + hi)
        pt, w = _along(prob, a, mid)
        if pt is None:
            hi, why = mid, w
        else:
            lo, best = mid, pt
    # the outcome just beyond: the step from the predicted state past the end
    f, w, _ = prob.evaluate(a.z + hi * a.tangent)
    if f is None:
        why = w
    return best, why


def _run(
    prob: _Problem, start: _Point, bounds: tuple[float, float], ds0: float, ds_min: float,
    ds_max: float, max_points: int,
) -> _Run:  # fmt: skip
    n = prob.n
    lo_b, hi_b = bounds[0] / prob.p_scale, bounds[1] / prob.p_scale
    points = [start]
    bifs: list[tuple[str, _Point, float, int]] = []
    ds = ds0
    a = start
    at_min = 0
    while True:
        if len(points) >= max_points:
            return _Run(points, bifs, ("max_points", "", a))
        if at_min >= SINGULAR_POINTS:
            return _Run(points, bifs, ("singular", "", a))
        pred = a.z + ds * a.tangent
        landing = None
        if pred[n] > hi_b or pred[n] < lo_b:
            landing = hi_b if pred[n] > hi_b else lo_b
        if landing is not None:
            e_p = np.zeros(n + 1)
            e_p[n] = 1.0
            frac = (landing - a.z[n]) / (pred[n] - a.z[n])
            z, why, it, steps = prob.correct(a.z + frac * ds * a.tangent, e_p, landing, a.jac)
        else:
            z, why, it, steps = prob.correct(pred, a.tangent, float(a.tangent @ pred), a.jac)
        b = None
        if z is not None:
            b, why = prob.point(z, steps, a.tangent)
        if b is not None and landing is None and ds > ds_min:
            turn = float(a.tangent @ b.tangent)
            change = max(
                abs(x - y) / max(1.0, abs(x))
                for x, y in zip(
                    multipliers_of(a.monodromy), multipliers_of(b.monodromy), strict=True
                )  # fmt: skip
            )
            if turn < math.cos(math.radians(10.0)) or change > 0.1:
                ds = max(0.5 * ds, ds_min)
                continue
        if b is None:
            if landing is None and why == "parameter_range":
                landing = lo_b if pred[n] < a.z[n] else hi_b
            if ds > ds_min:
                ds = max(0.5 * ds, ds_min)
                continue
            end, why = _locate_end(prob, a, ds)
            if end is not a:
                points.append(end)
            reason = "parameter_range" if why == "parameter_range" else (
                "not_converging" if why == "not_converging" else "not_a_step"
            )  # fmt: skip
            return _Run(points, bifs, (reason, "" if reason != "not_a_step" else why, end))
        for kind, which in _kind_of_sign_changes(prob, a, b):
            pt, value = _locate(prob, a, b, which)
            pt.smooth = pt.smooth and prob.multipliers_agree(pt)
            m = multipliers_of(pt.monodromy)
            if verified(kind, m):
                bifs.append((kind, pt, value, len(points)))
            elif verified(kind, m, UNRESOLVED_TOLERANCE):
                bifs.append(("unresolved_" + kind, pt, value, len(points)))
        points.append(b)
        a = b
        at_min = at_min + 1 if ds <= ds_min else 0
        if landing is not None:
            return _Run(points, bifs, ("stop", "", b))
        if it <= 3:
            ds = min(1.5 * ds, ds_max)
        elif it >= 7:
            ds = max(0.6 * ds, ds_min)


def _assemble(prob: _Problem, runs: list[_Run]) -> GaitBranch:
    """One branch from a backward run (reversed) and a forward run (both from the same start),
    with the located bifurcation points inserted in order."""
    entries: list[tuple[_Point, tuple[str, float] | None]] = []
    for k, run in enumerate(runs):
        extra: dict[int, list] = {}
        for kind, pt, value, idx in run.bifurcations:
            extra.setdefault(idx, []).append((kind, pt, value))
        seq: list[tuple[_Point, tuple[str, float] | None]] = []
        for i, pt in enumerate(run.points):
            if i in extra:
                # bifurcations between points i-1 and i, in arclength order from i-1
                prev = run.points[i - 1]
                items = sorted(extra[i], key=lambda e: float(prev.tangent @ (e[1].z - prev.z)))
                seq.extend((p, (kind, value)) for kind, p, value in items)
            seq.append((pt, None))
        if k == 0 and len(runs) == 2:
            seq = seq[::-1][:-1]  # reversed, without the shared start
        entries.extend(seq)
    ends = (runs[0].end, runs[-1].end)
    return _branch_from(prob, entries, ends)


def _branch_from(prob, entries, ends) -> GaitBranch:
    n = prob.n
    values, states, mults, radius, duration, speed = [], [], [], [], [], []
    bifs = []
    unresolved = []
    entries_kept = []
    for pt, bif in entries:
        if bif is not None and bif[0].startswith("unresolved_"):
            m = multipliers_of(pt.monodromy)
            unresolved.append(
                Bifurcation(
                    kind=bif[0].removeprefix("unresolved_"),
                    parameter_value=prob.value(pt.z),
                    state=tuple(prob.state(pt.z).tolist()),
                    multipliers=m,
                    index=-1,
                    test_value=bif[1],
                )  # fmt: skip
            )
        else:
            entries_kept.append((pt, bif))
    for i, (pt, bif) in enumerate(entries_kept):
        m = multipliers_of(pt.monodromy)
        values.append(prob.value(pt.z))
        states.append(prob.state(pt.z))
        mults.append(m)
        radius.append(max(abs(x) for x in m))
        total_t = sum(s.duration for s in pt.steps)
        total_l = sum(s.length for s in pt.steps)
        duration.append(total_t / len(pt.steps) if pt.steps else math.nan)
        speed.append(total_l / total_t if pt.steps and total_t > 0 else math.nan)
        if bif is not None:
            bifs.append(
                Bifurcation(
                    kind=bif[0],
                    parameter_value=values[-1],
                    state=tuple(states[-1].tolist()),
                    multipliers=m,
                    index=i,
                    test_value=bif[1],
                    smooth=pt.smooth,
                )  # fmt: skip
            )
    branch_ends = tuple(
        BranchEnd(
            reason=r,
            outcome=o,
            parameter_value=prob.value(p.z),
            state=tuple(prob.state(p.z).tolist()),
        )  # fmt: skip
        for r, o, p in ends
    )
    arrays = {
        "parameter_values": np.array(values),
        "states": np.array(states).reshape(-1, n),
        "multipliers": np.array(mults, dtype=complex).reshape(-1, n),
        "spectral_radius": np.array(radius),
        "step_duration": np.array(duration),
        "speed": np.array(speed),
    }
    arrays["stable"] = arrays["spectral_radius"] < 1.0
    for a in arrays.values():
        a.setflags(write=False)
    return GaitBranch(
        parameter=prob.parameter, unit=UNITS[prob.parameter], period=prob.period,
        step_map=prob.map.name, state_names=prob.map.state_names, base_params=prob.base,
        bifurcations=tuple(bifs), ends=branch_ends, unresolved=tuple(unresolved), **arrays,
    )  # fmt: skip


# ----- public entry points -----------------------------------------------------------------------


DEFAULT_BOUNDS = {"touchdown_angle": (1.0, 89.0)}


def _bounds(params: WalkerParams, parameter: str, stop) -> tuple[float, float]:
    if stop is None:
        if parameter in DEFAULT_BOUNDS:
            return DEFAULT_BOUNDS[parameter]
        v = getattr(params, parameter)
        return (0.2 * v, 5.0 * v) if v > 0 else (5.0 * v, 0.2 * v)
    try:
        lo, hi = (float(x) for x in stop)
    except (TypeError, ValueError):
        raise ValueError(f"stop must be (low, high) values of {parameter}, got {stop!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"stop = {stop!r}: need finite low < high")
    value = getattr(params, parameter)
    if not lo <= value <= hi:
        raise ValueError(
            f"stop = ({lo:g}, {hi:g}) {UNITS[parameter]} must contain the start's "
            f"{parameter} = {value:g} {UNITS[parameter]}"
        )
    return lo, hi


def _start_state(gait: Any, step_map: StepMap) -> np.ndarray:
    if hasattr(gait, "y") and hasattr(gait, "dy"):
        if step_map is not step_map_of(gait):
            raise ValueError(f"gait: a {gait.kind} gait is not a fixed point of {step_map.name}")
        if step_map.name == WALKING_VLO.name:
            return np.array([gait.y, gait.dy], dtype=float)
        return np.array([gait.y], dtype=float)
    try:
        s = np.array(gait, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"gait must be a PeriodicGait or a state {step_map.state_names}") from None
    if s.size != step_map.dimension or not np.all(np.isfinite(s)):
        raise ValueError(f"gait: need a finite state {step_map.state_names}, got {gait!r}")
    return s


def continue_gait(
    params: WalkerParams,
    gait: Any,
    parameter: str = "touchdown_angle",
    stop: tuple[float, float] | None = None,
    *,
    direction: str = "both",
    period: int | None = None,
    step_map: StepMap | None = None,
    initial_step: float = 0.01,
    max_step: float = 0.05,
    min_step: float = 1e-6,
    max_points: int = MAX_POINTS,
) -> GaitBranch:
    """Follow the branch of the gait `gait` (a `PeriodicGait`, or its section state) at `params`
    while `parameter` varies within `stop` = (low, high) (default: 1-89 deg for the angle,
    0.2x-5x the value otherwise).

    direction: "both", "up" (increasing parameter first) or "down". period: of the gait
    (default: `gait.period`, else 1). step_map: default by the gait's kind, `WALKING_VLO` or
    `RUNNING_APEX` (a state tuple: walking). Steps are in scaled arclength (see the module
    docstring).
    """
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    parameter = _check_parameter(parameter)
    if direction not in ("both", "up", "down"):
        raise ValueError(f"direction = {direction!r}: use 'both', 'up' or 'down'")
    if period is None:
        period = int(getattr(gait, "period", 1))
    if isinstance(period, bool) or not isinstance(period, int) or not 1 <= period <= 16:
        raise ValueError(f"period = {period!r} is out of range: need an integer 1..16")
    if not 0 < min_step <= initial_step <= max_step <= 1.0:
        raise ValueError("need 0 < min_step <= initial_step <= max_step <= 1")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ValueError("max_points must be an integer >= 2")
    bounds = _bounds(params, parameter, stop)
    if step_map is None:
        step_map = step_map_of(gait)
    prob = _Problem(step_map, params, parameter, period)
    z0 = prob.z_of(_start_state(gait, step_map), getattr(params, parameter))
    e_p = np.zeros(prob.n + 1)
    e_p[prob.n] = 1.0
    z, why, _, steps = prob.correct(z0, e_p, float(z0[prob.n]), None)
    if z is None:
        raise ValueError(f"gait: no period-{period} fixed point near the given state ({why})")
    start, why = prob.point(z, steps, None)
    if start is None:
        raise ValueError(f"gait: the multipliers cannot be computed there ({why})")
    return _follow(prob, start, bounds, direction, initial_step, min_step, max_step, max_points)


def _follow(prob, start, bounds, direction, ds0, ds_min, ds_max, max_points) -> GaitBranch:
    n = prob.n
    up = start.tangent if start.tangent[n] >= 0 else -start.tangent
    runs = []
    if direction in ("both", "down"):
        back = _Point(start.z, start.jac, -up, start.steps, start.smooth)
        runs.append(_run(prob, back, bounds, ds0, ds_min, ds_max, max_points))
    if direction in ("both", "up"):
        fwd = _Point(start.z, start.jac, up, start.steps, start.smooth)
        runs.append(_run(prob, fwd, bounds, ds0, ds_min, ds_max, max_points))
    return _assemble(prob, runs)


def switch_branch(
    branch: GaitBranch,
    bifurcation: Bifurcation,
    stop: tuple[float, float] | None = None,
    *,
    offset: float = 1e-4,
    initial_step: float = 0.01,
    max_step: float = 0.05,
    max_points: int = MAX_POINTS,
) -> GaitBranch:
    """The branch born at `bifurcation` of `branch`: the period-2k branch at a
    "period_doubling", the new (for the walker: asymmetric) branch at a "symmetry_breaking" or
    "branch_point". Followed both ways from `offset` (scaled) off the bifurcation point, so a
    period-doubled branch lists both phases of its orbit."""
    if bifurcation.kind not in ("period_doubling", "symmetry_breaking", "branch_point"):
        raise ValueError(
            f"bifurcation kind {bifurcation.kind!r} has no branch to switch to: need "
            "period_doubling, symmetry_breaking or branch_point"
        )
    period = branch.period * (2 if bifurcation.kind == "period_doubling" else 1)
    step_map = STEP_MAPS[branch.step_map]
    prob = _Problem(step_map, branch.base_params, branch.parameter, period)
    old = _Problem(step_map, branch.base_params, branch.parameter, branch.period)
    z_star = prob.z_of(bifurcation.state, bifurcation.parameter_value)
    jac, why = prob.jacobian(z_star)
    if jac is None:
        raise ValueError(f"no Jacobian at the bifurcation ({why})")
    # the old branch's direction there: its neighbouring points
    i = bifurcation.index
    lo, hi = max(i - 1, 0), min(i + 1, len(branch) - 1)
    t_old = old.z_of(branch.states[hi], branch.parameter_values[hi]) - old.z_of(
        branch.states[lo], branch.parameter_values[lo]
    )
    t_old /= np.linalg.norm(t_old)
    null = np.linalg.svd(jac)[2][-2:]  # the two directions of (near) null space
    # the direction of the null space orthogonal to the old branch
    coef = null @ t_old
    t_new = null[0] * coef[1] - null[1] * coef[0]
    t_new /= np.linalg.norm(t_new)
    z, why, _, steps = _correct_full(prob, z_star + offset * t_new, t_new,
                                     float(t_new @ z_star) + offset)  # fmt: skip
    if z is None or np.linalg.norm(z - z_star) > 10 * offset:
        raise ValueError(f"could not start the new branch at {bifurcation.kind} ({why})")
    if period != branch.period:
        f1, _, _ = old.evaluate(z)
        if f1 is None or np.linalg.norm(f1) < 0.01 * offset:
            raise ValueError("the period-doubled start is a period-1 gait")
    start, why = prob.point(z, steps, t_new)
    if start is None:
        raise ValueError(f"no multipliers at the new branch's start ({why})")
    bounds = _bounds(branch.base_params.replace(**{branch.parameter: prob.value(z)}),
                     branch.parameter, stop)  # fmt: skip
    return _follow(prob, start, bounds, "both", initial_step, 1e-6, max_step, max_points)


def _correct_full(prob: _Problem, z0, row, target):
    """Newton with the Jacobian refreshed at every iteration (near a singular point)."""
    z = z0.copy()
    for it in range(MAX_CORRECTOR):
        f, why, steps = prob.evaluate(z)
        if f is None:
            return None, why, it, steps
        g = float(row @ z - target)
        if np.linalg.norm(f) < RESIDUAL_TOLERANCE and abs(g) < 1e-12:
            return z, "ok", it, steps
        jac = prob.newton_jacobian(z, f)
        if jac is None:
            return None, "not_converging", it, steps
        try:
            dz = np.linalg.solve(np.vstack([jac, row]), -np.append(f, g))
        except np.linalg.LinAlgError:
            return None, "not_converging", it, steps
        if np.linalg.norm(dz) > 0.05:
            return None, "not_converging", it, steps
        z = z + dz
    return prob.correct(z, row, target, None)


MAX_DIAGRAM_BRANCHES = 24


def branches_along(
    params: WalkerParams,
    parameter: str,
    stop: tuple[float, float],
    *,
    samples: int = 21,
    period_two: bool = True,
    max_branches: int = MAX_DIAGRAM_BRANCHES,
    max_points: int = 600,
) -> tuple[GaitBranch, ...]:
    """Every walking gait branch met along `parameter` in `stop` = (low, high), the other
    parameters those of `params`: `find_gaits` at `samples` evenly spaced values seeds
    `continue_gait` (a gait already on a branch found is not continued again); with
    `period_two`, the period-2 branch of every period doubling and the branch born at every
    symmetry-breaking point are added (`switch_branch`). At most `max_branches` branches of at
    most `max_points` points each (each direction)."""
    from .gaits import gait_rows  # here: gaits imports nothing from this module

    parameter = _check_parameter(parameter)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 101:
        raise ValueError(f"samples = {samples!r} is out of range: need an integer 1..101")
    lo, hi = (float(v) for v in stop)
    base = params.replace(**{parameter: 0.5 * (lo + hi)})
    lo, hi = _bounds(base, parameter, (lo, hi))
    out: list[GaitBranch] = []
    for value in np.linspace(lo, hi, samples + 2)[1:-1]:
        p = params.replace(**{parameter: float(value)})
        rows, _ = gait_rows(p)
        for g in sorted(rows, key=lambda r: (r.spectral_radius, r.y, r.dy)):
            if len(out) >= max_branches:
                break
            if any(_on_branch(b, float(value), (g.y, g.dy)) for b in out):
                continue
            try:
                b = continue_gait(p, (g.y, g.dy), parameter, (lo, hi), max_points=max_points)
            except ValueError:
                continue
            mid = len(b) // 2
            if not any(_on_branch(o, float(b.parameter_values[mid]), b.states[mid]) for o in out):
                out.append(b)  # (a branch cut short elsewhere may find itself again)
    if period_two:
        for b in list(out):
            for bif in b.bifurcations:
                if len(out) >= max_branches:
                    break
                if bif.kind not in ("period_doubling", "symmetry_breaking"):
                    continue
                if bif.kind == "symmetry_breaking" and any(
                    _on_branch(o, bif.parameter_value, bif.state, exclude=b) for o in out
                ):
                    continue  # the asymmetric branch is already there
                try:
                    out.append(switch_branch(b, bif, (lo, hi), max_points=max_points))
                except ValueError:
                    continue
    return tuple(out)


def _on_branch(branch: GaitBranch, value: float, state, exclude=None, tol: float = 1e-4) -> bool:
    """True if `branch` passes through `state` at parameter `value` (linear interpolation
    between its points), period-1 branches only."""
    if branch is exclude or branch.period != 1:
        return False
    v = branch.parameter_values
    s = np.asarray(state, dtype=float)
    for i in range(len(v) - 1):
        a, b = v[i], v[i + 1]
        if (a - value) * (b - value) > 0:
            continue
        w = 0.0 if a == b else (value - a) / (b - a)
        p = (1 - w) * branch.states[i] + w * branch.states[i + 1]
        if np.linalg.norm(p - s) < max(
            tol, 0.02 * np.linalg.norm(branch.states[i + 1] - branch.states[i])
        ):
            return True
    return False
