"""Connection limits that hold before any request reaches the app (and before authentication).

uvicorn's httptools protocol reads headers without a size cap (a 128 MB header was accepted after 45 s) and
without a deadline (a connection that never finishes its headers is kept forever), so anyone who can reach
the port could exhaust memory or the file table without a token. :class:`GuardedHttpToolsProtocol` adds:

* a cap on the request line and headers together (``max_header_bytes``): beyond it, 431 and close;
* a deadline for them and the body (``header_timeout_s``, counted from the connection or from the first
  byte of the next request on a kept-alive connection, not reset by each byte, so trickling bytes does not
  extend it): 408 and close. A connection that sent nothing is closed without an answer; uvicorn's
  ``timeout_keep_alive`` still closes a connection idle between requests;
* a cap on connections per worker (``limit_concurrency``): a new connection beyond it first sheds the
  connection that has waited longest without a complete request (idle or slow), so a flood of slow clients
  cannot lock out the others; if every connection has a request in progress, the new one gets 503
  ``server_busy`` and is closed.

Every refusal is the service's one error shape, with its status and code from
:data:`packseq.server.errors.ERROR_CODES`. The limits reach the protocol on the uvicorn ``Config``
(``config.packseq_limits``), which uvicorn pickles into each worker process.
"""

from __future__ import annotations

import asyncio
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import orjson
from uvicorn.protocols.http.httptools_impl import STATUS_LINE, HttpToolsProtocol

from packseq.errors import PackseqError
from packseq.server.errors import HeadersTooLarge, HeaderTimeout, ServerBusy, status_and_code

__all__ = ["ConnectionLimits", "GuardedHttpToolsProtocol", "error_bytes"]

_WAITING = "packseq_waiting"
"""Attribute of uvicorn's per-worker ``ServerState``: connections without a complete request, oldest first."""


@dataclass(frozen=True)
class ConnectionLimits:
    """What one connection may do before the app sees a request."""

    max_header_bytes: int = 16 * 1024
    header_timeout_s: float = 10.0
    limit_concurrency: int | None = 1000


def error_bytes(exc: PackseqError) -> bytes:
    """A complete HTTP/1.1 response (with ``Connection: close``) for an error the protocol answers itself."""
    status, code = status_and_code(exc)
    body = orjson.dumps({"error": {"code": code, "message": str(exc)}})
    head = b"content-type: application/json\r\ncontent-length: %d\r\nconnection: close\r\n\r\n" % len(body)
    return STATUS_LINE[status] + head + body


async def _busy(scope: Any, receive: Any, send: Any) -> None:
    """The app a request gets when the worker is full: 503 ``server_busy``."""
    exc = ServerBusy("this server worker is at its connection limit; retry in a moment")
    status, code = status_and_code(exc)
    body = orjson.dumps({"error": {"code": code, "message": str(exc)}})
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(body))]
    await send({"type": "http.response.start", "status": status, "headers": [*headers, (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body, "more_body": False})


class GuardedHttpToolsProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with a header size cap, a header deadline and idle-first shedding."""

    def __init__(self, config: Any, server_state: Any, app_state: dict[str, Any], _loop: Any = None) -> None:
        super().__init__(config, server_state, app_state, _loop)
        limits = getattr(config, "packseq_limits", None) or ConnectionLimits()
        self._max_header_bytes = limits.max_header_bytes
        self._header_timeout_s = limits.header_timeout_s
        # uvicorn would answer its own plain-text 503 once headers are in; this class decides instead
        self._limit = limits.limit_concurrency if limits.limit_concurrency is not None else self.limit_concurrency
        self.limit_concurrency = None
        self._reading_headers = True
        self._header_bytes = 0
        self._header_timer: asyncio.TimerHandle | None = None
        if not hasattr(server_state, _WAITING):
            setattr(server_state, _WAITING, OrderedDict())
        self._waiting: OrderedDict[GuardedHttpToolsProtocol, None] = getattr(server_state, _WAITING)

    # --- connection -----------------------------------------------------------------------------

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._start_waiting()
        self._arm_header_timer()
        if self._limit is not None and len(self.connections) > self._limit:
            self._shed_oldest_waiting()

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_waiting()
        self._cancel_header_timer()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if not self._reading_headers:
            super().data_received(data)
            return
        room = self._max_header_bytes - self._header_bytes
        if len(data) <= room:
            self._header_bytes += len(data)
            super().data_received(data)
            return
        # feed what fits: the headers may end inside it (then the rest is body or the next request)
        self._header_bytes = self._max_header_bytes
        if room > 0:
            super().data_received(data[:room])
        if self.transport.is_closing():
            return
        if self._reading_headers:
            limit = self._max_header_bytes
            self._refuse(HeadersTooLarge(f"request line and headers are larger than the limit of {limit} bytes"))
            return
        self.data_received(data[room:])

    # --- parser callbacks -----------------------------------------------------------------------

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._arm_header_timer()  # from the first byte of a request that follows a kept-alive one

    def on_headers_complete(self) -> None:
        self._reading_headers = False  # the deadline runs on until the body is in
        self._stop_waiting()
        limit = self._limit
        busy = limit is not None and (len(self.connections) > limit or len(self.tasks) >= limit)
        if not busy:
            super().on_headers_complete()
            return
        app, self.app = self.app, _busy
        try:
            super().on_headers_complete()
        finally:
            self.app = app

    def on_message_complete(self) -> None:
        self._cancel_header_timer()
        super().on_message_complete()
        self._reading_headers = True  # whatever comes next on this connection is the next request's head
        self._header_bytes = 0

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._start_waiting()  # idle on keep-alive: first to be shed when the worker is full

    # --- helpers --------------------------------------------------------------------------------

    def _arm_header_timer(self) -> None:
        if self._header_timer is None and self._header_timeout_s > 0:
            self._header_timer = self.loop.call_later(self._header_timeout_s, self._header_timed_out)

    def _cancel_header_timer(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _header_timed_out(self) -> None:
        self._header_timer = None
        if self.transport.is_closing():
            return
        seconds = f"{self._header_timeout_s:g}"
        if self._reading_headers:
            if self._header_bytes == 0:  # nothing was asked: close, as for an idle kept-alive connection
                self._close()
                return
            self._refuse(HeaderTimeout(f"the request line and headers did not arrive within {seconds} s"))
            return
        cycle = self.cycle  # the body is late: the app is waiting for it
        if cycle is None or cycle.response_started:
            return
        self.transport.write(error_bytes(HeaderTimeout(f"the request did not arrive within {seconds} s")))
        cycle.disconnected = True  # the app's receive() now reports a disconnect, and what it sends is dropped
        cycle.message_event.set()
        self._close()

    def _start_waiting(self) -> None:
        self._waiting[self] = None
        self._waiting.move_to_end(self)

    def _stop_waiting(self) -> None:
        self._waiting.pop(self, None)

    def _shed_oldest_waiting(self) -> None:
        """Close the connection that has waited longest without a complete request (never this one)."""
        for other in self._waiting:
            if other is not self:
                other._shed()
                return

    def _shed(self) -> None:
        self._stop_waiting()
        if self.transport.is_closing():
            return
        if self._header_bytes > 0 and self._reading_headers:  # a request was under way: say why it ends
            self._refuse(ServerBusy("connection closed: the server worker is at its connection limit"))
        else:
            self._close()

    def _refuse(self, exc: PackseqError) -> None:
        self.transport.write(error_bytes(exc))
        self._close()

    def _close(self) -> None:
        self._cancel_header_timer()
        self._stop_waiting()
        self._reading_headers = False
        self.transport.close()
        self.connections.discard(self)  # it no longer counts against the limit (connection_lost comes later)
