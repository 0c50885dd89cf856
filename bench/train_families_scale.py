"""Default ``packseq train`` (the chain and every family) on 1M sequences over 10k objects, then planning.

    .venv/bin/python bench/train_families_scale.py [--sequences 1000000] [--objects 10000] [--keep DIR]

Targets (issue 17): with default options it finishes under 5 minutes and 4 GB, and every family it keeps
plans a 40-object set in under 10 ms. The log is the synthetic one of ``bench/train_scale.py``
(:mod:`packseq.engines.synthetic`) as one Parquet file; ``packseq train FILE`` (the in-memory engine: every
sequence in this process) and ``packseq train FOLDER`` (the DuckDB engine, families on the first 100,000) each
run in a fresh process, with wall and CPU seconds and the peak resident set from ``os.wait4``. Then each
model's kept families and the chain's default method plan 200 sets of 40 distinct objects drawn from the
10,000 (weighted by how often they occur, as a warehouse's orders would be), and the median, 99th
percentile and worst milliseconds per plan are printed; the baseline is the same plans by the chain's
``greedy`` method. (On a loaded machine the worst case is a preemption, not the method.)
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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packseq.engines.synthetic import object_names, write_log  # noqa: E402


def run_train(source: Path, out: Path) -> dict:
    cmd = [sys.executable, "-c", "from packseq.cli.main import run; run()", "train", str(source), "-o", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    start = time.perf_counter()
    proc = subprocess.Popen([*cmd, "--json"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    err = proc.stderr.read().decode() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"packseq train {source} failed: {err.strip()}")
    return {
        "seconds": seconds,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "peak_mb": usage.ru_maxrss / 1024,
        "warnings": [line for line in err.splitlines() if line.strip()],
    }


def plan_times(model_file: Path, sets: list[list[str]]) -> dict[str, tuple[float, float, float]]:
    """Median, 99th-percentile and worst ms per plan, for the chain's default and greedy methods and each family."""
    from packseq.modelfile import load_model
    from packseq.planning.planner import Planner

    model = load_model(model_file)
    methods = ["greedy", model.default_method, *sorted(model.families)]
    out = {}
    for method in dict.fromkeys(methods):
        planner = Planner(model, method=method)
        planner.plan(sets[0])  # warm
        times = []
        for objects in sets:
            t = time.perf_counter()
            plan = planner.plan(objects)
            times.append((time.perf_counter() - t) * 1000)
            assert sorted(plan.plan) == sorted(objects), method
        out[method] = (float(np.median(times)), float(np.percentile(times, 99)), float(np.max(times)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sequences", type=int, default=1_000_000)
    parser.add_argument("--objects", type=int, default=10_000)
    parser.add_argument("--sets", type=int, default=200)
    parser.add_argument("--keep", type=Path, default=None, help="folder to keep the log in (default: a temp one)")
    args = parser.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="packseq-families-"))
    folder = work / f"log-{args.sequences}"
    log = folder / "part-0000.parquet"
    try:
        if not log.exists():
            write_log(folder, args.sequences, args.objects, seed=args.sequences % 997)
        import pyarrow.parquet as pq

        counts = pq.read_table(log, columns=["object"]).column("object").value_counts()
        names = np.array(counts.field("values").to_pylist(), dtype=object)
        weights = np.array(counts.field("counts").to_pylist(), dtype=float)
        rng = np.random.default_rng(0)
        sets = [rng.choice(names, 40, replace=False, p=weights / weights.sum()).tolist() for _ in range(args.sets)]
        assert len(names) <= args.objects and set(names) <= set(object_names(args.objects))
        rows = []
        for engine, source in (("memory", log), ("duckdb", folder)):
            out = folder / f"default-{engine}.json"
            row = {"engine": engine, **run_train(source, out)}
            row["families"] = sorted(json.loads(out.read_text())["families"])
            row["plans"] = plan_times(out, sets)
            rows.append(row)
            print(json.dumps(row), flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    print(f"\npackseq train (default options), {args.sequences} sequences over {args.objects} objects")
    print(f"{'engine':>7} {'wall s':>7} {'cpu s':>7} {'peak MB':>8} {'< 5 min, 4 GB':>14}  families kept")
    for r in rows:
        ok = "yes" if r["seconds"] < 300 and r["peak_mb"] < 4096 else "NO"
        print(
            f"{r['engine']:>7} {r['seconds']:>7.1f} {r['cpu_s']:>7.1f} {r['peak_mb']:>8.0f} {ok:>14}  "
            f"{', '.join(r['families']) or '-'}"
        )
    print(f"\nplanning {args.sets} sets of 40 objects, ms per plan (target < 10 ms for each family)")
    print(f"{'engine':>7} {'method':>17} {'median':>8} {'p99':>8} {'worst':>8}")
    for r in rows:
        for method, (median, p99, worst) in r["plans"].items():
            tag = f"{method} ({'family' if method in r['families'] else 'chain'})"
            print(f"{r['engine']:>7} {tag:>17} {median:>8.3f} {p99:>8.3f} {worst:>8.3f}")
    for r in rows:
        for line in r["warnings"]:
            print(f"{r['engine']}: {line}")


if __name__ == "__main__":
    main()
