"""Stability maps: cell-by-cell agreement with find_gaits, reproducibility, executors (process
pool, threads, dask LocalCluster), progress, cancellation, exports, validation, CLI."""

import json
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from server.cli import main
from walker_core import (
    CLASSIFICATIONS,
    MapCancelled,
    StabilityMap,
    WalkerParams,
    find_gaits,
    stability_map,
    stability_map_energy,
)

ANGLES = [64.0, 68.0, 72.0]
STIFFNESSES = [8000.0, 14000.0]


@pytest.fixture(scope="module")
def small_map():
    return stability_map(816.0, ANGLES, STIFFNESSES, workers=2)


def test_map_shape_and_axes(small_map):
    m = small_map
    assert isinstance(m, StabilityMap)
    assert m.x_name == "touchdown_angle" and m.y_name == "stiffness"
    assert m.fixed_name == "energy" and m.fixed_value == 816.0
    for name in ("spectral_radius", "n_gaits", "n_stable", "stable_speed",
                 "stable_step_duration", "classification"):  # fmt: skip
        assert getattr(m, name).shape == (2, 3)
    assert m.classification.dtype == np.int8
    assert not m.spectral_radius.flags.writeable


def test_each_cell_matches_find_gaits(small_map):
    m = small_map
    for i, k in enumerate(STIFFNESSES):
        for j, a in enumerate(ANGLES):
            p = WalkerParams(touchdown_angle=a, stiffness=k, energy=816.0)
            gaits = find_gaits(p, kind="walking")
            assert m.n_gaits[i, j] == len(gaits)
            stable = [g for g in gaits if g.stable]
            assert m.n_stable[i, j] == len(stable)
            if gaits:
                assert m.spectral_radius[i, j] == gaits[0].spectral_radius
            else:
                assert np.isnan(m.spectral_radius[i, j])
            cls = CLASSIFICATIONS[m.classification[i, j]]
            if stable:
                assert cls == "stable_walking"
                assert m.stable_speed[i, j] == stable[0].mean_speed
                assert m.stable_step_duration[i, j] == stable[0].step_duration
            else:
                assert np.isnan(m.stable_speed[i, j])
                assert cls == ("unstable_walking" if gaits else cls)
                assert cls != "stable_walking"
    assert (m.classification == CLASSIFICATIONS.index("stable_walking")).any()


def test_map_is_reproducible_with_another_executor(small_map):
    with ThreadPoolExecutor(2) as pool:
        again = stability_map(816.0, ANGLES, STIFFNESSES, executor=pool)
    for name in ("n_gaits", "n_stable", "classification"):
        assert np.array_equal(getattr(again, name), getattr(small_map, name))
    for name in ("spectral_radius", "stable_speed", "stable_step_duration"):
        assert np.array_equal(getattr(again, name), getattr(small_map, name), equal_nan=True)


def test_progress_and_cancellation():
    calls = []
    with ThreadPoolExecutor(1) as pool:
        m = stability_map(816.0, np.linspace(60, 80, 6), [9000.0, 12000.0, 20000.0],
                          executor=pool, progress=lambda d, t: calls.append((d, t)))  # fmt: skip
    assert calls[0] == (0, 18) and calls[-1] == (18, 18)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert m.shape == (3, 6)

    cancel = threading.Event()
    seen = []

    def progress(done, total):
        seen.append(done)
        if done > 0:
            cancel.set()

    with ThreadPoolExecutor(1) as pool, pytest.raises(MapCancelled):
        stability_map(816.0, np.linspace(60, 80, 40), np.linspace(5000, 30000, 5),
                      executor=pool, progress=progress, cancel=cancel)  # fmt: skip
    assert seen[-1] < 200  # stopped well before the 200 cells

    cancel = threading.Event()
    cancel.set()
    with pytest.raises(MapCancelled):
        stability_map(816.0, ANGLES, STIFFNESSES, workers=1, cancel=cancel)


def test_energy_map_axes():
    with ThreadPoolExecutor(2) as pool:
        m = stability_map_energy(10000.0, [66.0, 68.0], [805.0, 810.0, 815.0], executor=pool)
    assert m.x_name == "touchdown_angle" and m.y_name == "energy"
    assert m.fixed_name == "stiffness" and m.fixed_value == 10000.0
    assert m.shape == (3, 2)
    # the assignment's cell (68 deg, 810 J) has the stable asymmetric gait
    assert m.n_stable[1, 1] >= 1 and abs(m.spectral_radius[1, 1] - 0.894897) < 1e-5


def test_dask_local_cluster(small_map):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,  # fmt: skip
        distributed.Client(cluster) as client,
    ):
        calls = []
        m = stability_map(816.0, ANGLES, STIFFNESSES, executor=client,
                          progress=lambda d, t: calls.append(d))  # fmt: skip
    assert calls[-1] == 6
    assert np.array_equal(m.spectral_radius, small_map.spectral_radius, equal_nan=True)
    assert np.array_equal(m.classification, small_map.classification)


def test_exports(small_map, tmp_path):
    m = small_map
    d = json.loads(m.to_json())
    assert d["x_values"] == ANGLES and d["y_values"] == STIFFNESSES
    assert d["classifications"] == list(CLASSIFICATIONS)
    assert len(d["spectral_radius"]) == 2 and len(d["spectral_radius"][0]) == 3
    flat = [v for row in d["spectral_radius"] for v in row]
    assert all(v is None or isinstance(v, float) for v in flat)
    assert (None in flat) == bool(np.isnan(m.spectral_radius).any())
    csv = m.to_csv().splitlines()
    assert csv[0].startswith("touchdown_angle,stiffness,energy,spectral_radius")
    assert len(csv) == 1 + 6
    for ext in ("json", "csv", "npz"):
        m.save(tmp_path / f"map.{ext}")
    z = np.load(tmp_path / "map.npz")
    assert np.array_equal(z["spectral_radius"], m.spectral_radius, equal_nan=True)
    assert json.loads(str(z["meta"]))["fixed_value"] == 816.0
    with pytest.raises(ValueError, match="extension"):
        m.save(tmp_path / "map.txt")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ((816.0, [95.0], [10000.0]), "touchdown_angles\\[0\\]"),
        ((816.0, [68.0], [-1.0]), "stiffnesses\\[0\\]"),
        ((816.0, [], [10000.0]), "touchdown_angles"),
        ((float("nan"), [68.0], [10000.0]), "energy"),
        ((816.0, [[68.0]], [10000.0]), "1-D"),
    ],
)
def test_invalid_grids_raise_value_error(args, needle):
    with pytest.raises(ValueError, match=needle):
        stability_map(*args, workers=1)


def test_invalid_keywords():
    with pytest.raises(ValueError, match="workers"):
        stability_map(816.0, [68.0], [1e4], workers=0)
    with pytest.raises(ValueError, match="progress"):
        stability_map(816.0, [68.0], [1e4], progress=3)
    with pytest.raises(ValueError, match="cancel"):
        stability_map(816.0, [68.0], [1e4], cancel=True)


@pytest.mark.parametrize("ext", ["html", "png", "csv"])
def test_cli_map_writes_outputs(ext, tmp_path, capsys):
    out = tmp_path / f"map.{ext}"
    code = main(["map", "--energy", "816", "--angles", "66:70:3", "--stiffnesses", "9000,12000",
                 "--workers", "1", "--out", str(out)])  # fmt: skip
    assert code == 0
    captured = capsys.readouterr()
    assert "2 x 3 cells" in captured.out
    assert "100.0%" in captured.err  # the progress bar
    data = out.read_bytes()
    if ext == "html":
        text = data.decode()
        assert "<html" in text and len(text) > 1_000_000  # plotly.js inlined
        assert 'src="http' not in text  # nothing fetched from the network
        assert "heatmap" in text
    elif ext == "png":
        assert data[:4] == b"\x89PNG"
    else:
        assert len(data.decode().splitlines()) == 7


def test_cli_energy_map(tmp_path, capsys):
    out = tmp_path / "map.json"
    code = main(["map", "--fixed-stiffness", "10000", "--angles", "68", "--energies",
                 "805:815:2", "--workers", "1", "--quiet", "--out", str(out)])  # fmt: skip
    assert code == 0
    d = json.loads(out.read_text())
    assert d["y_name"] == "energy" and d["fixed_value"] == 10000.0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--angles", "60:80"], "--angles"),
        (["--angles", "95"], "touchdown_angles"),
        (["--out", "map.txt"], "--out"),
        (["--stiffnesses", "1e4", "--energies", "810"], "--energies"),
    ],
)
def test_cli_map_bad_arguments(args, needle, capsys, tmp_path):
    argv = ["map", "--workers", "1", "--quiet", *args]
    if "--out" not in args:
        argv += ["--out", str(tmp_path / "m.json")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_cli_map_ctrl_c_cancels_cleanly(tmp_path):
    """SIGINT during `walker map`: the pool is cancelled, one line on stderr, exit 130."""
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / "never.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "map", "--energy", "816", "--angles", "60:80:60",
         "--stiffnesses", "5000:30000:60", "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    seen = b""
    while seen.count(b"cells") < 3:  # the progress bar is moving
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, seen
        seen += chunk
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    text = (seen + err).decode()
    assert proc.returncode == 130
    assert "walker map: cancelled" in text and "Traceback" not in text
    assert not out.exists()
