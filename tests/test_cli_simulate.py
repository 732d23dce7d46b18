"""`walker simulate`: metrics table, output files, one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest

from server.cli import main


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


def test_console_script_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "server.cli", "simulate", "--duration", "1"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "steps" in proc.stdout
