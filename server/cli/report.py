"""`walker report`: one self-contained HTML file reproducing the assignment (see server.report)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ._common import CommandError, add_param_arguments, params_from


def _map_size(text: str) -> int:
    from ..report import MAX_MAP_SIZE

    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid map size {text!r}: need an integer") from None
    if not (n == 0 or 2 <= n <= MAX_MAP_SIZE):
        raise argparse.ArgumentTypeError(
            f"map size {n} is out of range: need 0 (no map) or 2 <= N <= {MAX_MAP_SIZE}"
        )
    return n


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="write one self-contained HTML report reproducing the assignment",
        description="Simulate, find the periodic gaits, map the stability around the parameters "
        "and write the assignment's Figures 3-9 with a table against its numbers, as one HTML "
        "file that opens offline.",
    )
    add_param_arguments(p)
    p.add_argument("--duration", type=float, default=100.0, metavar="S", help="seconds (100)")
    p.add_argument("--sample-dt", type=float, default=1e-3, metavar="S", help="seconds (0.001)")
    p.add_argument(
        "--map-size",
        type=_map_size,
        default=21,
        metavar="N",
        help="stability map of N x N cells around the parameters (21; 0 leaves it out)",
    )
    p.add_argument(
        "--robustness-map-size",
        type=_map_size,
        default=None,
        metavar="N",
        help="robustness map (largest step down survived) of N x N cells over the same window "
        "(default: the smaller of 11 and --map-size; 0 leaves it out)",
    )
    p.add_argument("--no-robustness", action="store_true",
                   help="leave out the step and push limits of the most stable gait")  # fmt: skip
    p.add_argument("--out", type=Path, default=Path("report.html"), help="HTML file (report.html)")
    p.add_argument("--png", type=Path, metavar="DIR", help="also write each figure as DIR/*.png")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..report import PngExportUnavailable, build_report, render_html, write_pngs

    if args.out.suffix.lower() not in (".html", ".htm"):
        raise CommandError(f"--out: {str(args.out)!r} must end in .html")
    params = params_from(args)
    start = time.perf_counter()

    def progress(message: str) -> None:
        print(f"  {message}", file=sys.stderr, flush=True)

    report = build_report(
        params,
        duration=args.duration,
        sample_dt=args.sample_dt,
        map_size=args.map_size,
        progress=progress,
        robustness=not args.no_robustness,
        robustness_map_size=args.robustness_map_size,
    )
    text = render_html(report)
    try:
        args.out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CommandError(f"--out: cannot write {args.out}: {exc.strerror}") from exc
    elapsed = time.perf_counter() - start
    print(f"wrote {args.out} ({len(text.encode()) / 1e6:.1f} MB) in {elapsed:.1f} s")
    for row in report.comparison:
        if row.assignment is not None and row.ours is not None:
            print(
                f"  {row.label}: ours {row.ours:.6g} {row.unit}, "
                f"assignment {row.assignment:g} {row.unit}"
            )
    if args.png is not None:
        try:
            paths = write_pngs(report.figures, args.png)
        except PngExportUnavailable as exc:
            raise CommandError(f"--png: PNG export is not available here: {exc}") from exc
        print(f"wrote {len(paths)} PNG files to {args.png}")
    return 0
