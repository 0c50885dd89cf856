"""Training sources read into plain sequences of object names: a BoxED folder or a sequence file.

* a BoxED folder: each scene's cleaned packing order (:meth:`packseq.data.Dataset.orders`), canonical keys;
* ``.jsonl``: one JSON array of object names per line (blank lines are skipped);
* ``.csv`` / ``.parquet``: columns ``sequence_id, position, object``; rows are grouped by ``sequence_id``
  (sequences in order of first appearance) and ordered by ``position`` (which must be unique per sequence).

With a sequence file the vocabulary is whatever names it holds, spelled exactly as in the file.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from packseq.errors import InputError
from packseq.markov.mining import Encoded, encode

__all__ = ["SequenceSource", "content_hash", "read_sequences"]

SEQUENCE_SUFFIXES = (".jsonl", ".csv", ".parquet")


class SequenceSource:
    """Sequences plus where they came from (for model provenance).

    Held either as tuples of names or integer-coded (:class:`packseq.markov.mining.Encoded`, what big sequence
    files are read into); each form is derived from the other on first use.
    """

    def __init__(
        self,
        sequences: list[tuple[str, ...]] | None = None,
        name: str = "sequences",
        kind: str = "sequences",
        path: Path | None = None,
        *,
        encoded: Encoded | None = None,
    ) -> None:
        if sequences is None and encoded is None:
            raise ValueError("SequenceSource needs sequences or encoded")
        self._sequences = sequences
        self._encoded = encoded
        self.name = name
        """Folder or file name, e.g. ``"Dataset"`` or ``"orders.jsonl"``."""
        self.kind = kind
        """``"boxed"``, ``"jsonl"``, ``"csv"``, ``"parquet"`` (or ``"sequences"`` for in-memory data)."""
        self.path = path
        self.groups: list[int] | None = None
        """Participant session of each sequence (BoxED folders), for participant-grouped calibration."""

    @property
    def sequences(self) -> list[tuple[str, ...]]:
        """The sequences as tuples of names."""
        if self._sequences is None:
            assert self._encoded is not None
            self._sequences = self._encoded.sequences()
        return self._sequences

    @property
    def encoded(self) -> Encoded:
        """The sequences integer-coded (items sorted by name)."""
        if self._encoded is None:
            self._encoded = encode(self.sequences)
        return self._encoded

    def __len__(self) -> int:
        return len(self._encoded) if self._encoded is not None else len(self.sequences)

    def __repr__(self) -> str:
        return f"SequenceSource({self.name!r}, kind={self.kind!r}, {len(self)} sequences)"


EVENTS = ("cleaned", "raw")
"""How a BoxED scene becomes a sequence: ``cleaned`` (each object once, at its final placement) or ``raw``
(every PickPlace event as recorded, so a re-placed object contributes ``A → A``; what the author trained on)."""


def parse_participants(spec: str) -> frozenset[int]:
    """``"1-69,72"`` -> the participant sessions 1 to 69 and 72."""
    chosen: set[int] = set()
    for part in spec.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise InputError(f"participants: expected numbers and ranges such as 1-69,72, got {part!r}") from None
        if not 1 <= a <= b <= 10**6:
            raise InputError(f"participants: {part!r} is not a range of participant numbers from 1 up")
        chosen.update(range(a, b + 1))
    return frozenset(chosen)


def read_sequences(
    path: str | Path, *, events: str = "cleaned", participants: frozenset[int] | None = None
) -> SequenceSource:
    """Read a BoxED folder or a sequence file; errors name the file, line or row and what was expected.

    ``events`` and ``participants`` select what a BoxED folder contributes (see :data:`EVENTS`); a sequence
    file holds plain sequences, so for it they must stay at their defaults.
    """
    path = Path(path)
    if events not in EVENTS:
        raise InputError(f"events: expected one of {', '.join(EVENTS)}, got {events!r}")
    if not path.exists():
        raise InputError(f"{path}: no such file or folder (expected a BoxED folder or a .jsonl/.csv/.parquet file)")
    if path.is_dir():
        from packseq.data import Dataset

        scenes = list(Dataset.open(path))
        if participants is not None:
            scenes = [s for s in scenes if s.participant in participants]
            if not scenes:
                raise InputError(f"{path}: no scene of the chosen participants")
        orders = [tuple(s.raw_order if events == "raw" else s.order) for s in scenes]
        found = SequenceSource(orders, path.name, "boxed", path)
        found.groups = [int(s.participant) for s in scenes]
        return found
    if events != "cleaned" or participants is not None:
        raise InputError(f"{path}: --events and --participants select BoxED scenes; a sequence file has none")
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        return SequenceSource(_read_jsonl(path), path.name, "jsonl", path)
    if suffix in (".csv", ".parquet"):
        return SequenceSource(None, path.name, suffix[1:], path, encoded=_read_table(path, suffix))
    raise InputError(f"{path}: unknown source type {suffix!r}; expected a BoxED folder or .jsonl/.csv/.parquet")


def _read_jsonl(path: Path) -> list[tuple[str, ...]]:
    import orjson

    out: list[tuple[str, ...]] = []
    with path.open("rb") as fh:
        for lineno, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                value = orjson.loads(line)
            except orjson.JSONDecodeError as exc:
                raise InputError(f"{path}: line {lineno}: not valid JSON ({exc})") from None
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise InputError(f"{path}: line {lineno}: expected a JSON array of object names, got {line[:60]!r}")
            out.append(tuple(value))
    return out


def _read_table(path: Path, suffix: str) -> Encoded:
    """Read ``sequence_id, position, object`` rows straight into integer codes (no per-row Python objects)."""
    from packseq._extras import require

    pd = require("data", "pandas", feature=f"reading {path.name}")

    columns = ["sequence_id", "position", "object"]
    try:
        if suffix == ".csv":
            frame = pd.read_csv(path, dtype={"object": str}, keep_default_na=False)
        else:
            frame = pd.read_parquet(path, columns=None)
    except Exception as exc:  # pandas/pyarrow raise many types for a bad file
        raise InputError(f"{path}: cannot read as {suffix[1:]} ({type(exc).__name__}: {exc})") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected columns {', '.join(columns)}")
    try:
        obj_codes, names = pd.factorize(frame["object"], sort=True, use_na_sentinel=True)
    except TypeError:
        raise InputError(f"{path}: column 'object' mixes names with other values; expected names only") from None
    names = list(names)
    bad_name = [i for i, v in enumerate(names) if not isinstance(v, str) or not v]
    if bad_name or (obj_codes < 0).any():
        bad_rows = np.isin(obj_codes, bad_name) | (obj_codes < 0)
        row = int(np.flatnonzero(bad_rows)[0])
        value = _item(frame["object"].iloc[row])
        raise InputError(f"{_at(path, suffix, row)}: column 'object' must be a non-empty name, got {value!r}")
    position = pd.to_numeric(frame["position"], errors="coerce").to_numpy(dtype=np.float64)
    if np.isnan(position).any():
        row = int(np.flatnonzero(np.isnan(position))[0])
        value = _item(frame["position"].iloc[row])
        raise InputError(f"{_at(path, suffix, row)}: column 'position' must be a number, got {value!r}")
    seq_codes, _ = pd.factorize(frame["sequence_id"], sort=False)
    if (seq_codes < 0).any():
        row = int(np.flatnonzero(seq_codes < 0)[0])
        raise InputError(f"{_at(path, suffix, row)}: column 'sequence_id' is empty")
    in_order = seq_codes.size < 2 or bool(
        np.all((seq_codes[1:] > seq_codes[:-1]) | ((seq_codes[1:] == seq_codes[:-1]) & (position[1:] > position[:-1])))
    )
    if in_order:  # the usual layout (grouped, positions ascending): no sort, no copies
        order = np.arange(seq_codes.size)
        sc, ps = seq_codes, position
    else:
        order = np.lexsort((position, seq_codes))
        sc, ps = seq_codes[order], position[order]
    dup = (sc[1:] == sc[:-1]) & (ps[1:] == ps[:-1])
    if dup.any():
        row = int(order[1:][dup][0])
        seq = _item(frame["sequence_id"].iloc[row])
        raise InputError(f"{_at(path, suffix, row)}: sequence {seq!r} has position {ps[1:][dup][0]:g} twice")
    del frame, position, ps
    codes = (obj_codes if in_order else obj_codes[order]).astype(np.int32)
    lengths = np.bincount(sc, minlength=int(sc.max()) + 1 if sc.size else 0)
    offsets = np.zeros(lengths.size + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return Encoded(tuple(names), codes, offsets)


def _at(path: Path, suffix: str, row: int) -> str:
    """Where a data row is: a line number for CSV (header is line 1), a row number for parquet."""
    return f"{path}: line {row + 2}" if suffix == ".csv" else f"{path}: row {row + 1}"


def _item(value: object) -> object:
    return value.item() if isinstance(value, np.generic) else value


def content_hash(sequences: Sequence[Sequence[str]] | Encoded | SequenceSource) -> str:
    """``sha256:...`` of the non-empty sequences themselves, so the same data hashes alike in any file format.

    It hashes the canonical integer coding: the sorted item names, then each sequence's codes and length.
    """
    enc = sequences.encoded if isinstance(sequences, SequenceSource) else encode(sequences)
    digest = hashlib.sha256()
    for name in enc.items:
        digest.update(name.encode("utf-8") + b"\x1f")
    digest.update(b"\x1e")
    digest.update(np.ascontiguousarray(enc.codes, dtype="<i4").tobytes())
    lengths = np.diff(enc.offsets)
    digest.update(np.ascontiguousarray(lengths[lengths > 0], dtype="<i8").tobytes())
    return "sha256:" + digest.hexdigest()
