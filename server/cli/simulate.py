"""`walker simulate`: run one simulation, print its metrics, optionally save the samples."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from walker_core import MAX_PUSHES, Push, simulate

from ._common import CommandError, add_param_arguments, format_table, params_from

_UNITS = {
    "mean_speed": "m/s", "max_speed": "m/s", "steps": "", "mean_step_duration": "s",
    "mean_step_length": "m", "double_support_fraction": "", "flight_fraction": "",
    "energy_drift": "J", "peak_vertical_force_leg_1": "body weights",
    "peak_vertical_force_leg_2": "body weights", "end_time": "s",
}  # fmt: skip


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate the walker and print its metrics")
    add_param_arguments(p)
    p.add_argument("--duration", type=float, default=10.0, metavar="S", help="seconds (10)")
    p.add_argument("--sample-dt", type=float, default=1e-3, metavar="S", help="seconds (0.001)")
    p.add_argument("--push", action="append", default=[], metavar="T:DX:DY",
                   help="add DX, DY (m/s) to the velocity at the first VLO at or after T (s); "
                        f"repeat for more (at most {MAX_PUSHES})")  # fmt: skip
    p.add_argument("--out", type=Path, help="write the samples to .csv, .json or .npz")
    p.set_defaults(run=run)


def _push(text: str) -> Push:
    """A --push value T:DX:DY."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        t, dx, dy = (float(p) for p in parts)
    except ValueError:
        raise CommandError(
            f"--push: write T:DX:DY (s, m/s, m/s), e.g. 3:0.3:0, got {text!r}"
        ) from None
    try:
        return Push(time=t, dx=dx, dy=dy)
    except ValueError as exc:
        raise CommandError(f"--push {text}: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    if args.out is not None and args.out.suffix.lower() not in (".csv", ".json", ".npz"):
        raise CommandError(f"--out: unknown extension {args.out.suffix!r}; use .csv, .json or .npz")
    if len(args.push) > MAX_PUSHES:
        raise CommandError(f"--push: at most {MAX_PUSHES} pushes, got {len(args.push)}")
    pushes = [_push(text) for text in args.push]
    traj = simulate(params_from(args), duration=args.duration, sample_dt=args.sample_dt,
                    pushes=pushes)  # fmt: skip
    rows = [("status", traj.status, ""), ("gait", traj.gait, "")]
    for k, applied in enumerate(traj.pushes):
        if applied.applied:
            text = (f"dx {applied.push.dx:+.3g}, dy {applied.push.dy:+.3g} m/s at t = "
                    f"{applied.t:.4g} s, x = {applied.x:.4g} m (energy {applied.energy_before:.6g}"
                    f" -> {applied.energy_after:.6g} J)")  # fmt: skip
        else:
            text = f"not applied: {applied.reason}"
        rows.append((f"push {k + 1}", text, ""))
    for name, value in traj.metrics.to_dict().items():
        if isinstance(value, float) and math.isfinite(value):
            text = f"{value:.6g}"
        else:
            text = "n/a" if value is None else str(value)
        rows.append((name, text, _UNITS.get(name, "")))
    print(format_table(rows, ("metric", "value", "unit")))
    if args.out is not None:
        try:
            traj.save(args.out)
        except OSError as exc:
            raise CommandError(f"--out: cannot write {args.out}: {exc.strerror}") from exc
        print(f"wrote {len(traj.t)} samples to {args.out}")
    return 0
