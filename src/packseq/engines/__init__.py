"""Training engines: count a log's items and pairs somewhere other than in this process's memory.

Every engine reads order logs (Parquet files with columns ``sequence_id, position, object``; other columns
are ignored) and returns the same :class:`~packseq.engines.counts.LogCounts`: the support table the chain is
built from, the content hash, and a bounded sample of whole sequences for the families.
:func:`packseq.engines.train.train_from_logs` turns them into a model through the same function
``train_model`` uses, so a model file is identical whichever engine counted (docs/scale.md).

* ``memory``: today's path (:func:`packseq.sequences.read_sequences` then :func:`packseq.markov.mining.count_support`);
* ``duckdb``: SQL over the Parquet files, streaming, with a memory limit (:mod:`packseq.engines.duckdb`);
* ``spark``: the same counts as Spark DataFrame aggregations (:mod:`packseq.engines.spark`).
"""

from __future__ import annotations

ENGINES = ("memory", "duckdb", "spark")
"""Where `packseq train --engine` counts: in this process, in DuckDB, or on Spark."""

__all__ = ["ENGINES"]
