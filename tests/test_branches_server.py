"""`walker branches` and POST /api/branches: the diagram of the branches at 20 kN/m, 816 J (the
stable gait between two folds), bounds and errors naming the field."""

import json

import httpx
import pytest
from asgi_lifespan import LifespanManager

from server.app import create_app
from server.cli import main
from server.figures import branch_diagram_figure
from walker_core import GaitBranch, WalkerParams
from walker_core.continuation import branches_along

pytestmark = pytest.mark.anyio
K20 = {"touchdown_angle": 77.0, "stiffness": 20000.0, "energy": 816.0}


@pytest.fixture(scope="module")
def anyio_backend():
    return "asyncio"


def test_cli_branches_writes_the_two_folds(tmp_path, capsys):
    out = tmp_path / "b.json"
    code = main(["branches", "--touchdown-angle", "75:79", "--stiffness", "20000", "--energy",
                 "816", "--no-period-two", "--out", str(out)])  # fmt: skip
    assert code == 0
    branches = json.loads(out.read_text())
    folds = [b["parameter_value"] for br in branches for b in br["bifurcations"]
             if b["kind"] == "fold"]  # fmt: skip
    assert any(abs(v - 76.065663) < 1e-4 for v in folds)
    assert any(abs(v - 77.219191) < 1e-4 for v in folds)
    assert "stable 76.065663-77.219191" in capsys.readouterr().out
    html = tmp_path / "b.html"
    assert main(["branches", "--touchdown-angle", "75:79", "--stiffness", "20000", "--energy",
                 "816", "--no-period-two", "--out", str(html)]) == 0  # fmt: skip
    assert html.stat().st_size > 1_000_000  # plotly.js inlined


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--touchdown-angle", "60:80", "--stiffness", "1:2"], "exactly one"),
        (["--touchdown-angle", "80:60"], "LO < HI"),
        (["--touchdown-angle", "60:95"], "touchdown_angle"),
        (["--touchdown-angle", "60:80", "--energy", "x"], "--energy"),
    ],
)
def test_cli_branches_bad_input(tmp_path, capsys, argv, message):
    assert main(["branches", *argv, "--out", str(tmp_path / "b.json")]) == 2
    assert message in capsys.readouterr().err


def test_figure_marks_stability_and_bifurcations():
    branches = branches_along(WalkerParams(**K20), "touchdown_angle", (75.0, 79.0),
                              period_two=False)  # fmt: skip
    assert all(isinstance(b, GaitBranch) for b in branches)
    fig = branch_diagram_figure(branches, "y", marker=77.0)
    dashes = {t["line"]["dash"] for t in fig["data"] if t["mode"] == "lines"}
    assert dashes == {"solid", "dash"}
    labels = [t["text"][0] for t in fig["data"] if t["mode"] == "markers+text"]
    assert labels.count("F") == 2
    assert fig["layout"]["shapes"][0]["x0"] == 77.0


async def test_rest_branches_and_bounds():
    app = create_app()
    async with LifespanManager(app, startup_timeout=600, shutdown_timeout=600):
        transport = httpx.ASGITransport(app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t", timeout=300) as c:
            body = {**K20, "parameter": "touchdown_angle", "low": 75.0, "high": 79.0}
            r = await c.post("/api/branches", json=body)
            assert r.status_code == 200
            kinds = [b["kind"] for br in r.json()["branches"] for b in br["bifurcations"]]
            assert kinds.count("fold") == 2
            r = await c.post("/api/branches", json={**body, "low": 40.0, "high": 80.0})
            assert r.status_code == 422 and "at most 30 deg" in r.json()["detail"]
            r = await c.post("/api/branches", json={**body, "parameter": "mass"})
            assert r.status_code == 422 and "parameter" in r.json()["detail"]
            r = await c.post("/api/branches", json={**body, "low": 80.0, "high": 75.0})
            assert r.status_code == 422 and "low" in r.json()["detail"]
