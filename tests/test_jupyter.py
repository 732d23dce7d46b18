"""Jupyter: the displays (`__repr__`, `_repr_html_`), the pandas / xarray tables, `Gaits` as a
list, `server.notebook` (plotly Figures from `server.figures`, the inline 3D view), and that
`walker_core` imports and works without plotly, pandas, xarray, IPython or the web stack."""

from __future__ import annotations

import dataclasses
import html
import json
import pickle
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import walker_core as wc
from walker_core import _display

P = wc.WalkerParams()


@pytest.fixture(scope="module")
def run():
    return wc.simulate(P, 10.0)


@pytest.fixture(scope="module")
def gaits():
    return wc.find_gaits(P)


@pytest.fixture(scope="module")
def small_map():
    return wc.stability_map(810.0, [66.0, 68.0, 70.0], [8_000.0, 10_000.0], workers=1)


def synthetic_map() -> wc.StabilityMap:
    """A 2 x 3 map holding every class, with known counts (1, 1, 1, 2, 1)."""
    cls = np.array([[0, 1, 2], [3, 3, 4]], dtype=np.int8)
    nan = np.full((2, 3), np.nan)
    rho = np.array([[0.5, np.nan, 0.9], [1.2, 1.5, np.nan]])
    rho_running = np.array([[np.nan, 0.7, 0.8], [np.nan, 2.0, np.nan]])
    count = np.array([[1, 0, 1], [1, 1, 0]], dtype=np.int16)
    return wc.StabilityMap(
        x_name="touchdown_angle", y_name="stiffness", x_values=np.array([66.0, 68.0, 70.0]),
        y_values=np.array([9_000.0, 11_000.0]), fixed_name="energy", fixed_value=816.0,
        spectral_radius=rho, n_gaits=count, n_stable=np.where(rho < 1, 1, 0).astype(np.int16),
        stable_speed=nan, stable_step_duration=nan, running_spectral_radius=rho_running,
        n_running=np.isfinite(rho_running).astype(np.int16),
        n_stable_running=np.where(rho_running < 1, 1, 0).astype(np.int16), running_speed=nan,
        running_step_duration=nan, classification=cls, base_params=P.replace(energy=816.0),
    )  # fmt: skip


def fits_one_screen(text: str) -> None:
    rows = text.splitlines()
    assert 1 <= len(rows) <= 12, text
    assert max(len(r) for r in rows) <= 160, text


def cells(html_text: str) -> list[str]:
    """The text of every table cell (th and td), unescaped."""
    return [html.unescape(c) for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", html_text)]


# ----- displays --------------------------------------------------------------------------------


def test_trajectory_repr_and_html(run):
    text = repr(run)
    fits_one_screen(text)
    assert "walking, completed at t = 10 s" in text
    assert f"{run.metrics.mean_speed:.6g} m/s" in text
    assert "ndarray" not in text and "array(" not in text  # not the dataclass repr
    page = run._repr_html_()
    got = dict(zip(cells(page)[::2], cells(page)[1::2], strict=False))
    assert got["status"] == "completed" and got["gait"] == "walking"
    assert got["steps (touchdowns)"] == str(run.metrics.steps)
    assert got["mean speed"] == f"{run.metrics.mean_speed:.6g} m/s"
    assert got["touchdown angle"] == "68 deg" and got["stiffness"] == "10000 N/m"
    assert got["samples"] == f"{len(run.t)} at 0.001 s"


def test_a_fall_shows_when_and_how(run):
    fell = wc.simulate(P.replace(touchdown_angle=75.0), 10.0)
    assert fell.status == "fell"
    assert f"fell at t = {fell.metrics.end_time:.4g} s" in repr(fell)
    assert "fell" in fell._repr_html_()


def test_html_escapes_every_value(run):
    evil = dataclasses.replace(run, status="<script>alert(1)</script>", gait="a&b")
    page = evil._repr_html_()
    assert "<script>alert" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "a&amp;b" in page


def test_gaits_display_lists_each_gait_with_its_multipliers(gaits):
    text = repr(gaits)
    fits_one_screen(text)
    head = text.splitlines()[0]
    assert head == ("Gaits: 3 periodic gaits at alpha 68 deg, k 10000 N/m, E 810 J, 1 stable")
    page = gaits._repr_html_()
    table_cells = cells(page)
    for g in gaits:
        assert _display.eigenvalues(g.eigenvalues) in table_cells
        assert f"{g.spectral_radius:.6g}" in table_cells
    # the stable gait's complex pair, as in the README table
    assert "0.834217 +- 0.323919i" in table_cells
    assert "1.257037, 0.533984" in table_cells  # a real pair
    assert "0" in table_cells  # dy of a symmetric gait, not -9e-11


def test_single_gait_convergence_and_basin_displays(run, gaits):
    g = gaits[0]
    fits_one_screen(repr(g))
    assert "stable asymmetric walking, rho = 0.894897" in repr(g)
    assert "0.968514 m" in cells(g._repr_html_())
    conv = wc.gait_of(wc.simulate(P, 100.0), gaits)
    fits_one_screen(repr(conv))
    assert f"converges to gait 1 (stable asymmetric walking, rho = 0.8949) after " \
           f"{conv.converged_after_steps} steps" in repr(conv)  # fmt: skip
    assert "does not converge" in repr(wc.gait_of(run, gaits))  # 10 s: not yet within 1e-6
    basin = wc.basin_of_attraction(P, g, n=5, max_steps=30)
    fits_one_screen(repr(basin))
    got = dict(zip(cells(basin._repr_html_())[::2], cells(basin._repr_html_())[1::2],
                   strict=False))  # fmt: skip
    assert got["converge"] == str(int((basin.steps >= 0).sum()))
    assert got["fraction"] == f"{100 * basin.fraction:.1f} %"


def test_no_gait_display():
    none = wc.find_gaits(wc.WalkerParams(touchdown_angle=60.0, stiffness=30000.0, energy=816.0))
    assert none == []
    assert repr(none).startswith("Gaits: no periodic gait found at alpha 60 deg")
    assert "no periodic gait found" in none._repr_html_()
    conv = wc.gait_of(wc.simulate(P, 1.0), none)
    assert "no periodic gait" in repr(conv)


def test_map_display_counts_every_class():
    m = synthetic_map()
    text = repr(m)
    fits_one_screen(text)
    assert "3 x 2 cells" in text
    assert "stable_walking 1, stable_running 1, both_stable 1, only_unstable 2, none 1" in text
    assert "smallest walking spectral radius 0.5 at touchdown_angle = 66 deg, stiffness" in text
    assert "smallest running spectral radius 0.7 at touchdown_angle = 68 deg" in text
    c = cells(m._repr_html_())
    for name, n in zip(wc.CLASSIFICATIONS, (1, 1, 1, 2, 1), strict=True):
        i = c.index(name)
        assert c[i + 1] == str(n)


def test_small_real_map_display(small_map):
    counts = np.bincount(small_map.classification.ravel(), minlength=len(wc.CLASSIFICATIONS))
    text = repr(small_map)
    for name, n in zip(wc.CLASSIFICATIONS, counts, strict=True):
        assert f"{name} {n}" in text


# ----- Gaits is still the list it was --------------------------------------------------------


def test_gaits_behaves_like_the_list_it_was(gaits):
    assert isinstance(gaits, list) and isinstance(gaits, wc.Gaits)
    assert gaits == list(gaits) and list(gaits) == gaits
    assert gaits.params == P
    head = gaits[:2]
    assert isinstance(head, wc.Gaits) and head.params == P and len(head) == 2
    assert gaits[0] is list(gaits)[0]
    assert [g.stable for g in gaits.stable] == [True]
    back = pickle.loads(pickle.dumps(gaits))
    assert isinstance(back, wc.Gaits) and back.params == P and back == gaits
    json.dumps([g.to_dict() for g in gaits])


# ----- tables ----------------------------------------------------------------------------------


def test_trajectory_to_pandas(run):
    df = run.to_pandas()
    assert len(df) == len(run.t)
    for name in ("t_s", "x_m", "dx_m_per_s", "leg1_force_y_N", "leg2_in_contact", "energy_total_J"):
        assert name in df.columns, name
    np.testing.assert_array_equal(df["dx_m_per_s"].to_numpy(), run.dx)
    np.testing.assert_array_equal(df["leg2_foot_x_m"].to_numpy(), run.legs[1].foot_x)
    assert list(df["phase"].astype(str)) == run.phase_names
    assert df.attrs["status"] == "completed" and df.attrs["params"]["stiffness"] == 10_000.0
    assert len(df.columns) == len(run.columns())
    df.loc[0, "x_m"] = 99.0  # a copy: the trajectory's read-only arrays are untouched
    assert run.x[0] == 0.0
    ev = run.events_to_pandas()
    assert len(ev) == len(run.events)
    assert list(ev["kind"].astype(str)) == [e.kind for e in run.events]
    np.testing.assert_array_equal(ev["t_s"].to_numpy(), [e.t for e in run.events])


def test_gaits_to_pandas(gaits):
    df = gaits.to_pandas()
    assert list(df.index) == [1, 2, 3] and df.index.name == "gait"
    np.testing.assert_array_equal(df["spectral_radius"], [g.spectral_radius for g in gaits])
    assert df["multiplier_1"].iloc[0] == gaits[0].eigenvalues[0]
    assert df.attrs["params"]["touchdown_angle"] == 68.0


def test_map_to_pandas_and_xarray():
    m = synthetic_map()
    df = m.to_pandas()
    assert df.index.names == ["touchdown_angle_deg", "stiffness_N_per_m"] and len(df) == 6
    assert df.loc[(66.0, 11_000.0), "spectral_radius"] == 1.2
    assert df.loc[(68.0, 9_000.0), "running_spectral_radius"] == 0.7
    assert str(df.loc[(70.0, 11_000.0), "classification"]) == "none"
    assert df["classification"].value_counts()["only_unstable"] == 2
    assert df.attrs["fixed_value"] == 816.0
    ds = m.to_xarray()
    assert ds["spectral_radius"].dims == ("stiffness", "touchdown_angle")
    assert float(ds["spectral_radius"].sel(touchdown_angle=70.0, stiffness=9_000.0)) == 0.9
    assert str(ds["classification_name"].sel(touchdown_angle=70.0, stiffness=9_000.0).item()) \
        == "both_stable"  # fmt: skip
    assert ds["stiffness"].attrs["units"] == "N/m" and ds.attrs["fixed_name"] == "energy"
    np.testing.assert_array_equal(ds["n_gaits"].to_numpy(), m.n_gaits)


@pytest.mark.parametrize(
    ("module", "call"),
    [
        ("pandas", lambda r, m: r.to_pandas()),
        ("pandas", lambda r, m: m.to_pandas()),
        ("xarray", lambda r, m: m.to_xarray()),
    ],  # fmt: skip
)
def test_a_missing_table_library_says_what_to_install(monkeypatch, run, module, call):
    monkeypatch.setitem(sys.modules, module, None)  # import pandas / xarray now fails
    with pytest.raises(ImportError, match=rf"needs {module}, which is not installed: pip install"):
        call(run, synthetic_map())


# ----- walker_core without the optional stack --------------------------------------------------


BLOCKED = ("plotly", "pandas", "xarray", "IPython", "ipykernel", "fastapi", "viser", "server")


def test_walker_core_imports_and_displays_without_plotly_or_pandas():
    code = textwrap.dedent(f"""
        import importlib.abc, sys
        BLOCKED = {BLOCKED!r}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked by the test: {{name}}")
        sys.meta_path.insert(0, Block())
        import walker_core as wc
        traj = wc.simulate(wc.WalkerParams(), 1.0)
        assert "Trajectory" in repr(traj) and "<table>" in traj._repr_html_()
        try:
            traj.to_pandas()
        except ImportError as exc:
            assert "pip install" in str(exc), exc
        else:
            raise AssertionError("to_pandas worked with pandas blocked")
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        assert not loaded, loaded
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


# ----- server.notebook -------------------------------------------------------------------------


def test_figures_are_plotly_figures_of_the_shared_dicts(run, gaits):
    import plotly.graph_objects as go

    from server import figures, notebook

    figs = notebook.figures(run, gaits)
    dicts = figures.build_figures(run, gaits=gaits, convergence=wc.gait_of(run, gaits))
    assert list(figs) == [f"fig{k}" for k in range(3, 10)] == list(dicts)
    for key, fig in figs.items():
        assert isinstance(fig, go.Figure)
        assert [t.name for t in fig.data] == [t.get("name") for t in dicts[key]["data"]], key
        assert fig.layout.title.text == dicts[key]["layout"]["title"]["text"]
        np.testing.assert_allclose(np.asarray(fig.data[0].x, dtype=float),
                                   np.asarray(dicts[key]["data"][0]["x"], dtype=float))  # fmt: skip
    assert figs["fig3"].layout.height == 640 and figs["fig4"].layout.height == 420
    names = [t.name for t in figs["fig7"].data]
    assert any(n.startswith("limit cycle") for n in names)
    marked = [
        t.meta["gait"] for t in figs["fig7"].data if isinstance(t.meta, dict) and "gait" in t.meta
    ]
    assert sorted(marked) == list(range(1, len(gaits) + 1))  # each gait's VLO point, once
    with pytest.raises(ValueError, match="traj must be a walker_core.Trajectory, got dict"):
        notebook.figures({"t": [0.0]})
    plain = notebook.figures(run)  # no gaits: Figure 7 shows the run's last step
    assert "last step of the run" in [t.name for t in plain["fig7"].data]


def test_report_figures_are_the_reports():
    import plotly.graph_objects as go

    from server import notebook

    figs = notebook.report_figures(P, duration=20.0, map_size=3)
    assert list(figs) == [f"fig{k}" for k in range(3, 10)] + ["map"]
    assert all(isinstance(f, go.Figure) for f in figs.values())
    # as in the assignment and the report: Figures 3, 5 and 6 over the first 10 s, 4 over all
    assert max(figs["fig3"].data[-1].x) == pytest.approx(10.0)
    assert max(figs["fig5"].data[0].x) == pytest.approx(10.0)
    assert max(figs["fig4"].data[0].x) == pytest.approx(20.0)
    assert figs["map"].data[-1].name == "current parameters"
    with pytest.raises(ValueError, match="map_size"):
        notebook.report_figures(P, map_size=1)


def test_stability_map_figure(small_map):
    import plotly.graph_objects as go

    from server import notebook

    fig = notebook.stability_map_figure(small_map, marker=(68.0, 10.0))
    assert isinstance(fig, go.Figure)
    assert fig.data[0].type == "heatmap" and fig.data[-1].name == "current parameters"
    np.testing.assert_allclose(np.asarray(fig.data[0].y, dtype=float), [8.0, 10.0])  # kN/m


def test_show_3d_is_the_dashboard_export_inline_and_offline(monkeypatch):
    from server import notebook
    from server.dashboard import sessions

    short = wc.simulate(P, 1.0)
    shown = notebook.show_3d(short, height=300)
    page = shown._repr_html_()
    m = re.search(r'<iframe srcdoc="([^"]*)" width="100%" height="300"', page)
    assert m, page[:300]
    document = html.unescape(m.group(1))
    assert document.startswith("<!doctype html>") and "window.__VISER_EMBED_DATA__" in document
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", document)  # nothing fetched
    with pytest.raises(ValueError, match="height = 5 is out of range"):
        notebook.show_3d(short, height=5)

    # the dashboard's own export (with its limits), not a copy of it
    monkeypatch.setattr(
        sessions, "_export_html", lambda traj, cancel: f"<p>export of {traj.duration} s</p>"
    )
    assert 'srcdoc="&lt;p&gt;export of 1.0 s&lt;/p&gt;"' in notebook.show_3d(short).data


# ----- robustness results ---------------------------------------------------------------------


def _outcome(size, survived=False, mode="fell", steps=7, end=3.25):
    return wc.RunOutcome(size=size, survived=survived, status=mode.split("_")[-1], mode=mode,
                         steps=steps, end_time=end)  # fmt: skip


def _limit(kind="step_down", unit="m", limit=0.00575, censored=False):
    return wc.LimitResult(
        kind=kind, unit=unit, limit=limit, resolution=1e-4, limit_censored=censored,
        first_failure=_outcome(0.006), survives_again_at=float("nan"),
        failure_above_limit=_outcome(0.0058, mode="flight_then_reversed", steps=50, end=23.7),
        settled=None, scan=(_outcome(0.0, True), _outcome(0.006)), runs=25, survival_time=60.0,
    )  # fmt: skip


def test_robustness_displays():
    r = _limit()
    fits_one_screen(repr(r))
    assert repr(r).startswith("LimitResult step_down: 0.00575 m (resolution 0.0001 m; 25 runs")
    assert "flight_then_reversed after 50 steps (t = 23.7 s)" in repr(r)
    got = dict(zip(cells(r._repr_html_())[::2], cells(r._repr_html_())[1::2], strict=False))
    assert got["limit"] == "0.00575 m" and got["runs"] == "25 of 60 s"
    assert "at least 0.02 m" in repr(_limit(limit=0.02, censored=True))
    assert "does not survive" in repr(_limit(limit=float("nan")))
    pushes = wc.PushLimits(*(_limit(f"push_{d}", "m/s", v) for d, v in
                             (("forward", 0.049), ("backward", 0.022), ("up", 0.19),
                              ("down", 0.32))))  # fmt: skip
    fits_one_screen(repr(pushes))
    assert "  backward: 0.022 m/s" in repr(pushes)
    assert cells(pushes._repr_html_())[9:11] == ["up", "0.19 m/s"]
    survived = np.array([True, False, False, True])
    rough = wc.RoughGroundSurvival(
        roughness=0.005, block_width=0.1, survival_time=60.0, seeds=np.arange(4),
        survived=survived, steps=np.array([120, 4, 10, 118]), end_time=np.array([60, 2, 5, 60.0]),
        status=("completed", "tripped", "fell", "completed"),
    )  # fmt: skip
    fits_one_screen(repr(rough))
    assert "50 % of 4 rough grounds survived for 60 s (roughness 0.005 m" in repr(rough)
    assert "status tripped" in cells(rough._repr_html_())


def test_robustness_map_display():
    from walker_core.robustness_map import FAILURE_MODES

    h = np.array([[0.004, np.nan], [0.012, 0.008]])
    m = wc.RobustnessMap(
        energy=810.0, x_values=np.array([67.0, 69.0]), y_values=np.array([9_000.0, 11_000.0]),
        max_step_down=h, spectral_radius=np.array([[0.9, 1.2], [0.85, 0.95]]),
        failure_mode=np.array([[0, -1], [3, 3]], dtype=np.int8), base_params=P,
    )  # fmt: skip
    fits_one_screen(repr(m))
    assert "3 cells with a stable gait; largest step down 0.012 m at touchdown angle 67 deg, " \
           "stiffness 11000 N/m" in repr(m)  # fmt: skip
    assert "how it fails just above the limit: fell 1, flight_then_reversed 2" in repr(m)
    c = cells(m._repr_html_())
    assert c[c.index(FAILURE_MODES[3]) + 1] == "2"
