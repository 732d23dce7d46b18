"""The next arrow-key step drawn ahead (webui/ahead.js, issue 12's latency): after a step, the
page fetches the next step in the same direction and draws it into hidden panels; the next
press swaps them in at once. Checked: the swapped-in panels show exactly what the ordinary path
draws for the same parameters; the 3D scene still gets the run; a step that was not predicted,
or a page with ?ahead=0, takes the ordinary path. Headless Debian Chromium, a real server."""

from __future__ import annotations

import pytest

from .dashboard_browser import chromium_missing
from .test_dashboard_browser import FIG4_AT_5_S, Tab
from .test_dashboard_live import _PICTURE, _SHOWS_ANSWER, press

pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(
    chromium_missing(), reason="Debian chromium missing: apt-get install chromium"
)

_READY = "() => !!(walkerDashboard.ahead.panels.ready && walkerDashboard.ahead.panels.ready.done)"


@pytest.fixture
def tab(browser, base_url):
    t = Tab(browser, base_url)
    t.js("walkerDashboard.settleMs = 600000")  # settled by the pointer only
    t.page.focus("#stiffness-range")
    yield t
    t.close()


def test_the_next_step_is_drawn_ahead_and_shows_what_the_ordinary_path_draws(
    tab, browser, base_url
):
    page = tab.page
    first = press(tab, "ArrowRight")
    assert not tab.js("walkerDashboard.timing.ahead")  # nothing was predicted yet
    page.wait_for_function(_READY, timeout=30_000)
    seq = press(tab, "ArrowRight")
    assert seq == first + 1
    assert tab.js("walkerDashboard.timing.ahead") is True
    assert tab.js("walkerDashboard.ahead.hits") == 1
    shown = float(tab.js("document.getElementById('stiffness-range').value"))  # kN/m
    # the session's own answer follows: the 3D scene loaded the run, the arrays are the same
    page.wait_for_function(f"() => walkerDashboard.result.seq === {seq}", timeout=30_000)
    assert tab.js("walkerDashboard.result.params.stiffness") == pytest.approx(1000 * shown)
    ahead = {key: page.evaluate(_PICTURE, key) for key in ("fig3", "fig4")}
    for key in ("fig3", "fig4"):
        assert page.evaluate(_SHOWS_ANSWER, key), f"{key} does not show the step's answer"
        assert not ahead[key]["static"] and ahead[key]["drag"] > 0, key  # interactive at once
    # the panel on screen is the swapped-in one; its old div is hidden, and the cursor is drawn
    # in the one on screen
    assert tab.js("getComputedStyle(document.getElementById('fig3-ahead')).visibility") == "hidden"
    assert tab.js("document.getElementById('fig3-ahead').getAttribute('aria-hidden')") == "true"
    assert tab.js("getComputedStyle(document.getElementById('fig3')).visibility") == "visible"
    assert tab.js("document.querySelectorAll('#fig3 > .cursor').length") == 3
    box = page.locator("#fig3").bounding_box()
    assert box["width"] > 200 and box["height"] > 150

    # the same parameters drawn by the ordinary path in a page that never draws ahead
    other = Tab(browser, base_url, f"?ahead=0&stiffness={1000 * shown:g}")
    try:
        assert other.js("walkerDashboard.result.params.stiffness") == pytest.approx(1000 * shown)
        for key in ("fig3", "fig4"):
            plain = other.page.evaluate(_PICTURE, key)
            for part in ("lines", "points", "ticks", "legend", "ranges"):
                assert ahead[key][part] == plain[part], f"{key}: the {part} drawn ahead differ"
    finally:
        other.close()

    # settled: the same picture, and a click on a panel seeks the 3D view
    page.hover("#fig4")
    for key in ("fig3", "fig4"):
        settled = page.evaluate(_PICTURE, key)
        for part in ("lines", "points", "ticks", "legend", "ranges", "drag"):
            assert settled[part] == ahead[key][part], f"{key}: {part} changed when it settled"
    page.wait_for_function(f"() => walkerDashboard.renderedAll >= {seq}", timeout=30_000)
    for key in ("fig5", "fig6", "fig8"):  # off screen: drawn from the answer drawn ahead
        assert page.evaluate(_SHOWS_ANSWER, key), key
    page.click("#play")  # pause, then click the swapped-in Figure 4 at t = 5 s
    page.wait_for_function("() => !walkerDashboard.playing", timeout=15_000)
    box = tab.js(FIG4_AT_5_S)
    page.mouse.click(box[0], box[1])
    page.wait_for_function(f"() => Math.abs(walkerDashboard.t - {box[2]}) < 0.05", timeout=15_000)
    page.wait_for_function(  # the cursor of the panel on screen follows
        "() => Math.abs(document.querySelector('#fig4 > .cursor').dataset.x"
        " - walkerDashboard.t) < 0.02",
        timeout=15_000,
    )
    assert not tab.errors, tab.errors


def test_a_step_not_predicted_takes_the_ordinary_path(tab):
    page = tab.page
    start = float(tab.js("document.getElementById('stiffness-range').value"))
    press(tab, "ArrowRight")
    page.wait_for_function(_READY, timeout=30_000)
    press(tab, "ArrowLeft")  # the other way: what was drawn ahead is not used
    assert not tab.js("walkerDashboard.timing.ahead")
    assert tab.js("walkerDashboard.ahead.hits") == 0
    assert float(tab.js("document.getElementById('stiffness-range').value")) == start
    assert tab.js("walkerDashboard.result.params.stiffness") == pytest.approx(1000 * start)
    for key in ("fig3", "fig4"):
        assert page.evaluate(_SHOWS_ANSWER, key), key
    # now ArrowLeft is predicted: the next one is drawn ahead
    page.wait_for_function(_READY, timeout=30_000)
    press(tab, "ArrowLeft")
    assert tab.js("walkerDashboard.timing.ahead") is True
    assert not tab.errors, tab.errors


def test_ahead_off_in_the_url_draws_nothing_ahead(browser, base_url):
    tab = Tab(browser, base_url, "?ahead=0")
    try:
        tab.page.focus("#stiffness-range")
        for _ in range(3):
            press(tab, "ArrowRight")
            tab.page.wait_for_timeout(400)
            assert not tab.js("walkerDashboard.timing.ahead")
        # every /api/figures request named this tab's session: none was a guess
        figures = [u for u in tab.requests if "/api/figures?" in u]
        assert len(figures) >= 4 and all("session=" in u for u in figures), figures
        assert tab.js("document.getElementById('fig3-ahead')") is None
    finally:
        tab.close()


def test_a_panel_resized_meanwhile_gets_its_step_drawn_again_at_the_new_size(tab):
    """Two changes of a panel's size: its card resized after the step was drawn ahead, and the
    step's own heading wrapping onto a second line (its outcome note is longer) when it is
    shown. The step is drawn ahead at the size it is then shown at: no second draw."""
    page = tab.page
    press(tab, "ArrowRight")
    page.wait_for_function(_READY, timeout=30_000)
    high = tab.js("document.getElementById('fig3').offsetHeight")
    tab.js("document.getElementById('card-fig3').style.height = '300px'")  # as a heading wrapping
    page.wait_for_function(
        f"() => document.getElementById('fig3').offsetHeight < {high} - 20", timeout=10_000
    )
    page.wait_for_function(
        _READY[:-1] + " && document.getElementById('fig3-ahead')._fullLayout.height "
        f"< {high} - 20)",
        timeout=30_000,
    )
    ahead = tab.js(
        "(() => { const el = document.getElementById('fig3-ahead'); el.dataset.probe = 'ahead';"
        " return el._fullLayout.height; })()"
    )
    lines = tab.js("document.getElementById('fig3-title').offsetHeight")
    press(tab, "ArrowRight")
    assert tab.js("walkerDashboard.timing.ahead") is True
    assert tab.js("document.getElementById('fig3').dataset.probe") == "ahead"
    assert tab.js("document.getElementById('fig3-title').offsetHeight") > lines  # it wrapped
    shown = tab.js("document.getElementById('fig3').getBoundingClientRect().height")
    assert abs(ahead - shown) < 1, (ahead, shown)  # drawn ahead at the size it is shown at
    fitted = tab.js("document.getElementById('fig3')._fullLayout.height")
    assert abs(fitted - shown) < 1, (fitted, shown)
    assert page.evaluate(_SHOWS_ANSWER, "fig3")
    assert not tab.errors, tab.errors
