"""Episodes for a client that packs as it goes: start, report each placement, read, finish.

``POST /v1/sessions`` plans the first chunk; each ``POST /v1/sessions/{id}/placed`` reports one object put
in the box with its box-normalised height and returns what to pack next (the planner predicts again when
the chunk is used up, or when the object landed near the top of the box: stack detection).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path, Request
from starlette.responses import Response

from packseq.server.deps import service_of
from packseq.server.middleware import json_response
from packseq.server.schemas import ErrorResponse, PlacedRequest, PlacedResponse, SessionCreate, SessionPublic
from packseq.server.service import is_heavy

__all__ = ["create_session", "delete_session", "get_session", "placed"]

router = APIRouter(prefix="/v1/sessions", tags=["sessions"])

SessionId = Path(min_length=1, max_length=64, description="The id returned by `POST /v1/sessions`.")

_AUTH: dict[int | str, dict[str, Any]] = {401: {"model": ErrorResponse, "description": "Missing or wrong bearer token"}}
_GONE: dict[int | str, dict[str, Any]] = {404: {"model": ErrorResponse, "description": "Unknown or expired session"}}
_BAD: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorResponse, "description": "Malformed JSON"},
    413: {"model": ErrorResponse, "description": "Request body too large"},
    422: {"model": ErrorResponse, "description": "Unknown object, object not in the session, bad value"},
}
_FULL: dict[int | str, dict[str, Any]] = {
    429: {"model": ErrorResponse, "description": "Too many open sessions (for this client, or in use in total)"}
}


@router.post(
    "",
    response_model=SessionPublic,
    status_code=201,
    responses={**_AUTH, **_BAD, **_FULL},
    summary="Start an episode",
)
async def create_session(body: SessionCreate, request: Request) -> Response:
    """Plan the first chunk for the objects on the table; highlight `next[0]`."""
    service = service_of(request)
    options = body.plan_options()
    heavy = is_heavy(len(body.objects), options)
    client = request.client.host if request.client is not None else ""  # after uvicorn's proxy-header handling
    return json_response(await service.run(heavy, service.start_session, body.objects, options, client), 201)


@router.post(
    "/{session_id}/placed",
    response_model=PlacedResponse,
    responses={**_AUTH, **_GONE, **_BAD},
    summary="Report one placement",
)
async def placed(request: Request, body: PlacedRequest, session_id: str = SessionId) -> Response:
    """Tell the planner an object is in the box (and how high); get what to pack next."""
    service = service_of(request)
    heavy = service.session_is_heavy(session_id)
    return json_response(
        await service.run(heavy, service.place, session_id, body.object, body.height, body.position, body.quaternion)
    )


@router.get("/{session_id}", response_model=SessionPublic, responses={**_AUTH, **_GONE}, summary="Read an episode")
async def get_session(request: Request, session_id: str = SessionId) -> Response:
    """The episode's state (also keeps it from expiring)."""
    service = service_of(request)
    return json_response(await service.run(service.session_is_heavy(session_id), service.session, session_id))


@router.delete("/{session_id}", status_code=204, responses={**_AUTH, **_GONE}, summary="End an episode")
async def delete_session(request: Request, session_id: str = SessionId) -> Response:
    """Forget the episode (do this when done: open sessions count against the server's limit)."""
    service = service_of(request)
    service.delete_session(session_id)
    return Response(status_code=204)
