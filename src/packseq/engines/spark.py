"""Count a Parquet order log with Spark: the DuckDB engine's counts as DataFrame aggregations.

The log can be local (a file, folder or glob) or anything Spark reads (``s3a://bucket/logs/``, ``hdfs://``);
the aggregations run on the cluster and only the count tables come back to the driver. The content hash
needs the rows once in log order, so the driver also streams them (``toLocalIterator``, one partition at a
time): that is the one part whose cost grows with the log on the driver (docs/scale.md).
"""

from __future__ import annotations

import os
import re
import socket
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from packseq.engines.counts import COLUMNS, DEFAULT_SAMPLE, LogCounts, OrderedStream, log_files, log_name, support_table
from packseq.errors import InputError

__all__ = ["check_master", "count_logs", "session"]


DEFAULT_MASTER = "local[2]"
BATCH_ROWS = 200_000


def _is_url(text: str) -> bool:
    return bool(re.match(r"^[a-z][a-z0-9+.-]*://", text)) and not text.startswith("file://")


def _spark_memory(limit: str) -> str:
    match = re.fullmatch(r"\s*(\d+)\s*([kmgt])i?b?\s*", limit.lower())
    if not match:
        raise InputError(f"--memory-limit {limit!r}: expected a size such as 2GB or 512MB")
    return match.group(1) + match.group(2)


def check_master(master: str) -> None:
    """A ``spark://host:port`` master must answer on its port (Spark itself would retry for minutes)."""
    if not master.startswith("spark://"):
        if not re.fullmatch(r"local(\[(\d+|\*)(,\d+)?\])?|yarn|k8s://.+", master):
            raise InputError(f"--master {master!r}: expected local[N], spark://HOST:PORT, yarn or k8s://...")
        return
    for hostport in master[len("spark://") :].split(","):
        host, _, port = hostport.partition(":")
        try:
            with socket.create_connection((host, int(port or 7077)), timeout=5):
                return
        except (OSError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            last = f"{host}:{port or 7077} ({reason})"
    raise InputError(f"--master {master}: no Spark master answers at {last}; expected a running master")


def session(master: str | None = None, memory_limit: str | None = None) -> Any:
    """The active Spark session, or a new one on ``master`` (``local[2]`` by default; under ``spark-submit``
    without ``--master``, the master ``spark-submit`` was given)."""
    try:
        with warnings.catch_warnings():  # PySpark warns that it has not caught up with pandas 3 yet
            warnings.filterwarnings("ignore", message="PySpark does not yet fully support pandas")
            from pyspark.sql import SparkSession
    except ImportError:
        raise InputError("the spark engine needs PySpark: pip install 'packseq[spark]'") from None
    if master is not None:
        check_master(master)
    active = SparkSession.getActiveSession()
    if active is not None:
        return active
    submitted = master is None and "PYSPARK_GATEWAY_PORT" in os.environ  # under spark-submit: its --master
    master = master or DEFAULT_MASTER
    builder = SparkSession.builder if submitted else SparkSession.builder.master(master)
    builder = (
        builder.appName("packseq train")
        .config("spark.sql.execution.arrow.pyspark.enabled", "true")
        .config("spark.ui.enabled", "false")
        .config("spark.ui.showConsoleProgress", "false")
    )
    if master.startswith("local"):  # a few shuffle partitions suit one machine; a cluster keeps its own
        builder = builder.config("spark.sql.shuffle.partitions", "8")
    if memory_limit:
        builder = builder.config("spark.driver.memory", _spark_memory(memory_limit))
    try:
        spark = builder.getOrCreate()
        spark.sparkContext.setLogLevel("ERROR")
        return spark
    except Exception as exc:  # Java missing, or the JVM refused to start
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(
            f"cannot start Spark on {master} ({text}); the spark engine needs Java 17 or newer "
            "(Debian: apt-get install openjdk-17-jre-headless)"
        ) from None


def count_logs(
    source: str | Path,
    *,
    master: str | None = None,
    memory_limit: str | None = None,
    sample: int = DEFAULT_SAMPLE,
) -> LogCounts:
    """Items, pairs, the content hash and the first ``sample`` sequences of a Parquet log, counted by Spark."""
    text = str(source)
    if _is_url(text):
        paths, name = [text], text.rstrip("/").rsplit("/", 1)[-1] or text
    else:
        files = log_files(source)
        _check_local_schemas(files)
        paths, name = [str(f) for f in files], log_name(source)
    spark = session(master, memory_limit)
    from py4j.protocol import Py4JError
    from pyspark.errors import PySparkException

    try:
        return _count(spark, paths, name, sample)
    except (PySparkException, Py4JError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{name}: Spark could not count the log ({first})") from None


def _check_local_schemas(files: list[Path]) -> None:
    """Name the file that lacks a column (Spark's merged schema would only give nulls)."""
    import pyarrow.parquet as pq

    for f in files:
        try:
            names = pq.read_schema(f).names
        except Exception as exc:  # pyarrow raises several types for a file that is not Parquet
            raise InputError(f"{f}: cannot read as parquet ({type(exc).__name__}: {exc})") from None
        missing = [c for c in COLUMNS if c not in names]
        if missing:
            raise InputError(f"{f}: missing column(s) {', '.join(missing)}; expected columns {', '.join(COLUMNS)}")


def _count(spark: Any, paths: list[str], name: str, sample: int) -> LogCounts:
    from pyspark.sql import Window
    from pyspark.sql import functions as F
    from pyspark.sql import types as T

    raw = spark.read.option("mergeSchema", "true").parquet(*paths)
    missing = [c for c in COLUMNS if c not in raw.columns]
    if missing:
        raise InputError(f"{name}: missing column(s) {', '.join(missing)}; expected columns {', '.join(COLUMNS)}")
    types = {f.name: f.dataType for f in raw.schema.fields}
    if not isinstance(types["object"], T.StringType):
        raise InputError(f"{name}: column 'object' has type {types['object'].simpleString()}; expected object names")
    if not isinstance(types["position"], T.NumericType):
        raise InputError(f"{name}: column 'position' has type {types['position'].simpleString()}; expected integers")
    log = raw.select(
        "sequence_id",
        F.col("position").cast("double").alias("position"),
        "object",
        F.col("_metadata.file_path").alias("file"),
        F.col("_metadata.row_index").alias("row"),
    )
    bad = (
        log.filter(
            F.col("sequence_id").isNull()
            | F.col("position").isNull()
            | F.isnan("position")
            | F.col("object").isNull()
            | (F.col("object") == "")
        )
        .orderBy("file", "row")
        .first()
    )
    if bad is not None:
        at = f"{_local(bad['file'])}: row {bad['row'] + 1}"
        if bad["sequence_id"] is None:
            raise InputError(f"{at}: column 'sequence_id' is empty")
        if bad["position"] is None or bad["position"] != bad["position"]:
            raise InputError(f"{at}: column 'position' must be a number, got null")
        raise InputError(f"{at}: column 'object' must be a non-empty name, got {bad['object']!r}")
    w = Window.partitionBy("sequence_id").orderBy("position")
    steps = log.select(
        "sequence_id",
        F.col("object").alias("dst"),
        F.lag("object").over(w).alias("src"),
        (F.lag("position").over(w) == F.col("position")).cast("long").alias("duplicate"),
    )
    per_sequence = steps.groupBy("sequence_id", "src", "dst").agg(
        F.count("*").alias("n"), F.coalesce(F.sum("duplicate"), F.lit(0)).alias("d")
    )
    pairs = per_sequence.groupBy("src", "dst").agg(
        F.sum("n").alias("count"), F.count("*").alias("sequences"), F.sum("d").alias("duplicates")
    )
    pairs = _pandas(pairs)
    if int(pairs["duplicates"].sum()):
        _raise_duplicate(log)
    items = log.select("sequence_id", "object").distinct().groupBy("object").agg(F.count("*").alias("sequences"))
    n_sequences = log.select("sequence_id").distinct().count()
    table = support_table(_pandas(items), pairs, int(n_sequences))
    firsts = log.groupBy("sequence_id").agg(F.min(F.struct("file", "row")).alias("first"))
    ordered = log.join(firsts, "sequence_id").orderBy("first", "position").select("sequence_id", "position", "object")
    stream = OrderedStream(table.items, sample)
    for seq, pos, obj in _batches(ordered):
        stream.feed(seq, pos, obj)
    digest, first = stream.finish(table.n_sequences)
    return LogCounts(table, digest, first, name)


def _pandas(frame: Any) -> Any:
    """A (small) count table on the driver, through Arrow."""
    return frame.toArrow().to_pandas() if hasattr(frame, "toArrow") else frame.toPandas()


def _raise_duplicate(log: Any) -> None:
    from pyspark.sql import Window
    from pyspark.sql import functions as F

    w = Window.partitionBy("sequence_id", "position").orderBy("file", "row")
    row = log.withColumn("k", F.row_number().over(w)).filter(F.col("k") == 2).orderBy("file", "row").first()
    raise InputError(
        f"{_local(row['file'])}: row {row['row'] + 1}: sequence {row['sequence_id']!r} "
        f"has position {row['position']:g} twice"
    )


def _local(uri: str) -> str:
    return uri[len("file:") :].lstrip("/").join(("/", "")) if uri.startswith("file:") else uri


def _batches(frame: Any) -> Iterator[tuple[Any, Any, Any]]:
    """The rows of a sorted DataFrame as pyarrow arrays, one partition at a time on the driver."""
    import pyarrow as pa

    seq: list[Any] = []
    pos: list[float] = []
    obj: list[str] = []
    for row in frame.toLocalIterator(prefetchPartitions=True):
        seq.append(row[0])
        pos.append(row[1])
        obj.append(row[2])
        if len(seq) >= BATCH_ROWS:
            yield pa.array(seq), pa.array(pos, pa.float64()), pa.array(obj, pa.string())
            seq, pos, obj = [], [], []
    if seq:
        yield pa.array(seq), pa.array(pos, pa.float64()), pa.array(obj, pa.string())
