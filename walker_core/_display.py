"""How results show in Jupyter and at the prompt: `_repr_html_` (compact HTML tables) and
`__repr__` (a few lines of text that fit one screen) for every result type.

Pure string building: numbers formatted here, every piece of text escaped with `html.escape`,
no web or notebook imports. The result classes call these through one-line methods; the
objects are read duck-typed (by attribute), so a new field or a new result type only needs a
function here. `text_*` functions give the plain repr, `html_*` the rich one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from html import escape
from typing import Any

import numpy as np

MAX_HTML_ROWS = 20  # gaits listed in a table before "... and N more"
MAX_TEXT_ROWS = 8  # gaits listed in a plain repr

STYLE = (
    "<style>.walker-result table{border-collapse:collapse;margin:0 1.2em .4em 0;"
    "font-size:12px}.walker-result th,.walker-result td{padding:1px 8px;text-align:right}"
    ".walker-result th{text-align:left;font-weight:600}"
    ".walker-result caption{text-align:left;font-weight:600;padding:2px 0}"
    ".walker-result .walker-row{display:flex;flex-wrap:wrap;align-items:flex-start}</style>"
)


# ----- numbers -----------------------------------------------------------------------------


def num(value: Any, unit: str = "", digits: int = 6) -> str:
    """A number with `digits` significant digits and its unit; "-" when missing or NaN."""
    if value is None:
        return "-"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        text = str(int(value))
    else:
        value = float(value)
        if not math.isfinite(value):
            return "-"
        text = f"{value:.{digits}g}"
    return f"{text} {unit}" if unit else text


def coord(value: Any, unit: str = "", sign: bool = False) -> str:
    """A VLO coordinate to 1e-6 (m or m/s): "0.968514", "+0.160419"; "0" below 5e-7."""
    if value is None or not math.isfinite(float(value)):
        return "-"
    value = float(value)
    text = "0" if abs(value) < 5e-7 else f"{value:{'+' if sign else ''}.6f}"
    return f"{text} {unit}" if unit else text


def eigenvalues(values: Sequence[complex], digits: int = 6) -> str:
    """As text: "a +- bi" for a complex-conjugate pair, "a, b" for two real multipliers."""
    values = [complex(v) for v in values]
    pair = len(values) == 2 and values[0].imag != 0.0
    if pair and abs(values[0] - values[1].conjugate()) < 1e-12:
        re, im = values[0].real, abs(values[0].imag)
        return f"{re:.{digits}f} +- {im:.{digits}f}i"
    return ", ".join(
        f"{v.real:.{digits}f}" if v.imag == 0.0 else f"{v.real:.{digits}f}{v.imag:+.{digits}f}i"
        for v in values
    )


def params_line(p: Any) -> str:
    """As text: "alpha 68 deg, k 10000 N/m, E 810 J" (m, l0, g when not 80, 1, 9.81)."""
    text = (
        f"alpha {num(p.touchdown_angle, 'deg')}, k {num(p.stiffness, 'N/m')}, "
        f"E {num(p.energy, 'J')}"
    )
    others = [(p.mass, 80.0, "m", "kg"), (p.rest_length, 1.0, "l0", "m"),
              (p.gravity, 9.81, "g", "m/s^2")]  # fmt: skip
    extra = [f"{name} {num(v, unit)}" for v, default, name, unit in others if v != default]
    return text + (f" ({', '.join(extra)})" if extra else "")


def params_rows(p: Any) -> list[tuple[str, str]]:
    return [
        ("touchdown angle", num(p.touchdown_angle, "deg")),
        ("stiffness", num(p.stiffness, "N/m")),
        ("energy", num(p.energy, "J")),
        ("mass", num(p.mass, "kg")),
        ("rest length", num(p.rest_length, "m")),
        ("gravity", num(p.gravity, "m/s^2")),
    ]


# ----- HTML pieces ---------------------------------------------------------------------------


def table(rows: Iterable[Sequence[Any]], header: Sequence[str] | None = None,
          caption: str | None = None) -> str:  # fmt: skip
    """An HTML table; every cell is text and is escaped. In two-column (label, value) tables
    without a header the first column is a row header."""
    out = ["<table>"]
    if caption:
        out.append(f"<caption>{escape(caption)}</caption>")
    if header:
        out.append("<tr>" + "".join(f'<th style="text-align:left">{escape(str(h))}</th>'
                                    for h in header) + "</tr>")  # fmt: skip
    for row in rows:
        cells = [escape(str(c)) for c in row]
        if header is None and len(cells) == 2:
            out.append(f'<tr><th style="text-align:left">{cells[0]}</th><td>{cells[1]}</td></tr>')
        else:
            out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</table>")
    return "".join(out)


def block(title: str, summary: str, *tables: str) -> str:
    """A titled result: one summary line, then tables side by side."""
    return (
        f'<div class="walker-result">{STYLE}<div><strong>{escape(title)}</strong> '
        f'{escape(summary)}</div><div class="walker-row">{"".join(tables)}</div></div>'
    )


def lines(*parts: str) -> str:
    return "\n".join(p for p in parts if p)


# ----- Trajectory ----------------------------------------------------------------------------


def _trajectory_summary(traj: Any) -> str:
    m = traj.metrics
    if traj.status == "completed":
        how = f"completed at t = {num(m.end_time, 's')}"
    else:
        how = f"{traj.status} at t = {num(m.end_time, 's', 4)}"
    return f"{traj.gait}, {how} ({m.steps} steps)"


def text_trajectory(traj: Any) -> str:
    m = traj.metrics
    return lines(
        f"Trajectory: {_trajectory_summary(traj)}",
        f"  params: {params_line(traj.params)}",
        f"  samples: {len(traj.t)} at sample_dt = {num(traj.sample_dt, 's')}; "
        f"{len(traj.events)} events; {len(traj.vlo.t)} VLO crossings",
        f"  speed: mean {num(m.mean_speed, 'm/s')}, max {num(m.max_speed, 'm/s')}; "
        f"step {num(m.mean_step_duration, 's')}, {num(m.mean_step_length, 'm')}",
        f"  double support {num(m.double_support_fraction, '', 4)}, "
        f"flight {num(m.flight_fraction, '', 4)}; energy drift {num(m.energy_drift, 'J', 3)}",
    )


def html_trajectory(traj: Any) -> str:
    m = traj.metrics
    result = [
        ("status", traj.status),
        ("gait", traj.gait),
        ("end time", num(m.end_time, "s")),
        ("steps (touchdowns)", num(m.steps)),
        ("samples", f"{len(traj.t)} at {num(traj.sample_dt, 's')}"),
        ("events", num(len(traj.events))),
        ("VLO crossings", num(len(traj.vlo.t))),
    ]
    metrics = [
        ("mean speed", num(m.mean_speed, "m/s")),
        ("max speed", num(m.max_speed, "m/s")),
        ("step duration", num(m.mean_step_duration, "s")),
        ("step length", num(m.mean_step_length, "m")),
        ("double support", num(m.double_support_fraction, "", 4)),
        ("flight", num(m.flight_fraction, "", 4)),
        ("energy drift", num(m.energy_drift, "J", 3)),
        ("peak vertical force leg 1", num(m.peak_vertical_force_leg_1, "body weights", 4)),
        ("peak vertical force leg 2", num(m.peak_vertical_force_leg_2, "body weights", 4)),
    ]
    return block(
        "Trajectory",
        _trajectory_summary(traj),
        table(params_rows(traj.params), caption="parameters"),
        table(result, caption="run"),
        table(metrics, caption="metrics"),
    )


# ----- periodic gaits -------------------------------------------------------------------------


def _gait_kind(g: Any) -> str:
    """In words: "stable asymmetric walking" (the `kind` when the gait has one, else walking)."""
    kind = getattr(g, "kind", None) or "walking"
    shape = "symmetric" if getattr(g, "symmetric", False) else "asymmetric"
    return f"{'stable' if g.stable else 'unstable'} {shape} {kind}"


def _section(g: Any) -> str:
    """Where the gait's state is taken: VLO (walking) or the flight apex (running)."""
    return "apex" if getattr(g, "kind", "walking") == "running" else "VLO"


def _gait_line(g: Any) -> str:
    where = (f"VLO y = {coord(g.y, 'm')}, dy = {coord(g.dy, 'm/s', sign=True)}"
             if _section(g) == "VLO" else f"apex y = {coord(g.y, 'm')}")  # fmt: skip
    return (
        f"{_gait_kind(g)}, rho = {num(g.spectral_radius)}: {where}; step "
        f"{num(g.step_duration, 's')}, {num(g.step_length, 'm')}; multipliers "
        f"{eigenvalues(g.eigenvalues)}"
    )


def text_gait(g: Any) -> str:
    return lines(
        f"PeriodicGait: {_gait_line(g)}",
        f"  params: {params_line(g.params)}",
    )


def html_gait(g: Any) -> str:
    at = _section(g)
    vlo = [
        (f"y at {at}", coord(g.y, "m")),
        (f"dy at {at}", coord(g.dy, "m/s", sign=True)),
        (f"dx at {at}", coord(g.dx, "m/s")),
        ("step duration", num(g.step_duration, "s")),
        ("step length", num(g.step_length, "m")),
        ("mean speed", num(g.mean_speed, "m/s")),
        ("double support", num(g.double_support_fraction, "", 4)),
        ("duty factor", num(getattr(g, "duty_factor", None), "", 4)),
        ("flight", num(getattr(g, "flight_fraction", None), "", 4)),
        ("peak vertical force", num(g.peak_vertical_force, "body weights", 4)),
    ]
    stability = [
        ("multipliers", eigenvalues(g.eigenvalues)),
        ("spectral radius", num(g.spectral_radius)),
        ("stable", num(bool(g.stable))),
        ("symmetric", num(bool(g.symmetric))),
        ("residual", num(g.residual, "", 3)),
    ]
    return block(
        "PeriodicGait",
        f"{_gait_kind(g)}, rho = {num(g.spectral_radius)}",
        table(params_rows(g.params), caption="parameters"),
        table(vlo, caption="gait"),
        table(stability, caption="stability"),
    )


def _gaits_summary(gaits: Sequence[Any], params: Any) -> str:
    n = len(gaits)
    stable = sum(1 for g in gaits if g.stable)
    where = f" at {params_line(params)}" if params is not None else ""
    if n == 0:
        return f"no periodic gait found{where}"
    return f"{n} periodic gait{'s' if n != 1 else ''}{where}, {stable} stable"


def text_gaits(gaits: Sequence[Any], params: Any) -> str:
    rows = [f"  {k + 1}. {_gait_line(g)}" for k, g in enumerate(gaits[:MAX_TEXT_ROWS])]
    more = len(gaits) - MAX_TEXT_ROWS
    return lines(
        f"Gaits: {_gaits_summary(gaits, params)}",
        *rows,
        f"  ... and {more} more" if more > 0 else "",
    )


def html_gaits(gaits: Sequence[Any], params: Any) -> str:
    header = ["gait", "kind", "section", "y (m)", "dy (m/s)", "step (s)", "step (m)",
              "speed (m/s)", "multipliers", "spectral radius"]  # fmt: skip
    rows = [
        [
            k + 1,
            _gait_kind(g),
            _section(g),
            coord(g.y),
            coord(g.dy, sign=True),
            num(g.step_duration),
            num(g.step_length),
            num(g.mean_speed),
            eigenvalues(g.eigenvalues),
            num(g.spectral_radius),
        ]  # fmt: skip
        for k, g in enumerate(gaits[:MAX_HTML_ROWS])
    ]
    more = len(gaits) - MAX_HTML_ROWS
    if more > 0:
        rows.append(["...", f"and {more} more", *[""] * (len(header) - 2)])
    body = table(rows, header=header) if rows else ""
    return block("Gaits", _gaits_summary(gaits, params), body)


# ----- convergence, basin ----------------------------------------------------------------------


def _convergence_summary(c: Any) -> str:
    if c.gait is None:
        return "no periodic gait to compare with (or the run has no VLO crossing)"
    rho = num(c.gait.spectral_radius, "", 4)
    which = f"gait {c.gait_index + 1} ({_gait_kind(c.gait)}, rho = {rho})"
    if c.converged:
        return f"converges to {which} after {c.converged_after_steps} steps"
    return f"does not converge; closest at the end: {which}"


def text_convergence(c: Any) -> str:
    last = num(c.distances[-1], "", 3) if len(c.distances) else "-"
    return lines(
        f"GaitConvergence: {_convergence_summary(c)}",
        f"  distance at the last of {len(c.distances)} VLO crossings: {last} "
        f"(tolerance {num(c.tolerance, '', 3)}, m and m/s)",
    )


def html_convergence(c: Any) -> str:
    d = np.asarray(c.distances, dtype=float)
    rows = [
        ("converged", num(bool(c.converged))),
        ("after steps", num(c.converged_after_steps)),
        ("gait", "-" if c.gait_index is None else f"{c.gait_index + 1} (index {c.gait_index})"),
        ("VLO crossings", num(len(d))),
        ("first distance", num(d[0], "", 3) if len(d) else "-"),
        ("last distance", num(d[-1], "", 3) if len(d) else "-"),
        ("tolerance", num(c.tolerance, "", 3)),
    ]
    tables = [table(rows, caption="convergence (distances in m and m/s)")]
    if c.gait is not None:
        g = c.gait
        rows = [
            (f"y at {_section(g)}", coord(g.y, "m")),
            (f"dy at {_section(g)}", coord(g.dy, "m/s", sign=True)),
            ("multipliers", eigenvalues(g.eigenvalues)),
            ("spectral radius", num(g.spectral_radius)),
        ]
        tables.append(table(rows, caption="gait"))
    return block("GaitConvergence", _convergence_summary(c), *tables)


def _basin_counts(b: Any) -> tuple[int, int, int]:
    steps = np.asarray(b.steps)
    return int((steps >= 0).sum()), int((steps == -1).sum()), int((steps == -2).sum())


def _basin_summary(b: Any) -> str:
    ok, failed, _ = _basin_counts(b)
    return (
        f"{100 * b.fraction:.1f} % of {ok + failed} valid VLO starts reach the gait within "
        f"{b.max_steps} steps"
    )


def _span(values: Any, unit: str) -> str:
    v = np.asarray(values, dtype=float)
    if not len(v):
        return "-"
    return f"{num(v[0], '', 5)} to {num(v[-1], unit, 5)} ({len(v)} values)"


def text_basin(b: Any) -> str:
    g = b.gait
    return lines(
        f"Basin: {_basin_summary(b)}",
        f"  gait: VLO y = {coord(g.y, 'm')}, dy = {coord(g.dy, 'm/s', sign=True)}; "
        f"params: {params_line(g.params)}",
        f"  grid: y {_span(b.y_values, 'm')} x dy {_span(b.dy_values, 'm/s')}; "
        f"tolerance {num(b.tolerance, '', 3)}",
    )


def html_basin(b: Any) -> str:
    ok, failed, invalid = _basin_counts(b)
    steps = np.asarray(b.steps)
    median = float(np.median(steps[steps >= 0])) if ok else math.nan
    rows = [
        ("fraction", f"{100 * b.fraction:.1f} %"),
        ("converge", num(ok)),
        ("do not converge", num(failed)),
        ("not a valid VLO state", num(invalid)),
        ("median steps to converge", num(median, "", 4)),
        ("max steps", num(b.max_steps)),
        ("tolerance", num(b.tolerance, "", 3)),
    ]
    grid = [
        ("y at VLO", _span(b.y_values, "m")),
        ("dy at VLO", _span(b.dy_values, "m/s")),
        ("gait y", coord(b.gait.y, "m")),
        ("gait dy", coord(b.gait.dy, "m/s", sign=True)),
    ]
    return block(
        "Basin",
        _basin_summary(b),
        table(rows, caption="starts"),
        table(grid, caption="grid"),
        table(params_rows(b.gait.params), caption="parameters"),
    )


# ----- stability map ---------------------------------------------------------------------------


def _map_counts(m: Any, names: Sequence[str]) -> list[tuple[str, int]]:
    cls = np.asarray(m.classification)
    return [(name, int((cls == k).sum())) for k, name in enumerate(names)]


def _map_axes(m: Any, units: dict[str, str]) -> str:
    ny, nx = m.shape
    return (
        f"{nx} x {ny} cells: {m.x_name} {_span(m.x_values, units.get(m.x_name, ''))} x "
        f"{m.y_name} {_span(m.y_values, units.get(m.y_name, ''))}"
    )


def _map_best(m: Any, units: dict[str, str], field: str = "spectral_radius",
              kind: str = "walking") -> str:  # fmt: skip
    """Where the smallest spectral radius of `field` (walking or running gaits) is."""
    if getattr(m, field, None) is None:
        return ""
    rho = np.asarray(getattr(m, field), dtype=float)
    if not np.isfinite(rho).any():
        return f"no periodic {kind} gait in any cell"
    i, j = np.unravel_index(int(np.nanargmin(rho)), rho.shape)
    return (
        f"smallest {kind} spectral radius {num(rho[i, j], '', 4)} at {m.x_name} = "
        f"{num(m.x_values[j], units.get(m.x_name, ''))}, {m.y_name} = "
        f"{num(m.y_values[i], units.get(m.y_name, ''))}"
    )


def _map_bests(m: Any, units: dict[str, str]) -> list[str]:
    """The best cell of each kind the map searched ("both", "walking" or "running")."""
    searched = getattr(m, "gaits", "walking")
    out = []
    if searched in ("both", "walking"):
        out.append(_map_best(m, units))
    if searched in ("both", "running"):
        out.append(_map_best(m, units, "running_spectral_radius", "running"))
    return [b for b in out if b]


def text_map(m: Any, names: Sequence[str], units: dict[str, str]) -> str:
    counts = ", ".join(f"{name} {n}" for name, n in _map_counts(m, names))
    return lines(
        f"StabilityMap: {_map_axes(m, units)}; {m.fixed_name} = "
        f"{num(m.fixed_value, units.get(m.fixed_name, ''))}",
        f"  cells: {counts}",
        *(f"  {best}" for best in _map_bests(m, units)),
    )


def html_map(m: Any, names: Sequence[str], units: dict[str, str]) -> str:
    ny, nx = m.shape
    counts = _map_counts(m, names)
    total = max(1, nx * ny)
    size = [
        (m.x_name, _span(m.x_values, units.get(m.x_name, ""))),
        (m.y_name, _span(m.y_values, units.get(m.y_name, ""))),
        (m.fixed_name + " (fixed)", num(m.fixed_value, units.get(m.fixed_name, ""))),
        ("gaits searched", str(getattr(m, "gaits", "walking"))),
        ("cells", num(nx * ny)),
    ]
    rows = [(name, n, f"{100 * n / total:.1f} %") for name, n in counts]
    return block(
        "StabilityMap",
        f"{nx} x {ny} at {m.fixed_name} = {num(m.fixed_value, units.get(m.fixed_name, ''))}; "
        + "; ".join(_map_bests(m, units)),
        table(size, caption="grid"),
        table(rows, header=["class", "cells", "share"], caption="cells by class"),
    )


# ----- robustness ------------------------------------------------------------------------------


def _outcome(o: Any) -> str:
    """ "fell after 29 steps (t = 13.7 s) at 0.006 m" for a RunOutcome."""
    if o is None:
        return "-"
    return f"{o.mode} after {o.steps} steps (t = {num(o.end_time, 's', 4)})"


def _limit_value(r: Any) -> str:
    if not math.isfinite(r.limit):
        return "- (the undisturbed gait does not survive)"
    return ("at least " if r.limit_censored else "") + num(r.limit, r.unit, 4)


def text_limit(r: Any) -> str:
    above = r.failure_above_limit
    settled = r.settled
    return lines(
        f"LimitResult {r.kind}: {_limit_value(r)} (resolution {num(r.resolution, r.unit, 3)}; "
        f"{r.runs} runs of {num(r.survival_time, 's')})",
        f"  just above: {_outcome(above)}" if above is not None else "",
        f"  survives again at {num(r.survives_again_at, r.unit, 4)}"
        if math.isfinite(r.survives_again_at) else "",
        f"  settles on a gait with rho = {num(settled.spectral_radius, '', 4)} after "
        f"{settled.recovery_steps} steps" if settled is not None else "",
    )  # fmt: skip


def _limit_rows(r: Any) -> list[tuple[str, str]]:
    settled = r.settled
    return [
        ("limit", _limit_value(r)),
        ("resolution", num(r.resolution, r.unit, 3)),
        ("just above the limit", _outcome(r.failure_above_limit)),
        ("first failing scan value", "-" if r.first_failure is None
         else f"{num(r.first_failure.size, r.unit, 4)}: {_outcome(r.first_failure)}"),
        ("survives again at", num(r.survives_again_at, r.unit, 4)),
        ("settled gait: spectral radius", "-" if settled is None
         else num(settled.spectral_radius, "", 4)),
        ("settled gait: recovery steps", "-" if settled is None else num(settled.recovery_steps)),
        ("runs", f"{r.runs} of {num(r.survival_time, 's')}"),
    ]  # fmt: skip


def html_limit(r: Any) -> str:
    return block("LimitResult", f"{r.kind}: {_limit_value(r)}", table(_limit_rows(r)))


PUSHES = ("forward", "backward", "up", "down")


def text_pushes(p: Any) -> str:
    rows = [f"  {name}: {_limit_value(getattr(p, name))}" for name in PUSHES]
    return lines("PushLimits (the largest push survived, m/s):", *rows)


def html_pushes(p: Any) -> str:
    rows = [
        (name, _limit_value(getattr(p, name)), _outcome(getattr(p, name).failure_above_limit))
        for name in PUSHES
    ]
    return block(
        "PushLimits",
        "the largest push survived in each direction",
        table(rows, header=["push", "limit", "just above the limit"]),
    )


def _rough_summary(r: Any) -> str:
    return (
        f"{100 * r.probability:.0f} % of {len(r.seeds)} rough grounds survived for "
        f"{num(r.survival_time, 's')} (roughness {num(r.roughness, 'm', 4)}, blocks "
        f"{num(r.block_width, 'm', 4)})"
    )


def text_rough(r: Any) -> str:
    q = r.steps_survived_quantiles()
    return lines(
        f"RoughGroundSurvival: {_rough_summary(r)}",
        f"  steps before failing (10 / 50 / 90 %): {' / '.join(num(v, '', 4) for v in q)}",
    )


def html_rough(r: Any) -> str:
    statuses: dict[str, int] = {}
    for s in r.status:
        statuses[s] = statuses.get(s, 0) + 1
    q = r.steps_survived_quantiles()
    rows = [
        ("survived", f"{int(np.sum(r.survived))} of {len(r.seeds)}"),
        ("steps before failing, 10 / 50 / 90 %", " / ".join(num(v, "", 4) for v in q)),
        *((f"status {name}", num(n)) for name, n in sorted(statuses.items())),
    ]
    return block("RoughGroundSurvival", _rough_summary(r), table(rows))


def _robustness_best(m: Any) -> str:
    h = np.asarray(m.max_step_down, dtype=float)
    if not np.isfinite(h).any():
        return "no stable gait in any cell"
    i, j = np.unravel_index(int(np.nanargmax(h)), h.shape)
    return (
        f"largest step down {num(h[i, j], 'm', 4)} at touchdown angle "
        f"{num(m.x_values[j], 'deg')}, stiffness {num(m.y_values[i], 'N/m')}"
    )


def text_robustness_map(m: Any, modes: Sequence[str]) -> str:
    ny, nx = m.shape
    stable = int(np.isfinite(np.asarray(m.max_step_down, dtype=float)).sum())
    counts = ", ".join(f"{name} {n}" for name, n in _mode_counts(m, modes) if n)
    return lines(
        f"RobustnessMap: {nx} x {ny} cells, touchdown angle {_span(m.x_values, 'deg')} x "
        f"stiffness {_span(m.y_values, 'N/m')}; energy = {num(m.energy, 'J')}",
        f"  {stable} cells with a stable gait; {_robustness_best(m)}",
        f"  how it fails just above the limit: {counts or '-'}",
    )


def _mode_counts(m: Any, modes: Sequence[str]) -> list[tuple[str, int]]:
    mode = np.asarray(m.failure_mode)
    return [(name, int((mode == k).sum())) for k, name in enumerate(modes)]


def html_robustness_map(m: Any, modes: Sequence[str]) -> str:
    ny, nx = m.shape
    h = np.asarray(m.max_step_down, dtype=float)
    grid = [
        ("touchdown angle", _span(m.x_values, "deg")),
        ("stiffness", _span(m.y_values, "N/m")),
        ("energy (fixed)", num(m.energy, "J")),
        ("cells", num(nx * ny)),
        ("cells with a stable gait", num(int(np.isfinite(h).sum()))),
        ("survival time", num(m.survival_time, "s")),
    ]
    return block(
        "RobustnessMap",
        f"{nx} x {ny} at E = {num(m.energy, 'J')}; {_robustness_best(m)}",
        table(grid, caption="grid"),
        table(_mode_counts(m, modes), header=["failure just above the limit", "cells"]),
    )


# ----- GaitBranch ----------------------------------------------------------------------------


def _branch_summary(b: Any) -> str:
    values = np.asarray(b.parameter_values, dtype=float)
    span = _span(values, b.unit) if len(values) else "-"
    stable = ", ".join(f"{num(lo, b.unit, 6)} to {num(hi, b.unit, 6)}"
                       for lo, hi in b.stable_intervals()) or "none"  # fmt: skip
    return f"period {b.period}, {len(values)} points along {b.parameter} {span}; stable {stable}"


def _bifurcation_rows(b: Any) -> list[tuple[str, str, str]]:
    return [(bif.kind, num(bif.parameter_value, b.unit, 8), eigenvalues(bif.multipliers))
            for bif in b.bifurcations]  # fmt: skip


def text_branch(b: Any) -> str:
    bifs = "; ".join(f"{k} at {v}" for k, v, _ in _bifurcation_rows(b)) or "none"
    ends = ", ".join(f"{e.reason}{' (' + e.outcome + ')' if e.outcome else ''} at "
                     f"{num(e.parameter_value, b.unit, 6)}" for e in b.ends)  # fmt: skip
    return lines(
        f"GaitBranch: {_branch_summary(b)}",
        f"  {params_line(b.base_params)}",
        f"  bifurcations: {bifs}",
        f"  ends: {ends}",
    )


def html_branch(b: Any) -> str:
    ends = [(e.reason, e.outcome or "-", num(e.parameter_value, b.unit, 6)) for e in b.ends]
    return block(
        "GaitBranch",
        _branch_summary(b),
        table(params_rows(b.base_params), caption="other parameters"),
        table(_bifurcation_rows(b), header=["bifurcation", b.parameter, "multipliers"]),
        table(ends, header=["end", "outcome", b.parameter]),
    )
