"""Stability maps: the periodic-gait search over a grid of two parameters (`stability_map`,
`stability_map_energy`, `StabilityMap`).

The kinds searched are asked by `gaits` ("walking", "running" or "both"). The walking gaits of
the cells come from `gait_grid.walking_gaits_on_grid`: the full search of `find_gaits` on a
sparse lattice of cells and where branches end between neighbours, and the gaits followed from
cell to cell (a neighbour's gaits are seeds, then Newton) everywhere. The running gaits come
from `running_grid.running_gaits_on_grid`: the 1-D search of `find_gaits` on the same lattice
and wherever a cell has fewer running gaits than a neighbour, and the secant iteration from the
neighbours' gaits elsewhere. Both run as tasks in
parallel (a process pool by default, any `concurrent.futures.Executor`, or a
`dask.distributed.Client`) through `_parallel.run_chunks`, with a progress callback and
cancellation; the result is the same cell for cell with any executor and chunking.
`analyse_cell` is the per-cell search of `find_gaits` (what a cell is compared with in tests).

Classification of a cell (index into `CLASSIFICATIONS`), over the searched kinds:
- stable_walking: a stable walking gait (spectral radius < 1), no stable running gait;
- stable_running: a stable running gait, no stable walking gait;
- both_stable: stable walking and stable running gaits;
- only_unstable: periodic gaits exist, none stable;
- none: no periodic gait (the walker falls, reverses, or its steps never repeat).
"""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import _display, _tables
from ._export import save_by_extension
from ._parallel import (  # noqa: F401 (MapCancelled: API)
    MapCancelled,
    check_options,
    pool_context,
    run_chunks,
    worker_init,
)
from .gait_grid import walking_gaits_on_grid, warm_up
from .gaits import GAIT_SELECTIONS, gait_rows
from .params import WalkerParams, check_finite
from .running import running_gait_rows
from .running_grid import running_gaits_on_grid

CLASSIFICATIONS = ("stable_walking", "stable_running", "both_stable", "only_unstable", "none")
STABLE_WALKING, STABLE_RUNNING, BOTH_STABLE, ONLY_UNSTABLE, NONE = range(5)
AXES = ("touchdown_angle", "stiffness", "energy")
UNITS = {"touchdown_angle": "deg", "stiffness": "N/m", "energy": "J"}
MAX_CELLS = 1_000_000
MAX_AXIS = 2_000
CHUNK_CELLS = 25  # cells per task
ARRAY_FIELDS = (
    "spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration",
    "running_spectral_radius", "n_running", "n_stable_running", "running_speed",
    "running_step_duration", "classification",
)  # fmt: skip
# per kind: (smallest spectral radius, n gaits, n stable, stable speed, stable step duration)
KindStats = tuple[float, int, int, float, float]
NO_GAITS: KindStats = (math.nan, 0, 0, math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class StabilityMap:
    """The periodic gaits over a grid of two parameters, the third (`fixed_name`) fixed.

    x_values (len nx) and y_values (len ny) are the grid of `x_name` and `y_name` (one of
    "touchdown_angle" (deg), "stiffness" (N/m), "energy" (J)). Arrays are shaped (ny, nx).
    Walking gaits: spectral_radius (smallest over the cell's walking gaits, NaN if none),
    n_gaits, n_stable, stable_speed (m/s) and stable_step_duration (s) of the most stable walking
    gait when it is stable (NaN otherwise). Running gaits, the same: running_spectral_radius,
    n_running, n_stable_running, running_speed, running_step_duration.
    classification: int8 index into CLASSIFICATIONS, over the searched kinds. gaits: the kinds
    searched ("both", "walking" or "running"; the other kind's arrays are NaN / 0).
    base_params: the other parameters.
    """

    x_name: str
    y_name: str
    x_values: np.ndarray
    y_values: np.ndarray
    fixed_name: str
    fixed_value: float
    spectral_radius: np.ndarray
    n_gaits: np.ndarray
    n_stable: np.ndarray
    stable_speed: np.ndarray
    stable_step_duration: np.ndarray
    running_spectral_radius: np.ndarray
    n_running: np.ndarray
    n_stable_running: np.ndarray
    running_speed: np.ndarray
    running_step_duration: np.ndarray
    classification: np.ndarray
    base_params: WalkerParams
    gaits: str = "both"

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.y_values), len(self.x_values))

    def classification_names(self) -> np.ndarray:
        return np.asarray(CLASSIFICATIONS, dtype=object)[self.classification]

    def to_dict(self) -> dict:
        """JSON-safe dict: axes, fixed value, arrays as nested lists (NaN -> None)."""

        def clean(a: np.ndarray) -> list:
            if a.dtype.kind == "f":
                return [[None if not math.isfinite(v) else v for v in row] for row in a.tolist()]
            return a.tolist()

        base = {
            name: getattr(self.base_params, name) for name in ("mass", "rest_length", "gravity")
        }
        out: dict[str, Any] = {
            "x_name": self.x_name,
            "y_name": self.y_name,
            "x_unit": UNITS[self.x_name],
            "y_unit": UNITS[self.y_name],
            "x_values": self.x_values.tolist(),
            "y_values": self.y_values.tolist(),
            "fixed_name": self.fixed_name,
            "fixed_value": self.fixed_value,
            "fixed_unit": UNITS[self.fixed_name],
            "base_params": base,
            "classifications": list(CLASSIFICATIONS),
            "gaits": self.gaits,
        }
        for name in ARRAY_FIELDS:
            out[name] = clean(getattr(self, name))
        return out

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), allow_nan=False)
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_csv(self, path: str | Path | None = None) -> str:
        """One row per cell: x, y, the fixed value, then every array (empty cell for NaN)."""
        ny, nx = self.shape
        xs, ys = np.meshgrid(self.x_values, self.y_values)
        header = [self.x_name, self.y_name, self.fixed_name, *ARRAY_FIELDS, "classification_name"]
        buf = io.StringIO()
        buf.write(",".join(header) + "\n")
        names = self.classification_names()
        for i in range(ny):
            for j in range(nx):
                vals = [xs[i, j], ys[i, j], self.fixed_value]
                vals += [getattr(self, n)[i, j] for n in ARRAY_FIELDS]
                cells = [_cell_text(v) for v in vals]
                buf.write(",".join(cells) + f",{names[i, j]}\n")
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_npz(self, path: str | Path) -> None:
        meta = {k: v for k, v in self.to_dict().items() if k not in ARRAY_FIELDS}
        np.savez_compressed(
            path,
            x_values=self.x_values,
            y_values=self.y_values,
            **{name: getattr(self, name) for name in ARRAY_FIELDS},
            meta=np.array(json.dumps(meta)),
        )

    def save(self, path: str | Path) -> None:
        """Write .json, .csv or .npz by the file extension."""
        save_by_extension(self, path)

    # ----- Jupyter: displays (walker_core._display) and tables (walker_core._tables) -----
    def __repr__(self) -> str:
        return _display.text_map(self, CLASSIFICATIONS, UNITS)

    def _repr_html_(self) -> str:
        return _display.html_map(self, CLASSIFICATIONS, UNITS)

    def to_pandas(self):
        """pandas DataFrame, one row per cell, indexed by (x, y) with units."""
        return _tables.map_frame(self, CLASSIFICATIONS)

    def to_xarray(self):
        """xarray Dataset on dims (y_name, x_name), e.g. (stiffness, touchdown_angle)."""
        return _tables.map_dataset(self, CLASSIFICATIONS)


def _cell_text(v: float) -> str:
    return "" if isinstance(v, float | np.floating) and not math.isfinite(v) else f"{v:.12g}"


# ----- one cell ------------------------------------------------------------------------------


def _kind_stats(rows) -> KindStats:
    """KindStats of one kind's gait rows (anything with spectral_radius, step_length,
    step_duration)."""
    if not rows:
        return NO_GAITS
    best = min(rows, key=lambda r: r.spectral_radius)
    n_stable = sum(r.spectral_radius < 1.0 for r in rows)
    radius = float(best.spectral_radius)
    if radius < 1.0:
        return (
            radius,
            len(rows),
            n_stable,
            best.step_length / best.step_duration,
            best.step_duration,
        )
    return radius, len(rows), n_stable, math.nan, math.nan


def analyse_walking_cell(params: WalkerParams) -> KindStats:
    """(smallest spectral radius, n gaits, n stable, stable speed, stable step duration) of the
    walking gaits at one parameter set."""
    rows, _ = gait_rows(params)
    return _kind_stats(rows)


def analyse_running_cell(params: WalkerParams) -> KindStats:
    """The same for the running gaits (`running.running_gait_rows`)."""
    rows, _ = running_gait_rows(params)
    return _kind_stats(rows)


def classify(walking: KindStats, running: KindStats) -> int:
    """Index into CLASSIFICATIONS of a cell with these walking and running statistics."""
    stable_w, stable_r = walking[2] > 0, running[2] > 0
    if stable_w and stable_r:
        return BOTH_STABLE
    if stable_w:
        return STABLE_WALKING
    if stable_r:
        return STABLE_RUNNING
    return ONLY_UNSTABLE if walking[1] + running[1] > 0 else NONE


def analyse_cell(params: WalkerParams, gaits: str = "both") -> tuple[KindStats, KindStats, int]:
    """(walking stats, running stats, classification) of one parameter set; the kinds not in
    `gaits` are not searched (NO_GAITS)."""
    walking = analyse_walking_cell(params) if gaits in ("both", "walking") else NO_GAITS
    running = analyse_running_cell(params) if gaits in ("both", "running") else NO_GAITS
    return walking, running, classify(walking, running)


def _indexed(task: Callable, item: tuple[int, tuple]) -> tuple[int, Any]:
    """Worker: (k, task(*args)) of one (k, args) item (keeps the order of a batch)."""
    k, args = item
    return k, task(*args)


# ----- grid validation -------------------------------------------------------------------------


PLURALS = {"touchdown_angle": "touchdown_angles", "stiffness": "stiffnesses", "energy": "energies"}


def _axis(name: str, values: Sequence[float] | np.ndarray, base: WalkerParams) -> np.ndarray:
    label = PLURALS[name]
    try:
        arr = np.array(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{label}: need a list of numbers, got {values!r}") from None
    if np.ndim(values) != 1 or arr.size == 0:
        raise ValueError(f"{label}: need a non-empty 1-D list of values")
    if arr.size > MAX_AXIS:
        raise ValueError(f"{label}: {arr.size} values; at most {MAX_AXIS} are allowed")
    for i, v in enumerate(arr.tolist()):
        try:
            base.replace(**{name: v})
        except ValueError as exc:
            raise ValueError(f"{label}[{i}]: {exc}") from None
    return arr


def _grid(
    x_name: str, x_values, y_name: str, y_values, fixed_name: str, fixed_value: float,
    base_params: WalkerParams | None,
) -> tuple[WalkerParams, np.ndarray, np.ndarray]:  # fmt: skip
    base = WalkerParams() if base_params is None else base_params
    if not isinstance(base, WalkerParams):
        raise ValueError(f"base_params must be a WalkerParams, got {type(base).__name__}")
    base = base.replace(**{fixed_name: check_finite(fixed_name, fixed_value)})
    xs = _axis(x_name, x_values, base)
    ys = _axis(y_name, y_values, base)
    if xs.size * ys.size > MAX_CELLS:
        raise ValueError(f"grid has {xs.size * ys.size} cells; at most {MAX_CELLS} are allowed")
    return base, xs, ys


# ----- driving the executor --------------------------------------------------------------------


#: task batches of `gait_grid.walking_gaits_on_grid` and `running_grid.running_gaits_on_grid`
#: on a typical map (for the progress fraction; later batches share the last slot)
N_STAGES = {"walking": 16, "running": 12}
WALKING_SHARE = 0.85  # of the progress bar when both kinds are searched (walking costs most)


def _compute(
    base: WalkerParams, x_name: str, y_name: str, xs: np.ndarray, ys: np.ndarray,
    executor, workers, progress, cancel, gaits: str = "both",
) -> dict[str, np.ndarray]:  # fmt: skip
    nx, ny = len(xs), len(ys)
    total = nx * ny
    base_dict = {
        "touchdown_angle": base.touchdown_angle, "stiffness": base.stiffness,
        "energy": base.energy, "mass": base.mass, "rest_length": base.rest_length,
        "gravity": base.gravity,
    }  # fmt: skip
    names = (x_name, y_name)
    walking = gaits in ("both", "walking")
    running = gaits in ("both", "running")
    share = WALKING_SHARE if walking and running else 1.0
    walking_stats = [[NO_GAITS] * nx for _ in range(ny)]
    running_stats = [[NO_GAITS] * nx for _ in range(ny)]
    if progress is not None:
        progress(0, total)

    reported = [0]

    def scaled(start: float, width: float):
        """progress of one part (a share `width` of the bar from `start`), never going back."""

        def report(done: int, n: int) -> None:
            if progress is not None:
                value = min(total - 1, int(total * (start + width * done / max(n, 1))))
                reported[0] = max(reported[0], value)
                progress(reported[0], total)

        return report

    own = executor is None
    if own:
        n_workers = max(1, min(int(workers or os.cpu_count() or 1), max(nx, ny)))
        context = pool_context()
        if context.get_start_method() == "fork":
            warm_up()  # compile (or load) the kernels once; the workers inherit them
            analyse_running_cell(base)
        executor = cf.ProcessPoolExecutor(
            max_workers=n_workers, mp_context=context, initializer=worker_init
        )
    try:

        def runner(kind: str, start: float, width: float):
            """Runs one batch of grid tasks at a time, results in order; the progress bar moves
            from `start` over `width` in N_STAGES[kind] slots."""
            stage = [0]

            def run(task, args: list) -> list:
                out: list = [None] * len(args)

                def keep(result) -> None:
                    k, value = result
                    out[k] = value

                slot = width / N_STAGES[kind]
                first = start + min(stage[0], N_STAGES[kind] - 1) * slot
                run_chunks(partial(_indexed, task), list(enumerate(args)), executor=executor,
                           progress=scaled(first, slot), cancel=cancel, on_result=keep,
                           size=lambda _: 1, what="stability map")  # fmt: skip
                stage[0] += 1
                return out

            return run

        if walking:
            grid = walking_gaits_on_grid(base_dict, names, xs, ys, runner("walking", 0.0, share),
                                         chunk_cells=CHUNK_CELLS)  # fmt: skip
            walking_stats = [[_kind_stats(grid.rows[i][j]) for j in range(nx)] for i in range(ny)]
        if running:
            rows = running_gaits_on_grid(base_dict, names, xs, ys,
                                         runner("running", share if walking else 0.0,
                                                1.0 - share if walking else 1.0),
                                         chunk_cells=CHUNK_CELLS)  # fmt: skip
            running_stats = [[_kind_stats(rows[i][j]) for j in range(nx)] for i in range(ny)]
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    kind_fields = (
        ("spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration"),
        ("running_spectral_radius", "n_running", "n_stable_running", "running_speed",
         "running_step_duration"),
    )  # fmt: skip
    results: dict[str, np.ndarray] = {}
    for fields, stats in zip(kind_fields, (walking_stats, running_stats), strict=True):
        for k, name in enumerate(fields):
            dtype = np.int16 if name.startswith("n_") else float
            results[name] = np.array([[cell[k] for cell in row] for row in stats], dtype=dtype)
    results["classification"] = np.array(
        [[classify(w, r) for w, r in zip(wrow, rrow, strict=True)]
         for wrow, rrow in zip(walking_stats, running_stats, strict=True)],
        dtype=np.int8,
    )  # fmt: skip
    if progress is not None:
        progress(total, total)
    return results


def _map(
    x_name: str, x_values, y_name: str, y_values, fixed_name: str, fixed_value: float,
    base_params, executor, workers, progress, cancel, gaits,
) -> StabilityMap:  # fmt: skip
    check_options(workers, progress, cancel)
    if not isinstance(gaits, str) or gaits not in GAIT_SELECTIONS:
        raise ValueError(f"gaits = {gaits!r} is not known: use one of {', '.join(GAIT_SELECTIONS)}")
    base, xs, ys = _grid(x_name, x_values, y_name, y_values, fixed_name, fixed_value,
                         base_params)  # fmt: skip
    arrays = _compute(base, x_name, y_name, xs, ys, executor, workers, progress, cancel, gaits)
    for a in (xs, ys, *arrays.values()):
        a.setflags(write=False)
    return StabilityMap(
        x_name=x_name, y_name=y_name, x_values=xs, y_values=ys, fixed_name=fixed_name,
        fixed_value=float(getattr(base, fixed_name)), base_params=base, gaits=gaits, **arrays,
    )  # fmt: skip


def stability_map(
    energy: float,
    touchdown_angles: Sequence[float] | np.ndarray,
    stiffnesses: Sequence[float] | np.ndarray,
    *,
    base_params: WalkerParams | None = None,
    executor: Any = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Any = None,
    gaits: str = "both",
) -> StabilityMap:
    """The periodic gaits over a grid of touchdown angle (x, deg) and stiffness (y, N/m) at a
    fixed energy (J).

    gaits: the kinds searched in each cell, "both" (default), "walking" or "running".

    executor: a concurrent.futures.Executor or a dask.distributed.Client (default: a process
    pool of `workers` processes, default one per core). progress(done_cells, total_cells) is
    called from the calling thread as results arrive. When cancel.is_set() becomes true, pending
    work is cancelled and MapCancelled is raised.
    """
    return _map("touchdown_angle", touchdown_angles, "stiffness", stiffnesses, "energy", energy,
                base_params, executor, workers, progress, cancel, gaits)  # fmt: skip


def stability_map_energy(
    stiffness: float,
    touchdown_angles: Sequence[float] | np.ndarray,
    energies: Sequence[float] | np.ndarray,
    *,
    base_params: WalkerParams | None = None,
    executor: Any = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Any = None,
    gaits: str = "both",
) -> StabilityMap:
    """Like `stability_map`, over touchdown angle (x, deg) and energy (y, J) at a fixed
    stiffness (N/m)."""
    return _map("touchdown_angle", touchdown_angles, "energy", energies, "stiffness", stiffness,
                base_params, executor, workers, progress, cancel, gaits)  # fmt: skip
