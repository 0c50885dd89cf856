"""Synthetic order logs shaped like a warehouse's: a popular core of objects and a long tail.

For the scale benchmark (``bench/train_scale.py``) and the engines' tests. A sequence starts at one of a few
heavy objects (with probability ``core_share``) or anywhere, then steps a few places along the catalogue, or jumps
back into the core; so the chain has a dense core and a sparse tail, as real logs do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["object_names", "synthetic_chunk", "write_log"]


def object_names(n_objects: int) -> list[str]:
    """``obj00000``, ``obj00001``, ...: names that sort in code order."""
    width = max(5, len(str(n_objects - 1)))
    return [f"obj{i:0{width}d}" for i in range(n_objects)]


def synthetic_chunk(
    rng: np.random.Generator,
    first_id: int,
    n_sequences: int,
    n_objects: int,
    *,
    core: int = 40,
    core_share: float = 0.5,
    min_length: int = 4,
    max_length: int = 14,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sequence_id, position, object code`` of ``n_sequences`` sequences (ids from ``first_id``)."""
    lengths = rng.integers(min_length, max_length + 1, size=n_sequences)
    total = int(lengths.sum())
    seq = np.repeat(np.arange(first_id, first_id + n_sequences, dtype=np.int64), lengths)
    starts = np.zeros(n_sequences, dtype=np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    pos = np.arange(total, dtype=np.int64) - np.repeat(starts, lengths)
    core = min(core, n_objects)
    step = rng.choice(np.array([1, 2, 3, 5]), size=total, p=[0.5, 0.25, 0.15, 0.1])
    jump = rng.random(total) < 0.25
    target = np.where(jump, rng.integers(0, core, size=total), -1)
    first = np.where(
        rng.random(n_sequences) < core_share,
        rng.integers(0, max(1, core // 5), size=n_sequences),
        rng.integers(0, n_objects, size=n_sequences),
    )
    # walk: object = previous + step (mod n), or a jump into the core; computed with one pass per position
    obj = np.empty(total, dtype=np.int64)
    obj[starts] = first
    for k in range(1, max_length):
        at = starts[lengths > k] + k
        prev = obj[at - 1]
        obj[at] = np.where(target[at] >= 0, target[at], (prev + step[at]) % n_objects)
    return seq, pos, obj


def write_log(
    path: str | Path,
    n_sequences: int,
    n_objects: int = 10_000,
    *,
    seed: int = 0,
    chunk: int = 500_000,
    files: int = 1,
) -> list[Path]:
    """Write a synthetic log as ``files`` Parquet files in the folder ``path`` (written chunk by chunk)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    names = pa.array(object_names(n_objects))
    rng = np.random.default_rng(seed)
    per_file = -(-n_sequences // files)
    out = []
    done = 0
    for f in range(files):
        target = folder / f"part-{f:04d}.parquet"
        count = min(per_file, n_sequences - done)
        with pq.ParquetWriter(
            target, pa.schema([("sequence_id", pa.int64()), ("position", pa.int64()), ("object", pa.string())])
        ) as writer:
            written = 0
            while written < count:
                k = min(chunk, count - written)
                seq, pos, obj = synthetic_chunk(rng, done + written, k, n_objects)
                table = pa.table({"sequence_id": seq, "position": pos, "object": names.take(pa.array(obj))})
                writer.write_table(table)
                written += k
        done += count
        out.append(target)
    return out
