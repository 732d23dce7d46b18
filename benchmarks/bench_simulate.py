"""Benchmark of `walker_core.simulate` against plain SciPy `solve_ivp` (DOP853), in one run.

The case is the assignment's: 100 s, output at 1 kHz. The SciPy path is the independent reference
of the tests (`tests/reference_solver.py`) at rtol = atol = 1e-10 with terminal events, one
`solve_ivp` call per phase. Prints medians, the ratio, cold-start times (fresh interpreter, with
and without numba's on-disk cache) and the cost per simulated second.

    .venv/bin/python benchmarks/bench_simulate.py [--repeat 30] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.reference_solver import reference_simulate  # noqa: E402
from walker_core import WalkerParams, simulate  # noqa: E402

COLD = (
    "import time; t0 = time.perf_counter(); "
    "from walker_core import WalkerParams, simulate; "
    "simulate(WalkerParams(), 100.0, 1e-3); print(time.perf_counter() - t0)"
)


def timed(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def cold_start(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True, text=True,
                         check=True, cwd=ROOT)  # fmt: skip
    wall = time.perf_counter() - t0
    return wall, float(out.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--scipy-repeat", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    p = WalkerParams()
    simulate(p, 100.0, 1e-3)  # warm-up (compiles or loads the cache)
    ours = timed(lambda: simulate(p, 100.0, 1e-3), args.repeat)
    short = timed(lambda: simulate(p, 10.0, 5e-3), args.repeat)
    states_only = timed(lambda: simulate(p, 100.0, 100.0), args.repeat)
    scipy = timed(lambda: reference_simulate(68.0, 10_000.0, 810.0, 100.0, 1e-3, rtol=1e-10,
                                             atol=1e-10), args.scipy_repeat)  # fmt: skip
    med, med_scipy = statistics.median(ours), statistics.median(scipy)
    with tempfile.TemporaryDirectory() as empty:
        cold_nocache = cold_start(empty)
    cold_start(None)  # make sure the default cache is populated
    cold_cache = cold_start(None)

    results = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.platform()}",
        "python": platform.python_version(),
        "simulate_100s_1kHz_median_ms": med * 1e3,
        "simulate_100s_1kHz_p90_ms": sorted(ours)[int(0.9 * len(ours))] * 1e3,
        "simulate_10s_200Hz_median_ms": statistics.median(short) * 1e3,
        "simulate_100s_no_output_median_ms": statistics.median(states_only) * 1e3,
        "scipy_dop853_100s_1kHz_median_ms": med_scipy * 1e3,
        "speedup_vs_scipy": med_scipy / med,
        "cost_per_simulated_second_us": med / 100.0 * 1e6,
        "cold_start_with_cache_s": cold_cache[0],
        "cold_start_with_cache_in_process_s": cold_cache[1],
        "cold_start_without_cache_s": cold_nocache[0],
        "cold_start_without_cache_in_process_s": cold_nocache[1],
    }
    width = max(map(len, results))
    for key, value in results.items():
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"{key.ljust(width)}  {text}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
