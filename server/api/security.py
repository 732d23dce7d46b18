"""Cross-site protection for the whole app (API, dashboard and both websockets), as one pure-ASGI
middleware (`SiteGuard`):

- `Origin`: a websocket handshake, or a request that changes something (POST, PUT, PATCH,
  DELETE), whose `Origin` is neither the request's own host nor in `--allow-origin` is refused
  (403; a websocket is closed before it opens). No `Origin` (curl, scripts): allowed, since only
  browsers send one and only browsers carry a student's ambient access.
- `Host`: when the server is bound to a loopback address, a `Host` other than localhost /
  127.0.0.1 / [::1] (or an `--allow-host` name) is refused with 421: a page on another site
  that rebinds its DNS name to 127.0.0.1 reaches nothing.
- Every HTTP answer gets `X-Content-Type-Options: nosniff`, `X-Frame-Options: SAMEORIGIN`,
  `Referrer-Policy: same-origin` and a Content-Security-Policy that allows only the page's own
  origin (`CSP`; a route may send its own, e.g. /docs).

`walker serve` passes its options through the environment (`SECURITY_ENV`), so every server
worker process gets the same settings; `Security.from_env()` reads them.
"""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .encoding import dumps

SECURITY_ENV = {
    "bind_host": "WALKER_BIND_HOST",
    "allow_hosts": "WALKER_ALLOW_HOSTS",
    "allow_origins": "WALKER_ALLOW_ORIGINS",
}
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")

#: Only this origin: scripts and styles from the page's own files (viser's client and Plotly
#: set inline styles), images, fonts and workers from itself (data:/blob: URLs are made by the
#: page itself), websockets and fetches to itself, framed only by itself (the 3D viewer iframe).
CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; "
    "worker-src 'self' blob:; frame-src 'self'; frame-ancestors 'self'; object-src 'none'; "
    "base-uri 'self'; form-action 'self'"
)
#: The viser client page (/viser/): the same, except that its single-file build is one inline
#: loader that decompresses the client with WebAssembly and inserts it as an inline module, so
#: inline scripts and WebAssembly compilation are allowed there (still nothing from elsewhere;
#: the page is a static file of the viser package, with no content from requests).
#: (Also connect-src data: and 'unsafe-eval': viser fetches its own WebAssembly and environment
#: map as data: URLs, and its WebAssembly glue builds a function from a string; without them the
#: page logs errors and lights the scene without its environment map; blob: for its workers.)
VISER_CSP = CSP.replace(
    "script-src 'self'", "script-src 'self' 'unsafe-inline' 'unsafe-eval' 'wasm-unsafe-eval'"
).replace("connect-src 'self'", "connect-src 'self' data: blob:")
_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"SAMEORIGIN"),
    (b"referrer-policy", b"same-origin"),
]
_UNSAFE_METHODS = ("POST", "PUT", "PATCH", "DELETE")


def _split(text: str | None) -> tuple[str, ...]:
    return tuple(p.strip() for p in (text or "").split(",") if p.strip())


def is_loopback(host: str | None) -> bool:
    if not host:
        return False
    if host.strip("[]").lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _hostname(host_header: str) -> str:
    """'127.0.0.1:8000' -> '127.0.0.1', '[::1]:80' -> '::1', 'Example.ORG' -> 'example.org'."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1:].split("]")[0]
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


@dataclass(frozen=True)
class Security:
    """bind_host: the address served (None: unknown, no Host check); allow_hosts: extra Host
    names accepted on loopback (reverse proxies; '*' any); allow_origins: extra page origins
    (scheme://host[:port]) that may open websockets and send requests ('*' any)."""

    bind_host: str | None = None
    allow_hosts: tuple[str, ...] = ()
    allow_origins: tuple[str, ...] = ()

    @classmethod
    def from_env(cls) -> Security:
        env = {k: os.environ.get(v) for k, v in SECURITY_ENV.items()}
        return cls(
            bind_host=env["bind_host"] or None,
            allow_hosts=tuple(h.lower() for h in _split(env["allow_hosts"])),
            allow_origins=tuple(o.lower().rstrip("/") for o in _split(env["allow_origins"])),
        )

    def env(self) -> dict[str, str]:
        """The environment variables that give these settings to `from_env`."""
        return {
            SECURITY_ENV["bind_host"]: self.bind_host or "",
            SECURITY_ENV["allow_hosts"]: ",".join(self.allow_hosts),
            SECURITY_ENV["allow_origins"]: ",".join(self.allow_origins),
        }

    def host_problem(self, host_header: str | None) -> str | None:
        if not is_loopback(self.bind_host) or "*" in self.allow_hosts:
            return None
        name = _hostname(host_header or "")
        if name in LOOPBACK_NAMES or is_loopback(name) or name in self.allow_hosts:
            return None
        if host_header and host_header.strip().lower() in self.allow_hosts:
            return None
        return (
            f"Host: {host_header!r} is not accepted by a server bound to {self.bind_host} "
            "(only localhost, 127.0.0.1 and [::1]; `walker serve --allow-host NAME` adds one)"
        )

    def origin_problem(self, origin: str | None, host_header: str | None) -> str | None:
        if origin is None:
            return None
        o = origin.strip().lower().rstrip("/")
        if "*" in self.allow_origins or o in self.allow_origins:
            return None
        parts = urlsplit(o)
        if (
            parts.scheme in ("http", "https")
            and host_header
            and (parts.netloc == host_header.strip().lower())
        ):
            return None
        return (
            f"Origin: {origin!r} is not this server's own ({host_header!r}); a page on another "
            "site may not use it (`walker serve --allow-origin URL` allows one)"
        )


class SiteGuard:
    """The middleware described in the module docstring."""

    def __init__(self, app: ASGIApp, security: Security | None = None) -> None:
        self.app = app
        self.security = security if security is not None else Security.from_env()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host")
        status, problem = 421, self.security.host_problem(host)
        if problem is None and (scope["type"] == "websocket" or scope["method"] in _UNSAFE_METHODS):
            status, problem = 403, self.security.origin_problem(headers.get("origin"), host)
        if problem is not None:
            if scope["type"] == "websocket":
                # closing before accepting: the handshake is answered 403 and never opens
                await send({"type": "websocket.close", "code": 1008, "reason": problem[:120]})
                return
            body = dumps({"detail": problem, "errors": []})
            await send({"type": "http.response.start", "status": status,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(body)).encode()), *_HEADERS,
                                    (b"content-security-policy", CSP.encode())]})  # fmt: skip
            await send({"type": "http.response.body", "body": body})
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                raw = list(message.get("headers", []))
                names = {k.lower() for k, _ in raw}
                raw.extend(h for h in _HEADERS if h[0] not in names)
                if b"content-security-policy" not in names:
                    raw.append((b"content-security-policy", CSP.encode()))
                message = {**message, "headers": raw}
            await send(message)

        await self.app(scope, receive, send_with_headers)
