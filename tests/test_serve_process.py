"""`walker serve` as a real process on a free port: it answers the API and the offline docs, and
stops cleanly on SIGINT; bad arguments exit with status 2 and a one-line message."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

WALKER = [sys.executable, "-m", "server.cli"]
ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    port = _free_port()
    proc = subprocess.Popen(
        [*WALKER, "serve", "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        assert proc.poll() is None, proc.stdout.read()
        try:
            if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                break
        except httpx.TransportError:
            pass
        assert time.monotonic() < deadline, "walker serve did not come up"
        time.sleep(0.2)
    yield base, proc
    if proc.poll() is None:
        proc.kill()
        proc.wait(10)


def test_serve_answers_api_and_docs(server):
    base, _ = server
    with httpx.Client(base_url=base, timeout=60) as c:
        assert c.get("/api/health").json()["status"] == "ok"
        r = c.post("/api/simulate", json={"touchdown_angle": 68, "stiffness": 10000,
                                          "energy": 810, "duration": 1})  # fmt: skip
        assert r.status_code == 200
        body = r.json()
        assert body["status"] == "completed" and len(body["t"]) == len(body["x"]) == 201
        bad = c.post("/api/simulate", json={"touchdown_angle": 68, "stiffness": 0, "energy": 810})
        assert bad.status_code == 422 and "stiffness" in bad.json()["detail"]
        docs = c.get("/docs")
        assert docs.status_code == 200 and "/docs/assets/swagger-ui-bundle.js" in docs.text
        assert c.get("/docs/assets/swagger-ui-bundle.js").status_code == 200
        assert c.get("/openapi.json").json()["info"]["title"]


@pytest.mark.skipif(shutil.which("/usr/bin/chromium") is None, reason="Debian chromium missing")
def test_docs_render_offline_in_a_browser(server):
    """Swagger UI renders every operation with every request to another host blocked."""
    sync_api = pytest.importorskip("playwright.sync_api")
    base, _ = server
    outside: list[str] = []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path="/usr/bin/chromium", args=["--no-sandbox", "--disable-gpu"]
        )
        try:
            page = browser.new_page()

            def route(r):
                if r.request.url.startswith(base):
                    r.continue_()
                else:
                    outside.append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            page.goto(f"{base}/docs")
            page.wait_for_selector(".opblock-summary-path", timeout=30_000)
            paths = page.locator(".opblock-summary-path").all_inner_texts()
        finally:
            browser.close()
    for path in ("/api/health", "/api/defaults", "/api/simulate", "/api/gaits",
                 "/api/stability-maps", "/api/stability-maps/{job_id}"):  # fmt: skip
        assert any(path == p.strip().replace("\u200b", "") for p in paths), (path, paths)
    assert outside == []


def test_serve_stops_on_sigint(server):
    _, proc = server
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0


@pytest.mark.parametrize(
    "args, words",
    [
        (["--port", "70000"], ["--port", "65535"]),
        (["--workers", "0"], ["workers", "1 <= workers"]),
        (["--log-level", "loud"], ["--log-level", "invalid choice"]),
    ],
)
def test_serve_bad_arguments(args, words):
    r = subprocess.run([*WALKER, "serve", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in r.stderr


def test_serve_with_two_workers_shares_map_jobs():
    """--workers 2: a map started through one worker can be polled through either."""
    port = _free_port()
    proc = subprocess.Popen(
        [*WALKER, "serve", "--port", str(port), "--workers", "2", "--log-level", "warning"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            assert proc.poll() is None
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, "walker serve --workers 2 did not come up"
            time.sleep(0.3)
        body = {"energy": 810.0, "touchdown_angles": {"start": 66, "stop": 70, "num": 2},
                "stiffnesses": {"start": 9000, "stop": 11000, "num": 3}}  # fmt: skip
        # fresh connections, so requests spread over both workers
        r = httpx.post(f"{base}/api/stability-maps", json=body, timeout=60)
        assert r.status_code in (200, 202), r.text
        jid = r.json()["id"]
        statuses = []
        while time.monotonic() < deadline + 120:
            g = httpx.get(f"{base}/api/stability-maps/{jid}", timeout=30)
            assert g.status_code == 200, g.text  # never 404 from the other worker
            statuses.append(g.json()["status"])
            if statuses[-1] not in ("queued", "running") and len(statuses) >= 6:
                break
            time.sleep(0.2)
        assert statuses[-1] == "finished"
        assert g.json()["done"] == 6 and g.json()["result"]
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
