"""Count a Parquet order log in DuckDB: streaming, out of core, under a memory limit.

DuckDB reads and checks the Parquet files (schema, nulls), finds the object names and the number of
sequences, and streams the rows in log order in batches of about a million rows; each batch of whole
sequences is counted with the in-memory path's own numpy counting and the partial counts are summed
(:class:`packseq.engines.counts.OrderedStream` with ``count=True``), which also gives the content hash and
the families' sample. The work is one pass, linear in the rows, and the memory a batch plus the distinct
pairs. A log whose rows are not grouped by sequence with increasing positions (found while streaming) is
streamed again sorted by DuckDB, which spills to a temporary folder past ``memory_limit``.

(Counting in SQL instead, with a window over every row partitioned by sequence and a grouping by sequence
and pair, was 3 to 5 times slower at a million sequences and grew faster than linearly as the sort spilled.)
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Generator, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

from packseq.engines.counts import COLUMNS, DEFAULT_SAMPLE, LogCounts, OrderedStream, log_files, log_name
from packseq.errors import InputError
from packseq.markov.mining import SupportTable

__all__ = ["count_logs"]


BATCH_ROWS = 1 << 20

_INTEGERS = ("TINYINT", "SMALLINT", "INTEGER", "BIGINT", "HUGEINT", "UTINYINT", "USMALLINT", "UINTEGER", "UBIGINT")
_NUMERIC = (*_INTEGERS, "FLOAT", "DOUBLE", "REAL")


def _connect(memory_limit: str | None, threads: int | None, temp: str) -> Any:
    try:
        import duckdb
    except ImportError:
        raise InputError("the duckdb engine needs DuckDB: pip install 'packseq[duckdb]'") from None
    con = duckdb.connect(":memory:")
    try:
        if memory_limit:
            con.execute(f"SET memory_limit = '{_limit(memory_limit)}'")
        if threads:
            con.execute(f"SET threads = {int(threads)}")
        con.execute(f"SET temp_directory = '{temp}'")
    except duckdb.Error as exc:
        raise InputError(f"--memory-limit {memory_limit!r}: DuckDB refused it ({exc}); expected e.g. 2GB") from None
    return con


def _limit(text: str) -> str:
    if not all(c.isalnum() or c in ". " for c in text):
        raise InputError(f"--memory-limit {text!r}: expected a size such as 2GB or 512MB")
    return text


def count_logs(
    source: str | Path,
    *,
    memory_limit: str | None = None,
    threads: int | None = None,
    sample: int = DEFAULT_SAMPLE,
) -> LogCounts:
    """Items, pairs, the content hash and the first ``sample`` sequences of a Parquet log."""
    files = log_files(source)
    temp = tempfile.mkdtemp(prefix="packseq-duckdb-")
    try:
        con = _connect(memory_limit, threads, temp)
        try:
            return _count(con, files, log_name(source), sample)
        finally:
            con.close()
    finally:
        shutil.rmtree(temp, ignore_errors=True)


def _count(con: Any, files: list[Path], name: str, sample: int) -> LogCounts:
    import duckdb

    paths = [str(f) for f in files]
    try:
        _check_schema(con, paths)
        con.execute(
            "CREATE TEMP VIEW log AS SELECT sequence_id, CAST(position AS DOUBLE) AS position, object, "
            f"filename, file_row_number FROM read_parquet({_sql_list(paths)}, filename = true, "
            "file_row_number = true, union_by_name = true)"
        )
        _check_values(con)
        names = con.execute("SELECT DISTINCT object FROM log").fetchall()
        items = tuple(sorted(str(n) for (n,) in names))  # Python's order, as the in-memory path codes them
        [(n_sequences,)] = con.execute("SELECT count(DISTINCT sequence_id) FROM log").fetchall()
        table, digest, first = _ordered(con, paths, items, int(n_sequences), sample)
    except duckdb.Error as exc:
        raise InputError(f"{name}: DuckDB could not read the log ({type(exc).__name__}: {exc})") from None
    return LogCounts(table, digest, first, name)


def _sql_list(values: Sequence[str]) -> str:
    """A SQL list literal of strings (views cannot take prepared parameters)."""
    return "[" + ", ".join("'" + v.replace("'", "''") + "'" for v in values) + "]"


def _check_schema(con: Any, paths: Sequence[str]) -> None:
    """Every file has the three columns, ``object`` holds strings and ``position`` numbers."""
    rows = con.execute(
        "SELECT file_name, name, type, logical_type, converted_type FROM parquet_schema(?)", [list(paths)]
    ).fetchall()
    schema: dict[str, dict[str, str]] = {p: {} for p in paths}
    for file, col, physical, logical, converted in rows:
        schema.setdefault(file, {})[col] = f"{physical} {logical or ''} {converted or ''}"
    for path in paths:
        cols = schema.get(path, {})
        missing = [c for c in COLUMNS if c not in cols]
        if missing:
            raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected columns {', '.join(COLUMNS)}")
    types = dict(
        con.execute(
            "SELECT column_name, column_type FROM (DESCRIBE SELECT * FROM read_parquet(?, union_by_name = true))",
            [list(paths)],
        ).fetchall()
    )
    if types["object"] != "VARCHAR":
        raise InputError(f"{paths[0]}: column 'object' has type {types['object']}; expected object names (strings)")
    if not types["position"].startswith(_NUMERIC) and not types["position"].startswith("DECIMAL"):
        raise InputError(f"{paths[0]}: column 'position' has type {types['position']}; expected integers")


def _check_values(con: Any) -> None:
    """The first row with a null or empty value, named by file and row, as the in-memory reader names it."""
    bad = con.execute(
        "SELECT filename, file_row_number, sequence_id IS NULL, position IS NULL OR isnan(position), object "
        "FROM log WHERE sequence_id IS NULL OR position IS NULL OR isnan(position) OR object IS NULL OR object = '' "
        "LIMIT 1"
    ).fetchone()
    if bad is None:
        return
    file, row, no_seq, no_pos, obj = bad
    at = f"{file}: row {row + 1}"
    if no_seq:
        raise InputError(f"{at}: column 'sequence_id' is empty")
    if no_pos:
        raise InputError(f"{at}: column 'position' must be a number, got null")
    raise InputError(f"{at}: column 'object' must be a non-empty name, got {obj!r}")


def _raise_duplicate(con: Any) -> None:
    row = con.execute(
        "SELECT filename, file_row_number, sequence_id, position FROM log QUALIFY row_number() OVER "
        "(PARTITION BY sequence_id, position ORDER BY filename, file_row_number) = 2 "
        "ORDER BY filename, file_row_number LIMIT 1"
    ).fetchone()
    if row is None:  # the sorted stream broke order without a repeated position: should not happen
        raise InputError(
            "the log's rows could not be put in sequence order (sequence_id values that DuckDB "
            "and Arrow compare differently?)"
        )
    file, at, seq, pos = row
    raise InputError(f"{file}: row {at + 1}: sequence {seq!r} has position {pos:g} twice")


def _ordered(
    con: Any, paths: list[str], items: tuple[str, ...], n_sequences: int, sample: int
) -> tuple[SupportTable, str, list[tuple[str, ...]]]:
    """Counts, hash and sample from one scan in file order, or, if that shows the log is not grouped by
    sequence with increasing positions, from a scan DuckDB sorts (out of core) into log order."""
    stream = OrderedStream(items, sample, count=True)
    with closing(_batches(con, "SELECT sequence_id, position, object FROM log")) as batches:
        for seq, pos, obj in batches:
            stream.feed(seq, pos, obj)
            if not stream.in_order:
                break
    if stream.in_order:
        digest, first = stream.finish(n_sequences)
        if stream.in_order and stream.counts is not None:
            return stream.counts.table(), digest, first
    # sequences in order of first appearance (file, then row), each by position
    stream = OrderedStream(items, sample, count=True)
    sorted_query = """
        WITH files AS (SELECT f AS filename, i FROM unnest(?) WITH ORDINALITY AS t(f, i)),
        firsts AS (SELECT sequence_id, min((i, file_row_number)) AS first FROM log JOIN files USING (filename)
                   GROUP BY sequence_id)
        SELECT sequence_id, position, object FROM log JOIN firsts USING (sequence_id) ORDER BY first, position
    """
    with closing(_batches(con, sorted_query, [paths])) as batches:
        for seq, pos, obj in batches:
            stream.feed(seq, pos, obj)
            if not stream.in_order:  # sorted, so only a position given twice in one sequence breaks the order
                break
    if not stream.in_order:
        _raise_duplicate(con)
    digest, first = stream.finish(n_sequences)
    if not stream.in_order or stream.counts is None:
        _raise_duplicate(con)
    assert stream.counts is not None
    return stream.counts.table(), digest, first


def _batches(con: Any, query: str, params: list[Any] | None = None) -> Generator[tuple[Any, Any, Any], None, None]:
    reader = con.sql(query, params=params).to_arrow_reader(BATCH_ROWS)
    try:
        for batch in reader:
            yield batch.column(0), batch.column(1), batch.column(2)
    finally:
        reader.close()  # the connection runs no other query while a result is open
