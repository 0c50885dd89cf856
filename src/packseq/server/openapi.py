"""The OpenAPI schema as the service behaves: every error status of every route has the one error body.

FastAPI documents a 422 with its own ``HTTPValidationError`` body (``{"detail": [...]}``), which this service
never sends (:mod:`packseq.server.middleware` answers ``{"error": {...}}``), and it knows nothing of the
statuses that the app's middleware and handlers add around a route. :func:`install` replaces the app's
``openapi()`` with one that, for every operation,

* declares 422 wherever a request has a parameter or a body (a value out of range, an unknown field),
* declares 400 (malformed JSON), 413 (body too large) and 415 (not JSON, or not UTF-8) wherever it has a body,
  and 413 on every ``POST`` (the body-size guard reads no schema),
* declares 401 on every ``/v1`` route when the server has a token,
* and gives each 4xx/5xx response the body :class:`~packseq.server.schemas.ErrorResponse`,

then drops FastAPI's unused validation schemas, so schemathesis' ``response_schema_conformance`` and
``status_code_conformance`` hold for every route (``tests/server/test_server_schemathesis.py``).
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

__all__ = ["install"]

_ERROR_REF = {"$ref": "#/components/schemas/ErrorResponse"}
_DESCRIPTIONS = {
    "400": "Malformed JSON",
    "401": "Missing or wrong bearer token",
    "413": "Request body too large",
    "415": "The body is not JSON (`Content-Type: application/json`), or not UTF-8",
    "422": "A bad value: an unknown field, a wrong type, a value out of range",
}
_VERBS = ("get", "put", "post", "delete", "patch")


def install(app: FastAPI, *, token: bool) -> None:
    """Make ``app.openapi()`` return the schema described in the module docstring (built once, then cached)."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title, version=app.version, description=app.description, routes=app.routes
            )
            app.openapi_schema = fix_errors(schema, token=token)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def fix_errors(schema: dict[str, Any], *, token: bool) -> dict[str, Any]:
    """``schema`` with every error status declared and typed as ``ErrorResponse`` (changed in place)."""
    from packseq.server.schemas import ErrorResponse

    components = schema.setdefault("components", {}).setdefault("schemas", {})
    if "ErrorResponse" not in components:
        body = ErrorResponse.model_json_schema(ref_template="#/components/schemas/{model}")
        components.update(body.pop("$defs", {}))
        components["ErrorResponse"] = body
    for path, item in schema.get("paths", {}).items():
        for verb in _VERBS:
            operation = item.get(verb)
            if operation is None:
                continue
            answers = operation.setdefault("responses", {})
            wanted: list[str] = []
            if operation.get("parameters") or "requestBody" in operation:
                wanted.append("422")
            if "requestBody" in operation:
                wanted += ["400", "413", "415"]
            if verb == "post":
                wanted.append("413")
            if token and path.startswith("/v1"):
                wanted.append("401")
            for status in wanted:
                answers.setdefault(status, {"description": _DESCRIPTIONS[status]})
            for status, answer in answers.items():
                if status[:1] in ("4", "5"):
                    answer["content"] = {"application/json": {"schema": dict(_ERROR_REF)}}
    for unused in ("HTTPValidationError", "ValidationError"):
        components.pop(unused, None)
    return schema
