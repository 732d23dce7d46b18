"""An independent reference for the walker on piecewise-constant ground, with SciPy's `solve_ivp`.

It shares no code with `walker_core` (only the rules of the model, restated here from the
README): each phase is one `solve_ivp(method="DOP853")` call with terminal, directional events;
the ground under the swinging leg's tip and under the mass is looked up with `bisect`, and the
tip and the mass passing an edge are events of their own (the phase restarts there with the new
ground height). Rules: a swinging tip at (x + l0 cos a, y - l0 sin a) touches down when its
height above the ground under it crosses 0 going down, the foot then stays at that ground
height; take-off when a stance leg's length (from its own foot) returns to l0; 'tripped' when
the tip passes the edge of a step up below its top; 'fell' when the mass reaches the ground
under it (or passes a riser below its top), or at a flight apex whose tip is below all the
ground ahead; 'reversed' when dx crosses 0 going down.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class GroundReferenceRun:
    events: list[tuple[float, str, int, float, float]] = field(default_factory=list)
    # (t, kind, leg, foot_x, foot_y)
    status: str = "completed"
    end_time: float = 0.0
    final_state: np.ndarray | None = None
    energies: list[float] = field(default_factory=list)  # E at every event


def reference_on_ground(
    touchdown_angle_deg: float,
    stiffness: float,
    state: tuple[float, float, float, float],
    feet: dict[int, float],
    next_leg: int,
    edges: list[float],
    heights: list[float],
    duration: float,
    *,
    mass: float = 80.0,
    rest_length: float = 1.0,
    gravity: float = 9.81,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    max_step: float = 1e-3,
) -> GroundReferenceRun:
    """Simulate from `state` = (x, y, dx, dy) with the legs in `feet` ({leg: foot x}) standing.

    The ground is heights[i] for edges[i-1] <= x < edges[i] (len(heights) = len(edges) + 1)."""
    m, l0, k, g = mass, rest_length, stiffness, gravity
    alpha = math.radians(touchdown_angle_deg)
    y_td, reach = l0 * math.sin(alpha), l0 * math.cos(alpha)

    def seg(x: float) -> int:
        return bisect.bisect_right(edges, x)

    def ground(x: float) -> float:
        return heights[seg(x)]

    stance = {leg: (fx, ground(fx)) for leg, fx in feet.items()}

    def energy(s) -> float:
        e = 0.5 * m * (s[2] ** 2 + s[3] ** 2) + m * g * s[1]
        for fx, fy in stance.values():
            e += 0.5 * k * (l0 - math.hypot(s[0] - fx, s[1] - fy)) ** 2
        return e

    def rhs(_t, s):
        ax, ay = 0.0, -g
        for fx, fy in stance.values():
            rx, ry = s[0] - fx, s[1] - fy
            length = math.hypot(rx, ry)
            f = k * (l0 - length) / (m * length)
            ax += f * rx
            ay += f * ry
        return [s[2], s[3], ax, ay]

    run = GroundReferenceRun()
    t, s = 0.0, np.array(state, dtype=float)
    tip_seg, mass_seg = seg(s[0] + reach), seg(s[0])
    tip_armed = s[1] - y_td - heights[tip_seg] > 0.0
    apex_armed = s[3] > 0.0
    run.energies.append(energy(s))
    while t < duration:
        names, funcs = [], []

        def add(name, fn, direction, names=names, funcs=funcs):
            fn.terminal, fn.direction = True, direction
            names.append(name)
            funcs.append(fn)

        h_tip, h_mass = heights[tip_seg], heights[mass_seg]
        if len(stance) < 2:
            if tip_armed:
                add(("touchdown", 0), lambda _t, s, h=h_tip: s[1] - y_td - h, -1)
            else:
                add(("arm", 0), lambda _t, s, h=h_tip: s[1] - y_td - h, 1)
            if tip_seg < len(edges):
                add(("tip_edge", 0), lambda _t, s, e=edges[tip_seg]: s[0] + reach - e, 1)
        if not stance and apex_armed:  # (a restart at the apex must not see it again)
            add(("apex", 0), lambda _t, s: s[3], -1)
        for leg, (fx, fy) in stance.items():
            add(("takeoff", leg), lambda _t, s, fx=fx, fy=fy: math.hypot(s[0] - fx, s[1] - fy) - l0,
                1)  # fmt: skip
        add(("fell", 0), lambda _t, s, h=h_mass: s[1] - h, -1)
        if mass_seg < len(edges):
            add(("mass_edge", 0), lambda _t, s, e=edges[mass_seg]: s[0] - e, 1)
        add(("reversed", 0), lambda _t, s: s[2], -1)
        sol = solve_ivp(rhs, (t, duration), s, method="DOP853", rtol=rtol, atol=atol,
                        max_step=max_step, events=funcs, dense_output=True)  # fmt: skip
        hit = None
        for i, te in enumerate(sol.t_events):
            if len(te) and (hit is None or te[0] < hit[0]):
                hit = (te[0], i)
        t = sol.t[-1] if hit is None else hit[0]
        s = sol.sol(t)
        if hit is None:
            break
        kind, leg = names[hit[1]]
        if kind == "arm":
            tip_armed = True
        elif kind in ("fell", "reversed"):
            run.status = kind
            break
        elif kind == "apex":
            apex_armed = False
            if s[1] - y_td < min(heights[tip_seg:]):
                run.status = "fell"
                break
        elif kind == "tip_edge":
            top = heights[tip_seg + 1]
            if top > heights[tip_seg] and heights[tip_seg] <= s[1] - y_td < top:
                run.status = "tripped"
                break
            tip_seg += 1
            tip_armed = s[1] - y_td - top > 0.0
        elif kind == "mass_edge":
            if s[1] <= heights[mass_seg + 1]:
                run.status = "fell"
                break
            mass_seg += 1
        elif kind == "touchdown":
            tip_armed = False
            if not stance:
                leg = next_leg
            else:
                leg = 2 if 1 in stance else 1
            stance[leg] = (s[0] + reach, heights[tip_seg])
            run.events.append((t, "touchdown", leg, *stance[leg]))
        else:  # takeoff
            fx, fy = stance.pop(leg)
            tip_seg = seg(s[0] + reach)
            tip_armed = s[1] - y_td - heights[tip_seg] > 0.0
            if not stance:
                next_leg = 2 if leg == 1 else 1
                apex_armed = s[3] > 0.0
            run.events.append((t, "takeoff", leg, fx, fy))
        run.energies.append(energy(s))
    run.end_time = t
    run.final_state = s
    return run
