"""Benchmark: the perturbation experiments, against the same experiment driven by scipy.

Times, in one run:
1. `max_step_down` (scan + bisection to 1e-4 m, 60 s survival runs) for the assignment's stable
   gait and Geyer's gait A (69 deg, 14 kN/m, 816 J), median of `--repeat`, without and with the
   identification of the settled gait;
2. the SAME scan-and-bisect (`walker_core.robustness._limit`) where every 60 s run is the
   independent scipy reference of the tests (`tests/reference_ground.py`: `solve_ivp` DOP853 per
   phase, rtol = atol = 1e-10, default step size, terminal events), once; prints the ratio and
   whether both find the same limit;
3. optionally (`--map N`) an N x N robustness map at E = 816 J over 60-80 deg x 5-30 kN/m on a
   process pool (one worker per core).

    .venv/bin/python benchmarks/bench_robustness.py [--repeat 10] [--map 50]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.reference_ground import reference_on_ground  # noqa: E402
from walker_core import WalkerParams, find_gaits, max_step_down, robustness_map  # noqa: E402
from walker_core import robustness as rb  # noqa: E402

CASES = {
    "assignment (68 deg, 10 kN/m, 810 J)": WalkerParams(),
    "Geyer's gait A (69 deg, 14 kN/m, 816 J)": WalkerParams(
        touchdown_angle=69.0, stiffness=14_000.0, energy=816.0
    ),
}


def scipy_max_step_down(params: WalkerParams, gait) -> rb.LimitResult:
    """The experiment of `max_step_down` with each run done by the scipy reference."""
    state, step_length = rb._gait_state(params, gait)
    scan = [v * params.rest_length for v in rb.STEP_SCAN if v < 0.5]

    def run_at(h: float) -> rb._Raw:
        edges, heights = rb.step_ground(step_length, -h).profile()
        ref = reference_on_ground(
            params.touchdown_angle, params.stiffness, tuple(state), {1: 0.0}, 2, list(edges),
            list(heights), rb.SURVIVAL_TIME, mass=params.mass, rest_length=params.rest_length,
            gravity=params.gravity, rtol=1e-10, atol=1e-10, max_step=np.inf,
        )  # fmt: skip
        steps = sum(e[1] == "touchdown" for e in ref.events)
        survived = ref.status == "completed"
        outcome = rb.RunOutcome(h, survived, ref.status, "survived" if survived else ref.status,
                                steps, ref.end_time)  # fmt: skip
        return rb._Raw(outcome, np.empty((0, 4)), np.empty(9))

    return rb._limit("step_down", "m", run_at, scan, rb.STEP_RESOLUTION, rb.SURVIVAL_TIME, None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--map", type=int, default=0, metavar="N", help="also an N x N map")
    ap.add_argument("--no-scipy", action="store_true")
    args = ap.parse_args()
    print(f"# bench_robustness: {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f} at start")  # fmt: skip
    for name, params in CASES.items():
        gait = find_gaits(params)[0]
        max_step_down(params, gait)  # warm-up
        times, times_id, cpu = [], [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            r = max_step_down(params, gait, identify_gait=False)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            t0 = time.perf_counter()
            full = max_step_down(params, gait)
            times_id.append(time.perf_counter() - t0)
        med, med_id = statistics.median(times), statistics.median(times_id)
        print(f"{name}: max step down {1000 * r.limit:.2f} mm in {r.runs} runs of 60 s")
        print(f"  max_step_down, compiled engine:           {1000 * med:8.1f} ms  "
              f"(min {1000 * min(times):.1f} ms; with the settled gait {1000 * med_id:.1f} ms, "
              f"{full.runs} runs); CPU time {1000 * statistics.median(cpu):.1f} ms")  # fmt: skip
        if not args.no_scipy:
            t0, c0 = time.perf_counter(), time.process_time()
            ref = scipy_max_step_down(params, gait)
            t_ref = time.perf_counter() - t0
            cpu_ref = time.process_time() - c0
            print(f"  same experiment on scipy solve_ivp:       {t_ref:8.2f} s   "
                  f"({t_ref / med:.0f}x; limit {1000 * ref.limit:.2f} mm, "
                  f"{'same' if abs(ref.limit - r.limit) <= rb.STEP_RESOLUTION else 'DIFFERENT'}"
                  f", {ref.runs} runs; CPU {cpu_ref:.2f} s, "
                  f"{cpu_ref / statistics.median(cpu):.0f}x)")  # fmt: skip
    if args.map:
        n = args.map
        t0 = time.perf_counter()
        c0 = sum(os.times()[:4])
        m = robustness_map(816.0, np.linspace(60, 80, n), np.linspace(5000, 30000, n))
        wall = time.perf_counter() - t0
        cpu = sum(os.times()[:4]) - c0
        ok = np.isfinite(m.max_step_down)
        print(f"robustness map {n} x {n} at 816 J, {os.cpu_count()} workers: {wall:.1f} s wall, "
              f"{cpu:.1f} s CPU (this process and its workers) "
              f"({int(ok.sum())} cells with a stable gait, load average "
              f"{os.getloadavg()[0]:.2f} at the end)")  # fmt: skip


if __name__ == "__main__":
    main()
