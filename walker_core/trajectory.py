"""The result of a simulation (`Trajectory`) and its parts, with CSV / JSON / npz exporters.

All arrays are read-only numpy arrays sampled on the uniform grid t = 0, sample_dt, ...;
quantities that do not exist at a sample (the foot of a swinging leg) are NaN in the arrays and
null in JSON.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from . import _display, _tables
from ._export import save_by_extension
from .ground import FLAT, Ground
from .params import WalkerParams
from .push import AppliedPush
from .start import StartState

PHASE_NAMES = ("flight", "single_support", "double_support")  # index = legs on the ground
STATUSES = ("completed", "fell", "reversed", "tripped", "event_limit", "integration_failed")
GAITS = ("walking", "running", "mixed", "none")


@dataclass(frozen=True, slots=True)
class Event:
    """A touchdown or take-off: exact time t (s), kind, leg (1 or 2), foot position (m), the
    state of the mass at that instant (m, m/s), and the foot's height (the ground's there, m)."""

    t: float
    kind: str  # "touchdown" | "takeoff"
    leg: int
    foot_x: float
    x: float
    y: float
    dx: float
    dy: float
    foot_y: float = 0.0


@dataclass(frozen=True, slots=True)
class LegSamples:
    """Per-sample quantities of one leg. force > 0 pushes the mass away from the foot (N)."""

    leg: int
    foot_x: np.ndarray  # m, NaN while swinging
    in_contact: np.ndarray  # bool
    length: np.ndarray  # m, rest length while swinging
    force: np.ndarray  # N, k*(l0 - l) in contact, else 0
    force_x: np.ndarray  # N, horizontal component acting on the mass
    force_y: np.ndarray  # N, vertical component acting on the mass
    foot_y: np.ndarray  # m, height of the foot (of the ground under it), NaN while swinging


@dataclass(frozen=True, slots=True)
class EnergySamples:
    """Per-sample energies, J."""

    kinetic: np.ndarray
    gravitational: np.ndarray
    spring: np.ndarray
    total: np.ndarray


@dataclass(frozen=True, slots=True)
class SectionCrossings:
    """States at each vertical leg orientation (VLO): single support, mass over the stance foot."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    stance_leg: np.ndarray  # 1 or 2


@dataclass(frozen=True, slots=True)
class Metrics:
    """Summary numbers of a run. NaN where undefined (e.g. step duration with < 2 steps)."""

    mean_speed: float  # m/s, time average of dx = (x_end - x_0) / t_end
    max_speed: float  # m/s, largest sampled dx
    steps: int  # number of touchdowns
    mean_step_duration: float  # s, between consecutive touchdowns
    mean_step_length: float  # m, between consecutive touchdown feet
    double_support_fraction: float  # of the simulated time
    flight_fraction: float  # of the simulated time
    energy_drift: float  # J, max |E(t) - E(0)| over the samples (E(0): of each push segment)
    peak_vertical_force_leg_1: float  # body weights
    peak_vertical_force_leg_2: float  # body weights
    end_time: float  # s, when the run stopped (== duration when completed)

    def to_dict(self) -> dict[str, float | int | None]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}  # fmt: skip


def _json_list(values: np.ndarray) -> list:
    if values.dtype == bool:
        return values.tolist()
    out = values.tolist()
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        return [v if math.isfinite(v) else None for v in out]
    return out


@dataclass(frozen=True, slots=True)
class Trajectory:
    """A simulated run of the walker. See the README for the meaning of `status` and `gait`."""

    params: WalkerParams
    start: StartState
    duration: float  # s, requested
    sample_dt: float  # s
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    legs: tuple[LegSamples, LegSamples]
    energy: EnergySamples
    phase: np.ndarray  # int8 index into PHASE_NAMES (number of legs on the ground)
    events: tuple[Event, ...]
    vlo: SectionCrossings
    status: str
    gait: str
    metrics: Metrics
    ground: Ground = FLAT
    #: what became of each push asked for (`simulate(..., pushes=...)`), in the order given. The
    #: samples after an applied push have its new energy (the energy series jumps there; the
    #: VLO crossing at a push holds the state just before it); params.energy is the start's.
    pushes: tuple[AppliedPush, ...] = ()

    @property
    def phase_names(self) -> list[str]:
        return [PHASE_NAMES[i] for i in self.phase.tolist()]

    # ----- exporters -----
    def columns(self) -> dict[str, np.ndarray]:
        """Every per-sample array by column name (the CSV columns, in order)."""
        cols: dict[str, np.ndarray] = {
            "t": self.t, "x": self.x, "y": self.y, "dx": self.dx, "dy": self.dy,
            "phase": self.phase,
        }  # fmt: skip
        for leg in self.legs:
            for name in ("foot_x", "in_contact", "length", "force", "force_x", "force_y",
                         "foot_y"):  # fmt: skip
                cols[f"leg{leg.leg}_{name}"] = getattr(leg, name)
        for f in fields(EnergySamples):
            cols[f"energy_{f.name}"] = getattr(self.energy, f.name)
        return cols

    def to_dict(self, arrays: str = "list") -> dict:
        """JSON-safe dict (arrays="list") or the same layout with numpy arrays ("numpy")."""
        conv = _json_list if arrays == "list" else (lambda a: a)
        return {
            "status": self.status,
            "gait": self.gait,
            "params": asdict(self.params),
            "start": asdict(self.start),
            "ground": self.ground.to_dict(),
            "duration": self.duration,
            "sample_dt": self.sample_dt,
            "t": conv(self.t),
            "x": conv(self.x),
            "y": conv(self.y),
            "dx": conv(self.dx),
            "dy": conv(self.dy),
            "legs": [
                {
                    "leg": leg.leg,
                    "foot_x": conv(leg.foot_x),
                    "in_contact": conv(leg.in_contact),
                    "length": conv(leg.length),
                    "force": conv(leg.force),
                    "force_x": conv(leg.force_x),
                    "force_y": conv(leg.force_y),
                    "foot_y": conv(leg.foot_y),
                }
                for leg in self.legs
            ],
            "energy": {f.name: conv(getattr(self.energy, f.name)) for f in fields(EnergySamples)},
            "phase": self.phase_names,
            "events": [
                {"t": e.t, "kind": e.kind, "leg": e.leg, "foot_x": e.foot_x, "foot_y": e.foot_y}
                for e in self.events
            ],
            "metrics": self.metrics.to_dict(),
            "pushes": [p.to_dict() for p in self.pushes],
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text (plain lists, null instead of NaN); also written to `path` if given."""
        text = json.dumps(self.to_dict(), allow_nan=False)
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV text, one row per sample (empty cell where a value does not exist)."""
        cols = self.columns()
        names = list(cols)
        table = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
        buf = io.StringIO()
        np.savetxt(buf, table, fmt="%.12g", delimiter=",", header=",".join(names), comments="")
        text = buf.getvalue().replace("nan", "")
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_npz(self, path: str | Path) -> None:
        """Compressed npz: every column, the events, and the metadata as a JSON string."""
        keep = ("status", "gait", "params", "start", "ground", "duration", "sample_dt", "metrics",
                "pushes")  # fmt: skip
        meta = {k: v for k, v in self.to_dict().items() if k in keep}
        np.savez_compressed(
            path,
            **self.columns(),
            event_t=np.array([e.t for e in self.events]),
            event_kind=np.array([e.kind for e in self.events], dtype="U9"),
            event_leg=np.array([e.leg for e in self.events], dtype=np.int8),
            event_foot_x=np.array([e.foot_x for e in self.events]),
            meta=np.array(json.dumps(meta)),
        )

    def save(self, path: str | Path) -> None:
        """Write CSV, JSON or npz, chosen by the file extension."""
        save_by_extension(self, path)

    # ----- Jupyter: displays (walker_core._display) and tables (walker_core._tables) -----
    def __repr__(self) -> str:
        return _display.text_trajectory(self)

    def _repr_html_(self) -> str:
        return _display.html_trajectory(self)

    def to_pandas(self):
        """pandas DataFrame, one row per sample, columns with units (x_m, dx_m_per_s, ...)."""
        return _tables.trajectory_frame(self, PHASE_NAMES)

    def events_to_pandas(self):
        """pandas DataFrame, one row per touchdown / take-off."""
        return _tables.events_frame(self)
