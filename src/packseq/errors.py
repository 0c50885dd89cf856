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
Values from files and requests are quoted in messages with :func:`quote`, which caps their length and depth.
"""

from __future__ import annotations

import reprlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "DataError",
    "InputError",
    "ModelError",
    "NotFittedError",
    "PackseqError",
    "SessionError",
    "StudyError",
    "UnknownObjectError",
    "kind",
    "quote",
]

QUOTE_LIMIT = 80
"""Most characters of a value that :func:`quote` puts in a message."""

_REPR = reprlib.Repr()
# Depth 3 and a few items per level: a structure sharing references (a pickle's memo, a JSON file's nesting)
# costs at most 6**3 visits, however large it is when expanded.
_REPR.maxlevel = 3
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = _REPR.maxfrozenset = _REPR.maxdeque = 6
_REPR.maxstring = _REPR.maxother = QUOTE_LIMIT
_REPR.maxlong = 40


def kind(value: Any) -> str:
    """How a JSON value reads to a person ("a string", "a number", "an object"), for error messages."""
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, Mapping):
        return "an object"
    return {list: "a list", str: "a string", type(None): "null"}.get(type(value), type(value).__name__)


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for an error message, bounded in length, depth and work whatever ``value`` is.

    A hostile file can hold a megabyte-long name, a number of 2**20000 or lists nested through shared
    references 8**30 items wide; an error message must stay one short line and take no time to build.
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"  # str() of a huge int is slow, or refused
    try:
        text = _REPR.repr(value)
    except Exception:  # a __repr__ that fails (or recurses) must not turn a refusal into a crash
        text = f"<{type(value).__name__}>"
    text = text.replace("\n", "\\n").replace("\r", "\\r")
    return text if len(text) <= limit else text[: limit - 3] + "..."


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
        message = f"unknown object {quote(name)} (not in the {where})"
        if self.suggestions:
            message += "; did you mean " + ", ".join(quote(s) for s in self.suggestions) + "?"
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
