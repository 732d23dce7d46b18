"""Recall of the branch-following map (`walker_core.gait_grid`) against the independent brute
force of the tests (`tests/brute_force_gaits.py`), and the map's CPU time in one process.

1. Recall: a `--n` x `--n` (touchdown angle, stiffness) grid with random axes (sorted uniform in
   60-80 deg and 5-30 kN/m, numpy seed `--seed`) at `--energy`, computed in this process
   (`gait_grid.serial_runner`); at `--cells` distinct random cells of it, every brute-force gait
   (`brute_force_gaits(n=--brute-n, n_line=--brute-line)`) is looked for among the map's gaits
   (within 1e-6 m, m/s). Prints found / total, stable found / stable, the map's gaits at those
   cells that are not fixed points of `return_map` to 1e-10 (false gaits) and those the brute
   force did not find (extra), and for each missed gait: its cell, kind (symmetric: |dy| <
   1e-8 m/s), multipliers, the distance to the nearest gait the map has in the cell, and what
   Newton from it gives in each of the four neighbour cells (the branch continues there, and
   whether the map has it there). `--per-cell` adds the recall of `find_gaits`' search alone
   at the same cells. Brute-force results are cached (`--cache`): they depend only on the cell.
2. `--time R`: the CPU time (`time.process_time`, one process, no pool) of the 100 x 100 map of
   `bench_gaits.py` (60-80 deg x 5-30 kN/m, linspace, 816 J), R times, split by stage task
   (A search, B-D/F line sweeps, E following lost gaits, G symmetric gaits beside symmetric
   gaits, H multipliers and seeds), with the load
   average (other processes share the cores: CPU time is less sensitive to that than wall time,
   but not immune).

    .venv/bin/python benchmarks/recall_gait_grid.py                 # 300 cells, 100 x 100, seed 11
    .venv/bin/python benchmarks/recall_gait_grid.py --time 2 --cells 0
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.brute_force_gaits import brute_force_gaits  # noqa: E402
from walker_core import WalkerParams, continue_gait, return_map  # noqa: E402
from walker_core import _gait_kernels as gk  # noqa: E402
from walker_core import gait_grid as gg  # noqa: E402
from walker_core.gaits import SYMMETRIC_TOLERANCE, eigenvalues_of, gait_rows  # noqa: E402

NAMES = ("touchdown_angle", "stiffness")
SAME = 1e-6  # m, m/s: a map gait this close to a brute-force gait is that gait
FALSE = 1e-10  # |P(s) - s| of a true gait


def base(energy: float) -> dict:
    return {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": energy, "mass": 80.0,
            "rest_length": 1.0, "gravity": 9.81}  # fmt: skip


class TimedRunner:
    """`gait_grid.serial_runner` that adds the CPU time of each task function by name."""

    def __init__(self):
        self.cpu: dict[str, float] = defaultdict(float)

    def __call__(self, task, args):
        t0 = time.process_time()
        out = gg.serial_runner(task, args)
        self.cpu[task.__name__] += time.process_time() - t0
        return out


def load_cache(path: Path) -> dict:
    if path.exists():
        return json.loads(path.read_text())
    return {}


def brute(cache: dict, p: WalkerParams, n: int, n_line: int) -> list:
    key = f"{p.energy!r},{p.touchdown_angle!r},{p.stiffness!r},{n},{n_line}"
    if key not in cache:
        cache[key] = brute_force_gaits(p, n=n, n_line=n_line)
    return [tuple(g) for g in cache[key]]


def multipliers(p: WalkerParams, y: float, dy: float) -> str:
    jac = np.empty((2, 2))
    if not gk.jacobian_c(p.as_array(), p.energy, y, dy, 1e-4, 1e-12, 1e-12, jac):
        return "(no Jacobian)"
    return " ".join(f"{e.real:+.4f}{e.imag:+.4f}j" if abs(e.imag) > 1e-12 else f"{e.real:+.4f}"
                    for e in eigenvalues_of(jac))  # fmt: skip


def nearest(rows, y: float, dy: float) -> float:
    return min((math.hypot(r.y - y, r.dy - dy) for r in rows), default=math.inf)


def newton_in(p: WalkerParams, y: float, dy: float):
    row = np.empty(gk.N_COLS)
    if gk.newton_c(p.as_array(), p.energy, y, dy, 1e-12, 1e-12, 1e-9, 1e-11, 40, row):
        return float(row[gk.COL_Y]), float(row[gk.COL_DY])
    return None


def recall(args) -> None:
    rng = np.random.default_rng(args.seed)
    if args.axes == "random":
        xs = np.sort(rng.uniform(60.0, 80.0, args.n))
        ys = np.sort(rng.uniform(5_000.0, 30_000.0, args.n))
    else:
        xs = np.linspace(60.0, 80.0, args.n)
        ys = np.linspace(5_000.0, 30_000.0, args.n)
    flat = rng.choice(args.n * args.n, size=args.cells, replace=False)
    cells = sorted((int(f) // args.n, int(f) % args.n) for f in flat)
    runner = TimedRunner()
    t0 = time.process_time()
    grid = gg.walking_gaits_on_grid(base(args.energy), NAMES, xs, ys, runner)
    cpu = time.process_time() - t0
    print(f"map {args.n} x {args.n}, {args.axes} axes (seed {args.seed}), {args.energy:g} J: CPU "
          f"{cpu:.1f} s in one process ({stage_text(runner.cpu)}), "
          f"{sum(len(c) for r in grid.rows for c in r)} gaits")  # fmt: skip
    cache_path = Path(args.cache)
    cache = load_cache(cache_path)
    t0 = time.process_time()

    def params(i, j):
        return WalkerParams(touchdown_angle=float(xs[j]), stiffness=float(ys[i]),
                            energy=args.energy)  # fmt: skip

    total = found = stable = stable_found = false = extra = 0
    per_cell_found = 0
    misses = []
    for i, j in cells:
        p = params(i, j)
        mine = grid.rows[i][j]
        ref = brute(cache, p, args.brute_n, args.brute_line)
        for m in mine:
            r = return_map(p, m.y, m.dy)
            if not (r.ok and math.hypot(r.y - m.y, r.dy - m.dy) < FALSE):
                false += 1
                print(f"FALSE gait at cell ({i}, {j}): y {m.y:.9f} dy {m.dy:+.9f}")
            if all(math.hypot(m.y - y, m.dy - dy) >= SAME for y, dy, _ in ref):
                extra += 1
        searched = gait_rows(p)[0] if args.per_cell else []
        for y, dy, radius in ref:
            hit = nearest(mine, y, dy) < SAME
            total += 1
            found += hit
            per_cell_found += nearest(searched, y, dy) < SAME
            if radius < 1.0:
                stable += 1
                stable_found += hit
            if not hit:
                misses.append((i, j, y, dy, radius))
    cache_path.write_text(json.dumps(cache))
    print(f"brute force at {len(cells)} cells: CPU {time.process_time() - t0:.1f} s "
          f"(cache {cache_path}, {len(cache)} cells)")  # fmt: skip
    print(f"RECALL: {found} / {total} gaits ({100.0 * found / max(total, 1):.2f} %), stable "
          f"{stable_found} / {stable}, false {false}, extra (not in the brute force) {extra}; "
          f"sample {len(cells)} cells of {args.n} x {args.n} ({args.axes} axes), seed {args.seed}, "
          f"{args.energy:g} J, brute force n {args.brute_n}, line {args.brute_line}")  # fmt: skip
    if args.per_cell:
        print(f"per-cell search alone: {per_cell_found} / {total} "
              f"({100.0 * per_cell_found / max(total, 1):.2f} %)")  # fmt: skip
    for i, j, y, dy, radius in misses:
        p = params(i, j)
        kind = "symmetric" if abs(dy) < SYMMETRIC_TOLERANCE else "asymmetric"
        print(
            f"MISS cell ({i}, {j}) alpha {xs[j]:.4f} k {ys[i]:.1f}: y {y:.6f} dy {dy:+.6f} "
            f"{kind}, radius {radius:.4f}, multipliers {multipliers(p, y, dy)}; nearest map "
            f"gait {nearest(grid.rows[i][j], y, dy):.2e}; {len(grid.rows[i][j])} map gaits"
        )
        for di, dj in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            ii, jj = i + di, j + dj
            if not (0 <= ii < args.n and 0 <= jj < args.n):
                continue
            q = params(ii, jj)
            there = newton_in(q, y, dy)
            where = f"({ii}, {jj}) alpha {xs[jj]:.4f} k {ys[ii]:.1f}"
            if there is None:
                print(f"    {where}: Newton from it fails")
                continue
            has = nearest(grid.rows[ii][jj], *there) < SAME
            print(f"    {where}: Newton -> y {there[0]:.6f} dy {there[1]:+.6f} (moved "
                  f"{math.hypot(there[0] - y, there[1] - dy):.3f}), "
                  f"{'in' if has else 'NOT in'} the map there; multipliers "
                  f"{multipliers(q, *there)}")  # fmt: skip
        if args.branches:
            for name, values, k in (("touchdown_angle", xs, j), ("stiffness", ys, i)):
                print("    " + branch_text(p, (y, dy), name, values, k))


def branch_text(p: WalkerParams, state, name: str, values: np.ndarray, k: int) -> str:
    """The gait's branch along `name` between the neighbour cells' values (`continue_gait`):
    its ends and bifurcations."""
    lo = float(values[max(k - 1, 0)])
    hi = float(values[min(k + 1, len(values) - 1)])
    try:
        b = continue_gait(p, state, name, stop=(min(lo, hi), max(lo, hi)), max_points=400)
    except ValueError as e:
        return f"{name}: {e}"
    ends = ", ".join(f"{e.reason} {e.outcome} at {e.parameter_value:.5f} (y {e.state[0]:.5f} "
                     f"dy {e.state[1]:+.5f})" for e in b.ends)  # fmt: skip
    bif = ", ".join(f"{f.kind} at {f.parameter_value:.5f} (y {f.state[0]:.5f} dy "
                    f"{f.state[1]:+.5f})" for f in b.bifurcations)  # fmt: skip
    return (
        f"{name} {lo:.4f}..{hi:.4f} (cell {getattr(p, name):.4f}): {len(b)} points, ends "
        f"{ends}; bifurcations: {bif or 'none'}"
    )


def stage_text(cpu: dict) -> str:
    names = {
        "task_search": "A",
        "task_line": "B-D,F",
        "task_follow": "E",
        "task_beside": "G",
        "task_finish": "H",
    }
    return ", ".join(f"{names.get(k, k)} {v:.2f} s" for k, v in cpu.items())


def timing(repeats: int) -> None:
    xs = np.linspace(60.0, 80.0, 100)
    ys = np.linspace(5000.0, 30000.0, 100)
    for r in range(repeats):
        runner = TimedRunner()
        load = os.getloadavg()[0]
        t0 = time.process_time()
        w0 = time.perf_counter()
        grid = gg.walking_gaits_on_grid(base(816.0), NAMES, xs, ys, runner)
        cpu = time.process_time() - t0
        n = sum(len(c) for row in grid.rows for c in row)
        stable = sum(r.spectral_radius < 1.0 for row in grid.rows for c in row for r in c)
        print(f"TIME 100 x 100 map at 816 J, one process, run {r + 1}: CPU {cpu:.2f} s, wall "
              f"{time.perf_counter() - w0:.2f} s ({stage_text(runner.cpu)}); {n} gaits, "
              f"{stable} stable; load average {load:.2f} at start, "
              f"{os.getloadavg()[0]:.2f} at end")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="grid size (n x n)")
    ap.add_argument("--cells", type=int, default=300, help="random cells checked (0: none)")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument(
        "--axes",
        choices=("linspace", "random"),
        default="linspace",
        help="evenly spaced (as bench_gaits.py) or sorted uniform random values",
    )
    ap.add_argument("--energy", type=float, default=816.0)
    ap.add_argument("--brute-n", type=int, default=40)
    ap.add_argument("--brute-line", type=int, default=200)
    ap.add_argument("--per-cell", action="store_true", help="also the per-cell search's recall")
    ap.add_argument(
        "--branches",
        action="store_true",
        help="continue each missed gait across its neighbours (continue_gait)",
    )
    ap.add_argument("--time", type=int, default=0, help="time the 100 x 100 map this many times")
    ap.add_argument("--cache", default=os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                    "recall_gait_grid_brute.json"))  # fmt: skip
    args = ap.parse_args()
    gg.warm_up()
    print(f"# recall_gait_grid: {os.cpu_count()} cores, one process, load average "
          f"{os.getloadavg()[0]:.2f} at start")  # fmt: skip
    if args.time:
        timing(args.time)
    if args.cells:
        recall(args)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
