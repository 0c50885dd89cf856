"""Trajectories (object or headset poses over time) and the lazy, cached handle that reads them.

Parsing is the only slow part of BoxED (3,600 files, ~90 MB of JSON), so it happens on first access
only, with orjson into three numpy arrays instead of one Python object per pose.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from packseq.data.validate import read_json
from packseq.errors import DataError

T = TypeVar("T")


@dataclass(frozen=True, slots=True, eq=False)
class Trajectory:
    """Poses sampled over time (about 20 Hz in BoxED), world frame, Unity Y up."""

    timestamps_ms: np.ndarray
    """Sample times in ms since the scene started, shape ``(n,)``, int64."""
    rotations: np.ndarray
    """Shape ``(n, 3, 3)``."""
    translations: np.ndarray
    """Shape ``(n, 3)``."""
    path: Path | None = None
    """The file it was read from."""

    def __len__(self) -> int:
        return int(self.timestamps_ms.shape[0])

    def __repr__(self) -> str:
        name = f" from {self.path.name!r}" if self.path else ""
        return f"Trajectory({len(self)} samples, {self.start_ms}-{self.end_ms} ms{name})"

    @property
    def start_ms(self) -> int:
        """Time of the first sample."""
        return int(self.timestamps_ms[0])

    @property
    def end_ms(self) -> int:
        """Time of the last sample."""
        return int(self.timestamps_ms[-1])

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last sample."""
        return (self.end_ms - self.start_ms) / 1000.0


def parse_trajectory(data: object, path: Path) -> Trajectory:
    """Build a :class:`Trajectory` from parsed JSON, checking every sample's shape and types."""
    if not isinstance(data, list):
        raise DataError(f"expected a list of samples, got {type(data).__name__}", path=path)
    if not data:
        raise DataError("trajectory has no samples", path=path)
    try:
        stamps = [s["timeStamp"] for s in data]
        rotations = [s["rotation"] for s in data]
        translations = [s["translation"] for s in data]
    except (KeyError, TypeError):
        raise _locate(data, path) from None
    ts = _array(stamps, (len(data),), path, "timeStamp", "a number")
    rot = _array(rotations, (len(data), 3, 3), path, "rotation", "a 3x3 rotation")
    tr = _array(translations, (len(data), 3), path, "translation", "3 numbers")
    if ts.dtype.kind == "f" and not np.array_equal(ts, np.round(ts)):
        raise DataError("expected whole milliseconds", path=path, field="timeStamp")
    ts = ts.astype(np.int64)
    if (np.diff(ts) < 0).any():
        bad = int(np.argmax(np.diff(ts) < 0)) + 1
        raise DataError(f"time goes backwards ({ts[bad - 1]} -> {ts[bad]} ms)", path=path, field=f"[{bad}].timeStamp")
    for arr in (ts, rot, tr):
        arr.flags.writeable = False
    return Trajectory(ts, rot, tr, path)


def _array(values: list[object], shape: tuple[int, ...], path: Path, field: str, what: str) -> np.ndarray:
    """One numpy array from a list of per-sample values; names the first bad sample otherwise."""
    try:
        arr = np.array(values)
    except ValueError:  # ragged
        arr = None
    if arr is None or arr.shape != shape or arr.dtype.kind not in "if" or arr.dtype == np.bool_:
        index, value = _first_bad(values, shape[1:])
        raise DataError(f"expected {what}, got {value!r:.60}", path=path, field=f"[{index}].{field}")
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        raise DataError("expected finite numbers", path=path, field=field)
    return arr


def _first_bad(values: list[object], shape: tuple[int, ...]) -> tuple[int, object]:
    for i, v in enumerate(values):
        try:
            a = np.array(v)
        except ValueError:
            return i, v
        if a.shape != shape or a.dtype.kind not in "if" or a.dtype == np.bool_:
            return i, v
    return 0, values[0] if values else None


def _locate(data: list[object], path: Path) -> DataError:
    for i, s in enumerate(data):
        if not isinstance(s, dict):
            return DataError(f"expected an object, got {type(s).__name__}", path=path, field=f"[{i}]")
        for key in ("timeStamp", "rotation", "translation"):
            if key not in s:
                return DataError(f"missing key {key!r}", path=path, field=f"[{i}]")
    return DataError("malformed samples", path=path)


def read_trajectory(path: Path) -> Trajectory:
    """Read and check one trajectory file."""
    return parse_trajectory(read_json(path), path)


class Lazy(Generic[T]):
    """A value computed on first access, then cached; safe to share between threads."""

    __slots__ = ("_loader", "_lock", "_value")
    _MISSING = object()

    def __init__(self, loader: Callable[[], T]) -> None:
        self._loader = loader
        self._value: object = Lazy._MISSING
        self._lock = threading.Lock()

    @property
    def loaded(self) -> bool:
        """Whether the value has been computed."""
        return self._value is not Lazy._MISSING

    def get(self) -> T:
        """The value, computing it the first time."""
        if self._value is Lazy._MISSING:
            with self._lock:
                if self._value is Lazy._MISSING:
                    self._value = self._loader()
        return self._value  # type: ignore[return-value]

    def __repr__(self) -> str:
        return f"Lazy({'loaded' if self.loaded else 'not loaded'})"


def lazy_trajectory(path: Path) -> Lazy[Trajectory]:
    """A handle that reads ``path`` on first use (through the module attribute, so tests can count reads)."""
    import packseq.data.trajectory as module

    return Lazy(lambda: module.read_trajectory(path))
