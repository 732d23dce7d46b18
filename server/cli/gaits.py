"""`walker gaits`: find the periodic walking and running gaits at one parameter set and print
them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from walker_core import basin_of_attraction, find_gaits, gait_of, simulate

from ._common import CommandError, add_param_arguments, format_table, params_from


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "gaits",
        help="find every period-1 walking and running gait, its Floquet multipliers and stability",
        description="Find the periodic gaits: walking (fixed points of the VLO return map) and "
        "running (fixed points of the flight-apex return map), and print their section state "
        "(VLO for walking, flight apex for running), step, speed and Floquet multipliers.",
    )
    add_param_arguments(p)
    p.add_argument(
        "--kind", choices=("both", "walking", "running"), default="both",
        help="which gaits (default: both)",
    )  # fmt: skip
    p.add_argument(
        "--convergence",
        type=float,
        default=None,
        metavar="S",
        help="also simulate S seconds from the assignment's start and say which gait it reaches",
    )
    p.add_argument(
        "--basin", type=Path, default=None, metavar="PNG", help="image of the most stable "
        "walking gait's basin of attraction on the VLO section (needs a stable walking gait)",
    )  # fmt: skip
    p.add_argument(
        "--json", type=Path, default=None, metavar="PATH", help="write the gaits as JSON"
    )
    p.set_defaults(run=run)


def _complex(e: complex) -> str:
    if abs(e.imag) < 1e-12:
        return f"{e.real:.6f}"
    return f"{e.real:.6f}{e.imag:+.6f}i"


def run(args: argparse.Namespace) -> int:
    params = params_from(args)
    if args.convergence is not None and not 0 < args.convergence <= 10_000:
        raise CommandError(f"--convergence = {args.convergence:g} s is out of range: need (0, 1e4]")
    gaits = find_gaits(params, kind=args.kind)
    n_walk = sum(g.kind == "walking" for g in gaits)
    searched = {"both": "walking and running", "walking": "walking", "running": "running"}
    print(
        f"touchdown_angle {params.touchdown_angle:g} deg, stiffness {params.stiffness:g} N/m, "
        f"energy {params.energy:g} J: {len(gaits)} periodic gait(s) ({n_walk} walking, "
        f"{len(gaits) - n_walk} running; searched: {searched[args.kind]})"
    )
    if gaits:
        rows = []
        for i, g in enumerate(gaits):
            rows.append((
                str(i), g.kind, "yes" if g.stable else "no", "yes" if g.symmetric else "no",
                f"{g.y:.6f}", f"{g.dy:+.6f}", f"{g.dx:.6f}", f"{g.step_duration:.4f}",
                f"{g.step_length:.4f}", f"{g.mean_speed:.4f}", f"{g.duty_factor:.3f}",
                f"{g.double_support_fraction:.3f}", f"{g.flight_fraction:.3f}",
                f"{g.peak_vertical_force:.3f}", f"{g.spectral_radius:.6f}",
                ", ".join(_complex(e) for e in g.eigenvalues),
            ))  # fmt: skip
        header = (
            "#", "kind", "stable", "symmetric", "y (m)", "dy (m/s)", "dx (m/s)", "step (s)",
            "length (m)", "speed (m/s)", "duty", "double", "flight", "peak F (bw)", "radius",
            "multipliers",
        )  # fmt: skip
        print(format_table(rows, header))
        print("walking: state at VLO (mass over the stance foot); running: at the flight apex")
    if args.convergence is not None:
        traj = simulate(params, duration=args.convergence)
        conv = gait_of(traj, gaits)
        if conv.converged:
            print(
                f"the assignment's start converges to gait {conv.gait_index} after "
                f"{conv.converged_after_steps} steps (distance {conv.distances[-1]:.2e})"
            )
        elif conv.gait is not None:
            print(
                f"the assignment's start ({traj.status}) has not converged: closest to gait "
                f"{conv.gait_index}, distance {conv.distances[-1]:.2e} at the last VLO"
            )
        else:
            print(f"the assignment's start: {traj.status}, no periodic gait to compare with")
    if args.basin is not None:
        stable = [g for g in gaits if g.stable and g.kind == "walking"]
        if not stable:
            raise CommandError("--basin: there is no stable walking gait at these parameters")
        basin = basin_of_attraction(params, stable[0])
        try:
            basin.save_png(args.basin)
        except OSError as exc:
            raise CommandError(f"--basin: cannot write {args.basin}: {exc.strerror}") from exc
        print(
            f"basin of attraction of gait {gaits.index(stable[0])}: "
            f"{100 * basin.fraction:.1f}% -> {args.basin}"
        )
    if args.json is not None:
        try:
            args.json.write_text(json.dumps([g.to_dict() for g in gaits], allow_nan=False))
        except OSError as exc:
            raise CommandError(f"--json: cannot write {args.json}: {exc.strerror}") from exc
    return 0
