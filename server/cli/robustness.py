"""`walker robustness`: how large a step, push and roughness the most stable (or a chosen) gait
survives, printed as a table (`walker_core.robustness`)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import walker_core
from walker_core import find_gaits

from ._common import CommandError, add_param_arguments, format_table, params_from

EXPERIMENTS = ("step_down", "step_up", "push_forward", "push_backward", "push_up", "push_down")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "robustness",
        help="largest step down / up and pushes a gait survives; rough-ground survival",
        description="Start exactly on a periodic gait at its VLO and disturb it: a step down or "
        "up halfway to the next foot, a push (dx or dy change), seeded rough ground. Survival: "
        "walking on for 60 s without falling, reversing or tripping. Limits to 1e-4 m (m/s).",
    )  # fmt: skip
    add_param_arguments(p)
    p.add_argument("--gait", type=int, default=0, metavar="I",
                   help="which gait (index in `walker gaits`, 0: the most stable)")  # fmt: skip
    p.add_argument(
        "--roughness", type=float, action="append", default=None, metavar="M",
        help="rough-ground survival at this roughness (standard deviation of the block heights, "
        "m); repeat for a survival curve (default: 0.0001, 0.0003, 0.001)",
    )  # fmt: skip
    p.add_argument("--grounds", type=int, default=50, metavar="N",
                   help="seeded rough grounds per roughness (default 50; 0: none)")  # fmt: skip
    p.add_argument("--block-width", type=float, default=None, metavar="M",
                   help="rough-ground block width, m (default 0.1 rest length)")  # fmt: skip
    p.add_argument("--json", type=Path, default=None, metavar="PATH",
                   help="also write every result as JSON")  # fmt: skip
    p.set_defaults(run=run)


def _size(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v * 1000:.2f} mm" if unit == "m" else f"{v:.4f} m/s"


def run(args: argparse.Namespace) -> int:
    params = params_from(args)
    if args.grounds < 0 or args.grounds > 10_000:
        raise CommandError(f"--grounds = {args.grounds} is out of range: need 0 <= N <= 10000")
    gaits = find_gaits(params)
    if not 0 <= args.gait < max(1, len(gaits)) or not gaits:
        raise CommandError(f"--gait = {args.gait}: there are {len(gaits)} periodic walking gaits "
                           "at these parameters (see `walker gaits`)")  # fmt: skip
    gait = gaits[args.gait]
    print(f"touchdown_angle {params.touchdown_angle:g} deg, stiffness {params.stiffness:g} N/m, "
          f"energy {params.energy:g} J: gait {args.gait} (y {gait.y:.6f} m, dy {gait.dy:+.6f} m/s, "
          f"spectral radius {gait.spectral_radius:.6f}, "
          f"{'stable' if gait.stable else 'unstable'})")  # fmt: skip
    results = {}
    rows = []
    for name in EXPERIMENTS:
        kind, direction = name.split("_")
        r = (walker_core.max_step(params, gait, direction) if kind == "step"
             else walker_core.max_push(params, gait, direction))  # fmt: skip
        results[name] = r.to_dict()
        s = r.settled
        above = r.failure_above_limit
        more = " (or more)" if r.limit_censored else ""
        rows.append((
            name.replace("_", " "), _size(r.limit, r.unit) + more,
            "-" if above is None else f"{above.mode} after {above.steps} steps",
            "-" if r.first_failure is None else _size(r.first_failure.size, r.unit),
            _size(r.survives_again_at, r.unit) if math.isfinite(r.survives_again_at) else "no",
            "-" if s is None or s.recovery_steps < 0 else str(s.recovery_steps),
            "-" if s is None else f"y {s.y:.5f}, dy {s.dy:+.5f}, rho {s.spectral_radius:.4f}",
        ))  # fmt: skip
    print(format_table(rows, ("disturbance", "largest survived", "just above: fails by",
                              "first failing scan", "survives again at", "recovery steps",
                              "settles on (own level)")))  # fmt: skip
    if args.grounds:
        curve = []
        for roughness in args.roughness or (0.0001, 0.0003, 0.001):
            r = walker_core.rough_ground_survival(params, gait, roughness, n_grounds=args.grounds,
                                                  block_width=args.block_width)  # fmt: skip
            results[f"rough_ground_{roughness:g}"] = r.to_dict()
            q = r.steps_survived_quantiles()
            trips = sum(st == "tripped" for st in r.status)
            curve.append((f"{roughness * 1000:g} mm", f"{100 * r.probability:.0f} %",
                          "-" if math.isnan(q[1]) else f"{q[0]:.0f} / {q[1]:.0f} / {q[2]:.0f}",
                          f"{trips} of {len(r.status) - int(r.survived.sum())}"))  # fmt: skip
        print(f"rough ground ({args.grounds} seeded grounds each, blocks "
              f"{(args.block_width or 0.1 * params.rest_length) * 100:g} cm, 60 s):")  # fmt: skip
        print(format_table(curve, ("roughness", "survived", "steps before failing (10/50/90 %)",
                                   "failures by tripping")))  # fmt: skip
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(results, allow_nan=False, default=str))
        except OSError as exc:
            raise CommandError(f"--json: cannot write {args.json}: {exc.strerror}") from exc
    return 0
