"""`walker report`: one self-contained HTML file whose figures have data and whose numbers are
exactly those of `simulate`, `find_gaits` and `gait_of` for the same parameters."""

from __future__ import annotations

import base64
import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import walker_core
from server.cli import main
from server.report import png as report_mod
from walker_core import WalkerParams, simulate

FIGURES = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9")


class _ReportParser(HTMLParser):
    """Collects what the tests look at: scripts, figure divs, table cells, links."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.json_blocks: dict[str, str] = {}
        self.inline_scripts: list[str] = []
        self.external: list[str] = []
        self.figure_divs: list[str] = []
        self.cells: list[str] = []
        self.title = ""
        self._script: dict | None = None
        self._cell: list[str] | None = None
        self._in_title = False
        self.stack: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag not in ("meta", "br", "link", "img", "input"):
            self.stack.append(tag)
        for key in ("src", "href"):
            if a.get(key):
                self.external.append(a[key])
        if tag == "script":
            self._script = {"attrs": a, "text": []}
        elif tag == "div" and "plotly" in (a.get("class") or "").split():
            self.figure_divs.append(a["data-figure"])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "title":
            self._in_title = True

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}> after {self.stack[-3:]}"
        self.stack.pop()
        if tag == "script" and self._script is not None:
            text = "".join(self._script["text"])
            if self._script["attrs"].get("type") == "application/json":
                self.json_blocks[self._script["attrs"]["id"]] = text
            else:
                self.inline_scripts.append(text)
            self._script = None
        elif tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "title":
            self._in_title = False

    def handle_data(self, data):
        if self._script is not None:
            self._script["text"].append(data)
        if self._cell is not None:
            self._cell.append(data)
        if self._in_title:
            self.title += data


def _parse(path: Path) -> _ReportParser:
    parser = _ReportParser()
    parser.feed(path.read_text(encoding="utf-8"))
    parser.close()
    assert parser.stack == [], f"unclosed elements: {parser.stack}"
    return parser


def _values(value) -> np.ndarray:
    """A trace's array as numbers: base64 typed arrays decoded, lists as is (None -> NaN)."""
    if isinstance(value, dict) and "bdata" in value:
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
    return np.array(
        [np.nan if v is None else v for v in np.ravel(np.array(value, dtype=object))], dtype=float
    )


def _run(tmp_path: Path, *args: str) -> tuple[Path, _ReportParser]:
    out = tmp_path / "report.html"
    assert main(["report", "--out", str(out), *args]) == 0
    return out, _parse(out)


@pytest.fixture(scope="module")
def assignment_report(tmp_path_factory):
    """The default report (the assignment's parameters, 100 s), with a small map to stay quick."""
    tmp = tmp_path_factory.mktemp("report")
    out, parsed = _run(tmp, "--map-size", "9")
    return out, parsed, json.loads(parsed.json_blocks["report-numbers"])


def test_report_is_one_offline_html_file_with_every_figure_holding_data(assignment_report):
    out, parsed, _ = assignment_report
    assert parsed.external == [], "the report must not load anything"
    plotly_js = [s for s in parsed.inline_scripts if "plotly.js v" in s[:200]]
    assert len(plotly_js) == 1 and len(plotly_js[0]) > 1_000_000, "plotly.js must be inlined"
    figures = json.loads(parsed.json_blocks["report-figures"])
    assert set(figures) == {*FIGURES, "map", "rmap"}  # rmap: the robustness map (issue 16)
    assert sorted(parsed.figure_divs) == sorted(figures), "one div per figure"
    for key, fig in figures.items():
        assert fig["data"], f"{key} has no traces"
        for trace in fig["data"]:
            arrays = [trace[k] for k in ("x", "y", "z") if k in trace]
            assert arrays, f"{key}: a trace without data"
            for arr in arrays:
                v = _values(arr)
                assert np.isfinite(v).sum() >= 1, f"{key}: empty trace {trace.get('name')}"
        assert fig["layout"]["title"]["text"]
    # The long series have many points; Figure 4 covers the whole 100 s run.
    t4 = _values(figures["fig4"]["data"][0]["x"])
    assert len(t4) > 5000 and t4[0] == 0.0 and t4[-1] == pytest.approx(100.0, abs=0.01)
    # The map marks the parameters (touchdown angle in deg, stiffness in kN/m).
    star = figures["map"]["data"][-1]
    assert (star["x"], star["y"]) == ([68.0], [10.0])


def test_report_numbers_equal_simulate_find_gaits_and_gait_of(assignment_report):
    _, parsed, numbers = assignment_report
    params = WalkerParams()
    traj = simulate(params, duration=100.0, sample_dt=1e-3)
    assert numbers["params"] == {
        "touchdown_angle": 68.0, "stiffness": 10000.0, "energy": 810.0,
        "mass": 80.0, "rest_length": 1.0, "gravity": 9.81,
    }  # fmt: skip
    assert numbers["version"] == walker_core.__version__
    assert numbers["duration"] == 100.0 and numbers["status"] == traj.status == "completed"
    expected = {k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                for k, v in traj.metrics.to_dict().items()}  # fmt: skip
    assert numbers["metrics"] == expected

    rows = {r["key"]: r for r in numbers["comparison"]}
    m = traj.metrics
    assert rows["max_speed"]["ours"] == m.max_speed
    assert rows["mean_speed"]["ours"] == m.mean_speed
    assert rows["step_period"]["ours"] == m.mean_step_duration
    assert rows["total_energy"]["ours"] == float(np.mean(traj.energy.total))
    tds = [e for e in traj.events if e.kind == "touchdown"]
    td = {leg: [e.t for e in tds if e.leg == leg] for leg in (1, 2)}
    stride = np.mean(np.concatenate([np.diff(td[1]), np.diff(td[2])]))
    assert rows["stride_period"]["ours"] == pytest.approx(stride, rel=1e-12)
    assert 0.9 < rows["stride_period"]["ours"] < 1.05  # "close to 1" s
    for key, value in {"max_speed": 1.1662, "mean_speed": 1.1002, "total_energy": 809.86,
                       "stride_period": 1.0, "step_period": 0.5}.items():  # fmt: skip
        assert rows[key]["assignment"] == value
        assert rows[key]["difference"] == pytest.approx(rows[key]["ours"] - value, abs=1e-12)
    # The visible table shows the same numbers.
    assert f"{m.max_speed:.6g} m/s" in parsed.cells and "1.1662 m/s" in parsed.cells
    assert f"{m.mean_speed:.6g} m/s" in parsed.cells and "1.1002 m/s" in parsed.cells
    assert "809.86 J" in parsed.cells

    gaits = walker_core.find_gaits(params)
    assert len(numbers["gaits"]) == len(gaits) >= 1
    for got, g in zip(numbers["gaits"], gaits, strict=True):
        for name in ("y", "dy", "dx", "step_duration", "spectral_radius"):
            assert got[name] == float(getattr(g, name)), name
        assert got["stable"] == bool(g.stable) and got["symmetric"] == bool(g.symmetric)
        eig = [complex(z["re"], z["im"]) for z in got["eigenvalues"]]
        assert eig == [complex(z) for z in g.eigenvalues] and len(eig) == 2
        assert f"{g.spectral_radius:.6f}" in parsed.cells
    conv = walker_core.gait_of(traj, gaits)
    assert numbers["convergence"]["gait_index"] == conv.gait_index
    assert numbers["convergence"]["converged_after_steps"] == conv.converged_after_steps
    # The assignment's run settles on the stable gait.
    assert conv.gait_index is not None and gaits[conv.gait_index].stable
    assert any(c.startswith(f"{conv.gait_index + 1} (run converges here)") for c in parsed.cells)


def test_any_parameters_work(tmp_path):
    _, parsed = _run(
        tmp_path, "--touchdown-angle", "69", "--stiffness", "14000", "--energy", "816",
        "--duration", "20", "--map-size", "0",
    )  # fmt: skip
    numbers = json.loads(parsed.json_blocks["report-numbers"])
    p = WalkerParams(touchdown_angle=69.0, stiffness=14000.0, energy=816.0)
    assert numbers["params"]["touchdown_angle"] == 69.0 and numbers["params"]["energy"] == 816.0
    traj = simulate(p, duration=20.0)
    assert numbers["metrics"]["mean_speed"] == traj.metrics.mean_speed
    assert numbers["stability_map"] is None
    figures = json.loads(parsed.json_blocks["report-figures"])
    assert set(figures) == set(FIGURES)
    assert "69 deg" in parsed.title
    gaits = walker_core.find_gaits(p)
    assert [g["spectral_radius"] for g in numbers["gaits"]] == [
        float(g.spectral_radius) for g in gaits
    ]


def test_a_walker_that_falls_still_gets_a_report(tmp_path):
    _, parsed = _run(tmp_path, "--touchdown-angle", "80", "--duration", "10", "--map-size", "0")
    numbers = json.loads(parsed.json_blocks["report-numbers"])
    traj = simulate(WalkerParams(touchdown_angle=80.0), duration=10.0)
    assert numbers["status"] == traj.status != "completed"
    figures = json.loads(parsed.json_blocks["report-figures"])
    assert set(figures) == set(FIGURES)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--map-size", "1"], "map size"),
        (["--touchdown-angle", "95"], "touchdown_angle"),
        (["--stiffness", "-5"], "stiffness"),
        (["--duration", "0"], "duration"),
        (["--out", "report.txt"], "--out"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(tmp_path, capsys, args, field):
    try:  # argparse errors exit, ValueError / CommandError return 2
        code = main(["report", "--out", str(tmp_path / "r.html"), "--map-size", "0", *args])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert field in err and "Traceback" not in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r.html").exists() or args[0] == "--out"


def test_png_unavailable_is_said_clearly_and_the_html_is_still_written(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(report_mod, "find_chromium", lambda: None)
    out = tmp_path / "r.html"
    code = main(["report", "--out", str(out), "--duration", "5", "--map-size", "0",
                 "--png", str(tmp_path / "png")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "--png: PNG export is not available here" in err and "Chromium" in err
    assert out.exists() and not (tmp_path / "png").exists()


@pytest.mark.skipif(report_mod.find_chromium() is None, reason="no Chromium for kaleido here")
def test_png_export_writes_real_pngs(tmp_path):
    traj = simulate(WalkerParams(), duration=2.0)
    from server.figures import build_figures

    figs = build_figures(traj, max_points=500)
    paths = report_mod.write_pngs({k: figs[k] for k in ("fig4", "fig9")}, tmp_path / "png")
    assert [p.name for p in paths] == ["fig4.png", "fig9.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
