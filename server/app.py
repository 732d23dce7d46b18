"""The FastAPI application: `create_app()` mounts the REST API (`server.api`) and the dashboard
(`server.dashboard`: the page, its panels and the relayed viser scene) on one port. No physics
here.

Each part contributes `mount(app)` (routes) and `lifespan(app)` (an async context manager that
owns its pools, background tasks and servers). Around everything sits the cross-site guard
(`server.api.security.SiteGuard`: Origin and Host checks, security headers).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import AsyncExitStack, asynccontextmanager

from fastapi import FastAPI

import walker_core

from . import api, dashboard
from .api import limits as L
from .api.security import Security, SiteGuard

#: uvicorn settings every way of serving the app uses (`walker serve`, tests, benchmarks).
#: No permessage-deflate: compressing every relayed 3D frame cost the event loop most of its
#: time with 20 tabs open, and the frames are small msgpack messages on a LAN.
#: A browser may send at most WS_MAX_MESSAGE_BYTES per websocket message (viser's client sends
#: camera updates of a few hundred bytes; the control socket small JSON).
UVICORN_SETTINGS = {
    "ws_per_message_deflate": False,
    "timeout_graceful_shutdown": 5,
    "ws_max_size": L.WS_MAX_MESSAGE_BYTES,
}


def create_app(security: Security | None = None) -> FastAPI:
    """A new application instance (tests create one each; `walker serve` runs one). security:
    the Origin / Host settings (default: from the environment `walker serve` sets)."""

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
    app.add_middleware(SiteGuard, security=security)
    return app
