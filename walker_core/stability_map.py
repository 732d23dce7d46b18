"""Stability maps: the periodic-gait search over a grid of two parameters (`stability_map`,
`stability_map_energy`, `StabilityMap`).

The walking gaits of the cells come from `gait_grid.walking_gaits_on_grid`: the full search of
`find_gaits` on a sparse lattice of cells and where branches end between neighbours, and the
gaits followed from cell to cell (a neighbour's gaits are seeds, then Newton) everywhere. Its
stages run as tasks in parallel (a process pool by default, any `concurrent.futures.Executor`,
or a `dask.distributed.Client`), with a progress callback and cancellation; the result is the
same cell for cell with any executor and chunking.

Classification of a cell (index into `CLASSIFICATIONS`):
- stable_walking: at least one gait with spectral radius < 1;
- unstable_walking: gaits exist, none stable;
- running: no walking gait, no seed state of the search gives a walking step (one touchdown,
  double support, no flight), and at least one gives a step with a flight phase;
- no_walking: otherwise (no gait: the walker falls, or walking steps exist but none repeats).
"""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import math
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._export import save_by_extension
from .gait_grid import walking_gaits_on_grid, warm_up
from .gaits import gait_rows
from .params import WalkerParams, check_finite

CLASSIFICATIONS = ("stable_walking", "unstable_walking", "no_walking", "running")
STABLE_WALKING, UNSTABLE_WALKING, NO_WALKING, RUNNING = range(4)
AXES = ("touchdown_angle", "stiffness", "energy")
UNITS = {"touchdown_angle": "deg", "stiffness": "N/m", "energy": "J"}
MAX_CELLS = 1_000_000
MAX_AXIS = 2_000
CHUNK_CELLS = 25  # cells per task
ARRAY_FIELDS = (
    "spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration",
    "classification",
)  # fmt: skip


class MapCancelled(Exception):
    """Raised by `stability_map` when its `cancel` event was set; pending work is cancelled."""


@dataclass(frozen=True, slots=True)
class StabilityMap:
    """The periodic gaits over a grid of two parameters, the third (`fixed_name`) fixed.

    x_values (len nx) and y_values (len ny) are the grid of `x_name` and `y_name` (one of
    "touchdown_angle" (deg), "stiffness" (N/m), "energy" (J)). Arrays are shaped (ny, nx):
    spectral_radius (smallest over the cell's gaits, NaN if none), n_gaits, n_stable,
    stable_speed (m/s) and stable_step_duration (s) of the most stable stable gait (NaN if none),
    classification (int8 index into CLASSIFICATIONS). base_params: the other parameters.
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
    classification: np.ndarray
    base_params: WalkerParams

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


def _cell_text(v: float) -> str:
    return "" if isinstance(v, float | np.floating) and not math.isfinite(v) else f"{v:.12g}"


# ----- one cell ------------------------------------------------------------------------------


def analyse_cell(params: WalkerParams) -> tuple[float, int, int, float, float, int]:
    """(smallest spectral radius, n gaits, n stable, stable speed, stable step duration,
    classification) of one parameter set, from the full search of `find_gaits`."""
    rows, stats = gait_rows(params)
    return cell_result(rows, stats)


def cell_result(rows: list, stats: np.ndarray) -> tuple[float, int, int, float, float, int]:
    """The map's numbers of one cell from its walking gaits and the search statistics."""
    if not rows:
        flights, walking = stats[1], stats[3]
        cls = RUNNING if walking == 0 and flights > 0 else NO_WALKING
        return math.nan, 0, 0, math.nan, math.nan, cls
    radii = [r.spectral_radius for r in rows]
    best = int(np.argmin(radii))
    stable = [r for r in rows if r.spectral_radius < 1.0]
    if stable:
        r = rows[best]
        speed, duration, cls = r.step_length / r.step_duration, r.step_duration, STABLE_WALKING
    else:
        speed, duration, cls = math.nan, math.nan, UNSTABLE_WALKING
    return float(radii[best]), len(rows), len(stable), speed, duration, cls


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


def _pool_context() -> multiprocessing.context.BaseContext:
    """fork when this process runs a single thread (fast: workers inherit the compiled code);
    forkserver when other threads run (forking them is unsafe); spawn where fork is missing."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        return multiprocessing.get_context("forkserver")
    return multiprocessing.get_context("spawn")


def _worker_init() -> None:
    """Pool workers ignore Ctrl-C: the calling process cancels them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _is_dask_client(executor: Any) -> bool:
    return type(executor).__module__.startswith("distributed") and hasattr(executor, "gather")


N_STAGES = 8  # task batches of `gait_grid.walking_gaits_on_grid` (for the progress fraction)


def _compute(
    base: WalkerParams, x_name: str, y_name: str, xs: np.ndarray, ys: np.ndarray,
    executor, workers, progress, cancel,
) -> dict[str, np.ndarray]:  # fmt: skip
    nx, ny = len(xs), len(ys)
    total = nx * ny
    base_dict = {
        "touchdown_angle": base.touchdown_angle, "stiffness": base.stiffness,
        "energy": base.energy, "mass": base.mass, "rest_length": base.rest_length,
        "gravity": base.gravity,
    }  # fmt: skip
    names = (x_name, y_name)

    def cancelled() -> bool:
        return cancel is not None and cancel.is_set()

    if progress is not None:
        progress(0, total)
    own = executor is None
    if own:
        n_workers = max(1, min(int(workers or os.cpu_count() or 1), max(nx, ny)))
        context = _pool_context()
        if context.get_start_method() == "fork":
            warm_up()  # compile (or load) the kernels once; the workers inherit them
        executor = cf.ProcessPoolExecutor(
            max_workers=n_workers, mp_context=context, initializer=_worker_init
        )
    batches = [0]

    def report(done: int, n: int) -> None:
        if progress is not None:
            k = min(batches[0], N_STAGES - 1)
            progress(min(total - 1, int(total * (k + done / max(n, 1)) / N_STAGES)), total)

    def run(task, args):
        out = _run_batch(executor, task, args, cancelled, report)
        batches[0] += 1
        return out

    try:
        grid = walking_gaits_on_grid(base_dict, names, xs, ys, run, chunk_cells=CHUNK_CELLS)
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    results = {
        "spectral_radius": np.full((ny, nx), np.nan),
        "n_gaits": np.zeros((ny, nx), dtype=np.int16),
        "n_stable": np.zeros((ny, nx), dtype=np.int16),
        "stable_speed": np.full((ny, nx), np.nan),
        "stable_step_duration": np.full((ny, nx), np.nan),
        "classification": np.zeros((ny, nx), dtype=np.int8),
    }
    for i in range(ny):
        for j in range(nx):
            values = cell_result(grid.rows[i][j], grid.stats[i][j])
            for name, v in zip(ARRAY_FIELDS, values, strict=True):
                results[name][i, j] = v
    if progress is not None:
        progress(total, total)
    return results


def _run_batch(executor, task, args: list, cancelled, report) -> list:
    """task(*a) for every a in args on `executor` (a concurrent.futures.Executor or a
    dask.distributed.Client), results in order; MapCancelled when cancelled()."""
    n = len(args)
    results: list = [None] * n
    done = 0
    if _is_dask_client(executor):
        futures = {executor.submit(task, *a, pure=False): k for k, a in enumerate(args)}
        pending = list(futures)
        while pending:
            if cancelled():
                executor.cancel(pending)
                raise MapCancelled("stability map cancelled")
            finished = [fut for fut in pending if fut.done()]
            if not finished:
                time.sleep(0.02)
                continue
            for fut in finished:
                pending.remove(fut)
                results[futures[fut]] = fut.result()
                done += 1
            report(done, n)
        return results
    futures = {executor.submit(task, *a): k for k, a in enumerate(args)}
    pending = set(futures)
    while pending:
        if cancelled():
            for fut in pending:
                fut.cancel()
            raise MapCancelled("stability map cancelled")
        finished, pending = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
        for fut in finished:
            results[futures[fut]] = fut.result()
            done += 1
        if finished:
            report(done, n)
    return results


def _map(
    x_name: str, x_values, y_name: str, y_values, fixed_name: str, fixed_value: float,
    base_params, executor, workers, progress, cancel,
) -> StabilityMap:  # fmt: skip
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        raise ValueError(f"workers = {workers!r} is out of range: need an integer >= 1")
    if progress is not None and not callable(progress):
        raise ValueError("progress must be callable(done_cells, total_cells) or None")
    if cancel is not None and not hasattr(cancel, "is_set"):
        raise ValueError("cancel must have is_set() (e.g. a threading.Event) or be None")
    base, xs, ys = _grid(x_name, x_values, y_name, y_values, fixed_name, fixed_value,
                         base_params)  # fmt: skip
    arrays = _compute(base, x_name, y_name, xs, ys, executor, workers, progress, cancel)
    for a in (xs, ys, *arrays.values()):
        a.setflags(write=False)
    return StabilityMap(
        x_name=x_name, y_name=y_name, x_values=xs, y_values=ys, fixed_name=fixed_name,
        fixed_value=float(getattr(base, fixed_name)), base_params=base, **arrays,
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
) -> StabilityMap:
    """The periodic gaits over a grid of touchdown angle (x, deg) and stiffness (y, N/m) at a
    fixed energy (J).

    executor: a concurrent.futures.Executor or a dask.distributed.Client (default: a process
    pool of `workers` processes, default one per core). progress(done_cells, total_cells) is
    called from the calling thread as results arrive. When cancel.is_set() becomes true, pending
    work is cancelled and MapCancelled is raised.
    """
    return _map("touchdown_angle", touchdown_angles, "stiffness", stiffnesses, "energy", energy,
                base_params, executor, workers, progress, cancel)  # fmt: skip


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
) -> StabilityMap:
    """Like `stability_map`, over touchdown angle (x, deg) and energy (y, J) at a fixed
    stiffness (N/m)."""
    return _map("touchdown_angle", touchdown_angles, "energy", energies, "stiffness", stiffness,
                base_params, executor, workers, progress, cancel)  # fmt: skip
