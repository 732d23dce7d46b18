"""The assignment's figures (server.figures): each panel holds the run's data, in its colours."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import plotly.graph_objects as go
import pytest

from server.figures import LEG_COLOURS, build_figures, stability_map_figure
from walker_core import WalkerParams, simulate


@pytest.fixture(scope="module")
def traj():
    return simulate(WalkerParams(), duration=10.0, sample_dt=0.005)


@pytest.fixture(scope="module")
def figs(traj):
    return build_figures(traj)


def _trace(fig, name):
    matches = [tr for tr in fig["data"] if tr.get("name") == name]
    assert matches, f"no trace named {name!r} in {[tr.get('name') for tr in fig['data']]}"
    return matches


def test_every_assignment_figure_is_a_valid_plotly_figure(figs):
    assert list(figs) == [f"fig{i}" for i in range(3, 10)]
    for key, fig in figs.items():
        go.Figure(fig)  # raises on an invalid property
        assert fig["data"], key
        assert all(len(tr["x"]) > 0 for tr in fig["data"]), key
        assert "Figure " + key[3:] in fig["layout"]["title"]["text"]


def test_figure3_shows_path_and_leg_forces_leg1_red_leg2_black(traj, figs):
    fig = figs["fig3"]
    path = _trace(fig, "mass path")[0]
    np.testing.assert_array_equal(path["x"], traj.x)
    np.testing.assert_array_equal(path["y"], traj.y)
    for leg in traj.legs:
        fx, fy = _trace(fig, f"leg {leg.leg}")
        assert fx["line"]["color"] == fy["line"]["color"] == LEG_COLOURS[leg.leg]
        assert (fx["yaxis"], fy["yaxis"]) == ("y2", "y3")
        np.testing.assert_array_equal(fx["y"], leg.force_x)
        np.testing.assert_array_equal(fy["y"], leg.force_y)
    assert LEG_COLOURS == {1: "#d62728", 2: "#000000"}


def test_figure4_marks_mean_and_max_speed(traj, figs):
    fig = figs["fig4"]
    m = traj.metrics
    mean = [tr for tr in fig["data"] if tr["name"].startswith("mean")][0]
    peak = [tr for tr in fig["data"] if tr["name"].startswith("max")][0]
    assert mean["y"] == [m.mean_speed, m.mean_speed]
    assert peak["y"] == [pytest.approx(m.max_speed)]
    assert f"{m.mean_speed:.4f}" in mean["name"]


def test_figures5_and_6_are_the_total_spring_forces(traj, figs):
    np.testing.assert_allclose(
        figs["fig5"]["data"][0]["y"], traj.legs[0].force_x + traj.legs[1].force_x
    )
    np.testing.assert_allclose(
        figs["fig6"]["data"][0]["y"], traj.legs[0].force_y + traj.legs[1].force_y
    )


def test_figure8_energy_split_and_figure9_deviations_over_one_step(traj, figs):
    kinetic, potential, total = figs["fig8"]["data"]
    e = traj.energy
    np.testing.assert_allclose(potential["y"], e.gravitational + e.spring)
    np.testing.assert_allclose(total["y"], e.total)
    np.testing.assert_allclose(kinetic["y"] + potential["y"], total["y"], atol=1e-6)
    dk, dp = figs["fig9"]["data"]
    assert abs(np.mean(dk["y"])) < 1e-9 and abs(np.mean(dp["y"])) < 1e-9
    tds = [ev.t for ev in traj.events if ev.kind == "touchdown"]
    assert tds[-2] <= dk["x"][0] and dk["x"][-1] <= tds[-1]  # the last complete step
    # energy is conserved, so the two deviations mirror each other
    np.testing.assert_allclose(dk["y"], -dp["y"], atol=1e-3)


def test_figure7_without_gaits_highlights_the_run_last_step_and_vlo(traj, figs):
    names = [tr["name"] for tr in figs["fig7"]["data"]]
    assert names == ["run", "last step of the run", "last VLO state of the run"]
    vlo = figs["fig7"]["data"][2]
    assert vlo["x"][0] == traj.vlo.y[-1] and vlo["y"][0] == traj.vlo.dy[-1]


def test_figure7_with_gaits_highlights_the_converged_gait(traj):
    cycle = SimpleNamespace(y=np.array([0.9, 0.95, 0.9]), dy=np.array([0.1, 0.0, -0.1]))
    stable = SimpleNamespace(y=0.95, dy=0.02, stable=True, spectral_radius=0.8, trajectory=cycle)
    unstable = SimpleNamespace(y=0.96, dy=0.0, stable=False, spectral_radius=1.7, trajectory=cycle)
    conv = SimpleNamespace(gait_index=0, converged_after_steps=7)
    fig = build_figures(traj, gaits=[stable, unstable], convergence=conv)["fig7"]
    limit = [tr for tr in fig["data"] if tr["name"] == "limit cycle"][0]
    np.testing.assert_array_equal(limit["y"], cycle.dy)
    assert "gait 1 (reached after 7 steps)" in limit["hovertemplate"]
    marks = [tr for tr in fig["data"] if "gait" in tr.get("meta", {})]
    assert [m["meta"]["gait"] for m in marks] == [1, 2]
    assert [m["marker"]["symbol"] for m in marks] == ["star", "circle-open"]
    assert [m["name"] for m in marks] == ["gait 1 reached (rho 0.800)", "unstable gaits"]
    assert "(stable)" in marks[0]["hovertemplate"] and "(unstable)" in marks[1]["hovertemplate"]


def test_max_points_thins_every_time_series(traj):
    figs = build_figures(traj, max_points=500)
    for key in ("fig3", "fig4", "fig5", "fig6", "fig8"):
        assert max(len(tr["x"]) for tr in figs[key]["data"]) <= 500, key
        assert figs[key]["data"][0]["x"].flags["C_CONTIGUOUS"]


def test_a_fall_is_shown_as_a_result():
    fallen = simulate(WalkerParams(touchdown_angle=50.0), duration=10.0, sample_dt=0.005)
    assert fallen.status != "completed"
    figs = build_figures(fallen)
    assert fallen.status in figs["fig3"]["layout"]["title"]["text"]
    for fig in figs.values():
        go.Figure(fig)


def test_every_figure_says_where_the_time_cursor_goes(figs):
    kinds = {k: [c["kind"] for c in f["layout"]["meta"]["cursor"]] for k, f in figs.items()}
    assert kinds["fig3"] == ["position", "time", "time"]
    assert kinds["fig7"] == ["phase"]
    assert all(kinds[k] == ["time"] for k in ("fig4", "fig5", "fig6", "fig8", "fig9"))


def test_stability_map_figure_marks_stable_cells_and_the_marker():
    angles = np.array([66.0, 68.0, 70.0])
    stiffnesses = np.array([8000.0, 10000.0])
    rho = np.array([[0.5, 1.2, np.nan], [0.9, 0.99, 3.0]])  # [stiffness, angle]
    fake = SimpleNamespace(x_values=angles, y_values=stiffnesses, spectral_radius=rho, energy=810.0)
    fig = stability_map_figure(fake, marker=(68.0, 10.0))
    go.Figure(fig)
    heat, stable, contour, star = fig["data"]
    np.testing.assert_array_equal(heat["y"], [8.0, 10.0])  # kN/m
    assert np.isfinite(stable["z"]).sum() == 3 == fig["layout"]["meta"]["stable_cells"]
    assert np.isnan(stable["z"][0, 1]) and stable["z"][1, 1] == 1.0
    assert star["x"] == [68.0] and star["y"] == [10.0]
    assert "810" in fig["layout"]["title"]["text"]
    # the same map stored [angle, stiffness] gives the same picture
    flipped = SimpleNamespace(x_values=angles, y_values=stiffnesses, spectral_radius=rho.T)
    np.testing.assert_array_equal(stability_map_figure(flipped)["data"][2]["z"], contour["z"])
