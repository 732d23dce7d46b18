"""The gait-branches card and the progressive stability map in headless Debian Chromium (via
Playwright), against a real server on a free port: the branches diagram with its marker, the
marker following the sliders without a new request, the note when the other parameters move,
a click on a branch setting the slider; the map's coarse picture drawn before the full grid,
with accurate status text, a cached map drawn at once, and a newer compute cancelling the older
one's job. Screenshot: docs/screenshots/gait-branches.png."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from .dashboard_browser import chromium_missing

playwright_sync = pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(chromium_missing(), reason="Debian chromium missing")

SHOTS = Path(__file__).resolve().parents[1] / "docs" / "screenshots"
K20 = "?touchdown_angle=77&stiffness=20000&energy=816&duration=5"
FOLDS = (76.065663, 77.219191)
SLOW = 240_000  # ms: a map or the branches on 2 shared cores under load

# every draw of the map (stage, rows and columns of its heat map) and every status text shown
RECORD_MAP = """() => {
  window.mapDraws = []; window.mapStatus = [];
  const el = document.getElementById('stability-map');
  new MutationObserver(() => {
    const h = el.data.find((t) => t.type === 'heatmap');
    window.mapDraws.push([el.dataset.stage, h.z.length, h.z[0].length]);
  }).observe(el, { attributes: true, attributeFilter: ['data-stage'] });
  const st = document.getElementById('map-status');
  new MutationObserver(() => window.mapStatus.push(st.textContent))
    .observe(st, { childList: true, characterData: true, subtree: true });
}"""


@pytest.fixture
def page(browser, base_url, request):
    # bypass_csp: wait_for_function evaluates with eval (tests/test_csp_browser.py has the CSP)
    context = browser.new_context(viewport={"width": 1440, "height": 900}, bypass_csp=True)
    page = context.new_page()
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.goto(base_url + "/" + getattr(request, "param", ""))
    page.wait_for_function(
        "() => window.walkerDashboard && walkerDashboard.renderedAll >= 1", timeout=60_000
    )
    yield page
    context.close()


def _set_number(page, name: str, shown: float) -> None:
    """Type a value into a slider's number box (as a user does) and wait for the new run."""
    seq = page.evaluate("walkerDashboard.rendered")
    page.fill(f"#{name}-number", str(shown))
    page.dispatch_event(f"#{name}-number", "change")
    page.wait_for_function(f"() => walkerDashboard.rendered > {seq}", timeout=60_000)


def _marker(page) -> float:
    return page.evaluate(
        "document.getElementById('branches-plot').layout.shapes"
        ".find((s) => s.name === 'current value').x0"
    )


@pytest.mark.parametrize("page", [K20], indirect=True)
def test_branches_card_draws_the_diagram_marks_the_value_and_follows_the_sliders(page):
    card = page.locator("#card-branches")
    card.scroll_into_view_if_needed()
    assert page.input_value("#branches-range") == "60:80"  # the default around 77 deg
    page.select_option("#branches-parameter", "stiffness")
    assert page.input_value("#branches-range") == "10:40"  # k/2..2k (the API allows 4x)
    assert page.inner_text("#branches-unit") == "kN/m"
    page.select_option("#branches-parameter", "touchdown_angle")
    page.fill("#branches-range", "75:79")
    requests = []
    page.on("request", lambda r: requests.append(r.url) if "/figures/branches" in r.url else None)
    page.click("#branches-compute")
    assert "computing the gait branches along touchdown angle 75-79 deg" in page.inner_text(
        "#branches-status"
    )
    page.wait_for_function(
        "() => document.getElementById('branches-plot').dataset.state === 'shown'", timeout=SLOW
    )
    assert len(requests) == 1 and "marker=77" in requests[0]
    fig = page.evaluate(
        "(() => { const el = document.getElementById('branches-plot');"
        " return {dashes: el.data.filter((t) => t.mode === 'lines').map((t) => t.line.dash),"
        " folds: el.data.filter((t) => t.text && t.text[0] === 'F').map((t) => t.x[0])}; })()"
    )
    assert set(fig["dashes"]) == {"solid", "dash"}
    assert all(abs(a - b) < 1e-4 for a, b in zip(sorted(fig["folds"]), FOLDS, strict=True))
    assert _marker(page) == 77.0
    status = page.inner_text("#branches-status")
    assert "bifurcations: F 76.0657, F 77.2192" in status, status
    SHOTS.mkdir(parents=True, exist_ok=True)
    card.screenshot(path=str(SHOTS / "gait-branches.png"))

    # the touchdown angle moves: the marker follows, nothing is recomputed
    _set_number(page, "touchdown_angle", 76.5)
    page.wait_for_function(
        "() => document.getElementById('branches-plot').layout.shapes[0].x0 === 76.5",
        timeout=10_000,
    )
    assert len(requests) == 1
    assert "diagram shown is for" not in page.inner_text("#branches-status")
    # another parameter moves: the diagram is for the old ones, and says so
    _set_number(page, "energy", 820)
    status = page.inner_text("#branches-status")
    assert "shown is for k = 20 kN/m, E = 816 J; press Compute for k = 20 kN/m, E = 820 J" in status
    assert len(requests) == 1
    _set_number(page, "energy", 816)
    assert "diagram shown is for" not in page.inner_text("#branches-status")

    # a click on the fold's marker walks there: the touchdown angle slider is set
    card.scroll_into_view_if_needed()  # typing in the number boxes scrolled to them
    xy = page.evaluate(
        "(() => { const el = document.getElementById('branches-plot'); const f = el._fullLayout;"
        " const t = el.data.find((t) => t.text && t.text[0] === 'F' && t.x[0] < 76.5);"
        " const r = el.getBoundingClientRect();"
        " return [r.left + f.xaxis._offset + f.xaxis.l2p(t.x[0]),"
        " r.top + f.yaxis._offset + f.yaxis.l2p(t.y[0])]; })()"
    )
    seq = page.evaluate("walkerDashboard.rendered")
    page.mouse.click(xy[0], xy[1])
    page.wait_for_function(f"() => walkerDashboard.rendered > {seq}", timeout=60_000)
    angle = page.evaluate("walkerDashboard.result.params.touchdown_angle")
    assert abs(angle - FOLDS[0]) < 0.02, angle
    assert abs(_marker(page) - angle) < 1e-3
    assert len(requests) == 1
    assert page.errors == []


def test_bad_branches_range_gets_a_message_naming_the_field(page):
    page.locator("#card-branches").scroll_into_view_if_needed()
    page.fill("#branches-range", "80:60")
    page.click("#branches-compute")
    assert "branches range" in page.inner_text("#message")
    page.select_option("#branches-parameter", "stiffness")
    page.fill("#branches-range", "5:30")  # 6x: the API allows at most 4x
    page.click("#branches-compute")
    page.wait_for_function(
        "() => document.getElementById('branches-plot').dataset.state === 'failed'", timeout=SLOW
    )
    assert "high / low: at most 4" in page.inner_text("#message")


def test_the_map_shows_a_coarse_picture_first_then_the_full_grid(page):
    page.locator("#card-map").scroll_into_view_if_needed()
    page.evaluate(RECORD_MAP)
    page.fill("#map-angles", "64:72:25")
    page.fill("#map-stiffness", "8:14:25")  # 625 cells: a coarse 7 x 7 picture first
    posts = []
    page.on("request", lambda r: posts.append(r.post_data) if r.method == "POST"
            and r.url.endswith("/api/stability-maps") else None)  # fmt: skip
    page.click("#map-compute")
    page.wait_for_function("() => window.mapDraws.length >= 2", timeout=SLOW)
    draws = page.evaluate("window.mapDraws")
    assert draws == [["coarse", 7, 7], ["fine", 25, 25]]  # z: stiffness rows x angle columns
    statuses = page.evaluate("window.mapStatus")
    assert any(re.fullmatch(r"computing a first coarse 7 x 7 picture: \d+ %", s) for s in statuses)
    assert any(re.fullmatch(r"coarse 7 x 7 shown; computing 25 x 25: \d+ %", s) for s in statuses)
    final = page.inner_text("#map-status")
    assert re.fullmatch(r"E = 810 J: \d+ of 625 cells stable \(25 x 25\)\. Click a cell to walk "
                        r"there\.", final), final  # fmt: skip
    assert len(posts) == 2 and '"num":7' in posts[0] and '"num":25' in posts[1]
    assert page.evaluate("document.getElementById('map-progress').hidden")

    # the same map again: from the page's cache, drawn at once without a coarse picture
    page.evaluate("window.mapDraws = []")
    page.click("#map-compute")
    page.wait_for_function("() => window.mapDraws.length >= 1", timeout=30_000)
    assert page.evaluate("window.mapDraws") == [["fine", 25, 25]]
    assert len(posts) == 2
    assert page.errors == []


def test_a_newer_compute_cancels_the_older_map(page):
    page.locator("#card-map").scroll_into_view_if_needed()
    page.evaluate(RECORD_MAP)
    deletes = []
    page.on("request", lambda r: deletes.append(r.url) if r.method == "DELETE" else None)
    page.fill("#map-angles", "60:80:200")
    page.fill("#map-stiffness", "5:30:200")  # coarse 12 x 12 first (about 150 cells)
    page.click("#map-compute")
    page.wait_for_function(  # polling: the job was started (and is this tab's)
        "() => /computing a first coarse 12 x 12 picture: \\d+ %/.test("
        "document.getElementById('map-status').textContent)",
        timeout=30_000,
    )
    page.fill("#map-angles", "66:70:5")
    page.fill("#map-stiffness", "9:11:3")  # 15 cells: computed as it is
    page.click("#map-compute")
    page.wait_for_function("() => window.mapDraws.length >= 1", timeout=SLOW)
    assert page.evaluate("window.mapDraws") == [["fine", 3, 5]]
    assert len(deletes) == 1 and "/api/stability-maps/" in deletes[0]
    job = deletes[0].rsplit("/", 1)[1]
    state = page.evaluate(f"fetch('/api/stability-maps/{job}').then((r) => r.status)")
    assert state == 404  # cancelled and forgotten by the server
    assert "of 15 cells stable (5 x 3)" in page.inner_text("#map-status")


@pytest.mark.parametrize("page", [K20], indirect=True)
def test_projector_mode_enlarges_the_map_and_the_branch_diagram(page):
    """The projector toggle redraws the map and branches cards too: larger text, thicker
    lines (as the run's panels), and back again."""
    page.fill("#map-angles", "66:70:5")
    page.fill("#map-stiffness", "9:11:3")  # 15 cells: computed at once
    page.click("#map-compute")
    page.wait_for_function("() => document.getElementById('stability-map').dataset.stage"
                           " === 'fine'", timeout=SLOW)  # fmt: skip
    page.fill("#branches-range", "76:78")
    page.click("#branches-compute")
    page.wait_for_function(
        "() => document.getElementById('branches-plot').dataset.state === 'shown'", timeout=SLOW
    )
    font = "(id) => document.getElementById(id)._fullLayout.font.size"
    width = ("() => Math.max(...document.getElementById('branches-plot').data"
             ".filter((t) => t.line && t.line.width).map((t) => t.line.width))")  # fmt: skip
    before = {k: page.evaluate(font, k) for k in ("stability-map", "branches-plot")}
    line = page.evaluate(width)
    page.get_by_label("Projector").check()
    page.wait_for_function("() => document.getElementById('branches-plot')._fullLayout.font.size"
                           " === 17 && document.getElementById('stability-map')._fullLayout"
                           ".font.size === 17", timeout=10_000)  # fmt: skip
    assert all(v < 17 for v in before.values())
    assert page.evaluate(width) == pytest.approx(1.9 * line)
    page.get_by_label("Projector").uncheck()
    page.wait_for_function("() => document.getElementById('branches-plot')._fullLayout.font.size"
                           f" === {before['branches-plot']}", timeout=10_000)  # fmt: skip
    assert page.evaluate(font, "stability-map") == before["stability-map"]
    assert page.evaluate(width) == pytest.approx(line)
    assert page.errors == []
