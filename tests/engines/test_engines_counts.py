"""The ordered stream's counting: batches of whole sequences summed give the in-memory path's table."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from packseq.engines.counts import OrderedStream, PartialCounts
from packseq.engines.synthetic import object_names, synthetic_chunk
from packseq.markov.mining import SupportTable, count_support
from packseq.sequences import SequenceSource, content_hash


def _log(n_sequences: int, n_objects: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    seq, pos, obj = synthetic_chunk(np.random.default_rng(seed), 0, n_sequences, n_objects, max_length=30)
    names = object_names(n_objects)
    return seq, pos * 7 + 2, np.array(names, dtype=object)[obj], names


def _same(a: SupportTable, b: SupportTable) -> None:
    assert a.items == b.items and a.n_sequences == b.n_sequences
    for field in ("item_sequences", "pair_src", "pair_dst", "pair_count", "pair_sequences"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


@pytest.mark.parametrize("batch", [1, 5, 64, 1000, 100_000])
def test_any_batching_counts_what_the_in_memory_path_counts(batch: int) -> None:
    seq, pos, obj, _ = _log(400, 50, seed=batch)
    cuts = np.flatnonzero(np.diff(seq)) + 1
    sequences = [tuple(s) for s in np.split(obj, cuts)]
    expected = count_support(sequences)
    stream = OrderedStream(expected.items, 10, count=True)
    for start in range(0, len(seq), batch):  # sequences of up to 30 rows span batches of 1, 5 and 64 rows
        part = slice(start, start + batch)
        stream.feed(pa.array(seq[part]), pa.array(pos[part], pa.float64()), pa.array(obj[part].tolist()))
    digest, sample = stream.finish(len(sequences))
    assert stream.in_order and stream.counts is not None
    _same(stream.counts.table(), expected)
    assert digest == content_hash(SequenceSource(sequences, "log", "parquet"))
    assert sample == sequences[:10]


def test_partial_counts_merge_many_small_batches(monkeypatch) -> None:
    monkeypatch.setattr(PartialCounts, "MERGE_ROWS", 50)  # merge every few batches
    seq, _, obj, _ = _log(3000, 200, seed=11)
    sequences = [tuple(s) for s in np.split(obj, np.flatnonzero(np.diff(seq)) + 1)]
    expected = count_support(sequences)
    partial = PartialCounts(expected.items)
    index = {n: i for i, n in enumerate(expected.items)}
    for k in range(0, len(sequences), 7):
        chunk = sequences[k : k + 7]
        codes = np.array([index[o] for s in chunk for o in s], dtype=np.int32)
        offsets = np.concatenate([[0], np.cumsum([len(s) for s in chunk])]).astype(np.int64)
        partial.add(codes, offsets)
    _same(partial.table(), expected)
    assert partial.table().pair_src.size > 1000  # many merges of the pending batches
