"""The count schema every engine fills, and the pieces they share (log files, the ordered stream).

An engine computes, over a log of ``sequence_id, position, object`` rows:

* ``items``: one row per object, ``object`` and ``sequences`` (how many sequences contain it);
* ``pairs``: one row per consecutive pair, ``src`` (an object, or null for ``<start>``), ``dst``, ``count``
  (occurrences over all sequences) and ``sequences`` (how many sequences contain the pair);
* ``n_sequences``;

and then streams the rows once in log order (sequences in order of first appearance, each by position)
through :class:`OrderedStream`, which computes :func:`packseq.sequences.content_hash` without holding the
log and keeps the first ``sample`` sequences for the families. :func:`support_table` turns the two frames
into the :class:`packseq.markov.mining.SupportTable` the in-memory path computes.

An engine that streams the rows anyway (DuckDB) can have the stream count them too (``count=True``):
each batch of whole sequences is counted by :func:`packseq.markov.mining.count_support`, the in-memory
path's own function, and the partial tables are summed (:class:`PartialCounts`), so the work is linear in
the rows and the memory bounded by a batch plus the distinct pairs.
"""

from __future__ import annotations

import glob as _glob
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.markov.mining import Encoded, SupportTable, count_support

__all__ = ["LogCounts", "OrderedStream", "PartialCounts", "is_log_source", "log_files", "log_name", "support_table"]


COLUMNS = ("sequence_id", "position", "object")
"""The columns a log must have (extra ones, e.g. ``participant`` or ``scene``, are ignored)."""

DEFAULT_SAMPLE = 100_000
"""Sequences the families are trained on when an engine counts the chain (``--family-sample``)."""


@dataclass(frozen=True, eq=False)
class LogCounts:
    """What an engine hands back: the chain's counts, the content hash and the families' sample."""

    table: SupportTable
    content_hash: str
    sample: list[tuple[str, ...]]
    """The first ``sample`` sequences in log order (all of them when the log is no longer)."""
    name: str
    kind: str = "parquet"


def is_log_source(source: str | Path) -> bool:
    """Whether ``source`` names a folder or glob of Parquet files (the engines' input, not a BoxED folder)."""
    text = str(source)
    if any(c in text for c in "*?["):
        return True
    path = Path(text)
    return path.is_dir() and next(path.rglob("*.parquet"), None) is not None


def log_files(source: str | Path) -> list[Path]:
    """The Parquet files of a log: a file, a folder (searched recursively) or a glob, in sorted order.

    Sorted order (of the path strings) is the log's order: the sequences of the first file come first.
    """
    text = str(source)
    if any(c in text for c in "*?["):
        files = sorted((Path(p) for p in _glob.glob(text, recursive=True) if Path(p).is_file()), key=str)
        what = "files match the glob"
    else:
        path = Path(text)
        if not path.exists():
            raise InputError(f"{path}: no such file or folder (expected Parquet order logs)")
        files = sorted(path.rglob("*.parquet"), key=str) if path.is_dir() else [path]
        what = "Parquet files are in the folder"
    if not files:
        raise InputError(f"{text}: no {what}; expected .parquet files with columns {', '.join(COLUMNS)}")
    for f in files:
        if f.suffix.lower() != ".parquet":
            raise InputError(f"{f}: not a .parquet file; the duckdb and spark engines read Parquet order logs")
    return files


def log_name(source: str | Path) -> str:
    """The provenance ``source`` of a log: the file or folder name, as the in-memory path records it."""
    text = str(source)
    return text if any(c in text for c in "*?[") else Path(text).name


def support_table(items: Any, pairs: Any, n_sequences: int) -> SupportTable:
    """The :class:`SupportTable` of an engine's two count frames (pandas), coded as the in-memory path codes."""
    import pandas as pd

    names = sorted(items["object"].tolist())
    index = pd.Index(names)
    by_name = pd.Series(items["sequences"].to_numpy(), index=items["object"].to_numpy())
    item_sequences = by_name.reindex(index).to_numpy(dtype=np.int64)
    src = pairs["src"]
    src_code = np.where(src.isna().to_numpy(), 0, index.get_indexer(src.fillna(names[0])) + 1)
    dst_code = index.get_indexer(pairs["dst"]) + 1
    if (dst_code <= 0).any() or (src_code < 0).any():
        raise InputError("engine counts: a pair names an object missing from the item counts")
    n_states = len(names) + 1
    order = np.argsort(src_code.astype(np.int64) * n_states + dst_code, kind="stable")
    return SupportTable(
        items=tuple(names),
        n_sequences=int(n_sequences),
        n_empty=0,
        item_sequences=item_sequences,
        pair_src=src_code[order].astype(np.int32),
        pair_dst=dst_code[order].astype(np.int32),
        pair_count=pairs["count"].to_numpy(dtype=np.int64)[order],
        pair_sequences=pairs["sequences"].to_numpy(dtype=np.int64)[order],
    )


class PartialCounts:
    """Sum the :class:`SupportTable` of batches of whole sequences into the table of all of them.

    Pairs are kept as sorted state-space keys (``src * (items + 1) + dst``) with their two counts; the
    batches' arrays are merged whenever they hold more rows than the merged table does (so the merging
    costs amortised linear time) and memory is a few times the number of distinct pairs.
    """

    MERGE_ROWS = 1 << 20
    """Pending pair rows that trigger a merge at the least (the merged table's size when it is larger)."""

    def __init__(self, items: tuple[str, ...]) -> None:
        self.items = items
        self._width = len(items) + 1
        self.n_sequences = 0
        self._item_sequences = np.zeros(len(items), dtype=np.int64)
        self._keys = np.zeros(0, dtype=np.int64)
        self._count = np.zeros(0, dtype=np.int64)
        self._seqs = np.zeros(0, dtype=np.int64)
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._pending_rows = 0

    def add(self, codes: np.ndarray, offsets: np.ndarray) -> None:
        """Sequences ``codes[offsets[j]:offsets[j + 1]]`` (each whole, none empty) in item codes."""
        if offsets.size < 2:
            return
        part = count_support(Encoded(self.items, codes, offsets))
        self.n_sequences += part.n_sequences
        self._item_sequences += part.item_sequences
        keys = part.pair_src.astype(np.int64) * self._width + part.pair_dst
        self._pending.append((keys, part.pair_count, part.pair_sequences))
        self._pending_rows += keys.size
        if self._pending_rows > max(self._keys.size, self.MERGE_ROWS):
            self._merge()

    def _merge(self) -> None:
        if not self._pending:
            return
        keys = np.concatenate([self._keys, *(k for k, _, _ in self._pending)])
        count = np.concatenate([self._count, *(c for _, c, _ in self._pending)])
        seqs = np.concatenate([self._seqs, *(s for _, _, s in self._pending)])
        self._pending, self._pending_rows = [], 0
        order = np.argsort(keys, kind="stable")
        keys = keys[order]
        first = np.ones(keys.size, dtype=bool)
        first[1:] = keys[1:] != keys[:-1]
        at = np.flatnonzero(first)
        self._keys = keys[at]
        self._count = np.add.reduceat(count[order], at) if at.size else count[:0]
        self._seqs = np.add.reduceat(seqs[order], at) if at.size else seqs[:0]

    def table(self) -> SupportTable:
        """The summed table, as :func:`count_support` gives it for all the sequences at once."""
        self._merge()
        return SupportTable(
            items=self.items,
            n_sequences=self.n_sequences,
            n_empty=0,
            item_sequences=self._item_sequences.copy(),
            pair_src=(self._keys // self._width).astype(np.int32),
            pair_dst=(self._keys % self._width).astype(np.int32),
            pair_count=self._count.astype(np.int64),
            pair_sequences=self._seqs.astype(np.int64),
        )


class OrderedStream:
    """Feed a log's rows in log order, batch by batch; get the content hash and the first sequences.

    The hash is :func:`packseq.sequences.content_hash`: the sorted item names, every object code in
    order, then every sequence's length. Codes go straight into the digest; only the sequence start
    offsets (8 bytes a sequence) and the sample are kept. ``in_order`` turns False when a batch shows
    the rows are not grouped by sequence with increasing positions: the engine then re-reads them sorted.
    With ``count=True`` the rows are also counted (:attr:`counts`): the last, possibly unfinished, sequence
    of each batch waits for the next one, so that every count covers whole sequences.
    """

    def __init__(self, items: tuple[str, ...], sample: int, *, count: bool = False) -> None:
        import pyarrow as pa

        self.items = items
        self._value_set = pa.array(items, type=pa.string())
        self._digest = hashlib.sha256()
        for name in items:
            self._digest.update(name.encode("utf-8") + b"\x1f")
        self._digest.update(b"\x1e")
        self._starts: list[np.ndarray] = []
        self._rows = 0
        self._last_seq: Any = None
        self._last_pos: float | None = None
        self._sample_limit = sample
        self._sample_codes: list[np.ndarray] = []
        self._sample_done = sample <= 0
        self.in_order = True
        self.counts = PartialCounts(items) if count else None
        self._tail = np.zeros(0, dtype=np.int32)

    def feed(self, seq: Any, pos: Any, obj: Any) -> None:
        """One batch of rows as pyarrow arrays (``sequence_id``, ``position`` as float64, ``object``)."""
        import pyarrow as pa
        import pyarrow.compute as pc

        n = len(seq)
        if n == 0:
            return
        codes = pc.index_in(obj.cast(pa.string()), value_set=self._value_set).to_numpy(zero_copy_only=False)
        self._digest.update(np.ascontiguousarray(codes, dtype="<i4").tobytes())
        new = np.empty(n, dtype=bool)
        new[1:] = pc.not_equal(seq[1:], seq[:-1]).to_numpy(zero_copy_only=False)
        new[0] = self._last_seq is None or seq[0].as_py() != self._last_seq
        p = pos.to_numpy(zero_copy_only=False)
        if not new[0] and self._last_pos is not None and p[0] <= self._last_pos:
            self.in_order = False
        if n > 1 and bool(np.any(~new[1:] & (p[1:] <= p[:-1]))):
            self.in_order = False
        starts = np.flatnonzero(new)
        if not self._sample_done:
            have = sum(s.size for s in self._starts)
            room = self._sample_limit - have
            if starts.size > room:
                self._sample_codes.append(codes[: starts[room]].astype(np.int32))
                self._sample_done = True
            else:
                self._sample_codes.append(codes.astype(np.int32))
        self._starts.append(starts.astype(np.int64) + self._rows)
        self._rows += n
        self._last_seq = seq[n - 1].as_py()
        self._last_pos = float(p[-1])
        if self.counts is not None and self.in_order:
            self._count(codes.astype(np.int32), starts)

    def _count(self, codes: np.ndarray, starts: np.ndarray) -> None:
        """Count the whole sequences of tail + batch; keep the last one (it may go on in the next batch)."""
        assert self.counts is not None
        if starts.size == 0:
            self._tail = np.concatenate([self._tail, codes])
            return
        rows = np.concatenate([self._tail, codes])
        starts = starts + self._tail.size
        bounds = np.concatenate([[0], starts]) if self._tail.size else starts
        self.counts.add(rows[: bounds[-1]], bounds.astype(np.int64))
        self._tail = rows[bounds[-1] :]

    def finish(self, n_sequences: int) -> tuple[str, list[tuple[str, ...]]]:
        """The content hash and the sample; ``n_sequences`` (the distinct sequence ids) checks the grouping."""
        if self.counts is not None and self.in_order and self._tail.size:
            self.counts.add(self._tail, np.array([0, self._tail.size], dtype=np.int64))
            self._tail = self._tail[:0]
        starts = np.concatenate(self._starts) if self._starts else np.zeros(0, dtype=np.int64)
        if starts.size != n_sequences:  # a sequence's rows are split: the log is not grouped
            self.in_order = False
        lengths = np.diff(np.append(starts, self._rows))
        self._digest.update(np.ascontiguousarray(lengths, dtype="<i8").tobytes())
        codes = np.concatenate(self._sample_codes) if self._sample_codes else np.zeros(0, dtype=np.int32)
        k = min(self._sample_limit, starts.size) if self._sample_limit > 0 else 0
        offsets = np.append(starts[:k], codes.size if k else 0)
        sample = Encoded(self.items, codes, offsets.astype(np.int64)).sequences() if k else []
        return "sha256:" + self._digest.hexdigest(), sample
