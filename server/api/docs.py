"""The OpenAPI docs page at /docs, working offline: the Swagger UI script and style sheet are
served from the `swagger-ui-py` package's copy of swagger-ui-dist, never from a CDN."""

from __future__ import annotations

import base64
import hashlib
import re
from importlib.resources import files

from fastapi import FastAPI, HTTPException
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, Response

from .security import CSP

_ASSETS = {
    "swagger-ui-bundle.js": "text/javascript; charset=utf-8",
    "swagger-ui.css": "text/css; charset=utf-8",
    "favicon-32x32.png": "image/png",
}


def _asset(name: str) -> bytes:
    return files("swagger_ui").joinpath("static", name).read_bytes()


_INLINE_SCRIPT = re.compile(r"<script>(.*?)</script>", re.S)


def _csp_for(html: str) -> str:
    """The app's own-origin policy, plus the hash of the page's one inline start-up script."""
    hashes = " ".join(
        "'sha256-" + base64.b64encode(hashlib.sha256(m.encode()).digest()).decode() + "'"
        for m in _INLINE_SCRIPT.findall(html)
    )
    return CSP.replace("script-src 'self'", f"script-src 'self' {hashes}".rstrip())


def mount(app: FastAPI) -> None:
    """GET /docs and /docs/assets/{name}."""
    cache: dict[str, bytes] = {}

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        page = get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title=f"{app.title} - API docs",
            swagger_js_url="/docs/assets/swagger-ui-bundle.js",
            swagger_css_url="/docs/assets/swagger-ui.css",
            swagger_favicon_url="/docs/assets/favicon-32x32.png",
        )
        page.headers["Content-Security-Policy"] = _csp_for(page.body.decode())
        return page

    @app.get("/docs/assets/{name}", include_in_schema=False)
    async def docs_asset(name: str) -> Response:
        if name not in _ASSETS:
            raise HTTPException(404, f"no docs asset {name!r}")
        if name not in cache:
            cache[name] = _asset(name)
        return Response(
            cache[name], media_type=_ASSETS[name], headers={"Cache-Control": "max-age=86400"}
        )
