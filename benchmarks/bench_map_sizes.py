"""Wall time of the dashboard's stability map through the server's job route, per grid size: what
the map button can compute "in seconds", and how long its coarse first picture takes.

Starts `walker serve` on a free loopback port (a subprocess), computes one small map to warm the
worker processes, then for each size N x M (touchdown angle 60-80 deg x stiffness 5-30 kN/m at
810 J, walking and running, the dashboard's request) POSTs `/api/stability-maps`, polls it every
50 ms as the page does (200 ms there) and reports the wall time from POST to "finished", the cells
per second, and the ratio to the baseline measured in the same run: the dashboard's previous
default grid (21 x 26). Each size also gets its coarse grid, the page's first picture
(`coarse_grid`, as `coarseRequest` in webui/stability.js: at most 1/4 of the cells along each
axis and about 150 cells in all). Every request differs, so no job is reused.

    .venv/bin/python benchmarks/bench_map_sizes.py [--sizes 21x26,41x51,61x76,81x101,101x126]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_dashboard import free_port, start_server  # noqa: E402

BASELINE = (21, 26)  # the dashboard's default grid before the progressive map


def request(nx: int, ny: int, energy: float = 810.0) -> dict:
    return {
        "kind": "angle_stiffness", "energy": energy, "gaits": "both",
        "touchdown_angles": {"start": 60.0, "stop": 80.0, "num": nx},
        "stiffnesses": {"start": 5000.0, "stop": 30000.0, "num": ny},
    }  # fmt: skip


def call(base: str, path: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method="GET" if body is None else "POST",
                                 headers={"Content-Type": "application/json"})  # fmt: skip
    with urllib.request.urlopen(req, timeout=600) as r:
        return json.loads(r.read())


def map_seconds(base: str, body: dict) -> float:
    t0 = time.perf_counter()
    job = call(base, "/api/stability-maps", body)
    while job["status"] in ("queued", "running"):
        time.sleep(0.05)
        job = call(base, f"/api/stability-maps/{job['id']}")
    if job["status"] != "finished":
        raise SystemExit(f"map {body} ended {job['status']}: {job.get('error')}")
    return time.perf_counter() - t0


def coarse_grid(nx: int, ny: int) -> tuple[int, int] | None:
    """The page's first, coarse grid of an nx x ny map (webui/stability.js `coarseRequest`:
    COARSE_FACTOR 4, COARSE_CELLS 150, COARSE_MIN_CELLS 150); None below 150 cells."""
    if nx * ny < 150:
        return None
    factor = max(4, math.ceil(math.sqrt(nx * ny / 150)))
    return max(2, math.ceil(nx / factor)), max(2, math.ceil(ny / factor))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="21x26,41x51,61x76,81x101,101x126")
    args = ap.parse_args()
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    port = free_port()
    proc = start_server(port)
    base = f"http://127.0.0.1:{port}"
    try:
        print(f"machine: {os.cpu_count()} cores; load average at start: {os.getloadavg()}")
        map_seconds(base, request(5, 5, 811.0))  # warm the worker processes
        energy = 810.0
        base_s = map_seconds(base, request(*BASELINE, energy))
        print(f"baseline {BASELINE[0]} x {BASELINE[1]}: {base_s:.2f} s")
        print(f"{'grid':>9} {'cells':>6} {'wall s':>7} {'cells/s':>8} {'x baseline':>10} "
              f"{'coarse':>8} {'coarse s':>8}")  # fmt: skip
        for n, (nx, ny) in enumerate(sizes, start=1):
            e = energy + 0.01 * n  # a request of its own (no job reuse), the same physics
            s = map_seconds(base, request(nx, ny, e))
            coarse = coarse_grid(nx, ny)
            if coarse is None:
                print(f"{nx:>4} x {ny:<4} {nx * ny:>6} {s:>7.2f} {nx * ny / s:>8.0f} "
                      f"{s / base_s:>10.2f}  (no coarse picture)")  # fmt: skip
                continue
            cx, cy = coarse
            c = map_seconds(base, request(cx, cy, e + 0.001))
            print(f"{nx:>4} x {ny:<4} {nx * ny:>6} {s:>7.2f} {nx * ny / s:>8.0f} "
                  f"{s / base_s:>10.2f} {cx:>3} x {cy:<3} {c:>8.2f}")  # fmt: skip
        print(f"load average at the end: {os.getloadavg()}")
    finally:
        proc.terminate()
        proc.wait(timeout=60)


if __name__ == "__main__":
    main()
