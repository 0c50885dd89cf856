"""The study over HTTP: the VR environment fetches trials, the experimenter's page records answers.

``create_router(db)`` is mounted by ``packseq serve --study DB``. Routes:

* ``GET  /v1/studies`` — the study this server holds (id, trial count).
* ``GET  /v1/studies/{id}/next?participant=P`` — hand out a trial: ``{"trial_id", "objects", "order", ...}``;
  the same participant gets the same trial back until it is answered.
* ``POST /v1/trials/{id}/answer`` — ``{"judgement": "human"|"computer", "participant": P, "amend": false}``;
  200 only once the answer is committed.
* ``POST /v1/trials/{id}/release`` — give an unanswered trial back to the pool:
  ``{"trial_id", "released": true, "previous"}`` (who held it; null for the anonymous experimenter).
* ``GET  /v1/studies/{id}/status`` — overall progress (no per-condition numbers: they would unblind).
* ``GET  /v1/studies/{id}/report`` — Table 4.2 and the comparisons (reveals conditions: after the study).
* ``GET  /study`` — the experimenter's page (plain HTML and JavaScript).

Errors are :class:`packseq.errors.StudyError` subclasses; the server's handler turns them into
``{"error": {"code", "message"}}`` with the status and code of :data:`packseq.server.errors.ERROR_CODES`.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import HTMLResponse
from pydantic import AliasChoices, BaseModel, ConfigDict, Field

from packseq.server.work import WorkPool
from packseq.stats import ALTERNATIVES
from packseq.study.errors import NotJSONError
from packseq.study.report import build_report
from packseq.study.store import StudyStore

__all__ = ["AnswerRequest", "create_page_router", "create_router"]

Participant = Annotated[str | None, Query(max_length=128, description="Who is judging; resumes their trial.")]


class AnswerRequest(BaseModel):
    """The body of ``POST /v1/trials/{id}/answer``."""

    model_config = ConfigDict(extra="forbid")

    judgement: Literal["human", "computer"] = Field(
        validation_alias=AliasChoices("judgement", "answer"),
        description="Was the order made by a human or by a computer?",
    )
    participant: str | None = Field(None, max_length=128)
    amend: bool = Field(False, description="Replace an earlier answer (kept in the audit table).")


def _require_json(request: Request) -> None:
    """POSTs must declare JSON: a plain HTML form on another site cannot, so it cannot record answers."""
    if "json" not in request.headers.get("content-type", "").lower():
        shown = request.headers.get("content-type") or "none"
        raise NotJSONError(f"request body must be JSON with 'Content-Type: application/json' (got {shown})")


def _participant(value: str | None) -> str | None:
    value = (value or "").strip()
    return value or None


_POOL = WorkPool(threads=1)


def _work_pool(request: Request) -> WorkPool:
    """The app's heavy-request threads (a router mounted on another app gets a pool of its own)."""
    service = getattr(request.app.state, "service", None)
    return service.work if service is not None else _POOL


def create_router(db_path: str | Path, *, include_page: bool = True) -> APIRouter:
    """Routes for the study in ``db_path`` (opened now, so a bad path fails at start-up, not per request).

    ``include_page=False`` leaves out ``GET /study`` so a server with a token can mount
    :func:`create_page_router` without the token check (the page then sends the token with each call).
    """
    store = StudyStore(db_path)
    router = APIRouter(tags=["study"])

    @router.get("/v1/studies")
    def list_studies() -> dict[str, Any]:
        """The study this server holds."""
        status = store.status()
        summary = {"id": store.info.id, "created_at": store.info.created_at, "trials": status["trials"]}
        return {"data": [summary], "count": 1}

    @router.get("/v1/studies/{study_id}/next")
    def next_trial(study_id: str, participant: Participant = None) -> dict[str, Any]:
        """Hand out the participant's current trial, or the next free one."""
        store.check_study(study_id)
        return store.next_trial(_participant(participant)).to_dict()

    @router.get("/v1/studies/{study_id}/status")
    def study_status(study_id: str) -> dict[str, Any]:
        """Overall progress, without per-condition numbers."""
        store.check_study(study_id)
        status = store.status()
        return {k: v for k, v in status.items() if k not in ("conditions", "path")}

    @router.get("/v1/studies/{study_id}/report")
    async def study_report(
        request: Request,
        study_id: str,
        alternative: Annotated[Literal["two-sided", "greater", "less"], Query()] = "two-sided",
        alpha: Annotated[float, Query(gt=0, lt=1)] = 0.05,
        pair: Annotated[list[str] | None, Query(description="A:B, repeatable; default every pair")] = None,
    ) -> dict[str, Any]:
        """Table 4.2 and the pairwise comparisons (reveals the conditions)."""
        assert alternative in ALTERNATIVES

        def report() -> dict[str, Any]:
            store.check_study(study_id)
            return build_report(store, alternative=alternative, alpha=alpha, pairs=pair)

        # a long computation: in a thread, stopped when the client leaves (packseq.server.work)
        return await _work_pool(request).run(report, receive=request.receive, interruptible=True)

    @router.post("/v1/trials/{trial_id}/answer", dependencies=[Depends(_require_json)])
    def answer_trial(trial_id: int, body: AnswerRequest) -> dict[str, Any]:
        """Record a judgement; the response means it is committed."""
        answer = store.answer(trial_id, body.judgement, participant=_participant(body.participant), amend=body.amend)
        return answer.to_dict()

    @router.post("/v1/trials/{trial_id}/release")
    def release_trial(trial_id: int) -> dict[str, Any]:
        """Give an unanswered trial back to the pool."""
        previous = store.release(trial_id)
        return {"trial_id": trial_id, "released": True, "previous": previous}

    if include_page:
        router.include_router(create_page_router(db_path, store=store))
    return router


def create_page_router(db_path: str | Path, *, store: StudyStore | None = None) -> APIRouter:
    """Only ``GET /study``: the experimenter's page, with the study id filled in."""
    store = store or StudyStore(db_path)
    template = resources.files("packseq.study").joinpath("page.html").read_text(encoding="utf-8")
    # JSON in a <script>: escape "<" so no value can close the tag.
    page = template.replace("__STUDY_ID_JSON__", json.dumps(store.info.id).replace("<", "\\u003c"))
    router = APIRouter(tags=["study"])

    @router.get("/study", response_class=HTMLResponse, include_in_schema=False)
    def study_page() -> HTMLResponse:
        """The experimenter's page."""
        return HTMLResponse(page, headers={"Cache-Control": "no-store"})

    return router
