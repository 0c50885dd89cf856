"""Reading JSON and checking its shape, so every error names the file and the field.

The checks are strict about types (a string ``"0.5"`` or ``true`` is not a number) because the Unity
exporter only ever writes numbers; anything else means the file was damaged or hand-edited.
"""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from packseq.errors import DataError

__all__ = [
    "expect_dict",
    "expect_list",
    "expect_rotation",
    "expect_str",
    "expect_vector",
    "parse_json",
    "read_bytes",
    "read_json",
    "stack",
]

_NUMBER = (int, float)


def read_json(path: Path) -> Any:
    """Parse one JSON file; a missing or unparsable file is a :class:`DataError` naming it."""
    return parse_json(read_bytes(path), path)


MAX_FILE_BYTES = 256 * 2**20
"""Largest data file read (BoxED's largest is well under 1 MB): a symlink to ``/dev/zero`` must not eat memory."""


def read_bytes(path: Path) -> bytes:
    """The file's bytes; a missing, unreadable, special (FIFO, device) or huge file is a :class:`DataError`."""
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise DataError("not a regular file (a FIFO, device or folder cannot be a data file)", path=path)
        if info.st_size > MAX_FILE_BYTES:
            raise DataError(
                f"file is {info.st_size} bytes, more than the {MAX_FILE_BYTES} a data file may have", path=path
            )
        return path.read_bytes()
    except FileNotFoundError:
        raise DataError("missing file", path=path) from None
    except OSError as exc:
        raise DataError(f"cannot read file ({exc.strerror})", path=path) from None


def parse_json(raw: bytes, path: Path) -> Any:
    """orjson-parse ``raw``; says whether the file looks truncated or otherwise invalid."""
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError as exc:
        kind = "truncated JSON" if _looks_truncated(raw) or "end of data" in str(exc) else "invalid JSON"
        raise DataError(f"{kind}: {exc}", path=path) from None


def stack(values: list[Any], shape: tuple[int, ...]) -> np.ndarray | None:
    """``values`` as one read-only float array of ``shape``, or ``None`` if any value is malformed.

    The quick check behind the per-field ones: callers fall back to ``expect_*`` on ``None`` to get a
    message naming the field. Booleans would pass ``np.array`` as numbers, so callers must also make
    sure the raw file contains no ``true``/``false`` before trusting this.
    """
    try:
        arr = np.array(values)
    except (ValueError, TypeError):
        return None
    if arr.shape != shape or arr.dtype.kind not in "if":
        return None
    arr = arr.astype(np.float64, copy=False)
    if not np.isfinite(arr).all():
        return None
    arr.flags.writeable = False
    return arr


def _looks_truncated(raw: bytes) -> bool:
    """True when the brackets never close, which is what an interrupted write leaves behind."""
    text = raw.rstrip()
    return not text or text[-1:] not in (b"]", b"}")


def expect_list(value: Any, path: Path, field: str | None) -> list[Any]:
    """``value`` as a list, or a DataError."""
    if not isinstance(value, list):
        raise DataError(f"expected a list, got {_kind(value)}", path=path, field=field)
    return value


def expect_dict(value: Any, path: Path, field: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """``value`` as an object that has every one of ``keys``."""
    if not isinstance(value, dict):
        raise DataError(f"expected an object, got {_kind(value)}", path=path, field=field)
    missing = [k for k in keys if k not in value]
    if missing:
        keys_text = ", ".join(map(repr, missing))
        raise DataError(f"missing key(s) {keys_text}", path=path, field=f"{field}.{missing[0]}")
    return value


def expect_str(value: Any, path: Path, field: str) -> str:
    """``value`` as a string."""
    if not isinstance(value, str):
        raise DataError(f"expected a string, got {_kind(value)}", path=path, field=field)
    return value


def expect_vector(value: Any, path: Path, field: str, length: int = 3) -> np.ndarray:
    """A read-only float vector of ``length`` numbers."""
    if not isinstance(value, list) or len(value) != length or not all(_is_number(x) for x in value):
        raise DataError(f"expected a list of {length} numbers, got {_describe(value)}", path=path, field=field)
    out = np.array(value, dtype=np.float64)
    if not np.isfinite(out).all():
        raise DataError(f"expected finite numbers, got {value!r}", path=path, field=field)
    out.flags.writeable = False
    return out


def expect_rotation(value: Any, path: Path, field: str) -> np.ndarray:
    """A read-only 3x3 float matrix (rows as BoxED writes them)."""
    ok = (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(row, list) and len(row) == 3 and all(_is_number(x) for x in row) for row in value)
    )
    if not ok:
        raise DataError(
            f"expected a 3x3 rotation (3 lists of 3 numbers), got {_describe(value)}", path=path, field=field
        )
    out = np.array(value, dtype=np.float64)
    if not np.isfinite(out).all():
        raise DataError("expected finite numbers in the rotation", path=path, field=field)
    out.flags.writeable = False
    return out


def _is_number(x: Any) -> bool:
    return type(x) in _NUMBER


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), f"a {type(value).__name__}"
    )


def _describe(value: Any) -> str:
    """A short description of a malformed value: its kind and, for lists, its shape."""
    if isinstance(value, list):
        shape = np.shape(value) if _rectangular(value) else None
        if shape is not None:
            return f"a list of shape {shape}"
        return f"a list of {len(value)} item(s)"
    text = repr(value)
    return f"{_kind(value)} {text[:40]}"


def _rectangular(value: list[Any]) -> bool:
    try:
        arr = np.array(value, dtype=object)
    except ValueError:
        return False
    return arr.dtype == object and arr.ndim >= 1 and all(not isinstance(x, list) for x in arr.ravel())
