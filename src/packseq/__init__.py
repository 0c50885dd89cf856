"""packseq: learn the order in which people pack groceries into a box, and predict it."""

from packseq.catalogue import CATALOGUE, START, ObjectInfo, resolve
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

__version__ = "0.1.0"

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
