"""The page and what it loads: `GET /` (`webui/index.html`), `/ui/...` (its CSS and ES modules),
`/vendor/plotly.min.js` (from the installed plotly package), `/viser/` (viser's prebuilt client)
and the websocket `/viser/ws/{session}/{token}`, relayed to the private viser port.
"""

from __future__ import annotations

from pathlib import Path

import viser
from fastapi import FastAPI, Request, WebSocket
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from ..api.security import VISER_CSP
from . import relay

WEBUI_DIR = (Path(__file__).parent.parent / "webui").resolve()  # server/webui -> ../webui
PLOTLY_JS = Path(__import__("plotly").__file__).parent / "package_data" / "plotly.min.js"
VISER_CLIENT = Path(viser.__file__).parent / "client" / "build" / "index.html"
# Loaded first in viser's page: its chrome hidden, its animation frames gated by the dashboard.
VISER_EMBED = (
    '<link rel="stylesheet" href="/ui/viser-embed.css"><script src="/ui/viser-embed.js"></script>'
)


def viser_page() -> str:
    """viser's prebuilt client page with the dashboard's embed files first in its head."""
    html = VISER_CLIENT.read_text(encoding="utf-8")
    head = html.index("<head>") + len("<head>")
    return html[:head] + VISER_EMBED + html[head:]


def mount(app: FastAPI) -> None:
    """Add the page, its static files and the viser client and relay to app."""

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        return FileResponse(WEBUI_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_js() -> FileResponse:
        return FileResponse(
            PLOTLY_JS,
            media_type="text/javascript",
            headers={"Cache-Control": "public, max-age=86400"},
        )

    @app.get("/viser", include_in_schema=False)
    async def viser_redirect(request: Request) -> RedirectResponse:
        query = request.url.query
        return RedirectResponse("/viser/" + (f"?{query}" if query else ""))

    viser_html = viser_page()

    @app.get("/viser/", include_in_schema=False)
    async def viser_client() -> HTMLResponse:
        return HTMLResponse(
            viser_html,
            headers={"Cache-Control": "public, max-age=3600", "Content-Security-Policy": VISER_CSP},
        )

    @app.websocket("/viser/ws/{sid}/{token}")
    async def viser_ws(websocket: WebSocket, sid: str, token: str) -> None:
        await relay.viewer(websocket, sid, token, websocket.app.state.relay_stats)

    app.mount("/ui", StaticFiles(directory=WEBUI_DIR), name="ui")
