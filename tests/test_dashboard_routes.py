"""The dashboard's own routes (not in the REST contract, so schemathesis skips them) answer bad
input with a 4xx whose message names the field: `POST /api/figures` (body, `session`, `seq`),
`POST /api/figures/gaits`, `POST /api/figures/stability-map` (malformed and incomplete map
results) and the per-session downloads. httpx against the ASGI app with its lifespan."""

from __future__ import annotations

import json

import httpx
import pytest

pytestmark = pytest.mark.anyio

GOOD = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0, "duration": 2.0}
MAP = {"x_values": [66.0, 68.0], "y_values": [9000.0, 10000.0, 11000.0],
       "spectral_radius": [[0.9, None], [1.2, 0.8], [None, None]],
       "x_name": "touchdown_angle", "y_name": "stiffness", "fixed_name": "energy",
       "fixed_value": 810.0}  # fmt: skip


def _error(r: httpx.Response, status: int, field: str) -> str:
    """The response is `status` with a JSON {"detail": ...} naming `field`, no traceback."""
    assert r.status_code == status, (r.status_code, r.text[:500])
    body = r.json()
    detail = body["detail"] if isinstance(body["detail"], str) else json.dumps(body["detail"])
    assert field in detail, detail
    assert "Traceback" not in r.text
    return detail


BAD_BODIES = [
    pytest.param({**GOOD, "touchdown_angle": 95.0}, "touchdown_angle", id="angle-95"),
    pytest.param({**GOOD, "stiffness": -1.0}, "stiffness", id="stiffness-negative"),
    pytest.param({**GOOD, "energy": 500.0}, "energy", id="energy-too-low-for-the-start"),
    pytest.param({**GOOD, "energy": "lots"}, "energy", id="energy-a-string"),
    pytest.param({**GOOD, "duration": -1.0}, "duration", id="duration-negative"),
    pytest.param({**GOOD, "duration": 1e9}, "duration", id="duration-huge"),
    pytest.param({**GOOD, "sample_dt": 0.0}, "sample_dt", id="sample-dt-zero"),
    pytest.param({**GOOD, "colour": "red"}, "colour", id="unknown-field"),
    pytest.param({**GOOD, "start": {"y": -1.0}}, "y", id="start-below-ground"),
]


@pytest.mark.parametrize(("body", "field"), BAD_BODIES)
@pytest.mark.parametrize("route", ["/api/figures", "/api/figures/gaits"])
async def test_panel_routes_reject_bad_parameters(client, route, body, field):
    _error(await client.post(route, json=body), 422, field)


@pytest.mark.parametrize("route", ["/api/figures", "/api/figures/gaits"])
async def test_panel_routes_reject_bodies_that_are_not_objects(client, route):
    r = await client.post(route, content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code in (400, 422) and "JSON" in r.json()["detail"]
    _error(await client.post(route, json=[1, 2]), 422, "body")


@pytest.mark.parametrize(
    ("query", "field"),
    [("session=bad!", "session"), ("session=short", "session"), ("session=" + "a" * 65, "session"),
     ("seq=-1", "seq"), ("seq=abc", "seq")],
)  # fmt: skip
async def test_figures_rejects_bad_session_and_seq(client, query, field):
    _error(await client.post(f"/api/figures?{query}", json=GOOD), 422, field)


async def test_figures_accepts_good_input(client):
    r = await client.post("/api/figures?seq=3", json=GOOD)
    assert r.status_code == 200
    body = r.json()
    assert body["seq"] == 3 and body["status"] == "completed"
    assert set(body["figures"]) == {f"fig{i}" for i in range(3, 10)}


@pytest.mark.parametrize(
    ("body", "field"),
    [
        pytest.param(b"{not json", "body", id="malformed-json"),
        pytest.param(b"[1, 2]", "body", id="a-list"),
        pytest.param(b'"text"', "body", id="a-string"),
        pytest.param(
            json.dumps({"y_values": [1.0], "spectral_radius": [[1.0]]}).encode(),
            "x_values",
            id="no-x-values",
        ),  # fmt: skip
        pytest.param(
            json.dumps({"x_values": [1.0], "spectral_radius": [[1.0]]}).encode(),
            "y_values",
            id="no-y-values",
        ),  # fmt: skip
        pytest.param(
            json.dumps({k: v for k, v in MAP.items() if k != "spectral_radius"}).encode(),
            "spectral_radius",
            id="no-spectral-radius",
        ),  # fmt: skip
        pytest.param(
            json.dumps({**MAP, "x_values": ["a", "b"]}).encode(),
            "x_values",
            id="x-values-not-numbers",
        ),  # fmt: skip
        pytest.param(
            json.dumps({**MAP, "spectral_radius": [[1.0], [2.0, 3.0]]}).encode(),
            "spectral_radius",
            id="ragged-spectral-radius",
        ),  # fmt: skip
        pytest.param(
            json.dumps({**MAP, "spectral_radius": [[1.0, 2.0]]}).encode(),
            "spectral_radius",
            id="spectral-radius-wrong-shape",
        ),  # fmt: skip
        pytest.param(
            json.dumps({**MAP, "spectral_radius": "high"}).encode(),
            "spectral_radius",
            id="spectral-radius-a-string",
        ),  # fmt: skip
    ],
)
async def test_map_figure_rejects_bad_results(client, body, field):
    r = await client.post("/api/figures/stability-map", content=body,
                          headers={"content-type": "application/json"})  # fmt: skip
    _error(r, 422, field)


async def test_map_figure_of_a_good_result_and_bad_marker(client):
    r = await client.post("/api/figures/stability-map?marker_x=68&marker_y=10", json=MAP)
    assert r.status_code == 200
    fig = r.json()
    heat = [t for t in fig["data"] if t["type"] == "heatmap"]
    assert heat[0]["x"] == MAP["x_values"] and heat[0]["z"] == MAP["spectral_radius"]
    r = await client.post("/api/figures/stability-map?marker_x=abc&marker_y=1", json=MAP)
    _error(r, 422, "marker_x")
    # the page asks for the figure of a finished job by its id; a posted body is the result itself
    _error(await client.post("/api/figures/stability-map", json={"result": MAP}), 422, "x_values")


@pytest.mark.parametrize("name", ["trajectory.csv", "trajectory.json", "animation.html"])
async def test_downloads_reject_bad_and_unknown_sessions(client, name):
    _error(await client.get(f"/api/dashboard/sessions/bad!id/{name}"), 422, "session")
    _error(await client.get(f"/api/dashboard/sessions/{'a' * 65}/{name}"), 422, "session")
    _error(await client.get(f"/api/dashboard/sessions/nosuchsession1/{name}"), 404, "session")
