"""Issue 13, the REST side: memory bounded by the bytes actually held, bytes in flight bounded
for slow readers, a killed map worker heals, and every crash or wrong message of the issue
answered right. Each test says which attack (as reproduced against 0d1a7c2) it replays; each
fails on that commit's behaviour."""

from __future__ import annotations

import asyncio
import os
import signal
import threading
import time

import numpy as np
import pytest

from server import api
from server.api import limits as L
from server.api.cache import LRUCache, held_bytes
from server.api.flow import ChunkedResponse, ResponseBudget
from server.api.jobs import MapJobs
from server.api.schemas import StabilityMapRequest
from walker_core import WalkerParams, simulate

pytestmark = pytest.mark.anyio

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0}
#: the issue's request: the walker reverses at 0.7 s of a 600 s run sampled for 200,000 samples
REVERSING = {"touchdown_angle": 30, "stiffness": 10000, "energy": 810, "duration": 600,
             "sample_dt": 0.0030000151}  # fmt: skip


# ----- 1. memory one client can take -----
def test_a_run_that_stops_early_does_not_keep_its_full_duration_buffer():
    """Attack 1: a 600 s request whose walker reverses at 0.7 s kept the buffers sized for
    200,000 samples (views into them); now only the written samples are held."""
    p = REVERSING
    traj = simulate(
        WalkerParams(touchdown_angle=p["touchdown_angle"], stiffness=p["stiffness"],
                     energy=p["energy"]), p["duration"], p["sample_dt"],
    )  # fmt: skip
    assert traj.status == "reversed" and len(traj.t) < 1_000
    assert held_bytes(traj) < 1_000_000  # a full-length buffer alone would be ~30 MB


def test_cache_weighs_every_buffer_its_arrays_keep_alive():
    """Attack 1: the cache weighed an entry by len(t); a short view of a huge buffer counted as
    a few samples. held_bytes counts the buffer behind each view."""
    big = np.zeros((20, 200_000))
    view = big[:, :10]
    assert held_bytes(view) >= big.nbytes
    assert held_bytes((view, big[3], big)) < 2 * big.nbytes  # one buffer counted once
    cache = LRUCache(100, 10 * big.nbytes)
    for i in range(50):
        cache.put(i, np.zeros((20, 200_000))[:, :10])
    assert cache.nbytes <= 10 * big.nbytes and len(cache) == 10


async def test_eighty_reversing_runs_stay_within_the_cache_budget(app, client):
    """Attack 1 through the API: 80 distinct reversing 600 s requests (the issue's figure:
    205 -> 2,366 MB); the cache holds at most its byte budget."""
    rt = api.runtime(app)
    for i in range(80):
        r = await client.post("/api/simulate", json={**REVERSING, "energy": 810 + i * 1e-6})
        assert r.status_code == 200 and r.json()["status"] == "reversed"
    assert rt.simulations.nbytes <= L.CACHE_MAX_BYTES
    assert sum(held_bytes(v) for v in rt.simulations.values()) == rt.simulations.nbytes
    assert rt.simulations.nbytes < 80 * 1_000_000


# ----- 4. slow readers: bytes in flight -----
async def test_a_client_that_never_reads_is_dropped_and_its_body_released():
    """Attack 4: 20 sockets that never read pinned 1.3 GB for as long as they stayed open. A
    chunk the client does not take within the send timeout ends the response and releases
    its reservation."""
    budget = ResponseBudget(max_bytes=10 * L.LARGE_RESPONSE_BYTES, wait=0.2)
    sent: list[int] = []

    async def stalled_send(message):
        if message["type"] == "http.response.body":
            sent.append(len(message["body"]))
            if len(sent) > 1:
                await asyncio.sleep(3600)  # the peer's window is full and stays full

    async with budget.hold(4 * L.LARGE_RESPONSE_BYTES) as reservation:
        body = b"x" * (4 * L.LARGE_RESPONSE_BYTES)
        response = ChunkedResponse(body, "application/json", reservation, send_timeout=0.2)
    assert budget.in_flight == 4 * L.LARGE_RESPONSE_BYTES
    t0 = time.monotonic()
    await response({"type": "http"}, None, stalled_send)
    assert time.monotonic() - t0 < 5
    assert len(sent) == 2 and budget.in_flight == 0 and response.body == b""


async def test_large_answers_beyond_the_budget_wait_then_get_503():
    """Attack 4: the bytes of large answers in flight are bounded over all clients."""
    budget = ResponseBudget(max_bytes=3 * L.LARGE_RESPONSE_BYTES, wait=0.2)
    async with budget.hold(2 * L.LARGE_RESPONSE_BYTES):
        with pytest.raises(Exception) as exc:
            async with budget.hold(2 * L.LARGE_RESPONSE_BYTES):
                pass
        assert exc.value.status_code == 503 and "Retry-After" in exc.value.headers
    assert budget.in_flight == 0


# ----- faults: a killed map worker -----
def _tiny_map(energy: float = 810.0) -> StabilityMapRequest:
    return StabilityMapRequest.model_validate(
        {
            "energy": energy,
            "touchdown_angles": {"start": 67, "stop": 69, "num": 2},
            "stiffnesses": {"start": 9500, "stop": 10500, "num": 2},
        }  # fmt: skip
    )


def _finish(jobs: MapJobs, job, timeout: float = 300.0):
    t0 = time.monotonic()
    while job.status in ("queued", "running"):
        assert time.monotonic() - t0 < timeout
        time.sleep(0.05)
    return job


def test_killed_map_worker_pool_rebuilds_and_next_map_succeeds():
    """Faults: `kill -9` of a map worker made every later map fail at once ("process pool is not
    usable anymore") while health said ok. The pool is rebuilt; the next map finishes."""
    jobs = MapJobs(workers=1, max_active=1)
    try:
        jobs.warm()
        first = _finish(jobs, jobs.submit(_tiny_map(810.0))[0])
        assert first.status == "finished", first.error
        for pid in list(jobs._executor._processes):
            os.kill(pid, signal.SIGKILL)
        t0 = time.monotonic()
        while not jobs._broken(jobs._executor) and time.monotonic() - t0 < 30:
            time.sleep(0.05)
        assert jobs.health() is None  # healed by the check itself
        nxt = _finish(jobs, jobs.submit(_tiny_map(811.0))[0])
        assert nxt.status == "finished", nxt.error
        assert jobs.restarts == 1
    finally:
        jobs.shutdown()


async def test_health_says_when_maps_cannot_be_computed(app, client, monkeypatch):
    """Faults: /api/health said ok while no map could run; now 503 'degraded' with the reason
    (Docker's HEALTHCHECK sees a non-200)."""
    rt = api.runtime(app)
    real = rt.maps
    broken = MapJobs(workers=1, max_active=1)

    def no_pool():
        raise OSError("cannot start processes")

    monkeypatch.setattr(broken, "_new_pool", no_pool)
    broken.pool_error = "OSError: cannot start processes"
    rt.maps = broken
    try:
        r = await client.get("/api/health")
        assert r.status_code == 503, r.text
        body = r.json()
        assert body["status"] == "degraded" and "unavailable" in body["maps"]
        assert "cannot start processes" in body["maps"]
    finally:
        rt.maps = real
    assert (await client.get("/api/health")).status_code == 200


async def test_get_after_delete_of_a_map_job_is_404(app, client):
    """Schemathesis' stateful finding: GET after DELETE answered 200 ('cancelled')."""
    rt = api.runtime(app)
    real = rt.maps
    gate = threading.Event()

    def runner(request, executor, progress, cancel):
        while not gate.wait(0.01):
            if cancel.is_set():
                raise RuntimeError("cancelled")
        return {"x_values": [1.0]}

    rt.maps = MapJobs(workers=1, max_active=1, runner=runner)
    try:
        body = _tiny_map().model_dump(exclude_none=True)
        r = await client.post("/api/stability-maps", json=body)
        jid = r.json()["id"]
        d = await client.delete(f"/api/stability-maps/{jid}")
        assert d.status_code == 200 and d.json()["status"] == "cancelled"
        assert (await client.get(f"/api/stability-maps/{jid}")).status_code == 404
        assert (await client.delete(f"/api/stability-maps/{jid}")).status_code == 404
        gate.set()
        r = await client.post("/api/stability-maps", json=body)  # submitted again: a new job
        assert r.status_code == 202
    finally:
        gate.set()
        rt.maps.shutdown()
        rt.maps = real


# ----- crashes and wrong messages -----
async def test_seq_is_bounded_and_rejected_before_any_work(app, client):
    """Crash: seq = 2^64 was a 500 (orjson: integer exceeds 64 bits) after the run was loaded;
    2^63 froze the tab. 0 <= seq <= 2^53, checked before anything runs."""
    host = app.state.scene_host
    owner = object()
    session = host.connect("hardening-seq", None, owner)
    headers = {"X-Walker-Session-Token": session.token}
    try:
        for seq in (2**64, 2**63, 2**53 + 1, -1):
            r = await client.post(
                f"/api/figures?session=hardening-seq&seq={seq}", json=BASE, headers=headers
            )
            assert r.status_code == 422, (seq, r.text)
            assert "seq" in r.json()["detail"]
            assert session.seq == -1 and session.traj is None  # nothing was loaded
        r = await client.post(
            f"/api/figures?session=hardening-seq&seq={2**53}", json=BASE, headers=headers
        )
        assert r.status_code == 200 and session.seq == 2**53
    finally:
        host.release(session, owner)
        host.close_all()


MAP_FIGURE_BAD = [
    ("scalar-rho", {"x_values": [1], "y_values": [1], "spectral_radius": 5}, "spectral_radius"),
    ("object-axis", {"x_values": {"a": 1}, "y_values": [1], "spectral_radius": [[1]]}, "x_values"),
    ("shape", {"x_values": [1, 2, 3], "y_values": [1, 2], "spectral_radius": [[1, 2], [3, 4]]},
     "shape"),
    ("ragged", {"x_values": [1, 2], "y_values": [1, 2], "spectral_radius": [[1, 2], [3]]},
     "shape"),
]  # fmt: skip


@pytest.mark.parametrize("case", MAP_FIGURE_BAD, ids=[c[0] for c in MAP_FIGURE_BAD])
async def test_map_figure_body_is_validated(client, case):
    """Crash: a scalar spectral_radius or an object x_values was a 500 (TypeError); a wrong
    shape was drawn (200). A pydantic model with a shape check answers 422 naming the field."""
    _, body, word = case
    r = await client.post("/api/figures/stability-map", json=body)
    assert r.status_code == 422, r.text
    assert word in r.json()["detail"]


async def test_map_figure_model_is_in_the_openapi_document(client):
    spec = (await client.get("/openapi.json")).json()
    assert "StabilityMapResult" in spec["components"]["schemas"]
    assert "/api/figures/stability-map/{job_id}" in spec["paths"]


async def test_map_figure_of_a_finished_job_by_id_even_when_large(app, client):
    """Wrong answer: a real 50 x 50 result (82 KB) posted back got 413, so the page could not
    draw maps above ~45 x 45. The page now asks for the figure of the job by its id."""
    rt = api.runtime(app)
    real = rt.maps
    n = 120
    xs, ys = list(np.linspace(60, 80, n)), list(np.linspace(5000, 30000, n))
    rho = [[0.5 + 0.01 * ((i + j) % 100) for j in range(n)] for i in range(n)]

    def runner(request, executor, progress, cancel):
        return {"x_name": "touchdown_angle", "y_name": "stiffness", "x_values": xs,
                "y_values": ys, "spectral_radius": rho, "fixed_name": "energy",
                "fixed_value": 810.0}  # fmt: skip

    rt.maps = MapJobs(workers=1, max_active=1, runner=runner)
    try:
        body = _tiny_map().model_dump(exclude_none=True)
        jid = (await client.post("/api/stability-maps", json=body)).json()["id"]
        for _ in range(500):
            if (await client.get(f"/api/stability-maps/{jid}")).json()["status"] == "finished":
                break
            await asyncio.sleep(0.01)
        r = await client.get(f"/api/figures/stability-map/{jid}?marker_x=68&marker_y=10")
        assert r.status_code == 200, r.text
        fig = r.json()
        assert fig["data"][0]["type"] == "heatmap"
        assert (await client.get("/api/figures/stability-map/nope")).status_code == 404
    finally:
        rt.maps.shutdown()
        rt.maps = real


WRONG_REASONS = [
    # (id, raw body, content type, status, words)
    ("5000-digits", b'{"touchdown_angle": 68, "stiffness": 1' + b"0" * 5000 + b', "energy": 810}',
     "application/json", 400, ["4300 digits"]),
    ("deep-nesting", b'{"touchdown_angle": ' + b"[" * 20_000 + b"]" * 20_000 + b"}",
     "application/json", 400, ["nested", "levels"]),
    ("utf-16", '{"touchdown_angle": 68, "stiffness": 10000, "energy": 810}'.encode("utf-16"),
     "application/json", 400, ["UTF-16"]),
    ("utf-16-no-bom", '{"touchdown_angle": 68, "stiffness": 10000, "energy": 810}'
     .encode("utf-16-le"), "application/json", 400, ["NUL", "UTF-8"]),
    ("latin-1", b'{"touchdown_angle": 68, "stiffness": 10000, "energy": 810}',
     "application/json; charset=latin-1", 400, ["charset", "latin-1", "UTF-8"]),
    ("not-utf-8", b'{"touchdown_angle": 68, "x": "\xe9"}', "application/json", 400, ["UTF-8"]),
]  # fmt: skip


@pytest.mark.parametrize("case", WRONG_REASONS, ids=[c[0] for c in WRONG_REASONS])
async def test_bodies_get_the_right_reason(client, case):
    """Wrong reasons: a 5,000-digit number and 20,000-deep nesting got 400 'not valid UTF-8
    JSON'; UTF-16 and charset=latin-1 were accepted though the README says 400."""
    _, body, ctype, status, words = case
    r = await client.post("/api/simulate", content=body, headers={"content-type": ctype})
    assert r.status_code == status, r.text
    for word in words:
        assert word in r.json()["detail"], (word, r.json()["detail"])


async def test_utf8_charset_is_accepted(client):
    r = await client.post(
        "/api/simulate?format=csv",
        content=b'{"touchdown_angle": 68, "stiffness": 10000, "energy": 810, "duration": 1}',
        headers={"content-type": "application/json; charset=UTF-8"},
    )
    assert r.status_code == 200


async def test_put_on_a_post_route_is_405_not_415(client):
    """Wrong reasons: PUT on a POST route got 415 (the body guard ran before routing)."""
    for method in ("PUT", "PATCH"):
        r = await client.request(method, "/api/simulate", content=b"x")
        assert r.status_code == 405, (method, r.text)
    r = await client.request("PUT", "/api/simulate", json=BASE)
    assert r.status_code == 405


async def test_numpy_words_are_never_reported_as_fields(app):
    """Wrong reasons: numpy errors surfaced with "field": "could" / "setting"."""
    from server.api.errors import _value_error

    for msg in ("could not convert string to float: 'a'",
                "setting an array element with a sequence."):  # fmt: skip
        r = await _value_error(None, ValueError(msg))
        import json

        assert json.loads(r.body)["errors"][0]["field"] == ""
    r = await _value_error(None, ValueError("energy = 700 J is too low"))
    assert json.loads(r.body)["errors"][0]["field"] == "energy"
