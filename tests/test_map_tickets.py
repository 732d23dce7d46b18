"""Map-job tickets: one tab never sees, steers or cancels a map another tab waits for. Each POST of
/api/stability-maps answers its own unguessable ticket as `id`; identical requests still share
one computation; DELETE withdraws one ticket, and the job is cancelled only when its last ticket
goes; forged tickets (the bare request hash, a wrong secret) are 404; a job's live tickets are
bounded (429); and all of it holds across two `MapJobs` sharing one directory (two `walker
serve` workers). The map itself is a stand-in runner that counts its runs and waits for a gate,
so nothing here depends on timing or on the real computation."""

from __future__ import annotations

import os
import re
import threading
import time

import httpx
import pytest

from server import api
from server.api import jobs, limits
from server.api.jobs import MapJobs, TooManyTickets, job_id
from server.api.schemas import StabilityMapRequest
from server.app import create_app

pytestmark = pytest.mark.anyio

BODY = {"energy": 810.0, "touchdown_angles": {"start": 60, "stop": 70, "num": 3},
        "stiffnesses": {"start": 8000, "stop": 12000, "num": 2}}  # fmt: skip
REQUEST = StabilityMapRequest.model_validate(BODY)
TICKET = re.compile(r"[0-9a-f]{20}\.[A-Za-z0-9_-]{16}")


class StandIn:
    """A map runner that counts its runs, waits for `gate` and notices cancellation."""

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.runs = 0
        self.cancelled = 0

    def __call__(self, request, executor, progress, cancel):
        self.runs += 1
        progress(1, 6)
        while not self.gate.wait(0.01):
            if cancel.is_set():
                self.cancelled += 1
                raise RuntimeError("cancelled")
        progress(6, 6)
        return {"cells": [[1.0, 2.0]] * 3, "energy": request.energy}


def _until(condition, timeout=30.0) -> None:
    t0 = time.monotonic()
    while not condition():
        assert time.monotonic() - t0 < timeout
        time.sleep(0.01)


def _wait(job, statuses=("finished", "failed", "cancelled")):
    _until(lambda: job.status in statuses)


@pytest.fixture(scope="module")
def app():
    """The app without its lifespan (no kernels warmed, no scene server): the map routes only
    need the runtime, created on first use; its map jobs are replaced per test."""
    app = create_app()
    yield app
    api.runtime(app).close()


@pytest.fixture
def runner(app):
    """A fresh stand-in and job table (up to 4 tickets per job) for each test."""
    rt = api.runtime(app)
    real, stand_in = rt.maps, StandIn()
    rt.maps = MapJobs(workers=1, max_active=1, runner=stand_in, max_tickets=4)
    yield stand_in
    stand_in.gate.set()
    rt.maps.shutdown()
    rt.maps = real


@pytest.fixture
async def client(app):
    transport = httpx.ASGITransport(app)
    async with httpx.AsyncClient(transport=transport, base_url="http://test", timeout=60) as c:
        yield c


async def _post(client, body=BODY, status=(200, 202)) -> dict:
    r = await client.post("/api/stability-maps", json=body)
    assert r.status_code in status, r.text
    return r.json()


async def _poll(client, ticket: str, timeout: float = 30.0) -> dict:
    t0 = time.monotonic()
    while True:
        r = await client.get(f"/api/stability-maps/{ticket}")
        assert r.status_code == 200, r.text
        if r.json()["status"] not in ("queued", "running"):
            return r.json()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.01)


def _the_job(app):
    jobs = api.runtime(app).maps._jobs
    assert len(jobs) == 1, list(jobs)
    return next(iter(jobs.values()))


async def _assert_404(client, ticket: str) -> None:
    for method in ("GET", "DELETE"):
        r = await client.request(method, f"/api/stability-maps/{ticket}")
        assert r.status_code == 404, (method, ticket, r.text)
        assert r.json()["detail"] == (
            f"id: no stability map job {ticket!r} (unknown or expired)"
        ), r.json()


# ----- one job, a ticket per POST -----
async def test_two_posts_of_one_request_get_their_own_tickets_and_one_computation(
    app, client, runner
):
    a = await _post(client, status=(202,))
    b = await _post(client, status=(200,))  # the identical request joins the job
    assert a["id"] != b["id"]
    assert TICKET.fullmatch(a["id"]) and TICKET.fullmatch(b["id"])
    job = _the_job(app)
    assert job.id == job_id(REQUEST) and a["id"] != job.id and b["id"] != job.id
    runner.gate.set()
    assert (await _poll(client, a["id"]))["result"] == (await _poll(client, b["id"]))["result"]
    c = await _post(client, status=(200,))  # finished: a third ticket, its result at once
    assert c["status"] == "finished" and c["result"] and c["id"] not in (a["id"], b["id"])
    assert runner.runs == 1 and _the_job(app) is job


async def test_a_delete_leaves_the_other_clients_job_running(app, client, runner):
    a, b = await _post(client), await _post(client)
    job = _the_job(app)
    d = await client.delete(f"/api/stability-maps/{a['id']}")
    assert d.status_code == 200 and d.json()["id"] == a["id"]
    assert d.json()["status"] in ("queued", "running")  # the map goes on, for b
    await _assert_404(client, a["id"])  # a's ticket is withdrawn
    assert not job.cancel.is_set()
    got = (await client.get(f"/api/stability-maps/{b['id']}")).json()
    assert got["id"] == b["id"] and got["status"] in ("queued", "running")
    runner.gate.set()
    done = await _poll(client, b["id"])
    assert done["status"] == "finished" and done["result"]["cells"] == [[1.0, 2.0]] * 3
    assert runner.runs == 1 and runner.cancelled == 0


async def test_the_last_delete_cancels_the_job(app, client, runner):
    a, b = await _post(client), await _post(client)
    job = _the_job(app)
    _until(lambda: job.done == 1)  # the runner runs
    assert (await client.delete(f"/api/stability-maps/{a['id']}")).status_code == 200
    d = await client.delete(f"/api/stability-maps/{b['id']}")
    assert d.status_code == 200 and d.json()["status"] == "cancelled"
    assert job.cancel.is_set() and api.runtime(app).maps._jobs == {}  # cancelled, forgotten
    _until(lambda: runner.cancelled == 1)  # the runner stopped
    await _assert_404(client, b["id"])
    again = await _post(client, status=(202,))  # posted again: a new job
    assert again["status"] in ("queued", "running") and runner.runs == 2


async def test_a_finished_map_stays_cached_when_its_last_ticket_is_withdrawn(app, client, runner):
    runner.gate.set()
    a = await _post(client)
    await _poll(client, a["id"])
    assert (await client.delete(f"/api/stability-maps/{a['id']}")).status_code == 200
    await _assert_404(client, a["id"])
    b = await _post(client, status=(200,))  # reused, not computed again
    assert b["status"] == "finished" and b["result"] and runner.runs == 1


# ----- forged tickets -----
FORGED = {
    "bare-hash": lambda t: t.split(".")[0],
    "wrong-secret": lambda t: t.split(".")[0] + "." + ("A" if t[-16] != "A" else "B") + t[-15:],
    "secret-of-another-hash": lambda t: "0" * 20 + "." + t.split(".")[1],
    "longer": lambda t: t + "x",
    "dot-first": lambda t: "." + t,
    "empty-secret": lambda t: t.split(".")[0] + ".",
}


@pytest.mark.parametrize("forge", FORGED.values(), ids=FORGED.keys())
async def test_a_forged_ticket_is_404_and_steers_nothing(app, client, runner, forge):
    a = await _post(client)
    forged = forge(a["id"])
    assert forged != a["id"]
    await _assert_404(client, forged)
    r = await client.get(f"/api/figures/stability-map/{forged}")
    assert r.status_code == 404, r.text
    job = _the_job(app)
    assert not job.cancel.is_set() and job.status in ("queued", "running")
    assert (await client.get(f"/api/stability-maps/{a['id']}")).status_code == 200


# ----- the bound -----
async def test_tickets_of_a_running_job_are_bounded(app, client, runner):
    tickets = [(await _post(client))["id"] for _ in range(4)]
    r = await client.post("/api/stability-maps", json=BODY)
    assert r.status_code == 429, r.text
    assert r.json()["detail"] == (
        "4 tickets of this stability map are live; at most 4 per map: wait for it to finish "
        "or DELETE a ticket"
    )
    assert (await client.delete(f"/api/stability-maps/{tickets[0]}")).status_code == 200
    fifth = await _post(client, status=(200,))  # room again
    assert (await client.get(f"/api/stability-maps/{fifth['id']}")).status_code == 200
    assert runner.runs == 1


async def test_a_finished_job_retires_its_oldest_ticket_instead(app, client, runner):
    runner.gate.set()
    tickets = [(await _post(client))["id"] for _ in range(4)]
    await _poll(client, tickets[0])
    newer = [(await _post(client, status=(200,)))["id"] for _ in range(2)]  # never a 429
    for old in tickets[:2]:
        await _assert_404(client, old)
    for live in tickets[2:] + newer:
        assert (await client.get(f"/api/stability-maps/{live}")).status_code == 200
    assert len(api.runtime(app).maps._tickets.held(job_id(REQUEST))) == 4


def test_tickets_of_dropped_jobs_are_dropped():
    """A finished job pruned from the cache takes its tickets along: the tickets held are bounded
    by the jobs kept."""
    stand_in = StandIn()
    stand_in.gate.set()
    jobs = MapJobs(workers=1, max_active=1, max_finished=1, runner=stand_in)
    try:
        first, ticket, _ = jobs.submit(REQUEST)
        _wait(first)
        second, _, _ = jobs.submit(REQUEST.model_copy(update={"energy": 820.0}))
        _wait(second)
        for _ in range(1000):  # pruned just after the second one's result is stored
            if first.id not in jobs._jobs:
                break
            time.sleep(0.01)
        assert jobs.get(ticket) is None  # pruned: its ticket is unknown
        assert list(jobs._tickets._held) == [second.id]
    finally:
        jobs.shutdown()


def test_the_ticket_limit_is_documented():
    assert limits.MAX_MAP_TICKETS >= 64  # a class computing the default map fits
    assert MapJobs().max_tickets == limits.MAX_MAP_TICKETS


# ----- two server workers sharing one directory -----
@pytest.fixture
def workers(tmp_path):
    """Two job tables on one directory, as two `walker serve --workers 2` processes."""
    stand_in = StandIn()
    a, b = (
        MapJobs(workers=1, max_active=1, runner=stand_in, shared_dir=tmp_path, max_tickets=3)
        for _ in range(2)
    )
    yield a, b, stand_in
    stand_in.gate.set()
    a.shutdown()
    b.shutdown()


def test_tickets_work_across_workers(workers, tmp_path):
    a, b, stand_in = workers
    job, ticket_a, new = a.submit(REQUEST)
    _until(lambda: job.done == 1)  # running, and published so
    shared, ticket_b, new_b = b.submit(REQUEST)
    assert new and not new_b and shared.id == job.id and ticket_a != ticket_b
    for worker in (a, b):  # either worker accepts either worker's ticket
        for ticket in (ticket_a, ticket_b):
            assert worker.get(ticket).status == "running", (worker, ticket)
        for forged in (job.id, ticket_a[:-1] + ("B" if ticket_a[-1] == "A" else "A")):
            assert worker.get(forged) is None and worker.withdraw(forged) is None
    assert b.withdraw(ticket_a).status == "running"  # a's ticket, withdrawn through b
    assert a.get(ticket_a) is None and b.get(ticket_a) is None
    assert not job.cancel.is_set()
    stand_in.gate.set()
    _wait(job)
    for _ in range(100):  # the final state is published after the result is stored
        if b.get(ticket_b).status == "finished":
            break
        time.sleep(0.01)
    assert b.get(ticket_b).result == job.result and stand_in.runs == 1
    assert [p.name for p in tmp_path.glob("*.ticket")] == [f"{ticket_b}.ticket"]


def test_the_last_withdrawal_in_either_worker_cancels_the_job(workers, tmp_path):
    a, b, stand_in = workers
    job, ticket_a, _ = a.submit(REQUEST)
    _until(lambda: job.done == 1)  # the runner runs
    _, ticket_b, _ = b.submit(REQUEST)
    assert a.withdraw(ticket_b).status == "running"  # b's ticket, withdrawn through a
    assert not job.cancel.is_set()
    assert b.withdraw(ticket_a).status == "cancelled"  # the last one, through the other worker
    _until(lambda: stand_in.cancelled == 1)  # a's runner saw b's marker file
    _wait(job)
    assert job.status == "cancelled"
    assert a.get(ticket_a) is None and b.get(ticket_a) is None
    assert list(tmp_path.glob("*.ticket")) == []


def test_cancel_markers_are_swept_once_old(workers, tmp_path):
    a, b, stand_in = workers
    job, ticket, _ = a.submit(REQUEST)
    _until(lambda: job.done == 1)
    assert b.withdraw(ticket).status == "cancelled"  # a marker file for a's runner
    _wait(job)
    assert a.get(ticket) is None and b.get(ticket) is None
    marker = tmp_path / f"{job.id}.cancel"
    assert marker.exists()
    other = StabilityMapRequest.model_validate({**BODY, "energy": 800.0})
    fresh, fresh_ticket, _ = b.submit(other)  # a sweep: the marker is too young to go
    assert marker.exists()
    b.withdraw(fresh_ticket)
    _wait(fresh)
    old = time.time() - jobs.CANCEL_MARKER_SECONDS - 1
    os.utime(marker, (old, old))
    (tmp_path / f"{job.id}.json").write_text("{}")  # a view published after the cancel
    third = StabilityMapRequest.model_validate({**BODY, "energy": 790.0})
    a.submit(third)
    assert job.id not in a._jobs  # a's own cancelled job goes with its marker
    assert not marker.exists() and not (tmp_path / f"{job.id}.json").exists()
    assert (tmp_path / f"{job_id(other)}.cancel").exists()  # young: kept
    stand_in.gate.set()


def test_pruning_an_old_job_leaves_another_workers_newer_job_of_the_request_alone(tmp_path):
    """a's job of REQUEST fails; b starts it again; a's cache then drops its failed job: b's
    job keeps its view and its tickets."""
    gate, failed = threading.Event(), threading.Event()

    def runner(request, executor, progress, cancel):
        if request != REQUEST:
            return {"cells": [], "energy": request.energy}
        if not failed.is_set():
            failed.set()
            raise RuntimeError("the first run of REQUEST fails")
        progress(1, 6)
        while not gate.wait(0.01):
            if cancel.is_set():
                raise RuntimeError("cancelled")
        return {"cells": [[1.0, 2.0]] * 3, "energy": request.energy}

    a, b = (
        MapJobs(workers=1, max_active=2, max_finished=1, runner=runner, shared_dir=tmp_path)
        for _ in range(2)
    )
    try:
        old, _, _ = a.submit(REQUEST)
        _wait(old)
        assert old.status == "failed"
        newer, ticket, new = b.submit(REQUEST)
        assert new and newer is not old
        _until(lambda: newer.done == 1)
        other, _, _ = a.submit(StabilityMapRequest.model_validate({**BODY, "energy": 800.0}))
        _wait(other)
        _until(lambda: old.id not in a._jobs)  # a's failed job pruned (max_finished=1)
        assert (tmp_path / f"{newer.id}.json").exists()
        for worker in (a, b):
            assert worker.get(ticket).status == "running", worker
        gate.set()
        _wait(newer)
        _until(lambda: a.get(ticket).status == "finished")
    finally:
        gate.set()
        a.shutdown()
        b.shutdown()


def test_the_ticket_bound_counts_every_workers_tickets(workers):
    a, b, _ = workers
    a.submit(REQUEST)
    b.submit(REQUEST)
    a.submit(REQUEST)
    for worker in (a, b):
        with pytest.raises(TooManyTickets, match="3 tickets of this stability map are live"):
            worker.submit(REQUEST)
