"""Hostile-client benchmark (issue 13): the attacks of the issue against a real `walker serve` on
127.0.0.1, printing the server's RSS, its worker processes' RSS, /api/health p99 during each
attack, a real tab's 3D frames/s during attack 2, and the server's RSS and CPU 10 s after the
clients left.

    python benchmarks/bench_hostile.py                       # this checkout
    python benchmarks/bench_hostile.py --repo /tmp/before    # another checkout (same venv)

Loopback only, every loop bounded in count and in time. The attacks:
  1. 80 POST /api/simulate, 600 s runs whose walker reverses at 0.7 s (distinct energies).
  2. 30 dashboard sessions loaded with 600 s runs plus --tiny small ones, the way the old
     server allowed (POST /api/figures?session=<new id>, no tab); against a server that
     refuses tabless sessions, the same attacker opens real control websockets (up to the
     server's cap) and loads its runs into them. A real tab (control socket + viser client
     through the relay) counts the 3D frames it receives meanwhile.
  3. 4 waited and 45 fire-and-forget GETs of the 3D animation of a 600 s run.
  4. 20 sockets that send a 200,000-sample simulate request and never read, held 20 s.
Targets (issue 13): server RSS <= 600 MB during each attack, workers no larger than at idle,
server <= idle + 150 MB 10 s after, /api/health p99 <= 50 ms, the tab >= 30 frames/s in 2.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import psutil
import websockets

ROOT = Path(__file__).resolve().parents[1]
MB = 1024 * 1024
REVERSING = {"touchdown_angle": 30, "stiffness": 10000, "energy": 810, "duration": 600,
             "sample_dt": 0.0030000151}  # fmt: skip
LONG_RUN = {"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0, "duration": 600.0,
            "sample_dt": 0.005}  # fmt: skip
TINY_RUN = {"touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0, "duration": 1.0,
            "sample_dt": 0.01}  # fmt: skip
BIG_REQUEST = json.dumps({**LONG_RUN, "sample_dt": 0.0030000151}).encode()  # 200,000 samples


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(repo: Path, port: int) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(repo), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
         "--log-level", "critical"],
        cwd=repo, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


class Probe:
    """Samples the server's RSS, its children's RSS and /api/health latency in the background."""

    def __init__(self, pid: int, base: str) -> None:
        self.proc = psutil.Process(pid)
        self.base = base
        self.rss: list[float] = []
        self.workers: list[float] = []
        self.health_ms: list[float] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def server_rss(self) -> float:
        return self.proc.memory_info().rss / MB

    def workers_rss(self) -> float:
        total = 0
        for child in self.proc.children(recursive=True):
            with contextlib.suppress(psutil.Error):
                total += child.memory_info().rss
        return total / MB

    def cpu_seconds(self) -> float:
        t = self.proc.cpu_times()
        return t.user + t.system

    def start(self) -> None:
        self.rss, self.workers, self.health_ms = [], [], []
        self._stop.clear()
        self._threads = [threading.Thread(target=self._memory, daemon=True),
                         threading.Thread(target=self._health, daemon=True)]  # fmt: skip
        for t in self._threads:
            t.start()

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=10)

    def _memory(self) -> None:
        while not self._stop.wait(0.2):
            self.rss.append(self.server_rss())
            self.workers.append(self.workers_rss())

    def _health(self) -> None:
        with httpx.Client(timeout=10) as client:
            while not self._stop.wait(0.05):
                t0 = time.perf_counter()
                try:
                    client.get(self.base + "/api/health")
                    self.health_ms.append((time.perf_counter() - t0) * 1000)
                except httpx.HTTPError:
                    self.health_ms.append(10_000.0)  # counted as a 10 s answer

    def p99(self) -> float:
        v = sorted(self.health_ms)
        return v[min(len(v) - 1, int(0.99 * len(v)))] if v else float("nan")


# ----- a tab (control socket + viser client) that speaks either protocol -----
async def open_tab(ws_base: str, sid: str):
    """(control socket, token or None). The new server sends {type: session, token} first."""
    control = await websockets.connect(f"{ws_base}/api/dashboard/sessions/{sid}", max_size=None)
    token = None
    try:
        msg = json.loads(await asyncio.wait_for(control.recv(), 2.0))
        if msg.get("type") == "session":
            token = msg["token"]
    except (TimeoutError, websockets.ConnectionClosed):
        pass
    return control, token


async def load(client: httpx.AsyncClient, base: str, sid: str, token, body, seq: int = 1):
    headers = {"X-Walker-Session-Token": token} if token else {}
    return await client.post(
        f"{base}/api/figures?session={sid}&seq={seq}", json=body, headers=headers
    )


async def real_tab(base: str, seconds: float, ready: asyncio.Event, out: dict) -> None:
    import msgspec
    import viser
    from viser import _messages

    ws_base = base.replace("http://", "ws://")
    sid = "realtab" + os.urandom(6).hex()
    control, token = await open_tab(ws_base, sid)
    async with httpx.AsyncClient(timeout=60) as client:
        (await load(client, base, sid, token, {**TINY_RUN, "duration": 60.0})).raise_for_status()
    path = f"/viser/ws/{sid}/{token}" if token else f"/viser/ws/{sid}"
    viewer = await websockets.connect(
        ws_base + path, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
    )
    camera = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.75, -2.2, 1.05), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=640, look_at=(0.3, 0.0, 0.55), up_direction=(0.0, 0.0, 1.0),
    )  # fmt: skip
    await viewer.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
    await asyncio.sleep(1.5)
    ready.set()
    frames, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        try:
            await asyncio.wait_for(viewer.recv(), 1.0)
            frames += 1
        except TimeoutError:
            pass
    out["fps"] = frames / (time.perf_counter() - t0)
    await viewer.close()
    await control.close()


# ----- the attacks -----
async def attack_1(base: str) -> str:
    sem = asyncio.Semaphore(4)
    codes: dict[int, int] = {}
    async with httpx.AsyncClient(timeout=120) as client:

        async def one(i: int) -> None:
            async with sem:
                r = await client.post(
                    base + "/api/simulate", json={**REVERSING, "energy": 810 + i * 1e-6}
                )
                codes[r.status_code] = codes.get(r.status_code, 0) + 1

        await asyncio.gather(*(one(i) for i in range(80)))
    return f"answers {codes}"


async def attack_2(base: str, tiny: int, deadline_s: float) -> tuple[str, float]:
    ws_base = base.replace("http://", "ws://")
    ready, tab = asyncio.Event(), {}
    tab_task = asyncio.create_task(real_tab(base, 20.0, ready, tab))
    await ready.wait()
    deadline = time.monotonic() + deadline_s
    codes: dict[str, int] = {}
    sockets = []
    sem = asyncio.Semaphore(8)
    async with httpx.AsyncClient(timeout=120) as client:

        async def tabless(i: int, body) -> None:
            if time.monotonic() > deadline:
                return
            async with sem:
                r = await load(client, base, f"ghost{i:06d}x", None, body)
                key = f"tabless {r.status_code}"
                codes[key] = codes.get(key, 0) + 1

        await asyncio.gather(*(tabless(i, LONG_RUN) for i in range(30)))
        await asyncio.gather(*(tabless(1000 + i, TINY_RUN) for i in range(tiny)))
        # the same attacker, following the protocol: real control sockets, up to the cap
        for i in range(80):
            if time.monotonic() > deadline:
                break
            try:
                control, token = await open_tab(ws_base, f"held{i:06d}x")
            except (OSError, websockets.InvalidHandshake):
                codes["held refused"] = codes.get("held refused", 0) + 1
                continue
            if token is None and control.close_code is not None:
                codes["held refused"] = codes.get("held refused", 0) + 1
                continue
            sockets.append(control)
            r = await load(client, base, f"held{i:06d}x", token, LONG_RUN if i < 30 else TINY_RUN)
            key = f"held {r.status_code}"
            codes[key] = codes.get(key, 0) + 1
    await tab_task
    for s in sockets:
        await s.close()
    return f"answers {codes}", tab.get("fps", float("nan"))


async def attack_3(base: str) -> str:
    ws_base = base.replace("http://", "ws://")
    tabs = []
    async with httpx.AsyncClient(timeout=300) as client:
        for i in range(4):
            sid = f"export{i:04d}tab"
            control, token = await open_tab(ws_base, sid)
            (await load(client, base, sid, token, LONG_RUN)).raise_for_status()
            tabs.append((sid, token, control))

        def url(sid, token):
            q = f"?token={token}" if token else ""
            return f"{base}/api/dashboard/sessions/{sid}/animation.html{q}"

        async def waited(sid, token):
            t0 = time.perf_counter()
            try:
                r = await client.get(url(sid, token), timeout=240)
            except httpx.TimeoutException:
                return "no answer in 240 s", time.perf_counter() - t0
            return r.status_code, time.perf_counter() - t0

        waits = asyncio.gather(*(waited(sid, token) for sid, token, _ in tabs))
        await asyncio.sleep(0.5)  # the four waited exports are in first
        port = int(base.rsplit(":", 1)[1])
        for k in range(45):  # fire and forget: send the request, hang up at once
            sid, token, _ = tabs[k % 4]
            path = url(sid, token).split(str(port), 1)[1]
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
            s.close()
        await asyncio.sleep(0.5)
        t0 = time.perf_counter()
        try:
            await client.post(base + "/api/figures", json=TINY_RUN, timeout=120)
            figures = f"{(time.perf_counter() - t0) * 1000:.0f} ms"
        except httpx.TimeoutException:
            figures = "no answer in 120 s"
        try:
            done = await asyncio.wait_for(waits, 300)
        except TimeoutError:
            done = [("timed out", 300.0)]
    for _, _, control in tabs:
        await control.close()
    busy = await asyncio.to_thread(_busy_after, base)
    slowest = max(t for _, t in done)
    return (f"waited exports {[c for c, _ in done]} (slowest {slowest:.1f} s); "
            f"/api/figures during: {figures}; {busy}")  # fmt: skip


def _busy_after(base: str) -> str:
    """How long the server stays busy once the export clients have gone (CPU above 20 %)."""
    pid = int(os.environ.get("_BENCH_SERVER_PID", "0"))
    if not pid:
        return ""
    proc = psutil.Process(pid)
    busy_until, t0 = 0.0, time.monotonic()
    last = sum(proc.cpu_times()[:2])
    while time.monotonic() - t0 < 60:
        time.sleep(1.0)
        now = sum(proc.cpu_times()[:2])
        if now - last > 0.2:
            busy_until = time.monotonic() - t0
        elif time.monotonic() - t0 - busy_until > 5:
            break
        last = now
    return f"server busy for {busy_until:.0f} s after the clients left"


def attack_4(base: str, hold_s: float) -> str:
    port = int(base.rsplit(":", 1)[1])
    socks = []
    for _ in range(20):
        s = socket.create_connection(("127.0.0.1", port))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.sendall(
            f"POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: "
            f"application/json\r\nContent-Length: {len(BIG_REQUEST)}\r\n\r\n".encode()
            + BIG_REQUEST
        )
        socks.append(s)
    time.sleep(hold_s)  # never read
    for s in socks:
        s.close()
    return f"20 sockets held {hold_s:.0f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", type=Path, default=ROOT, help="checkout to serve (PYTHONPATH)")
    ap.add_argument("--tiny", type=int, default=2000, help="tiny tabless sessions in attack 2")
    ap.add_argument("--label", default=None)
    ap.add_argument("--only", default="1,2,3,4", help="attacks to run, e.g. 3,4")
    args = ap.parse_args()
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = start_server(args.repo.resolve(), port)
    rows = []
    try:
        deadline = time.monotonic() + 300
        while True:
            try:
                if httpx.get(base + "/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or proc.poll() is not None:
                raise SystemExit("walker serve did not come up")
            time.sleep(0.5)
        probe = Probe(proc.pid, base)
        os.environ["_BENCH_SERVER_PID"] = str(proc.pid)
        time.sleep(20)  # map workers warm up
        idle_rss, idle_workers = probe.server_rss(), probe.workers_rss()
        c0 = probe.cpu_seconds()
        time.sleep(5)
        idle_cpu = (probe.cpu_seconds() - c0) / 5 * 100
        print(f"{args.label or args.repo}: load {os.getloadavg()[0]:.1f}; idle server "
              f"{idle_rss:.0f} MB, workers {idle_workers:.0f} MB, "
              f"CPU {idle_cpu:.0f} %")  # fmt: skip
        attacks = [
            ("1 reversing runs", lambda: asyncio.run(attack_1(base))),
            ("2 sessions", lambda: asyncio.run(attack_2(base, args.tiny, 90.0))),
            ("3 3D export", lambda: asyncio.run(attack_3(base))),
            ("4 slow readers", lambda: attack_4(base, 20.0)),
        ]
        chosen = {int(a) for a in args.only.split(",")}
        for name, attack in [a for a in attacks if int(a[0][0]) in chosen]:
            probe.start()
            t0 = time.perf_counter()
            result = attack()
            seconds = time.perf_counter() - t0
            probe.stop()
            fps = None
            if isinstance(result, tuple):
                result, fps = result
            time.sleep(10)  # the clients left 10 s ago
            after_rss = probe.server_rss()
            c0 = probe.cpu_seconds()
            time.sleep(5)
            after_cpu = (probe.cpu_seconds() - c0) / 5 * 100
            row = {
                "attack": name, "seconds": seconds, "rss_max": max(probe.rss, default=0),
                "workers_max": max(probe.workers, default=0), "health_p99": probe.p99(),
                "fps": fps, "rss_after": after_rss, "cpu_after": after_cpu, "result": result,
                "load": os.getloadavg()[0],
            }  # fmt: skip
            rows.append(row)
            print(f"  {name}: {result}")
            print(f"    {seconds:.0f} s; server RSS max {row['rss_max']:.0f} MB, workers max "
                  f"{row['workers_max']:.0f} MB, /api/health p99 {row['health_p99']:.0f} ms"
                  + (f", real tab {fps:.0f} frames/s" if fps is not None else "")
                  + f"; 10 s after: RSS {after_rss:.0f} MB, CPU {after_cpu:.0f} %, load "
                  f"{row['load']:.1f}")  # fmt: skip
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
    print("| attack | server RSS max | workers max | /api/health p99 | tab frames/s | RSS 10 s "
          "after | CPU after |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        fps = "" if r["fps"] is None else f"{r['fps']:.0f}"
        print(f"| {r['attack']} | {r['rss_max']:.0f} MB | {r['workers_max']:.0f} MB | "
              f"{r['health_p99']:.0f} ms | {fps} | {r['rss_after']:.0f} MB | "
              f"{r['cpu_after']:.0f} % |")  # fmt: skip


if __name__ == "__main__":
    main()
