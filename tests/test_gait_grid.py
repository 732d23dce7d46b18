"""Maps that follow gait branches (`walker_core.gait_grid`): completeness against an independent
brute force at random (alpha, k, E), no false gaits, identical results with any executor and
chunking."""

import concurrent.futures as cf
import math
import multiprocessing

import numpy as np
import pytest

from walker_core import WalkerParams, return_map
from walker_core import gait_grid as gg

from .brute_force_gaits import brute_force_gaits

NAMES = ("touchdown_angle", "stiffness")


def _base(energy: float) -> dict:
    return {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": energy, "mass": 80.0,
            "rest_length": 1.0, "gravity": 9.81}  # fmt: skip


@pytest.fixture(scope="module")
def random_grid():
    rng = np.random.default_rng(20261215)
    energy = float(rng.uniform(805.0, 830.0))
    xs = np.sort(rng.uniform(60.0, 80.0, 40))
    ys = np.sort(rng.uniform(5_000.0, 30_000.0, 40))
    grid = gg.walking_gaits_on_grid(_base(energy), NAMES, xs, ys, gg.serial_runner)
    return rng, energy, xs, ys, grid


def test_every_gait_of_the_grid_is_a_fixed_point_to_1e_10(random_grid):
    _, energy, xs, ys, grid = random_grid
    n = 0
    for i, k in enumerate(ys):
        for j, a in enumerate(xs):
            p = WalkerParams(touchdown_angle=a, stiffness=k, energy=energy)
            for row in grid.rows[i][j]:
                r = return_map(p, row.y, row.dy)
                assert r.ok and math.hypot(r.y - row.y, r.dy - row.dy) < 1e-10
                n += 1
    assert n > 100


def test_recall_against_brute_force_at_random_cells(random_grid):
    rng, energy, xs, ys, grid = random_grid
    total = found = stable = stable_found = 0
    for _ in range(40):
        i, j = int(rng.integers(len(ys))), int(rng.integers(len(xs)))
        p = WalkerParams(touchdown_angle=xs[j], stiffness=ys[i], energy=energy)
        mine = grid.rows[i][j]
        for y, dy, radius in brute_force_gaits(p, n=30, n_line=120):
            hit = any(math.hypot(y - m.y, dy - m.dy) < 1e-6 for m in mine)
            total += 1
            found += hit
            if radius < 1.0:
                stable += 1
                stable_found += hit
    assert total > 10 and stable > 0
    assert stable_found == stable  # every stable gait
    assert found >= 0.95 * total  # measured recall: see README ("Stability maps")


def _pool_runner(pool):
    def run(task, args):
        return [f.result() for f in [pool.submit(task, *a) for a in args]]

    return run


def test_same_map_with_any_executor_and_chunking():
    xs = np.linspace(64.0, 74.0, 12)
    ys = np.linspace(8_000.0, 20_000.0, 9)
    base = _base(816.0)
    serial = gg.walking_gaits_on_grid(base, NAMES, xs, ys, gg.serial_runner, chunk_cells=25)
    ctx = multiprocessing.get_context("forkserver")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        pooled = gg.walking_gaits_on_grid(base, NAMES, xs, ys, _pool_runner(pool), chunk_cells=7)
    assert serial.searched_cells == pooled.searched_cells
    for i in range(len(ys)):
        for j in range(len(xs)):
            assert serial.rows[i][j] == pooled.rows[i][j]  # bit for bit
            assert np.array_equal(serial.stats[i][j], pooled.stats[i][j])
    assert sum(len(c) for r in serial.rows for c in r) > 50


def test_a_coarse_grid_is_searched_in_every_cell():
    xs = np.array([64.0, 68.0, 72.0])
    assert gg.lattice_step(_base(816.0), "touchdown_angle", xs) == 1
    assert gg.lattice_step(_base(816.0), "touchdown_angle", np.linspace(60, 80, 101)) == 5
