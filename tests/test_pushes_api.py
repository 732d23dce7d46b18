"""Pushes over REST: `pushes` in POST /api/simulate and POST /api/figures (bounded, 422 naming the
field, in the cache key, in the OpenAPI document), and the push marked on Figures 3, 4 and 8."""

from __future__ import annotations

import pytest

import walker_core
from server.api import limits
from walker_core import Push, WalkerParams, simulate

pytestmark = pytest.mark.anyio

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0, "duration": 6.0}
PUSH = {"time": 2.0, "dx": 0.3, "dy": 0.0}


async def test_simulate_with_a_push_matches_walker_core(client):
    r = await client.post("/api/simulate", json={**BASE, "pushes": [PUSH]})
    assert r.status_code == 200, r.text
    body = r.json()
    traj = simulate(WalkerParams(), 6.0, 0.005, pushes=[Push(**PUSH)])
    (p,) = body["pushes"]
    assert p["applied"] is True and p["t"] == traj.pushes[0].t and p["dx"] == 0.3
    assert p["energy_after"] - p["energy_before"] == pytest.approx(
        traj.pushes[0].energy_change, abs=1e-9
    )
    assert body["x"][-1] == traj.x[-1] and body["status"] == traj.status
    assert body["metrics"]["energy_drift"] < 1e-6


async def test_pushes_are_in_the_cache_key_and_change_the_answer(client):
    plain = (await client.post("/api/simulate", json=BASE)).json()
    pushed = (await client.post("/api/simulate", json={**BASE, "pushes": [PUSH]})).json()
    other = await client.post("/api/simulate", json={**BASE, "pushes": [{**PUSH, "dx": 0.2}]})
    assert plain["pushes"] == [] and pushed["pushes"][0]["applied"]
    assert plain["x"][-1] != pushed["x"][-1] != other.json()["x"][-1]
    again = (await client.post("/api/simulate", json=BASE)).json()
    assert again["x"][-1] == plain["x"][-1] and again["pushes"] == []


async def test_a_push_after_the_end_is_reported_not_refused(client):
    r = await client.post("/api/simulate", json={**BASE, "pushes": [{"time": 100.0, "dx": 0.1}]})
    assert r.status_code == 200
    (p,) = r.json()["pushes"]
    assert p["applied"] is False and p["t"] is None and "ended" in p["reason"]


@pytest.mark.parametrize("pushes, words", [
    ([{"time": 1.0, "dx": 10.5}], ["pushes", "dx", "10"]),
    ([{"time": -1.0, "dx": 0.1}], ["pushes", "time", "0"]),
    ([{"dx": 0.1}], ["pushes", "time", "required"]),
    ([{"time": 1.0, "dy": "up"}], ["pushes", "dy"]),
    ([{"time": 1.0, "speed": 1.0}], ["pushes", "speed"]),
    ([{"time": float(i), "dx": 0.01} for i in range(limits.MAX_PUSHES + 1)],
     ["pushes", str(limits.MAX_PUSHES)]),
    ({"time": 1.0}, ["pushes"]),
])  # fmt: skip
@pytest.mark.parametrize("route", ["/api/simulate", "/api/figures"])
async def test_bad_pushes_get_422_naming_the_field(client, route, pushes, words):
    r = await client.post(route, json={**BASE, "pushes": pushes})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    for w in words:
        assert w in detail, (w, detail)
    assert "Traceback" not in r.text


async def test_figures_show_the_push_and_its_outcome(client):
    plain = (await client.post("/api/figures", json=BASE)).json()
    pushed = (await client.post("/api/figures", json={**BASE, "pushes": [PUSH]})).json()
    assert plain["pushes"] == []
    (p,) = pushed["pushes"]
    assert p["applied"] and p["t"] >= 2.0
    assert pushed["metrics"] != plain["metrics"]
    for key in ("fig3", "fig4", "fig8"):
        names = [tr.get("name", "") for tr in pushed["figures"][key]["data"]]
        marks = [n for n in names if n.startswith("push +0.30 m/s forward at t = ")]
        assert marks, (key, names)
        assert not any(n.startswith("push") for n in
                       (tr.get("name", "") for tr in plain["figures"][key]["data"]))  # fmt: skip
    fig4 = pushed["figures"]["fig4"]["data"]
    line = next(tr for tr in fig4 if tr.get("name", "").startswith("push"))
    assert line["x"][0] == pytest.approx(p["t"], abs=1e-4)  # float32 on the wire


async def test_openapi_documents_pushes(client):
    spec = (await client.get("/openapi.json")).json()
    schemas = spec["components"]["schemas"]
    pushes = schemas["SimulateRequest"]["properties"]["pushes"]
    assert pushes["maxItems"] == limits.MAX_PUSHES == walker_core.MAX_PUSHES
    assert "vertical leg orientation" in pushes["description"]
    push = schemas["PushIn"]["properties"]
    assert push["dx"]["maximum"] == limits.MAX_PUSH_SPEED == walker_core.push.MAX_PUSH_SPEED
    assert push["time"]["minimum"] == 0
    assert "pushes" in schemas["SimulateResponse"]["properties"]
