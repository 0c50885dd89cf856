"""Request and response bodies of the study routes (pydantic), and the statuses each route can answer.

Like the planning routes' :mod:`packseq.server.schemas`, requests are strict (``"amend": "yes"`` is a 422, not
true) and refuse unknown fields. Every 200 response is typed, so the OpenAPI schema says exactly what a
client gets, and every error status a route can answer is declared with the one error body
(:class:`~packseq.server.schemas.ErrorResponse`).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import AliasChoices, BaseModel, ConfigDict, Field

from packseq.server.schemas import ErrorResponse

__all__ = [
    "AnswerRequest",
    "AnswerResponse",
    "ComparisonPublic",
    "ConditionCounts",
    "HandOutPublic",
    "ReleaseResponse",
    "StudiesPublic",
    "StudyReport",
    "StudyStatus",
    "StudySummary",
    "responses",
]

INT64_MAX = 2**63 - 1
"""Largest trial id (SQLite's integer): a larger one is a 422, not an overflow."""


class AnswerRequest(BaseModel):
    """The body of ``POST /v1/trials/{id}/answer``."""

    model_config = ConfigDict(extra="forbid", strict=True)

    judgement: Literal["human", "computer"] = Field(
        validation_alias=AliasChoices("judgement", "answer"),
        description="Was the order made by a human or by a computer? (`answer` is accepted as an alias.)",
    )
    participant: str | None = Field(None, max_length=128)
    amend: bool = Field(False, description="Replace an earlier answer (kept in the audit table).")


class StudySummary(BaseModel):
    """The study a server holds."""

    id: str
    created_at: str
    trials: int


class StudiesPublic(BaseModel):
    """``GET /v1/studies``: the one study this server holds."""

    data: list[StudySummary]
    count: int


class HandOutPublic(BaseModel):
    """A trial handed out (``trial_id`` null when none can be: all answered, or all held by others)."""

    trial_id: int | None
    objects: list[str] = Field(description="The trial's objects, sorted (reveals nothing).")
    order: list[str] = Field(description="The packing order to show.")
    study_id: str
    participant: str | None
    position: int | None
    resumed: bool = Field(description="The participant's own unanswered trial, handed out again.")
    done: bool = Field(description="Every trial is answered.")
    remaining: int = Field(description="Unanswered trials, this one included.")
    total: int


class StudyStatus(BaseModel):
    """Overall progress, without per-condition numbers (they would unblind)."""

    study_id: str
    created_at: str
    trials: int
    answered: int
    in_progress: int
    pending: int
    amendments: int
    participants: int


class AnswerResponse(BaseModel):
    """A recorded judgement, as committed."""

    trial_id: int
    judgement: Literal["human", "computer"]
    participant: str | None
    answered_at: str
    revision: int
    amended: bool


class ReleaseResponse(BaseModel):
    """An unanswered trial given back to the pool."""

    trial_id: int
    released: bool
    previous: str | None = Field(description="Who held it; null for the anonymous experimenter.")


class ConditionCounts(BaseModel):
    """One row of Table 4.2."""

    model_config = ConfigDict(extra="allow")

    human: int
    computer: int
    n: int
    human_pct: float | None
    computer_pct: float | None
    scheduled: int | None = None


class ComparisonPublic(BaseModel):
    """One pair of conditions (:class:`packseq.stats.Comparison` with the pair and the Holm-adjusted p)."""

    model_config = ConfigDict(extra="allow")

    a: str
    b: str
    k1: int
    n1: int
    k2: int
    n2: int
    z_p: float
    fisher_p: float
    boschloo_p: float
    boschloo_method: Literal["exact", "mid-p"] = Field(
        description="`exact` up to 101×101 tables; beyond, Fisher's mid-p stands in (docs/study.md)."
    )
    boschloo_p_holm: float
    cohens_h: float


class StudyReport(BaseModel):
    """Table 4.2 and the pairwise comparisons (reveals the conditions)."""

    model_config = ConfigDict(extra="allow")

    study_id: str
    trials: int
    answered: int
    in_progress: int
    amendments: int
    alternative: Literal["two-sided", "greater", "less"]
    alpha: float
    conditions: dict[str, ConditionCounts]
    comparisons: list[ComparisonPublic]
    not_compared: list[dict[str, str]]


_DESCRIPTIONS = {
    400: "Malformed JSON, or the study database cannot be read",
    404: "Unknown study or trial",
    409: "The trial is answered, not handed out, or held by another participant; or the database is busy",
    413: "Request body too large",
    415: "The body is not JSON (`Content-Type: application/json`), or not UTF-8",
    422: "A bad value: an unknown field, a wrong type, a trial id out of range",
}


def responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` of a route: each status with the one error body."""
    return {status: {"model": ErrorResponse, "description": _DESCRIPTIONS[status]} for status in statuses}
