"""Every error the service answers is ``{"error": {"code", "message", ...}}`` with a 4xx status.

:func:`install` registers the handlers on an app. A :class:`~packseq.errors.PackseqError` raised anywhere
below a route becomes the status and code that :data:`packseq.server.errors.ERROR_CODES` gives its class.
Request validation errors become 422 ``validation_error`` with the failing field locations; a body that
is not JSON becomes 400 ``malformed_json``. Only a bug in packseq can produce a 5xx (``internal_error``).
:class:`BodyGuardMiddleware` refuses oversized and non-JSON bodies before any route parses them.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from typing import Any

import orjson
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from packseq.errors import PackseqError, UnknownObjectError
from packseq.server.errors import REQUEST_CODES, BodyTooLarge, UnsupportedMediaType, status_and_code

__all__ = ["BodyGuardMiddleware", "error_body", "install", "json_response", "packseq_error_response"]

log = logging.getLogger("packseq.server")


def json_response(content: Any, status: int = 200, headers: dict[str, str] | None = None) -> Response:
    """A JSON response serialised by orjson (the routes build these directly: no second validation pass)."""
    return Response(orjson.dumps(content), status_code=status, headers=headers, media_type="application/json")


def error_body(code: str, message: str, **extra: Any) -> dict[str, Any]:
    """The one error shape: ``{"error": {"code", "message", ...}}``."""
    return {"error": {"code": code, "message": message, **extra}}


def packseq_error_response(exc: PackseqError) -> Response:
    """The response for a packseq error (also used by the body-size middleware)."""
    status, code = status_and_code(exc)
    extra: dict[str, Any] = {}
    if isinstance(exc, UnknownObjectError):
        extra["name"] = exc.name
        extra["suggestions"] = list(exc.suggestions)
    for attr in ("field", "session_id", "limit"):
        value = getattr(exc, attr, None)
        if isinstance(value, str | int | float):
            extra[attr] = value
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    return json_response(error_body(code, str(exc), **extra), status, headers)


async def _packseq_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, PackseqError)
    return packseq_error_response(exc)


def _loc(loc: tuple[Any, ...] | list[Any]) -> str:
    """``("body", "objects", 3)`` -> ``"body.objects[3]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


async def _validation_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestValidationError)
    errors = list(exc.errors())
    for err in errors:
        if err.get("type") == "json_invalid":
            ctx = err.get("ctx") or {}
            detail = ctx.get("error", "invalid JSON")
            loc: Sequence[Any] = err.get("loc") or ()
            position = loc[1] if len(loc) > 1 and isinstance(loc[1], int) else None
            message = f"request body is not valid JSON: {detail}"
            if position is not None:
                message += f" (at byte {position})"
            return json_response(error_body("malformed_json", message), REQUEST_CODES["malformed_json"][0])
    items = [
        {"loc": _loc(e.get("loc", ())), "message": str(e.get("msg", "")), "type": str(e.get("type", ""))}
        for e in errors
    ]
    summary = "; ".join(f"{i['loc']}: {i['message']}" for i in items[:5])
    if len(items) > 5:
        summary += f"; and {len(items) - 5} more"
    status = REQUEST_CODES["validation_error"][0]
    return json_response(error_body("validation_error", f"invalid request: {summary}", fields=items), status)


_HTTP_CODES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed", 413: "body_too_large"}


async def _http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, StarletteHTTPException)
    code = _HTTP_CODES.get(exc.status_code, f"http_{exc.status_code}")
    if exc.status_code == 400 and "parsing the body" in str(exc.detail):
        # FastAPI's body reader gave up (invalid UTF-8, nesting too deep for the JSON parser, ...)
        message = "request body is not valid JSON (it must be UTF-8 text, nested at most a few hundred levels)"
        return json_response(error_body("malformed_json", message), REQUEST_CODES["malformed_json"][0])
    if exc.status_code == 404:
        message = f"no route {request.method} {request.url.path} (see /openapi.json)"
    elif exc.status_code == 405:
        message = f"{request.method} is not allowed on {request.url.path}"
    else:
        message = str(exc.detail)
    headers = dict(exc.headers or {})
    if exc.status_code == 405:
        allowed = _allowed_methods(request)
        if allowed:
            headers["Allow"] = ", ".join(allowed)
            message += f" (allowed: {headers['Allow']})"
    return json_response(error_body(code, message), exc.status_code, headers or None)


def _allowed_methods(request: Request) -> list[str]:
    """Every method the schema documents for this path (starlette's ``Allow`` names only one route's)."""
    table = getattr(request.app.state, "allowed_methods", None)
    if table is None:
        verbs = {"get", "put", "post", "delete", "patch", "head", "options"}
        table = [
            (re.compile("^" + re.sub(r"\{[^/}]+\}", "[^/]+", path) + "$"), {m.upper() for m in ops if m in verbs})
            for path, ops in request.app.openapi()["paths"].items()
        ]
        request.app.state.allowed_methods = table
    methods: set[str] = set()
    for pattern, allowed in table:
        if pattern.match(request.url.path):
            methods |= allowed
    return sorted(methods)


async def _internal_error(request: Request, exc: Exception) -> Response:
    log.exception("internal error on %s %s", request.method, request.url.path, exc_info=exc)
    message = f"internal error ({type(exc).__name__}); this is a packseq bug, please report it"
    return json_response(error_body("internal_error", message), 500)


def install(app: FastAPI) -> None:
    """Register every handler on ``app``."""
    app.add_exception_handler(PackseqError, _packseq_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _internal_error)


class BodyGuardMiddleware:
    """Refuse bodies over ``max_bytes`` (413) and non-JSON bodies on the JSON routes (415), before parsing.

    Requiring ``Content-Type: application/json`` is what makes a web page unable to post to a token-less
    server on localhost without a CORS preflight (which this server never grants). Pure ASGI: it costs a
    header scan per request.
    """

    def __init__(self, app: ASGIApp, max_bytes: int, json_prefixes: tuple[str, ...] = ()) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.json_prefixes = json_prefixes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length: int | None = None
        chunked = False
        content_type = b""
        for name, value in scope["headers"]:
            if name == b"content-length":
                try:
                    length = int(value)
                except ValueError:
                    length = None
            elif name == b"transfer-encoding" and b"chunked" in value.lower():
                chunked = True
            elif name == b"content-type":
                content_type = value.lower()
        if length is not None and length > self.max_bytes:
            await self._refuse(scope, receive, send, BodyTooLarge(self._too_large))
            return
        if (
            (chunked or (length or 0) > 0)
            and b"json" not in content_type
            and scope["path"].startswith(self.json_prefixes)
        ):
            shown = content_type.decode("latin-1") or "none"
            exc = UnsupportedMediaType(f"request body must be JSON with 'Content-Type: application/json' (got {shown})")
            await self._refuse(scope, receive, send, exc)
            return
        if chunked and length is None:
            # read the body up to the limit, then replay it to the app
            body = bytearray()
            while True:
                message = await receive()
                if message["type"] != "http.request":
                    break
                body += message.get("body", b"")
                if len(body) > self.max_bytes:
                    await self._refuse(scope, receive, send, BodyTooLarge(self._too_large))
                    return
                if not message.get("more_body", False):
                    break
            sent = False

            async def replay() -> Message:
                nonlocal sent
                if sent:
                    return await receive()
                sent = True
                return {"type": "http.request", "body": bytes(body), "more_body": False}

            await self.app(scope, replay, send)
            return
        await self.app(scope, receive, send)

    @property
    def _too_large(self) -> str:
        return f"request body is larger than the limit of {self.max_bytes} bytes"

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, exc: PackseqError) -> None:
        response = packseq_error_response(exc)
        response.headers["Connection"] = "close"
        await response(scope, receive, send)
