"""`walker simulate`: metrics table, output files, one-line errors with exit status 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from server.cli import main
from walker_core import Push, WalkerParams, simulate


def test_simulate_prints_metrics_and_writes_json(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["simulate", "--duration", "5", "--sample-dt", "0.01", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mean_speed" in text and "completed" in text
    data = json.loads(out.read_text())
    assert len(data["t"]) == 501


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--touchdown-angle", "95"], "touchdown_angle"),
        (["--stiffness", "abc"], "--stiffness"),
        (["--energy", "500"], "energy"),
        (["--duration", "-1"], "duration"),
        (["--out", "x.txt"], "--out"),
        (["--push", "3:0.1"], "--push: write T:DX:DY"),
        (["--push", "3:20:0"], "push.dx = 20 m/s is out of range: need -10 <= push.dx <= 10"),
        (["--push=-1:0:0"], "push.time = -1 s is out of range"),
        (["--push"] + ["1:0:0", "--push"] * 20 + ["1:0:0"], "at most 20 pushes"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, needle, capsys):
    with pytest.raises(SystemExit) as ex:
        code = main(["simulate", *args])
        raise SystemExit(code)
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err


WALKER = Path(sys.executable).with_name("walker")  # the installed console script


def test_installed_walker_entry_point_runs(tmp_path):
    """The `walker` script pip installed (pyproject's [project.scripts]), not `python -m`."""
    assert WALKER.exists(), f"no installed walker script at {WALKER}"
    out = tmp_path / "run.csv"
    proc = subprocess.run(
        [str(WALKER), "simulate", "--duration", "1", "--sample-dt", "0.01", "--out", str(out)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    traj = simulate(WalkerParams(), duration=1.0, sample_dt=0.01)
    rows = dict(line.split()[:2] for line in proc.stdout.splitlines()[2:] if len(line.split()) > 1)
    assert rows["status"] == "completed" and rows["steps"] == str(traj.metrics.steps)
    assert float(rows["mean_speed"]) == pytest.approx(traj.metrics.mean_speed, rel=1e-5)
    assert out.read_text() == traj.to_csv()
    bad = subprocess.run([str(WALKER), "simulate", "--energy", "500"], capture_output=True,
                         text=True, timeout=300, check=False)  # fmt: skip
    assert bad.returncode == 2
    assert "energy" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    help_ = subprocess.run([str(WALKER), "--help"], capture_output=True, text=True, timeout=300,
                           check=False)  # fmt: skip
    assert help_.returncode == 0
    for command in ("simulate", "gaits", "map", "report", "serve"):
        assert command in help_.stdout


def test_pushes_act_as_in_simulate(tmp_path, capsys):
    """`--push T:DX:DY` (repeatable) is simulate's `pushes`: the samples written are the library's
    run with the same pushes, and the table says when each acted and the energy it added."""
    out = tmp_path / "pushed.json"
    assert main(["simulate", "--duration", "6", "--push", "2:0.05:-0.02", "--push", "5.99:0.01:0",
                 "--out", str(out)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    want = simulate(WalkerParams(), duration=6.0,
                    pushes=[Push(2.0, 0.05, -0.02), Push(5.99, 0.01, 0.0)])  # fmt: skip
    first, second = want.pushes
    assert first.applied and not second.applied
    line = next(row for row in text.splitlines() if row.startswith("push 1"))
    assert f"t = {first.t:.4g} s" in line and f"-> {first.energy_after:.6g} J" in line
    assert "push 2" in text and "not applied" in text
    data = json.loads(out.read_text())
    assert data["y"] == want.y.tolist()
