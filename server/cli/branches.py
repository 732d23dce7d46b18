"""`walker branches`: the bifurcation diagram of the walking gaits along one parameter (a
`LO:HI` range given for exactly one of --touchdown-angle, --stiffness, --energy), the others
fixed. Output by extension: .html (self-contained Plotly, plotly.js inlined), .json (the
branches), .png (the same figure through plotly's static export is not available offline, so
.png is drawn with matplotlib)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from walker_core import WalkerParams
from walker_core.continuation import branches_along

from ._common import CommandError

FORMATS = (".html", ".json", ".png")
AXES = {"touchdown_angle": "--touchdown-angle", "stiffness": "--stiffness", "energy": "--energy"}
DEFAULTS = WalkerParams()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "branches",
        help="bifurcation diagram of the gait branches along one parameter",
        description="Follow every walking gait branch (pseudo-arclength continuation) along the "
        "parameter given as LO:HI, locate folds, period doublings, Neimark-Sacker and "
        "symmetry-breaking points, and draw VLO height (or speed) against the parameter.",
    )
    for name, option in AXES.items():
        p.add_argument(option, default=str(getattr(DEFAULTS, name)), metavar="VALUE|LO:HI",
                       help=f"{name}: a value, or LO:HI for the diagram's axis")  # fmt: skip
    for option, name in (("--mass", "mass"), ("--rest-length", "rest_length"),
                         ("--gravity", "gravity")):  # fmt: skip
        p.add_argument(option, type=float, default=getattr(DEFAULTS, name))
    p.add_argument("--quantity", choices=("y", "speed"), default="y",
                   help="vertical axis: VLO height y or mean speed")  # fmt: skip
    p.add_argument("--no-period-two", action="store_true",
                   help="no period-2 / asymmetric branches from bifurcations")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, metavar="PATH",
                   help="output file: " + ", ".join(FORMATS))  # fmt: skip
    p.set_defaults(run=run)


def _number(option: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CommandError(f"{option} = {text!r}: need a number or LO:HI") from None
    if not math.isfinite(v):
        raise CommandError(f"{option} = {text!r}: need a finite number")
    return v


def parse_axis(args: argparse.Namespace) -> tuple[WalkerParams, str, tuple[float, float]]:
    """(parameters at the range's middle, the range's parameter, (lo, hi))."""
    ranged = [name for name, opt in AXES.items() if ":" in str(getattr(args, name))]
    if len(ranged) != 1:
        raise CommandError(
            "give exactly one of --touchdown-angle, --stiffness, --energy as LO:HI "
            f"(got {len(ranged)})"
        )
    name = ranged[0]
    option = AXES[name]
    parts = str(getattr(args, name)).split(":")
    if len(parts) != 2:
        raise CommandError(f"{option} = {getattr(args, name)!r}: need LO:HI, e.g. 60:80")
    lo, hi = _number(option, parts[0]), _number(option, parts[1])
    if not lo < hi:
        raise CommandError(f"{option} = {lo:g}:{hi:g}: need LO < HI")
    values = {n: _number(AXES[n], str(getattr(args, n))) for n in AXES if n != name}
    params = WalkerParams(
        **values, **{name: 0.5 * (lo + hi)}, mass=args.mass, rest_length=args.rest_length,
        gravity=args.gravity,
    )  # fmt: skip
    WalkerParams(**{**values, name: lo, "mass": args.mass, "rest_length": args.rest_length,
                    "gravity": args.gravity})  # fmt: skip
    WalkerParams(**{**values, name: hi, "mass": args.mass, "rest_length": args.rest_length,
                    "gravity": args.gravity})  # fmt: skip
    return params, name, (lo, hi)


def run(args: argparse.Namespace) -> int:
    suffix = args.out.suffix.lower()
    if suffix not in FORMATS:
        raise CommandError(f"--out: unknown extension {suffix!r}; use " + ", ".join(FORMATS))
    params, name, (lo, hi) = parse_axis(args)
    branches = branches_along(params, name, (lo, hi), period_two=not args.no_period_two)
    try:
        write(branches, args.out, args.quantity)
    except OSError as exc:
        raise CommandError(f"--out: cannot write {args.out}: {exc.strerror}") from exc
    for n, b in enumerate(branches):
        bifs = ", ".join(f"{x.kind} {x.parameter_value:.6f}" for x in b.bifurcations) or "none"
        stable = ", ".join(f"{a:.6f}-{c:.6f}" for a, c in b.stable_intervals()) or "none"
        print(
            f"branch {n} (period {b.period}, {len(b)} points, {b.parameter_values.min():.4f}-"
            f"{b.parameter_values.max():.4f} {b.unit}): stable {stable}; bifurcations {bifs}"
        )
    print(f"{len(branches)} branches; wrote {args.out}")
    return 0


def write(branches, path: Path, quantity: str) -> None:
    suffix = path.suffix.lower()
    if suffix == ".json":
        path.write_text(json.dumps([b.to_dict() for b in branches], allow_nan=False))
        return
    from ..figures import branch_diagram_figure

    fig = branch_diagram_figure(branches, quantity)
    if suffix == ".html":
        import plotly.graph_objects as go

        go.Figure(fig).write_html(str(path), include_plotlyjs=True, full_html=True)
        return
    _write_png(fig, path)


def _write_png(fig: dict, path: Path) -> None:
    """The figure's traces drawn with matplotlib (lines with their dash, labelled markers)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, ax = plt.subplots(figsize=(9, 5.5), dpi=120)
    for tr in fig["data"]:
        if tr["mode"] == "lines":
            ax.plot(tr["x"], tr["y"], color=tr["line"]["color"], lw=tr["line"]["width"],
                    ls="-" if tr["line"]["dash"] == "solid" else "--")  # fmt: skip
        else:
            ax.plot(tr["x"], tr["y"], "o", color=tr["marker"]["color"], ms=6, mec="k")
            ax.annotate(tr["text"][0], (tr["x"][0], tr["y"][0]), textcoords="offset points",
                        xytext=(0, 6), ha="center", fontsize=8)  # fmt: skip
    ax.set_xlabel(fig["layout"]["xaxis"]["title"]["text"])
    ax.set_ylabel(fig["layout"]["yaxis"]["title"]["text"])
    ax.set_title(fig["layout"]["title"]["text"], fontsize=9)
    f.tight_layout()
    f.savefig(path)
    plt.close(f)
