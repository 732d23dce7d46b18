"""The API's per-app resources: the thread pools for simulations and for analyses (gait searches,
branches, robustness: apart, so analyses never hold every simulation thread; the analysis
threads take turns between clients, `fair`), the caches
(bounded by the bytes they hold), the budget of response bytes in flight and the stability-map
jobs (`Runtime`), created lazily per app (`runtime(app)`) so that routes work
in an app whose lifespan was not run; `lifespan(app)` warms them up and shuts them down.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import AsyncIterator, Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from typing import Any, TypeVar

from fastapi import FastAPI, HTTPException, Request

import walker_core
from walker_core import Trajectory, WalkerParams, simulate

from . import limits as L
from .cache import LRUCache, held_bytes
from .fair import ClientBusy, FairPool
from .flow import ResponseBudget
from .jobs import SHARED_DIR_ENV, MapJobs
from .schemas import ErrorResponse

T = TypeVar("T")

#: 429 of a route that runs an analysis (`Runtime.analyse`), for its OpenAPI `responses`
ANALYSES_BUSY = {
    429: {"model": ErrorResponse, "description": "This client already has "
          "`MAX_ANALYSES_PER_CLIENT` analyses queued or running."},
}  # fmt: skip


class Runtime:
    """Per-app resources: worker threads, caches, map jobs."""

    def __init__(self) -> None:
        self.threads = ThreadPoolExecutor(L.SIMULATION_THREADS, thread_name_prefix="walker-sim")
        self.analyses = FairPool(L.ANALYSIS_THREADS, L.MAX_ANALYSES_PER_CLIENT, "walker-analysis")
        self.simulations: LRUCache[Trajectory] = LRUCache(
            L.CACHE_MAX_ENTRIES, L.CACHE_MAX_BYTES, held_bytes
        )
        self.gaits: LRUCache[bytes] = LRUCache(64, L.GAIT_CACHE_MAX_BYTES, len)  # encoded answers
        self.robustness: LRUCache[bytes] = LRUCache(
            L.ROBUSTNESS_CACHE_ENTRIES, L.ROBUSTNESS_CACHE_MAX_BYTES, len
        )  # encoded answers
        self.responses = ResponseBudget()
        self.maps = MapJobs(shared_dir=os.environ.get(SHARED_DIR_ENV) or None)

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """fn(*args) on a simulation thread (milliseconds of work)."""
        return await asyncio.get_running_loop().run_in_executor(self.threads, fn, *args)

    async def analyse(self, request: Request, fn: Callable[..., T], *args: Any) -> T:
        """fn(*args) on an analysis thread (a gait search, branches, robustness: up to seconds),
        in the turn of the client that sent `request` (its address); 429 if that client has
        `MAX_ANALYSES_PER_CLIENT` analyses queued or running already. If the client goes away
        (a tab that moved on aborts its request) while the call still waits, it never runs."""
        try:
            future = self.analyses.submit(client_of(request), fn, *args)
        except ClientBusy as exc:
            raise HTTPException(429, str(exc)) from exc
        answer = asyncio.wrap_future(future)
        while not (await asyncio.wait({answer}, timeout=L.DISCONNECT_POLL_SECONDS))[0]:
            if await request.is_disconnected():
                future.cancel()  # still waiting: it never runs (running: its answer is dropped)
                raise HTTPException(499, "the client went away")
        return answer.result()

    def close(self) -> None:
        self.maps.shutdown()
        self.threads.shutdown(wait=True, cancel_futures=True)
        self.analyses.shutdown(wait=True, cancel_futures=True)


def client_of(request: Request) -> str:
    """Whose turn a request's analysis waits for: its client's address (behind a proxy or a NAT
    every client is the proxy's; then the analyses are first come, first served)."""
    return request.client.host if request.client is not None else "unknown"


def runtime(app: FastAPI) -> Runtime:
    rt = getattr(app.state, "walker_api", None)
    if rt is None:
        rt = app.state.walker_api = Runtime()
    return rt


def warm_up() -> None:
    """Load the compiled kernels (numba's cache) before the first request needs them."""
    simulate(WalkerParams(), 1.0, 0.01)
    walker_core.find_gaits(WalkerParams())


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    rt = runtime(app)
    await rt.run(warm_up)
    rt.maps.warm()
    try:
        yield
    finally:
        app.state.walker_api = None
        await asyncio.get_running_loop().run_in_executor(None, rt.close)
