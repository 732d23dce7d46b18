"""Regenerate the numbers the README (and BENCHMARKS.md) quote, and print them beside where they
appear, so that the documents can be kept current (`make numbers`).

    .venv/bin/python tools/readme_numbers.py               # everything, with the timing
    .venv/bin/python tools/readme_numbers.py --no-timing   # without the simulate timing

What it does not regenerate (too slow, or needs a modified engine; re-measure by hand): the gait
search's recall against the brute force (README "What it can miss"), the in-step scan's 33 of 40
missed touchdowns, the 100 x 100 map time and the server / dashboard benchmarks
(`make bench`, `benchmarks/bench_api_load.py`, `benchmarks/bench_dashboard.py`).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.reference_solver import reference_simulate  # noqa: E402
from walker_core import (  # noqa: E402
    WalkerParams,
    basin_of_attraction,
    find_gaits,
    gait_of,
    simulate,
)

#: the cases of tests/test_reference.py
REFERENCE_CASES = [
    (68.0, 10_000.0, 810.0),
    (69.0, 14_000.0, 816.0),
    (60.0, 10_000.0, 810.0),
    (75.0, 10_000.0, 810.0),
    (74.0, 30_000.0, 1200.0),
    (65.0, 15_000.0, 830.0),
]


def show(label: str, value: str, where: str) -> None:
    print(f"  {label:58s} {value:>28s}   [{where}]")


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def stride(traj) -> float:
    """Mean time between touchdowns of the same leg, both legs pooled (the report's
    `stride_period`)."""
    intervals = []
    for leg in (1, 2):
        intervals.extend(
            np.diff([e.t for e in traj.events if e.kind == "touchdown" and e.leg == leg])
        )
    return float(np.mean(intervals))


def physics() -> None:
    print("Simulator against the scipy reference (10 s, 1 kHz; tests/test_reference.py cases)")
    worst = {"event t": 0.0, "x, y": 0.0, "dx, dy": 0.0}
    for alpha, k, energy in REFERENCE_CASES:
        traj = simulate(WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy), 10.0)
        ref = reference_simulate(alpha, k, energy, 10.0, 1e-3)
        dt = np.abs(np.array([e.t for e in traj.events]) - [e[0] for e in ref.events]).max()
        n = min(len(traj.t), int(np.isfinite(ref.states[:, 0]).sum()))
        pos = max(
            np.abs(traj.x[:n] - ref.states[:n, 0]).max(),
            np.abs(traj.y[:n] - ref.states[:n, 1]).max(),
        )
        vel = max(
            np.abs(traj.dx[:n] - ref.states[:n, 2]).max(),
            np.abs(traj.dy[:n] - ref.states[:n, 3]).max(),
        )
        worst["event t"] = max(worst["event t"], dt)
        worst["x, y"] = max(worst["x, y"], pos)
        worst["dx, dy"] = max(worst["dx, dy"], vel)
    show("event times, max |ours - reference|", f"{worst['event t']:.2g} s", "README Numerics")
    show("positions x, y, max |ours - reference|", f"{worst['x, y']:.2g} m", "README Numerics")
    show("speeds dx, dy, max |ours - reference|", f"{worst['dx, dy']:.2g} m/s", "README Numerics")
    long = simulate(WalkerParams(), 100.0)
    ref = reference_simulate(68.0, 10_000.0, 810.0, 100.0, 1e-3)
    dt = np.abs(np.array([e.t for e in long.events]) - [e[0] for e in ref.events]).max()
    show("event times over 100 s (assignment), max error", f"{dt:.2g} s", "tests/test_physics.py")
    print()


def assignment() -> None:
    print("The assignment's run (68 deg, 10 kN/m, 100 s at 1 ms)")
    for energy in (810.0, 809.856):
        p = WalkerParams(energy=energy)
        traj = simulate(p, 100.0, 1e-3)
        m = traj.metrics
        tag = f"E = {energy:g} J"
        show(
            f"{tag}: energy drift max |E(t) - E(0)|",
            f"{m.energy_drift:.2g} J",
            "README Numerics, report tables",
        )
        show(f"{tag}: max forward speed", f"{m.max_speed:.6g} m/s", "README report tables")
        show(f"{tag}: average forward speed", f"{m.mean_speed:.6g} m/s", "README report tables")
        show(
            f"{tag}: step period (mean, touchdown to touchdown)",
            f"{m.mean_step_duration:.6g} s",
            "README report tables",
        )
        show(
            f"{tag}: stride period (mean, same leg, touchdown to touchdown)",
            f"{stride(traj):.6g} s",
            "README report tables",
        )
    print()


def gaits() -> None:
    p = WalkerParams()
    print("Periodic gaits at the assignment's parameters (find_gaits)")
    gs = find_gaits(p)
    print(
        "  | # | stable | symmetric | y (m) | dy (m/s) | dx (m/s) | step (s) | length (m) | "
        "speed (m/s) | double support | peak force (bw) | multipliers | spectral radius |"
    )
    for i, g in enumerate(gs):
        e = g.eigenvalues[0]
        if abs(e.imag) > 1e-12:
            mult = f"{e.real:.6f} +- {abs(e.imag):.6f}i"
        else:
            mult = f"{g.eigenvalues[0].real:.6f}, {g.eigenvalues[1].real:.6f}"
        dy = "0" if g.symmetric else f"{g.dy:+.6f}"
        print(
            f"  | {i} | {'yes' if g.stable else 'no'} | {'yes' if g.symmetric else 'no'} | "
            f"{g.y:.6f} | {dy} | {g.dx:.6f} | {g.step_duration:.4f} | {g.step_length:.4f} | "
            f"{g.mean_speed:.4f} | {g.double_support_fraction:.3f} | "
            f"{g.peak_vertical_force:.3f} | {mult} | {g.spectral_radius:.6f} |"
        )
    stable = gs[0]
    show(
        "stable gait's step / stride (2 steps)",
        f"{stable.step_duration:.6g} / {2 * stable.step_duration:.6g} s",
        "README report tables",
    )
    conv = gait_of(simulate(p, 100.0), gs)
    show(
        "the assignment's start converges to gait",
        f"{conv.gait_index} after {conv.converged_after_steps} steps",
        "README gaits, report",
    )
    basin = basin_of_attraction(p, stable)  # 41 x 41, +-0.02 m, +-0.2 m/s, 100 steps
    show(
        "basin of the stable gait (41 x 41 starts)",
        f"{100 * basin.fraction:.1f} %",
        "README Periodic gaits",
    )
    print()


def timing(repeat: int) -> None:
    p = WalkerParams()
    print(f"Timing ({load()} before)")
    simulate(p, 100.0, 1e-3)  # compile or load the cache
    ours = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(p, 100.0, 1e-3)
        ours.append(time.perf_counter() - t0)
    scipy = []
    for _ in range(3):
        t0 = time.perf_counter()
        reference_simulate(68.0, 10_000.0, 810.0, 100.0, 1e-3, rtol=1e-10, atol=1e-10)
        scipy.append(time.perf_counter() - t0)
    med, med_scipy = statistics.median(ours), statistics.median(scipy)
    show(
        f"simulate 100 s at 1 kHz, median / min of {repeat}",
        f"{med * 1e3:.2f} / {min(ours) * 1e3:.2f} ms",
        "README Benchmarks, BENCHMARKS.md",
    )
    show(
        "SciPy solve_ivp DOP853 (1e-10, events), median of 3",
        f"{med_scipy * 1e3:.0f} ms",
        "BENCHMARKS.md",
    )
    show("ratio (medians)", f"{med_scipy / med:.0f}x", "README Benchmarks, BENCHMARKS.md")
    print(f"  ({load()} after)")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    physics()
    assignment()
    gaits()
    if not args.no_timing:
        timing(args.repeat)


if __name__ == "__main__":
    main()
