"""CSV, JSON and npz exporters of Trajectory."""

import csv
import io
import json
import math

import numpy as np
import pytest

from walker_core import WalkerParams, simulate


@pytest.fixture(scope="module")
def traj():
    return simulate(WalkerParams(), duration=2.0, sample_dt=0.01)


def test_json_is_strict_and_complete(traj, tmp_path):
    text = traj.to_json(tmp_path / "run.json")
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert (tmp_path / "run.json").read_text() == text
    n = len(traj.t)
    for key in ("t", "x", "y", "dx", "dy", "phase"):
        assert len(data[key]) == n
    assert data["status"] == "completed" and data["gait"] == "walking"
    assert [leg["leg"] for leg in data["legs"]] == [1, 2]
    foot2 = data["legs"][1]["foot_x"]
    assert foot2[0] is None  # leg 2 swings at the start: null, not NaN
    assert any(v is not None for v in foot2)
    assert data["phase"][0] == "single_support"
    assert data["events"][0]["kind"] == "touchdown" and data["events"][0]["leg"] == 2
    assert data["metrics"]["steps"] == traj.metrics.steps
    assert data["energy"]["total"][5] == pytest.approx(traj.energy.total[5])


def test_csv_round_trip(traj, tmp_path):
    traj.to_csv(tmp_path / "run.csv")
    rows = list(csv.DictReader(io.StringIO((tmp_path / "run.csv").read_text())))
    assert len(rows) == len(traj.t)
    assert float(rows[10]["x"]) == pytest.approx(traj.x[10], rel=1e-11)
    assert rows[0]["leg2_foot_x"] == ""
    assert float(rows[-1]["energy_total"]) == pytest.approx(810.0, abs=1e-6)


def test_npz_round_trip(traj, tmp_path):
    traj.to_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:
        np.testing.assert_array_equal(z["y"], traj.y)
        np.testing.assert_array_equal(z["leg1_force_y"], traj.legs[0].force_y)
        assert z["event_t"].size == len(traj.events)
        meta = json.loads(str(z["meta"]))
    assert meta["status"] == "completed"
    assert math.isclose(meta["params"]["energy"], 810.0)


def test_save_by_extension(traj, tmp_path):
    for ext in ("csv", "json", "npz"):
        traj.save(tmp_path / f"a.{ext}")
        assert (tmp_path / f"a.{ext}").stat().st_size > 0
    with pytest.raises(ValueError, match="extension"):
        traj.save(tmp_path / "a.txt")


def test_arrays_are_read_only(traj):
    with pytest.raises(ValueError):
        traj.x[0] = 1.0
    with pytest.raises(ValueError):
        traj.legs[0].force[0] = 1.0
