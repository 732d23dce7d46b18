"""`walker serve`: run the REST API and the dashboard with uvicorn."""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile

from ._common import CommandError

LOG_LEVELS = ("critical", "error", "warning", "info", "debug", "trace")


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid port {text!r}: need an integer") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is out of range: need 0 <= port <= 65535")
    return port


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid workers {text!r}: need an integer") from None
    if not 1 <= n <= 64:
        raise argparse.ArgumentTypeError(f"workers = {n} is out of range: need 1 <= workers <= 64")
    return n


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="serve the REST API and the dashboard (uvicorn)")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (127.0.0.1)")
    p.add_argument("--port", type=_port, default=8000, help="TCP port (8000; 0 picks a free one)")
    p.add_argument(
        "--workers",
        type=_workers,
        default=1,
        help="server processes (1). Each has its own simulation cache and map process pool; "
        "map jobs are shared through a temporary directory",
    )
    p.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also accept websockets and requests from pages at this origin (scheme://host[:port];"
        " repeatable). By default only the server's own pages may use it",
    )
    p.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="when bound to a loopback address, also accept this Host header (a reverse proxy's "
        "name; repeatable). By default only localhost, 127.0.0.1 and [::1]",
    )
    p.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="uvicorn log level")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from ..api.jobs import SHARED_DIR_ENV
    from ..api.security import Security
    from ..app import UVICORN_SETTINGS

    for origin in args.allow_origin:
        if origin != "*" and not origin.startswith(("http://", "https://")):
            raise CommandError(
                f"--allow-origin {origin!r}: need scheme://host[:port], e.g. http://example.org"
            )
    security = Security(
        bind_host=args.host,
        allow_hosts=tuple(h.lower() for h in args.allow_host),
        allow_origins=tuple(o.lower().rstrip("/") for o in args.allow_origin),
    )
    os.environ.update(security.env())  # read by every server process's create_app()

    shared = None
    if args.workers > 1 and not os.environ.get(SHARED_DIR_ENV):
        # the workers mirror their stability-map jobs here, so any of them can answer a poll
        shared = tempfile.mkdtemp(prefix="walker-map-jobs-")
        os.environ[SHARED_DIR_ENV] = shared
    try:
        uvicorn.run(
            "server.app:create_app",
            factory=True,
            host=args.host,
            port=args.port,
            workers=args.workers if args.workers > 1 else None,
            log_level=args.log_level,
            **UVICORN_SETTINGS,
        )
    except OSError as exc:  # e.g. the port is taken
        raise CommandError(f"cannot listen on {args.host}:{args.port}: {exc.strerror}") from exc
    finally:
        if shared is not None:
            shutil.rmtree(shared, ignore_errors=True)
            os.environ.pop(SHARED_DIR_ENV, None)
    return 0
