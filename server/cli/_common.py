"""What several subcommands share: `CommandError`, the model-parameter arguments and small table
printing."""

from __future__ import annotations

import argparse

from walker_core import WalkerParams

_DEFAULTS = WalkerParams()


class CommandError(Exception):
    """A user error in a subcommand: printed as one line, exit status 2."""


def add_param_arguments(parser: argparse.ArgumentParser) -> None:
    """--touchdown-angle, --stiffness, --energy, --mass, --rest-length, --gravity."""
    g = parser.add_argument_group("model parameters (defaults: the assignment's)")
    g.add_argument(
        "--touchdown-angle",
        type=float,
        default=_DEFAULTS.touchdown_angle,
        metavar="DEG",
        help="touchdown angle from the ground, deg, in (0, 90)",
    )
    g.add_argument(
        "--stiffness",
        type=float,
        default=_DEFAULTS.stiffness,
        metavar="N/M",
        help="leg stiffness, N/m, > 0",
    )
    g.add_argument(
        "--energy", type=float, default=_DEFAULTS.energy, metavar="J", help="system energy, J"
    )
    g.add_argument("--mass", type=float, default=_DEFAULTS.mass, metavar="KG", help="kg, > 0")
    g.add_argument(
        "--rest-length",
        type=float,
        default=_DEFAULTS.rest_length,
        metavar="M",
        help="leg rest length, m, > 0",
    )
    g.add_argument(
        "--gravity",
        type=float,
        default=_DEFAULTS.gravity,
        metavar="M/S2",
        help="gravity, m/s^2, > 0",
    )


def params_from(args: argparse.Namespace) -> WalkerParams:
    """WalkerParams from parsed arguments (ValueError names the field if out of range)."""
    return WalkerParams(
        touchdown_angle=args.touchdown_angle,
        stiffness=args.stiffness,
        energy=args.energy,
        mass=args.mass,
        rest_length=args.rest_length,
        gravity=args.gravity,
    )


def format_table(rows: list[tuple[str, ...]], header: tuple[str, ...] | None = None) -> str:
    """Plain aligned text table."""
    all_rows = ([header] if header else []) + rows
    widths = [max(len(r[i]) for r in all_rows) for i in range(len(all_rows[0]))]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in all_rows
    ]
    if header:
        lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
