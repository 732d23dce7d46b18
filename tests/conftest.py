"""Fixtures shared by the tests, one of each per test module (a module that needs another one
defines its own): the app with its lifespan (runtime, pools, scene server) and an httpx client
speaking ASGI to it, for the REST and dashboard-route tests; the app served on a free loopback
port and headless Debian Chromium, for the browser tests."""

import httpx
import pytest
from asgi_lifespan import LifespanManager

from server.app import create_app

from .dashboard_browser import ARGS, CHROMIUM, serve


@pytest.fixture(scope="module")
def anyio_backend():
    return "asyncio"


@pytest.fixture(scope="module")
async def app():
    app = create_app()
    # generous: on 2 shared cores at load average 30 the scene server took over 60 s to stop
    async with LifespanManager(app, startup_timeout=300, shutdown_timeout=300):
        yield app


@pytest.fixture(scope="module")
async def client(app):
    transport = httpx.ASGITransport(app)
    async with httpx.AsyncClient(transport=transport, base_url="http://test", timeout=300) as c:
        yield c


@pytest.fixture(scope="module")
def base_url():
    """`create_app()` served by uvicorn on a free loopback port (tests/dashboard_browser.py)."""
    with serve() as url:
        yield url


@pytest.fixture(scope="module")
def browser():
    """Headless Debian Chromium through Playwright (never a downloaded browser)."""
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()
