"""Trajectories (object or headset poses over time) and the lazy, cached handle that reads them.

Parsing is the only slow part of BoxED (3,600 files, ~90 MB of JSON), so it happens on first access
only, with orjson into three numpy arrays instead of one Python object per pose.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from packseq.data.validate import parse_json, read_bytes
from packseq.errors import DataError

__all__ = [
    "LAYOUT_BYTES_PER_FILE",
    "LAYOUT_BYTES_PER_SAMPLE",
    "ROTATION_TOLERANCE",
    "Lazy",
    "Trajectory",
    "lazy_trajectory",
    "parse_trajectory",
    "read_trajectories",
    "read_trajectory",
    "read_trajectory_strict",
]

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


MAX_TIMESTAMP_MS = 2**53
"""Largest |timeStamp| accepted: every such millisecond count is exact as a float and safe to subtract in int64."""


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
    out_of_range = np.abs(ts) > MAX_TIMESTAMP_MS  # checked before any arithmetic: int64 would wrap silently
    if out_of_range.any():
        bad = int(np.argmax(out_of_range))
        raise DataError(
            f"{float(ts[bad]):g} ms is outside ±2**53 ms (about 285,000 years)", path=path, field=f"[{bad}].timeStamp"
        )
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
    result = read_trajectories([path])[0]
    if isinstance(result, DataError):
        raise result
    return result


def read_trajectory_strict(path: Path) -> Trajectory:
    """Read one file with orjson and check every sample (the reference path; gives precise errors)."""
    raw = read_bytes(path)
    data = parse_json(raw, path)
    if b"true" in raw or b"false" in raw:  # numpy would quietly read booleans as 1.0 and 0.0
        _reject_booleans(data, path)
    return parse_trajectory(data, path)


def _reject_booleans(data: object, path: Path) -> None:
    if not isinstance(data, list):
        return
    for i, sample in enumerate(data):
        if not isinstance(sample, dict):
            continue
        for key, value in sample.items():
            flat = value if isinstance(value, list) else [value]
            flat = [x for v in flat for x in (v if isinstance(v, list) else [v])]
            if any(isinstance(x, bool) for x in flat):
                raise DataError(f"expected numbers, got a boolean in {value!r:.60}", path=path, field=f"[{i}].{key}")


# --- the fast path ---------------------------------------------------------------------------------
# BoxED trajectories come from one Unity exporter with a fixed pretty-printed layout. One bytes.translate
# keeps only the numbers and commas and turns each sample's "{" into a line break, which makes CSV of
# 13 numbers per line; all such files are then parsed by one multi-threaded pyarrow CSV call.
# A file takes this path only if it provably has the exporter's layout:
#   - exactly LAYOUT_BYTES_PER_SAMPLE * n + LAYOUT_BYTES_PER_FILE bytes were deleted (keys, brackets,
#     quotes, indentation), so there are no strings, literals, lowercase exponents or extra keys,
#   - every line has exactly 13 fields, an integer timestamp and 12 floats,
#   - timestamps never decrease and every rotation is orthonormal (a swapped key order would not be).
# Anything else goes through the strict orjson path, which names the bad field; both paths give
# identical arrays on the real data (tests/data/test_data_real.py checks this).

_NUMBER_CHARS = b"0123456789.-+E"
_CSV_TABLE = bytes(10 if c == ord("{") else c for c in range(256))
_CSV_DELETE = bytes(c for c in range(256) if c not in _NUMBER_CHARS and c not in b",{")
LAYOUT_BYTES_PER_SAMPLE = 226
"""Bytes that are not numbers or commas in one sample as the exporter (and ``json.dumps(indent=2)``) writes it."""
LAYOUT_BYTES_PER_FILE = 3
"""The same for the enclosing ``[`` ... ``]`` and line breaks of a file."""
ROTATION_TOLERANCE = 1e-3
"""Largest |R Rᵀ - I| entry the fast path accepts; BoxED's float32 rotations are within 3e-7."""
_COLUMNS = [f"c{i}" for i in range(14)]  # 13 numbers and the empty field after the trailing comma


def _fast_csv(raw: bytes) -> tuple[bytes, int] | None:
    """The CSV lines of a file in the exporter's layout, and its sample count; else ``None``."""
    csv = raw.translate(_CSV_TABLE, _CSV_DELETE)
    n = csv.count(b"\n")
    if n == 0 or len(raw) - len(csv) != LAYOUT_BYTES_PER_SAMPLE * n + LAYOUT_BYTES_PER_FILE:
        return None
    return csv, n


def _parse_csv(chunks: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Timestamps ``(n,)``, rotations ``(n, 3, 3)``, translations ``(n, 3)`` from CSV chunks.

    Raises ``pyarrow.ArrowInvalid`` on anything that is not a whole-ms integer or a number where expected.
    """
    import pyarrow as pa
    import pyarrow.csv as pcsv

    types = {c: pa.float64() for c in _COLUMNS[1:13]}
    types["c0"] = pa.int64()
    table = pcsv.read_csv(
        pa.py_buffer(b",".join([*chunks, b""])),  # every line ends with a comma
        read_options=pcsv.ReadOptions(column_names=_COLUMNS, block_size=1 << 22, use_threads=False),
        parse_options=pcsv.ParseOptions(quote_char=False),
        convert_options=pcsv.ConvertOptions(
            include_columns=_COLUMNS[:13], column_types=types, null_values=[], strings_can_be_null=False
        ),
    )
    n = table.num_rows
    ts = table.column(0).to_numpy()
    rot = np.empty((n, 9), dtype=np.float64)
    for i in range(9):
        rot[:, i] = table.column(1 + i).to_numpy()
    tr = np.empty((n, 3), dtype=np.float64)
    for i in range(3):
        tr[:, i] = table.column(10 + i).to_numpy()
    return ts, rot.reshape(n, 3, 3), tr


def _strict(path: Path) -> Trajectory | DataError:
    try:
        return read_trajectory_strict(path)
    except DataError as exc:
        return exc


def read_trajectories(paths: Sequence[Path], *, strict: bool = False) -> list[Trajectory | DataError]:
    """Read many trajectory files at once: each result is a :class:`Trajectory` or the file's :class:`DataError`.

    Files with the Unity exporter's layout go through one batched pyarrow CSV parse; the rest (and any
    batch that fails to parse) through the strict orjson reader, so errors always name file and field.
    ``strict=True`` sends every file through orjson (slower; also rejects what the fast path tolerates,
    see docs/data.md).
    """
    if strict:
        return [_strict(p) for p in paths]
    results: list[Trajectory | DataError | None] = [None] * len(paths)
    fast: list[tuple[int, bytes, int]] = []
    for i, path in enumerate(paths):
        try:
            raw = read_bytes(path)
        except DataError as exc:
            results[i] = exc
            continue
        csv = _fast_csv(raw)
        if csv is None:
            results[i] = _strict(path)
        else:
            fast.append((i, *csv))
    _parse_batch(fast, paths, results)
    return results  # type: ignore[return-value]


def _parse_batch(
    batch: list[tuple[int, bytes, int]], paths: Sequence[Path], results: list[Trajectory | DataError | None]
) -> None:
    """Parse a batch in one call; on failure, halve it until the bad file is found (then strict)."""
    import pyarrow as pa

    if not batch:
        return
    counts = np.array([n for _, _, n in batch])
    try:
        ts, rot, tr = _parse_csv([chunk for _, chunk, _ in batch])
    except pa.ArrowInvalid:
        ts = None
    if ts is None or ts.shape[0] != counts.sum():
        if len(batch) == 1:
            results[batch[0][0]] = _strict(paths[batch[0][0]])
            return
        mid = len(batch) // 2
        _parse_batch(batch[:mid], paths, results)
        _parse_batch(batch[mid:], paths, results)
        return
    bounds = np.concatenate([[0], np.cumsum(counts)])
    bad = _bad_rows(ts, rot, tr, bounds)
    for arr in (ts, rot, tr):
        arr.flags.writeable = False
    for k, (i, _, _) in enumerate(batch):
        a, b = bounds[k], bounds[k + 1]
        if bad is not None and bad[a:b].any():
            results[i] = _strict(paths[i])  # it describes the problem (or accepts an unusual layout)
        else:
            results[i] = Trajectory(ts[a:b], rot[a:b], tr[a:b], paths[i])


def _bad_rows(ts: np.ndarray, rot: np.ndarray, tr: np.ndarray, bounds: np.ndarray) -> np.ndarray | None:
    """Rows that break the fast path's promises (time going back, non-finite, not a rotation), or ``None``."""
    back = np.zeros(ts.shape[0], dtype=bool)
    back[1:] = ts[1:] < ts[:-1]
    back[bounds[1:-1]] = False  # each file starts its own clock
    r = rot.reshape(-1, 9)
    rows = (r[:, 0:3], r[:, 3:6], r[:, 6:9])
    error = np.zeros(ts.shape[0])
    for i in range(3):
        for j in range(i, 3):
            dot = rows[i][:, 0] * rows[j][:, 0] + rows[i][:, 1] * rows[j][:, 1] + rows[i][:, 2] * rows[j][:, 2]
            np.maximum(error, np.abs(dot - (i == j)), out=error)
    bad = back | ~(error <= ROTATION_TOLERANCE) | (np.abs(ts) > MAX_TIMESTAMP_MS)  # NaN fails the comparison
    if not np.isfinite(tr).all():
        bad |= ~np.isfinite(tr).all(axis=1)
    return bad if bad.any() else None


class Lazy(Generic[T]):
    """A value computed on first access, then cached; safe to share between threads."""

    __slots__ = ("_loader", "_lock", "_value")
    _MISSING = object()

    def __init__(self, loader: Callable[[], T]) -> None:
        self._loader = loader
        self._value: object = Lazy._MISSING
        self._lock = threading.Lock()

    def set(self, value: T) -> None:
        """Fill the cache from outside (batch reading); a value already loaded is kept."""
        with self._lock:
            if self._value is Lazy._MISSING:
                self._value = value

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
