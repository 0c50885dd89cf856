"""Request and response bodies of the service (pydantic), the single source of its OpenAPI schema.

Requests are strict (an int field refuses ``"5"`` and ``true``) and refuse unknown fields, so a typo such
as ``"beamwidth"`` is a 422 instead of being silently ignored. Limits that depend on the server's settings
(the longest object list) are checked by the routes and reported by ``GET /v1/model``.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, field_validator

from packseq.planning.options import PlanOptions

__all__ = [
    "ErrorDetail",
    "ErrorResponse",
    "Health",
    "ModelPublic",
    "ObjectPublic",
    "ObjectsPublic",
    "PlacedRequest",
    "PlacedResponse",
    "Placement",
    "PlanResponse",
    "PredictRequest",
    "PredictResponse",
    "RequestOptions",
    "SessionCreate",
    "SessionPublic",
    "SuggestedPose",
]


MAX_NAME_LENGTH = 100
"""Longest object name accepted (bounds the cost of fuzzy suggestions for a wrong name)."""

ObjectName = Annotated[
    str,
    StringConstraints(min_length=1, max_length=MAX_NAME_LENGTH),
    Field(description="An object name; any spelling the catalogue knows (`003`, `cracker box`, `003 cracker box`)."),
]

Height = Annotated[
    float,
    Field(
        ge=-1.0,
        le=5.0,
        allow_inf_nan=False,
        description="Box-normalised height of the placed object's origin: 0 = box floor, 1 = box rim "
        "(BoxED's frame; values a little outside [0, 1] occur for objects resting on the rim).",
    ),
]


QUATERNION_TOLERANCE = 1e-3
"""How far from 1 a reported quaternion's norm may be (float32 round trips from Unity stay far inside it)."""


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


def _option(name: str, **schema: Any) -> Any:
    """A request field for one :class:`packseq.planning.options.PlanOptions` field: its default, bounds and help.

    The request is then validated into a ``PlanOptions`` (:meth:`RequestOptions.plan_options`), so the service
    accepts exactly what the library does; ``schema`` adds what only the HTTP contract needs.
    """
    default, meta = PlanOptions.field_info(name)
    bounds = {key: meta[key] for key in ("ge", "gt", "le") if key in meta}
    return Field(default, description=schema.pop("description", meta["help"]), **bounds, **schema)


class RequestOptions(_Request):
    """How to order objects; the same options for `/v1/predict`, `/v1/plan` and `/v1/sessions`."""

    method: str | None = _option(
        "method",
        min_length=1,
        max_length=64,
        description=PlanOptions.field_info("method")[1]["help"]
        + " Null = the model's default; `GET /v1/model` lists the methods of the served model.",
    )
    beam_width: int = _option("beam_width")
    max_length: int | None = _option("max_length")
    seed: int | None = _option("seed")
    sample: bool = _option("sample")
    temperature: float | None = _option("temperature", allow_inf_nan=False)

    def plan_options(self) -> PlanOptions:
        """The request's options as the planner takes them (method names in any case; 0 = no limit)."""
        names = set(PlanOptions.names()) & set(type(self).model_fields)
        return PlanOptions(**{name: getattr(self, name) for name in names})


class PredictRequest(RequestOptions):
    """Objects still on the table, and how to order them."""

    objects: list[ObjectName] = Field(
        min_length=1, description="Objects still to pack (copies allowed); at most the server's `max_objects`."
    )


class PredictResponse(BaseModel):
    """The next chunk to pack (may be shorter than the input: the chain stops where humans did)."""

    sequence: list[str] = Field(description="Canonical object keys, in packing order.")
    elapsed_ms: float = Field(description="Time the server spent planning.")


class PlanResponse(BaseModel):
    """A full order: predict, pack the chunk, predict again, until nothing is left."""

    plan: list[str] = Field(
        description="Every object asked for, in packing order: the ones the chain reaches first, then the "
        "`unreachable` ones in the order given."
    )
    chunks: list[list[str]] = Field(description="The predictions the plan is made of.")
    unreachable: list[str] = Field(
        description="Objects no path of the chain reaches from `<start>` (chain methods only): they are in "
        "`plan` too, after every reachable object, never dropped."
    )
    elapsed_ms: float


class SessionCreate(RequestOptions):
    """Start one packing episode."""

    objects: list[ObjectName] = Field(min_length=1, description="Objects on the table at the start (copies allowed).")
    stack_height: float = _option("stack_height", allow_inf_nan=False)


class Placement(BaseModel):
    """One object put into the box."""

    object: str
    height: float | None
    position: list[float] | None = Field(
        None, description="Where its mesh origin went (box frame, m): as reported, else as suggested; null if neither."
    )
    quaternion: list[float] | None = Field(None, description="Its object-to-box rotation `[x, y, z, w]`.")


class SuggestedPose(BaseModel):
    """Where the placement model would put an object (docs/placements.md)."""

    object: str
    position: list[float] = Field(description="Mesh origin in the box frame (m): x across, y up, z along the box.")
    quaternion: list[float] = Field(description="Object-to-box rotation `[x, y, z, w]` (scipy's order).")
    face: str = Field(description="Resting face: `upright`, `upside down`, `on its side`, `on its edge`.")
    height: float = Field(description="Highest point of the box's contents after it (m).")
    feasible: bool = Field(description="Whether the pose passes the feasibility rule (false: nothing fits).")


class SessionPublic(BaseModel):
    """State of one episode."""

    id: str = Field(description="Session id; put it in the path of the other session routes.")
    next: list[str] = Field(description="Objects to pack next, in order; highlight the first.")
    remaining: list[str] = Field(description="Objects not packed yet.")
    done: bool = Field(description="True once every object is packed.")
    placed: list[Placement] = Field(description="Objects packed so far, in order.")
    chunks: list[list[str]] = Field(description="Every chunk predicted so far; the last one is being packed.")
    options: dict[str, Any] = Field(description="The planning options the session uses.")
    idle_timeout_s: float = Field(description="The session expires after this long without a request.")
    suggestion: SuggestedPose | None = Field(
        None, description="A pose for `next[0]` on the box as placed so far; null without a placement model."
    )


class PlacedRequest(_Request):
    """Report that one object was placed in the box."""

    object: ObjectName
    height: Height | None = Field(
        None, description="Box-normalised height (0 = floor, 1 = rim); null if unknown (then no stack detection)."
    )
    position: list[Annotated[float, Field(allow_inf_nan=False)]] | None = Field(
        None,
        min_length=3,
        max_length=3,
        description="Where the object's mesh origin went, box frame (m); null: where the service suggested.",
    )
    quaternion: list[Annotated[float, Field(allow_inf_nan=False)]] | None = Field(
        None, min_length=4, max_length=4, description="Its object-to-box rotation `[x, y, z, w]`, a unit quaternion."
    )

    @field_validator("quaternion")
    @classmethod
    def _unit(cls, q: list[float] | None) -> list[float] | None:
        if q is not None and abs(sum(v * v for v in q) ** 0.5 - 1.0) > QUATERNION_TOLERANCE:
            raise ValueError(f"must be a unit quaternion [x, y, z, w]; its norm is {sum(v * v for v in q) ** 0.5:.6g}")
        return q


class PlacedResponse(BaseModel):
    """What to pack next after a placement."""

    next: list[str]
    remaining: list[str]
    done: bool
    replanned: bool = Field(description="Whether a new prediction was made (chunk used up, or stack detected).")
    suggestion: SuggestedPose | None = Field(None, description="A pose for `next[0]`, as in the session.")


class Health(BaseModel):
    """Liveness."""

    status: str = Field(description="`ok`.")
    version: str
    worker: int = Field(description="Process id of the worker that answered.")


class ModelPublic(BaseModel):
    """What the server serves and what it accepts."""

    provenance: dict[str, Any] = Field(description="Where the model came from (source, sequences, hash, version).")
    vocabulary: list[str]
    names: str = Field(description="`catalogue` (names resolve through the BoxED catalogue) or `vocabulary`.")
    training: dict[str, Any] = Field(description="The options the model was trained with.")
    methods: list[str]
    defaults: dict[str, Any]
    limits: dict[str, Any]
    auth: bool = Field(description="Whether /v1 routes need `Authorization: Bearer <token>`.")


class ObjectPublic(BaseModel):
    """One catalogue entry."""

    key: str = Field(description="Canonical key, as BoxED spells it.")
    ycb: str
    name: str
    short: str
    aliases: list[str]
    in_model: bool = Field(description="Whether the served model knows this object.")


class ObjectsPublic(BaseModel):
    """The object catalogue."""

    data: list[ObjectPublic]
    count: int


class ErrorDetail(BaseModel):
    """Machine-readable code, human-readable message, and code-specific extras."""

    model_config = ConfigDict(extra="allow")

    code: str = Field(
        description="`unknown_object`, `too_many_objects`, `validation_error`, `malformed_json`, "
        "`session_not_found`, `too_many_sessions`, `not_in_session`, `unauthorized`, `body_too_large`, ..."
    )
    message: str
    suggestions: list[str] | None = Field(None, description="For `unknown_object`: the closest known names.")
    fields: list[dict[str, Any]] | None = Field(None, description="For `validation_error`: `loc`, `message`, `type`.")


class ErrorResponse(BaseModel):
    """Every 4xx (and the 5xx that only a packseq bug can cause)."""

    error: ErrorDetail
