"""REST API contract tests: every endpoint and every error class, with httpx against the ASGI app
(lifespan run by asgi_lifespan), values checked against direct `walker_core` calls."""

from __future__ import annotations

import csv
import io
import json
import math
import threading
import time

import numpy as np
import pytest

import walker_core
from server import api
from server.api import limits
from server.api.jobs import MapJobs, job_id
from server.api.schemas import GaitsResponse, MapJob, SimulateResponse, StabilityMapRequest
from walker_core import StartState, WalkerParams, simulate

pytestmark = pytest.mark.anyio

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0}


def _strict_json(text: str):
    """json.loads that fails on NaN / Infinity literals."""

    def bad(name):
        raise AssertionError(f"non-JSON constant {name} in body")

    return json.loads(text, parse_constant=bad)


# ----- health, defaults, docs -----
async def test_health(client):
    r = await client.get("/api/health")
    assert r.status_code == 200
    assert r.json() == {"status": "ok", "version": walker_core.__version__, "maps": "ok"}


async def test_defaults_are_the_assignments_with_ranges(client):
    r = await client.get("/api/defaults")
    assert r.status_code == 200
    body = r.json()
    assert body["params"] == {
        "touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0, "mass": 80.0,
        "rest_length": 1.0, "gravity": 9.81,
    }  # fmt: skip
    assert body["start"] == {"x": 0.0, "y": 0.97, "dy": 0.0, "foot_1": 0.0, "foot_2": None,
                             "next_touchdown_leg": 2}  # fmt: skip
    assert body["start_dx"] == pytest.approx(1.051713, abs=1e-6)
    fields = body["fields"]
    assert set(fields) == {"touchdown_angle", "stiffness", "energy", "mass", "rest_length",
                           "gravity", "duration", "sample_dt"}  # fmt: skip
    assert (fields["touchdown_angle"]["min"], fields["touchdown_angle"]["max"]) == (55.0, 85.0)
    assert fields["touchdown_angle"]["unit"] == "deg"
    assert fields["stiffness"]["unit"] == "N/m"
    for name, f in fields.items():
        assert f["min"] <= f["value"] <= f["max"], name
        assert f["accepted_min"] <= f["min"] and f["max"] <= f["accepted_max"], name
        assert f["step"] > 0 and f["description"] and f["accepted"], name
    assert body["limits"]["max_duration"] == 600.0
    assert body["limits"]["max_samples"] == 200_000


async def test_docs_page_is_offline(client):
    r = await client.get("/docs")
    assert r.status_code == 200
    assert "http://" not in r.text and "https://" not in r.text  # no CDN
    for asset in ("swagger-ui-bundle.js", "swagger-ui.css"):
        assert f"/docs/assets/{asset}" in r.text
        a = await client.get(f"/docs/assets/{asset}")
        assert a.status_code == 200 and len(a.content) > 10_000
    assert (await client.get("/docs/assets/secret.py")).status_code == 404
    spec = (await client.get("/openapi.json")).json()
    for path in ("/api/health", "/api/defaults", "/api/simulate", "/api/gaits",
                 "/api/stability-maps", "/api/stability-maps/{job_id}"):  # fmt: skip
        assert path in spec["paths"], path
    props = spec["components"]["schemas"]["SimulateRequest"]["properties"]
    assert props["duration"]["maximum"] == 600.0
    assert "0.001 <= stiffness" in spec["components"]["schemas"]["SimulateRequest"]["properties"][
        "stiffness"]["description"]  # fmt: skip


# ----- simulate -----
async def test_simulate_matches_walker_core(client):
    r = await client.post("/api/simulate", json=BASE)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("application/json")
    body = _strict_json(r.text)
    SimulateResponse.model_validate(body)
    ref = simulate(WalkerParams(), 10.0, 0.005)
    n = len(ref.t)
    assert n == 2001 and len(body["t"]) == n
    for key in ("x", "y", "dx", "dy", "phase"):
        assert len(body[key]) == n, key
    for leg in body["legs"]:
        for key in ("foot_x", "in_contact", "length", "force", "force_x", "force_y"):
            assert len(leg[key]) == n, key
    for key in ("kinetic", "gravitational", "spring", "total"):
        assert len(body["energy"][key]) == n
    np.testing.assert_array_equal(body["x"], ref.x)
    np.testing.assert_array_equal(body["legs"][1]["force_y"], ref.legs[1].force_y)
    assert body["status"] == "completed" and body["gait"] == "walking"
    assert body["legs"][1]["foot_x"][0] is None  # leg 2 swings at the start: null, not NaN
    assert body["legs"][0]["foot_x"][0] == 0.0
    assert body["phase"][0] == "single_support"
    assert body["events"][0]["kind"] == "touchdown" and body["events"][0]["leg"] == 2
    assert len(body["events"]) == len(ref.events)
    assert body["metrics"]["mean_speed"] == pytest.approx(ref.metrics.mean_speed, rel=1e-12)
    assert body["metrics"]["steps"] == ref.metrics.steps


async def test_simulate_with_start_and_optional_fields(client):
    req = {**BASE, "mass": 70.0, "gravity": 9.7, "duration": 2.0, "sample_dt": 0.01,
           "start": {"x": 1.0, "y": 0.99, "dy": -0.1, "foot_1": None, "foot_2": None,
                     "next_touchdown_leg": 1}}  # fmt: skip
    r = await client.post("/api/simulate", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["params"]["mass"] == 70.0 and body["params"]["gravity"] == 9.7
    assert body["start"]["foot_1"] is None and body["start"]["x"] == 1.0
    ref = simulate(
        WalkerParams(mass=70.0, gravity=9.7), 2.0, 0.01,
        StartState(x=1.0, y=0.99, dy=-0.1, foot_1=None, foot_2=None, next_touchdown_leg=1),
    )  # fmt: skip
    assert len(body["t"]) == len(ref.t) and body["status"] == ref.status
    np.testing.assert_array_equal(body["y"], ref.y)
    assert body["events"][0]["leg"] == 1
    assert body["phase"][0] == "flight"


async def test_fall_is_a_result_not_an_error(client):
    r = await client.post("/api/simulate", json={**BASE, "touchdown_angle": 80.0})
    assert r.status_code == 200
    body = _strict_json(r.text)
    assert body["status"] == "fell"
    assert body["metrics"]["end_time"] < 10.0
    assert len(body["t"]) == len(body["x"]) < 2001
    assert body["metrics"]["mean_step_duration"] is None  # undefined: null, not NaN


async def test_simulate_csv(client):
    r = await client.post("/api/simulate?format=csv", json={**BASE, "duration": 1.0})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    header, data = rows[0], rows[1:]
    assert header[:6] == ["t", "x", "y", "dx", "dy", "phase"]
    assert len(data) == 201
    ref = simulate(WalkerParams(), 1.0, 0.005)
    assert float(data[-1][1]) == pytest.approx(ref.x[-1], rel=1e-10)
    assert data[0][header.index("leg2_foot_x")] == ""  # swinging foot: empty cell


async def test_simulations_are_cached_by_exact_parameters(app, client):
    cache = api.runtime(app).simulations
    req = {**BASE, "stiffness": 12_345.0, "duration": 3.0}
    hits = cache.hits
    first = await client.post("/api/simulate", json=req)
    assert cache.hits == hits
    second = await client.post("/api/simulate", json=req)
    assert cache.hits == hits + 1
    assert first.content == second.content
    await client.post("/api/simulate", json={**req, "stiffness": 12_345.000001})
    assert cache.hits == hits + 1  # a different value is a different run


# ----- every error class: 4xx naming the field and its range -----
ERRORS = [
    # (id, body or raw bytes, content type, status, words the message must contain)
    ("missing", {"touchdown_angle": 68, "energy": 810}, None, 422, ["stiffness", "required",
                                                                     "1e+07"]),
    ("non-numeric", {**BASE, "stiffness": "stiff"}, None, 422, ["stiffness", "valid number"]),
    ("numeric-string", {**BASE, "energy": "810"}, None, 422, ["energy", "valid number"]),
    ("boolean", {**BASE, "mass": True}, None, 422, ["mass", "valid number"]),
    ("infinite", b'{"touchdown_angle": 68, "stiffness": 1e400, "energy": 810}', "application/json",
     422, ["stiffness", "finite"]),
    ("nan", b'{"touchdown_angle": NaN, "stiffness": 1e4, "energy": 810}', "application/json",
     422, ["touchdown_angle", "finite", "0 < touchdown_angle < 90"]),
    ("angle-range", {**BASE, "touchdown_angle": 95}, None, 422, ["touchdown_angle", "90"]),
    ("negative-stiffness", {**BASE, "stiffness": -1}, None, 422, ["stiffness", "0.001 <="]),
    ("unknown-field", {**BASE, "velocity": 3}, None, 422, ["velocity", "unknown field"]),
    ("duration", {**BASE, "duration": 601}, None, 422, ["duration", "600"]),
    ("samples", {**BASE, "duration": 600, "sample_dt": 0.001}, None, 422,
     ["sample_dt", "200000"]),
    ("sample-dt-gt-duration", {**BASE, "duration": 1, "sample_dt": 2}, None, 422,
     ["sample_dt", "duration"]),
    ("spring-periods", {**BASE, "stiffness": 1e7, "duration": 600, "sample_dt": 0.01}, None, 422,
     ["duration", "spring periods"]),
    ("energy-too-low", {**BASE, "energy": 700}, None, 422, ["energy", "too low", "765.7"]),
    ("start-leg-too-long", {**BASE, "start": {"x": 0.5, "y": 0.97}}, None, 422,
     ["start.foot_1", "rest length"]),
    ("start-y", {**BASE, "start": {"y": 0}}, None, 422, ["start.y", "0 < y"]),
    ("start-leg", {**BASE, "start": {"next_touchdown_leg": 3}}, None, 422,
     ["start.next_touchdown_leg"]),
    ("start-unknown", {**BASE, "start": {"dx": 1.0}}, None, 422, ["start.dx", "unknown"]),
    ("not-an-object", b"[68, 10000, 810]", "application/json", 422, ["JSON object"]),
    ("malformed-json", b'{"touchdown_angle": 68,', "application/json", 422, ["malformed JSON"]),
    ("empty-body", b"", "application/json", 422, []),
    ("wrong-content-type", b"touchdown_angle=68", "application/x-www-form-urlencoded", 415,
     ["application/json"]),
    ("no-content-type", b"{}", "", 415, ["application/json"]),
    ("too-large", b'{"touchdown_angle": 68, "pad": "' + b"x" * 70_000 + b'"}', "application/json",
     413, ["65536"]),
]  # fmt: skip


@pytest.mark.parametrize("case", ERRORS, ids=[c[0] for c in ERRORS])
async def test_simulate_errors(client, case):
    _, body, ctype, status, words = case
    if isinstance(body, dict):
        r = await client.post("/api/simulate", json=body)
    else:
        headers = {"content-type": ctype} if ctype else {}
        r = await client.post("/api/simulate", content=body, headers=headers)
        if not ctype:
            assert "content-type" not in r.request.headers
    assert r.status_code == status, r.text
    err = r.json()
    assert isinstance(err["detail"], str) and err["detail"]
    for word in words:
        assert word in err["detail"], (word, err["detail"])
    assert "Traceback" not in r.text


async def test_bad_query_parameter(client):
    r = await client.post("/api/simulate?format=xml", json=BASE)
    assert r.status_code == 422
    assert "format" in r.json()["detail"]


async def test_unknown_route_and_method(client):
    assert (await client.get("/api/nothing")).status_code == 404
    assert (await client.get("/api/simulate")).status_code == 405


# ----- gaits -----
async def test_gaits_match_walker_core(client):
    r = await client.post("/api/gaits", json=BASE)
    assert r.status_code == 200, r.text
    body = _strict_json(r.text)
    GaitsResponse.model_validate(body)
    ref = walker_core.find_gaits(WalkerParams())
    assert len(body["gaits"]) == len(ref) >= 1
    for got, want in zip(body["gaits"], ref, strict=True):
        assert got["y"] == pytest.approx(want.y, rel=1e-12)
        assert got["spectral_radius"] == pytest.approx(want.spectral_radius, rel=1e-12)
        assert got["stable"] == want.stable
        assert {"re", "im"} <= set(got["eigenvalues"][0])
        assert got.get("trajectory") is None
    conv = body["convergence"]
    assert conv is not None and conv["status"] == "completed"
    want = walker_core.gait_of(simulate(WalkerParams(), 60.0, 0.01), ref)
    assert conv["gait_index"] == want.gait_index
    assert conv["converged"] == want.converged


async def test_gaits_with_trajectory_and_without_convergence(client):
    r = await client.post(
        "/api/gaits", json={**BASE, "include_trajectory": True, "convergence": False}
    )
    assert r.status_code == 200, r.text
    body = _strict_json(r.text)
    assert body["convergence"] is None
    assert all(g["trajectory"] for g in body["gaits"])


async def test_gaits_when_the_default_start_does_not_fit(client):
    r = await client.post("/api/gaits", json={**BASE, "stiffness": 1e7})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["convergence"] is None
    assert "energy" in body["convergence_error"] and "too low" in body["convergence_error"]
    assert body["gaits"] == [
        g.to_dict() for g in walker_core.find_gaits(WalkerParams(stiffness=1e7))
    ]


async def test_gaits_errors(client):
    r = await client.post("/api/gaits", json={**BASE, "convergence_duration": 1e6})
    assert r.status_code == 422 and "convergence_duration" in r.json()["detail"]
    r = await client.post("/api/gaits", json={**BASE, "include_trajectory": "yes"})
    assert r.status_code == 422 and "include_trajectory" in r.json()["detail"]
    r = await client.post("/api/gaits", json={"stiffness": 1e4, "energy": 810})
    assert r.status_code == 422 and "touchdown_angle" in r.json()["detail"]


# ----- stability maps: the job manager (with a stand-in for the cell computation) -----
def _map_request(**changes) -> StabilityMapRequest:
    body = {"energy": 810.0, "touchdown_angles": {"start": 60, "stop": 70, "num": 3},
            "stiffnesses": {"start": 8000, "stop": 12000, "num": 2}, **changes}  # fmt: skip
    return StabilityMapRequest.model_validate(body)


def _gated_runner(gate: threading.Event):
    """A runner that reports progress cell by cell and waits for `gate` (or cancellation)."""
    from walker_core import WalkerParams as P

    def runner(request, executor, progress, cancel):
        angles, ks = request.touchdown_angles.values(), request.stiffnesses.values()
        total = len(angles) * len(ks)
        progress(1, total)
        while not gate.wait(0.01):
            if cancel.is_set():
                raise RuntimeError("cancelled")
        cells = [[P(touchdown_angle=a, stiffness=k).touchdown_height for k in ks] for a in angles]
        progress(total, total)
        return {"touchdown_angles": angles, "stiffnesses": ks, "cells": cells}

    return runner


def _wait(job, statuses=("finished", "failed", "cancelled"), timeout=30.0):
    t0 = time.monotonic()
    while job.status not in statuses:
        assert time.monotonic() - t0 < timeout, job.status
        time.sleep(0.01)


def test_map_jobs_progress_reuse_limit_cancel():
    gate = threading.Event()
    jobs = MapJobs(workers=1, max_active=1, runner=_gated_runner(gate))
    try:
        job, ticket, new = jobs.submit(_map_request())
        assert new and job.id == job_id(_map_request()) and ticket.startswith(f"{job.id}.")
        _wait(job, ("running",))
        same, ticket2, new2 = jobs.submit(_map_request())
        assert same is job and not new2 and ticket2 != ticket  # identical request: same job
        with pytest.raises(Exception, match="at most 1"):
            jobs.submit(_map_request(energy=820.0))
        gate.set()
        _wait(job)
        assert job.status == "finished" and job.done == job.total == 6
        assert job.result["cells"][0][0] == pytest.approx(math.sin(math.radians(60)))
        again, _, new3 = jobs.submit(_map_request())
        assert again is job and not new3  # finished result reused
        gate.clear()
        other, other_ticket, _ = jobs.submit(_map_request(energy=820.0))
        assert other.id != job.id
        jobs.withdraw(other_ticket)
        _wait(other)
        assert other.status == "cancelled" and other.result is None
        assert jobs.get("nope") is None
    finally:
        gate.set()
        jobs.shutdown()


async def test_map_routes_with_stand_in(app, client):
    rt = api.runtime(app)
    real = rt.maps
    gate = threading.Event()
    rt.maps = MapJobs(workers=1, max_active=1, runner=_gated_runner(gate))
    try:
        body = _map_request().model_dump(exclude_none=True)
        r = await client.post("/api/stability-maps", json=body)
        assert r.status_code == 202, r.text
        job = MapJob.model_validate(r.json())
        assert job.total == 6 and job.status in ("queued", "running")
        r2 = await client.post("/api/stability-maps", json={**body, "energy": 830.0})
        assert r2.status_code == 429 and "at most 1" in r2.json()["detail"]
        gate.set()
        for _ in range(3000):
            got = (await client.get(f"/api/stability-maps/{job.id}")).json()
            if got["status"] == "finished":
                break
            time.sleep(0.01)
        assert got["status"] == "finished" and got["done"] == 6 and got["result"]["cells"]
        r3 = await client.post("/api/stability-maps", json=body)
        assert r3.status_code == 200 and r3.json()["result"] == got["result"]  # reused
        gate.clear()
        r4 = await client.post("/api/stability-maps", json={**body, "energy": 830.0})
        assert r4.status_code == 202
        d = await client.delete(f"/api/stability-maps/{r4.json()['id']}")
        assert d.status_code == 200 and d.json()["status"] == "cancelled"
        assert (await client.get("/api/stability-maps/unknown")).status_code == 404
        assert (await client.delete("/api/stability-maps/unknown")).status_code == 404
    finally:
        gate.set()
        rt.maps.shutdown()
        rt.maps = real


MAP_ERRORS = [
    ("axis-too-long", {"touchdown_angles": {"start": 60, "stop": 70, "num": 201}},
     ["touchdown_angles.num", "200"]),
    ("angle-out-of-range", {"touchdown_angles": {"start": 60, "stop": 95, "num": 3}},
     ["touchdown_angles.stop", "90"]),
    ("stiffness-out-of-range", {"stiffnesses": {"start": -5, "stop": 10, "num": 3}},
     ["stiffnesses.start", "0.001 <= stiffness"]),
    ("missing-energy", {"energy": None}, ["energy", "required"]),
    ("wrong-axis-for-kind", {"energies": {"start": 800, "stop": 900, "num": 3}},
     ["energies", "not allowed"]),
    ("kind", {"kind": "angle_mass"}, ["kind"]),
]  # fmt: skip


@pytest.mark.parametrize("case", MAP_ERRORS, ids=[c[0] for c in MAP_ERRORS])
async def test_map_errors(client, case):
    _, changes, words = case
    body = {"energy": 810.0, "touchdown_angles": {"start": 60, "stop": 70, "num": 3},
            "stiffnesses": {"start": 8000, "stop": 12000, "num": 2}, **changes}  # fmt: skip
    body = {k: v for k, v in body.items() if v is not None}
    r = await client.post("/api/stability-maps", json=body)
    assert r.status_code == 422, r.text
    for word in words:
        assert word in r.json()["detail"], (word, r.json()["detail"])


async def test_real_stability_map_end_to_end(client):
    body = {"energy": 810.0, "touchdown_angles": {"start": 66, "stop": 70, "num": 2},
            "stiffnesses": {"start": 9000, "stop": 11000, "num": 2}}  # fmt: skip
    r = await client.post("/api/stability-maps", json=body)
    assert r.status_code in (200, 202), r.text
    jid = r.json()["id"]
    t0 = time.monotonic()
    while True:
        got = (await client.get(f"/api/stability-maps/{jid}")).json()
        if got["status"] not in ("queued", "running"):
            break
        assert time.monotonic() - t0 < 300
        time.sleep(0.1)
    assert got["status"] == "finished", got.get("error")
    assert got["done"] == got["total"] == 4
    MapJob.model_validate(got)
    ref = walker_core.stability_map(810.0, [66.0, 70.0], [9000.0, 11000.0]).to_dict()
    assert _strict_json(json.dumps(got["result"])) == json.loads(json.dumps(ref))


def test_limits_are_the_issues():
    assert limits.MAX_DURATION == 600.0
    assert limits.MAX_SAMPLES == 200_000
    assert limits.MAX_MAP_AXIS == 200
    assert limits.MAX_MAP_JOBS >= 1


def test_map_jobs_shared_between_workers(tmp_path):
    """Two managers on one directory, as two `walker serve` workers: either one reports the
    other's progress and result, cancels its job, and reuses its finished map."""
    gate = threading.Event()
    a = MapJobs(workers=1, max_active=1, runner=_gated_runner(gate), shared_dir=tmp_path)
    b = MapJobs(workers=1, max_active=1, runner=_gated_runner(gate), shared_dir=tmp_path)
    try:
        job, ticket, _ = a.submit(_map_request())
        seen = b.get(ticket)
        assert seen is not None and seen.status in ("queued", "running") and seen.total == 6
        for _ in range(500):  # a publishes "running" just after it starts
            if b.get(ticket).status == "running":
                break
            time.sleep(0.01)
        assert b.get(ticket).status == "running"
        with pytest.raises(Exception, match="at most 1"):  # the limit counts a's job
            b.submit(_map_request(energy=820.0))
        reused, _, new = b.submit(_map_request())
        assert not new and reused.id == job.id  # running in a: not started again in b
        gate.set()
        _wait(job)
        for _ in range(100):  # the final state is published after the result is stored
            seen = b.get(ticket)
            if seen.status == "finished":
                break
            time.sleep(0.01)
        assert seen.status == "finished" and seen.result == job.result
        again, _, new = b.submit(_map_request())
        assert not new and again.result == job.result
        gate.clear()
        other, other_ticket, _ = a.submit(_map_request(energy=830.0))
        _wait(other, ("running",))
        assert b.withdraw(other_ticket).status == "cancelled"
        _wait(other)
        assert other.status == "cancelled"
        assert b.get("unknown") is None
    finally:
        gate.set()
        a.shutdown()
        b.shutdown()
