"""`POST /api/figures/branches`, the dashboard's gait-branches panel: the bifurcation diagram of
the branches `POST /api/branches` computes for the same body (at 20 kN/m, 816 J the stable gait
between two folds), with the current value marked; computed once and cached in the gait cache
shared with `/api/branches`; a bad body or query is a 422 naming the field. httpx against the
ASGI app with its lifespan."""

from __future__ import annotations

import httpx
import pytest

from server.api.runtime import runtime

pytestmark = pytest.mark.anyio

K20 = {"touchdown_angle": 77.0, "stiffness": 20000.0, "energy": 816.0}
BODY = {**K20, "parameter": "touchdown_angle", "low": 75.0, "high": 79.0}
FOLDS = (76.065663, 77.219191)  # deg, the stable interval's ends (tests/test_branches_server.py)
ROUTE = "/api/figures/branches"


def _lines(fig: dict) -> list[dict]:
    return [t for t in fig["data"] if t["mode"] == "lines"]


def _labelled(fig: dict, label: str) -> list[float]:
    return [t["x"][0] for t in fig["data"] if t.get("text") == [label]]


async def test_the_diagram_marks_stability_the_folds_and_the_current_value(client):
    r = await client.post(f"{ROUTE}?marker=77.5", json=BODY)
    assert r.status_code == 200, r.text[:500]
    fig = r.json()
    assert {t["line"]["dash"] for t in _lines(fig)} == {"solid", "dash"}
    folds = sorted(_labelled(fig, "F"))
    assert len(folds) == 2 and all(abs(a - b) < 1e-4 for a, b in zip(folds, FOLDS, strict=True))
    # the stable (solid) part of the branch is the interval between the folds
    solid = [x for t in _lines(fig) if t["line"]["dash"] == "solid" for x in t["x"]]
    solid = [x for x in solid if x is not None]
    assert abs(min(solid) - FOLDS[0]) < 1e-4 and abs(max(solid) - FOLDS[1]) < 1e-4
    (shape,) = fig["layout"]["shapes"]
    assert shape["name"] == "current value" and shape["x0"] == shape["x1"] == 77.5
    assert fig["layout"]["xaxis"]["range"] == [75.0, 79.0]
    meta = fig["layout"]["meta"]
    assert meta["parameter"] == "touchdown_angle" and meta["scale"] == 1.0
    assert [b["kind"] for b in meta["bifurcations"]].count("fold") == 2
    assert meta["request"]["low"] == 75.0 and meta["request"]["stiffness"] == 20000.0


async def test_stiffness_in_newtons_per_metre_is_drawn_in_kilonewtons_per_metre(client):
    body = {**K20, "parameter": "stiffness", "low": 16000.0, "high": 24000.0}
    r = await client.post(f"{ROUTE}?marker=20000&quantity=speed", json=body)
    assert r.status_code == 200, r.text[:500]
    fig = r.json()
    assert fig["layout"]["xaxis"]["range"] == [16.0, 24.0]
    assert fig["layout"]["shapes"][0]["x0"] == 20.0
    assert fig["layout"]["xaxis"]["title"]["text"] == "stiffness (kN/m)"
    assert fig["layout"]["yaxis"]["title"]["text"] == "mean speed (m/s)"
    xs = [x for t in _lines(fig) for x in t["x"] if x is not None]
    assert xs and min(xs) >= 16.0 - 1e-9 and max(xs) <= 24.0 + 1e-9
    speeds = [v for t in _lines(fig) for v in t["y"] if v is not None]
    assert min(speeds) > 0.3 and max(speeds) < 3.0  # m/s of walking, not VLO heights


async def test_one_computation_serves_the_figure_and_the_api(app, client):
    gaits = runtime(app).gaits
    body = {**BODY, "low": 75.5}  # a range no other test computes
    misses, hits = gaits.misses, gaits.hits
    first = (await client.post(f"{ROUTE}?marker=76", json=body)).json()
    assert (gaits.misses, gaits.hits) == (misses + 1, hits)
    # the same body again, another marker and quantity: from the cache, the marker redrawn
    again = (await client.post(f"{ROUTE}?marker=77&quantity=speed", json=body)).json()
    assert (gaits.misses, gaits.hits) == (misses + 1, hits + 1)
    assert first["layout"]["shapes"][0]["x0"] == 76.0 and again["layout"]["shapes"][0]["x0"] == 77.0
    assert _labelled(first, "F") == _labelled(again, "F")
    # POST /api/branches of the same body is the same cache entry, and the same branches
    api = (await client.post("/api/branches", json=body)).json()
    assert (gaits.misses, gaits.hits) == (misses + 1, hits + 2)
    folds = [b["parameter_value"] for br in api["branches"] for b in br["bifurcations"]
             if b["kind"] == "fold"]  # fmt: skip
    assert sorted(folds) == sorted(_labelled(first, "F"))
    # no marker: no line
    plain = (await client.post(ROUTE, json=body)).json()
    assert "shapes" not in plain["layout"]


def _error(r: httpx.Response, field: str) -> None:
    assert r.status_code == 422, (r.status_code, r.text[:500])
    assert field in r.json()["detail"], r.json()["detail"]
    assert "Traceback" not in r.text


@pytest.mark.parametrize(
    ("body", "query", "field"),
    [
        pytest.param({**BODY, "low": 80.0, "high": 75.0}, "", "high", id="high-below-low"),
        pytest.param({**BODY, "low": 40.0, "high": 80.0}, "", "at most 30 deg", id="span-40-deg"),
        pytest.param({**BODY, "high": 95.0}, "", "touchdown_angle", id="angle-above-90"),
        pytest.param({**BODY, "parameter": "mass"}, "", "parameter", id="parameter-mass"),
        pytest.param({**BODY, "parameter": "stiffness", "low": 5e3, "high": 3e4}, "", "high / low",
                     id="stiffness-factor-6"),
        pytest.param({**BODY, "parameter": "energy", "low": 700.0, "high": 950.0}, "", "200 J",
                     id="energy-span-250"),
        pytest.param({**BODY, "colour": "red"}, "", "colour", id="unknown-field"),
        pytest.param({k: v for k, v in BODY.items() if k != "low"}, "", "low", id="low-missing"),
        pytest.param({**BODY, "low": "sixty"}, "", "low", id="low-a-string"),
        pytest.param(BODY, "marker=abc", "marker", id="marker-not-a-number"),
        pytest.param(BODY, "marker=inf", "marker", id="marker-infinite"),
        pytest.param(BODY, "marker=1e12", "marker", id="marker-huge"),
        pytest.param(BODY, "quantity=height", "quantity", id="quantity-unknown"),
        pytest.param([1, 2], "", "request body", id="not-an-object"),
    ],
)  # fmt: skip
async def test_bad_input_is_a_422_naming_the_field(client, body, query, field):
    _error(await client.post(f"{ROUTE}?{query}", json=body), field)
