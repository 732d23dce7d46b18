"""The dashboard's layout in headless Debian Chromium: one screen without scrolling at 1440 x 900
and 1280 x 720 (sliders, readout with the stability verdict, 3D walker, Figures 3, 4 and 7 inside
the viewport and not overlapping), titles never cut off, legends off the data, the walker
framed in its view, viser's chrome hidden, one column at 768 px, the other figures one click
away, the projector toggle, keyboard reach and spoken names. Screenshots: docs/screenshots/."""

from __future__ import annotations

import io
import re
import time
from pathlib import Path

import numpy as np
import pytest

from .dashboard_browser import chromium_missing

playwright_sync = pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(chromium_missing(), reason="Debian chromium missing")

SHOTS = Path(__file__).resolve().parents[1] / "docs" / "screenshots"
ON_SCREEN = ["#controls", "#readout", "#verdict", "#viewer-card", "#card-fig3", "#card-fig4",
             "#card-fig7"]  # fmt: skip
CARDS = ["#controls", "#readout", "#viewer-card", "#card-fig3", "#card-fig4", "#card-fig7"]

# Bounding boxes of selectors (page coordinates) and of each Plotly figure's parts.
RECTS = """(sels) => Object.fromEntries(sels.map((s) => {
  const el = document.querySelector(s); if (!el) return [s, null];
  const r = el.getBoundingClientRect(); return [s, [r.left, r.top, r.right, r.bottom]]; }))"""
PLOT_PARTS = """(key) => {
  const el = document.getElementById(key);
  const box = (n) => {
    const r = n.getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom];
  };
  return {
    card: box(el.closest('.card')),
    plots: [...el.querySelectorAll('.draglayer .nsewdrag')].map(box),
    legend: [...el.querySelectorAll('.legend')].map(box),
    axis_titles: [...el.querySelectorAll('.xtitle, .ytitle')].map(box),
  };
}"""
CLIPPED = """() => [...document.querySelectorAll(
    'h1, h2, h3, .fig-title, .outcome, #verdict, button, label, dt, dd, th, td, .clock, summary')]
  .filter((e) => e.offsetParent !== null && e.getBoundingClientRect().width > 0
                 && getComputedStyle(e).display !== 'inline')
  .filter((e) => e.scrollWidth > e.clientWidth + 1 || e.scrollHeight > e.clientHeight + 1)
  .map((e) => `${e.tagName}#${e.id}.${e.className}: ${e.textContent.trim().slice(0, 60)}`)"""


def _overlap(a, b) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)


def _inside(inner, outer, slack: float = 0.5) -> bool:
    return (inner[0] >= outer[0] - slack and inner[1] >= outer[1] - slack
            and inner[2] <= outer[2] + slack and inner[3] <= outer[3] + slack)  # fmt: skip


def _open(browser, base_url, width, height, query=""):
    context = browser.new_context(viewport={"width": width, "height": height})
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(base_url + "/" + query)
    page.wait_for_function(
        "() => window.walkerDashboard && walkerDashboard.renderedAll >= 1", timeout=60_000
    )
    page.wait_for_selector("#verdict", timeout=60_000)  # the gait search answered
    page.wait_for_function("() => walkerDashboard.t > 0.3", timeout=60_000)  # the 3D view plays
    return context, page, errors


def _walker_extent(png: bytes) -> tuple[float, float, float]:
    """Rows spanned by the walker (red, black or blue pixels) as a fraction of the image
    height, and the horizontal centre of those pixels as a fraction of the width."""
    from matplotlib import image

    img = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = (r > 150) & (g < 100) & (b < 100)
    black = (r < 70) & (g < 70) & (b < 70)
    blue = (b > 120) & (r < 90) & (g < 160) & (b - r > 60)
    mask = red | black | blue
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        return 0.0, 0.0, 0.0
    height, width = mask.shape
    return (rows[-1] - rows[0]) / height, cols.mean() / width, mask.mean()


@pytest.mark.parametrize(("width", "height"), [(1440, 900), (1280, 720)])
def test_one_screen_without_scrolling(browser, base_url, width, height):
    context, page, errors = _open(browser, base_url, width, height)
    try:
        rects = page.evaluate(RECTS, ON_SCREEN)
        view = [0, 0, width, height]
        for sel, r in rects.items():
            assert r is not None, f"{sel} missing"
            assert _inside(r, view), f"{sel} {r} is not inside the {width} x {height} viewport"
        for a, b in [(a, b) for i, a in enumerate(CARDS) for b in CARDS[i + 1 :]]:
            assert _overlap(rects[a], rects[b]) == 0, f"{a} overlaps {b}"
        assert page.evaluate("document.documentElement.scrollWidth") <= width
        assert page.evaluate("window.scrollY") == 0
        assert page.evaluate(CLIPPED) == [], "text cut off"
        # every card is used: each figure fills its card, the 3D view its card
        for key in ("fig3", "fig4", "fig7"):
            parts = page.evaluate(PLOT_PARTS, key)
            card = parts["card"]
            plot_area = min(p[1] for p in parts["plots"]), max(p[3] for p in parts["plots"])
            assert plot_area[1] - plot_area[0] > 0.55 * (card[3] - card[1]), f"{key} half empty"
            for legend in parts["legend"]:
                assert _inside(legend, card), f"{key}: legend outside its card"
                for p in parts["plots"]:
                    assert _overlap(legend, p) == 0, f"{key}: legend over the data"
            for t in parts["axis_titles"]:
                for p in parts["plots"]:
                    assert _overlap(t, p) == 0, f"{key}: axis title over a plot"
        SHOTS.mkdir(parents=True, exist_ok=True)
        time.sleep(1.0)
        page.screenshot(path=str(SHOTS / f"dashboard-{width}x{height}.png"))
        assert errors == []
    finally:
        context.close()


def test_walker_fills_a_third_of_its_view_and_stays_framed(browser, base_url):
    context, page, _ = _open(browser, base_url, 1440, 900)
    try:
        t_start = page.evaluate("walkerDashboard.t")
        for _ in range(2):
            time.sleep(1.5)  # the walker moves about 1.6 m between the two shots
            # on a loaded machine a software-rendered frame can lag: a shot may be retried for
            # up to 3 s, the walker must then be framed in it
            for _attempt in range(7):
                extent, centre, filled = _walker_extent(page.locator(".viewer-box").screenshot())
                if extent >= 1 / 3 and 0.15 < centre < 0.85 and filled > 0.003:
                    break
                time.sleep(0.5)
            assert extent >= 1 / 3, f"the walker spans {extent:.0%} of the view's height"
            assert 0.15 < centre < 0.85, f"the walker is off centre ({centre:.0%})"
            assert filled > 0.003
        # still playing (the 10 s run loops, so the time may have wrapped past its start)
        assert page.evaluate("walkerDashboard.playing")
        assert page.evaluate("walkerDashboard.t") != t_start
    finally:
        context.close()


def test_viser_chrome_is_hidden(browser, base_url):
    context, page, _ = _open(browser, base_url, 1280, 720)
    try:
        time.sleep(2.0)
        visible = page.evaluate("""() => {
          const d = document.getElementById('viewer').contentDocument;
          const shown = (n) => n.getBoundingClientRect().width > 0
            && getComputedStyle(n).display !== 'none';
          const texts = [...d.querySelectorAll('body *')]
            .filter((n) => !n.children.length && shown(n))
            .map((n) => n.textContent.trim()).filter(Boolean);
          return texts; }""")
        for text in visible:
            assert not re.search(r"connected|software|webgl|share|reset view", text, re.I), text
    finally:
        context.close()


def test_narrow_screen_is_one_column(browser, base_url):
    context, page, errors = _open(browser, base_url, 768, 1024)
    try:
        rects = page.evaluate(RECTS, CARDS)
        lefts = {round(r[0]) for r in rects.values()}
        rights = {round(r[2]) for r in rects.values()}
        assert len(lefts) == 1 and len(rights) == 1, f"not one column: {rects}"
        tops = sorted(r[1] for r in rects.values())
        assert tops == sorted(set(tops))
        for a, b in [(a, b) for i, a in enumerate(CARDS) for b in CARDS[i + 1 :]]:
            assert _overlap(rects[a], rects[b]) == 0, f"{a} overlaps {b}"
        assert page.evaluate("document.documentElement.scrollWidth") <= 768
        assert page.evaluate(CLIPPED) == []
        page.screenshot(path=str(SHOTS / "dashboard-768.png"), full_page=True)
        assert errors == []
    finally:
        context.close()


def test_other_figures_are_one_click_away(browser, base_url):
    context, page, _ = _open(browser, base_url, 1280, 720)
    try:
        page.get_by_role("link", name="More figures").click()
        page.wait_for_function(
            "() => { const r = document.getElementById('card-fig8').getBoundingClientRect();"
            " return r.top >= 0 && r.bottom <= innerHeight; }",
            timeout=10_000,
        )
        for key in ("fig5", "fig6", "fig8", "fig9"):
            assert page.evaluate(f"document.getElementById('{key}').data.length") > 0
    finally:
        context.close()


def test_projector_toggle_is_kept_in_the_url_and_still_fits(browser, base_url):
    context, page, _ = _open(browser, base_url, 1440, 900)
    try:
        font = "document.getElementById('fig4')._fullLayout.font.size"
        normal = page.evaluate(font)
        page.get_by_label("Projector").check()
        page.wait_for_function(f"() => {font} > {normal}", timeout=10_000)
        assert "projector=1" in page.evaluate("location.search")
        assert page.evaluate("document.body.classList.contains('projector')")
        width = "document.getElementById('fig4').data[0].line.width"
        assert page.evaluate(width) > 2.5
        url = page.evaluate("location.href")
    finally:
        context.close()
    context, page, _ = _open(browser, base_url, 1440, 900, url.split("/", 3)[3])
    try:
        assert page.get_by_label("Projector").is_checked()
        assert page.evaluate("document.body.classList.contains('projector')")
        rects = page.evaluate(RECTS, ON_SCREEN)
        for sel, r in rects.items():
            assert _inside(r, [0, 0, 1440, 900]), f"projector: {sel} {r} off screen"
        assert page.evaluate(CLIPPED) == []
        time.sleep(1.0)
        page.screenshot(path=str(SHOTS / "dashboard-projector.png"))
    finally:
        context.close()


def test_every_control_is_named_and_reachable_by_keyboard(browser, base_url):
    context, page, _ = _open(browser, base_url, 1440, 900)
    try:
        for label, unit in [("Touchdown angle", "degrees"), ("Stiffness", "kilonewtons per metre"),
                            ("System energy", "joules"), ("Duration", "seconds")]:  # fmt: skip
            assert page.get_by_role("slider", name=f"{label} in {unit}").count() == 1
            assert page.get_by_role("spinbutton", name=f"{label} in {unit}").count() == 1
        unnamed = page.evaluate("""() => [...document.querySelectorAll(
            'button, input, select, a[href], summary')].filter((e) => e.offsetParent !== null)
            .filter((e) => !(e.getAttribute('aria-label') || e.labels?.length || e.title
                             || e.textContent.trim())).map((e) => e.outerHTML.slice(0, 80))""")
        assert unnamed == []
        wanted = {"touchdown_angle-range", "touchdown_angle-number", "stiffness-range",
                  "stiffness-number", "energy-range", "energy-number", "duration-range",
                  "duration-number", "reset", "play", "speed", "loop", "scrubber", "projector",
                  "map-compute"}  # fmt: skip
        seen = set()
        page.locator("body").focus()
        for _ in range(200):
            page.keyboard.press("Tab")
            seen.add(page.evaluate("document.activeElement.id"))
            if wanted <= seen:
                break
        assert wanted <= seen, f"not reached by Tab: {wanted - seen}"
        seq = page.evaluate("walkerDashboard.rendered")
        page.focus("#stiffness-range")
        page.keyboard.press("ArrowRight")
        page.wait_for_function(f"() => walkerDashboard.rendered > {seq}", timeout=20_000)
        assert page.input_value("#stiffness-number") == "10.5"
        spoken = page.get_attribute("#stiffness-range", "aria-valuetext")
        assert spoken == "10.5 kilonewtons per metre"
    finally:
        context.close()
