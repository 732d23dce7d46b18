"""The assignment's figures as plain-dict Plotly figures: THE one place that knows what each is.

Stable interface (the dashboard and the report generator both use it)::

    build_figures(traj, gaits=None, convergence=None, max_points=None) -> dict[str, dict]
    stability_map_figure(stability_map, marker=None) -> dict
    branch_diagram_figure(branches, quantity="y", marker=None, *, parameter=None, span=None)

`build_figures` returns one figure per key, each a plain dict `{"data": [...], "layout": {...}}`
that `plotly.graph_objects.Figure(fig)`, `plotly.io.to_json` and plotly.js all accept. Array
values are numpy arrays (encode with orjson's OPT_SERIALIZE_NUMPY or plotly.io; NaN becomes null).

- "fig3": trajectory y(x) above the horizontal and the vertical spring force of each leg over
  time (leg 1 red, leg 2 black, as in the assignment's Figure 3);
- "fig4": forward speed dx(t) with its mean and maximum marked;
- "fig5" / "fig6": total horizontal / vertical spring force over time;
- "fig7": phase plot dy against y, the limit cycle highlighted and the periodic gaits' section
  points marked (VLO for walking, the flight apex for running; from `gaits` and `convergence`
  when given, otherwise the run's last step);
- "fig8": kinetic, potential (gravitational + spring) and total energy over time;
- pushes (`traj.pushes`, applied ones): a dotted purple vertical line labelled "push +0.30 m/s
  forward" at the push's position (Figure 3's path) or time (its forces, Figures 4 and 8);
- "fig9": deviation of kinetic and potential energy from their means over one step (the run's
  last complete step, touchdown to touchdown).

`gaits` is a sequence of `walker_core.PeriodicGait` (y, dy, stable, spectral_radius, trajectory)
and `convergence` a `walker_core.GaitConvergence` (gait_index, converged_after_steps), both
optional. `max_points` thins every time series to at most that many samples (None: all).

Every layout carries `meta.cursor`: how a time cursor is drawn on that figure, a list of
`{"axis": "x2", "kind": "time" | "position"}` ("position": the axis is the mass's x in m);
"fig7" has `{"kind": "phase"}` (a moving (y, dy) point). The dashboard reads it; others ignore it.

`stability_map_figure` draws, over the map's plane (touchdown angle x stiffness in kN/m, or x
energy), a heat map of the walking gaits' smallest spectral radius (Viridis) with the stable
walking cells (radius < 1) shaded green and outlined; when the map has running gaits
(`running_spectral_radius`), a second heat map (Oranges, its own colour bar) of the running
gaits' smallest radius in the cells without a walking gait, the stable running cells marked
with black crosses (in every cell, also over walking colours) and the running radius = 1
contour dashed blue; and `marker=(x, y)` (same units as the axes) as a star. Legend entries
name each layer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

LEG_COLOURS = {1: "#d62728", 2: "#000000"}  # leg 1 red, leg 2 black (assignment Figure 3)
MASS_COLOUR = "#1f77b4"
TOTAL_COLOUR = "#000000"  # not green: green and orange merge for red-blind readers
FONT = {"family": "Inter, system-ui, sans-serif", "size": 12}


def _base_layout(title: str, **extra: Any) -> dict:
    layout = {
        "title": {
            "text": title,
            "x": 0.01,
            "xanchor": "left",
            "y": 0.99,
            "yref": "container",
            "yanchor": "top",
            "font": {"size": 14},
        },
        "font": FONT,
        "margin": {"l": 60, "r": 16, "t": 56, "b": 44},
        "legend": {
            "orientation": "h",
            "x": 1,
            "xanchor": "right",
            "y": 1.0,
            "yanchor": "bottom",
            "font": {"size": 11},
        },
        "hovermode": "closest",
        "uirevision": "keep",
        "paper_bgcolor": "white",
        "plot_bgcolor": "white",
    }
    layout.update(extra)
    return layout


def _axis(title: str, **extra: Any) -> dict:
    axis = {
        "title": {"text": title},
        "showline": True,
        "linecolor": "#444",
        "mirror": True,
        "gridcolor": "#e6e6e6",
        "zeroline": False,
        "ticks": "outside",
    }
    axis.update(extra)
    return axis


def _line(x, y, name: str, colour: str, width: float = 1.6, **extra: Any) -> dict:
    trace = {
        "type": "scatter",
        "mode": "lines",
        "x": x,
        "y": y,
        "name": name,
        "line": {"color": colour, "width": width},
    }
    trace.update(extra)
    return trace


class _Thin:
    """Takes every k-th sample so a series has at most max_points; returns contiguous copies."""

    def __init__(self, n: int, max_points: int | None):
        step = 1 if max_points is None or n <= max_points else int(np.ceil(n / max_points))
        self.slice = slice(None, None, step)

    def __getitem__(self, values) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(values)[self.slice], dtype=float)


def _span(values) -> list[float] | None:
    values = np.asarray(values, dtype=float)
    if not len(values) or not np.isfinite(values).any():
        return None
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    return [lo, hi] if hi > lo else [lo - 0.5, hi + 0.5]


def _status_note(traj) -> str:
    if traj.status == "completed":
        return ""
    end = traj.metrics.end_time
    return f"  ({traj.status} at t = {end:.2f} s after {traj.metrics.steps} steps)"


def _touchdowns(traj) -> list:
    return [e for e in traj.events if e.kind == "touchdown"]


def build_figures(traj, gaits=None, convergence=None, max_points: int | None = None) -> dict:
    """The assignment's Figures 3-9 for one run, as plain-dict Plotly figures (see module doc)."""
    s = _Thin(len(traj.t), max_points)
    t = s[traj.t]
    legs = traj.legs
    note = _status_note(traj)
    figs = {
        "fig3": _fig3(traj, s, t, legs, note),
        "fig4": _fig4(traj, s, t, note),
        "fig5": _single_force(
            t,
            sum(s[leg.force_x] for leg in legs),
            "horizontal",
            "Figure 5: total horizontal spring force" + note,
        ),
        "fig6": _single_force(
            t,
            sum(s[leg.force_y] for leg in legs),
            "vertical",
            "Figure 6: total vertical spring force" + note,
        ),
        "fig7": _fig7(traj, s, gaits, convergence, note),
        "fig8": _fig8(traj, s, t, note),
        "fig9": _fig9(traj),
    }
    return figs


GROUND_COLOUR = "#8c564b"


def _ground_traces(traj) -> list[dict]:
    """The ground profile under the path (uneven ground only: flat ground draws nothing, as in
    the assignment's Figure 3), with a marker at every foot placed on it."""
    ground = getattr(traj, "ground", None)
    if ground is None or (ground.is_flat and ground.height_at(0.0) == 0.0) or len(traj.x) == 0:
        return []
    x0, x1 = float(traj.x[0]), float(traj.x[-1]) + traj.params.touchdown_reach
    xs, ys = [], []
    for a, b, h in ground.segments(x0 - 0.1 * traj.params.rest_length, x1):
        xs += [a, b]
        ys += [h, h]
    feet = [e for e in _touchdowns(traj)]
    return [
        _line(np.array(xs), np.array(ys), "ground", GROUND_COLOUR, width=2.0, xaxis="x",
              yaxis="y", legendgroup="ground"),
        {"type": "scatter", "mode": "markers", "xaxis": "x", "yaxis": "y",
         "x": np.array([e.foot_x for e in feet]), "y": np.array([e.foot_y for e in feet]),
         "name": "feet", "showlegend": False,
         "marker": {"color": GROUND_COLOUR, "size": 5, "symbol": "square"}},
    ]  # fmt: skip


PUSH_COLOUR = "#9467bd"


def _push_traces(traj, xaxis: str, yaxis: str, values, where: str = "time") -> list[dict]:
    """Each applied push as a dotted vertical line over the range of `values` (at its time, or
    at its position for where="position"), named "push +0.30 m/s forward at t = 3.41 s"."""
    done = [p for p in getattr(traj, "pushes", ()) if p.applied]
    span = _span(values)
    if not done or span is None:
        return []
    out = []
    for i, p in enumerate(done):
        at = p.x if where == "position" else p.t
        out.append(
            _line(
                [at, at], span, f"{p.label()} at t = {p.t:.2f} s", PUSH_COLOUR, 1.4,
                mode="lines+text", text=["", p.label()], textposition="top right",
                textfont={"color": PUSH_COLOUR, "size": 11}, xaxis=xaxis, yaxis=yaxis,
                line={"color": PUSH_COLOUR, "width": 1.4, "dash": "dot"},
                legendgroup="push", showlegend=i == 0 and xaxis in ("x", "x2"),
                meta={"push": p.to_dict()},
            )
        )  # fmt: skip
    return out


def _fig3(traj, s, t, legs, note: str) -> dict:
    data = [
        _line(
            s[traj.x],
            s[traj.y],
            "mass path",
            MASS_COLOUR,
            xaxis="x",
            yaxis="y",
            legendgroup="mass",
            customdata=t,
        )
    ]
    data += _ground_traces(traj)
    for leg in legs:
        colour = LEG_COLOURS[leg.leg]
        tds = [e for e in _touchdowns(traj) if e.leg == leg.leg]
        if tds:
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "xaxis": "x",
                    "yaxis": "y",
                    "x": np.array([e.x for e in tds]),
                    "y": np.array([e.y for e in tds]),
                    "customdata": np.array([e.t for e in tds]),
                    "name": f"touchdown leg {leg.leg}",
                    "showlegend": False,
                    "marker": {"color": colour, "size": 6, "symbol": "triangle-down"},
                }
            )
        for axis, comp in (("2", "force_x"), ("3", "force_y")):
            data.append(
                _line(
                    t,
                    s[getattr(leg, comp)],
                    f"leg {leg.leg}",
                    colour,
                    xaxis=f"x{axis}",
                    yaxis=f"y{axis}",
                    legendgroup=f"leg{leg.leg}",
                    showlegend=axis == "2",
                )
            )
    data += _push_traces(traj, "x", "y", traj.y, "position")
    for axis, comp in (("2", "force_x"), ("3", "force_y")):
        forces = np.concatenate([getattr(leg, comp) for leg in legs])
        data += _push_traces(traj, f"x{axis}", f"y{axis}", forces)
    layout = _base_layout(
        "Figure 3: trajectory y(x), and each leg's spring force, horizontal Fx and vertical Fy"
        + note,
        # the path's x unit on its last tick ("10 m"), not an axis title: it leaves the gap to
        # the force plot to the tick labels, so nothing overlaps on a short screen
        xaxis=_axis("", anchor="y", range=_span(traj.x), ticksuffix=" m", showticksuffix="last"),
        yaxis=_axis("y (m)", domain=[0.74, 1.0], anchor="x"),
        xaxis2=_axis("", anchor="y2", matches="x3", showticklabels=False),
        yaxis2=_axis("Fx (N)", domain=[0.36, 0.6], anchor="x2"),
        xaxis3=_axis("t (s)", anchor="y3", range=_span(t)),
        yaxis3=_axis("Fy (N)", domain=[0.0, 0.24], anchor="x3"),
        meta={
            "cursor": [
                {"axis": "x", "kind": "position"},
                {"axis": "x2", "kind": "time"},
                {"axis": "x3", "kind": "time"},
            ]
        },
    )
    layout["margin"] = {"l": 64, "r": 16, "t": 56, "b": 40}
    return {"data": data, "layout": layout}


def _fig4(traj, s, t, note: str) -> dict:
    m = traj.metrics
    dx = s[traj.dx]
    data = [_line(t, dx, "dx", MASS_COLOUR)]
    if np.isfinite(m.mean_speed):
        data.append(
            _line(
                [t[0], t[-1]],
                [m.mean_speed, m.mean_speed],
                f"mean {m.mean_speed:.4f} m/s",
                "#ff7f0e",
                line={"color": "#ff7f0e", "width": 1.4, "dash": "dash"},
            )
        )
    if np.isfinite(m.max_speed) and len(traj.dx):
        i = int(np.argmax(traj.dx))
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": [float(traj.t[i])],
                "y": [float(traj.dx[i])],
                "name": f"max {m.max_speed:.4f} m/s",
                "marker": {"color": "#000000", "size": 9, "symbol": "diamond"},
            }
        )
    data += _push_traces(traj, "x", "y", traj.dx)
    layout = _base_layout(
        "Figure 4: forward speed" + note,
        xaxis=_axis("t (s)", range=_span(t)),
        yaxis=_axis("dx (m/s)"),
        meta={"cursor": [{"axis": "x", "kind": "time"}]},
    )
    return {"data": data, "layout": layout}


def _single_force(t, force, direction: str, title: str) -> dict:
    return {
        "data": [_line(t, force, f"total {direction} force", MASS_COLOUR)],
        "layout": _base_layout(
            title,
            xaxis=_axis("t (s)", range=_span(t)),
            yaxis=_axis(f"{direction} force (N)"),
            showlegend=False,
            meta={"cursor": [{"axis": "x", "kind": "time"}]},
        ),
    }


def _last_step_window(traj) -> tuple[int, int]:
    """Sample index range [i0, i1] of the run's last complete step (touchdown to touchdown)."""
    tds = _touchdowns(traj)
    n = len(traj.t)
    if len(tds) < 2:
        return 0, n - 1
    dt = traj.sample_dt
    i0 = int(np.ceil(tds[-2].t / dt))
    i1 = min(int(np.floor(tds[-1].t / dt)), n - 1)
    if i1 - i0 < 2:
        return 0, n - 1
    return i0, i1


def _fig7(traj, s, gaits, convergence, note: str) -> dict:
    data = [_line(s[traj.y], s[traj.dy], "run", "#9ecae1", 1.0, customdata=s[traj.t])]
    gait = None
    if gaits and convergence is not None and getattr(convergence, "gait_index", None) is not None:
        gait = gaits[convergence.gait_index]
    if gait is not None and getattr(gait, "trajectory", None) is not None:
        g = gait.trajectory
        after = getattr(convergence, "converged_after_steps", None)
        reached = f"reached after {after} steps" if after else "reached"
        data.append(
            _line(
                g.y,
                g.dy,
                "limit cycle",
                LEG_COLOURS[1],
                2.6,
                hovertemplate=f"limit cycle of gait {convergence.gait_index + 1} ({reached})"
                "<br>y %{x:.4f} m, dy %{y:.4f} m/s<extra></extra>",
            )
        )
    else:
        i0, i1 = _last_step_window(traj)
        if traj.status == "completed" and len(_touchdowns(traj)) >= 2:
            data.append(
                _line(
                    traj.y[i0 : i1 + 1],
                    traj.dy[i0 : i1 + 1],
                    "last step of the run",
                    LEG_COLOURS[1],
                    2.6,
                    customdata=traj.t[i0 : i1 + 1],
                )
            )
    shown_groups: set[str] = set()
    for k, g in enumerate(gaits or []):
        chosen = g is gait
        kind = "stable" if g.stable else "unstable"
        group = "reached" if chosen else kind
        label = (
            f"gait {k + 1} reached (rho {float(g.spectral_radius):.3f})"
            if chosen
            else f"{kind} gaits"
        )
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": [float(g.y)],
                "y": [float(g.dy)],
                "name": label,
                "legendgroup": group,
                "showlegend": group not in shown_groups,
                "meta": {"gait": k + 1, "stable": bool(g.stable)},
                "hovertemplate": (
                    ("apex of running" if getattr(g, "kind", "walking") == "running" else "VLO of")
                    + f" gait {k + 1}: rho = {float(g.spectral_radius):.3f} ({kind})"
                    + "<br>y %{x:.4f} m, dy %{y:.4f} m/s<extra></extra>"
                ),
                "marker": {
                    "size": 12 if chosen else 9,
                    "symbol": "star" if chosen else "circle-open",
                    "color": "#e69f00" if g.stable else "#7f7f7f",  # not green: red-blind
                    "line": {"width": 1.5, "color": "#000"},
                },
            }
        )
        shown_groups.add(group)
    if not gaits and len(traj.vlo.t):
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": traj.vlo.y[-1:],
                "y": traj.vlo.dy[-1:],
                "name": "last VLO state of the run",
                "marker": {
                    "size": 10,
                    "symbol": "star",
                    "color": "#e69f00",
                    "line": {"width": 1, "color": "#000"},
                },
            }
        )
    layout = _base_layout(
        "Figure 7: phase plot and limit cycle" + note,
        xaxis=_axis("y (m)"),
        yaxis=_axis("dy (m/s)"),
        meta={"cursor": [{"kind": "phase"}]},
    )
    return {"data": data, "layout": layout}


def _fig8(traj, s, t, note: str) -> dict:
    e = traj.energy
    potential = s[e.gravitational] + s[e.spring]
    data = [
        _line(t, s[e.kinetic], "kinetic", "#1f77b4"),
        _line(t, potential, "potential (gravitational + spring)", "#ff7f0e"),
        _line(t, s[e.total], "total", TOTAL_COLOUR, 2.0),
    ]
    data += _push_traces(traj, "x", "y", np.concatenate([e.kinetic, potential, e.total]))
    layout = _base_layout(
        "Figure 8: energy" + note,
        xaxis=_axis("t (s)", range=_span(t)),
        yaxis=_axis("energy (J)"),
        meta={"cursor": [{"axis": "x", "kind": "time"}]},
    )
    return {"data": data, "layout": layout}


def _fig9(traj) -> dict:
    i0, i1 = _last_step_window(traj)
    w = slice(i0, i1 + 1)
    e = traj.energy
    kinetic = np.asarray(e.kinetic[w])
    potential = np.asarray(e.gravitational[w]) + np.asarray(e.spring[w])
    t = np.asarray(traj.t[w])
    data = [
        _line(t, kinetic - kinetic.mean(), "kinetic - mean", "#1f77b4"),
        _line(t, potential - potential.mean(), "potential - mean", "#ff7f0e"),
    ]
    span = f"t = {t[0]:.2f} to {t[-1]:.2f} s" if len(t) else "no samples"
    layout = _base_layout(
        f"Figure 9: energy deviation from the mean over one step ({span})",
        xaxis=_axis("t (s)", range=_span(t)),
        yaxis=_axis("deviation (J)"),
        meta={"cursor": [{"axis": "x", "kind": "time"}]},
    )
    return {"data": data, "layout": layout}


def _map_axis(m, which: str) -> tuple[np.ndarray, str, float]:
    """Axis values, label and scale of the stability map's x or y axis."""
    values = np.asarray(getattr(m, f"{which}_values"), dtype=float)
    name = getattr(m, f"{which}_name", None) or ("touchdown_angle" if which == "x" else "stiffness")
    if name == "stiffness":
        return values / 1000.0, "stiffness (kN/m)", 1000.0
    if name == "touchdown_angle":
        return values, "touchdown angle (deg)", 1.0
    if name == "energy":
        return values, "energy (J)", 1.0
    return values, name, 1.0


def _map_array(m, name: str, shape: tuple[int, int]) -> np.ndarray | None:
    """m.<name> as a float array shaped (len(y), len(x)) for plotly, or None if absent."""
    value = getattr(m, name, None)
    if value is None:
        return None
    a = np.asarray(value, dtype=float)
    if a.shape == shape[::-1] and a.shape != shape:
        a = a.T  # stored [x, y]: plotly wants z[row = y][column = x]
    return a


def _running_traces(x, y, rho_r, rho_w, x_label, y_label) -> list[dict]:
    """Running layers: radius where there is no walking gait, stable running cells, radius = 1."""
    only = np.where(np.isnan(rho_w), rho_r, np.nan)
    yy, xx = np.nonzero(np.isfinite(rho_r) & (rho_r < 1.0))
    traces = []  # only layers that have data
    if np.isfinite(only).any():
        traces.append(
            {
                "type": "heatmap",
                "x": x,
                "y": y,
                "z": np.minimum(only, 2.0),
                "zmin": 0.0,
                "zmax": 2.0,
                "colorscale": "Oranges",
                "reversescale": True,
                "name": "running only: spectral radius",
                "colorbar": {"title": {"text": "running rho"}, "len": 0.9, "x": 1.12},
                "customdata": rho_r,
                "hovertemplate": f"{x_label} %{{x}}<br>{y_label} %{{y}}<br>"
                "running rho %{customdata:.3f}<extra></extra>",
            }
        )
    if len(xx):
        traces.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": np.asarray(x)[xx],
                "y": np.asarray(y)[yy],
                "name": "stable running (x)",
                "hoverinfo": "skip",
                "marker": {"symbol": "x-thin", "size": 7, "line": {"width": 1.2, "color": "#000"}},
            }
        )
    if np.isfinite(rho_r).sum() > 3:
        traces.append(
            {
                "type": "contour",
                "x": x,
                "y": y,
                "z": rho_r,
                "showscale": False,
                "contours": {"start": 1.0, "end": 1.0, "size": 1.0, "coloring": "none"},
                "line": {"color": "#1f3fbf", "width": 2.0, "dash": "dash"},
                "name": "running rho = 1",
                "hoverinfo": "skip",
            }
        )
    return traces


def stability_map_figure(stability_map, marker: Sequence[float] | None = None) -> dict:
    """Heat map of the spectral radius over the map's plane, walking and running, stable cells
    marked (module doc)."""
    m = stability_map
    x, x_label, _ = _map_axis(m, "x")
    y, y_label, _ = _map_axis(m, "y")
    shape = (len(y), len(x))
    rho = _map_array(m, "spectral_radius", shape)
    rho_r = _map_array(m, "running_spectral_radius", shape)
    has_running = rho_r is not None and np.isfinite(rho_r).any()
    stable = np.where(np.isfinite(rho) & (rho < 1.0), 1.0, np.nan)
    energy = getattr(m, "energy", None)
    if energy is None and getattr(m, "fixed_name", None) == "energy":
        energy = getattr(m, "fixed_value", None)
    kinds = "walking and running" if rho_r is not None else "walking"
    title = f"Stability map: smallest spectral radius of the periodic {kinds} gaits"
    if energy is not None and np.isscalar(energy):
        title += f" at E = {float(energy):g} J"
    data = [
        {
            "type": "heatmap",
            "x": x,
            "y": y,
            "z": np.minimum(rho, 2.0),
            "zmin": 0.0,
            "zmax": 2.0,
            "colorscale": "Viridis",
            "reversescale": True,
            "name": "walking: spectral radius",
            "colorbar": {
                "title": {"text": "walking rho" if has_running else "rho (clipped at 2)"},
                "len": 0.9,
            },  # fmt: skip
            "customdata": rho,
            "hovertemplate": f"{x_label} %{{x}}<br>{y_label} %{{y}}<br>"
            "rho %{customdata:.3f}<extra></extra>",
        },
        {
            "type": "heatmap",
            "x": x,
            "y": y,
            "z": stable,
            "zmin": 0,
            "zmax": 1,
            "colorscale": [[0, "rgba(44,160,44,0.55)"], [1, "rgba(44,160,44,0.55)"]],
            "showscale": False,
            "name": "stable walking (rho < 1)",
            "hoverinfo": "skip",
        },
        {
            "type": "contour",
            "x": x,
            "y": y,
            "z": rho,
            "showscale": False,
            "contours": {"start": 1.0, "end": 1.0, "size": 1.0, "coloring": "none"},
            "line": {"color": "#1a7f1a", "width": 2.5},
            "name": "walking rho = 1",
            "hoverinfo": "skip",
        },
    ]
    if has_running:
        data += _running_traces(x, y, rho_r, rho, x_label, y_label)
    if marker is not None:
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": [float(marker[0])],
                "y": [float(marker[1])],
                "name": "current parameters",
                "marker": {
                    "symbol": "star",
                    "size": 16,
                    "color": "#d62728",
                    "line": {"width": 1.5, "color": "white"},
                },
            }
        )
    stable_r = np.zeros(shape, bool) if rho_r is None else np.isfinite(rho_r) & (rho_r < 1.0)
    stable_w = np.isfinite(stable)
    layout = _base_layout(
        title,
        xaxis=_axis(x_label),
        yaxis=_axis(y_label),
        showlegend=True,
        meta={
            "stable_cells": int((stable_w | stable_r).sum()),
            "stable_walking_cells": int(stable_w.sum()),
            "stable_running_cells": int(stable_r.sum()),
            "cells": int(rho.size),
        },
    )
    return {"data": data, "layout": layout}


def robustness_map_figure(robustness_map, marker: Sequence[float] | None = None) -> dict:
    """Heat map of the largest survivable step down (mm) of the most stable gait over (touchdown
    angle, stiffness); cells without a stable gait are empty."""
    m = robustness_map
    x, x_label, _ = _map_axis(m, "x")
    y, y_label, _ = _map_axis(m, "y")
    step_mm = np.asarray(m.max_step_down, dtype=float) * 1000.0
    rho = np.asarray(m.spectral_radius, dtype=float)
    data = [
        {
            "type": "heatmap", "x": x, "y": y, "z": step_mm, "zmin": 0.0,
            "colorscale": "Viridis", "name": "max step down",
            "colorbar": {"title": {"text": "max step down (mm)"}, "len": 0.9},
            "customdata": rho,
            "hovertemplate": f"{x_label} %{{x}}<br>{y_label} %{{y}}<br>step down %{{z:.2f}} mm"
            "<br>rho %{customdata:.3f}<extra></extra>",
        },
    ]  # fmt: skip
    if marker is not None:
        data.append({"type": "scatter", "mode": "markers", "x": [float(marker[0])],
                     "y": [float(marker[1])], "name": "current parameters",
                     "marker": {"symbol": "star", "size": 16, "color": "#d62728",
                                "line": {"width": 1.5, "color": "white"}}})  # fmt: skip
    title = (f"Robustness map: largest step down survived by the most stable gait at "
             f"E = {float(m.energy):g} J (60 s of walking)")  # fmt: skip
    layout = _base_layout(
        title, xaxis=_axis(x_label), yaxis=_axis(y_label), showlegend=False,
        meta={"cells_with_stable_gait": int(np.isfinite(step_mm).sum()), "cells": int(rho.size)},
    )  # fmt: skip
    return {"data": data, "layout": layout}


BIFURCATION_LABELS = {
    "fold": ("F", "fold (multiplier +1)", "#d62728", "diamond"),
    "period_doubling": ("PD", "period doubling (multiplier -1)", "#9467bd", "square"),
    "neimark_sacker": ("NS", "Neimark-Sacker (complex pair on |lambda| = 1)", "#ff7f0e", "circle"),
    "symmetry_breaking": ("SB", "symmetry breaking (branch point)", "#17becf", "triangle-up"),
    "branch_point": ("BP", "branch point (multiplier +1)", "#8c564b", "triangle-down"),
}
BRANCH_QUANTITIES = {"y": ("VLO height y (m)", None), "speed": ("mean speed (m/s)", None)}


def _runs(stable: np.ndarray) -> list[tuple[int, int, bool]]:
    """(start, end inclusive, stable) of each run of equal stability; runs share their ends."""
    out = []
    start = 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            out.append((start, min(i, len(stable) - 1), bool(stable[start])))
            start = i
    return out


BRANCH_AXES = {  # parameter: (axis title, its SI unit, SI value / shown value)
    "touchdown_angle": ("touchdown angle (deg)", "deg", 1.0),
    "stiffness": ("stiffness (kN/m)", "N/m", 1000.0),
    "energy": ("energy (J)", "J", 1.0),
}


def branch_diagram_figure(
    branches,
    quantity: str = "y",
    marker: float | None = None,
    *,
    parameter: str | None = None,
    span: Sequence[float] | None = None,
) -> dict:
    """Bifurcation diagram of `walker_core.GaitBranch`es: VLO height y (or mean speed) against the
    branch parameter; stable parts solid, unstable dashed (period-2 branches thinner, both VLO
    heights of the orbit); bifurcations marked with their kind (F, PD, NS, SB, BP; hover for
    the name, value and multipliers); `marker` (a parameter value) as a vertical line (shape
    named "current value"). `parameter`: the axis when `branches` may be empty (else theirs);
    `span` = (low, high): the x axis range (the range the branches were sought in). Values in
    the parameter's SI unit (N/m for stiffness; the axis shows kN/m). `layout.meta`: parameter,
    unit, quantity, scale (SI / shown), branches (count), bifurcations ([{kind, value}], value
    as shown)."""
    if quantity not in BRANCH_QUANTITIES:
        raise ValueError(f"quantity = {quantity!r}: use 'y' or 'speed'")
    y_label = BRANCH_QUANTITIES[quantity][0]
    data: list[dict] = []
    parameter = branches[0].parameter if branches else (parameter or "touchdown_angle")
    x_label, unit, scale = BRANCH_AXES[parameter]
    shown = {True: False, False: False}
    for n, b in enumerate(branches):
        x = np.asarray(b.parameter_values, dtype=float) / scale
        yv = b.states[:, 0] if quantity == "y" else np.asarray(b.speed, dtype=float)
        colour = MASS_COLOUR if b.period == 1 else "#7f7f7f"
        for start, end, stable in _runs(np.asarray(b.stable)):
            sl = slice(start, end + 1)
            data.append({
                "type": "scatter", "mode": "lines", "x": x[sl], "y": yv[sl],
                "line": {"color": colour, "width": 2.2 if b.period == 1 else 1.3,
                         "dash": "solid" if stable else "dash"},
                "name": "stable" if stable else "unstable",
                "legendgroup": "stable" if stable else "unstable",
                "showlegend": not shown[stable],
                "hovertemplate": f"branch {n} (period {b.period})<br>{x_label} %{{x:.4f}}<br>"
                f"{y_label} %{{y:.5f}}<extra>{'stable' if stable else 'unstable'}</extra>",
            })  # fmt: skip
            shown[stable] = True
    kinds_shown = set()
    for b in branches:
        for bif in b.bifurcations:
            short, name, colour, symbol = BIFURCATION_LABELS[bif.kind]
            i = bif.index
            yv = bif.state[0] if quantity == "y" else float(b.speed[i])
            mults = ", ".join(f"{m.real:.4f}{m.imag:+.4f}i" for m in bif.multipliers)
            data.append({
                "type": "scatter", "mode": "markers+text", "x": [bif.parameter_value / scale],
                "y": [yv], "text": [short], "textposition": "top center",
                "marker": {"color": colour, "size": 10, "symbol": symbol,
                           "line": {"color": "#000", "width": 1}},
                "name": name, "legendgroup": bif.kind, "showlegend": bif.kind not in kinds_shown,
                "hovertemplate": f"{name}<br>{x_label} {bif.parameter_value / scale:.8g}<br>"
                f"multipliers {mults}<extra>period {b.period}</extra>",
            })  # fmt: skip
            kinds_shown.add(bif.kind)
    layout = _base_layout(
        "Gait branches: "
        + ("VLO height" if quantity == "y" else "mean speed")
        + f" against {x_label} (stable solid, unstable dashed)",
        xaxis=_axis(x_label, **({} if span is None else
                                 {"range": [float(span[0]) / scale, float(span[1]) / scale]})),
        yaxis=_axis(y_label),
        legend={"orientation": "h", "y": -0.18},
    )  # fmt: skip
    if marker is not None:
        layout["shapes"] = [{
            "type": "line", "name": "current value", "xref": "x", "yref": "paper",
            "x0": float(marker) / scale, "x1": float(marker) / scale, "y0": 0, "y1": 1,
            "line": {"color": "#444", "width": 1, "dash": "dot"},
            "label": {"text": "current", "textposition": "end", "textangle": 0,
                      "yanchor": "top", "font": {"size": 10, "color": "#444"}},
        }]  # fmt: skip
    layout["meta"] = {
        "parameter": parameter, "unit": unit, "quantity": quantity, "scale": scale,
        "branches": len(branches),
        "bifurcations": [{"kind": bif.kind, "value": bif.parameter_value / scale}
                         for b in branches for bif in b.bifurcations],
    }  # fmt: skip
    return {"data": data, "layout": layout}
