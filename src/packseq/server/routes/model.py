"""``GET /v1/model``: what is served (provenance, vocabulary) and what requests may ask for."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from starlette.responses import Response

from packseq.planning.options import PlanOptions
from packseq.server.deps import service_of
from packseq.server.middleware import json_response
from packseq.server.schemas import MAX_NAME_LENGTH, ErrorResponse, ModelPublic, PredictRequest

__all__ = ["model"]

router = APIRouter(prefix="/v1", tags=["model"])

_AUTH: dict[int | str, dict[str, Any]] = {401: {"model": ErrorResponse, "description": "Missing or wrong bearer token"}}


@router.get("/model", responses=_AUTH, response_model=ModelPublic, summary="The served model")
async def model(request: Request) -> Response:
    """Provenance and vocabulary of the model, the planning methods, request defaults and limits."""
    service = service_of(request)
    settings = service.settings
    options = service.normalise(PlanOptions()).to_dict()
    defaults: dict[str, Any] = {name: options[name] for name in PredictRequest.model_fields if name in options}
    body = {
        "provenance": dict(getattr(service.model, "provenance", {}) or {}),
        "vocabulary": list(service.vocabulary),
        "names": str(getattr(service.model, "names", "catalogue")),
        "training": dict(getattr(service.model, "options", {}) or {}),
        "methods": service.methods(),
        "defaults": defaults,
        "limits": {
            "max_objects": settings.max_objects,
            "max_name_length": MAX_NAME_LENGTH,
            "max_body_bytes": settings.max_body_bytes,
            "max_sessions": settings.max_sessions,
            "session_idle_s": settings.session_idle_s,
        },
        "auth": settings.token is not None,
    }
    return json_response(body)
