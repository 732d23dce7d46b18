"""The walker in Jupyter: the assignment's figures as `plotly.graph_objects.Figure` objects, and
the run's 3D animation inline.

    from server.notebook import figures, report_figures, show_3d
    figs = figures(traj, find_gaits(traj.params))   # {"fig3": Figure, ..., "fig9": Figure}
    figs["fig7"]                                     # shows the phase plot in the notebook
    report_figures(params)                           # the figures exactly as `walker report`
    show_3d(traj)                                    # the 3D walker, played inline

The figures are drawn by `server.figures` (the same code as the dashboard's panels and the
report; `report_figures` by the report's own `build_report`) and only wrapped as plotly Figures
here; the 3D view is the dashboard's animation export (`server.dashboard.sessions._export_html`,
with its limits), shown in an iframe: everything is inside the notebook's output, nothing is
fetched. Needs the `server` extra (plotly, viser); `walker_core` never imports this module or
plotly.
"""

from __future__ import annotations

import contextlib
import html
import threading
from typing import Any

from . import figures as _figures

#: display height (px) of each figure in a notebook; others DEFAULT_HEIGHT
HEIGHTS = {"fig3": 640, "map": 520}
DEFAULT_HEIGHT = 420
VIEWER_HEIGHT = 480  # px, the inline 3D view


def as_plotly(figure: dict, height: int | None = None) -> Any:
    """A plain-dict figure of `server.figures` as a `plotly.graph_objects.Figure`."""
    try:
        import plotly.graph_objects as go
    except ImportError as exc:
        raise ImportError(
            "figures need plotly, which is not installed: pip install 'spring-mass-walker[server]'"
        ) from exc
    fig = go.Figure(figure)
    if height is not None and fig.layout.height is None:
        fig.update_layout(height=height)
    return fig


def figures(traj, gaits=None, convergence=None, *, max_points: int | None = None) -> dict:
    """The assignment's Figures 3-9 of `traj` as plotly Figures, keyed "fig3" ... "fig9".

    gaits: the periodic gaits (e.g. `find_gaits(traj.params)`), drawn in Figure 7 with the limit
    cycle of the one the run converges to; convergence: `gait_of(traj, gaits)`, computed here
    when gaits are given without it. max_points thins every time series (None: every sample).
    """
    _check_trajectory(traj)
    if gaits is not None and convergence is None:
        from walker_core import gait_of

        convergence = gait_of(traj, gaits)
    dicts = _figures.build_figures(traj, gaits=gaits, convergence=convergence,
                                   max_points=max_points)  # fmt: skip
    return {key: as_plotly(fig, HEIGHTS.get(key, DEFAULT_HEIGHT)) for key, fig in dicts.items()}


def _check_trajectory(traj) -> None:
    from walker_core import Trajectory

    if not isinstance(traj, Trajectory):
        raise ValueError(f"traj must be a walker_core.Trajectory, got {type(traj).__name__}")


def report_figures(
    params=None,
    duration: float = 100.0,
    map_size: int = 0,
    robustness_map_size: int = 0,
    branches: bool = False,
) -> dict:
    """The figures of `walker report` as plotly Figures: Figures 3-9 of a `duration` s run, with
    Figures 3, 5 and 6 over its first 10 s as in the assignment, and "map" (a map_size x
    map_size stability map around the parameters) when map_size > 0, and "rmap" (the report's
    robustness map, robustness_map_size cells a side; slow: a step-down experiment per cell)
    when robustness_map_size > 0, and "branches" (the gait branches along the touchdown angle,
    +- 8 deg) when branches is true. params: a WalkerParams (default: the assignment's). Built by
    `server.report.build_report`, the report's own code (its robustness experiments are left
    out: they are numbers, not figures)."""
    from walker_core import WalkerParams

    from .report import build_report

    params = WalkerParams() if params is None else params
    report = build_report(params, duration=duration, map_size=map_size, robustness=False,
                          robustness_map_size=robustness_map_size, branches=branches)  # fmt: skip
    return {key: as_plotly(fig, HEIGHTS.get(key, DEFAULT_HEIGHT))
            for key, fig in report.figures.items()}  # fmt: skip


def stability_map_figure(stability_map, marker=None) -> Any:
    """The stability map's heat map as a plotly Figure; marker=(x, y) in the axes' units
    (touchdown angle in deg, stiffness in kN/m, energy in J) is drawn as a star."""
    return as_plotly(_figures.stability_map_figure(stability_map, marker=marker), HEIGHTS["map"])


def robustness_map_figure(robustness_map, marker=None) -> Any:
    """The robustness map (largest step down of the most stable gait, mm) as a plotly Figure;
    marker=(deg, kN/m) is drawn as a star."""
    return as_plotly(_figures.robustness_map_figure(robustness_map, marker=marker), HEIGHTS["map"])


def branch_diagram_figure(branches, quantity: str = "y", marker: float | None = None) -> Any:
    """The bifurcation diagram of `walker_core.GaitBranch`es (VLO height y or mean "speed"
    against the branch parameter; stable solid, unstable dashed, bifurcations marked) as a
    plotly Figure, drawn by `server.figures.branch_diagram_figure` (as in `walker branches`, the
    dashboard and the report); marker: a parameter value drawn as a dotted line."""
    figure = _figures.branch_diagram_figure(list(branches), quantity, marker=marker)
    return as_plotly(figure, HEIGHTS["map"])


def animation_html(traj) -> str:
    """The run's 3D animation as one self-contained HTML document: the dashboard's download
    (`server.dashboard.sessions._export_html`), with the same limits (the run's first
    `MAX_EXPORT_SECONDS` = 60 s, at 30 frames/s)."""
    from .dashboard import sessions

    _check_trajectory(traj)
    with _quiet_in_ipython():
        return sessions._export_html(traj, threading.Event())  # never cancelled here


def _quiet_in_ipython():
    """In a Jupyter kernel, keep what the export prints (viser's start-up banner, which rich
    sends as display data there, past the export's stdout redirect) out of the cell's output."""
    try:
        from IPython import get_ipython
        from IPython.utils.capture import capture_output
    except ImportError:
        return contextlib.nullcontext()
    return capture_output() if get_ipython() is not None else contextlib.nullcontext()


def show_3d(traj, height: int = VIEWER_HEIGHT) -> Any:
    """The run's 3D animation inline in a notebook (an `IPython.display.HTML` holding an iframe
    whose document is `animation_html(traj)`; it plays offline). Make it a cell's last
    expression, or pass it to `IPython.display.display`."""
    if isinstance(height, bool) or not isinstance(height, int) or not 100 <= height <= 4000:
        raise ValueError(
            f"height = {height!r} is out of range: need an integer 100 <= height <= 4000"
        )
    try:
        from IPython.display import HTML
    except ImportError as exc:
        hint = "pip install 'spring-mass-walker[notebook]'"
        raise ImportError(f"show_3d needs IPython, which is not installed: {hint}") from exc
    document = html.escape(animation_html(traj), quote=True)
    return HTML(
        f'<div style="border:1px solid #ddd"><iframe srcdoc="{document}" width="100%" '
        f'height="{height}" style="border:none;display:block" '
        f'title="spring-mass walker, 3D"></iframe></div>'
    )
