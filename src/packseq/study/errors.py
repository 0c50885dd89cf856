"""Why the study database refuses an operation; each error carries the HTTP status and a stable code.

All derive from :class:`packseq.errors.StudyError` (so the CLI prints them as one line and the service turns
them into ``{"error": {"code", "message"}}``). ``status`` and ``code`` are class attributes so a handler can
read them without knowing the subclass.
"""

from __future__ import annotations

from packseq.errors import StudyError

__all__ = [
    "AlreadyAnsweredError",
    "HandedToOtherError",
    "InvalidJudgementError",
    "NotAStudyError",
    "NotHandedOutError",
    "NotJSONError",
    "StudyBusyError",
    "StudyConfigError",
    "StudyDatabaseError",
    "StudyExistsError",
    "StudyNotFoundError",
    "UnknownStudyError",
    "UnknownTrialError",
]


class StudyNotFoundError(StudyError, FileNotFoundError):
    """No study database at the given path."""

    status = 404
    code = "study_not_found"


class NotAStudyError(StudyError):
    """The file exists but is not a packseq study database (or has a newer schema)."""

    status = 400
    code = "not_a_study"


class StudyExistsError(StudyError, FileExistsError):
    """``study create`` refuses to overwrite an existing database."""

    status = 409
    code = "study_exists"


class StudyConfigError(StudyError, ValueError):
    """A bad study configuration: unknown condition, too few scenes, bad trial count, ..."""

    status = 422
    code = "invalid_study_config"


class UnknownStudyError(StudyError, LookupError):
    """A study id the database does not hold."""

    status = 404
    code = "unknown_study"


class UnknownTrialError(StudyError, LookupError):
    """A trial id the database does not hold."""

    status = 404
    code = "unknown_trial"


class InvalidJudgementError(StudyError, ValueError):
    """A judgement other than ``human`` or ``computer``."""

    status = 422
    code = "invalid_judgement"


class NotHandedOutError(StudyError):
    """An answer for a trial nobody was shown (most often a mistyped trial id)."""

    status = 409
    code = "not_handed_out"


class HandedToOtherError(StudyError):
    """An answer naming a participant other than the one the trial was handed to."""

    status = 409
    code = "handed_to_other"


class AlreadyAnsweredError(StudyError):
    """A second answer for a trial without ``amend``."""

    status = 409
    code = "already_answered"


class NotJSONError(StudyError):
    """A request body that is not declared as JSON (keeps other web pages from posting answers)."""

    status = 415
    code = "unsupported_media_type"


class StudyDatabaseError(StudyError):
    """SQLite failed (disk full, I/O error, ...); nothing was recorded by the failed operation."""

    status = 400
    code = "study_database_error"


class StudyBusyError(StudyDatabaseError):
    """Another writer held the database longer than the busy timeout; retry."""

    status = 409
    code = "study_busy"
