"""Load benchmark of the REST API over loopback against a real `walker serve` process.

1. Simulate load: `--clients` concurrent keep-alive clients (16) POST /api/simulate, each a 10 s
   run sampled at 200 Hz with its own parameters (no two requests alike, so the cache does not
   help), for `--requests` requests or `--seconds`, whichever ends first. Reports requests/s,
   latency percentiles and errors, and the ratio to the baseline measured in this run: the same
   work (simulate + JSON encoding) done in-process on one core with no HTTP.
2. Health while a map runs: POST a `--map-size` x `--map-size` stability map, then GET
   /api/health every 20 ms for `--health-seconds`; reports p50/p99 next to the idle baseline.

The client is a minimal HTTP/1.1 keep-alive client on asyncio streams, so that it takes little
of the machine's CPU from the server it measures.

    .venv/bin/python benchmarks/bench_api_load.py [--clients 16] [--requests 4000] [--workers 1]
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from server.api.encoding import dumps  # noqa: E402
from walker_core import WalkerParams, simulate  # noqa: E402


class Connection:
    """One keep-alive HTTP/1.1 connection (Content-Length bodies only, as uvicorn sends)."""

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def request(self, method: str, path: str, body: bytes = b"") -> tuple[int, bytes]:
        if self.reader is not None and self.reader.at_eof():  # the server closed an idle one
            self.close()
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        head = (
            f"{method} {path} HTTP/1.1\r\nHost: {self.host}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
        )
        self.writer.write(head.encode() + body)
        await self.writer.drain()
        status_line = await self.reader.readline()
        status = int(status_line.split()[1])
        length = 0
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b""):
                break
            name, _, value = line.decode("latin-1").partition(":")
            if name.strip().lower() == "content-length":
                length = int(value)
        return status, await self.reader.readexactly(length)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        self.reader = self.writer = None


def varied_request(rng: random.Random) -> dict:
    return {
        "touchdown_angle": round(rng.uniform(64.0, 72.0), 6),
        "stiffness": round(rng.uniform(8_000.0, 20_000.0), 3),
        "energy": round(rng.uniform(800.0, 850.0), 4),
        "duration": 10.0,
        "sample_dt": 0.005,
    }


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


async def simulate_load(host, port, clients, n_requests, seconds, seed=1):
    rng = random.Random(seed)
    bodies = [json.dumps(varied_request(rng)).encode() for _ in range(n_requests)]
    latencies: list[float] = []
    errors: list[str] = []
    nxt = 0
    deadline = time.perf_counter() + seconds

    async def client() -> None:
        nonlocal nxt
        conn = Connection(host, port)
        try:
            while nxt < len(bodies) and time.perf_counter() < deadline:
                body = bodies[nxt]
                nxt += 1
                t0 = time.perf_counter()
                try:
                    status, data = await conn.request("POST", "/api/simulate", body)
                except (OSError, asyncio.IncompleteReadError, ValueError) as exc:
                    errors.append(repr(exc))
                    conn.close()
                    conn = Connection(host, port)
                    continue
                latencies.append(time.perf_counter() - t0)
                if status != 200 or not data.startswith(b'{"status":'):
                    errors.append(f"{status}: {data[:120]!r}")
        finally:
            conn.close()

    t0 = time.perf_counter()
    await asyncio.gather(*(client() for _ in range(clients)))
    return time.perf_counter() - t0, latencies, errors


async def health_probe(host, port, seconds, interval=0.02, stop=None):
    conn = Connection(host, port)
    lat, errors = [], 0
    end = time.perf_counter() + seconds
    try:
        while time.perf_counter() < end and not (stop is not None and stop.is_set()):
            t0 = time.perf_counter()
            status, _ = await conn.request("GET", "/api/health")
            lat.append(time.perf_counter() - t0)
            errors += status != 200
            await asyncio.sleep(interval)
    finally:
        conn.close()
    return lat, errors


async def map_phase(host, port, size, seconds):
    conn = Connection(host, port)
    body = json.dumps({
        "energy": 810.0,
        "touchdown_angles": {"start": 60.0, "stop": 80.0, "num": size},
        "stiffnesses": {"start": 5_000.0, "stop": 40_000.0, "num": size},
    }).encode()  # fmt: skip
    status, data = await conn.request("POST", "/api/stability-maps", body)
    if status not in (200, 202):
        conn.close()
        return None, f"map not started: {status} {data[:200]!r}"
    job = json.loads(data)
    await asyncio.sleep(1.0)  # let the pool start and the cells flow
    lat, errors = await health_probe(host, port, seconds)
    conn.close()  # idle past the keep-alive timeout
    _, data = await conn.request("GET", f"/api/stability-maps/{job['id']}")
    state = json.loads(data)
    await conn.request("DELETE", f"/api/stability-maps/{job['id']}")
    conn.close()
    return (lat, errors), f"map {state['status']}: {state['done']} / {state['total']} cells"


def baseline_rate(n: int, seed=1) -> float:
    """In-process simulate + orjson encoding of the same kind of request, one core."""
    rng = random.Random(seed + 1)
    reqs = [varied_request(rng) for _ in range(n)]
    simulate(WalkerParams(), 10.0, 0.005)
    t0 = time.perf_counter()
    for r in reqs:
        p = WalkerParams(touchdown_angle=r["touchdown_angle"], stiffness=r["stiffness"],
                         energy=r["energy"])  # fmt: skip
        dumps(simulate(p, r["duration"], r["sample_dt"]).to_dict(arrays="numpy"))
    return n / (time.perf_counter() - t0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ms(x: float) -> str:
    return f"{1000 * x:.1f} ms"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--requests", type=int, default=4000)
    ap.add_argument("--seconds", type=float, default=30.0, help="cap on the simulate phase")
    ap.add_argument("--workers", type=int, default=1, help="walker serve --workers")
    ap.add_argument("--map-size", type=int, default=100)
    ap.add_argument("--health-seconds", type=float, default=15.0)
    ap.add_argument("--skip-map", action="store_true")
    args = ap.parse_args()

    host, port = "127.0.0.1", free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--host", host, "--port", str(port),
         "--workers", str(args.workers), "--log-level", "warning"],
        cwd=ROOT, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    try:
        t_start = time.perf_counter()
        while True:
            try:
                with socket.create_connection((host, port), timeout=1):
                    break
            except OSError:
                if proc.poll() is not None or time.perf_counter() - t_start > 120:
                    raise SystemExit("walker serve did not start") from None
                time.sleep(0.2)
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
        base = baseline_rate(500)
        print(f"baseline (in-process simulate + encode, 1 core): {base:.0f} runs/s")

        idle, _ = asyncio.run(health_probe(host, port, 3.0))
        asyncio.run(simulate_load(host, port, args.clients, 200, 10.0, seed=99))  # warm up

        async def load_and_probe():
            stop = asyncio.Event()
            probe = asyncio.create_task(health_probe(host, port, args.seconds, stop=stop))
            result = await simulate_load(host, port, args.clients, args.requests, args.seconds)
            stop.set()
            return result, (await probe)[0]

        (wall, lat, errors), busy = asyncio.run(load_and_probe())
        rate = len(lat) / wall
        print(f"\nsimulate: {args.clients} clients, 10 s runs at 200 Hz, varied parameters, "
              f"--workers {args.workers}")  # fmt: skip
        print(f"  requests {len(lat)} in {wall:.2f} s = {rate:.0f} req/s "
              f"(target >= 200; {rate / base:.2f} x the in-process baseline)")  # fmt: skip
        print(f"  latency p50 {ms(percentile(lat, 50))}, p90 {ms(percentile(lat, 90))}, "
              f"p99 {ms(percentile(lat, 99))} (target <= 250 ms), max {ms(max(lat))}")  # fmt: skip
        print(f"  errors {len(errors)}" + (f": {errors[:3]}" if errors else ""))
        print(f"  /api/health meanwhile: p50 {ms(percentile(busy, 50))}, "
              f"p99 {ms(percentile(busy, 99))} ({len(busy)} probes)")  # fmt: skip

        print(f"\nhealth idle: p50 {ms(percentile(idle, 50))}, p99 {ms(percentile(idle, 99))} "
              f"({len(idle)} probes)")  # fmt: skip
        if not args.skip_map:
            probe, note = asyncio.run(map_phase(host, port, args.map_size, args.health_seconds))
            if probe is None:
                print(f"health during map: {note}")
            else:
                hl, herr = probe
                print(
                    f"health during a {args.map_size} x {args.map_size} map: p50 "
                    f"{ms(percentile(hl, 50))}, p99 {ms(percentile(hl, 99))} (target <= 20 ms), "
                    f"max {ms(max(hl))}, {len(hl)} probes, {herr} errors; "
                    f"p99 / idle p99 = {percentile(hl, 99) / percentile(idle, 99):.1f}; {note}"
                )
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
        print(f"\nserver exit status {proc.returncode}")


if __name__ == "__main__":
    main()
