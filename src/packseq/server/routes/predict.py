"""``POST /v1/predict`` (the next chunk) and ``POST /v1/plan`` (a whole order), stateless."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from starlette.responses import Response

from packseq.server.deps import service_of
from packseq.server.middleware import json_response
from packseq.server.schemas import ErrorResponse, PlanResponse, PredictRequest, PredictResponse
from packseq.server.service import is_heavy

__all__ = ["plan", "predict"]

router = APIRouter(prefix="/v1", tags=["planning"])

_ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorResponse, "description": "Malformed JSON"},
    401: {"model": ErrorResponse, "description": "Missing or wrong bearer token"},
    413: {"model": ErrorResponse, "description": "Request body too large"},
    422: {"model": ErrorResponse, "description": "Unknown object, too many objects, bad option"},
}


@router.post("/predict", response_model=PredictResponse, responses=_ERRORS, summary="Predict the next chunk")
async def predict(body: PredictRequest, request: Request) -> Response:
    """The objects to pack next, in order: one prediction (Beam-3 gives at most 3)."""
    service = service_of(request)
    options = body.plan_options()
    heavy = is_heavy(len(body.objects), options)
    return json_response(
        await service.run(heavy, service.predict, body.objects, options, receive=request.receive, interruptible=True)
    )


@router.post("/plan", response_model=PlanResponse, responses=_ERRORS, summary="Plan a whole packing order")
async def plan(body: PredictRequest, request: Request) -> Response:
    """Predict, pack that chunk, predict again until nothing is left; objects the chain cannot reach come last."""
    service = service_of(request)
    options = body.plan_options()
    heavy = is_heavy(len(body.objects), options)
    return json_response(
        await service.run(heavy, service.plan, body.objects, options, receive=request.receive, interruptible=True)
    )
