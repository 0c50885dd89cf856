"""packseq's exceptions, all under one root so callers can catch at the level they need.

    PackseqError
    ├── DataError            a dataset file or field is missing or malformed (names file and field)
    ├── UnknownObjectError   a name the catalogue or the model vocabulary does not know (with suggestions)
    ├── ModelError           a model file is invalid, or a model cannot do what was asked
    │   └── NotFittedError   a model was used before it was fitted
    ├── InputError           a bad argument or input file for a command (names the value and what was expected)
    ├── StudyError           the study database refuses an operation (unknown trial, double answer, ...)
    └── SessionError         an unknown or expired planning session

Each subclass also derives from the built-in exception that existing ``except`` blocks would catch.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = [
    "DataError",
    "InputError",
    "ModelError",
    "NotFittedError",
    "PackseqError",
    "SessionError",
    "StudyError",
    "UnknownObjectError",
]


class PackseqError(Exception):
    """Root of every error packseq raises on purpose."""


class DataError(PackseqError, ValueError):
    """A dataset file is missing or malformed."""

    def __init__(self, message: str, *, path: str | Path | None = None, field: str | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self.field = field
        where = []
        if path is not None:
            where.append(str(path))
        if field is not None:
            where.append(f"field {field!r}")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class UnknownObjectError(PackseqError, KeyError):
    """A name that resolves to no known object."""

    def __init__(self, name: str, suggestions: Sequence[str] = (), *, where: str = "catalogue") -> None:
        self.name = name
        self.suggestions = tuple(suggestions)
        message = f"unknown object {name!r} (not in the {where})"
        if self.suggestions:
            message += "; did you mean " + ", ".join(repr(s) for s in self.suggestions) + "?"
        self.message = message
        super().__init__(message)

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


class ModelError(PackseqError, ValueError):
    """A model file is invalid or a model cannot do what was asked."""


class NotFittedError(ModelError, AttributeError):
    """A model was used before ``fit``."""


class InputError(PackseqError, ValueError):
    """A bad argument or input file."""


class StudyError(PackseqError, RuntimeError):
    """The study database refuses an operation."""


class SessionError(PackseqError, LookupError):
    """An unknown or expired planning session."""
