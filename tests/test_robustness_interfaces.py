"""Uneven ground and robustness through the REST API and the command line, checked against
direct `walker_core` calls; and the robustness map."""

from __future__ import annotations

import math

import anyio
import numpy as np
import pytest

import walker_core
from server.cli import main
from walker_core import (
    StartState,
    StepGround,
    WalkerParams,
    find_gaits,
    max_step_down,
    robustness_map,
    simulate,
)
from walker_core.robustness_map import FAILURE_MODES, robustness_cell, smaller_radius_survives_less

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0}
GAIT = {"y": 0.9685138540946994, "dy": 0.1604187616806503}


@pytest.mark.anyio
async def test_simulate_with_ground_matches_the_library(client):
    ground = {"kind": "steps", "steps": [{"x_edge": 0.268, "height": -0.005}]}
    r = await client.post("/api/simulate", json={**BASE, "start": GAIT, "ground": ground,
                                                  "duration": 5, "sample_dt": 0.01})  # fmt: skip
    assert r.status_code == 200
    body = r.json()
    traj = simulate(WalkerParams(), 5.0, 0.01, start=StartState(**GAIT),
                    ground=StepGround.single(0.268, -0.005))  # fmt: skip
    assert body["ground"] == traj.ground.to_dict()
    assert [e["t"] for e in body["events"]] == [e.t for e in traj.events]
    assert body["events"][0]["foot_y"] == -0.005
    assert body["legs"][1]["foot_y"][-1] in (None, -0.005)
    rough = {"kind": "rough", "roughness": 0.001, "block_width": 0.1, "seed": 3, "start": 0.3}
    r = await client.post("/api/simulate", json={**BASE, "ground": rough, "duration": 2})
    assert r.status_code == 200 and r.json()["ground"]["seed"] == 3


@pytest.mark.anyio
@pytest.mark.parametrize(
    ("ground", "field", "needle"),
    [
        ({"kind": "steps", "steps": [{"x_edge": 1.0, "height": 0}, {"x_edge": 0.5, "height": 0}]},
         "ground", "strictly increasing"),
        ({"kind": "steps", "steps": [{"x_edge": 1.0, "height": 1e6}]}, "ground.steps.0.height",
         "less than or equal to 100"),
        ({"kind": "hills"}, "ground", "'flat', 'steps', 'rough'"),
        ({"kind": "rough", "roughness": 0.01, "block_width": 1e-6, "seed": 1}, "ground",
         "blocks; at most"),
        ({"kind": "flat", "height": "high"}, "ground.height", "valid number"),
        ({"kind": "flat", "slope": 1}, "ground.slope", "unknown field"),
    ],
)  # fmt: skip
async def test_bad_ground_is_422_naming_the_field(client, ground, field, needle):
    r = await client.post("/api/simulate", json={**BASE, "ground": ground})
    assert r.status_code == 422
    body = r.json()
    assert body["errors"][0]["field"] == field
    assert needle in body["detail"]


@pytest.mark.anyio
async def test_figures_take_the_ground(client):
    ground = {"kind": "steps", "steps": [{"x_edge": 0.268, "height": -0.005}]}
    r = await client.post("/api/figures", json={**BASE, "start": GAIT, "ground": ground,
                                                 "duration": 3})  # fmt: skip
    assert r.status_code == 200
    r = await client.post("/api/figures", json={**BASE, "ground": {"kind": "hills"}})
    assert r.status_code == 422


@pytest.mark.anyio
async def test_robustness_endpoint_matches_the_library(client):
    body = {**BASE, "experiments": ["step_down", "push_forward", "rough_ground"],
            "n_grounds": 6, "roughness": 0.0003}  # fmt: skip
    r = await client.post("/api/robustness", json=body)
    assert r.status_code == 200
    out = r.json()
    p = WalkerParams()
    gait = find_gaits(p, "walking")[0]
    assert out["gait"]["y"] == gait.y
    assert out["results"]["step_down"]["limit"] == max_step_down(p, gait).limit
    assert out["results"]["push_forward"]["limit"] == walker_core.max_push(p, gait).limit
    rough = walker_core.rough_ground_survival(p, gait, 0.0003, n_grounds=6, workers=1)
    assert out["results"]["rough_ground"]["survived"] == rough.survived.tolist()
    again = await client.post("/api/robustness", json=body)
    assert again.content == r.content  # cached
    none = await client.post("/api/robustness", json={**BASE, "gait_index": 7})
    assert none.status_code == 200 and none.json()["gait"] is None
    assert "gait_index" in none.json()["reason"]


@pytest.mark.anyio
@pytest.mark.parametrize(
    ("extra", "field"),
    [({"n_grounds": 10_000}, "n_grounds"), ({"experiments": ["jump"]}, "experiments.0"),
     ({"roughness": -1}, "roughness"), ({"gait_index": -1}, "gait_index")],
)  # fmt: skip
async def test_robustness_bad_requests(client, extra, field):
    r = await client.post("/api/robustness", json={**BASE, **extra})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == field


def test_cli_robustness_prints_the_limits(capsys, tmp_path):
    out = tmp_path / "r.json"
    assert main(["robustness", "--grounds", "4", "--roughness", "0.0001", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    limit = max_step_down(WalkerParams(), find_gaits(WalkerParams())[0]).limit
    assert f"step down      {1000 * limit:.2f} mm" in text
    assert "rough ground (4 seeded grounds" in text
    assert out.exists()
    assert main(["robustness", "--gait", "9"]) == 2
    assert "--gait = 9" in capsys.readouterr().err


def test_robustness_map_cells_equal_the_single_experiment(tmp_path):
    angles, ks = np.array([64.0, 66.0]), np.array([8000.0, 11000.0])
    m = robustness_map(816.0, angles, ks, workers=2)
    assert m.shape == (2, 2)
    for i, k in enumerate(ks):
        for j, a in enumerate(angles):
            p = WalkerParams(touchdown_angle=a, stiffness=k, energy=816.0)
            h, radius, mode = robustness_cell(p)
            assert (math.isnan(h) and math.isnan(m.max_step_down[i, j])) or h == m.max_step_down[
                i, j
            ]
            gaits = find_gaits(p, "walking")
            best = gaits[0] if gaits else None
            if best is not None:
                assert abs(m.spectral_radius[i, j] - best.spectral_radius) < 1e-12
            if best is not None and best.stable:
                assert h == max_step_down(p, best, full_scan=False).limit
                assert FAILURE_MODES[mode]
            else:
                assert math.isnan(h) and mode == -1
    for suffix in (".csv", ".json", ".npz"):
        m.save(tmp_path / f"m{suffix}")
    assert main(["map", "--robustness", "--energy", "816", "--angles", "64,66",
                 "--stiffnesses", "8000,11000", "--out", str(tmp_path / "m.png"),
                 "--quiet"]) == 0  # fmt: skip
    assert (tmp_path / "m.png").stat().st_size > 1000


def test_smaller_radius_can_survive_less():
    """The README's counter-example: at 816 J and 64.4 deg, k = 7.8 kN/m has the smaller spectral
    radius (0.82 against 0.97 at 10.6 kN/m) but survives a smaller step down."""
    m = robustness_map(816.0, [64.44444444444444], [7777.777777777777, 10555.555555555555],
                       workers=1)  # fmt: skip
    (a1, k1, r1, h1), (a2, k2, r2, h2) = smaller_radius_survives_less(m)
    assert r1 < r2 and h1 < h2


@pytest.mark.anyio
async def test_robustness_map_job(client):
    body = {"kind": "robustness", "energy": 816.0,
            "touchdown_angles": {"start": 64.0, "stop": 66.0, "num": 2},
            "stiffnesses": {"start": 8000.0, "stop": 11000.0, "num": 2}}  # fmt: skip
    r = await client.post("/api/stability-maps", json=body)
    assert r.status_code in (200, 202)
    job = r.json()
    for _ in range(600):
        if job["status"] not in ("queued", "running"):
            break
        await anyio.sleep(0.2)
        job = (await client.get(f"/api/stability-maps/{job['id']}")).json()
    assert job["status"] == "finished", job
    direct = robustness_map(816.0, [64.0, 66.0], [8000.0, 11000.0], workers=1)
    assert job["result"]["max_step_down"] == direct.to_dict()["max_step_down"]
    too_big = {**body, "stiffnesses": {"start": 5000.0, "stop": 30000.0, "num": 150}}
    r = await client.post("/api/stability-maps", json=too_big)
    assert r.status_code == 422 and "num <= 100" in r.json()["detail"]
    r = await client.post("/api/stability-maps", json={**body, "energies": body["stiffnesses"]})
    assert r.status_code == 422


def test_report_has_the_robustness_section():
    from server.report import build_report, numbers, render_html

    p = WalkerParams()
    report = build_report(p, duration=5.0, sample_dt=0.01, map_size=0, robustness_map_size=2)
    nums = numbers(report)
    gait = find_gaits(p)[0]
    assert nums["robustness"]["step_down"]["limit"] == max_step_down(p, gait).limit
    assert (
        nums["robustness"]["push_backward"]["limit"]
        == walker_core.max_push(p, gait, "backward").limit
    )
    assert len(nums["robustness_map"]["max_step_down"]) == 2
    html = render_html(report)
    assert "Robustness: steps and pushes" in html and "Robustness map." in html
    with pytest.raises(ValueError, match="robustness_map_size"):
        build_report(p, duration=1.0, robustness_map_size=1)
