"""Benchmark: periodic-gait search and stability maps, against the same search driven by scipy.

Times, in one run:
1. one `return_map` call and one `find_gaits` call (assignment parameters);
2. a 100 x 100 (touchdown angle, stiffness) stability map at E = 816 J that follows walking gait
   branches from cell to cell (`walker_core.gait_grid`, process pool, one worker per core):
   walking only and with both kinds (walking and running searches, the default), in the order
   walking, both, both, walking, and the ratio of their sums; the running search alone per
   cell (`running_gait_rows`); the same map (both kinds) on a Dask LocalCluster, compared cell
   for cell with the process pool's; beside the previous method on the same grid: the full walking
   gait search in every cell (same pool size), their per-cell gait counts compared; and (not
   with --quick) the 200 x 200 map;
3. a 10 x 10 sub-grid of the same map (every 10th cell) through the SAME search source
   (`walker_core._gait_kernels.bind`) driven by a scipy `solve_ivp` step map (DOP853,
   rtol = atol = 1e-10, terminal events; `tests/reference_step.py`), in a process pool of the
   same size, and the same 10 x 10 sub-grid through the compiled search;
and prints the ratios and the cell-by-cell agreement of the two.

    .venv/bin/python benchmarks/bench_gaits.py            # full run (several minutes)
    .venv/bin/python benchmarks/bench_gaits.py --quick    # 30 x 30 map, 3 x 3 scipy sub-grid
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.reference_step import scipy_vlo_step  # noqa: E402
from walker_core import WalkerParams, find_gaits, return_map, stability_map  # noqa: E402
from walker_core import _gait_kernels as gk  # noqa: E402
from walker_core import gaits as gaits_module  # noqa: E402
from walker_core.gaits import eigenvalues_of, gait_rows  # noqa: E402
from walker_core.running import running_gait_rows  # noqa: E402
from walker_core.stability_map import CLASSIFICATIONS  # noqa: E402

ENERGY = 816.0
SCIPY_RESIDUAL_TOLERANCE = 1e-9  # the scipy map is accurate to ~1e-10: Newton stops at 1e-9

_scipy = gk.bind(scipy_vlo_step)  # the search source, in plain Python, on the scipy step map


def scipy_cell(alpha: float, k: float) -> tuple[float, int, int]:
    """(smallest spectral radius, gaits, stable gaits) of one cell, searched with scipy."""
    p = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=ENERGY)
    par = p.as_array()
    found = np.zeros((gk.MAX_GAITS, gk.N_COLS))
    stats = np.zeros(4)
    n = _scipy.search_gaits(
        par, p.energy, gaits_module.N_COARSE, gaits_module.N_FINE, gaits_module.N_SYMMETRIC,
        gaits_module.SETTLE_STEPS, 1e-10, 1e-10, 1e-10, SCIPY_RESIDUAL_TOLERANCE, found, stats,
    )  # fmt: skip
    radii = []
    jac = np.empty((2, 2))
    for i in range(n):
        if _scipy.jacobian(par, p.energy, found[i, 0], found[i, 1], gaits_module.JACOBIAN_STEP,
                           1e-10, 1e-10, jac):  # fmt: skip
            radii.append(max(abs(e) for e in eigenvalues_of(jac)))
    if not radii:
        return float("nan"), 0, 0
    return float(min(radii)), len(radii), sum(r < 1.0 for r in radii)


def compiled_cell(alpha: float, k: float) -> tuple[float, int, int]:
    rows, _ = gait_rows(WalkerParams(touchdown_angle=alpha, stiffness=k, energy=ENERGY))
    radii = [r.spectral_radius for r in rows]
    return (float(min(radii)) if radii else float("nan"), len(radii), sum(r < 1 for r in radii))


def cpu_seconds() -> float:
    """CPU time of this process and its reaped children (the pool workers), s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def run_cells(fn, cells, workers):
    """(wall s, CPU s, results) of fn over the cells in a fresh process pool."""
    ctx = multiprocessing.get_context("fork")
    t0 = time.perf_counter()
    c0 = cpu_seconds()
    with cf.ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        out = list(pool.map(fn, *zip(*cells, strict=True)))
    return time.perf_counter() - t0, cpu_seconds() - c0, out


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


MAP_ARRAYS = ("spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration",
              "running_spectral_radius", "n_running", "n_stable_running", "running_speed",
              "running_step_duration", "classification")  # fmt: skip


def dask_map(pooled, angles, stiffnesses, workers: int) -> None:
    """The same map (both kinds) on a Dask LocalCluster of `workers` processes, compared cell for
    cell with the process pool's (skipped when dask.distributed is not installed)."""
    try:
        import distributed
    except ImportError:
        print("Dask: not installed, the comparison is skipped")
        return
    with (
        distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                 dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        t0 = time.perf_counter()
        m = stability_map(ENERGY, angles, stiffnesses, executor=client, gaits="both")
        wall = time.perf_counter() - t0
    same = [name for name in MAP_ARRAYS
            if np.array_equal(getattr(m, name), getattr(pooled, name), equal_nan=True)]  # fmt: skip
    print(f"the same map (both kinds) on a Dask LocalCluster, {workers} worker processes: "
          f"{wall:.2f} s wall; cell for cell identical to the process pool's in "
          f"{len(same)} of {len(MAP_ARRAYS)} arrays"
          + ("" if len(same) == len(MAP_ARRAYS) else
             f" (DIFFERENT: {', '.join(sorted(set(MAP_ARRAYS) - set(same)))})"))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="30 x 30 map, 3 x 3 scipy sub-grid")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    n = 30 if args.quick else 100
    sub = 3 if args.quick else 10
    workers = args.workers
    angles = np.linspace(60.0, 80.0, n)
    stiffnesses = np.linspace(5000.0, 30000.0, n)
    p = WalkerParams()
    print(f"# bench_gaits: {os.cpu_count()} cores, {workers} workers, load average "
          f"{os.getloadavg()[0]:.2f} at start")  # fmt: skip

    # warm-up (compile or load the numba cache)
    find_gaits(p)
    scipy_vlo_step(p.as_array(), p.energy, 0.97, 0.0)

    t_map_call = median_time(lambda: return_map(p, 0.97, 0.0), 200)
    t_scipy_call = median_time(lambda: scipy_vlo_step(p.as_array(), p.energy, 0.97, 0.0), 20)
    t_find = median_time(lambda: find_gaits(p), 10)
    t_search = median_time(lambda: gait_rows(p), 10)
    classic = WalkerParams(touchdown_angle=68.0, stiffness=20_000.0, energy=1784.8)
    t_run_816 = median_time(lambda: running_gait_rows(p.replace(energy=ENERGY)), 50)
    t_run_classic = median_time(lambda: running_gait_rows(classic), 50)
    print(f"return_map (one VLO step, rtol 1e-12):        {1e6 * t_map_call:9.1f} us")
    print(f"scipy solve_ivp step map (DOP853, 1e-10):     {1e6 * t_scipy_call:9.1f} us  "
          f"({t_scipy_call / t_map_call:.0f}x)")  # fmt: skip
    print(f"find_gaits (assignment, with trajectories):   {1e3 * t_find:9.2f} ms")
    print(f"gait search only (gait_rows):                 {1e3 * t_search:9.2f} ms")
    print(f"running search only (running_gait_rows), 68 deg, 10 kN/m, 816 J: "
          f"{1e3 * t_run_816:.3f} ms; classic case: {1e3 * t_run_classic:.3f} ms")  # fmt: skip

    def timed_map(gaits: str):
        t0 = time.perf_counter()
        c0 = cpu_seconds()
        result = stability_map(ENERGY, angles, stiffnesses, workers=workers, gaits=gaits)
        return result, time.perf_counter() - t0, cpu_seconds() - c0

    # walking, both, both, walking: a load that drifts during the run affects both kinds alike
    m, t_map, cpu = timed_map("walking")
    m_both, t_both, cpu_both = timed_map("both")
    _, t_both_2, cpu_both_2 = timed_map("both")
    _, t_map_2, cpu_2 = timed_map("walking")
    cells = n * n
    print(f"stability map {n} x {n} at E = {ENERGY:g} J, walking: {t_map:9.2f} s wall, "
          f"{1e3 * t_map / cells * workers:.2f} ms per cell per worker, "
          f"CPU {cpu:.1f} s ({1e3 * cpu / cells:.2f} ms per cell); again {t_map_2:.2f} s wall, "
          f"CPU {cpu_2:.1f} s")  # fmt: skip
    print(f"the same map, walking and running:           {t_both:9.2f} s wall, "
          f"CPU {cpu_both:.1f} s ({1e3 * cpu_both / cells:.2f} ms per cell); again "
          f"{t_both_2:.2f} s wall, CPU {cpu_both_2:.1f} s")  # fmt: skip
    print(f"ratio both / walking (sums of the two runs each): "
          f"{(t_both + t_both_2) / (t_map + t_map_2):.3f} wall, "
          f"{(cpu_both + cpu_both_2) / (cpu + cpu_2):.3f} CPU")  # fmt: skip
    for name, mm in (("walking", m), ("both", m_both)):
        counts = np.bincount(mm.classification.ravel(), minlength=len(CLASSIFICATIONS))
        print(f"   classes ({name}): " + ", ".join(
            f"{c} {k}" for c, k in zip(CLASSIFICATIONS, counts.tolist(), strict=True)))  # fmt: skip
    assert np.array_equal(m.spectral_radius, m_both.spectral_radius, equal_nan=True)
    all_cells = [(float(angles[j]), float(stiffnesses[i])) for i in range(n) for j in range(n)]
    t_old, cpu_old, old = run_cells(compiled_cell, all_cells, workers)
    print(
        f"same grid, full search in every cell (before): {t_old:9.2f} s wall, "
        f"CPU {cpu_old:.1f} s; ratio {t_old / t_map:.2f}x wall, {cpu_old / cpu:.2f}x CPU"
    )
    old_n = np.array([c[1] for c in old]).reshape(n, n)
    old_st = np.array([c[2] for c in old]).reshape(n, n)
    print(f"   gaits: branches {int(m.n_gaits.sum())}, search {int(old_n.sum())}; cells with "
          f"more / fewer gaits than the search: {int((m.n_gaits > old_n).sum())} / "
          f"{int((m.n_gaits < old_n).sum())}; stable gaits {int(m.n_stable.sum())} / "
          f"{int(old_st.sum())}")  # fmt: skip
    if not args.quick:
        big = np.linspace(60.0, 80.0, 200), np.linspace(5000.0, 30000.0, 200)
        t0 = time.perf_counter()
        c0 = cpu_seconds()
        stability_map(ENERGY, *big, workers=workers)
        print(f"stability map 200 x 200 (branches):          {time.perf_counter() - t0:9.2f} s "
              f"wall, CPU {cpu_seconds() - c0:.1f} s")  # fmt: skip

    step = n // sub
    idx = [(i, j) for i in range(0, n, step)[:sub] for j in range(0, n, step)[:sub]]
    sub_cells = [(float(angles[j]), float(stiffnesses[i])) for i, j in idx]
    t_sub_compiled, cpu_sub_compiled, compiled = run_cells(compiled_cell, sub_cells, workers)
    t_sub_scipy, cpu_sub_scipy, ref = run_cells(scipy_cell, sub_cells, workers)
    ncell = len(sub_cells)
    print(f"{sub} x {sub} sub-grid, compiled search:            {t_sub_compiled:9.2f} s wall, "
          f"CPU {1e3 * cpu_sub_compiled / ncell:.2f} ms per cell")  # fmt: skip
    print(f"{sub} x {sub} sub-grid, same search on scipy:       {t_sub_scipy:9.2f} s wall, "
          f"CPU {cpu_sub_scipy / ncell:.3f} s per cell")  # fmt: skip
    wall_ratio = (t_sub_scipy / ncell) / (t_map / cells)
    cpu_ratio = (cpu_sub_scipy / ncell) / (cpu / cells)
    print(f"ratio scipy / compiled per cell, against the {n} x {n} map: {wall_ratio:6.0f}x wall, "
          f"{cpu_ratio:6.0f}x CPU")  # fmt: skip
    print(
        f"ratio scipy / compiled, the same {sub} x {sub} cells:       "
        f"{t_sub_scipy / t_sub_compiled:6.0f}x wall, {cpu_sub_scipy / cpu_sub_compiled:6.0f}x CPU"
    )
    same_n = sum(a[1] == b[1] for a, b in zip(compiled, ref, strict=True))
    both = [(a[0], b[0]) for a, b in zip(compiled, ref, strict=True)
            if np.isfinite(a[0]) and np.isfinite(b[0])]  # fmt: skip
    diff = max((abs(a - b) for a, b in both), default=0.0)
    same_map = sum(
        m.n_gaits[i, j] >= c[1] and m.n_stable[i, j] >= c[2]
        for c, (i, j) in zip(compiled, idx, strict=True)
    )
    print(f"agreement: gait count equal in {same_n}/{ncell} cells; smallest spectral radius "
          f"differs by at most {diff:.1e} where both found gaits; the map has at least the "
          f"compiled search's gaits in {same_map}/{ncell} cells")  # fmt: skip
    # last: the Dask worker processes, reaped after the cluster closes, would count in the CPU
    # seconds (os.times' children) of whatever ran next
    dask_map(m_both, angles, stiffnesses, workers)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
