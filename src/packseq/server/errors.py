"""The service's own errors and the one table that turns any packseq error into an HTTP status and a code.

Domain errors (:mod:`packseq.errors`, :mod:`packseq.study.errors`, the ones below) carry no HTTP status:
:data:`ERROR_CODES` is the only place that gives them one. The server's handlers
(:mod:`packseq.server.middleware`) read it through :func:`status_and_code`, and :mod:`packseq.client` reads it
backwards through :func:`error_class` to raise the class a code stands for. This module imports neither
FastAPI nor starlette, so the client can use it without the ``serve`` extra.
A shared session store (Redis) that cannot be reached and a worker at its connection limit are the two
503s; otherwise only a bug in packseq produces a 5xx (``internal_error``).
"""

from __future__ import annotations

import re
from typing import NamedTuple

from packseq.errors import (
    DataError,
    InputError,
    ModelError,
    PackseqError,
    SessionError,
    StudyError,
    UnknownObjectError,
)
from packseq.study import errors as study

__all__ = [
    "ERROR_CODES",
    "REQUEST_CODES",
    "BodyTooLarge",
    "ClientDisconnected",
    "ErrorCode",
    "HeaderTimeout",
    "HeadersTooLarge",
    "InvalidPose",
    "NotInSession",
    "ServerBusy",
    "SessionConflict",
    "SessionLimitError",
    "SessionNotFound",
    "SessionStoreUnavailable",
    "TooManyObjects",
    "Unauthorized",
    "UnsupportedMediaType",
    "error_class",
    "status_and_code",
]


class Unauthorized(PackseqError, PermissionError):
    """The request has no bearer token, or the wrong one."""


class TooManyObjects(InputError):
    """An object list longer than the server's ``max_objects``."""


class UnsupportedMediaType(InputError):
    """A request body that does not say it is JSON."""


class BodyTooLarge(InputError):
    """A request body larger than the server's ``max_body_bytes``."""


class HeadersTooLarge(InputError):
    """A request line and headers larger than the server's ``max_header_bytes`` (answered before the app)."""


class HeaderTimeout(InputError):
    """A request (line, headers and body) that did not arrive within the server's ``header_timeout_s``."""


class ServerBusy(PackseqError):
    """A worker at its connection limit (``--limit-concurrency``): the request may be retried."""


class ClientDisconnected(PackseqError):
    """The client closed the connection while its request computed: the work was stopped (no one reads the
    answer; 499 is the status nginx logs for it)."""


class NotInSession(InputError):
    """A placement of an object that the session does not have left."""

    def __init__(self, message: str, field: str = "object") -> None:
        self.field = field
        super().__init__(message)


class InvalidPose(InputError):
    """A reported pose the box cannot hold (outside the walls, under the floor, far above the rim)."""

    def __init__(self, message: str, field: str = "position") -> None:
        self.field = field
        super().__init__(message)


class SessionNotFound(SessionError):
    """No session with this id: never created, deleted, or expired."""

    def __init__(self, message: str, session_id: str) -> None:
        self.session_id = session_id
        super().__init__(message)


class SessionStoreUnavailable(SessionError):
    """The shared session store (Redis) cannot be reached: the request may be retried."""


class SessionConflict(SessionError):
    """Another server changed the session while this one held an expired lock: retry the request."""

    def __init__(self, message: str, session_id: str = "") -> None:
        self.session_id = session_id
        super().__init__(message)


class SessionLimitError(SessionError):
    """The store already holds ``max_sessions`` live sessions."""

    def __init__(self, message: str, limit: int) -> None:
        self.limit = limit
        super().__init__(message)


class ErrorCode(NamedTuple):
    """One row of the table: an exception class, the HTTP status it is answered with, its stable code."""

    cls: type[PackseqError]
    status: int
    code: str


ERROR_CODES: tuple[ErrorCode, ...] = (
    # the service's own errors
    ErrorCode(Unauthorized, 401, "unauthorized"),
    ErrorCode(TooManyObjects, 422, "too_many_objects"),
    ErrorCode(UnsupportedMediaType, 415, "unsupported_media_type"),
    ErrorCode(BodyTooLarge, 413, "body_too_large"),
    ErrorCode(HeadersTooLarge, 431, "headers_too_large"),
    ErrorCode(HeaderTimeout, 408, "header_timeout"),
    ErrorCode(ServerBusy, 503, "server_busy"),
    ErrorCode(ClientDisconnected, 499, "client_disconnected"),
    ErrorCode(NotInSession, 422, "not_in_session"),
    ErrorCode(InvalidPose, 422, "invalid_pose"),
    ErrorCode(SessionNotFound, 404, "session_not_found"),
    ErrorCode(SessionLimitError, 429, "too_many_sessions"),
    ErrorCode(SessionStoreUnavailable, 503, "sessions_unavailable"),
    ErrorCode(SessionConflict, 503, "session_busy"),
    # the study database's refusals (subclasses before their parents)
    ErrorCode(study.StudyNotFoundError, 404, "study_not_found"),
    ErrorCode(study.NotAStudyError, 400, "not_a_study"),
    ErrorCode(study.StudyExistsError, 409, "study_exists"),
    ErrorCode(study.StudyConfigError, 422, "invalid_study_config"),
    ErrorCode(study.UnknownStudyError, 404, "unknown_study"),
    ErrorCode(study.UnknownTrialError, 404, "unknown_trial"),
    ErrorCode(study.InvalidJudgementError, 422, "invalid_judgement"),
    ErrorCode(study.NotHandedOutError, 409, "not_handed_out"),
    ErrorCode(study.HandedToOtherError, 409, "handed_to_other"),
    ErrorCode(study.AlreadyAnsweredError, 409, "already_answered"),
    ErrorCode(study.NotJSONError, 415, "unsupported_media_type"),
    ErrorCode(study.StudyBusyError, 409, "study_busy"),
    ErrorCode(study.StudyDatabaseError, 400, "study_database_error"),
    # the families of packseq.errors, for everything else
    ErrorCode(UnknownObjectError, 422, "unknown_object"),
    ErrorCode(SessionError, 404, "session_not_found"),
    ErrorCode(InputError, 422, "invalid_input"),
    ErrorCode(ModelError, 422, "model_error"),
    ErrorCode(DataError, 400, "data_error"),
    ErrorCode(StudyError, 400, "study_error"),
    ErrorCode(PackseqError, 400, "bad_request"),
)
"""Every packseq error class the service answers, most specific first: the first row the error is an
instance of gives its status and code. A class with no row of its own (a bare ``PackseqError`` subclass)
gets its family's status; for ``PackseqError`` itself the code is the class name in snake case."""

REQUEST_CODES: dict[str, tuple[int, type[PackseqError]]] = {
    "validation_error": (422, InputError),
    "malformed_json": (400, InputError),
}
"""Codes the server answers for a request it could not even read (no exception class of packseq raised
them): code -> (status, the class the client raises)."""

_BY_CODE: dict[str, type[PackseqError]] = {}
for _row in ERROR_CODES:  # a code shared by several rows stands for the first (most specific) of them
    _BY_CODE.setdefault(_row.code, _row.cls)
del _BY_CODE["bad_request"]  # a generic 400 says nothing about the class


def status_and_code(exc: PackseqError) -> tuple[int, str]:
    """HTTP status and machine-readable code for a packseq error (a 4xx; 503 when a shared session store is down)."""
    row = next(r for r in ERROR_CODES if isinstance(exc, r.cls))
    if row.cls is PackseqError:
        return row.status, _snake(type(exc).__name__)
    return row.status, row.code


def error_class(code: str) -> type[PackseqError] | None:
    """The exception class an error code stands for, or None for a code packseq does not define."""
    if code in REQUEST_CODES:
        return REQUEST_CODES[code][1]
    return _BY_CODE.get(code)


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()
