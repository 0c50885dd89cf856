"""Training the chain from Parquet order logs of 1M, 5M and 20M sequences: DuckDB engine against in-memory.

    .venv/bin/python bench/train_scale.py [--sizes 1000000,5000000,20000000] [--objects 10000]
                                          [--memory-limit 1500MB] [--memory-max 5000000] [--keep DIR]

Targets (issue 17): the DuckDB engine's peak memory stays under 2 GB at every size, and its time grows no
worse than linearly with the number of sequences; the in-memory engine is measured where it fits
(``--memory-max``: the largest size it is run on).

Each size is a synthetic log (:mod:`packseq.engines.synthetic`: 4 to 14 objects a sequence, ~9 tokens, over
``--objects`` objects) written as one Parquet file, then ``packseq train LOG --families none`` is run on it
in a fresh process per engine, so that each peak resident set size (``ru_maxrss`` of that child, from
``os.wait4``) is its own. DuckDB gets ``--memory-limit`` (it spills past it); the rest of the process (the
Python side, the count tables) must fit in what is left of 2 GB. Both engines write the model file, and the
two files are compared (they must be identical apart from their creation time).

Columns: wall seconds, CPU seconds (user + system over all threads, from the same ``wait4``), peak MB, wall
seconds per million sequences, and the ratios that check the targets: the time per million against the
smallest size's (linear growth: ~1.0), for wall time and for CPU time, and DuckDB's wall time against
in-memory's. On a shared machine the wall times follow the load; the CPU ratio is the fair growth figure.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packseq.engines.synthetic import write_log  # noqa: E402


def run_train(log: Path, engine: str, out: Path, memory_limit: str) -> tuple[float, float, float]:
    """Wall seconds, CPU seconds (user + system, all threads) and peak MB of one ``packseq train``, own process."""
    cmd = [sys.executable, "-c", "from packseq.cli.main import run; run()", "train", str(log), "-o", str(out)]
    cmd += ["--engine", engine, "--families", "none", "--min-support", "2e-5", "--json"]
    if engine == "duckdb":
        cmd += ["--memory-limit", memory_limit]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    err = proc.stderr.read().decode() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"packseq train --engine {engine} failed on {log}: {err.strip()}")
    return seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def same_model(a: Path, b: Path) -> bool:
    docs = []
    for path in (a, b):
        doc = json.loads(path.read_text())
        doc["provenance"].pop("created")
        doc["provenance"].pop("source")
        docs.append(doc)
    return docs[0] == docs[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", default="1000000,5000000,20000000")
    parser.add_argument("--objects", type=int, default=10_000)
    parser.add_argument("--memory-limit", default="1500MB")
    parser.add_argument("--memory-max", type=int, default=5_000_000, help="largest size the in-memory engine runs")
    parser.add_argument("--keep", type=Path, default=None, help="folder to keep the logs in (default: a temp one)")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    work = args.keep or Path(tempfile.mkdtemp(prefix="packseq-scale-"))
    work.mkdir(parents=True, exist_ok=True)
    rows = []
    try:
        for n in sizes:
            folder = work / f"log-{n}"
            log = folder / "part-0000.parquet"
            if not log.exists():
                t = time.perf_counter()
                write_log(folder, n, args.objects, seed=n % 997)
                print(
                    f"wrote {n} sequences to {log} ({log.stat().st_size / 2**20:.0f} MB) in "
                    f"{time.perf_counter() - t:.0f} s",
                    flush=True,
                )
            row = {"sequences": n}
            duck = run_train(log, "duckdb", folder / "duckdb.json", args.memory_limit)
            row["duckdb_s"], row["duckdb_cpu_s"], row["duckdb_mb"] = duck
            if n <= args.memory_max:
                row["memory_s"], row["memory_cpu_s"], row["memory_mb"] = run_train(
                    log, "memory", folder / "memory.json", ""
                )
                row["identical"] = same_model(folder / "duckdb.json", folder / "memory.json")
            rows.append(row)
            print(json.dumps(row), flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    base = rows[0]["duckdb_s"] / rows[0]["sequences"] * 1e6
    base_cpu = rows[0]["duckdb_cpu_s"] / rows[0]["sequences"] * 1e6
    print()
    print(
        f"{'sequences':>11} {'duckdb s':>9} {'cpu s':>7} {'peak MB':>8} {'s/1M':>6} {'vs first':>8} "
        f"{'cpu vs first':>12} {'memory s':>9} {'cpu s':>7} {'peak MB':>8} {'duck/mem':>8} {'same file':>9}"
    )
    for r in rows:
        per = r["duckdb_s"] / r["sequences"] * 1e6
        per_cpu = r["duckdb_cpu_s"] / r["sequences"] * 1e6
        mem = (
            (
                f"{r['memory_s']:>9.1f} {r['memory_cpu_s']:>7.1f} {r['memory_mb']:>8.0f} "
                f"{r['duckdb_s'] / r['memory_s']:>8.2f} {'yes' if r['identical'] else 'NO':>9}"
            )
            if "memory_s" in r
            else f"{'-':>9} {'-':>7} {'-':>8} {'-':>8} {'-':>9}"
        )
        print(
            f"{r['sequences']:>11} {r['duckdb_s']:>9.1f} {r['duckdb_cpu_s']:>7.1f} {r['duckdb_mb']:>8.0f} {per:>6.1f} "
            f"{per / base:>8.2f} {per_cpu / base_cpu:>12.2f} {mem}"
        )
    worst = max(r["duckdb_mb"] for r in rows)
    print(f"\nDuckDB peak {worst:.0f} MB (target < 2048 MB): {'ok' if worst < 2048 else 'OVER'}")


if __name__ == "__main__":
    main()
