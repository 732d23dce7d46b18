"""CSV, JSON and npz exporters of Trajectory."""

import csv
import io
import json
import math

import numpy as np
import pytest

from walker_core import StartState, WalkerParams, simulate
from walker_core.trajectory import PHASE_NAMES


@pytest.fixture(scope="module")
def traj():
    return simulate(WalkerParams(), duration=2.0, sample_dt=0.01)


def _columns_from_dict(data: dict) -> dict[str, np.ndarray]:
    """The per-sample columns of a to_dict() / JSON layout, by CSV column name."""
    cols = {k: np.array(data[k], dtype=float) for k in ("t", "x", "y", "dx", "dy")}
    cols["phase"] = np.array([PHASE_NAMES.index(v) for v in data["phase"]], dtype=float)
    for leg in data["legs"]:
        for name in ("foot_x", "in_contact", "length", "force", "force_x", "force_y"):
            values = [np.nan if v is None else v for v in leg[name]]
            cols[f"leg{leg['leg']}_{name}"] = np.array(values, dtype=float)
    for name, values in data["energy"].items():
        cols[f"energy_{name}"] = np.array(values, dtype=float)
    return cols


def _expected_columns(traj) -> dict[str, np.ndarray]:
    return {k: np.asarray(v, dtype=float) for k, v in traj.columns().items()}


def test_columns_are_the_trajectory_arrays(traj):
    cols = traj.columns()
    assert list(cols)[:6] == ["t", "x", "y", "dx", "dy", "phase"]
    assert len(cols) == 6 + 2 * 6 + 4
    for leg in traj.legs:
        for name in ("foot_x", "in_contact", "length", "force", "force_x", "force_y"):
            assert cols[f"leg{leg.leg}_{name}"] is getattr(leg, name)
    assert cols["energy_total"] is traj.energy.total and cols["y"] is traj.y


def test_json_round_trip(traj, tmp_path):
    text = traj.to_json(tmp_path / "run.json")
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert (tmp_path / "run.json").read_text() == text
    got, want = _columns_from_dict(data), _expected_columns(traj)
    assert got.keys() == want.keys()
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)  # exact: repr floats
    assert data["status"] == traj.status == "completed" and data["gait"] == traj.gait
    assert data["duration"] == traj.duration and data["sample_dt"] == traj.sample_dt
    assert WalkerParams(**data["params"]) == traj.params
    assert StartState(**data["start"]) == traj.start
    assert data["events"] == [
        {"t": e.t, "kind": e.kind, "leg": e.leg, "foot_x": e.foot_x} for e in traj.events
    ]
    assert data["legs"][1]["foot_x"][0] is None  # leg 2 swings at the start: null, not NaN
    assert data["phase"][0] == "single_support"
    assert data["metrics"] == traj.metrics.to_dict()
    assert data["metrics"]["steps"] == len([e for e in traj.events if e.kind == "touchdown"])


def test_csv_round_trip(traj, tmp_path):
    text = traj.to_csv(tmp_path / "run.csv")
    assert (tmp_path / "run.csv").read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    want = _expected_columns(traj)
    assert len(rows) == len(traj.t) and list(rows[0]) == list(want)
    for name, values in want.items():
        got = np.array([float(r[name]) if r[name] != "" else np.nan for r in rows])
        assert np.array_equal(np.isnan(got), np.isnan(values)), name
        ok = ~np.isnan(values)
        np.testing.assert_allclose(got[ok], values[ok], rtol=1e-11, atol=1e-300, err_msg=name)
    assert rows[0]["leg2_foot_x"] == ""


def test_npz_round_trip(traj, tmp_path):
    traj.to_npz(tmp_path / "run.npz")
    want = traj.columns()
    with np.load(tmp_path / "run.npz") as z:
        for name, values in want.items():
            np.testing.assert_array_equal(z[name], values, err_msg=name)
            assert z[name].dtype == values.dtype, name
        np.testing.assert_array_equal(z["event_t"], [e.t for e in traj.events])
        assert z["event_kind"].tolist() == [e.kind for e in traj.events]
        assert z["event_leg"].tolist() == [e.leg for e in traj.events]
        np.testing.assert_array_equal(z["event_foot_x"], [e.foot_x for e in traj.events])
        meta = json.loads(str(z["meta"]))
    assert meta["status"] == "completed" and meta["gait"] == "walking"
    assert meta["metrics"] == traj.metrics.to_dict()
    assert WalkerParams(**meta["params"]) == traj.params
    assert math.isclose(meta["params"]["energy"], 810.0)


def test_save_by_extension(traj, tmp_path):
    traj.save(tmp_path / "a.csv")
    traj.save(tmp_path / "a.json")
    traj.save(tmp_path / "a.npz")
    assert (tmp_path / "a.csv").read_text() == traj.to_csv()
    assert (tmp_path / "a.json").read_text() == traj.to_json()
    traj.to_npz(tmp_path / "b.npz")
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        assert a.files == b.files
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name])
    with pytest.raises(ValueError, match="extension"):
        traj.save(tmp_path / "a.txt")


def test_arrays_are_read_only(traj):
    with pytest.raises(ValueError):
        traj.x[0] = 1.0
    with pytest.raises(ValueError):
        traj.legs[0].force[0] = 1.0
