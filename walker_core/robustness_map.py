"""Robustness maps: over (touchdown angle, stiffness) at a fixed energy, the largest step down
that the most stable periodic gait survives (`robustness_map`, `RobustnessMap`).

Each cell runs the gait search of `find_gaits` (`gaits.gait_rows`), takes the gait of smallest
spectral radius and, if it is stable, `max_step(..., "down")` on it (scan up to the first
failure, then bisection to 1e-4 m; survival = 60 s of walking). NaN where the cell has no stable
gait. Cells run in parallel with the executor / progress / cancel machinery of the stability
maps (`_parallel.run_chunks`).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ._export import save_by_extension
from ._parallel import run_chunks
from .gaits import gait_rows
from .params import WalkerParams
from .robustness import STEP_RESOLUTION, SURVIVAL_TIME, max_step
from .stability_map import CHUNK_CELLS, _grid

#: how the walker fails just above its limit (index of `failure_mode`; -1: no stable gait)
FAILURE_MODES = ("fell", "flight_then_fell", "reversed", "flight_then_reversed", "tripped",
                 "flight_then_tripped", "other")  # fmt: skip
ARRAY_FIELDS = ("max_step_down", "spectral_radius", "failure_mode")


@dataclass(frozen=True, slots=True)
class RobustnessMap:
    """x_values: touchdown angles (deg), y_values: stiffnesses (N/m), at `energy` (J). Arrays
    (len(y_values), len(x_values)): max_step_down (m, NaN where no stable gait), spectral_radius
    of the gait used (the most stable; NaN where no gait), failure_mode (int8 index into
    FAILURE_MODES, -1 where no stable gait). base_params: the other parameters."""

    energy: float
    x_values: np.ndarray
    y_values: np.ndarray
    max_step_down: np.ndarray
    spectral_radius: np.ndarray
    failure_mode: np.ndarray
    base_params: WalkerParams
    survival_time: float = SURVIVAL_TIME
    resolution: float = STEP_RESOLUTION
    x_name: str = "touchdown_angle"
    y_name: str = "stiffness"
    fixed_name: str = "energy"

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.y_values), len(self.x_values))

    @property
    def fixed_value(self) -> float:
        return self.energy

    def to_dict(self) -> dict:
        def clean(a: np.ndarray) -> list:
            if a.dtype.kind == "f":
                return [[v if math.isfinite(v) else None for v in row] for row in a.tolist()]
            return a.tolist()

        out: dict[str, Any] = {
            "energy": self.energy, "x_name": self.x_name, "y_name": self.y_name,
            "x_values": self.x_values.tolist(), "y_values": self.y_values.tolist(),
            "survival_time": self.survival_time, "resolution": self.resolution,
            "failure_modes": list(FAILURE_MODES),
            "base_params": {n: getattr(self.base_params, n)
                            for n in ("mass", "rest_length", "gravity")},
        }  # fmt: skip
        for name in ARRAY_FIELDS:
            out[name] = clean(getattr(self, name))
        return out

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), allow_nan=False)
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_csv(self, path: str | Path | None = None) -> str:
        """One row per cell: angle, stiffness, energy, max step down, radius, failure mode."""
        buf = io.StringIO()
        buf.write("touchdown_angle,stiffness,energy,max_step_down,spectral_radius,failure_mode\n")
        for i, k in enumerate(self.y_values.tolist()):
            for j, a in enumerate(self.x_values.tolist()):
                h, r = self.max_step_down[i, j], self.spectral_radius[i, j]
                mode = self.failure_mode[i, j]
                buf.write(f"{a:.12g},{k:.12g},{self.energy:.12g},"
                          f"{'' if math.isnan(h) else f'{h:.12g}'},"
                          f"{'' if math.isnan(r) else f'{r:.12g}'},"
                          f"{FAILURE_MODES[mode] if mode >= 0 else ''}\n")  # fmt: skip
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_npz(self, path: str | Path) -> None:
        meta = {k: v for k, v in self.to_dict().items() if k not in ARRAY_FIELDS}
        np.savez_compressed(path, **{n: getattr(self, n) for n in ARRAY_FIELDS},
                            x_values=self.x_values, y_values=self.y_values,
                            meta=np.array(json.dumps(meta)))  # fmt: skip

    def save(self, path: str | Path) -> None:
        """Write .json, .csv or .npz by the file extension."""
        save_by_extension(self, path)


def robustness_cell(params: WalkerParams) -> tuple[float, float, int]:
    """(max step down of the most stable gait (NaN if it is not stable), its spectral radius
    (NaN if no gait), failure mode index (-1 if none))."""
    rows, _ = gait_rows(params)
    if not rows:
        return math.nan, math.nan, -1
    best = min(rows, key=lambda r: r.spectral_radius)
    radius = float(best.spectral_radius)
    if not radius < 1.0:
        return math.nan, radius, -1
    r = max_step(params, best, "down", identify_gait=False, full_scan=False)
    above = r.failure_above_limit
    mode = -1
    if above is not None and math.isfinite(r.limit):
        name = above.mode
        mode = FAILURE_MODES.index(name) if name in FAILURE_MODES else len(FAILURE_MODES) - 1
    return float(r.limit), radius, mode


def _run_chunk(base: dict, cells: list[tuple[int, float, float]]):
    template = WalkerParams(**base)
    return [(flat, *robustness_cell(template.replace(touchdown_angle=a, stiffness=k)))
            for flat, a, k in cells]  # fmt: skip


def robustness_map(
    energy: float,
    touchdown_angles: Sequence[float] | np.ndarray,
    stiffnesses: Sequence[float] | np.ndarray,
    *,
    base_params: WalkerParams | None = None,
    executor: Any = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Any = None,
) -> RobustnessMap:
    """The largest survivable step down of the most stable gait over touchdown angle (x, deg)
    x stiffness (y, N/m) at `energy` (J). executor / workers / progress / cancel as in
    `stability_map` (MapCancelled when cancelled)."""
    base, xs, ys = _grid("touchdown_angle", touchdown_angles, "stiffness", stiffnesses, "energy",
                         energy, base_params)  # fmt: skip
    nx, ny = len(xs), len(ys)
    total = nx * ny
    cells = [(i * nx + j, float(xs[j]), float(ys[i])) for i in range(ny) for j in range(nx)]
    chunks = [cells[q : q + CHUNK_CELLS] for q in range(0, total, CHUNK_CELLS)]
    steps = np.full(total, np.nan)
    radius = np.full(total, np.nan)
    mode = np.full(total, -1, dtype=np.int8)

    def store(result) -> None:
        for flat, h, r, m in result:
            steps[flat], radius[flat], mode[flat] = h, r, m

    base_dict = {n: getattr(base, n) for n in ("touchdown_angle", "stiffness", "energy", "mass",
                                               "rest_length", "gravity")}  # fmt: skip
    run_chunks(partial(_run_chunk, base_dict), chunks, executor=executor, workers=workers,
               progress=progress, cancel=cancel, on_result=store,
               warm_up=lambda: robustness_cell(base), what="robustness map")  # fmt: skip
    arrays = [a.reshape(ny, nx) for a in (steps, radius, mode)]
    for a in (xs, ys, *arrays):
        a.setflags(write=False)
    return RobustnessMap(float(base.energy), xs, ys, *arrays, base_params=base)


Cell = tuple[float, float, float, float]  # angle (deg), stiffness (N/m), radius, step (m)


def smaller_radius_survives_less(m: RobustnessMap) -> tuple[Cell, Cell]:
    """A pair of cells (angle, stiffness, radius, max step down) where the first has the smaller
    spectral radius but survives a smaller step down: the most striking such pair (largest
    ratio of the steps). ValueError if the map has none."""
    ok = np.isfinite(m.max_step_down) & np.isfinite(m.spectral_radius)
    idx = np.argwhere(ok)
    if idx.shape[0] < 2:
        raise ValueError("the map has fewer than two cells with a stable gait")
    r = m.spectral_radius[ok]
    h = m.max_step_down[ok]
    best = None
    order = np.argsort(r)
    for a_pos, a in enumerate(order):  # a: smaller radius
        later = order[a_pos + 1 :]
        if later.size == 0:
            break
        b = later[np.argmax(h[later])]
        if h[b] > h[a] and (best is None or h[b] / max(h[a], 1e-12) > best[2]):
            best = (a, b, h[b] / max(h[a], 1e-12))
    if best is None:
        raise ValueError("in this map a smaller spectral radius never survives a smaller step")
    out = []
    for q in best[:2]:
        i, j = idx[q]
        out.append((float(m.x_values[j]), float(m.y_values[i]), float(r[q]), float(h[q])))
    return out[0], out[1]
