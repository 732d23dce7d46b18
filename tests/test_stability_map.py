"""Stability maps: cell-by-cell agreement with find_gaits, reproducibility, executors (process
pool, threads, dask LocalCluster), progress, cancellation, exports, validation, CLI."""

import csv
import io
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

from .reference_step import (
    scipy_attractor,
    scipy_brute_force_gaits,
    scipy_gait,
)

# at 816 J these 3 x 3 cells hold every class: (k, alpha) = (5000, 60) unstable_walking,
# (5000, 68) no_walking, (5000, 80) running, (10000, 68) stable_walking, (30000, 60) running, ...
ANGLES = [60.0, 68.0, 80.0]
STIFFNESSES = [5000.0, 10000.0, 30000.0]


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
        assert getattr(m, name).shape == (3, 3)
    assert m.classification.dtype == np.int8
    assert not m.spectral_radius.flags.writeable


def _check_kind(m, i, j, gaits, prefix):
    names = {
        "": ("spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration"),
        "running": ("running_spectral_radius", "n_running", "n_stable_running", "running_speed",
                    "running_step_duration"),
    }[prefix]  # fmt: skip
    radius, n, n_stable, speed, duration = (getattr(m, name)[i, j] for name in names)
    assert n == len(gaits)
    stable = [g for g in gaits if g.stable]
    assert n_stable == len(stable)
    if gaits:
        assert radius == gaits[0].spectral_radius
    else:
        assert np.isnan(radius)
    if stable:
        assert speed == stable[0].mean_speed and duration == stable[0].step_duration
    else:
        assert np.isnan(speed) and np.isnan(duration)
    return bool(stable)


def test_each_cell_matches_find_gaits(small_map):
    m = small_map
    assert m.gaits == "both"
    for i, k in enumerate(STIFFNESSES):
        for j, a in enumerate(ANGLES):
            gaits = find_gaits(WalkerParams(touchdown_angle=a, stiffness=k, energy=816.0))
            walking = [g for g in gaits if g.kind == "walking"]
            running = [g for g in gaits if g.kind == "running"]
            stable_w = _check_kind(m, i, j, walking, "")
            stable_r = _check_kind(m, i, j, running, "running")
            cls = CLASSIFICATIONS[m.classification[i, j]]
            expected = {
                (True, True): "both_stable", (True, False): "stable_walking",
                (False, True): "stable_running",
                (False, False): "only_unstable" if gaits else "none",
            }[(stable_w, stable_r)]  # fmt: skip
            assert cls == expected
    assert (m.classification == CLASSIFICATIONS.index("stable_walking")).any()


def test_cells_without_walking_gaits_agree_with_the_independent_scipy_map(small_map):
    """A cell where the search finds no walking gait has none on the scipy step map either (a
    brute-force Newton from a grid of VLO states, tests/reference_step.py); its class then comes
    from the running gaits alone ("none" when there are none)."""
    m = small_map
    seen = set()
    for i, k in enumerate(STIFFNESSES):
        for j, a in enumerate(ANGLES):
            if m.n_gaits[i, j]:
                continue
            p = WalkerParams(touchdown_angle=a, stiffness=k, energy=816.0)
            assert scipy_brute_force_gaits(p.as_array(), p.energy) == [], (a, k)
            n_run, n_stable_run = m.n_running[i, j], m.n_stable_running[i, j]
            expected = "stable_running" if n_stable_run else ("only_unstable" if n_run else "none")
            cls = CLASSIFICATIONS[m.classification[i, j]]
            assert cls == expected, (a, k)
            seen.add(cls)
    assert "none" in seen


def test_the_classic_running_case_on_a_map():
    """Over (alpha, E) at k = 20 kN/m: the classic running case (68 deg, 1784.8 J) is stable
    running, the assignment's energy at 68 deg is stable walking; one kind only when asked."""
    with ThreadPoolExecutor(2) as pool:
        m = stability_map_energy(20000.0, [68.0], [810.0, 1784.8], executor=pool)
        walk = stability_map_energy(20000.0, [68.0], [810.0, 1784.8], executor=pool,
                                    gaits="walking")  # fmt: skip
        run = stability_map_energy(20000.0, [68.0], [810.0, 1784.8], executor=pool,
                                   gaits="running")  # fmt: skip
    assert CLASSIFICATIONS[m.classification[1, 0]] == "stable_running"
    assert m.running_speed[1, 0] == pytest.approx(5.0593, abs=1e-4)
    assert m.running_spectral_radius[1, 0] == pytest.approx(0.161308, abs=1e-6)
    assert walk.gaits == "walking" and run.gaits == "running"
    assert np.all(walk.n_running == 0) and np.all(np.isnan(walk.running_spectral_radius))
    assert np.all(run.n_gaits == 0) and np.all(np.isnan(run.spectral_radius))
    assert np.array_equal(walk.spectral_radius, m.spectral_radius, equal_nan=True)
    assert np.array_equal(run.running_spectral_radius, m.running_spectral_radius, equal_nan=True)
    assert CLASSIFICATIONS[run.classification[1, 0]] == "stable_running"
    with pytest.raises(ValueError, match="gaits = 'hopping' is not known"):
        stability_map_energy(20000.0, [68.0], [810.0], gaits="hopping")


def test_map_is_reproducible_with_another_executor(small_map):
    with ThreadPoolExecutor(2) as pool:
        again = stability_map(816.0, ANGLES, STIFFNESSES, executor=pool)
    for name in ("n_gaits", "n_stable", "n_running", "n_stable_running", "classification"):
        assert np.array_equal(getattr(again, name), getattr(small_map, name))
    for name in ("spectral_radius", "stable_speed", "stable_step_duration",
                 "running_spectral_radius", "running_speed", "running_step_duration"):  # fmt: skip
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
    # the assignment's cell (68 deg, 810 J) has the stable asymmetric gait: where the independent
    # scipy map settles from the assignment's start, with its multipliers
    p = WalkerParams()
    y, dy = scipy_attractor(p.as_array(), p.energy, 0.97, 0.0)
    ref = scipy_gait(p.as_array(), p.energy, y, dy)
    assert m.n_stable[1, 1] >= 1 and abs(m.spectral_radius[1, 1] - ref["spectral_radius"]) < 1e-6
    assert abs(m.stable_step_duration[1, 1] - ref["step_duration"]) < 1e-8
    assert abs(m.stable_speed[1, 1] - ref["step_length"] / ref["step_duration"]) < 1e-8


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
    assert calls[-1] == 9
    assert np.array_equal(m.spectral_radius, small_map.spectral_radius, equal_nan=True)
    assert np.array_equal(m.classification, small_map.classification)


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)


def test_exports_round_trip(small_map, tmp_path):
    """Every array comes back from JSON, CSV and npz with its values (NaN <-> null / empty)."""
    m = small_map
    names = ("spectral_radius", "n_gaits", "n_stable", "stable_speed", "stable_step_duration",
             "classification")  # fmt: skip
    d = json.loads(m.to_json())
    assert d["x_values"] == ANGLES and d["y_values"] == STIFFNESSES
    assert d["classifications"] == list(CLASSIFICATIONS)
    assert (d["x_name"], d["y_name"], d["fixed_name"], d["fixed_value"]) == (
        "touchdown_angle", "stiffness", "energy", 816.0)  # fmt: skip
    for name in names:
        back = [[np.nan if v is None else v for v in row] for row in d[name]]
        assert _same(back, getattr(m, name)), name
    flat = [v for row in d["spectral_radius"] for v in row]
    assert all(v is None or isinstance(v, float) for v in flat)
    assert None in flat  # the no_walking and running cells

    rows = list(csv.DictReader(io.StringIO(m.to_csv())))
    assert len(rows) == 9
    assert list(rows[0])[:4] == ["touchdown_angle", "stiffness", "energy", "spectral_radius"]
    for r in rows:
        i, j = STIFFNESSES.index(float(r["stiffness"])), ANGLES.index(float(r["touchdown_angle"]))
        assert float(r["energy"]) == 816.0
        for name in names:
            value = float(r[name]) if r[name] else np.nan
            assert _same(value, getattr(m, name)[i, j]) or abs(
                value - getattr(m, name)[i, j]
            ) <= 1e-11 * abs(value), (name, r)
        assert r["classification_name"] == CLASSIFICATIONS[m.classification[i, j]]

    for ext in ("json", "csv", "npz"):
        m.save(tmp_path / f"map.{ext}")
    assert (tmp_path / "map.json").read_text() == m.to_json()
    assert (tmp_path / "map.csv").read_text() == m.to_csv()
    with np.load(tmp_path / "map.npz") as z:
        for name in names:
            assert _same(z[name], getattr(m, name)), name
            assert z[name].dtype == getattr(m, name).dtype
        assert _same(z["x_values"], ANGLES) and _same(z["y_values"], STIFFNESSES)
        meta = json.loads(str(z["meta"]))
    assert meta["fixed_value"] == 816.0 and meta["classifications"] == list(CLASSIFICATIONS)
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
