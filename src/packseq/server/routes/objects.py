"""``GET /v1/objects``: the object catalogue, with every spelling a request may use."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from starlette.responses import Response

from packseq.catalogue import CATALOGUE
from packseq.server.deps import service_of
from packseq.server.middleware import json_response
from packseq.server.schemas import ErrorResponse, ObjectsPublic

__all__ = ["objects"]

router = APIRouter(prefix="/v1", tags=["model"])

_AUTH: dict[int | str, dict[str, Any]] = {401: {"model": ErrorResponse, "description": "Missing or wrong bearer token"}}


@router.get("/objects", responses=_AUTH, response_model=ObjectsPublic, summary="The object catalogue")
async def objects(request: Request) -> Response:
    """The 24 BoxED objects with their aliases and whether the model knows each, then any other model objects."""
    service = service_of(request)
    known = set(service.vocabulary)
    data = [
        {
            "key": e.key,
            "ycb": e.ycb,
            "name": e.name,
            "short": e.short,
            "aliases": list(e.aliases),
            "in_model": e.key in known,
        }
        for e in CATALOGUE
    ]
    catalogued = set(CATALOGUE.keys)
    data += [
        {"key": v, "ycb": "", "name": v, "short": v, "aliases": [], "in_model": True}
        for v in service.vocabulary
        if v not in catalogued
    ]
    return json_response({"data": data, "count": len(data)})
