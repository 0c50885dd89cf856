"""What routes need from their app: its :class:`~packseq.server.service.Service`, and bearer-token auth."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from packseq.server.errors import Unauthorized
from packseq.server.service import Service

__all__ = ["require_token", "service_of"]

_bearer = HTTPBearer(auto_error=False, description="The server's token (`packseq serve --token` / `PACKSEQ_TOKEN`).")


def service_of(request: Request) -> Service:
    """The service of the app that received the request (no globals: each app has its own).

    Routes take the ``Request`` and call this rather than declaring a dependency: it is cheaper per request.
    """
    return request.app.state.service


async def require_token(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Refuse the request with 401 unless it carries the server's token (no-op when the server has none)."""
    token = request.app.state.service.settings.token
    if token is None:
        return
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise Unauthorized("missing bearer token: send the header 'Authorization: Bearer <token>'")
    if not hmac.compare_digest(credentials.credentials.encode(), token.encode()):
        raise Unauthorized("wrong bearer token")
