"""Running gaits over a grid of parameters by following their branches from cell to cell
(`running_gaits_on_grid`), the running half of a stability map.

At fixed energy a running gait is a root of the 1-D apex map's residual P(y) - y, so a
neighbour's gait is an excellent start for the secant iteration (`_running_kernels.polish`).
The grid is computed in stages, each a deterministic function of the one before, in independent
tasks (one per grid line or chunk of cells), so the result is the same cell for cell with any
executor, worker count or chunking:

A. the full search of `running_gait_rows` (`_running_kernels.search_running`) on the walking
   map's lattice (`gait_grid.lattice_indices`, `gait_grid.lattice_step`);
B. along the lattice rows, then every column, then every row, forwards and backwards: the
   secant iteration from each gait of the previous cell that no gait of the cell is within
   MATCH of;
C. the full search in every cell not searched yet that has fewer running gaits than a
   neighbour (a branch ends or folds between them, or following lost it there), then B again
   on the rows and columns of the cells where it found more; repeated until no such cell is
   left (a cell with more gaits than a neighbour has them from a search or its neighbours);
D. each gait's multiplier and row, as `running_gait_rows`.
A cell's gaits are therefore the full search's wherever the count of gaits changes, and the
followed roots of its neighbours elsewhere; every gait is a root to |P(y) - y| < 1e-11 (scaled).
"""

from __future__ import annotations

import numpy as np

from . import _running_kernels as rk
from . import gait_grid as gg
from . import running as rn

MATCH = 2e-3  # scaled m: a neighbour's gait this close to one of the cell's is the same branch
DEDUP = 1e-7
FOLLOW_STEP = 0.05  # scaled m: the longest secant step from a neighbour's gait
MAX_ROUNDS = 50  # of stage C (each searches only cells not searched before)


def _gaits_of(state) -> np.ndarray:
    return gg.gaits_of(state, rk.N_COLS)


def _state(rows: list[np.ndarray], searched: bool) -> tuple[bytes, bool]:
    return np.array(rows).reshape(-1, rk.N_COLS).tobytes(), searched


def _add(rows: list[np.ndarray], row: np.ndarray) -> bool:
    if any(abs(r[rk.COL_Y] - row[rk.COL_Y]) < DEDUP for r in rows):
        return False
    rows.append(row.copy())
    return True


def _similar(base: dict, names, xv: float, yv: float) -> tuple:
    return gg._similar(tuple(sorted(base.items())), tuple(names), xv, yv)


def task_search(base: dict, names, cells: list) -> list:
    """[(i, j, state)] for cells [(i, j, x, y, state)]: the full running search added."""
    out = []
    for i, j, xv, yv, state in cells:
        par, energy, _, _ = _similar(base, names, xv, yv)
        rows = [r.copy() for r in _gaits_of(state)]
        found = np.zeros((rk.MAX_GAITS, rk.N_COLS))
        n = rk.search_running(par, energy, rn.N_SCAN, rn.RTOL, rn.SEED_RTOL,
                              rn.RESIDUAL_TOLERANCE, found, np.zeros(3))  # fmt: skip
        for k in range(n):
            _add(rows, found[k])
        out.append((i, j, _state(rows, True)))
    return out


def _follow(src: list[np.ndarray], dst: list[np.ndarray], par, energy, row) -> None:
    for g in src:
        y = g[rk.COL_Y]
        if any(abs(r[rk.COL_Y] - y) < MATCH for r in dst):
            continue
        if rk.polish(par, energy, y, rn.RTOL, rn.RESIDUAL_TOLERANCE, row, FOLLOW_STEP):
            _add(dst, row)


def task_line(base: dict, names, line: list) -> list:
    """States along one grid line [(i, j, x, y, state)] after following every gait forwards
    then backwards."""
    sims = [_similar(base, names, xv, yv) for _, _, xv, yv, _ in line]
    rows = [[r.copy() for r in _gaits_of(st)] for *_, st in line]
    row = np.empty(rk.N_COLS)
    for j in range(1, len(line)):
        _follow(rows[j - 1], rows[j], sims[j][0], sims[j][1], row)
    for j in range(len(line) - 2, -1, -1):
        _follow(rows[j + 1], rows[j], sims[j][0], sims[j][1], row)
    return [(i, j, _state(r, bool(st and st[1])))
            for (i, j, _, _, st), r in zip(line, rows, strict=True)]  # fmt: skip


def task_finish(base: dict, names, cells: list) -> list:
    """[(i, j, rows)]: the `running.RunningGaitRow`s of each cell's gaits."""
    out = []
    for i, j, xv, yv, state in cells:
        par, energy, length, time = _similar(base, names, xv, yv)
        found = _gaits_of(state)
        out.append((i, j, rn.rows_of(par, energy, length, time, found, len(found))))
    return out


def running_gaits_on_grid(
    base: dict, names: tuple[str, str], xs: np.ndarray, ys: np.ndarray, run: gg.Runner,
    chunk_cells: int = 25,
) -> list[list[list[rn.RunningGaitRow]]]:  # fmt: skip
    """The running gaits of every cell of the grid (ys rows x xs columns of the parameters
    `names`, the others from `base`; lists per cell, unsorted). run(task, args) applies a task
    to every argument tuple (any order, any executor) and returns the results in order."""
    ny, nx = len(ys), len(xs)
    grid = gg.GridStates(xs, ys, rk.N_COLS)
    state, cell_args, store = grid.state, grid.args, grid.store

    def count(i, j):
        return len(grid.gaits[i][j])

    def search(cells):
        todo = [cell_args(i, j) for i, j in cells]
        store(run(task_search, [(base, names, todo[k : k + chunk_cells])
                                for k in range(0, len(todo), chunk_cells)]))  # fmt: skip

    def sweep(rows_, columns_):
        """Rows, then columns (one batch each: a batch's lines must not share cells)."""
        if rows_:
            store(run(task_line, [(base, names, [cell_args(i, j) for j in range(nx)])
                                  for i in rows_]))  # fmt: skip
        if columns_:
            store(run(task_line, [(base, names, [cell_args(i, j) for i in range(ny)])
                                  for j in columns_]))  # fmt: skip

    lat_i = gg.lattice_indices(ny, gg.lattice_step(base, names[1], ys))
    lat_j = gg.lattice_indices(nx, gg.lattice_step(base, names[0], xs))
    search([(i, j) for i in lat_i for j in lat_j])  # A
    sweep(lat_i, [])  # B
    sweep([], range(nx))
    sweep(range(ny), [])
    for _ in range(MAX_ROUNDS):  # C
        n = [[count(i, j) for j in range(nx)] for i in range(ny)]
        todo = [(i, j) for i in range(ny) for j in range(nx)
                if not (state[i][j] and state[i][j][1])
                and any(0 <= i + di < ny and 0 <= j + dj < nx and n[i + di][j + dj] > n[i][j]
                        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)))]  # fmt: skip
        if not todo:
            break
        search(todo)
        more = [(i, j) for i, j in todo if count(i, j) > n[i][j]]
        sweep(sorted({i for i, _ in more}), sorted({j for _, j in more}))
    finished = run(task_finish, [(base, names, [cell_args(i, j) for j in range(nx)])
                                 for i in range(ny)])  # fmt: skip
    out: list[list[list[rn.RunningGaitRow]]] = [[[] for _ in range(nx)] for _ in range(ny)]
    for part in finished:
        for i, j, rows in part:
            out[i][j] = rows
    return out
