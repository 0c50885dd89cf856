"""``packseq train --engine``: which engine counts a source, and the glue between it and the train command."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from packseq.errors import InputError

__all__ = ["EngineRun", "resolve_engine"]


def resolve_engine(source: Path, engine: str | None) -> str:
    """The engine asked for, or the default: ``duckdb`` for a folder or glob of Parquet logs, else ``memory``."""
    from packseq.engines import ENGINES
    from packseq.engines.counts import is_log_source

    if engine is None:
        return "duckdb" if is_log_source(source) else "memory"
    if engine not in ENGINES:
        raise InputError(f"--engine {engine!r}: expected one of {', '.join(ENGINES)}")
    return engine


@dataclass
class EngineRun:
    """The engine options of one ``train`` command."""

    source: Path
    engine: str
    memory_limit: str | None
    master: str | None
    family_sample: int

    def __post_init__(self) -> None:
        if self.engine == "memory":
            for flag, value in (("--memory-limit", self.memory_limit), ("--master", self.master)):
                if value is not None:
                    raise InputError(f"{flag} applies to --engine duckdb or spark, not the in-memory engine")
        elif self.master is not None and self.engine != "spark":
            raise InputError(f"--master applies to --engine spark, not {self.engine}")
        if self.family_sample < 0:
            raise InputError(f"--family-sample must be 0 or more, got {self.family_sample}")

    def count(self, *, wants_families: bool) -> Any:
        """The engine's :class:`packseq.engines.counts.LogCounts` (sized like a source: ``len`` is sequences)."""
        from packseq.engines.train import count_with

        sample = self.family_sample if wants_families else 0
        counts = count_with(self.engine, self.source, memory_limit=self.memory_limit, master=self.master, sample=sample)
        return _Counted(counts)

    def build(self, data: Any, **options: Any) -> Any:
        from packseq.engines.train import build_model

        return build_model(data.counts, family_sample=self.family_sample, **options)


class _Counted:
    def __init__(self, counts: Any) -> None:
        self.counts = counts
        self.table = counts.table

    def __len__(self) -> int:
        return int(self.table.n_sequences)
