"""Fixtures shared by the REST and dashboard-route tests: the app with its lifespan (runtime,
pools, scene server) and an httpx client speaking ASGI to it, one of each per test module (a
module that needs a fresh app per test defines its own)."""

import httpx
import pytest
from asgi_lifespan import LifespanManager

from server.app import create_app


@pytest.fixture(scope="module")
def anyio_backend():
    return "asyncio"


@pytest.fixture(scope="module")
async def app():
    app = create_app()
    # generous: on 2 shared cores at load average 30 the scene server took over 60 s to stop
    async with LifespanManager(app, startup_timeout=180, shutdown_timeout=180):
        yield app


@pytest.fixture(scope="module")
async def client(app):
    transport = httpx.ASGITransport(app)
    async with httpx.AsyncClient(transport=transport, base_url="http://test", timeout=120) as c:
        yield c
