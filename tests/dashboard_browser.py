"""Helpers for the browser tests: a real server on a free port (in a thread) and headless Debian
Chromium through Playwright (never a downloaded browser)."""

from __future__ import annotations

import contextlib
import shutil
import socket
import threading
import time
import urllib.request

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def chromium_missing() -> bool:
    return shutil.which(CHROMIUM) is None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def serve(app=None):
    """`app` (default: `create_app()`) served by uvicorn on a free loopback port in a thread;
    yields its base URL once `/api/health` answers, and stops the server afterwards."""
    import uvicorn

    from server.app import UVICORN_SETTINGS, create_app

    port = free_port()
    config = uvicorn.Config(
        app or create_app(), host="127.0.0.1", port=port, log_level="warning", **UVICORN_SETTINGS
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):  # a cold numba cache on a loaded machine takes a minute or more
        try:
            urllib.request.urlopen(url + "/api/health", timeout=1)
            break
        except OSError:
            time.sleep(0.1)
    try:
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=15)
    assert not thread.is_alive(), "the server did not shut down"
