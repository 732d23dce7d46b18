"""`walker report`: one self-contained HTML file that reproduces the assignment from a fresh run.

`build`: the run, the numbers beside the assignment's, gaits, a stability map around the point,
figures (from `server.figures`, shared with the dashboard); `html`: `render_html` (plotly.js
inlined, opens offline); `png`: optional PNG export through kaleido and a local Chromium. Imports
only `server.figures` and `walker_core`.

    report = build_report(WalkerParams(), duration=100.0)
    Path("report.html").write_text(render_html(report))
    write_pngs(report.figures, Path("figures"))      # PngExportUnavailable if no kaleido/Chromium

The numbers are also embedded as JSON (`<script type="application/json" id="report-numbers">`) and
the figures as `id="report-figures"`, so tests and scripts can read the file back exactly.
"""

from .build import MAX_MAP_SIZE, Report, build_report, numbers
from .html import render_html
from .png import PngExportUnavailable, find_chromium, write_pngs

__all__ = [
    "MAX_MAP_SIZE",
    "PngExportUnavailable",
    "Report",
    "build_report",
    "find_chromium",
    "numbers",
    "render_html",
    "write_pngs",
]
