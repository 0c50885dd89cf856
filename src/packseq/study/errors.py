"""Why the study database refuses an operation.

All derive from :class:`packseq.errors.StudyError`, so the CLI prints them as one line. They carry no HTTP
status: the service's answer for each (status and stable code) is in :data:`packseq.server.errors.ERROR_CODES`.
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


class NotAStudyError(StudyError):
    """The file exists but is not a packseq study database (or has a newer schema)."""


class StudyExistsError(StudyError, FileExistsError):
    """``study create`` refuses to overwrite an existing database."""


class StudyConfigError(StudyError, ValueError):
    """A bad study configuration: unknown condition, too few scenes, bad trial count, ..."""


class UnknownStudyError(StudyError, LookupError):
    """A study id the database does not hold."""


class UnknownTrialError(StudyError, LookupError):
    """A trial id the database does not hold."""


class InvalidJudgementError(StudyError, ValueError):
    """A judgement other than ``human`` or ``computer``."""


class NotHandedOutError(StudyError):
    """An answer for a trial nobody was shown (most often a mistyped trial id)."""


class HandedToOtherError(StudyError):
    """An answer naming a participant other than the one the trial was handed to."""


class AlreadyAnsweredError(StudyError):
    """A second answer for a trial without ``amend``."""


class NotJSONError(StudyError):
    """A request body that is not declared as JSON (keeps other web pages from posting answers)."""


class StudyDatabaseError(StudyError):
    """SQLite failed (disk full, I/O error, ...); nothing was recorded by the failed operation."""


class StudyBusyError(StudyDatabaseError):
    """Another writer held the database longer than the busy timeout; retry."""
