"""The dashboard under its real Content-Security-Policy (issue 13) in headless Debian Chromium:
the page, its Plotly panels, the viser 3D client in its iframe and both websockets all work with
a policy that allows only the page's own origin, and the browser reports no CSP violation. A
page on another origin cannot frame it. Polls with page.evaluate (Playwright's
wait_for_function uses eval, which the policy forbids, as it should)."""

from __future__ import annotations

import time

import pytest

from .dashboard_browser import ARGS, CHROMIUM, chromium_missing, serve

playwright_sync = pytest.importorskip("playwright.sync_api")

#: records every CSP violation of the page and of its frames (runs before any page script)
RECORD_VIOLATIONS = """
window.__csp = [];
document.addEventListener("securitypolicyviolation", (e) => {
  window.__csp.push(`${e.violatedDirective} blocked ${e.blockedURI} (${e.sourceFile})`);
});
"""

pytestmark = pytest.mark.skipif(
    chromium_missing(), reason="Debian chromium missing: apt-get install chromium"
)


@pytest.fixture(scope="module")
def base_url():
    from server.api.security import Security
    from server.app import create_app

    with serve(create_app(Security(bind_host="127.0.0.1"))) as url:
        yield url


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


def _poll(page_or_frame, expr: str, timeout: float = 40.0):
    t0 = time.monotonic()
    while True:
        value = page_or_frame.evaluate(expr)
        if value:
            return value
        assert time.monotonic() - t0 < timeout, f"timed out waiting for {expr}"
        time.sleep(0.2)


def test_dashboard_works_under_its_csp(base_url):
    """Cross-site: the CSP must allow only the page's own origin, and the page, Plotly and the
    viser client must still work under it (no violation reported)."""
    with playwright_sync.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            context = browser.new_context(viewport={"width": 1400, "height": 1000})
            context.add_init_script(RECORD_VIOLATIONS)
            page = context.new_page()
            console = []
            page.on("console", lambda m: console.append(m.text) if m.type == "error" else None)
            response = page.goto(base_url + "/")
            csp = response.headers["content-security-policy"]
            assert "default-src 'self'" in csp and "unsafe-eval" not in csp
            _poll(page, "window.walkerDashboard && walkerDashboard.rendered >= 1")
            _poll(page, "document.getElementById('fig3').data?.length > 0")  # Plotly drew
            _poll(page, "walkerDashboard.t > 0.3")  # the control socket pushes time
            _poll(page, "[...document.querySelectorAll('iframe')].some(f => f.src.includes("
                        "'/viser/'))")  # fmt: skip
            frame = next(f for f in page.frames if "/viser/" in f.url)
            _poll(frame, "document.querySelector('canvas') !== null", timeout=90)
            time.sleep(3.0)  # let SwiftShader draw a few frames
            box = page.locator("#viewer").bounding_box()
            shot = page.screenshot(clip=box, timeout=60_000, animations="allow")
            assert _non_blank_fraction(shot) > 0.05, "the 3D canvas looks blank under the CSP"
            violations = [("page", v) for v in page.evaluate("window.__csp")] + [
                ("viser", v) for v in frame.evaluate("window.__csp || []")
            ]
            # viser's client probes eval once (a feature test it survives: the scene above is
            # drawn); 'unsafe-eval' stays forbidden. Anything else is a real violation.
            violations = [v for v in violations if v != ("viser", "script-src blocked eval ()")]
            assert violations == [], violations
            assert not [c for c in console if "Content Security Policy" in c], console
            status = page.evaluate("fetch('/api/dashboard/status').then(r => r.json())")
            assert status["relays"] >= 1 and status["viser_clients"] >= 1  # the 3D view is live
        finally:
            browser.close()


def test_another_site_cannot_frame_the_dashboard(base_url):
    """Cross-site: no X-Frame-Options / frame-ancestors, so another site could frame the page
    (clickjacking). A page from another origin gets a blocked frame."""
    with playwright_sync.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = browser.new_page()
            page.set_content(f'<iframe id="f" src="{base_url}/" width="800" height="600"></iframe>')
            time.sleep(3.0)
            framed = [f for f in page.frames if f.url.startswith(base_url)]
            loaded = False
            for f in framed:
                try:
                    loaded = bool(f.evaluate("!!document.getElementById('sliders')"))
                except Exception:  # a blocked frame has no such document
                    loaded = False
            assert not loaded
        finally:
            browser.close()
