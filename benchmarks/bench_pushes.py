"""Benchmark: pushes in `simulate`, and the dashboard's robustness request, each beside a baseline
measured in the same run.

1. `simulate` 10 s at 200 Hz (the dashboard's run) with 1 push at 3 s, and with 20 pushes, against
   the same run without pushes (ratio printed): the cost of the probe runs and the spliced
   segments.
2. `POST /api/robustness` for one gait with the dashboard's experiments (step_down, push_forward,
   push_backward), uncached (each request at a slightly different energy), against the same
   three `walker_core` calls made directly (ratio: the API's overhead), for the assignment's
   stable gait and Geyer's gait A.

    .venv/bin/python benchmarks/bench_pushes.py [--repeat 20] [--api-repeat 5]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from walker_core import Push, WalkerParams, find_gaits, max_push, max_step, simulate  # noqa: E402

EXPERIMENTS = ["step_down", "push_forward", "push_backward"]
CASES = {
    "assignment (68 deg, 10 kN/m, 810 J)": (68.0, 10_000.0, 810.0),
    "Geyer's gait A (69 deg, 14 kN/m, 816 J)": (69.0, 14_000.0, 816.0),
}


def _median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def bench_simulate(repeat: int) -> None:
    p = WalkerParams()
    one = [Push(3.0, dx=0.1)]
    many = [Push(0.45 * i, dx=0.002) for i in range(20)]
    simulate(p, 10.0, 0.005, pushes=one)  # compile / warm up
    base = _median_ms(lambda: simulate(p, 10.0, 0.005), repeat)
    t_one = _median_ms(lambda: simulate(p, 10.0, 0.005, pushes=one), repeat)
    t_many = _median_ms(lambda: simulate(p, 10.0, 0.005, pushes=many), repeat)
    print(f"simulate 10 s at 200 Hz, median of {repeat}")
    print(f"  no push     {base:8.2f} ms")
    print(f"  1 push      {t_one:8.2f} ms   ratio {t_one / base:5.2f}")
    print(f"  20 pushes   {t_many:8.2f} ms   ratio {t_many / base:5.2f}")


def _direct(angle: float, stiffness: float, energy: float) -> None:
    params = WalkerParams(touchdown_angle=angle, stiffness=stiffness, energy=energy)
    gait = find_gaits(params, "walking")[0]
    max_step(params, gait, "down")
    max_push(params, gait, "forward")
    max_push(params, gait, "backward")


async def _api_times(repeat: int) -> dict[str, tuple[list[float], list[float]]]:
    import httpx
    from asgi_lifespan import LifespanManager

    from server.app import create_app

    app = create_app()
    out = {}
    async with LifespanManager(app, startup_timeout=120, shutdown_timeout=60):
        transport = httpx.ASGITransport(app)
        async with httpx.AsyncClient(transport=transport, base_url="http://b", timeout=600) as c:
            for name, (angle, k, energy) in CASES.items():
                api, direct = [], []
                for i in range(repeat):
                    e = energy + 1e-6 * (i + 1)  # a new request each time: not cached
                    body = {"touchdown_angle": angle, "stiffness": k, "energy": e,
                            "gait_index": 0, "experiments": EXPERIMENTS}  # fmt: skip
                    t0 = time.perf_counter()
                    r = await c.post("/api/robustness", json=body)
                    api.append(time.perf_counter() - t0)
                    assert r.status_code == 200, r.text
                    t0 = time.perf_counter()
                    _direct(angle, k, e + 0.5e-6)
                    direct.append(time.perf_counter() - t0)
                out[name] = (api, direct)
    return out


def bench_api(repeat: int) -> None:
    _direct(68.0, 10_000.0, 810.0)  # compile / warm up
    print(f"POST /api/robustness {EXPERIMENTS}, uncached, median of {repeat} (min)")
    for name, (api, direct) in asyncio.run(_api_times(repeat)).items():
        a, d = statistics.median(api), statistics.median(direct)
        print(f"  {name}: API {1e3 * a:7.0f} ms (min {1e3 * min(api):.0f}); direct "
              f"{1e3 * d:7.0f} ms (min {1e3 * min(direct):.0f}); ratio {a / d:5.2f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--api-repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()}")
    bench_simulate(args.repeat)
    bench_api(args.api_repeat)
    print(f"load average at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
