"""The report as one self-contained HTML document (`render_html`; plotly.js inlined)."""

from __future__ import annotations

import html

import numpy as np

from walker_core import WalkerParams

from .build import CAPTIONS, FIGURE_KEYS, SHORT_WINDOW, Report, json_ready, numbers, script_json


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
    walking = [(k, g) for k, g in enumerate(report.gaits) if g.kind == "walking"]
    if not walking:
        verdict = "No periodic walking gait exists at these parameters."
    elif index is None:
        verdict = f"The {report.duration:g} s run does not converge to any of these gaits."
    else:
        g = report.gaits[index]
        kind = ("stable" if g.stable else "unstable") + (
            " symmetric" if g.symmetric else " asymmetric"
        )
        verdict = (
            f"The {report.duration:g} s run converges to gait {index + 1} (the {kind} {g.kind} one)"
        )
        verdict += f" after {after} steps." if after is not None else "."
    rows = []
    for k, g in walking:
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


def running_section(report: Report) -> str:
    """The running gaits (flight-apex return map), or '' when the parameters allow no running
    (no flight apex above the touchdown height: E <= m g l0 sin(alpha))."""
    p = report.params
    if p.energy <= p.body_weight * p.touchdown_height:
        return ""
    running = [(k, g) for k, g in enumerate(report.gaits) if g.kind == "running"]
    intro = (
        "<h2>Running gaits</h2><p>Fixed points of the return map from one flight apex (both legs "
        "off the ground) to the next: at fixed energy the apex height y alone, searched over "
        f"{p.touchdown_height:.4f} m &lt; y &lt; E / (m g) = {p.energy / p.body_weight:.4f} m. "
        "The one multiplier is the slope of that map; a gait is stable when its modulus is "
        "below 1.</p>"
    )
    if not running:
        return intro + '<p class="verdict">No periodic running gait exists at these parameters.</p>'
    rows = []
    for k, g in running:
        rows.append([
            str(k + 1), f"{g.y:.6f}", f"{g.dx:.6f}", f"{g.step_duration:.6f}",
            f"{g.step_length:.6f}", f"{g.mean_speed:.6f}", f"{g.duty_factor:.4f}",
            f"{g.flight_fraction:.4f}", f"{g.peak_vertical_force:.3f}",
            f"{g.eigenvalues[0].real:+.6f}", "stable" if g.stable else "unstable",
        ])  # fmt: skip
    stable = [g for _, g in running if g.stable]
    verdict = f"{len(running)} running gait(s), {len(stable)} stable" + (
        f": stable running at {stable[0].mean_speed:.3f} m/s." if stable else "."
    )
    table = _table(["gait", "apex y (m)", "apex dx (m/s)", "step duration (s)",
                    "step length (m)", "mean speed (m/s)", "duty factor", "flight fraction",
                    "peak force (bw)", "multiplier", "stability"], rows, "running")  # fmt: skip
    return intro + f'<p class="verdict">{html.escape(verdict)}</p>{table}'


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
    figures = json_ready({k: report.figures[k] for k in keys}, compact=True)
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
        "<h2>Periodic walking gaits and their stability</h2>",
        "<p>Fixed points of the step-to-step return map at vertical leg orientation (VLO); the "
        "eigenvalues are the step-to-step Floquet multipliers, a gait is stable when both lie "
        "inside the unit circle.</p>",
        _gaits_html(report),
        running_section(report),
        "<h2>Stability map</h2>",
        map_html,
        "<h2>The assignment's figures, rebuilt</h2>",
        *(_figure_block(k, report) for k in FIGURE_KEYS if k in report.figures),
        f'<script type="application/json" id="report-numbers">{script_json(numbers(report))}'
        "</script>",
        f'<script type="application/json" id="report-figures">{script_json(figures)}</script>',
        f"<script>{_JS}</script>",
        "</main></body></html>",
    ]
    return "\n".join(parts)
