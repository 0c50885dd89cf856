"""Request bodies are UTF-8 JSON: a UTF-8 byte-order mark is ignored, UTF-16 and UTF-32 are refused with 415.

RFC 8259 §8.1: JSON exchanged between systems must be UTF-8, and a receiver *may* ignore a byte-order mark
rather than treat it as an error. Python's ``json.loads`` on bytes would silently accept UTF-16 and UTF-32
(it guesses the encoding), so a client with the wrong encoding would work against this server and fail
against any other. :class:`Utf8BodyMiddleware` looks at the first four bytes of every request body:

* ``EF BB BF`` (the UTF-8 BOM): removed, and the body is read as UTF-8 JSON;
* a UTF-16/UTF-32 BOM (``FF FE``, ``FE FF``, ``00 00 FE FF``, ``FF FE 00 00``), or the zero-byte pattern RFC
  4627 §3 uses to recognise UTF-16/32 without one (a JSON text starts with an ASCII character): 415
  ``unsupported_media_type``, "request body must be UTF-8".
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from packseq.server.errors import UnsupportedMediaType

__all__ = ["Utf8BodyMiddleware", "body_encoding"]

_UTF8_BOM = b"\xef\xbb\xbf"


def body_encoding(head: bytes) -> str | None:
    """The encoding the first bytes of a body give away: ``"utf-8-sig"``, ``"utf-16"``, ``"utf-32"`` or None."""
    if head.startswith(_UTF8_BOM):
        return "utf-8-sig"
    if head.startswith((b"\x00\x00\xfe\xff", b"\xff\xfe\x00\x00")):
        return "utf-32"
    if head.startswith((b"\xfe\xff", b"\xff\xfe")):
        return "utf-16"
    if len(head) >= 4:
        if head[:3] == b"\x00\x00\x00" or head[1:4] == b"\x00\x00\x00":
            return "utf-32"
        if head[0] == 0 or head[1] == 0:
            return "utf-16"
    elif len(head) >= 2 and (head[0] == 0 or head[1] == 0):
        return "utf-16"
    return None


class Utf8BodyMiddleware:
    """Strip a UTF-8 BOM from request bodies; refuse UTF-16/32 bodies with 415 (see the module docstring)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        # read until four bytes (or the whole body) are in: enough to tell the encoding
        held: list[Message] = []
        head = b""
        while len(head) < 4:
            message = await receive()
            held.append(message)
            if message["type"] != "http.request":
                break
            head += message.get("body", b"")
            if not message.get("more_body", False):
                break
        encoding = body_encoding(head)
        if encoding in ("utf-16", "utf-32"):
            from packseq.server.middleware import packseq_error_response

            exc = UnsupportedMediaType(f"request body must be UTF-8 JSON (RFC 8259), got what looks like {encoding}")
            response = packseq_error_response(exc)
            response.headers["Connection"] = "close"
            await response(scope, receive, send)
            return
        if encoding == "utf-8-sig":
            held = _strip_bom(held)
        pending = list(held)

        async def replay() -> Message:
            if pending:
                return pending.pop(0)
            return await receive()

        await self.app(scope, replay, send)


def _strip_bom(messages: list[Message]) -> list[Message]:
    """The held messages with the three BOM bytes removed from the front of the body."""
    out: list[Message] = []
    left = len(_UTF8_BOM)
    for message in messages:
        if left and message["type"] == "http.request":
            body = message.get("body", b"")
            cut = min(left, len(body))
            left -= cut
            message = {**message, "body": body[cut:]}
        out.append(message)
    return out
