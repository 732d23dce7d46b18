"""The REST API under /api/ (plus the offline docs page at /docs): thin routes, one module per
resource (`meta`, `simulate`, `gaits`, `robustness`, `branches`, `maps`), that validate with the
models in `schemas`, call `walker_core` off the event loop (`runtime`: thread pools, the
analysis threads taking turns between clients in `fair`, caches, map jobs in `jobs`), and
encode with orjson (`encoding`). `errors` turns every bad request into a 4xx naming the field;
`limits` holds every bound. Exposes `mount(app)`, `lifespan(app)` and `runtime(app)`; imports
nothing from `server.dashboard`, `server.report` or `server.cli`.
"""

from __future__ import annotations

from fastapi import FastAPI

from . import branches, docs, errors, gaits, maps, meta, robustness, simulate
from .runtime import Runtime, lifespan, runtime, warm_up

__all__ = ["Runtime", "lifespan", "mount", "runtime", "warm_up"]


def mount(app: FastAPI) -> None:
    """Add the API routes, the error handlers, the request guard and /docs to `app`."""
    errors.install_handlers(app)
    for part in (meta, simulate, gaits, robustness, branches, maps):
        app.include_router(part.router)
    docs.mount(app)
