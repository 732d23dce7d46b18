"""The dashboard in headless Chromium (Debian's /usr/bin/chromium via Playwright), against a real
server on a free port: clean load, live sliders, URL state, reset, map clicks, independent tabs,
error messages, playback and clean session ends. Screenshots go to docs/screenshots/."""

from __future__ import annotations

import json
import time
import urllib.request
from pathlib import Path

import pytest

from walker_core import WalkerParams, simulate

from .dashboard_browser import chromium_missing
from .reference_solver import reference_simulate

playwright_sync = pytest.importorskip("playwright.sync_api")

SHOTS = Path(__file__).resolve().parents[1] / "docs" / "screenshots"

pytestmark = pytest.mark.skipif(
    chromium_missing(), reason="Debian chromium missing: apt-get install chromium"
)


def _status(base_url: str) -> dict:
    return json.loads(urllib.request.urlopen(base_url + "/api/dashboard/status").read())


def _own_state(tab) -> dict:
    """The tab's own session, as only it may read it (its session cookie carries the token)."""
    return tab.js(
        "fetch(`/api/dashboard/sessions/${walkerDashboard.sid}/state`).then(r => r.json())"
    )


class Tab:
    """One page with its console errors and every request URL recorded."""

    def __init__(self, browser, base_url: str, query: str = ""):
        # bypass_csp: Playwright's wait_for_function evaluates its predicate with eval, which the
        # page's CSP forbids; the page under its real CSP is tests/test_csp_browser.py
        self.context = browser.new_context(
            viewport={"width": 1500, "height": 1100}, bypass_csp=True
        )
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(base_url + "/" + query)
        self.wait_rendered(1)

    def _console(self, msg) -> None:
        if msg.type != "error":
            return
        url = (msg.location or {}).get("url", "")
        self.errors.append(f"{msg.text} ({url})")

    def js(self, expr: str):
        return self.page.evaluate(expr)

    def rendered(self) -> int:
        return int(self.js("walkerDashboard.rendered"))

    def wait_rendered(self, seq: int) -> None:
        # every panel drawn (those off screen are drawn when the page is idle)
        self.page.wait_for_function(
            f"() => window.walkerDashboard && walkerDashboard.renderedAll >= {seq}", timeout=30_000
        )

    def slide(self, name: str, shown: float) -> None:
        """Move a range slider like a user does (input events), wait for the panels."""
        before = int(self.js("walkerDashboard.seq"))
        self.js(
            f"(() => {{ const r = document.getElementById('{name}-range'); r.value = {shown};"
            " r.dispatchEvent(new Event('input')); })()"
        )
        self.page.wait_for_function(f"() => walkerDashboard.seq > {before}", timeout=20_000)
        self.wait_rendered(int(self.js("walkerDashboard.seq")))

    def value(self, name: str) -> float:
        return float(self.page.input_value(f"#{name}-number"))

    def readout(self) -> str:
        return self.page.inner_text("#readout")

    def panel_y(self, key: str, trace: int = 0) -> list[float]:
        return self.js(f"Array.from(document.getElementById('{key}').data[{trace}].y)")

    def close(self) -> None:
        self.context.close()


@pytest.fixture
def tab(browser, base_url):
    t = Tab(browser, base_url)
    yield t
    t.close()


def _non_blank_fraction(png: bytes) -> float:
    """Fraction of pixels that differ from the most common colour (the background)."""
    import io

    import numpy as np
    from matplotlib import image

    img = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(np.uint8)
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    return float(np.mean(np.any(np.abs(flat.astype(int) - background) > 12, axis=1)))


def test_page_loads_clean_offline_with_a_live_scene_and_full_panels(tab, base_url):
    page = tab.page
    # the viser client connected through the relay, and its scene animates
    page.wait_for_function("() => walkerDashboard.t > 0.3", timeout=30_000)
    time.sleep(2.0)  # let SwiftShader draw a few frames
    shot = page.locator("#viewer").screenshot()
    SHOTS.mkdir(parents=True, exist_ok=True)
    (SHOTS / "scene.png").write_bytes(shot)
    assert _non_blank_fraction(shot) > 0.05, "the 3D canvas looks blank"
    for key in ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"):
        n = tab.js(f"document.getElementById('{key}').data.map(t => t.x.length)")
        assert n and min(n) > 0, f"{key} has an empty trace: {n}"
    assert "walking for 10 s" in tab.readout()
    # mean speed of the assignment's 10 s run, (x_end - x_0) / t_end of the independent reference
    ref = reference_simulate(68.0, 10_000.0, 810.0, 10.0, 5e-3)
    assert f"{ref.final[0] / ref.end_time:.4f} m/s" in tab.readout()
    page.screenshot(path=str(SHOTS / "dashboard.png"), full_page=True)
    host = base_url.removeprefix("http://")
    leaving = [u for u in tab.requests if not u.startswith(("blob:", "data:", "about:"))
               and u.split("/")[2] != host]  # fmt: skip
    assert not leaving, f"requests left the machine: {leaving}"
    assert tab.errors == []
    assert any("/viser/" in u for u in tab.requests) and any(
        "plotly.min.js" in u for u in tab.requests
    )


@pytest.mark.parametrize(
    ("name", "shown", "expect"),
    [("touchdown_angle", 70.0, "touchdown_angle"), ("stiffness", 14.0, "stiffness"),
     ("energy", 830.0, "energy"), ("duration", 6.0, "duration")],
)  # fmt: skip
def test_each_slider_resimulates_and_updates_readout_panels_and_url(tab, name, shown, expect):
    readout, speed, energy = tab.readout(), tab.panel_y("fig4"), tab.panel_y("fig8", 2)
    tab.slide(name, shown)
    assert tab.value(name) == pytest.approx(shown)
    params = tab.js("walkerDashboard.result.params")
    si = shown * (1000 if name == "stiffness" else 1)
    if name == "duration":
        assert tab.js("walkerDashboard.result.duration") == si
        assert "for 6 s" in tab.readout()
    else:
        assert params[expect] == pytest.approx(si)
    assert tab.readout() != readout
    assert tab.panel_y("fig4") != speed
    if name == "energy":
        assert tab.panel_y("fig8", 2)[0] == pytest.approx(830.0, abs=1e-3)
        assert energy[0] == pytest.approx(810.0, abs=1e-3)
    assert f"{name}={si:g}" in tab.js("location.search")


def test_url_round_trips_parameters_and_reset_restores_the_assignment(browser, base_url):
    t = Tab(browser, base_url, "?touchdown_angle=69&stiffness=14000&energy=816&duration=5")
    try:
        assert [t.value(n) for n in ("touchdown_angle", "stiffness", "energy", "duration")] == [
            69.0, 14.0, 816.0, 5.0]  # fmt: skip
        p = t.js("walkerDashboard.result.params")
        assert (p["touchdown_angle"], p["stiffness"], p["energy"]) == (69.0, 14000.0, 816.0)
        shared = t.js("location.href")
        seq = t.rendered()
        t.page.click("#reset")
        t.wait_rendered(seq + 1)
        assert [t.value(n) for n in ("touchdown_angle", "stiffness", "energy")] == [68, 10, 810]
        assert "touchdown_angle=68&stiffness=10000&energy=810" in t.js("location.search")
    finally:
        t.close()
    again = Tab(browser, base_url, shared.split("/", 3)[3])  # a shared link reopens the walker
    try:
        assert again.js("walkerDashboard.result.params.stiffness") == 14000.0
    finally:
        again.close()


def test_bad_input_gets_a_message_naming_the_field_and_range(tab):
    tab.page.fill("#touchdown_angle-number", "120")
    tab.page.press("#touchdown_angle-number", "Enter")
    error = tab.page.inner_text("#touchdown_angle-error")
    assert "touchdown_angle" in error and "55" in error and "85" in error
    # a bad URL value is reported too, and the page still works
    page = tab.context.new_page()
    page.goto(tab.page.url.split("?")[0] + "?energy=abc")
    page.wait_for_function("() => walkerDashboard.rendered >= 1", timeout=30_000)
    assert "energy" in page.inner_text("#message")
    page.close()


def test_a_failed_request_shows_the_message(tab):
    tab.page.route("**/api/figures?*", lambda route: route.abort())
    tab.js(
        "(() => { const r = document.getElementById('energy-range'); r.value = 820;"
        " r.dispatchEvent(new Event('input')); })()"
    )
    tab.page.wait_for_selector("#message:not([hidden])", timeout=20_000)
    assert "unreachable" in tab.page.inner_text("#message")
    tab.page.unroute("**/api/figures?*")
    seq = tab.rendered()
    tab.slide("energy", 821)
    assert tab.rendered() > seq
    assert tab.page.is_hidden("#message")  # cleared once the server answers again


def test_a_fall_is_a_result_in_the_readout_panels_and_scene(tab, base_url):
    tab.slide("touchdown_angle", 75)
    out = tab.page.inner_text("#outcome")
    assert out.startswith("fell after")
    assert "fell at t" in tab.page.inner_text("#fig3-title")  # the figure's title, as HTML
    detail = _own_state(tab)
    assert detail["status"] == "fell" and detail["outcome_label"]


#: [page x, page y, t] of Figure 4's speed curve at the first sample at or after t = 5 s
FIG4_AT_5_S = (
    "(() => { const el = document.getElementById('fig4'); const xa = el._fullLayout.xaxis;"
    " const ya = el._fullLayout.yaxis; const r = el.getBoundingClientRect();"
    " const i = el.data[0].x.findIndex(v => v >= 5.0);"
    " return [r.left + xa._offset + xa.l2p(el.data[0].x[i]),"
    "         r.top + ya._offset + ya.l2p(el.data[0].y[i]), el.data[0].x[i]]; })()"
)


def test_playback_pause_seek_by_clicking_a_panel_and_cursor_follows(tab):
    tab.page.click("#play")  # pause
    tab.page.wait_for_function("() => !walkerDashboard.playing", timeout=15_000)
    box = tab.js(FIG4_AT_5_S)
    tab.page.mouse.click(box[0], box[1])
    tab.page.wait_for_function(
        f"() => Math.abs(walkerDashboard.t - {box[2]}) < 0.05", timeout=15_000
    )
    tab.page.wait_for_function(
        "() => Math.abs(document.querySelector('#fig5 .cursor').dataset.x"
        " - walkerDashboard.t) < 0.02",
        timeout=15_000,
    )
    t_paused = tab.js("walkerDashboard.t")
    time.sleep(0.5)
    assert tab.js("walkerDashboard.t") == t_paused  # paused stays paused
    tab.page.select_option("#speed", "4")
    tab.page.click("#play")
    tab.page.wait_for_function(f"() => walkerDashboard.t > {t_paused} + 1.0", timeout=20_000)


def test_downloads_trajectory_csv_json_and_3d_animation_html(tab, browser, tmp_path):
    """The downloads hold the tab's run (compared with simulate by content), and the 3D
    animation plays from file:// with every non-file request blocked."""
    run = simulate(WalkerParams(), duration=10.0, sample_dt=5e-3)  # the page's default run
    csv = tab.js("fetch(document.getElementById('download-csv').href).then(r => r.text())")
    assert csv == run.to_csv()
    data = tab.js("fetch(document.getElementById('download-json').href).then(r => r.json())")
    assert data["status"] == "completed" and data["metrics"] == run.metrics.to_dict()
    assert (
        data["x"] == run.x.tolist() and data["legs"][1]["force_y"] == run.legs[1].force_y.tolist()
    )
    assert [e["t"] for e in data["events"]] == [e.t for e in run.events]
    tab.slide("duration", 2)
    html = tab.js("fetch(document.getElementById('download-html').href).then(r => r.text())")
    assert html.lstrip().lower().startswith("<!doctype html")
    path = tmp_path / "walker-3d.html"
    path.write_text(html)

    context = browser.new_context(viewport={"width": 900, "height": 650})
    requests, sockets, errors = [], [], []

    def only_files(route):
        url = route.request.url
        requests.append(url)
        if url.startswith(("file://", "data:", "blob:")):
            route.continue_()
        else:
            route.abort()

    try:
        context.route("**/*", only_files)
        page = context.new_page()
        page.on("websocket", lambda ws: sockets.append(ws.url))
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(path.as_uri())
        slider = page.locator("[role=slider]").first
        slider.wait_for(state="attached", timeout=60_000)
        # the recording lasts the run's frames at 30 frames/s: floor(2 s * 30) + 1 frames
        assert float(slider.get_attribute("aria-valuemax")) == pytest.approx(61 / 30, abs=1e-6)
        times = set()
        deadline = time.monotonic() + 60
        while len(times) < 4 and time.monotonic() < deadline:
            times.add(round(float(slider.get_attribute("aria-valuenow")), 3))
            time.sleep(0.2)
        assert len(times) >= 4, f"the animation does not play: playback time stays at {times}"
        time.sleep(1.0)
        shot = page.locator("canvas").first.screenshot(timeout=120_000)
        assert _non_blank_fraction(shot) > 0.02, "the exported 3D scene looks blank"
        leaving = [u for u in requests if not u.startswith(("file://", "data:", "blob:"))]
        assert not leaving and not sockets, (leaving, sockets)
        assert requests and requests[0].startswith("file://")
        assert errors == []
    finally:
        context.close()


def test_two_tabs_stay_independent(browser, base_url):
    a, b = Tab(browser, base_url), Tab(browser, base_url)
    try:
        a.slide("stiffness", 20)
        a.page.click("#play")  # pause a only
        a.page.wait_for_function("() => !walkerDashboard.playing", timeout=15_000)
        da, db = _own_state(a), _own_state(b)
        assert da["params"]["stiffness"] == 20000.0 and db["params"]["stiffness"] == 10000.0
        assert not da["playing"] and db["playing"]
        assert b.value("stiffness") == 10.0
        assert b.js("walkerDashboard.result.params.stiffness") == 10000.0
        assert da["connected"] and db["connected"]  # each has its own viser client
    finally:
        a.close()
        b.close()


def test_clicking_a_stability_map_cell_sets_the_sliders(tab):
    """The map job is answered by a stand-in (a finished 3 x 2 result), so this checks the panel."""
    result = {"x_values": [66.0, 68.0, 70.0], "y_values": [8000.0, 14000.0],
              "spectral_radius": [[0.5, 1.2, None], [0.9, 0.99, 3.0]], "fixed_name": "energy",
              "fixed_value": 810.0}  # fmt: skip
    job = {"id": "stand-in", "status": "finished", "done": 6, "total": 6, "result": result}
    tab.page.route("**/api/stability-maps", lambda route: route.fulfill(json=job))

    # the page asks for the figure of the job by its id: drawn by the server from the stand-in
    def figure(route):
        query = route.request.url.split("?", 1)[1]
        url = tab.page.url.split("?")[0].rstrip("/") + "/api/figures/stability-map?" + query
        req = urllib.request.Request(url, data=json.dumps(result).encode(),
                                     headers={"Content-Type": "application/json"})  # fmt: skip
        route.fulfill(json=json.loads(urllib.request.urlopen(req).read()))

    tab.page.route("**/api/figures/stability-map/stand-in?*", figure)
    tab.page.click("#map-compute")
    tab.page.wait_for_function(  # the coarse picture first (the same stand-in), then the map
        "() => / cells stable/.test(document.getElementById('map-status').textContent)",
        timeout=20_000,
    )
    assert tab.js("document.getElementById('stability-map').data.length") >= 3
    assert "3 of 6 cells stable" in tab.page.inner_text("#map-status")
    tab.page.locator("#stability-map").scroll_into_view_if_needed()  # below the first screen
    xy = tab.js(
        "(() => { const el = document.getElementById('stability-map'); const f = el._fullLayout;"
        " const r = el.getBoundingClientRect();"
        " return [r.left + f.xaxis._offset + f.xaxis.l2p(70), r.top + f.yaxis._offset"
        " + f.yaxis.l2p(14)]; })()"
    )
    seq = tab.rendered()
    tab.page.mouse.click(xy[0], xy[1])
    tab.wait_rendered(seq + 1)
    assert (tab.value("touchdown_angle"), tab.value("stiffness")) == (70.0, 14.0)
    star = tab.js(
        "document.getElementById('stability-map').data.find(t => t.name === 'current parameters')"
    )
    assert (star["x"][0], star["y"][0]) == (70.0, 14.0)


def test_sessions_end_cleanly_when_tabs_close(browser, base_url):
    first = Tab(browser, base_url)
    first.close()
    _wait_idle(base_url)
    threads_before = _status(base_url)["own_threads"]
    tabs = [Tab(browser, base_url) for _ in range(3)]
    for _ in range(200):
        status = _status(base_url)
        if status["relays"] >= 3 and status["viser_clients"] >= 3:
            break
        time.sleep(0.1)
    assert status["sessions"] == 3 and status["relays"] == 3 and status["viser_clients"] == 3
    for t in tabs:
        t.close()
    status = _wait_idle(base_url)
    assert status["own_threads"] == threads_before, "a thread outlived its tab"


def _wait_idle(base_url: str) -> dict:
    for _ in range(300):  # a closed tab's session lives on for its grace time (5 s)
        status = _status(base_url)
        if status["sessions"] == status["viser_clients"] == status["relays"] == 0:
            return status
        time.sleep(0.1)
    raise AssertionError(f"sessions did not end: {status}")
