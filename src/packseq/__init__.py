"""packseq: learn the order in which people pack groceries into a box, and predict it."""

from typing import TYPE_CHECKING, Any

from packseq.errors import (
    DataError,
    InputError,
    ModelError,
    NotFittedError,
    PackseqError,
    SessionError,
    StudyError,
    UnknownObjectError,
)

if TYPE_CHECKING:
    from packseq.catalogue import CATALOGUE, START, ObjectInfo, resolve

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """The catalogue on first use, so a cached ``packseq data stats`` does not pay for building it."""
    if name in ("CATALOGUE", "START", "ObjectInfo", "resolve"):
        from packseq import catalogue

        return getattr(catalogue, name)
    raise AttributeError(f"module 'packseq' has no attribute {name!r}")


__all__ = [
    "CATALOGUE",
    "START",
    "DataError",
    "InputError",
    "ModelError",
    "NotFittedError",
    "ObjectInfo",
    "PackseqError",
    "SessionError",
    "StudyError",
    "UnknownObjectError",
    "__version__",
    "resolve",
]
