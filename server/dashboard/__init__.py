"""The dashboard: the page and its files (`pages`), the figure routes behind its panels
(`panels`; the gait-branches diagram: `branches`), one session per browser tab with its control
websocket and downloads (`sessions`), the viser 3D scene animated by one thread (`scene`) and the
websocket relay to it (`relay`), all on the app's one port. Exposes `mount(app)` and
`lifespan(app)`; imports `server.figures`, the request schemas and encoding of `server.api`, and
`walker_core`; nothing from `server.report` or `server.cli`.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.concurrency import run_in_threadpool

from . import branches, pages, panels, relay, scene, sessions

__all__ = ["lifespan", "mount"]


def mount(app: FastAPI) -> None:
    """Add the dashboard's routes to app."""
    sessions.mount(app)
    panels.mount(app)
    branches.mount(app)
    pages.mount(app)


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Start the viser scene server and animator; stop them (and every session) on shutdown."""
    host = scene.SceneHost()
    await run_in_threadpool(host.start)
    app.state.scene_host = host
    app.state.relay_stats = relay.RelayStats()
    app.state.exports = sessions.Exports()
    try:
        yield
    finally:
        app.state.scene_host = None
        app.state.exports.close()
        await run_in_threadpool(host.stop)
