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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from packseq.errors import InputError

SEQUENCE_SUFFIXES = (".jsonl", ".csv", ".parquet")


@dataclass(frozen=True, eq=False)
class SequenceSource:
    """Sequences plus where they came from (for model provenance)."""

    sequences: list[tuple[str, ...]]
    name: str
    """Folder or file name, e.g. ``"Dataset"`` or ``"orders.jsonl"``."""
    kind: str
    """``"boxed"``, ``"jsonl"``, ``"csv"`` or ``"parquet"``."""
    path: Path

    def __len__(self) -> int:
        return len(self.sequences)


def read_sequences(path: str | Path) -> SequenceSource:
    """Read a BoxED folder or a sequence file; errors name the file, line or row and what was expected."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or folder (expected a BoxED folder or a .jsonl/.csv/.parquet file)")
    if path.is_dir():
        from packseq.data import Dataset

        return SequenceSource([tuple(o) for o in Dataset.open(path).orders()], path.name, "boxed", path)
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        return SequenceSource(_read_jsonl(path), path.name, "jsonl", path)
    if suffix in (".csv", ".parquet"):
        return SequenceSource(_read_table(path, suffix), path.name, suffix[1:], path)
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


def _read_table(path: Path, suffix: str) -> list[tuple[str, ...]]:
    import pandas as pd

    columns = ["sequence_id", "position", "object"]
    try:
        if suffix == ".csv":
            frame = pd.read_csv(path, dtype={"object": str}, keep_default_na=False)
        else:
            frame = pd.read_parquet(path)
    except Exception as exc:  # pandas/pyarrow raise many types for a bad file
        raise InputError(f"{path}: cannot read as {suffix[1:]} ({type(exc).__name__}: {exc})") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected columns {', '.join(columns)}")
    objects = frame["object"]
    bad = objects.map(lambda v: not isinstance(v, str) or not v).to_numpy()
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{path}: row {row + 1}: column 'object' must be a non-empty name, got {objects.iloc[row]!r}")
    position = pd.to_numeric(frame["position"], errors="coerce")
    if position.isna().any():
        row = int(np.flatnonzero(position.isna().to_numpy())[0])
        value = frame["position"].iloc[row]
        raise InputError(f"{path}: row {row + 1}: column 'position' must be a number, got {value!r}")
    seq_codes, _ = pd.factorize(frame["sequence_id"], sort=False)
    if (seq_codes < 0).any():
        row = int(np.flatnonzero(seq_codes < 0)[0])
        raise InputError(f"{path}: row {row + 1}: column 'sequence_id' is empty")
    pos = position.to_numpy()
    order = np.lexsort((pos, seq_codes))
    sc, ps = seq_codes[order], pos[order]
    dup = (sc[1:] == sc[:-1]) & (ps[1:] == ps[:-1])
    if dup.any():
        row = int(order[1:][dup][0])
        raise InputError(
            f"{path}: row {row + 1}: sequence {frame['sequence_id'].iloc[row]!r} has position {ps[1:][dup][0]!r} twice"
        )
    names = objects.to_numpy(dtype=object)[order].tolist()
    bounds = np.flatnonzero(np.diff(sc)) + 1
    starts = [0, *bounds.tolist()]
    ends = [*bounds.tolist(), len(names)]
    return [tuple(names[a:b]) for a, b in zip(starts, ends, strict=True)] if names else []


def content_hash(sequences: Sequence[Sequence[str]]) -> str:
    """``sha256:...`` of the sequences themselves, so the same data hashes alike in any file format."""
    digest = hashlib.sha256()
    for seq in sequences:
        digest.update("\x1f".join(seq).encode("utf-8"))
        digest.update(b"\x1e")
    return "sha256:" + digest.hexdigest()
