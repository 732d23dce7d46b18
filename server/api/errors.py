"""Every error the API returns is a 4xx `ErrorResponse` naming the field and its allowed range:
handlers for request validation, `ValueError`s from `walker_core`, HTTP errors, and a pure-ASGI
guard on `/api/` requests with a body (after routing is known to accept the method, so a wrong
method is 405): content type -> 415, size -> 413, a body that is not UTF-8 JSON text (a charset
other than utf-8, UTF-16/32, a byte-order mark, nesting deeper than MAX_JSON_DEPTH, a number
with more digits than Python converts) -> 400 with that reason. Malformed JSON is 422."""

from __future__ import annotations

import json
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .encoding import ORJSONResponse, dumps
from .limits import MAX_BODY_BYTES, MAX_JSON_DEPTH
from .schemas import ALLOWED, ErrorResponse

GROUND_KINDS = ("flat", "steps", "rough")

#: the 422 answer every validated route documents (400 / 413 / 415 from the request guard are
#: added to every /api/ POST by `document_errors`)
VALIDATION_ERRORS = {
    422: {"model": ErrorResponse, "description": "A field is missing, malformed or out of range."},
}

#: 503 of a route whose large answers count against the bytes-in-flight budget (`flow`)
BUSY = {
    503: {"model": ErrorResponse, "description": "Too many large answers being sent to other "
          "clients at once; retry after `Retry-After` seconds."},
}  # fmt: skip

_LEADING_FIELD = re.compile(r"^([a-z_][a-z0-9_.]*)(?=[ :])")
#: words a message may start with that are fields (numpy's "could not ..." or "setting an
#: array element ..." are not)
KNOWN_FIELDS = set(ALLOWED) | {
    "duration", "sample_dt", "start", "touchdown_angles", "stiffnesses", "energies", "rtol",
    "atol", "seq", "session", "params", "body", "request", "x_values", "y_values",
    "spectral_radius", "marker_x", "marker_y", "job_id", "id",
}  # fmt: skip


def leading_field(message: str) -> str:
    """The field a message starts with ('stiffness = -1 ...' -> 'stiffness'), or ''."""
    m = _LEADING_FIELD.match(message)
    if m is None:
        return ""
    name = m.group(1)
    return name if name.split(".")[0] in KNOWN_FIELDS else ""


def error_body(detail: str, errors: list[dict[str, str]] | None = None) -> dict[str, Any]:
    return {"detail": detail, "errors": errors or []}


def _field_error(err: dict[str, Any]) -> dict[str, str]:
    loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path")]
    if len(loc) > 1 and loc[0] == "ground" and loc[1] in GROUND_KINDS:
        del loc[1]  # the union's tag: ground.steps.0.height -> ground.steps.0.height, not twice
    kind = err.get("type", "value_error")
    msg = str(err.get("msg", "invalid value"))
    if kind == "json_invalid":
        ctx = err.get("ctx") or {}
        where = f" at position {loc[-1]}" if loc else ""
        detail = ctx.get("error", msg)
        return {"field": "", "type": kind,
                "message": f"request body: malformed JSON{where}: {detail}"}  # fmt: skip
    msg = msg.removeprefix("Value error, ")
    field = ".".join(loc)
    if not field and kind in ("model_attributes_type", "dict_type", "model_type"):
        return {"field": "", "type": kind, "message": "request body: must be a JSON object"}
    if not field:
        return {"field": leading_field(msg), "type": kind, "message": msg}
    name = loc[-1]
    if kind == "extra_forbidden":
        message = f"{field}: unknown field"
    elif kind == "missing":
        message = f"{field}: required"
    else:
        message = f"{field}: {msg[0].lower() + msg[1:]}"
        if "input" in err and not isinstance(err["input"], dict | list):
            message += f" (got {err['input']!r})"
    if name in ALLOWED and kind != "extra_forbidden":
        message += f"; allowed: {ALLOWED[name]}"
    return {"field": field, "type": kind, "message": message}


async def _validation_error(_: Request, exc: RequestValidationError) -> ORJSONResponse:
    errors = [_field_error(e) for e in exc.errors()]
    detail = "; ".join(e["message"] for e in errors) or "invalid request"
    return ORJSONResponse(error_body(detail, errors), status_code=422)


async def _value_error(_: Request, exc: ValueError) -> ORJSONResponse:
    """A ValueError from walker_core: its message names the field (e.g. 'energy = ... too low')."""
    msg = str(exc)
    field = leading_field(msg)
    return ORJSONResponse(
        error_body(msg, [{"field": field, "type": "value_error", "message": msg}]), status_code=422
    )


async def _http_error(_: Request, exc: StarletteHTTPException) -> ORJSONResponse:
    detail = str(exc.detail)
    if exc.status_code == 400 and detail == "There was an error parsing the body":
        detail = "request body: malformed JSON: not valid UTF-8 JSON text"
    return ORJSONResponse(error_body(detail), status_code=exc.status_code, headers=exc.headers)


def install_handlers(app: FastAPI) -> None:
    """The handlers, the guard, and an OpenAPI document that says what they return."""
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(ValueError, _value_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_middleware(RequestGuard)
    default_openapi = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = document_errors(default_openapi())
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


_GUARD_RESPONSES = {
    "400": "The body is not UTF-8 JSON text (or charset is not utf-8, or it is nested deeper "
    f"than {MAX_JSON_DEPTH} levels, or a number has more than 4300 digits).",
    "413": f"Request body larger than {MAX_BODY_BYTES} bytes.",
    "415": "Content-Type is not application/json.",
    "422": "A field is missing, malformed or out of range.",
}


def document_errors(spec: dict[str, Any]) -> dict[str, Any]:
    """Every 4xx of every route, including routes other parts add, has the ErrorResponse shape
    (FastAPI's default `HTTPValidationError` is replaced), and every /api/ POST, PUT or PATCH
    lists the guard's 400 / 413 / 415."""
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    model = ErrorResponse.model_json_schema(ref_template="#/components/schemas/{model}")
    schemas.update(model.pop("$defs", {}))
    schemas["ErrorResponse"] = model
    ref = {"$ref": "#/components/schemas/ErrorResponse"}
    if "HTTPValidationError" in schemas:
        schemas["HTTPValidationError"] = ref
    for path, item in spec.get("paths", {}).items():
        for method, op in item.items():
            if not isinstance(op, dict) or "responses" not in op:
                continue
            if path.startswith("/api/") and method in ("post", "put", "patch"):
                for code, text in _GUARD_RESPONSES.items():
                    op["responses"].setdefault(
                        code,
                        {"description": text, "content": {"application/json": {"schema": ref}}},
                    )
    return spec


class RequestGuard:
    """For requests under /api/ with a body: 415 unless the content type is JSON, 413 if the body
    is larger than MAX_BODY_BYTES. The checked body is replayed to the app."""

    def __init__(self, app: ASGIApp, max_bytes: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or not scope["path"].startswith("/api/")
            or scope["method"] not in ("POST", "PUT", "PATCH")
            or not _route_accepts(scope)  # the router answers 404 / 405 itself
        ):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        media, _, params = headers.get("content-type", "").partition(";")
        media = media.strip().lower()
        if media != "application/json":
            got = f"got {media!r}" if media else "none was given"
            await _send_error(send, 415, f"Content-Type must be application/json; {got}")
            return
        charset = _charset(params)
        if charset is not None and charset.lower() not in ("utf-8", "utf8"):
            await _send_error(send, 400, f"Content-Type charset = {charset!r} is not accepted: "
                              "the body must be UTF-8 (charset=utf-8, or no charset)")  # fmt: skip
            return
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await _send_error(send, 413, self._too_large(int(length)))
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await _send_error(send, 413, self._too_large(size))
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        problem = json_text_problem(body)
        if problem is not None:
            await _send_error(send, 400, problem)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    def _too_large(self, size: int) -> str:
        return f"request body: {size} bytes is too large; at most {self.max_bytes} bytes"


def _route_accepts(scope: Scope) -> bool:
    """Whether a route of the app takes this path with this method."""
    router = getattr(scope.get("app"), "router", None)
    if router is None:
        return True
    return any(route.matches(scope)[0] == Match.FULL for route in router.routes)


def _charset(params: str) -> str | None:
    for part in params.split(";"):
        name, _, value = part.partition("=")
        if name.strip().lower() == "charset":
            return value.strip().strip('"')
    return None


_BOMS = {b"\xef\xbb\xbf": "UTF-8", b"\xff\xfe": "UTF-16/32", b"\xfe\xff": "UTF-16",
         b"\x00\x00\xfe\xff": "UTF-32"}  # fmt: skip


def _depth(text: str) -> int:
    """Deepest nesting of arrays and objects in JSON text (strings skipped)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def json_text_problem(body: bytes) -> str | None:
    """Why body is not UTF-8 JSON text the API can read, or None (malformed JSON is left to
    the validation handler, which names the position)."""
    for bom, name in _BOMS.items():
        if body.startswith(bom):
            return f"request body: starts with a {name} byte-order mark; send UTF-8 without one"
    if b"\x00" in body:
        return "request body: contains NUL bytes (UTF-16 or UTF-32?); send UTF-8 JSON text"
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        byte = body[exc.start]
        return f"request body: not valid UTF-8 (byte {byte:#04x} at position {exc.start})"
    if text.count("[") + text.count("{") > MAX_JSON_DEPTH:
        deepest = _depth(text)
        if deepest > MAX_JSON_DEPTH:
            return f"request body: JSON nested {deepest} levels deep; at most {MAX_JSON_DEPTH}"
    try:
        json.loads(text)
    except json.JSONDecodeError:
        return None
    except ValueError:  # int('9' * 5000): over Python's digit limit, and far out of any range
        return "request body: a number has more than 4300 digits; no field accepts it"
    except RecursionError:
        return f"request body: JSON nested too deeply; at most {MAX_JSON_DEPTH} levels"
    return None


async def _send_error(send: Send, status: int, detail: str) -> None:
    body = dumps(error_body(detail))
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})  # fmt: skip
    await send({"type": "http.response.body", "body": body})
