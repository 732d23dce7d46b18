"""Ground profiles under the walker: flat, steps, and seeded random rough ground.

Every profile is piecewise constant in x: a sorted list of edges and the height of the ground on
each side of them. Profiles are typed, immutable and validated on construction (a ValueError
names the field and the allowed range), serialise to JSON-safe dicts (`to_dict`,
`ground_from_dict`) and pack into the array the compiled engine reads (`packed`).

- `FlatGround(height=0.0)`: the assignment's ground (the default everywhere).
- `StepGround(steps=((x_edge, height), ...), start_height=0.0)`: the ground is `start_height`
  for x < the first edge and `height` from each `x_edge` on (up to the next edge).
- `RoughGround(roughness, block_width, seed, start=0.0, length=100.0)`: 0 for x < start, then
  blocks of `block_width` whose heights are drawn from a normal distribution of standard
  deviation `roughness` (Box-Muller on numpy's PCG64 stream of `seed`: the same seed gives the
  same ground on every machine), then 0 again after start + length.

A point exactly on an edge belongs to the segment on its right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .params import check_finite

MAX_GROUND_HEIGHT = 1_000.0  # m, |height| of any part of the ground
MAX_GROUND_X = 1e6  # m, |x| of any edge
MAX_EDGES = 1_000_000
KINDS = ("flat", "steps", "rough")


def _height(name: str, value: object) -> float:
    value = check_finite(name, value)
    if abs(value) > MAX_GROUND_HEIGHT:
        raise ValueError(
            f"{name} = {value:g} m is out of range: need |{name.split('.')[-1]}| <= "
            f"{MAX_GROUND_HEIGHT:g} m"
        )
    return value


def _x(name: str, value: object) -> float:
    value = check_finite(name, value)
    if abs(value) > MAX_GROUND_X:
        raise ValueError(f"{name} = {value:g} m is out of range: need |x| <= {MAX_GROUND_X:g} m")
    return value


class _Profile:
    """What every ground profile offers (the subclasses define `profile`)."""

    __slots__ = ()
    kind: ClassVar[str]

    def profile(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def is_flat(self) -> bool:
        """True if the ground has one height everywhere."""
        _, heights = self.profile()
        return bool(np.all(heights == heights[0]))

    def height_at(self, x: float | np.ndarray) -> float | np.ndarray:
        """Ground height (m) at x (a number or an array)."""
        edges, heights = self.profile()
        out = heights[np.searchsorted(edges, np.asarray(x, dtype=float), side="right")]
        return float(out) if np.ndim(out) == 0 else out

    def packed(self) -> np.ndarray:
        """(3, n + 1) array for the engine: edges (then +inf), segment heights, and the lowest
        height from each segment on. Edges across which the height does not change are dropped,
        so a step of height 0 is exactly flat ground."""
        edges, heights = self.profile()
        keep = np.flatnonzero(heights[1:] != heights[:-1])
        e = edges[keep]
        h = np.concatenate([heights[:1], heights[1:][keep]])
        out = np.empty((3, h.size))
        out[0, :-1] = e
        out[0, -1] = np.inf
        out[1] = h
        out[2] = np.minimum.accumulate(h[::-1])[::-1]
        return out

    def segments(self, x_min: float, x_max: float) -> list[tuple[float, float, float]]:
        """[(x_from, x_to, height)] of the pieces of ground over [x_min, x_max] (for drawing)."""
        edges, heights = self.profile()
        inside = edges[(edges > x_min) & (edges < x_max)]
        bounds = np.concatenate([[x_min], inside, [x_max]])
        mids = 0.5 * (bounds[:-1] + bounds[1:])
        hs = self.height_at(mids) if mids.size else np.empty(0)
        hs = np.atleast_1d(hs)
        return [
            (float(a), float(b), float(h))
            for a, b, h in zip(bounds[:-1], bounds[1:], hs, strict=True)
        ]


@dataclass(frozen=True, slots=True)
class FlatGround(_Profile):
    """Flat ground at `height` (m)."""

    height: float = 0.0
    kind: ClassVar[str] = "flat"

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _height("ground.height", self.height))

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        return np.empty(0), np.array([self.height])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "flat", "height": self.height}


@dataclass(frozen=True, slots=True)
class StepGround(_Profile):
    """Steps: `start_height` for x < the first edge, then `height` from each `x_edge` on.

    steps: ((x_edge, height), ...), edges strictly increasing (m). A step down of h at d is
    `StepGround(((d, -h),))`; a step up of h is `StepGround(((d, h),))`.
    """

    steps: tuple[tuple[float, float], ...]
    start_height: float = 0.0
    kind: ClassVar[str] = "steps"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_height", _height("ground.start_height", self.start_height))
        try:
            raw = list(self.steps)
        except TypeError:
            raise ValueError(
                f"ground.steps must be a list of (x_edge, height) pairs, got {self.steps!r}"
            ) from None
        if len(raw) > MAX_EDGES:
            raise ValueError(f"ground.steps has {len(raw)} steps; at most {MAX_EDGES} are allowed")
        steps = []
        previous = -math.inf
        for i, step in enumerate(raw):
            if isinstance(step, dict):
                step = (step.get("x_edge"), step.get("height"))
            try:
                x_edge, height = step
            except (TypeError, ValueError):
                raise ValueError(
                    f"ground.steps[{i}] must be an (x_edge, height) pair, got {step!r}"
                ) from None
            x_edge = _x(f"ground.steps[{i}].x_edge", x_edge)
            height = _height(f"ground.steps[{i}].height", height)
            if not x_edge > previous:
                raise ValueError(
                    f"ground.steps[{i}].x_edge = {x_edge:g} m is out of order: edges must be "
                    f"strictly increasing (need x_edge > {previous:g} m, the edge before it)"
                )
            previous = x_edge
            steps.append((x_edge, height))
        object.__setattr__(self, "steps", tuple(steps))

    @classmethod
    def single(cls, x_edge: float, height: float, start_height: float = 0.0) -> StepGround:
        """One step at `x_edge` from `start_height` to `height` (m)."""
        return cls(((x_edge, height),), start_height)

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        edges = np.array([s[0] for s in self.steps], dtype=float)
        heights = np.array([self.start_height, *(s[1] for s in self.steps)], dtype=float)
        return edges, heights

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "steps",
            "start_height": self.start_height,
            "steps": [{"x_edge": x, "height": h} for x, h in self.steps],
        }


@dataclass(frozen=True, slots=True)
class RoughGround(_Profile):
    """Seeded random rough ground: blocks of `block_width` (m) from `start` (m) over `length`
    (m), heights normal with standard deviation `roughness` (m); 0 before and after."""

    roughness: float
    block_width: float
    seed: int
    start: float = 0.0
    length: float = 100.0
    kind: ClassVar[str] = "rough"

    def __post_init__(self) -> None:
        r = check_finite("ground.roughness", self.roughness)
        if not 0.0 <= r <= MAX_GROUND_HEIGHT / 10.0:
            raise ValueError(
                f"ground.roughness = {r:g} m is out of range: need 0 <= roughness <= "
                f"{MAX_GROUND_HEIGHT / 10.0:g} m"
            )
        w = check_finite("ground.block_width", self.block_width)
        if not w > 0.0:
            raise ValueError(f"ground.block_width = {w:g} m is out of range: need block_width > 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise ValueError(f"ground.seed must be an integer, got {self.seed!r}")
        if not 0 <= int(self.seed) < 2**63:
            raise ValueError(f"ground.seed = {self.seed} is out of range: need 0 <= seed < 2^63")
        start = _x("ground.start", self.start)
        length = check_finite("ground.length", self.length)
        if not 0.0 < length <= MAX_GROUND_X:
            raise ValueError(
                f"ground.length = {length:g} m is out of range: need 0 < length <= "
                f"{MAX_GROUND_X:g} m"
            )
        _x("ground.start + length", start + length)
        n = math.ceil(length / w - 1e-9)
        if n > MAX_EDGES:
            raise ValueError(
                f"ground.length / ground.block_width = {n} blocks; at most {MAX_EDGES} are "
                "allowed (use wider blocks or a shorter stretch)"
            )
        for name, value in (("roughness", r), ("block_width", w), ("start", start),
                            ("length", length), ("seed", int(self.seed))):  # fmt: skip
            object.__setattr__(self, name, value)

    @property
    def n_blocks(self) -> int:
        return math.ceil(self.length / self.block_width - 1e-9)

    def block_heights(self) -> np.ndarray:
        """The height of each block (m), reproducible from the seed."""
        n = self.n_blocks
        u = np.random.Generator(np.random.PCG64(self.seed)).random(2 * ((n + 1) // 2))
        u1, u2 = 1.0 - u[0::2], u[1::2]  # u1 in (0, 1]
        radius = np.sqrt(-2.0 * np.log(u1))
        normal = np.concatenate([radius * np.cos(2 * np.pi * u2), radius * np.sin(2 * np.pi * u2)])
        heights = self.roughness * normal[:n]
        bad = np.flatnonzero(np.abs(heights) > MAX_GROUND_HEIGHT)
        if bad.size:
            raise ValueError("ground.roughness: a block would exceed the height limit")
        return heights

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_blocks
        edges = self.start + self.block_width * np.arange(n + 1)
        edges[-1] = self.start + self.length
        heights = np.concatenate([[0.0], self.block_heights(), [0.0]])
        return edges, heights

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "rough", "roughness": self.roughness, "block_width": self.block_width,
            "seed": self.seed, "start": self.start, "length": self.length,
        }  # fmt: skip


Ground = FlatGround | StepGround | RoughGround
FLAT = FlatGround()

_FIELDS = {
    "flat": (FlatGround, ("height",), ()),
    "steps": (StepGround, ("start_height",), ("steps",)),
    "rough": (RoughGround, ("start", "length"), ("roughness", "block_width", "seed")),
}


def ground_from_dict(data: object) -> Ground:
    """The profile described by `data` (a dict as written by `to_dict`), validated; ValueError
    naming the field otherwise. Unknown fields are refused."""
    if not isinstance(data, dict):
        raise ValueError(f"ground must be an object with a 'kind', got {data!r}")
    kind = data.get("kind")
    if kind not in _FIELDS:
        raise ValueError(f"ground.kind = {kind!r} is not known: use one of {', '.join(KINDS)}")
    cls, optional, required = _FIELDS[kind]
    allowed = {"kind", *optional, *required}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(
            f"ground.{unknown[0]}: unknown field for kind {kind!r} (allowed: "
            f"{', '.join(sorted(allowed))})"
        )
    missing = [name for name in required if name not in data]
    if missing:
        raise ValueError(f"ground.{missing[0]}: field required for kind {kind!r}")
    return cls(**{k: v for k, v in data.items() if k != "kind"})


def as_ground(ground: Ground | dict | None) -> Ground:
    """None -> flat ground; a dict -> `ground_from_dict`; a profile -> itself."""
    if ground is None:
        return FLAT
    if isinstance(ground, dict):
        return ground_from_dict(ground)
    if isinstance(ground, FlatGround | StepGround | RoughGround):
        return ground
    raise ValueError(
        f"ground must be a FlatGround, StepGround, RoughGround, a dict or None, got "
        f"{type(ground).__name__}"
    )
