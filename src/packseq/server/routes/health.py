"""``GET /healthz``: liveness, open without a token so load balancers and supervisors can probe it."""

from __future__ import annotations

import os

from fastapi import APIRouter
from starlette.responses import Response

from packseq import __version__
from packseq.server.middleware import json_response
from packseq.server.schemas import Health

__all__ = ["healthz"]

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="Liveness")
async def healthz() -> Response:
    """`ok` while the process serves requests; `worker` is the answering process (one of `--workers N`)."""
    return json_response({"status": "ok", "version": __version__, "worker": os.getpid()})
