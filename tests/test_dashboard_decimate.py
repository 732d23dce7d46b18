"""Per-pixel decimation of the dashboard's line traces (server/dashboard/decimate.py): exact at
the plot's resolution (same pixels lit as with every sample), peaks and markers kept, and the
`px` parameter of the figure routes."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from asgi_lifespan import LifespanManager

from server import figures
from server.app import create_app
from server.dashboard.decimate import cell_indices, decimate_figure, m4_indices
from walker_core import WalkerParams, simulate

BODY = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0, "duration": 10.0}


def _raster(x, y, width: int, height: int, x_range, y_range) -> set[tuple[int, int]]:
    """Pixels (column, row) a polyline crosses on a width x height grid (dense sampling of every
    segment: far finer than a pixel)."""
    (x0, x1), (y0, y1) = x_range, y_range
    px = (np.asarray(x, float) - x0) / (x1 - x0) * width
    py = (np.asarray(y, float) - y0) / (y1 - y0) * height
    s = np.linspace(0.0, 1.0, 400)[:, None]
    xs = (px[:-1] + s * (px[1:] - px[:-1])).ravel()
    ys = (py[:-1] + s * (py[1:] - py[:-1])).ravel()
    cols = np.minimum(xs.astype(int), width - 1)
    rows = np.minimum(ys.astype(int), height - 1)
    return set(zip(cols.tolist(), rows.tolist(), strict=True))


@pytest.mark.parametrize("seed", range(5))
def test_m4_lights_the_same_pixels_as_every_sample(seed):
    rng = np.random.default_rng(seed)
    n, width, height = 20_000, 300, 200
    x = np.linspace(0.0, 10.0, n)
    y = np.cumsum(rng.normal(size=n)) + 40 * np.sin(x * 7)  # a walk with sharp peaks
    idx = m4_indices(x, y, width)
    assert len(idx) <= 4 * width < n / 10
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    span = ((x[0], x[-1]), (y.min(), y.max()))
    assert _raster(x[idx], y[idx], width, height, *span) == _raster(x, y, width, height, *span)
    assert y[idx].max() == y.max() and y[idx].min() == y.min()


def test_m4_keeps_nan_gaps_and_leaves_short_series_alone():
    x = np.linspace(0, 1, 5000)
    y = np.sin(40 * x)
    y[1000:1200] = np.nan
    idx = m4_indices(x, y, 100)
    assert np.isnan(y[idx]).sum() == 200
    assert len(m4_indices(x[:300], y[:300], 100)) == 300  # <= 4 per column: all kept


def test_cell_decimation_of_a_curve_moves_it_by_less_than_a_pixel():
    t = np.linspace(0.0, 40 * np.pi, 40_001)  # 20 loops of one closed curve, dense
    x, y = np.cos(t), 0.5 * np.sin(t)
    idx = cell_indices(x, y, 50)
    assert len(idx) < len(t) / 4
    # every dropped sample lies in the pixel cell of a kept neighbour run
    cell = lambda v, lo, hi: np.minimum(((v - lo) / (hi - lo) * 50).astype(int), 49)  # noqa: E731
    cx, cy = cell(x, -1, 1), cell(y, -0.5, 0.5)
    kept = np.zeros(len(t), bool)
    kept[idx] = True
    runs = np.r_[True, (cx[1:] != cx[:-1]) | (cy[1:] != cy[:-1])]
    assert kept[runs].all()  # the first sample of every run is kept


def test_figures_decimated_keep_peaks_markers_and_sample_times():
    traj = simulate(WalkerParams(), 100.0, 0.005)
    full = figures.build_figures(traj)
    small = {k: decimate_figure(f, 400) for k, f in full.items()}
    speed, speed_full = small["fig4"]["data"][0], full["fig4"]["data"][0]
    assert len(speed["x"]) <= 1600 < len(speed_full["x"])
    assert speed["y"].max() == speed_full["y"].max() and speed["y"].min() == speed_full["y"].min()
    for key in full:
        for tr_small, tr_full in zip(small[key]["data"], full[key]["data"], strict=True):
            if tr_full.get("mode") == "markers":
                assert tr_small is tr_full  # touchdowns, gait points, the maximum: untouched
            if isinstance(tr_full.get("customdata"), np.ndarray) and "lines" in tr_full["mode"]:
                # the seek time of each kept sample is still its own
                t = np.asarray(tr_full["customdata"])
                pos = np.searchsorted(t, tr_small["customdata"])
                np.testing.assert_array_equal(t[pos], tr_small["customdata"])
                np.testing.assert_array_equal(np.asarray(tr_full["x"])[pos], tr_small["x"])


@pytest.fixture(scope="module")
def anyio_backend():
    return "asyncio"


@pytest.mark.anyio
async def test_figures_route_decimates_to_the_pixels_asked_and_checks_them():
    app = create_app()
    async with LifespanManager(app, startup_timeout=60, shutdown_timeout=60):
        transport = httpx.ASGITransport(app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t", timeout=60) as c:
            body = {**BODY, "duration": 60.0}
            wide = (await c.post("/api/figures?px=4000", json=body)).json()
            narrow = (await c.post("/api/figures?px=300", json=body)).json()
            bad = await c.post("/api/figures?px=10", json=body)
    n_wide = len(wide["figures"]["fig4"]["data"][0]["x"])
    n_narrow = len(narrow["figures"]["fig4"]["data"][0]["x"])
    assert n_narrow < n_wide / 4
    assert bad.status_code == 422 and "px" in bad.text
