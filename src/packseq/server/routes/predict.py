"""``POST /v1/predict`` (the next chunk) and ``POST /v1/plan`` (a whole order), stateless."""

from __future__ import annotations

import time

from fastapi import APIRouter
from starlette.responses import Response

from packseq.server.deps import ServiceDep
from packseq.server.errors import json_response
from packseq.server.schemas import ErrorResponse, PlanResponse, PredictRequest, PredictResponse

router = APIRouter(prefix="/v1", tags=["planning"])

_ERRORS = {
    400: {"model": ErrorResponse, "description": "Malformed JSON"},
    401: {"model": ErrorResponse, "description": "Missing or wrong bearer token"},
    413: {"model": ErrorResponse, "description": "Request body too large"},
    422: {"model": ErrorResponse, "description": "Unknown object, too many objects, bad option"},
}


@router.post("/predict", response_model=PredictResponse, responses=_ERRORS, summary="Predict the next chunk")
async def predict(body: PredictRequest, service: ServiceDep) -> Response:
    """The objects to pack next, in order: one prediction (Beam-3 gives at most 3)."""
    start = time.perf_counter()
    objects = service.resolve(body.objects)
    sequence = service.planner(body.options()).predict(objects)
    elapsed = (time.perf_counter() - start) * 1000.0
    return json_response({"sequence": list(sequence), "elapsed_ms": round(elapsed, 4)})


@router.post("/plan", response_model=PlanResponse, responses=_ERRORS, summary="Plan a whole packing order")
async def plan(body: PredictRequest, service: ServiceDep) -> Response:
    """Predict, pack that chunk, predict again until nothing is left; objects the model cannot place are listed."""
    start = time.perf_counter()
    objects = service.resolve(body.objects)
    result = service.planner(body.options()).plan(objects)
    elapsed = (time.perf_counter() - start) * 1000.0
    return json_response(
        {
            "plan": list(result.plan),
            "chunks": [list(c) for c in result.chunks],
            "unreachable": list(result.unreachable),
            "elapsed_ms": round(elapsed, 4),
        }
    )
