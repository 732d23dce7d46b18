"""The live push in the dashboard (headless Debian Chromium via Playwright, a real server): the
"Push at next VLO" button re-runs the run with the push at the animation's time, the readout
says what happened, the panels and the tab's 3D scene hold the pushed run while the animation
goes on from where it was, a slider clears the pushes, and the readout shows the gait's
robustness (POST /api/robustness) beside its spectral radius."""

from __future__ import annotations

import re

import pytest

from .dashboard_browser import chromium_missing

playwright_sync = pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(chromium_missing(), reason="Debian chromium missing")


@pytest.fixture(scope="module")
def page(browser, base_url):
    context = browser.new_context(viewport={"width": 1500, "height": 1100}, bypass_csp=True)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(base_url + "/")
    page.wait_for_function("() => window.walkerDashboard && walkerDashboard.renderedAll >= 1",
                           timeout=60_000)  # fmt: skip
    page.errors = errors
    yield page
    context.close()


def _js(page, expr: str):
    return page.evaluate(expr)


def test_push_button_pushes_the_walker_live(page):
    page.wait_for_function("() => walkerDashboard.t > 1.0 && walkerDashboard.t < 3.0",
                           timeout=60_000)  # fmt: skip
    assert page.locator("#push-readout").is_hidden()
    before = _js(page, "walkerDashboard.result")
    assert before["pushes"] == []
    seq = _js(page, "walkerDashboard.rendered")
    page.fill("#push-dx", "0.1")
    page.fill("#push-dy", "0")
    page.click("#push")
    page.wait_for_function(f"() => walkerDashboard.rendered > {seq}", timeout=60_000)
    t_loaded = _js(page, "walkerDashboard.t")
    pressed = _js(page, "walkerDashboard.pushes.pushes")
    assert len(pressed) == 1 and pressed[0]["dx"] == 0.1 and pressed[0]["time"] > 1.0
    # the animation did not restart at 0 with the pushed run (the scene keeps its time)
    assert t_loaded >= pressed[0]["time"] - 0.1
    res = _js(page, "walkerDashboard.result")
    (p,) = res["pushes"]
    assert p["applied"] and p["time"] == pressed[0]["time"] and p["t"] >= p["time"]
    # the readout says what happened, and the outcome
    line = page.inner_text("#push-readout")
    assert f"pushed +0.10 m/s forward at t = {p['t']:.2f} s" in line
    assert "then " in line
    # the run changed: readout, panels (Figure 4 marks the push)
    assert res["metrics"]["mean_speed"] != before["metrics"]["mean_speed"]
    names = _js(page, "document.getElementById('fig4').data.map(t => t.name)")
    assert any(n.startswith("push +0.10 m/s forward") for n in names), names
    # the tab's 3D scene has the pushed run
    state = _js(page, "fetch(`/api/dashboard/sessions/${walkerDashboard.sid}/state`)"
                ".then(r => r.json())")  # fmt: skip
    assert state["status"] == res["status"]
    run = _js(page, "fetch(`/api/dashboard/sessions/${walkerDashboard.sid}/trajectory.json`)"
              ".then(r => r.json())")  # fmt: skip
    assert run["pushes"][0]["applied"] and run["pushes"][0]["t"] == p["t"]
    assert page.errors == []


def test_readout_shows_the_gaits_robustness(page):
    page.wait_for_function(
        "() => /max step down [0-9.]+ mm, push \\+[0-9.]+\\/-[0-9.]+ m\\/s/"
        ".test(document.getElementById('robustness').textContent)",
        timeout=120_000,
    )
    text = page.inner_text("#robustness")
    m = re.search(r"max step down ([0-9.]+) mm, push \+([0-9.]+)/-([0-9.]+) m/s", text)
    assert m, text
    res = _js(page, "walkerDashboard.robustness")
    step = res["results"]["step_down"]["limit"]
    assert float(m.group(1)) == pytest.approx(step * 1000, abs=0.051)
    assert float(m.group(2)) == pytest.approx(res["results"]["push_forward"]["limit"], abs=0.0051)
    assert float(m.group(3)) == pytest.approx(res["results"]["push_backward"]["limit"], abs=0.0051)
    assert res["gait_index"] == 0 and "gait 1" in page.get_attribute("#robustness", "title")
    assert "rho" in page.inner_text("#stability")  # beside the spectral radius


def test_a_slider_clears_the_pushes(page):
    seq = _js(page, "walkerDashboard.seq")
    _js(page, "(() => { const r = document.getElementById('energy-range'); r.value = 815;"
        " r.dispatchEvent(new Event('input')); })()")  # fmt: skip
    page.wait_for_function(f"() => walkerDashboard.rendered > {seq}", timeout=60_000)
    page.wait_for_function("() => walkerDashboard.result.pushes.length === 0", timeout=60_000)
    assert _js(page, "walkerDashboard.pushes.pushes") == []
    assert page.locator("#push-readout").is_hidden()
    # a bad push value is refused with a message naming the field
    page.fill("#push-dx", "12")
    page.click("#push")
    page.wait_for_function("() => !document.getElementById('message').hidden", timeout=10_000)
    assert "push dx" in page.inner_text("#message")
    assert _js(page, "walkerDashboard.pushes.pushes") == []
