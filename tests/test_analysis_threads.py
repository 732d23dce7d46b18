"""Analyses (gait searches, branches, robustness: up to seconds each) run on threads of their
own, one fewer than the cores: however many a client starts, a simulation still gets a thread
at once (one tab's branch diagrams must not stall another's slider)."""

from __future__ import annotations

import asyncio
import threading
import time

import httpx
import pytest

from server.api import branches as branches_module
from server.api import gaits as gaits_module
from server.api import limits as L
from server.api.runtime import runtime
from server.dashboard import panels as panels_module

pytestmark = pytest.mark.anyio

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0}


async def _held(monkeypatch, module, name: str) -> tuple[threading.Event, threading.Semaphore]:
    """Make module.name block until the returned event is set; the semaphore counts entries."""
    release, entered = threading.Event(), threading.Semaphore(0)
    original = getattr(module, name)

    def held(*args, **kwargs):
        entered.release()
        release.wait(60)
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, held)
    return release, entered


async def _wait_entered(entered: threading.Semaphore, n: int) -> None:
    for _ in range(n):
        assert await asyncio.to_thread(entered.acquire, True, 30), "an analysis never started"


def _clients(app, *hosts: str) -> list[httpx.AsyncClient]:
    """HTTP clients of the app, one per client address."""
    return [
        httpx.AsyncClient(
            transport=httpx.ASGITransport(app, client=(host, 1234)), base_url="http://t", timeout=99
        )
        for host in hosts
    ]


async def _ask_branches(
    client: httpx.AsyncClient, parameter: str, lows: list[float], high: float, gap: float = 0.0
) -> list[asyncio.Task]:
    """One /api/branches request per `low` (each a distinct computation), started in order."""
    asked = []
    for low in lows:
        body = {**BASE, "parameter": parameter, "low": low, "high": high}
        asked.append(asyncio.create_task(client.post("/api/branches", json=body)))
        await asyncio.sleep(gap)
    return asked


async def test_analyses_never_take_every_simulation_thread(app, client, monkeypatch):
    release, entered = await _held(monkeypatch, branches_module, "run_branches")
    # more branch requests than there are threads of either kind, each a distinct computation
    n = L.ANALYSIS_THREADS + L.SIMULATION_THREADS + 1
    asked = await _ask_branches(client, "touchdown_angle", [60.0 + k for k in range(n)], 75.0)
    try:
        await _wait_entered(entered, L.ANALYSIS_THREADS)  # every analysis thread is held
        await asyncio.sleep(0.2)
        r = await asyncio.wait_for(
            client.post("/api/simulate", json={**BASE, "stiffness": 10_321.0}), 30
        )
        assert r.status_code == 200 and r.json()["status"] == "completed"
        # the dashboard's own slider path too
        r = await asyncio.wait_for(
            client.post("/api/figures?px=400", json={**BASE, "stiffness": 10_322.0}), 30
        )
        assert r.status_code == 200
    finally:
        release.set()
    answers = await asyncio.gather(*asked)
    assert [a.status_code for a in answers] == [200] * len(asked)


async def test_the_dashboards_gait_search_runs_on_an_analysis_thread(app, client, monkeypatch):
    release, entered = await _held(monkeypatch, panels_module, "find_gaits")
    names: list[str] = []
    original = panels_module._gaits_answer

    def recorded(*args):
        names.append(threading.current_thread().name)
        return original(*args)

    monkeypatch.setattr(panels_module, "_gaits_answer", recorded)
    task = asyncio.create_task(client.post("/api/figures/gaits?px=400", json=BASE))
    try:
        await _wait_entered(entered, 1)
    finally:
        release.set()
    r = await task
    assert r.status_code == 200 and r.json()["gaits"]
    assert names and names[0].startswith("walker-analysis"), names
    assert runtime(app).analyses.threads == L.ANALYSIS_THREADS


async def test_another_clients_analysis_waits_for_one_turn_not_the_backlog(app, monkeypatch):
    """Client a asks for more branch diagrams than there are analysis threads; client b's gait
    search then starts after at most one more of a's, not after all of them."""
    release, entered = await _held(monkeypatch, branches_module, "run_branches")
    started: list[str] = []
    original = branches_module.cached_branches

    def recorded(rt, body):
        started.append(f"a{body.low:g}")
        return original(rt, body)

    monkeypatch.setattr(branches_module, "cached_branches", recorded)
    original_gaits = gaits_module._cached_gaits

    def recorded_gaits(rt, body):
        started.append("b")
        return original_gaits(rt, body)

    monkeypatch.setattr(gaits_module, "_cached_gaits", recorded_gaits)
    a, b = _clients(app, "10.0.0.1", "10.0.0.2")
    backlog = L.ANALYSIS_THREADS + 3
    async with a, b:
        lows = [50.0 + k for k in range(backlog)]
        asked = await _ask_branches(a, "touchdown_angle", lows, 75.0, gap=0.05)  # in this order
        try:
            await _wait_entered(entered, L.ANALYSIS_THREADS)
            await asyncio.sleep(0.2)  # the rest of a's queued
            assert runtime(app).analyses.held("10.0.0.1") == backlog
            theirs = asyncio.create_task(b.post("/api/gaits", json={**BASE, "stiffness": 10_123.0}))
            await asyncio.sleep(0.2)
        finally:
            release.set()
        r = await asyncio.wait_for(theirs, 60)
        assert r.status_code == 200 and r.json()["gaits"], r.text
        answers = await asyncio.gather(*asked)
    assert [x.status_code for x in answers] == [200] * backlog
    assert started.index("b") <= L.ANALYSIS_THREADS + 1, started  # FIFO: last
    assert started.index("b") < len(started) - 1, started


async def test_a_client_with_too_many_analyses_gets_a_429_and_others_do_not(app, monkeypatch):
    pool = runtime(app).analyses
    monkeypatch.setattr(pool, "per_client", 2)
    release, entered = await _held(monkeypatch, branches_module, "run_branches")
    a, b = _clients(app, "10.0.0.3", "10.0.0.4")
    async with a, b:
        asked = await _ask_branches(a, "stiffness", [8e3, 8e3 + 1], 12e3)
        try:
            await _wait_entered(entered, 1)
            for _ in range(100):
                if pool.held("10.0.0.3") == 2:
                    break
                await asyncio.sleep(0.02)
            r = await a.post("/api/gaits", json=BASE)
            assert r.status_code == 429, r.text
            assert "at most 2 at once" in r.json()["detail"], r.text
            theirs = asyncio.create_task(b.post("/api/gaits", json={**BASE, "energy": 805.0}))
            await asyncio.sleep(0.1)
        finally:
            release.set()
        assert (await asyncio.wait_for(theirs, 60)).status_code == 200
        assert [x.status_code for x in await asyncio.gather(*asked)] == [200, 200]


def test_an_analysis_whose_client_went_away_never_runs(base_url, monkeypatch):
    """A real server (uvicorn): a request that waits for an analysis thread and is given up
    (a tab that moved on aborts it) leaves the queue without running."""
    release, entered = threading.Event(), threading.Semaphore(0)
    original, started = branches_module.run_branches, []

    def held(*args, **kwargs):
        entered.release()
        release.wait(60)
        return original(*args, **kwargs)

    def recorded(rt, body):
        started.append(body.low)
        return cached(rt, body)

    cached = branches_module.cached_branches
    monkeypatch.setattr(branches_module, "run_branches", held)
    monkeypatch.setattr(branches_module, "cached_branches", recorded)
    body = {**BASE, "parameter": "touchdown_angle", "high": 75.0}
    holders = [
        threading.Thread(
            target=httpx.post,
            args=(f"{base_url}/api/branches",),
            kwargs={"json": {**body, "low": 50.0 + k}, "timeout": 120},
        )
        for k in range(L.ANALYSIS_THREADS)
    ]
    try:
        for t in holders:
            t.start()
        for _ in holders:
            assert entered.acquire(timeout=60), "an analysis never started"
        with pytest.raises(httpx.ReadTimeout):
            httpx.post(f"{base_url}/api/branches", json={**body, "low": 49.0}, timeout=1.0)
        time.sleep(5 * L.DISCONNECT_POLL_SECONDS)  # the server notices
    finally:
        release.set()
        for t in holders:
            t.join(120)
    r = httpx.post(f"{base_url}/api/branches", json={**body, "low": 48.0}, timeout=120)
    assert r.status_code == 200
    assert 49.0 not in started and 48.0 in started, started
