"""The running half of a stability map (`walker_core.running_grid`): following running branches
from cell to cell finds exactly the gaits of the per-cell search (`running_gait_rows`, itself
checked against a dense scan in tests/test_running.py), with the full search in few cells."""

import concurrent.futures as cf
import multiprocessing

import numpy as np
import pytest

from walker_core import WalkerParams
from walker_core import gait_grid as gg
from walker_core import running_grid as rg
from walker_core.running import running_gait_rows

from .runners import pool_runner

NAMES = ("touchdown_angle", "stiffness")
BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 816.0, "mass": 80.0,
        "rest_length": 1.0, "gravity": 9.81}  # fmt: skip
# 30 x 30 cells of the benchmark's 100 x 100 grid (60-80 deg x 5-30 kN/m): the running region's
# edge and a fold cross it
ALPHA = np.linspace(60.0, 80.0, 100)[70:100]
K = np.linspace(5_000.0, 30_000.0, 100)[20:50]


def _grid(monkeypatch=None, **changes):
    searched = []

    def run(task, args):
        if task is rg.task_search:
            searched.extend(c for a in args for c in a[2])
        return [task(*a) for a in args]

    for name, value in changes.items():
        monkeypatch.setattr(rg, name, value)
    return rg.running_gaits_on_grid(BASE, NAMES, ALPHA, K, run), len(searched)


@pytest.fixture(scope="module")
def per_cell():
    return [[running_gait_rows(WalkerParams(touchdown_angle=a, stiffness=k, energy=816.0))[0]
             for a in ALPHA] for k in K]  # fmt: skip


def test_every_cell_has_the_per_cell_search_gaits(per_cell):
    grid, searched = _grid()
    total = 0
    for i in range(len(K)):
        for j in range(len(ALPHA)):
            want = sorted(per_cell[i][j], key=lambda r: r.y)
            got = sorted(grid[i][j], key=lambda r: r.y)
            assert len(got) == len(want), (i, j)
            for g, w in zip(got, want, strict=True):
                assert g.y == pytest.approx(w.y, abs=1e-9)
                assert g.multiplier == pytest.approx(w.multiplier, abs=1e-6)
                assert g.step_length == pytest.approx(w.step_length, abs=1e-9)
            total += len(want)
    assert total > 400
    assert searched < 0.2 * len(K) * len(ALPHA)  # the full search ran in few cells


def test_without_the_searches_where_a_cell_has_fewer_gaits_some_are_missed(per_cell, monkeypatch):
    """Stage C is what makes the map complete: following alone loses gaits here (where the
    secant from a neighbour's gait fails, and where branches fold between lattice cells)."""
    grid, _ = _grid(monkeypatch, MAX_ROUNDS=0)
    missed = sum(len(per_cell[i][j]) - len(grid[i][j])
                 for i in range(len(K)) for j in range(len(ALPHA)))  # fmt: skip
    assert missed >= 10


def test_same_running_gaits_with_any_executor_and_chunking():
    serial = rg.running_gaits_on_grid(BASE, NAMES, ALPHA[::2], K[::2], gg.serial_runner)
    ctx = multiprocessing.get_context("forkserver")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        pooled = rg.running_gaits_on_grid(BASE, NAMES, ALPHA[::2], K[::2], pool_runner(pool),
                                          chunk_cells=7)  # fmt: skip
    assert pooled == serial  # bit for bit
    assert sum(len(c) for r in serial for c in r) > 50
