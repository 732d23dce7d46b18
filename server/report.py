"""`walker report`: one self-contained HTML file that reproduces the assignment from a fresh run.

The report holds the assignment's Figures 3-9 (built by `server.figures`, the one place that knows
what each figure is), a table of our numbers beside the assignment's own, the periodic gaits with
their eigenvalues and the one the run converges to, a stability map around the parameters with the
point marked, and the parameters and version that produced it. plotly.js is inlined from the
installed plotly package, so the file opens offline. Optional PNG export goes through kaleido and a
local Chromium.

    report = build_report(WalkerParams(), duration=100.0)
    Path("report.html").write_text(render_html(report))
    write_pngs(report.figures, Path("figures"))      # PngExportUnavailable if no kaleido/Chromium

The numbers are also embedded as JSON (`<script type="application/json" id="report-numbers">`) and
the figures as `id="report-figures"`, so tests and scripts can read the file back exactly.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import walker_core
from walker_core import Trajectory, WalkerParams, simulate

from .figures import build_figures, stability_map_figure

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
    "star); green cells are stable (spectral radius < 1).",
}


class PngExportUnavailable(RuntimeError):
    """PNG export is not possible here (no kaleido, no Chromium, or the export failed)."""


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
def _plain(value: Any, compact: bool) -> Any:
    """JSON-ready copy: numpy arrays become lists, or (compact) base64 typed arrays for plotly.js;
    non-finite floats become None; complex numbers become [re, im]."""
    if isinstance(value, dict):
        return {str(k): _plain(v, compact) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v, compact) for v in value]
    if isinstance(value, np.ndarray):
        if compact and value.ndim == 1 and value.dtype.kind == "f":
            data = np.ascontiguousarray(value, dtype="<f4")
            return {"dtype": "f4", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}
        return _plain(value.tolist(), compact)
    if isinstance(value, np.generic):
        return _plain(value.item(), compact)
    if isinstance(value, complex):
        return [_plain(value.real, compact), _plain(value.imag, compact)]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


def _script_json(value: Any) -> str:
    """JSON safe inside a <script> element."""
    text = json.dumps(value, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _gait_dict(gait) -> dict[str, Any]:
    """`PeriodicGait.to_dict()` (eigenvalues as [{"re": .., "im": ..}, ..]), no trajectory."""
    return gait.to_dict(include_trajectory=False)


def numbers(report: Report) -> dict[str, Any]:
    """The report's numbers as plain data (what the JSON block in the HTML holds)."""
    conv = report.convergence
    return _plain(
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
    return {
        "touchdown_angles": np.asarray(smap.x_values, dtype=float),
        "stiffnesses": np.asarray(smap.y_values, dtype=float),
        "cells": int(rho.size),
        "stable_cells": int(np.sum(np.isfinite(rho) & (rho < 1.0))),
    }


# ----- HTML -----
def _fmt(value: float | None, unit: str = "", digits: int = 5) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, int) and not isinstance(value, bool):
        text = str(value)
    else:
        text = f"{value:.{digits}g}"
    return f"{text} {unit}".strip()


def _signed(value: float | None, unit: str) -> str:
    if value is None:
        return ""
    return f"{value:+.3g} {unit}".strip()


def _complex(z: complex) -> str:
    if abs(z.imag) < 1e-12:
        return f"{z.real:.6f}"
    return f"{z.real:.6f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.6f}i"


def _table(header: list[str], rows: list[list[str]], cls: str) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _comparison_html(report: Report) -> str:
    rows = []
    for r in report.comparison:
        rel = r.relative_difference
        rows.append([
            r.label,
            _fmt(r.assignment, r.unit) if r.assignment is not None else "",
            r.source,
            _fmt(r.ours, r.unit, 6),
            _signed(r.difference, r.unit) + (f" ({rel:+.2%})" if rel is not None else ""),
        ])  # fmt: skip
    return _table(["quantity", "assignment", "where the assignment has it", "ours",
                   "ours - assignment"], rows, "comparison")  # fmt: skip


def _energy_note(report: Report) -> str:
    if report.params != WalkerParams():
        return ""
    return (
        "<p>The assignment's 809.86 J is what its start gives with dx0 rounded to 1.05 m/s "
        "(0.5 m 1.05^2 + m g 0.97 + 0.5 k 0.03^2 = 809.856 J); E = 810 J starts at 1.051713 m/s. "
        "<code>walker report --energy 809.856</code> runs the assignment's own start.</p>"
    )


def _gaits_html(report: Report) -> str:
    esc = html.escape
    conv = report.convergence
    index = getattr(conv, "gait_index", None)
    after = getattr(conv, "converged_after_steps", None)
    if not report.gaits:
        verdict = "No periodic walking gait exists at these parameters."
    elif index is None:
        verdict = f"The {report.duration:g} s run does not converge to any of these gaits."
    else:
        g = report.gaits[index]
        kind = ("stable" if g.stable else "unstable") + (
            " symmetric" if g.symmetric else " asymmetric"
        )
        verdict = f"The {report.duration:g} s run converges to gait {index + 1} (the {kind} one)"
        verdict += f" after {after} steps." if after is not None else "."
    rows = []
    for k, g in enumerate(report.gaits):
        eig = [complex(z) for z in np.asarray(g.eigenvalues).ravel()]
        rows.append([
            str(k + 1) + (" (run converges here)" if k == index else ""),
            "symmetric" if g.symmetric else "asymmetric",
            f"{g.y:.6f}", f"{round(g.dy, 6) + 0.0:+.6f}", f"{g.dx:.6f}", f"{g.step_duration:.6f}",
            f"{g.step_length:.6f}", f"{g.mean_speed:.6f}",
            ", ".join(_complex(z) for z in eig), f"{g.spectral_radius:.6f}",
            "stable" if g.stable else "unstable",
        ])  # fmt: skip
    table = _table(["gait", "kind", "y at VLO (m)", "dy at VLO (m/s)", "dx at VLO (m/s)",
                    "step duration (s)", "step length (m)", "mean speed (m/s)",
                    "eigenvalues of the return map", "spectral radius",
                    "stability"], rows, "gaits") if rows else ""  # fmt: skip
    return f'<p class="verdict">{esc(verdict)}</p>{table}'


def _figure_block(key: str, report: Report) -> str:
    short = min(SHORT_WINDOW, report.duration)
    caption = CAPTIONS[key].format(short=f"{short:g} s", full=f"{report.duration:g} s")
    title = "Stability map" if key == "map" else f"Figure {key[3:]}"
    return (
        f'<figure class="plot"><div class="plotly" id="plot-{key}" data-figure="{key}"></div>'
        f"<figcaption><b>{title}.</b> {html.escape(caption)}</figcaption></figure>"
    )


_CSS = """
body{font:15px/1.45 system-ui,sans-serif;color:#222;margin:0;background:#fafafa}
main{max-width:1100px;margin:0 auto;padding:24px}
h1{font-size:1.6em;margin:.2em 0}h2{font-size:1.25em;margin-top:1.8em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;background:#fff;font-size:.92em}
th,td{border:1px solid #ddd;padding:4px 8px;text-align:left;vertical-align:top}
th{background:#f0f0f0}td:nth-child(n+2){font-variant-numeric:tabular-nums}
figure.plot{background:#fff;border:1px solid #e4e4e4;margin:1em 0;padding:8px}
.plotly{width:100%;height:460px}#plot-fig3{height:640px}#plot-map{height:520px}
figcaption{font-size:.9em;color:#444;padding:4px 8px}
.verdict{font-weight:600}.meta{color:#555;font-size:.9em}code{background:#eee;padding:0 3px}
"""

_JS = """
(function () {
  var figures = JSON.parse(document.getElementById("report-figures").textContent);
  document.querySelectorAll("div.plotly").forEach(function (div) {
    var fig = figures[div.dataset.figure];
    Plotly.newPlot(div, fig.data, fig.layout,
                   {responsive: true, displaylogo: false, toImageButtonOptions: {scale: 2}});
  });
})();
"""


def render_html(report: Report) -> str:
    """The report as one self-contained HTML document (plotly.js inlined)."""
    from plotly.offline import get_plotlyjs

    esc = html.escape
    p = report.params
    params_rows = [
        ["touchdown angle", f"{p.touchdown_angle:g} deg"],
        ["leg stiffness", f"{p.stiffness:g} N/m"],
        ["system energy", f"{p.energy:g} J"],
        ["mass", f"{p.mass:g} kg"],
        ["leg rest length", f"{p.rest_length:g} m"],
        ["gravity", f"{p.gravity:g} m/s^2"],
        ["duration", f"{report.duration:g} s, samples every {report.sample_dt:g} s"],
        ["start", "the assignment's: x = 0, y = 0.97 m, dy = 0, leg 1 in stance at x = 0"],
        ["outcome", f"{report.trajectory.status}, {report.trajectory.gait}"],
    ]
    command = (
        f"walker report --touchdown-angle {p.touchdown_angle:g} --stiffness {p.stiffness:g} "
        f"--energy {p.energy:g} --mass {p.mass:g} --rest-length {p.rest_length:g} "
        f"--gravity {p.gravity:g} --duration {report.duration:g}"
    )
    keys = [k for k in (*FIGURE_KEYS, "map") if k in report.figures]
    figures = _plain({k: report.figures[k] for k in keys}, compact=True)
    map_html = (
        _figure_block("map", report)
        if "map" in report.figures
        else "<p>The stability map was left out (--map-size 0).</p>"
    )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>Spring-mass walker report: {esc(f'{p.touchdown_angle:g} deg, {p.stiffness:g} N/m, {p.energy:g} J')}</title>",  # noqa: E501
        f'<meta name="generator" content="spring-mass-walker {esc(report.version)}">',
        f"<style>{_CSS}</style>",
        f"<script>{get_plotlyjs()}</script>",
        "</head><body><main>",
        "<h1>The spring-mass walker: the assignment reproduced</h1>",
        f'<p class="meta">spring-mass-walker {esc(report.version)}, {esc(report.created)}. '
        f"Reproduce with <code>{esc(command)}</code>.</p>",
        "<h2>Parameters</h2>",
        _table(["parameter", "value"], params_rows, "params"),
        "<h2>Our numbers beside the assignment's</h2>",
        "<p>The assignment (Simulink, tolerances 1e-6) reports the speeds of a 100 s run and reads "
        "the energy and the periods off its plots; ours come from the same run here "
        "(DOP853, tolerances 1e-12, exact event times).</p>",
        _comparison_html(report),
        _energy_note(report),
        "<h2>Periodic gaits and their stability</h2>",
        "<p>Fixed points of the step-to-step return map at vertical leg orientation (VLO); the "
        "eigenvalues are the step-to-step Floquet multipliers, a gait is stable when both lie "
        "inside the unit circle.</p>",
        _gaits_html(report),
        "<h2>Stability map</h2>",
        map_html,
        "<h2>The assignment's figures, rebuilt</h2>",
        *(_figure_block(k, report) for k in FIGURE_KEYS if k in report.figures),
        f'<script type="application/json" id="report-numbers">{_script_json(numbers(report))}'
        "</script>",
        f'<script type="application/json" id="report-figures">{_script_json(figures)}</script>',
        f"<script>{_JS}</script>",
        "</main></body></html>",
    ]
    return "\n".join(parts)


# ----- PNG -----
def find_chromium() -> str | None:
    """The Chromium kaleido would use (BROWSER_PATH or one on PATH); None if there is none.
    Never downloads a browser."""
    try:
        from choreographer.browsers.chromium import Chromium
    except ImportError:
        return None
    try:
        return Chromium.find_browser(skip_local=True)
    except Exception:  # noqa: BLE001 best effort: any failure means "not available"
        return None


def write_pngs(figures: dict[str, dict], directory: Path, scale: float = 2.0) -> list[Path]:
    """Each figure as DIRECTORY/<key>.png through kaleido; PngExportUnavailable says why not."""
    try:
        import kaleido  # noqa: F401
        import plotly.io as pio
    except ImportError as exc:
        raise PngExportUnavailable(f"kaleido is not installed ({exc})") from exc
    browser = find_chromium()
    if browser is None:
        raise PngExportUnavailable(
            "no Chromium found for kaleido (Debian: apt-get install chromium, or set BROWSER_PATH)"
        )
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PngExportUnavailable(f"cannot create {directory}: {exc.strerror}") from exc
    keys = list(figures)
    paths = [directory / f"{key}.png" for key in keys]
    sizes = {"fig3": (1000, 800), "map": (900, 650)}
    try:
        pio.write_images(
            [figures[k] for k in keys],
            paths,
            format="png",
            scale=scale,
            width=[sizes.get(k, (1000, 500))[0] for k in keys],
            height=[sizes.get(k, (1000, 500))[1] for k in keys],
        )
    except Exception as exc:  # noqa: BLE001 kaleido/Chromium failures are reported, not raised raw
        raise PngExportUnavailable(f"kaleido with {browser} failed: {exc}") from exc
    return paths
