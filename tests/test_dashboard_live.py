"""The panels while a slider moves ("live", issue 12's latency): the panels on screen are drawn
from the step's own answer, interactive at once (hover, zoom, click to seek), and the settle
does not draw them again; the panels off screen and the robustness readout follow once the
slider settles. Headless Debian Chromium against a real server (tests/conftest.py)."""

from __future__ import annotations

import pytest

from .dashboard_browser import chromium_missing
from .test_dashboard_browser import Tab

pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(
    chromium_missing(), reason="Debian chromium missing: apt-get install chromium"
)

ON_SCREEN = ("fig3", "fig4", "fig7")

# What a panel shows: every trace's line and marker geometry, tick labels, legend entries, axis
# ranges, and whether Plotly drew it static (no drag layer) or interactive.
_PICTURE = """(key) => {
  const el = document.getElementById(key);
  const attrs = (sel, ...names) => [...el.querySelectorAll(sel)].map(
    (n) => names.map((a) => n.getAttribute(a)).join(" "));
  const fl = el._fullLayout;
  return {
    lines: attrs(".scatterlayer path.js-line", "d", "style").map(
      (s) => s.replace(/vector-effect: [^;]*;/, "")),
    points: attrs(".scatterlayer path.point", "transform", "d"),
    ticks: [...el.querySelectorAll(".xtick text, .ytick text")].map((t) => t.textContent),
    legend: [...el.querySelectorAll(".legendtext")].map((t) => t.textContent),
    ranges: Object.keys(fl).filter((k) => /^[xy]axis\\d*$/.test(k)).map((k) => [k, fl[k].range]),
    static: !!el._context.staticPlot,
    drag: el.querySelectorAll(".draglayer .drag").length,
  };
}"""

# True if every trace of the panel holds the arrays of the latest answer (walkerDashboard.result).
_SHOWS_ANSWER = """(key) => {
  const el = document.getElementById(key), fig = walkerDashboard.result.figures[key];
  const same = (a, b) => a.length === b.length && a.every((v, i) => v === b[i]);
  return el.data.length === fig.data.length && fig.data.every(
    (tr, i) => same(Array.from(el.data[i].x), tr.x) && same(Array.from(el.data[i].y), tr.y));
}"""


def press(tab: Tab, key: str = "ArrowRight") -> int:
    """One key press on the focused slider; waits until rendered advances to its step."""
    page = tab.page
    before = int(tab.js("walkerDashboard.seq"))
    page.keyboard.press(key)
    page.wait_for_function(f"() => walkerDashboard.seq > {before}", timeout=20_000)
    seq = int(tab.js("walkerDashboard.seq"))
    page.wait_for_function(f"() => walkerDashboard.rendered >= {seq}", timeout=30_000)
    return seq


def _step(tab: Tab) -> int:
    """One arrow-key step of the stiffness slider."""
    tab.page.focus("#stiffness-range")
    return press(tab)


@pytest.fixture
def tab(browser, base_url):
    t = Tab(browser, base_url)
    yield t
    t.close()


def test_a_step_draws_its_answer_interactive_and_the_settle_leaves_it(tab):
    page = tab.page
    before = {key: page.evaluate(_PICTURE, key) for key in ON_SCREEN}
    tab.js("walkerDashboard.settleMs = 600000")  # settled by the pointer only (however slow)
    seq = _step(tab)
    assert tab.js("walkerDashboard.result.seq") == seq
    shown = float(tab.js("document.getElementById('stiffness-range').value"))  # kN/m
    assert shown > 10.0
    assert tab.js("walkerDashboard.result.params.stiffness") == pytest.approx(1000 * shown)
    live = {key: page.evaluate(_PICTURE, key) for key in ("fig3", "fig4")}
    for key, picture in live.items():
        # interactive at once: never static, its drag layers there while the slider moves
        assert not picture["static"] and picture["drag"] > 0, key
        assert page.evaluate(_SHOWS_ANSWER, key), f"{key} does not show the step's answer"
        assert picture["lines"] != before[key]["lines"], f"{key} still shows the old run"
    # count Plotly's redraws of the panels on screen from now on
    tab.js(
        "(() => { window.__redraws = 0; for (const k of ['fig3', 'fig4']) document"
        ".getElementById(k).on('plotly_afterplot', () => { window.__redraws += 1; }); })()"
    )
    page.hover("#fig4")  # the pointer on a panel: the slider has settled
    page.wait_for_function(f"() => walkerDashboard.renderedAll >= {seq}", timeout=30_000)
    page.wait_for_timeout(500)
    assert tab.js("window.__redraws") == 0  # nothing on screen drawn again
    for key, picture in live.items():
        settled = page.evaluate(_PICTURE, key)
        for part in ("lines", "points", "ticks", "legend", "ranges", "drag"):
            assert settled[part] == picture[part], f"{key}: the {part} changed when it settled"
        assert page.evaluate(_SHOWS_ANSWER, key)


def test_panels_off_screen_and_the_robustness_follow_once_the_slider_settles(tab):
    page = tab.page
    seq = _step(tab)
    # every panel, those below the screen too, shows the step's answer (within the settle time)
    page.wait_for_function(f"() => walkerDashboard.renderedAll >= {seq}", timeout=30_000)
    for key in ("fig5", "fig6", "fig8"):
        assert page.evaluate(_SHOWS_ANSWER, key), f"{key} was not drawn after the slider settled"
    page.wait_for_function(
        "() => /^max step down/.test(document.getElementById('robustness').textContent)",
        timeout=60_000,
    )
    assert tab.js("walkerDashboard.robustness.gait") is not None
    assert tab.js("walkerDashboard.rendered") == seq  # nothing newer was asked for
    assert not tab.errors, tab.errors
