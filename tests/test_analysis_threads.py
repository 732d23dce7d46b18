"""Analyses (gait searches, branches, robustness: up to seconds each) run on threads of their
own, one fewer than the cores: however many a client starts, a simulation still gets a thread
at once (one tab's branch diagrams must not stall another's slider)."""

from __future__ import annotations

import asyncio
import threading

import pytest

from server.api import branches as branches_module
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


async def test_analyses_never_take_every_simulation_thread(app, client, monkeypatch):
    release, entered = await _held(monkeypatch, branches_module, "run_branches")
    # more branch requests than there are threads of either kind, each a distinct computation
    asked = [
        asyncio.create_task(
            client.post(
                "/api/branches",
                json={**BASE, "parameter": "touchdown_angle", "low": 60.0 + k, "high": 75.0},
            )  # fmt: skip
        )
        for k in range(L.ANALYSIS_THREADS + L.SIMULATION_THREADS + 1)
    ]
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
    assert runtime(app).analyses._max_workers == L.ANALYSIS_THREADS
