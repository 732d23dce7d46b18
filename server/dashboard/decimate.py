"""Per-pixel decimation of the dashboard's line traces, exact at the plot's resolution.

A line trace whose x never decreases (every time series, and the path y(x) of a walker going
forward) keeps, in each of `pixels` equal-width columns of its x range, the first, last,
lowest and highest sample (M4: Jugel et al., "M4: a visualization-oriented time series data
aggregation", VLDB 2014): drawn as a polyline at that width, it lights the same pixels as all
the samples, so peaks are never lost. Any other line trace (the phase plot) drops the samples
strictly inside a run of consecutive samples that fall in the same pixel cell of a
`pixels` x `pixels` grid over its own range: the polyline moves by less than a pixel. Marker
traces (touchdowns, gait points, the maximum) are never touched.
"""

from __future__ import annotations

import numpy as np

#: Decimation keys that a trace's sample arrays share (customdata holds sample times).
_PER_SAMPLE = ("x", "y", "customdata")


def m4_indices(x: np.ndarray, y: np.ndarray, pixels: int) -> np.ndarray:
    """Sorted indices of the first, last, min and max sample of y in each x pixel column."""
    n = len(x)
    if n <= 4 * pixels:
        return np.arange(n)
    x0, x1 = float(x[0]), float(x[-1])
    if not x1 > x0:
        return np.arange(n)
    col = np.minimum(((x - x0) * (pixels / (x1 - x0))).astype(np.int64), pixels - 1)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], n] - 1
    finite = np.isfinite(y)
    keep = [starts, ends, np.flatnonzero(~finite)]  # NaN gaps stay gaps
    y_lo = np.where(finite, y, np.inf)
    y_hi = np.where(finite, y, -np.inf)
    for values, reduce in ((y_lo, np.minimum), (y_hi, np.maximum)):
        best = reduce.reduceat(values, starts)
        hit = np.flatnonzero(values == np.repeat(best, ends - starts + 1))
        # the first hit of each column
        first = np.r_[True, col[hit][1:] != col[hit][:-1]]
        keep.append(hit[first])
    return np.unique(np.concatenate(keep))


def cell_indices(x: np.ndarray, y: np.ndarray, pixels: int) -> np.ndarray:
    """Indices of a 2-D polyline that keep the first and last sample of each run of samples in
    one pixel cell (pixels x pixels cells over the finite range of x and y)."""
    n = len(x)
    finite = np.isfinite(x) & np.isfinite(y)
    if n <= 2 or not finite.any():
        return np.arange(n)

    def cells(v: np.ndarray) -> np.ndarray:
        lo, hi = float(np.min(v[finite])), float(np.max(v[finite]))
        scale = pixels / (hi - lo) if hi > lo else 0.0
        return np.where(finite, np.minimum((v - lo) * scale, pixels - 1), -1).astype(np.int64)

    cell = cells(x) * (pixels + 1) + cells(y)
    change = np.r_[True, cell[1:] != cell[:-1]]
    first = np.flatnonzero(change)
    last = np.r_[first[1:], n] - 1
    return np.unique(np.concatenate([first, last, np.flatnonzero(~finite)]))


def decimate_trace(trace: dict, pixels: int) -> dict:
    """The trace with its samples decimated for a plot `pixels` wide (a copy; see module doc)."""
    if trace.get("type", "scatter") != "scatter" or "lines" not in trace.get("mode", "lines"):
        return trace
    x, y = trace.get("x"), trace.get("y")
    if not isinstance(x, np.ndarray) or not isinstance(y, np.ndarray) or len(x) != len(y):
        return trace
    x64, y64 = x.astype(np.float64), y.astype(np.float64)
    if len(x) > 1 and np.all(np.diff(x64) >= 0):
        idx = m4_indices(x64, y64, pixels)
    else:
        idx = cell_indices(x64, y64, pixels)
    if len(idx) == len(x):
        return trace
    out = dict(trace)
    for key in _PER_SAMPLE:
        values = trace.get(key)
        if isinstance(values, np.ndarray) and len(values) == len(x):
            out[key] = values[idx]
    return out


def decimate_figure(fig: dict, pixels: int) -> dict:
    """A figure whose line traces are decimated for plots `pixels` wide."""
    return {**fig, "data": [decimate_trace(tr, pixels) for tr in fig["data"]]}
