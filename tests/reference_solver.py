"""An independent reference for the walker, written only with SciPy's `solve_ivp`.

It shares no code with `walker_core` (only the rules of the model, restated here): each phase is
integrated with `solve_ivp(method="DOP853")` and terminal, directional events; at an event the
contact set changes and a new `solve_ivp` call starts. Used by the tests (rtol = atol = 1e-12) and
as the baseline of `benchmarks/bench_simulate.py` (rtol = atol = 1e-10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class ReferenceRun:
    t: np.ndarray
    states: np.ndarray  # (n, 4): x, y, dx, dy at t
    events: list[tuple[float, str, int, float]] = field(default_factory=list)  # t, kind, leg, foot
    status: str = "completed"
    end_time: float = 0.0
    final: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))  # x, y, dx, dy at end
    y0: float = 0.97
    feet0: dict[int, float] = field(default_factory=lambda: {1: 0.0})

    def contacts(self, t: float) -> dict[int, float]:
        """The legs on the ground at time t (between events) -> foot position."""
        feet = dict(self.feet0)
        for te, kind, leg, foot in self.events:
            if te > t:
                break
            if kind == "touchdown":
                feet[leg] = foot
            else:
                feet.pop(leg)
        return feet

    def phase_times(self) -> np.ndarray:
        """Time spent with 0, 1 and 2 legs on the ground (s), from the event list."""
        out = np.zeros(3)
        n, t_prev = len(self.feet0), 0.0
        for te, kind, _, _ in self.events:
            out[n] += te - t_prev
            n, t_prev = n + (1 if kind == "touchdown" else -1), te
        out[n] += self.end_time - t_prev
        return out


def reference_simulate(
    touchdown_angle_deg: float,
    stiffness: float,
    energy: float,
    duration: float,
    sample_dt: float,
    *,
    mass: float = 80.0,
    rest_length: float = 1.0,
    gravity: float = 9.81,
    y0: float = 0.97,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> ReferenceRun:
    """Simulate from the assignment's start (leg 1 stance at x = 0, dy = 0)."""
    m, l0, k, g = mass, rest_length, stiffness, gravity
    alpha = math.radians(touchdown_angle_deg)
    y_td, reach = l0 * math.sin(alpha), l0 * math.cos(alpha)
    spring0 = 0.5 * k * (l0 - y0) ** 2
    dx0 = math.sqrt(2.0 * (energy - m * g * y0 - spring0) / m)
    feet: dict[int, float] = {1: 0.0}  # legs on the ground -> foot position
    next_leg = 2
    # The touchdown surface is armed only once y is above it (after a touchdown in flight the
    # restart sits on the surface and solve_ivp would see the same crossing again).
    armed = y0 > y_td

    def rhs(_t, s):
        ax, ay = 0.0, -g
        for foot in feet.values():
            rx, ry = s[0] - foot, s[1]
            length = math.hypot(rx, ry)
            f = k * (l0 - length) / (m * length)
            ax += f * rx
            ay += f * ry
        return [s[2], s[3], ax, ay]

    grid = np.arange(int(math.floor(duration / sample_dt * (1 + 1e-12))) + 1) * sample_dt
    out = np.full((grid.size, 4), np.nan)
    run = ReferenceRun(grid, out, y0=y0)
    t, s = 0.0, np.array([0.0, y0, dx0, 0.0])
    while t < duration:
        names, funcs = [], []

        def make(fn, direction):
            fn.terminal, fn.direction = True, direction
            return fn

        if len(feet) < 2 and armed:
            names.append(("touchdown", 0))
            funcs.append(make(lambda _t, s: s[1] - y_td, -1))
        elif len(feet) < 2:
            names.append(("arm", 0))
            funcs.append(make(lambda _t, s: s[1] - y_td, 1))
        for leg, foot in feet.items():
            names.append(("takeoff", leg))
            funcs.append(make(lambda _t, s, f=foot: math.hypot(s[0] - f, s[1]) - l0, 1))
        names.append(("fell", 0))
        funcs.append(make(lambda _t, s: s[1], -1))
        names.append(("reversed", 0))
        funcs.append(make(lambda _t, s: s[2], -1))
        sol = solve_ivp(rhs, (t, duration), s, method="DOP853", rtol=rtol, atol=atol,
                        events=funcs, dense_output=True)  # fmt: skip
        t_stop = sol.t[-1]
        hit = None
        for i, te in enumerate(sol.t_events):
            if len(te) and (hit is None or te[0] < hit[0]):
                hit = (te[0], i)
        if hit is not None:
            t_stop = hit[0]
        mask = (grid >= t - 1e-15) & (grid < t_stop) if hit else (grid >= t - 1e-15)
        if mask.any():
            out[mask] = sol.sol(grid[mask]).T
        s = sol.sol(t_stop)
        t = t_stop
        if hit is None:
            break
        kind, leg = names[hit[1]]
        if kind == "arm":
            armed = True
            continue
        if kind in ("fell", "reversed"):
            run.status = kind
            break
        if kind == "touchdown":
            armed = False
            leg = next_leg if not feet else (2 if 1 in feet else 1)
            feet[leg] = s[0] + reach
            run.events.append((t, "touchdown", leg, feet[leg]))
        else:
            foot = feet.pop(leg)
            armed = s[1] > y_td
            if not feet:
                next_leg = 2 if leg == 1 else 1
            run.events.append((t, "takeoff", leg, foot))
    run.end_time = t
    run.final = np.asarray(s, dtype=float)
    return run
