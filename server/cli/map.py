"""`walker map`: a stability map over (touchdown angle, stiffness) at a fixed energy, or over
(touchdown angle, energy) at a fixed stiffness, with a progress bar; Ctrl-C cancels cleanly.

Output by extension: .html (self-contained Plotly heat map, plotly.js inlined), .png
(matplotlib), .csv, .json, .npz.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from walker_core import (
    CLASSIFICATIONS,
    MapCancelled,
    RobustnessMap,
    robustness_map,
    stability_map,
    stability_map_energy,
)

from ._common import CommandError, add_param_arguments, params_from

FORMATS = (".html", ".png", ".csv", ".json", ".npz")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map",
        help="stability map of the periodic gaits over (touchdown angle, stiffness or energy)",
        description="Find the periodic walking and running gaits in every cell of a grid and map "
        "where each kind is stable, with the smallest spectral radius of each kind. Ranges are "
        "START:STOP:COUNT (inclusive) or comma lists.",
    )
    add_param_arguments(p)
    p.add_argument(
        "--kind", choices=("both", "walking", "running"), default="both",
        help="which gaits to search in each cell (default: both)",
    )  # fmt: skip
    p.add_argument("--angles", default="60:80:41", metavar="RANGE",
                   help="touchdown angles, deg (60:80:41)")  # fmt: skip
    p.add_argument("--stiffnesses", default=None, metavar="RANGE",
                   help="stiffnesses, N/m (5000:30000:41), at --energy")  # fmt: skip
    p.add_argument("--energies", default=None, metavar="RANGE",
                   help="energies, J: map (angle, energy) at --fixed-stiffness")  # fmt: skip
    p.add_argument("--fixed-stiffness", type=float, default=None, metavar="N/M",
                   help="stiffness of the (angle, energy) map (default: --stiffness)")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: one per core)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, metavar="PATH",
                   help="output file: " + ", ".join(FORMATS))  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--robustness", action="store_true",
                   help="map instead the largest step down (m) the most stable gait survives "
                   "(60 s of walking; NaN without a stable gait), over --angles x --stiffnesses "
                   "at --energy")  # fmt: skip
    p.set_defaults(run=run)


def parse_range(option: str, text: str) -> np.ndarray:
    """START:STOP:COUNT (inclusive, COUNT >= 1) or a comma-separated list of numbers."""
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
                raise ValueError
            return np.linspace(start, stop, count)
        values = np.array([float(v) for v in text.split(",") if v.strip()])
        if values.size == 0 or not np.isfinite(values).all():
            raise ValueError
        return values
    except ValueError:
        raise CommandError(
            f"{option} = {text!r}: need START:STOP:COUNT (e.g. 60:80:101) or a comma list"
        ) from None


class ProgressBar:
    """A one-line progress bar on stderr."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.t0 = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        width = 40
        frac = done / total if total else 1.0
        bar = "#" * int(round(width * frac))
        elapsed = time.perf_counter() - self.t0
        sys.stderr.write(
            f"\r[{bar:<{width}}] {100 * frac:5.1f}%  {done}/{total} cells  {elapsed:6.1f} s"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    suffix = args.out.suffix.lower()
    if suffix not in FORMATS:
        raise CommandError(f"--out: unknown extension {suffix!r}; use " + ", ".join(FORMATS))
    if args.workers is not None and args.workers < 1:
        raise CommandError(f"--workers = {args.workers} is out of range: need >= 1")
    base = params_from(args)
    angles = parse_range("--angles", args.angles)
    if args.energies is not None and args.stiffnesses is not None:
        raise CommandError("--stiffnesses and --energies: give one of them, not both")
    cancel = threading.Event()
    bar = ProgressBar(not args.quiet)
    previous = signal.getsignal(signal.SIGINT)
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        signal.signal(signal.SIGINT, lambda *_: cancel.set())
    try:
        if args.robustness:
            if args.energies is not None:
                raise CommandError("--robustness: maps (angle, stiffness) at --energy; "
                                   "--energies is not supported")  # fmt: skip
            stiffnesses = parse_range("--stiffnesses", args.stiffnesses or "5000:30000:41")
            result = robustness_map(base.energy, angles, stiffnesses, base_params=base,
                                    workers=args.workers, progress=bar, cancel=cancel)  # fmt: skip
        elif args.energies is not None:
            stiffness = base.stiffness if args.fixed_stiffness is None else args.fixed_stiffness
            result = stability_map_energy(
                stiffness, angles, parse_range("--energies", args.energies), base_params=base,
                workers=args.workers, progress=bar, cancel=cancel, gaits=args.kind,
            )  # fmt: skip
        else:
            stiffnesses = parse_range("--stiffnesses", args.stiffnesses or "5000:30000:41")
            result = stability_map(
                base.energy, angles, stiffnesses, base_params=base, workers=args.workers,
                progress=bar, cancel=cancel, gaits=args.kind,
            )  # fmt: skip
    except MapCancelled:
        bar.close()
        print("walker map: cancelled", file=sys.stderr)
        return 130
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    bar.close()
    try:
        write(result, args.out)
    except OSError as exc:
        raise CommandError(f"--out: cannot write {args.out}: {exc.strerror}") from exc
    if isinstance(result, RobustnessMap):
        h = result.max_step_down
        ok = np.isfinite(h)
        best = f", largest {1000 * np.nanmax(h):.2f} mm" if ok.any() else ""
        print(f"{result.shape[0]} x {result.shape[1]} cells: {int(ok.sum())} with a stable gait"
              f"{best}; wrote {args.out}")  # fmt: skip
        return 0
    counts = np.bincount(result.classification.ravel(), minlength=len(CLASSIFICATIONS))
    summary = ", ".join(f"{name} {n}" for name, n in zip(CLASSIFICATIONS, counts, strict=True))
    print(f"{result.shape[0]} x {result.shape[1]} cells: {summary}; wrote {args.out}")
    return 0


def write(result, path: Path) -> None:
    suffix = path.suffix.lower()
    if suffix == ".html":
        write_html(result, path)
    elif suffix == ".png" and isinstance(result, RobustnessMap):
        write_robustness_png(result, path)
    elif suffix == ".png":
        write_png(result, path)
    else:
        result.save(path)


_KIND_WORDS = {"both": "walking and running", "walking": "walking", "running": "running"}


def _title(result) -> str:
    unit = {"energy": "J", "stiffness": "N/m", "touchdown_angle": "deg"}[result.fixed_name]
    return (
        f"Periodic {_KIND_WORDS[result.gaits]} gaits at {result.fixed_name} = "
        f"{result.fixed_value:g} {unit}: smallest spectral radius (stable: radius < 1)"
    )


def write_html(result, path: Path) -> None:
    """Self-contained Plotly HTML (plotly.js inlined, no network needed)."""
    import plotly.graph_objects as go

    from ..figures import robustness_map_figure, stability_map_figure

    if isinstance(result, RobustnessMap):
        fig = go.Figure(robustness_map_figure(result))
        fig.update_layout(width=900, height=650)
    else:
        fig = go.Figure(stability_map_figure(result))
        fig.update_layout(title={"text": _title(result)}, width=900, height=650)
    fig.write_html(str(path), include_plotlyjs=True, full_html=True)


def write_robustness_png(result: RobustnessMap, path: Path) -> None:
    """Heat map of the largest survivable step down (mm), the spectral radius's contours over it
    (0.8, 0.9, 1), cells without a stable gait grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = result.x_values
    y = result.y_values * 1e-3
    fig, ax = plt.subplots(figsize=(7.5, 5.5), dpi=130)
    ax.set_facecolor("#d9d9d9")
    mesh = ax.pcolormesh(x, y, result.max_step_down * 1000.0, shading="nearest", cmap="magma")
    fig.colorbar(mesh, ax=ax, label="largest step down survived (mm)")
    rho = np.asarray(result.spectral_radius, dtype=float)
    if np.isfinite(rho).sum() > 3 and len(x) > 1 and len(y) > 1:
        cs = ax.contour(x, y, np.nan_to_num(rho, nan=3.0), levels=[0.8, 0.9, 1.0],
                        colors=["#9ecae1", "#4292c6", "#d62728"], linewidths=1.0)  # fmt: skip
        ax.clabel(cs, fmt="rho %.1f", fontsize=6)
    ax.set_xlabel("touchdown angle (deg)")
    ax.set_ylabel("stiffness (kN/m)")
    ax.set_title(f"Largest step down survived (60 s) by the most stable gait, E = "
                 f"{result.energy:g} J; grey: no stable gait", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_png(result, path: Path) -> None:
    """Both kinds of gait: the walking gaits' smallest spectral radius (viridis, clipped at 2),
    where there is no walking gait the running gaits' (oranges), stable walking cells dotted,
    stable running cells hatched, the radius = 1 contour of each kind, no gait grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    scale = {"stiffness": 1e-3}
    labels = {"touchdown_angle": "touchdown angle (deg)", "stiffness": "stiffness (kN/m)",
              "energy": "energy (J)"}  # fmt: skip
    x = result.x_values * scale.get(result.x_name, 1.0)
    y = result.y_values * scale.get(result.y_name, 1.0)
    rho_w = np.asarray(result.spectral_radius, dtype=float)
    rho_r = np.asarray(result.running_spectral_radius, dtype=float)
    fig, ax = plt.subplots(figsize=(8.5, 5.8), dpi=130)
    ax.set_facecolor("#d9d9d9")  # no periodic gait
    run_only = np.where(np.isnan(rho_w), rho_r, np.nan)
    if np.isfinite(run_only).any():
        mesh_r = ax.pcolormesh(x, y, np.minimum(run_only, 2.0), shading="nearest",
                               cmap="Oranges_r", vmin=0.0, vmax=2.0)  # fmt: skip
        fig.colorbar(mesh_r, ax=ax, pad=0.01, label="running only: smallest spectral radius")
    if np.isfinite(rho_w).any():
        mesh = ax.pcolormesh(x, y, np.minimum(rho_w, 2.0), shading="nearest", cmap="viridis_r",
                             vmin=0.0, vmax=2.0)  # fmt: skip
        fig.colorbar(mesh, ax=ax, pad=0.01, label="walking: smallest spectral radius")
    big = len(x) > 1 and len(y) > 1
    for rho, colour, style in ((rho_w, "#d62728", "solid"), (rho_r, "#1f3fbf", "dashed")):
        if big and np.isfinite(rho).sum() > 3:
            ax.contour(x, y, np.nan_to_num(rho, nan=3.0), levels=[1.0], colors=colour,
                       linewidths=1.3, linestyles=style)  # fmt: skip
    stable_r = (np.asarray(result.n_stable_running) > 0).astype(float)
    if big and stable_r.any():
        ax.contourf(x, y, stable_r, levels=[0.5, 1.5], colors="none", hatches=["////"])
    elif stable_r.any():
        sy, sx = np.nonzero(stable_r)
        ax.scatter(x[sx], y[sy], c="none", edgecolors="k", marker="s", s=30)
    sy, sx = np.nonzero(np.asarray(result.n_stable) > 0)
    ax.scatter(x[sx], y[sy], s=max(1.0, 2000.0 / stable_r.size), c="white", marker=".",
               linewidths=0)  # fmt: skip
    ax.set_xlabel(labels[result.x_name])
    ax.set_ylabel(labels[result.y_name])
    ax.set_title(_title(result), fontsize=9)
    handles = [
        plt.Line2D([], [], color="white", marker=".", ls="", mec="k", label="stable walking"),
        Patch(facecolor="none", edgecolor="k", hatch="////", label="stable running"),
        plt.Line2D([], [], color="#d62728", label="walking radius = 1"),
        plt.Line2D([], [], color="#1f3fbf", ls="--", label="running radius = 1"),
        Patch(color="#d9d9d9", label="no periodic gait"),
    ]
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
