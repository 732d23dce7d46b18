"""Running gaits outside the library: REST (gaits of both kinds, the running preset, a running
start for simulate, map jobs by kind), the CLI (`walker gaits`, `walker map --kind`), the report's
running section and the stability-map figure with both kinds."""

import json
import time
from types import SimpleNamespace

import numpy as np
import pytest

import walker_core
from server.api.schemas import DefaultsResponse, GaitsResponse, MapJob
from server.cli import main
from server.figures import stability_map_figure
from walker_core import WalkerParams

CLASSIC = {"touchdown_angle": 68.0, "stiffness": 20_000.0, "energy": 1784.8}


@pytest.mark.anyio
async def test_gaits_of_both_kinds(client):
    r = await client.post("/api/gaits", json={**CLASSIC, "convergence": False})
    assert r.status_code == 200, r.text
    body = GaitsResponse.model_validate(r.json())
    kinds = [g.kind for g in body.gaits]
    assert kinds.count("running") == 2
    ref = walker_core.find_gaits(WalkerParams(**CLASSIC))
    assert [g["y"] for g in r.json()["gaits"]] == [g.y for g in ref]
    running = [g for g in r.json()["gaits"] if g["kind"] == "running"]
    assert len(running[0]["eigenvalues"]) == 1 and running[0]["stable"]
    assert running[0]["double_support_fraction"] == 0.0 and 0 < running[0]["duty_factor"] < 0.5
    only = await client.post("/api/gaits", json={**CLASSIC, "kind": "running"})
    assert [g["kind"] for g in only.json()["gaits"]] == ["running", "running"]
    bad = await client.post("/api/gaits", json={**CLASSIC, "kind": "trotting"})
    assert bad.status_code == 422 and "kind" in bad.text


@pytest.mark.anyio
async def test_defaults_document_a_running_start_that_simulate_accepts(client):
    r = await client.get("/api/defaults")
    body = DefaultsResponse.model_validate(r.json())
    run = r.json()["presets"]["running"]
    assert body.presets["walking"].gait == "walking" and run["gait"] == "running"
    assert run["params"]["energy"] == 1784.8 and run["params"]["stiffness"] == 20000.0
    assert run["start"]["foot_1"] is None and run["start"]["foot_2"] is None
    assert run["start_dx"] == pytest.approx(5.0, abs=1e-9)
    params = {k: run["params"][k] for k in ("touchdown_angle", "stiffness", "energy")}
    sim = await client.post(
        "/api/simulate", json={**params, "start": run["start"], "duration": 5.0}
    )
    assert sim.status_code == 200, sim.text
    out = sim.json()
    assert out["status"] == "completed" and out["gait"] == "running"


@pytest.mark.anyio
async def test_map_job_by_kind(client):
    body = {"kind": "angle_energy", "gaits": "running", "stiffness": 20000.0,
            "touchdown_angles": {"start": 68.0, "stop": 68.0, "num": 1},
            "energies": {"start": 810.0, "stop": 1784.8, "num": 2}}  # fmt: skip
    r = await client.post("/api/stability-maps", json=body)
    assert r.status_code in (200, 202), r.text
    jid = r.json()["id"]
    t0 = time.monotonic()
    while (got := (await client.get(f"/api/stability-maps/{jid}")).json())["status"] in (
        "queued", "running",
    ):  # fmt: skip
        assert time.monotonic() - t0 < 300
        time.sleep(0.1)
    MapJob.model_validate(got)
    result = got["result"]
    assert got["status"] == "finished" and result["gaits"] == "running"
    assert result["classifications"][result["classification"][1][0]] == "stable_running"
    assert result["n_gaits"] == [[0], [0]]  # walking not searched
    assert result["running_speed"][1][0] == pytest.approx(5.0593, abs=1e-4)
    bad = await client.post("/api/stability-maps", json={**body, "gaits": "hopping"})
    assert bad.status_code == 422 and "gaits" in bad.text


def test_cli_gaits_prints_both_kinds(capsys, tmp_path):
    out_json = tmp_path / "g.json"
    assert main(["gaits", "--touchdown-angle", "68", "--stiffness", "20000", "--energy",
                 "1784.8", "--json", str(out_json)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "2 running" in text and "running" in text.splitlines()[3]
    assert "-0.161308" in text
    assert [g["kind"] for g in json.loads(out_json.read_text())].count("running") == 2
    assert main(["gaits", "--kind", "walking"]) == 0
    text = capsys.readouterr().out
    assert "3 periodic gait(s) (3 walking, 0 running; searched: walking)" in text


def test_cli_map_by_kind(capsys, tmp_path):
    out = tmp_path / "m.json"
    assert main(["map", "--kind", "running", "--fixed-stiffness", "20000", "--angles", "68",
                 "--energies", "810,1784.8", "--out", str(out), "--quiet"]) == 0  # fmt: skip
    assert "stable_running 1" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["gaits"] == "running"
    png = tmp_path / "m.png"
    assert main(["map", "--fixed-stiffness", "20000", "--angles", "66,68,70", "--energies",
                 "810,1784.8", "--out", str(png), "--quiet"]) == 0  # fmt: skip
    assert png.stat().st_size > 10_000


def test_report_has_a_running_section_when_running_is_possible():
    from server.report import build_report, render_html

    classic = build_report(WalkerParams(**CLASSIC), duration=2.0, map_size=0)
    page = render_html(classic)
    assert "<h2>Running gaits</h2>" in page and "stable running at 5.059 m/s" in page
    low = build_report(WalkerParams(energy=770.0, touchdown_angle=80.0), duration=1.0,
                       map_size=0)  # fmt: skip
    assert "<h2>Running gaits</h2>" not in render_html(low)  # E < m g l0 sin(alpha): no flight


def test_stability_map_figure_shows_both_kinds():
    angles = np.array([66.0, 68.0, 70.0])
    energies = np.array([810.0, 1784.8])
    rho_w = np.array([[0.9, 1.2, np.nan], [np.nan, np.nan, np.nan]])
    rho_r = np.array([[np.nan, 0.5, 1.5], [0.3, 0.16, 4.5]])
    m = SimpleNamespace(
        x_values=angles, y_values=energies, x_name="touchdown_angle", y_name="energy",
        spectral_radius=rho_w, running_spectral_radius=rho_r,
    )  # fmt: skip
    fig = stability_map_figure(m)
    names = [t["name"] for t in fig["data"]]
    assert names[:3] == ["walking: spectral radius", "stable walking (rho < 1)", "walking rho = 1"]
    assert "running only: spectral radius" in names and "stable running (x)" in names
    run_heat = fig["data"][names.index("running only: spectral radius")]
    assert np.isnan(run_heat["z"][0, 1])  # a cell with a walking gait keeps the walking colour
    assert run_heat["z"][1, 1] == pytest.approx(0.16)
    crosses = fig["data"][names.index("stable running (x)")]
    assert sorted(zip(crosses["x"], crosses["y"], strict=True)) == [
        (66.0, 1784.8), (68.0, 810.0), (68.0, 1784.8)
    ]  # fmt: skip
    meta = fig["layout"]["meta"]
    assert meta["stable_walking_cells"] == 1 and meta["stable_running_cells"] == 3
    assert meta["stable_cells"] == 4
