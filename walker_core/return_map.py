"""The step-to-step return map of the walker on a Poincare section (`return_map`, `StepResult`).

Sections (both in single support):
- "vlo": vertical leg orientation, the mass passes over the stance foot (x = foot). At fixed
  energy the section state is (y, dy); dx > 0 follows from E.
- "apex": the top of the arc in single support (dy crosses 0 going down). The section state is
  (x - foot, y); dx follows from E.
One step starts on the section with leg 1 in stance and ends at the first crossing of the same
section with the other leg in stance. A fall or a flight phase is a result (`outcome`), not an
exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _engine as eng
from . import _gait_kernels as gk
from .limits import MAX_TOLERANCE, MIN_TOLERANCE
from .params import WalkerParams, check_finite, check_range

SECTIONS = {"vlo": eng.SECTION_VLO, "apex": eng.SECTION_APEX}
#: every value of `StepResult.outcome`
OUTCOMES = gk.OUTCOMES[:-1]
DEFAULT_RTOL = 1e-12


@dataclass(frozen=True, slots=True)
class StepResult:
    """One step of the return map.

    y, dy, dx: state of the mass at the next crossing (m, m/s, m/s), NaN unless the section was
    reached (a "running" step that reached it has them too); x_rel: x - stance foot there (0 on
    the VLO section), m.
    duration: time of the step, s. length: distance between the two stance feet, m.
    outcome: "ok" (a walking step: one touchdown, double support, no flight), "running" (the
    step had a flight phase), "fell", "reversed", "no_section" (the section was not reached with
    the other leg within 10 s), "event_limit", "integration_failed".
    touchdowns: touchdowns during the step. flight_time, double_support_time: s.
    """

    y: float
    dy: float
    dx: float
    duration: float
    length: float
    outcome: str
    touchdowns: int
    x_rel: float = 0.0
    flight_time: float = 0.0
    double_support_time: float = 0.0

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"

    def to_dict(self) -> dict:
        return {
            name: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for name in self.__slots__
            for v in (getattr(self, name),)
        }


def check_section_state(
    params: WalkerParams, y: float, dy: float, x_rel: float = 0.0
) -> tuple[float, float, float]:
    """Validated (y, dy, x_rel) of a single-support state on leg 1; ValueError naming the field."""
    y = check_finite("y", y)
    dy = check_finite("dy", dy)
    x_rel = check_finite("x_rel", x_rel)
    l0 = params.rest_length
    if y <= 0.0:
        raise ValueError(f"y = {y:g} m is out of range: need y > 0")
    length = math.hypot(x_rel, y)
    if length >= l0:
        raise ValueError(
            f"y = {y:g} m is out of range: the stance leg would be {length:.6g} m long; need "
            f"sqrt(x_rel^2 + y^2) < rest_length = {l0:g} m"
        )
    v2 = gk.speed_squared(params.as_array(), params.energy, x_rel, y, dy)
    if not v2 > 0.0:
        potential = params.energy - 0.5 * params.mass * v2  # what position and dy hold
        raise ValueError(
            f"energy = {params.energy:g} J is too low for y = {y:g} m, dy = {dy:g} m/s: the "
            f"position and dy alone hold {potential:.6g} J, so dx would be imaginary "
            f"(need energy > {potential:.6g} J or a smaller |dy|)"
        )
    return y, dy, x_rel


def return_map(
    params: WalkerParams,
    y: float,
    dy: float = 0.0,
    section: str = "vlo",
    *,
    x_rel: float = 0.0,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_RTOL,
) -> StepResult:
    """The next crossing of `section` ("vlo" or "apex") from a single-support state.

    The step starts with leg 1 in stance at foot x = 0, the mass at (x_rel, y) with vertical
    speed dy and dx > 0 from the energy (x_rel = 0 on the VLO section; on the apex section pass
    x_rel = x - foot and dy = 0). Invalid states (dx imaginary, leg longer than l0) raise
    ValueError; a failed step is reported in `outcome`.
    """
    if not isinstance(params, WalkerParams):
        raise ValueError(f"params must be a WalkerParams, got {type(params).__name__}")
    if section not in SECTIONS:
        raise ValueError(f"section = {section!r} is not known: use 'vlo' or 'apex'")
    y, dy, x_rel = check_section_state(params, y, dy, x_rel)
    rtol = check_range("rtol", rtol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    atol = check_range("atol", atol, MIN_TOLERANCE, MAX_TOLERANCE, "")
    o, xr, y1, dx1, dy1, t, length, tds, flight, double = gk.section_step(
        params.as_array(), params.energy, x_rel, y, dy, SECTIONS[section], rtol, atol
    )
    return StepResult(
        y=float(y1), dy=float(dy1), dx=float(dx1), duration=float(t), length=float(length),
        outcome=gk.OUTCOMES[o], touchdowns=int(tds), x_rel=float(xr),
        flight_time=float(flight), double_support_time=float(double),
    )  # fmt: skip
