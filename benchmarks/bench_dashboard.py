"""Dashboard benchmarks (not tests): slider-to-panels latency in headless Chromium, and the 3D
frame rate each of 20 simultaneous sessions receives.

    .venv/bin/python benchmarks/bench_dashboard.py [--moves 40] [--sessions 20] [--seconds 5]

Starts `walker serve` on a free loopback port in a subprocess. Latency: time
from a slider's input event to the page having redrawn every panel with the answer (debounce
included), measured in the page with performance.now(). Frames: each session is a Python
websocket client speaking viser's protocol through the same-origin relay
(`/viser/ws/{id}/{token}`), with its control websocket open and a 10 s run loaded; it counts
the scene messages it receives.
Targets (issue 5): latency p95 <= 150 ms; every session >= 30 frames/s.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "server.cli",
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--log-level",
            "warning",
        ],
        cwd=ROOT,
    )
    for _ in range(300):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=1)
            return proc
        except OSError:
            time.sleep(0.1)
    proc.terminate()
    raise RuntimeError("server did not start")


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]


def bench_latency(base: str, moves: int) -> list[float]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1500, "height": 1100})
        page.goto(base + "/")
        page.wait_for_function("walkerDashboard.rendered >= 1", timeout=60_000)
        time.sleep(1.0)
        out = []
        for k in range(moves):
            name, value = [
                ("touchdown_angle", 66 + (k % 5)),
                ("stiffness", 9 + (k % 7)),
                ("energy", 805 + (k % 9)),
            ][k % 3]
            ms = page.evaluate(
                """([name, value]) => new Promise((resolve) => {
                    const start = performance.now();
                    const before = walkerDashboard.seq;
                    const r = document.getElementById(name + '-range');
                    r.value = value; r.dispatchEvent(new Event('input'));
                    const poll = () => {
                      const s = walkerDashboard.seq;
                      if (s > before && walkerDashboard.rendered >= s) {
                        requestAnimationFrame(() => resolve(performance.now() - start));
                      } else { setTimeout(poll, 1); }
                    };
                    poll();
                })""",
                [name, value],
            )
            out.append(ms)
            time.sleep(0.15)
        browser.close()
    return out


async def one_session(base_ws: str, base_http: str, k: int, seconds: float) -> float:
    import httpx
    import msgspec
    import websockets
    from viser import _messages

    sid = f"bench{k:04d}session"
    control = await websockets.connect(f"{base_ws}/api/dashboard/sessions/{sid}")
    token = json.loads(await control.recv())["token"]  # the session's secret, sent first
    async with httpx.AsyncClient() as client:
        r = await client.post(
            f"{base_http}/api/figures?session={sid}&seq=1",
            json={"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0},
            headers={"X-Walker-Session-Token": token},
        )
        r.raise_for_status()
    viser_ws = await websockets.connect(
        f"{base_ws}/viser/ws/{sid}/{token}", subprotocols=["viser-v1.1.1"], max_size=None
    )
    camera = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.75, -2.2, 1.05),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=480,
        image_width=640,
        look_at=(0.3, 0.0, 0.55),
        up_direction=(0.0, 0.0, 1.0),
    )
    await viser_ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
    await asyncio.sleep(1.0)  # scene built, animation running
    frames, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        try:
            await asyncio.wait_for(viser_ws.recv(), timeout=1.0)
            frames += 1
        except TimeoutError:
            pass
    rate = frames / (time.perf_counter() - t0)
    await viser_ws.close()
    await control.close()
    return rate


async def bench_frames(port: int, sessions: int, seconds: float) -> list[float]:
    base_ws, base_http = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
    return list(
        await asyncio.gather(
            *(one_session(base_ws, base_http, k, seconds) for k in range(sessions))
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=40)
    ap.add_argument("--sessions", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    port = free_port()
    proc = start_server(port)
    try:
        base = f"http://127.0.0.1:{port}"
        lat = bench_latency(base, args.moves)
        print(
            f"slider -> updated panels, {len(lat)} moves: p50 {statistics.median(lat):.0f} ms,"
            f" p95 {percentile(lat, 95):.0f} ms, max {max(lat):.0f} ms (target p95 <= 150 ms)"
        )
        time.sleep(5.0)  # let the browser of the latency part shut down (it takes a core)
        rates = asyncio.run(bench_frames(port, args.sessions, args.seconds))
        status = json.loads(urllib.request.urlopen(base + "/api/dashboard/status").read())
        print(
            f"{args.sessions} sessions, frames/s each: min {min(rates):.1f}, mean "
            f"{statistics.mean(rates):.1f}, max {max(rates):.1f} (target >= 30 each)"
        )
        print(f"cores: {os.cpu_count()}; sessions left open after the run: {status['sessions']}")
    finally:
        proc.terminate()
        proc.wait(timeout=20)


if __name__ == "__main__":
    main()
