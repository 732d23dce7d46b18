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
from .runners import pool_runner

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


def _recall(grid, energy, xs, ys, cells) -> tuple[int, int, int, int]:
    """(found, total, stable found, stable) of the brute-force gaits at the cells [(i, j)]."""
    total = found = stable = stable_found = 0
    for i, j in cells:
        p = WalkerParams(touchdown_angle=xs[j], stiffness=ys[i], energy=energy)
        mine = grid.rows[i][j]
        for y, dy, radius in brute_force_gaits(p, n=30, n_line=120):
            hit = any(math.hypot(y - m.y, dy - m.dy) < 1e-6 for m in mine)
            total += 1
            found += hit
            if radius < 1.0:
                stable += 1
                stable_found += hit
    return found, total, stable_found, stable


def test_recall_against_brute_force_at_random_cells(random_grid):
    rng, energy, xs, ys, grid = random_grid
    cells = [(int(rng.integers(len(ys))), int(rng.integers(len(xs)))) for _ in range(40)]
    found, total, stable_found, stable = _recall(grid, energy, xs, ys, cells)
    assert total > 10 and stable > 0
    assert stable_found == stable, (stable_found, stable)  # every stable gait
    assert found >= 0.97 * total, (found, total)  # measured recall: see README ("Stability maps")


def test_recall_where_symmetric_branches_graze_l0():
    """Every cell of an evenly spaced grid (the map follows branches: full search on every 5th
    cell) at low stiffness, where symmetric gaits have VLO heights within a few mm of l0 and
    2-D Newton from a neighbour's gait fails: measured 440 of 441 gaits, 164 of 164 stable
    (95.7 % and 162 of 164 stable without the scans on dy = 0 of `gait_grid`)."""
    xs = np.linspace(60.0, 64.0, 21)
    ys = np.linspace(5_000.0, 7_000.0, 9)
    grid = gg.walking_gaits_on_grid(_base(816.0), NAMES, xs, ys, gg.serial_runner)
    assert grid.searched_cells < 0.2 * len(xs) * len(ys)
    cells = [(i, j) for i in range(len(ys)) for j in range(len(xs))]
    found, total, stable_found, stable = _recall(grid, 816.0, xs, ys, cells)
    assert total > 300 and stable > 100
    assert stable_found == stable, (stable_found, stable)
    assert found >= 0.99 * total, (found, total)


def test_same_map_with_any_executor_and_chunking():
    xs = np.linspace(64.0, 74.0, 12)
    ys = np.linspace(8_000.0, 20_000.0, 9)
    base = _base(816.0)
    serial = gg.walking_gaits_on_grid(base, NAMES, xs, ys, gg.serial_runner, chunk_cells=25)
    ctx = multiprocessing.get_context("forkserver")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        pooled = gg.walking_gaits_on_grid(base, NAMES, xs, ys, pool_runner(pool), chunk_cells=7)
    assert serial.searched_cells == pooled.searched_cells
    for i in range(len(ys)):
        for j in range(len(xs)):
            assert serial.rows[i][j] == pooled.rows[i][j]  # bit for bit
    assert sum(len(c) for r in serial.rows for c in r) > 50


def test_a_coarse_grid_is_searched_in_every_cell():
    xs = np.array([64.0, 68.0, 72.0])
    assert gg.lattice_step(_base(816.0), "touchdown_angle", xs) == 1
    assert gg.lattice_step(_base(816.0), "touchdown_angle", np.linspace(60, 80, 101)) == 5


def test_symmetric_gait_beside_another_next_to_the_running_edge():
    """Stage G's scan on dy = 0 beside a symmetric gait finds the next symmetric gait 12 mm
    lower, whose bracket ends in a running step (79.18 deg, 27.45 kN/m, 816 J: cell (44, 47) of
    the 50 x 50 map, missed before the scan bisected towards the edge of the walking steps)."""
    p = WalkerParams(touchdown_angle=79.18367346938776, stiffness=27448.979591836734,
                     energy=816.0)  # fmt: skip
    ref = [(y, dy) for y, dy, _ in brute_force_gaits(p, n=30, n_line=120) if abs(dy) < 1e-8]
    assert len(ref) == 2
    cell = gg._Cell(p)
    assert cell.length == 1.0 and cell.time == 1.0  # the scaled walker is this one
    high = max(ref)
    assert cell.symmetric_near(high[0]) == 1  # the higher gait, from its own height
    assert cell.symmetric_beside(cell.gaits[0][0]) == 1
    low = min(ref)
    g = cell.gaits[1]
    assert math.hypot(g[0] - low[0], g[1] - low[1]) < 1e-6
    r = return_map(p, g[0], g[1])
    assert r.ok and math.hypot(r.y - g[0], r.dy - g[1]) < 1e-10


# the 100 x 100 grid of bench_gaits.py and benchmarks/recall_gait_grid.py
BENCH_ALPHA = np.linspace(60.0, 80.0, 100)
BENCH_K = np.linspace(5_000.0, 30_000.0, 100)


def test_a_fast_branch_is_followed_across_a_cell_by_secant_predicted_substeps():
    """822 J, 63.03 deg: an asymmetric branch hugging the running edge moves 0.11 m/s in dy
    between 6,768 and 6,515 N/m. Stage E's substeps reach it there only when each is seeded
    by the secant through the two before (from the gait itself, Newton fails)."""
    base = _base(822.0)
    alpha, k_from, k_to = float(BENCH_ALPHA[15]), float(BENCH_K[7]), float(BENCH_K[6])
    par, energy, _, _ = gg._similar(tuple(sorted(base.items())), NAMES, alpha, k_from)
    row = np.empty(gg.gk.N_COLS)
    assert gg.gk.newton_c(par, energy, 0.99643153, 0.09940193, 1e-12, 1e-12, 1e-9, 1e-11, 20,
                          row)  # fmt: skip
    lost = [(row.copy(), alpha, k_from)]
    [(_, _, state)] = gg.task_follow(base, NAMES, [(0, 0, alpha, k_to, None, lost)])
    gaits = gg.gaits_of(state)
    assert len(gaits) == 1
    y, dy = gaits[0][gg.gk.COL_Y], gaits[0][gg.gk.COL_DY]
    assert dy - row[gg.gk.COL_DY] > 0.1
    r = return_map(WalkerParams(touchdown_angle=alpha, stiffness=k_to, energy=822.0), y, dy)
    assert r.ok and math.hypot(r.y - y, r.dy - dy) < 1e-10


def test_a_second_round_of_following_finds_gaits_the_first_reaches_too_late(monkeypatch):
    """822 J, 64-69 deg, 5-10.8 kN/m (24 x 24 cells of the benchmark's grid): a stable branch
    near the running edge that the first round of stages E and F reaches only at its last
    step; the next round follows it into cells one round leaves without it. Every gait of one
    round is in the full map, and each extra gait is a stable fixed point to 1e-10."""
    base = _base(822.0)
    xs, ys = BENCH_ALPHA[20:44], BENCH_K[0:24]
    full = gg.walking_gaits_on_grid(base, NAMES, xs, ys, gg.serial_runner)
    monkeypatch.setattr(gg, "FOLLOW_ROUNDS", 1)
    one = gg.walking_gaits_on_grid(base, NAMES, xs, ys, gg.serial_runner)
    extra = []
    for i in range(len(ys)):
        for j in range(len(xs)):
            assert all(r in full.rows[i][j] for r in one.rows[i][j])
            extra += [(i, j, r) for r in full.rows[i][j] if r not in one.rows[i][j]]
    assert len(extra) >= 2
    for i, j, r in extra:
        p = WalkerParams(touchdown_angle=xs[j], stiffness=ys[i], energy=822.0)
        back = return_map(p, r.y, r.dy)
        assert r.spectral_radius < 1.0 and back.ok
        assert math.hypot(back.y - r.y, back.dy - r.dy) < 1e-10


def test_a_line_swept_again_in_the_same_direction_costs_no_newton(monkeypatch):
    """A gait already followed along a direction is not followed along it again (stage F
    sweeps only the gaits E found); along the other direction it is."""
    base = _base(816.0)
    key = tuple(sorted(base.items()))
    cells = [gg._Cell(gg._similar(key, NAMES, float(a), 15_000.0)) for a in BENCH_ALPHA[40:52]]
    cells[0].search()
    assert cells[0].gaits
    once = gg.sweep_line(cells, gg.ALONG_X)
    calls = []
    newton = gg.gk.newton_c
    monkeypatch.setattr(gg.gk, "newton_c", lambda *a: calls.append(a) or newton(*a))
    twice = gg.sweep_line(once, gg.ALONG_X)
    assert calls == []
    assert [[g.tolist() for g in c.gaits] for c in twice] == [
        [g.tolist() for g in c.gaits] for c in once]  # fmt: skip
    gg.sweep_line(once, gg.ALONG_Y)
    assert len(calls) >= len(once[0].gaits)  # forwards from the first cell at least
