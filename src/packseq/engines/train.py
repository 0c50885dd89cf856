"""Train a model with an engine: count the log there, then build the model as the in-memory path does."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from packseq.engines.counts import DEFAULT_SAMPLE, LogCounts
from packseq.errors import InputError
from packseq.training import FAMILY_MAX_OBJECTS

__all__ = ["build_model", "count_with", "train_from_logs"]


def count_with(
    engine: str,
    source: str | Path,
    *,
    memory_limit: str | None = None,
    master: str | None = None,
    sample: int = DEFAULT_SAMPLE,
) -> LogCounts:
    """Run ``engine`` (``duckdb`` or ``spark``) over a Parquet log."""
    if engine == "duckdb":
        from packseq.engines.duckdb import count_logs

        return count_logs(source, memory_limit=memory_limit, sample=sample)
    if engine == "spark":
        from packseq.engines.spark import count_logs as spark_count

        return spark_count(source, master=master, sample=sample, memory_limit=memory_limit)
    raise InputError(f"--engine {engine!r}: expected memory, duckdb or spark")


def train_from_logs(
    source: str | Path,
    *,
    engine: str = "duckdb",
    min_support: float = 0.032,
    self_loops: bool = True,
    families: Sequence[str] | None = None,
    memory_limit: str | None = None,
    master: str | None = None,
    family_sample: int = DEFAULT_SAMPLE,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    **family_options: Any,
) -> Any:
    """A :class:`packseq.modelfile.Model` from a Parquet log counted by ``engine`` (see :func:`build_model`)."""
    _check_sample(family_sample)
    wants_families = families is None or bool(families)
    counts = count_with(
        engine, source, memory_limit=memory_limit, master=master, sample=family_sample if wants_families else 0
    )
    return build_model(
        counts,
        min_support=min_support,
        self_loops=self_loops,
        families=families,
        family_sample=family_sample,
        family_max_objects=family_max_objects,
        **family_options,
    )


def _check_sample(family_sample: int) -> None:
    if family_sample < 0:
        raise InputError(f"--family-sample must be 0 or more, got {family_sample}")


def build_model(
    counts: LogCounts,
    *,
    min_support: float = 0.032,
    self_loops: bool = True,
    families: Sequence[str] | None = None,
    family_sample: int = DEFAULT_SAMPLE,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    **family_options: Any,
) -> Any:
    """The model of an engine's counts, built by the function ``train_model`` uses.

    The chain uses every sequence. The families fit on the first ``family_sample`` sequences of the log:
    when the log is longer a one-line warning says so and ``provenance["families_sample"]`` records it;
    with ``family_sample=0`` the families are skipped (also with a warning).
    """
    from packseq.training import model_from_counts

    _check_sample(family_sample)
    wants_families = families is None or bool(families)
    n = counts.table.n_sequences
    extra: dict[str, Any] = {}
    if wants_families and family_sample == 0:
        warnings.warn("model families not trained: --family-sample is 0 (give a number of sequences)", stacklevel=2)
        families = []
    elif wants_families and n > family_sample:
        warnings.warn(
            f"model families trained on the first {family_sample} of {n} sequences "
            "(the limit is --family-sample N; 0 skips the families)",
            stacklevel=2,
        )
        extra["families_sample"] = len(counts.sample)
    return model_from_counts(
        counts.table,
        counts.sample,
        source_name=counts.name,
        source_kind=counts.kind,
        content_hash=counts.content_hash,
        min_support=min_support,
        self_loops=self_loops,
        families=families,
        provenance=extra,
        family_max_objects=family_max_objects,
        **family_options,
    )
