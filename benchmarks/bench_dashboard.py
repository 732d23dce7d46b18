"""Dashboard benchmarks (not tests): slider-to-panels latency in headless Chromium, and the 3D
frame rate each of 20 simultaneous sessions receives.

    .venv/bin/python benchmarks/bench_dashboard.py [--steps 16] [--gap 0.6] [--sessions 20]
        [--seconds 5] [--latency-only] [--cases playing,paused] [--ahead on,off]

Starts `walker serve` on a free loopback port in a subprocess. Latency: headless Debian
Chromium (software WebGL), a 1440 x 900 page, the stiffness slider focused and stepped with the
arrow keys (`--steps` presses, `--gap` s apart); each step is timed in the page from the key
event's timestamp to `walkerDashboard.rendered` advancing (the readout and the panels on screen
drawn with the answer; any debounce included), once with the 3D scene playing and once paused,
each with the page's step drawn ahead (webui/ahead.js: the next arrow-key step is fetched and
drawn into hidden panels, a press swaps them in) and without it (`?ahead=0`: every step asks
the server and draws its panels after the press, as a drag or a typed value always does).
Frames: each session is a Python websocket client speaking viser's protocol through the
same-origin relay (`/viser/ws/{id}/{token}`), with its control websocket open and a 10 s run
loaded; it counts the scene messages it receives.
Targets (issue 12): latency p95 <= 250 ms playing, <= 120 ms paused; (issue 5) every session
>= 30 frames/s.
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
VIEWPORT = (1440, 900)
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
    for _ in range(1200):  # a cold numba cache on a loaded machine takes a minute or more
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


# Installed in the page before the steps: records the time of every key press on the stiffness
# slider (the event's own timestamp, so the time the event waited for a busy main thread counts)
# and of every advance of `walkerDashboard.rendered` (a setter on the page's state object).
_PROBE = """() => {
  const b = (window.__bench = { presses: [], rendered: [] });
  document.getElementById('stiffness-range').addEventListener(
    'keydown', (e) => b.presses.push(e.timeStamp), { capture: true });
  let value = walkerDashboard.rendered;
  Object.defineProperty(walkerDashboard, 'rendered', {
    get: () => value,
    set: (v) => {
      value = v;
      b.rendered.push([v, performance.now(), { ...walkerDashboard.timing }]);
    },
  });
}"""


def bench_latency(
    base: str, steps: int, playing: bool, gap: float, ahead: bool = True
) -> tuple[list, list]:
    """Key presses on the stiffness slider -> `walkerDashboard.rendered` advancing, in ms.

    Returns the latencies and the page's own timing ({request_ms, render_ms, ahead}) of each
    step. ahead=False: the page with ?ahead=0."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": VIEWPORT[0], "height": VIEWPORT[1]})
        page.goto(base + ("/" if ahead else "/?ahead=0"))
        page.wait_for_function(
            "() => window.walkerDashboard && walkerDashboard.rendered >= 1", timeout=60_000
        )
        page.wait_for_function("() => walkerDashboard.t > 0.3", timeout=60_000)  # 3D connected
        if not playing:
            page.click("#play")
            page.wait_for_function("() => !walkerDashboard.playing", timeout=90_000)
        time.sleep(3.0)  # the page settles (gaits, frame pacing)
        page.evaluate(_PROBE)
        page.focus("#stiffness-range")
        key = "ArrowRight" if playing else "ArrowLeft"
        if not playing:  # start from the top so ArrowLeft has room
            for _ in range(steps):
                page.keyboard.press("ArrowRight")
                time.sleep(0.05)
            page.wait_for_function(
                "() => walkerDashboard.rendered >= walkerDashboard.seq", timeout=120_000
            )
            time.sleep(gap + 1.0)
        latencies, timings = [], []
        for _ in range(steps):
            n = page.evaluate("__bench.rendered.length")
            page.keyboard.press(key)
            page.wait_for_function(f"() => __bench.rendered.length > {n}", timeout=120_000)
            press, (_seq, done, timing) = page.evaluate(
                "[__bench.presses.at(-1), __bench.rendered.at(-1)]"
            )
            latencies.append(done - press)
            timings.append(timing)
            time.sleep(gap)
        if playing:
            assert page.evaluate("walkerDashboard.playing"), "the 3D scene stopped playing"
        browser.close()
    return latencies, timings


def _report(label: str, lat: list[float], timings: list[dict], target: float) -> None:
    req = [t.get("request_ms", float("nan")) for t in timings]
    ren = [t.get("render_ms", float("nan")) for t in timings]
    early = sum(1 for t in timings if t.get("ahead"))
    print(
        f"{label}: {len(lat)} key presses: p50 {statistics.median(lat):.0f} ms, "
        f"p95 {percentile(lat, 95):.0f} ms, max {max(lat):.0f} ms (target p95 <= {target:.0f} ms);"
        f" page timing medians: request {statistics.median(req):.0f} ms, "
        f"render {statistics.median(ren):.0f} ms; {early} of {len(lat)} drawn ahead"
    )
    missed = [x for x, t in zip(lat, timings, strict=True) if not t.get("ahead")]
    if early and missed:
        print(f"    the {len(missed)} not drawn ahead: " + ", ".join(f"{x:.0f}" for x in missed))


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
    ap.add_argument("--steps", type=int, default=16, help="key presses per case")
    ap.add_argument("--gap", type=float, default=0.6, help="seconds between key presses")
    ap.add_argument("--sessions", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--latency-only", action="store_true", help="skip the frame-rate part")
    ap.add_argument(
        "--cases",
        default="playing,paused",
        help="latency cases to run, comma-separated: playing, paused (default both)",
    )
    ap.add_argument(
        "--ahead",
        default="on,off",
        help="the page with its step drawn ahead (on), with ?ahead=0 (off), or both (default)",
    )
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}; load average at start: {os.getloadavg()[0]:.2f}")
    port = free_port()
    proc = start_server(port)
    try:
        base = f"http://127.0.0.1:{port}"
        cases = {c.strip() for c in args.cases.split(",")}
        for ahead in (a.strip() == "on" for a in args.ahead.split(",")):
            for playing, target in ((True, 250.0), (False, 120.0)):
                if ("playing" if playing else "paused") not in cases:
                    continue
                lat, timings = bench_latency(base, args.steps, playing, args.gap, ahead)
                label = ("3D playing" if playing else "3D paused ") + (
                    ", ahead on " if ahead else ", ahead off"
                )
                _report(label, lat, timings, target)
        print(f"load average after the latency part: {os.getloadavg()[0]:.2f}")
        if args.latency_only:
            return
        time.sleep(5.0)  # let the browser of the latency part shut down (it takes a core)
        rates = asyncio.run(bench_frames(port, args.sessions, args.seconds))
        status = json.loads(urllib.request.urlopen(base + "/api/dashboard/status").read())
        print(
            f"{args.sessions} sessions, frames/s each: min {min(rates):.1f}, mean "
            f"{statistics.mean(rates):.1f}, max {max(rates):.1f} (target >= 30 each)"
        )
        print(f"sessions left open after the run: {status['sessions']}")
    finally:
        proc.terminate()
        proc.wait(timeout=20)


if __name__ == "__main__":
    main()
