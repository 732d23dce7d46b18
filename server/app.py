"""The FastAPI application: `create_app()` mounts the REST API (`server.api`) and the dashboard
(`server.dashboard`: the page, its panels and the relayed viser scene) on one port. No physics
here.

Each part contributes `mount(app)` (routes) and `lifespan(app)` (an async context manager that
owns its pools, background tasks and servers).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import AsyncExitStack, asynccontextmanager

from fastapi import FastAPI

import walker_core

from . import api, dashboard

#: uvicorn settings every way of serving the app uses (`walker serve`, tests, benchmarks).
#: No permessage-deflate: compressing every relayed 3D frame cost the event loop most of its
#: time with 20 tabs open, and the frames are small msgpack messages on a LAN.
UVICORN_SETTINGS = {"ws_per_message_deflate": False, "timeout_graceful_shutdown": 5}


def create_app() -> FastAPI:
    """A new application instance (tests create one each; `walker serve` runs one)."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async with AsyncExitStack() as stack:
            await stack.enter_async_context(api.lifespan(app))
            await stack.enter_async_context(dashboard.lifespan(app))
            yield

    app = FastAPI(
        title="Spring-mass walker",
        version=walker_core.__version__,
        description="Simulate and analyse the bipedal spring-mass walking model.",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    api.mount(app)
    dashboard.mount(app)
    return app
