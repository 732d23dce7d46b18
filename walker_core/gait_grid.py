"""Walking gaits over a grid of parameters by following their branches from cell to cell
(`walking_gaits_on_grid`, `GridGaits`).

A cell's gaits are the best seeds for its neighbours' (the continuation argument: a gait moves
continuously with the parameters until a fold or a branch end). The grid is computed in stages,
each a deterministic function of the one before, in independent tasks (one per grid line), so
the result is the same cell for cell with any executor, any number of workers and any chunking:

A. the full search of `find_gaits` (`_gait_kernels.search_gaits`) on a sparse lattice of cells
   (every `LATTICE`-th cell in both directions, and the grid's last row and column; denser
   where cells are farther apart than LATTICE_SPACING / LATTICE, so a coarse grid is searched
   in every cell);
B. along each lattice row: every gait of a cell is a seed for the next cell (Newton), forwards
   then backwards;
C. the same along every column, from the lattice rows' gaits;
D. the same along every row;
E. at folds and branch ends between neighbours (a neighbour's gait that no gait of the cell
   continues: none within LOST, or two of the neighbour's gaits nearest to the same one), the
   lost gait is followed across by Newton at SUBSTEPS intermediate parameter values (each
   seeded by the secant through the two before);
F. stages C and D again on the columns and rows where E found gaits, from the gaits not yet
   followed along that direction (a gait already followed along it would only lead to its
   known continuations again); then E and F again from the gaits they found, up to
   FOLLOW_ROUNDS times (a fast branch that F reaches late is followed on across its
   neighbours);
G. where the number of symmetric gaits changes between neighbours (a symmetric branch ends,
   folds, or lives in an island of cells between the lattice's), the roots of dy'(y, 0) on
   either side of each symmetric gait (`_Cell.symmetric_beside`) and near each neighbour's
   symmetric gait that the cell lacks (`_Cell.symmetric_near`), bisecting towards the edge of
   the walking steps (EDGE_BISECTIONS);
H. every gait's multipliers (as `find_gaits`), and Newton from 0.005, 0.02 and 0.08 along the
   eigenvector of a real multiplier within BORN_MULTIPLIER of +1 (a fold or branch point is
   near, where an asymmetric branch may leave a symmetric one).
A seed is skipped (not Newton'd) when it is the mutual nearest neighbour, within `MATCH`, of a
gait the cell already has (the same branch). In B-F, a symmetric gait (dy = 0) that Newton
loses in the next cell, or leads to another gait's continuation there, is looked for on the
line dy = 0 (`_Cell.symmetric_near`: the 1-D roots of dy'(y, 0) bracketed near its height):
2-D Newton fails where the map is nearly singular (VLO heights within a few mm of l0, folds).
Fixed points closer than 1e-7 are merged; every gait is a Newton fixed point with
|P(s) - s| < 1e-11 (scaled units, as the search).

"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _gait_kernels as gk
from . import gaits as gm
from .params import WalkerParams
from .similarity import scaled_problem

LATTICE = 5
#: the lattice is at most this far apart (deg; m g / l0; m g l0): 1.05 deg, ~1.33 kN/m, ~6 J
LATTICE_SPACING = {"touchdown_angle": 1.05, "stiffness": 1.7, "energy": 0.008}
MATCH = 2e-3  # scaled (m, m/s): a seed this close to a known gait, mutually nearest, is skipped
BORN_MULTIPLIER = 0.15  # a gait with a real multiplier this close to +1: eigenvector seeds
BORN_OFFSETS = (0.005, 0.02, 0.08)  # scaled distances of those seeds along the eigenvector
LOST = 0.05  # scaled: a neighbour's gait with no gait of the cell this close is "lost"
SYMMETRIC = 1e-8  # scaled |dy| below which a gait is symmetric (on the line dy = 0)
#: scaled offsets in y of the scan on dy = 0 around a symmetric gait that Newton lost
SYMMETRIC_OFFSETS = (0.002, 0.005, 0.01, 0.02)
#: scaled offsets in y (each side) of the scan for the symmetric gaits beside a symmetric gait
PARTNER_OFFSETS = (0.001, 0.002, 0.005, 0.01, 0.02)
EDGE_BISECTIONS = 8  # towards the edge of the walking steps on dy = 0, in the scans beside
DEDUP = 1e-7
#: a cell's gait is a `_gait_kernels` row (N_COLS) and, in column COL_SWEPT, the directions it
#: has been followed in (ALONG_X | ALONG_Y): a later sweep in the same direction gives it no
#: Newton (it would only find its known continuations again)
COL_SWEPT = gk.N_COLS
ROW_COLS = gk.N_COLS + 1
ALONG_X, ALONG_Y = 1, 2


@dataclass(frozen=True, slots=True)
class GridGaits:
    """Per cell (ny, nx, row-major lists): the walking gaits as `gaits.GaitRow`s (unsorted),
    and how many cells ran the full search."""

    rows: list[list[list[gm.GaitRow]]]
    searched_cells: int


# ----- one cell ------------------------------------------------------------------------------


class _Cell:
    """A cell's similar walker and its gaits (scaled units, rows of ROW_COLS)."""

    __slots__ = ("par", "energy", "length", "time", "gaits", "searched")

    def __init__(self, params: WalkerParams | tuple):
        if isinstance(params, WalkerParams):
            similar, self.length, self.time = scaled_problem(params)
            self.par, self.energy = similar.as_array(), similar.energy
        else:
            self.par, self.energy, self.length, self.time = params
        self.gaits: list[np.ndarray] = []
        self.searched = False

    def copy(self) -> _Cell:
        c = _Cell.__new__(_Cell)
        c.par, c.energy, c.length, c.time = self.par, self.energy, self.length, self.time
        c.gaits = [g.copy() for g in self.gaits]
        c.searched = self.searched
        return c

    def index(self, row: np.ndarray) -> int:
        """Index of the gait within DEDUP of row, -1 if none."""
        for k, g in enumerate(self.gaits):
            if (
                abs(g[gk.COL_Y] - row[gk.COL_Y]) < DEDUP
                and abs(g[gk.COL_DY] - row[gk.COL_DY]) < DEDUP
            ):
                return k
        return -1

    def add(self, row: np.ndarray) -> bool:
        """Adds the gait (a kernel row, N_COLS or more) unless the cell has it; not swept."""
        if self.index(row) >= 0:
            return False
        new = np.zeros(ROW_COLS)
        new[: gk.N_COLS] = row[: gk.N_COLS]
        self.gaits.append(new)
        return True

    def symmetric_near(self, y: float, edge_bisections: int = 0) -> int:
        """Symmetric gaits near y (a neighbour's symmetric gait that 2-D Newton lost here: its
        Jacobian is nearly singular with the VLO height within a few mm of l0, or near folds):
        the roots of dy'(y, 0) bracketed at y and y +- SYMMETRIC_OFFSETS. Returns how many
        were new."""
        return self._symmetric_scan(sorted({y + s * o for o in SYMMETRIC_OFFSETS
                                            for s in (-1.0, 1.0)} | {y}),
                                    edge_bisections)  # fmt: skip

    def symmetric_beside(self, y: float) -> int:
        """Other symmetric gaits beside the cell's symmetric gait at y (the next roots of
        dy'(y, 0) on either side: a branch in a small island of cells that no sweep reaches,
        or the other gait of a fold): roots bracketed on each side of y separately, at
        y +- PARTNER_OFFSETS. Returns how many were new."""
        above = self._symmetric_scan([y + o for o in PARTNER_OFFSETS], EDGE_BISECTIONS)
        below = [y - o for o in reversed(PARTNER_OFFSETS)]
        return above + self._symmetric_scan(below, EDGE_BISECTIONS)

    def _symmetric_scan(self, ys: list[float], edge_bisections: int) -> int:
        """`_gait_kernels.symmetric_gaits` on dy = 0 at the increasing heights ys (those within
        the cell's VLO heights); the gaits added, how many were new."""
        lo, hi = gk.vlo_height_range_c(self.par, self.energy)
        inside = np.array([v for v in ys if lo < v < hi])
        if len(inside) < 2:
            return 0
        found = np.zeros((gk.MAX_GAITS, gk.N_COLS))
        n = gk.symmetric_gaits_c(self.par, self.energy, inside, gm.RTOL, gm.RTOL,
                                 gm.SEED_RTOL, gm.RESIDUAL_TOLERANCE, found, 0,
                                 np.zeros(4), edge_bisections)  # fmt: skip
        return sum(self.add(found[k]) for k in range(n))

    def search(self) -> None:
        found = np.zeros((gk.MAX_GAITS, gk.N_COLS))
        n = gk.search_gaits_c(
            self.par, self.energy, gm.N_COARSE, gm.N_FINE, gm.N_SYMMETRIC, gm.SETTLE_STEPS,
            gm.RTOL, gm.RTOL, gm.SEED_RTOL, gm.RESIDUAL_TOLERANCE, found, np.zeros(4),
        )  # fmt: skip
        for i in range(n):
            self.add(found[i])
        self.searched = True


def _propagate(src: _Cell, dst: _Cell, row: np.ndarray, along: int, known=None) -> list[int]:
    """Newton in dst from every gait of src that is not matched to one of dst's, not in
    `known` (indices of src gaits whose continuation into dst is already known) and not swept
    `along` this direction before. Returns, for each dst gait, the index of the src gait it was
    reached from or matched to (-1: none)."""
    origin = [-1] * len(dst.gaits)
    if not src.gaits:
        return origin
    matched = _matches(src.gaits, dst.gaits)
    for i, k in enumerate(matched):
        if k >= 0:
            origin[k] = i
    for i, g in enumerate(src.gaits):
        if matched[i] >= 0 or (known is not None and i in known) or int(g[COL_SWEPT]) & along:
            continue
        ok = gk.newton_c(dst.par, dst.energy, g[gk.COL_Y], g[gk.COL_DY], gm.RTOL, gm.RTOL,
                         gm.SEED_RTOL, gm.RESIDUAL_TOLERANCE, 20, row)  # fmt: skip
        k = dst.index(row) if ok else -1
        other = k >= 0 and origin[k] >= 0 and origin[k] != i  # another gait's continuation
        if ok and k < 0:
            dst.add(row)
            origin.append(i)
        elif ok and origin[k] < 0:
            origin[k] = i
        if abs(g[gk.COL_DY]) < SYMMETRIC and (
            not ok
            or other
            or abs(row[gk.COL_DY]) >= SYMMETRIC
            or abs(row[gk.COL_Y] - g[gk.COL_Y]) > SYMMETRIC_OFFSETS[-1]
        ):
            # a symmetric gait that Newton lost, or led to another gait: its own continuation
            # among the roots on dy = 0 nearby
            n = dst.symmetric_near(g[gk.COL_Y])
            origin += [i] * n
    return origin


def _matches(src: list[np.ndarray], dst: list[np.ndarray]) -> list[int]:
    """For each src gait: the dst gait it is the mutual nearest neighbour of within MATCH, or
    -1."""
    out = [-1] * len(src)
    if not dst:
        return out
    d = np.array([[math.hypot(s[gk.COL_Y] - t[gk.COL_Y], s[gk.COL_DY] - t[gk.COL_DY])
                   for t in dst] for s in src])  # fmt: skip
    for i in range(len(src)):
        j = int(np.argmin(d[i]))
        if d[i, j] < MATCH and int(np.argmin(d[:, j])) == i:
            out[i] = j
    return out


def sweep_line(cells: list[_Cell], along: int) -> list[_Cell]:
    """Gaits followed along a line of cells (direction `along`), forwards then backwards (a
    new list of cells); every gait is then marked swept along it. Backwards, a gait of cell
    j + 1 reached from a gait of cell j is not followed back."""
    out = [c.copy() for c in cells]
    row = np.empty(gk.N_COLS)
    origins: list[list[int]] = [[] for _ in out]
    for j in range(1, len(out)):
        origins[j] = _propagate(out[j - 1], out[j], row, along)
    for j in range(len(out) - 2, -1, -1):
        known = {k for k, o in enumerate(origins[j + 1]) if o >= 0}
        _propagate(out[j + 1], out[j], row, along, known)
    for c in out:
        for g in c.gaits:
            g[COL_SWEPT] = int(g[COL_SWEPT]) | along
    return out


# ----- tasks (module level: they run in worker processes) --------------------------------------

#: what a task gets and gives for a cell: its gaits (k x ROW_COLS floats as bytes: cheap to
#: pickle to and from the worker processes) and whether the full search ran there
CellState = tuple[bytes, bool]


def gaits_of(state: CellState | None, n_cols: int = ROW_COLS) -> np.ndarray:
    """The gait rows (k, n_cols) of a cell's state (read-only)."""
    if state is None:
        return np.zeros((0, n_cols))
    return np.frombuffer(state[0]).reshape(-1, n_cols)


@functools.lru_cache(maxsize=1 << 18)
def _similar(base: tuple, names: tuple[str, str], xv: float, yv: float) -> tuple:
    """(par, energy, length scale, time scale) of the similar walker of a cell (cached: every
    stage rebuilds its cells)."""
    similar, length, time = scaled_problem(WalkerParams(**{**dict(base), names[0]: xv,
                                                           names[1]: yv}))  # fmt: skip
    par = similar.as_array()
    return par, similar.energy, length, time


def _cell(base, names, xv, yv, state: CellState | None) -> _Cell:
    c = _Cell(_similar(tuple(sorted(base.items())), tuple(names), xv, yv))
    if state is not None:
        c.gaits = [g.copy() for g in gaits_of(state)]
        c.searched = state[1]
    return c


def _state(c: _Cell) -> CellState:
    return np.array(c.gaits).reshape(-1, ROW_COLS).tobytes(), c.searched


def task_search(base: dict, names, cells: list) -> list:
    """[(i, j, state)] for cells [(i, j, x value, y value, state)]: the full search added."""
    out = []
    for i, j, xv, yv, state in cells:
        c = _cell(base, names, xv, yv, state)
        c.search()
        out.append((i, j, _state(c)))
    return out


def task_line(base: dict, names, line: list, along: int) -> list:
    """States along one grid line [(i, j, x value, y value, state)] after a sweep in direction
    `along` (ALONG_X: a row, ALONG_Y: a column)."""
    cells = [_cell(base, names, xv, yv, st) for _, _, xv, yv, st in line]
    swept = sweep_line(cells, along)
    return [(i, j, _state(c)) for (i, j, _, _, _), c in zip(line, swept, strict=True)]


SUBSTEPS = 4  # a lost gait is followed from its cell to the neighbour in this many steps
FOLLOW_ROUNDS = 8  # of stages E and F: each follows the gaits the one before found


def task_follow(base: dict, names, cells: list) -> list:
    """[(i, j, state)] for cells [(i, j, x, y, state, lost)], lost = [(gait, x', y')]: gaits of
    neighbour cells (at x', y') that no gait of this cell continues; each is followed by
    Newton at SUBSTEPS parameter values between the two cells (a branch that moves fast, e.g.
    an asymmetric gait leaving a symmetric one, is not lost to its neighbour)."""
    out = []
    row = np.empty(gk.N_COLS)
    key = tuple(sorted(base.items()))
    for i, j, xv, yv, state, lost in cells:
        c = _cell(base, names, xv, yv, state)
        for g, x0, y0 in lost:
            y, dy = g[gk.COL_Y], g[gk.COL_DY]
            vy = vd = 0.0  # the branch's change over the last substep (secant predictor)
            ok = True
            for q in range(1, SUBSTEPS + 1):
                w = q / SUBSTEPS
                par, energy, _, _ = _similar(key, tuple(names), x0 + w * (xv - x0),
                                             y0 + w * (yv - y0))  # fmt: skip
                if not gk.newton_c(par, energy, y + vy, dy + vd, gm.RTOL, gm.RTOL, gm.SEED_RTOL,
                                   gm.RESIDUAL_TOLERANCE, 20, row):  # fmt: skip
                    ok = False
                    break
                vy, vd = row[gk.COL_Y] - y, row[gk.COL_DY] - dy
                y, dy = row[gk.COL_Y], row[gk.COL_DY]
            new = ok and c.add(row)
            if not new and abs(g[gk.COL_DY]) < SYMMETRIC:
                c.symmetric_near(g[gk.COL_Y])  # lost, or followed to a gait the cell has
        out.append((i, j, _state(c)))
    return out


def _lost(src: np.ndarray, dst: np.ndarray) -> list[int]:
    """Indices of src gaits (a neighbour's) that no dst gait continues: nearest dst gait
    farther than LOST, or shared with a nearer src gait (two gaits meet one: a fold or a branch
    point lies between the cells)."""
    if len(dst) == 0:
        return list(range(len(src)))
    d = np.hypot(src[:, None, 0] - dst[None, :, 0], src[:, None, 1] - dst[None, :, 1])
    nearest = np.argmin(d, axis=1)
    out = []
    for a in range(len(src)):
        k = nearest[a]
        if d[a, k] > LOST or any(nearest[b] == k and d[b, k] < d[a, k] for b in range(len(src))):
            out.append(a)
    return out


def task_beside(base: dict, names, cells: list) -> list:
    """[(i, j, state)] for cells [(i, j, x, y, state, heights)]: the symmetric gaits beside
    each symmetric gait of the cell (`_Cell.symmetric_beside`) and near the heights of the
    neighbours' symmetric gaits that the cell lacks (`_Cell.symmetric_near`, with the edge
    bisection: a branch that ends at the edge of the walking steps) added."""
    out = []
    for i, j, xv, yv, state, heights in cells:
        c = _cell(base, names, xv, yv, state)
        for g in [g for g in c.gaits if abs(g[gk.COL_DY]) < SYMMETRIC]:
            c.symmetric_beside(g[gk.COL_Y])
        for y in heights:
            c.symmetric_near(y, EDGE_BISECTIONS)
        out.append((i, j, _state(c)))
    return out


def _symmetric_heights(gaits: np.ndarray) -> list[float]:
    return [float(g[gk.COL_Y]) for g in gaits if abs(g[gk.COL_DY]) < SYMMETRIC]


def lacking_heights(gaits: list[list[np.ndarray]], i: int, j: int) -> list[float]:
    """Heights of the symmetric gaits of the neighbours of cell (i, j) that no symmetric gait
    of the cell is within SYMMETRIC_OFFSETS[-1] of (sorted, duplicates within MATCH merged)."""
    mine = _symmetric_heights(gaits[i][j])
    out: list[float] = []
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        ii, jj = i + di, j + dj
        if 0 <= ii < len(gaits) and 0 <= jj < len(gaits[0]):
            for y in _symmetric_heights(gaits[ii][jj]):
                if all(abs(y - m) > SYMMETRIC_OFFSETS[-1] for m in mine):
                    out.append(y)
    out.sort()
    return [y for k, y in enumerate(out) if k == 0 or y - out[k - 1] > MATCH]


def symmetric_counts_differ(gaits: list[list[np.ndarray]]) -> list[tuple[int, int]]:
    """Cells whose number of symmetric gaits differs from a neighbour's (a symmetric branch
    ends, folds or appears between them)."""
    ny, nx = len(gaits), len(gaits[0])
    n = [[int(np.sum(np.abs(gaits[i][j][:, gk.COL_DY]) < SYMMETRIC)) for j in range(nx)]
         for i in range(ny)]  # fmt: skip
    return [(i, j) for i in range(ny) for j in range(nx)
            if any(0 <= i + di < ny and 0 <= j + dj < nx and n[i + di][j + dj] != n[i][j]
                   for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)))]  # fmt: skip


def task_finish(base: dict, names, cells: list) -> list:
    """[(i, j, rows)]: each gait's multipliers (dropped if a state 1e-4 away is not a walking
    step, as in `gaits.gait_rows`), in the walker's own units."""
    out = []
    jac = np.empty((2, 2))
    row = np.empty(gk.N_COLS)
    for i, j, xv, yv, state in cells:
        c = _cell(base, names, xv, yv, state)
        speed = c.length / c.time
        rows = []
        k = 0
        while k < len(c.gaits):
            g = c.gaits[k]
            k += 1
            y, dy = g[gk.COL_Y], g[gk.COL_DY]
            if not gk.jacobian_c(c.par, c.energy, y, dy, gm.JACOBIAN_STEP, gm.RTOL, gm.RTOL, jac):
                continue
            _branch_seeds(c, jac, y, dy, row)
            step = gm.GaitStep(
                y=float(y * c.length), dy=float(dy * speed), dx=float(g[gk.COL_DX] * speed),
                duration=float(g[gk.COL_DURATION] * c.time),
                length=float(g[gk.COL_LENGTH] * c.length),
                double_support_time=float(g[gk.COL_DOUBLE] * c.time),
            )  # fmt: skip
            rows.append(
                gm.GaitRow(
                    y=step.y,
                    dy=step.dy,
                    dx=step.dx,
                    step_duration=step.duration,
                    step_length=step.length,
                    double_support_time=step.double_support_time,
                    residual=float(g[gk.COL_RESIDUAL] * c.length),
                    eigenvalues=gm.eigenvalues_of(jac),
                    period=1,
                    steps=(step,),
                )  # fmt: skip
            )
        out.append((i, j, rows))
    return out


def _branch_seeds(c: _Cell, jac: np.ndarray, y: float, dy: float, row: np.ndarray) -> None:
    """Newton from the gait (y, dy) displaced along the eigenvector of a real multiplier near
    +1 (a fold or a branch point is near: another gait may be close along that direction);
    gaits found are appended to the cell (and get the same treatment)."""
    tr = jac[0, 0] + jac[1, 1]
    disc = 0.25 * tr * tr - (jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0])
    if disc < 0.0:
        return  # a complex pair
    for lam in (0.5 * tr + math.sqrt(disc), 0.5 * tr - math.sqrt(disc)):
        if abs(lam - 1.0) > BORN_MULTIPLIER:
            continue
        # eigenvector of lam: (J - lam I) v = 0
        a, b = jac[0, 0] - lam, jac[0, 1]
        v = (-b, a) if abs(a) + abs(b) > 1e-300 else (jac[1, 1] - lam, -jac[1, 0])
        norm = math.hypot(v[0], v[1])
        if norm == 0.0:
            continue
        v = (v[0] / norm, v[1] / norm)
        for eps in BORN_OFFSETS:
            for sign in (1.0, -1.0):
                ys, ds = y + sign * eps * v[0], dy + sign * eps * v[1]
                if gk.newton_c(c.par, c.energy, ys, ds, gm.RTOL, gm.RTOL, gm.SEED_RTOL,
                               gm.RESIDUAL_TOLERANCE, 20, row):  # fmt: skip
                    c.add(row)


# ----- the stages ------------------------------------------------------------------------------


def lattice_indices(n: int, step: int = LATTICE) -> list[int]:
    """Every step-th index and the last one."""
    return sorted(set(range(0, n, step)) | {n - 1})


def lattice_step(base: dict, name: str, values: np.ndarray) -> int:
    """Cells between lattice cells along an axis: LATTICE, fewer where the cells are farther
    apart than LATTICE_SPACING / LATTICE (every cell of a coarse grid is searched)."""
    if len(values) < 2:
        return 1
    spacing = float(np.max(np.abs(np.diff(values))))
    weight = base["mass"] * base["gravity"]
    unit = {"touchdown_angle": 1.0, "stiffness": weight / base["rest_length"],
            "energy": weight * base["rest_length"]}[name]  # fmt: skip
    target = LATTICE_SPACING[name] * unit
    return int(max(1, min(LATTICE, math.floor(target / spacing + 1e-9))))


Runner = Callable[[Callable, list], list]


class GridStates:
    """The state of every cell of a grid being computed ((gait rows as bytes, searched), None
    until a task gives one), its gait rows (k, n_cols) and the argument tuple of a cell's task."""

    def __init__(self, xs: np.ndarray, ys: np.ndarray, n_cols: int):
        self.xs, self.ys, self.n_cols = xs, ys, n_cols
        self.state: list[list[CellState | None]] = [[None] * len(xs) for _ in ys]
        self.gaits = [[gaits_of(None, n_cols)] * len(xs) for _ in ys]

    def args(self, i: int, j: int) -> tuple:
        return (i, j, float(self.xs[j]), float(self.ys[i]), self.state[i][j])

    def store(self, results: list) -> None:
        """Keeps the states of tasks' results [[(i, j, state), ...], ...]."""
        for part in results:
            for i, j, st in part:
                self.state[i][j] = st
                self.gaits[i][j] = gaits_of(st, self.n_cols)


def walking_gaits_on_grid(
    base: dict, names: tuple[str, str], xs: np.ndarray, ys: np.ndarray, run: Runner,
    chunk_cells: int = 25,
) -> GridGaits:  # fmt: skip
    """The walking gaits of every cell of the grid (ys rows x xs columns of the parameters
    `names`, the others from `base`). run(task, args) applies a task function to every
    argument tuple (in any order, on any executor) and returns the results in order."""
    ny, nx = len(ys), len(xs)
    grid = GridStates(xs, ys, ROW_COLS)
    state, gaits, cell_args, store = grid.state, grid.gaits, grid.args, grid.store

    def chunked(items):
        return [items[k : k + chunk_cells] for k in range(0, len(items), chunk_cells)]

    def search(cells):
        todo = [cell_args(i, j) for i, j in cells if not (state[i][j] and state[i][j][1])]
        store(run(task_search, [(base, names, c) for c in chunked(todo)]))
        return len(todo)

    def rows(which):
        store(run(task_line, [(base, names, [cell_args(i, j) for j in range(nx)], ALONG_X)
                              for i in which]))  # fmt: skip

    def columns(which=None):
        which = range(nx) if which is None else which
        store(run(task_line, [(base, names, [cell_args(i, j) for i in range(ny)], ALONG_Y)
                              for j in which]))  # fmt: skip

    lat_i = lattice_indices(ny, lattice_step(base, names[1], ys))
    lat_j = lattice_indices(nx, lattice_step(base, names[0], xs))
    searched = search([(i, j) for i in lat_i for j in lat_j])  # A
    rows(lat_i)  # B
    columns()  # C
    rows(range(ny))  # D
    # E: at folds and branch ends between neighbours (a neighbour's gait that no gait of the
    # cell continues), follow the lost gait across in substeps; F: the gaits found, along their
    # columns and rows. Again (FOLLOW_ROUNDS at most) for the gaits E and F found.
    offered = [[0] * nx for _ in range(ny)]  # a cell's gaits before these were offered to E
    for _ in range(FOLLOW_ROUNDS):
        todo = []
        for i in range(ny):
            for j in range(nx):
                mine = gaits[i][j]
                lost = []
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    ii, jj = i + di, j + dj
                    if 0 <= ii < ny and 0 <= jj < nx and len(gaits[ii][jj]) > offered[ii][jj]:
                        src = gaits[ii][jj]
                        lost += [(src[a], float(xs[jj]), float(ys[ii]))
                                 for a in _lost(src, mine) if a >= offered[ii][jj]]  # fmt: skip
                if lost:
                    todo.append(cell_args(i, j) + (lost,))
        before = [[len(gaits[i][j]) for j in range(nx)] for i in range(ny)]
        offered = before
        if not todo:
            break
        store(run(task_follow, [(base, names, c) for c in chunked(todo)]))
        changed = [(i, j) for i in range(ny) for j in range(nx)
                   if len(gaits[i][j]) != before[i][j]]  # fmt: skip
        if not changed:
            break
        columns(sorted({j for _, j in changed}))
        rows(sorted({i for i, _ in changed}))
    # G: where the number of symmetric gaits changes between neighbours, the symmetric gaits
    # beside each symmetric gait (islands of a branch between lattice cells, folds)
    store(run(task_beside, [(base, names, c) for c in chunked(
        [cell_args(i, j) + (lacking_heights(gaits, i, j),)
         for i, j in symmetric_counts_differ(gaits)])]))  # fmt: skip
    finished = run(task_finish, [(base, names, c) for c in chunked(
        [cell_args(i, j) for i in range(ny) for j in range(nx)])])  # fmt: skip
    out_rows: list[list[list[gm.GaitRow]]] = [[[] for _ in range(nx)] for _ in range(ny)]
    for part in finished:
        for i, j, r in part:
            out_rows[i][j] = r
    return GridGaits(rows=out_rows, searched_cells=searched)


def serial_runner(task: Callable, args: list) -> list:
    """Run every task here, in order (the reference for any executor)."""
    return [task(*a) for a in args]


def warm_up() -> None:
    """Compile (or load from the cache) the kernels the grid uses."""
    p = WalkerParams()
    gm.gait_rows(p)
