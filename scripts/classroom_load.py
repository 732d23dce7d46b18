"""How many students can one machine serve? Simulated students against a real `walker serve`.

Each student does what the dashboard does on one slider change, then thinks for --think seconds:
POST /api/figures (simulate 10 s at 5 ms and build the Figures 3-9), then, together,
POST /api/gaits (find_gaits + convergence) and POST /api/figures/gaits (Figure 7 redrawn).
Every student draws fresh random parameters near the assignment's, so the server's caches do not
help. With --tabs each student also holds a dashboard tab's 3D session the way the page does: the
control websocket /api/dashboard/sessions/{id} and a viser client through the relay
/viser/ws/{id}/{token}
(it sends a camera message, as the browser does, and then receives the animation), and the
parameter changes go to that session, so the server animates every student's walker at once.
For each class size the script prints the parameter changes served per second, the p50 / p95
latency of the panels (/api/figures) and of the whole change (with the gait verdict), and with
--tabs the animation frames each tab received per second (the lowest tab and the median).

    .venv/bin/python scripts/classroom_load.py --students 1,10,20,40 --seconds 20 --tabs
    .venv/bin/python scripts/classroom_load.py --url http://127.0.0.1:8000   # a running server

Without --url it starts `walker serve` on a free loopback port and stops it at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import msgspec
import numpy as np
import websockets
from viser import __version__ as viser_version
from viser._messages import ViewerCameraMessage


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_server() -> tuple[subprocess.Popen, str]:
    port = _free_port()
    walker = Path(sys.executable).parent / "walker"
    proc = subprocess.Popen(
        [str(walker), "serve", "--host", "127.0.0.1", "--port", str(port)]
        + ["--log-level", "warning"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    for _ in range(240):
        try:
            if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            break
        time.sleep(0.25)
    proc.kill()
    raise SystemExit("walker serve did not start")


def _params(rng: random.Random, duration: float) -> tuple[dict, dict]:
    p = {
        "touchdown_angle": round(rng.uniform(66.0, 70.0), 3),
        "stiffness": round(rng.uniform(8000.0, 14000.0), 1),
        "energy": round(rng.uniform(800.0, 830.0), 2),
    }
    return {**p, "duration": duration, "sample_dt": 0.005}, {**p, "convergence": True}


_CAMERA = msgspec.msgpack.encode(
    ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -3.0, 1.0), fov=1.0, near=0.01, far=100.0,
        image_height=600, image_width=800, look_at=(0.0, 0.0, 0.9), up_direction=(0.0, 0.0, 1.0),
    ).as_serializable_dict()
)  # fmt: skip


async def _tab(url, sid, ready, stop, frames, token: list):
    """One dashboard tab's 3D side: control socket (its first message gives the session's token)
    + viser client through the relay; counts animation frames."""
    ws_url = url.replace("http://", "ws://")
    async with websockets.connect(f"{ws_url}/api/dashboard/sessions/{sid}") as control:
        hello = json.loads(await control.recv())
        token.append(hello["token"])
        async with websockets.connect(
            f"{ws_url}/viser/ws/{sid}/{hello['token']}", subprotocols=[f"viser-v{viser_version}"],
            max_size=None,
        ) as scene:  # fmt: skip
            await _count(control, scene, ready, stop, frames)


async def _count(control, scene, ready, stop, frames) -> None:
    await scene.send(_CAMERA)
    ready.set()
    counted = None  # frames are counted once the first run is in the scene

    async def drain_control():
        async for _ in control:
            pass

    drain = asyncio.create_task(drain_control())
    try:
        while not stop.is_set():
            try:
                await asyncio.wait_for(scene.recv(), timeout=0.5)
            except TimeoutError:
                continue
            if counted is None:
                counted = [time.perf_counter(), 0]
            counted[1] += 1
    finally:
        drain.cancel()
    if counted is not None:
        frames.append(counted[1] / max(time.perf_counter() - counted[0], 1e-9))
    else:
        frames.append(0.0)


async def _student(client, rng, deadline, think, duration, out, url=None, frames=None) -> None:
    sid = f"load{rng.getrandbits(64):016x}"
    stop, ready, tab, token = asyncio.Event(), asyncio.Event(), None, []
    if frames is not None:
        tab = asyncio.create_task(_tab(url, sid, ready, stop, frames, token))
        await asyncio.wait_for(ready.wait(), 30)
    headers = {"X-Walker-Session-Token": token[0]} if token else {}
    await asyncio.sleep(rng.uniform(0, think))  # students do not all move at once
    seq = 0
    while time.perf_counter() < deadline:
        sim, gaits = _params(rng, duration)
        seq += 1
        t0 = time.perf_counter()
        try:
            query = f"?session={sid}&seq={seq}" if tab is not None else ""
            r = await client.post(f"/api/figures{query}", json=sim, headers=headers)
            t1 = time.perf_counter()
            g, f = await asyncio.gather(
                client.post("/api/gaits", json=gaits),
                client.post("/api/figures/gaits", json=sim),
            )
            t2 = time.perf_counter()
            ok = r.status_code == g.status_code == f.status_code == 200
        except httpx.HTTPError:
            t1 = t2 = time.perf_counter()
            ok = False
        out.append((t0, t1 - t0, t2 - t0, ok))
        await asyncio.sleep(think)
    if tab is not None:
        stop.set()
        await tab


async def _level(
    url: str, students: int, seconds: float, think: float, duration: float, tabs: bool = False
) -> dict:
    out: list[tuple[float, float, float, bool]] = []
    frames: list[float] | None = [] if tabs else None
    limits = httpx.Limits(max_connections=3 * students + 4)
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        start = time.perf_counter()
        deadline = start + seconds
        rngs = [random.Random(1000 * students + i) for i in range(students)]
        await asyncio.gather(
            *(_student(client, rng, deadline, think, duration, out, url, frames) for rng in rngs)
        )
        elapsed = time.perf_counter() - start
    panels = np.array([o[1] for o in out if o[3]])
    change = np.array([o[2] for o in out if o[3]])
    pct = lambda a, q: float(np.percentile(a, q)) if len(a) else float("nan")  # noqa: E731
    return {
        "students": students,
        "changes": len(out),
        "errors": sum(1 for o in out if not o[3]),
        "rate": len(panels) / elapsed,
        "panels_p50": pct(panels, 50),
        "panels_p95": pct(panels, 95),
        "change_p50": pct(change, 50),
        "change_p95": pct(change, 95),
        "fps_min": min(frames) if frames else float("nan"),
        "fps_median": float(np.median(frames)) if frames else float("nan"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", help="a running server (default: start one)")
    ap.add_argument("--students", default="1,5,10,20,40", help="class sizes, comma-separated")
    ap.add_argument("--seconds", type=float, default=20.0, help="seconds per class size (20)")
    ap.add_argument("--think", type=float, default=2.0, help="seconds between changes (2)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (10)")
    ap.add_argument("--tabs", action="store_true", help="each student also holds a 3D session")
    args = ap.parse_args()
    sizes = [int(s) for s in args.students.split(",")]
    proc = None
    url = args.url
    if url is None:
        proc, url = _start_server()
    try:
        # warm the server (numba caches, first imports) before measuring
        asyncio.run(_level(url, 1, 3.0, 0.0, args.duration))
        print(f"server {url}, {os.cpu_count()} cores; each student: one parameter change, then "
              f"{args.think:g} s thinking; {args.seconds:g} s per class size")  # fmt: skip
        print("students  changes/s  panels p50  panels p95  change p50  change p95  errors"
              "  3D fps min  3D fps median")  # fmt: skip
        for n in sizes:
            r = asyncio.run(_level(url, n, args.seconds, args.think, args.duration, args.tabs))
            print(
                f"{r['students']:8d}  {r['rate']:9.2f}  {r['panels_p50'] * 1e3:8.0f}ms"
                f"  {r['panels_p95'] * 1e3:8.0f}ms  {r['change_p50'] * 1e3:8.0f}ms"
                f"  {r['change_p95'] * 1e3:8.0f}ms  {r['errors']:6d}"
                f"  {r['fps_min']:10.1f}  {r['fps_median']:13.1f}",
                flush=True,
            )
    finally:
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    return 0


if __name__ == "__main__":
    sys.exit(main())
