"""Training and planning at scale: 1,000,000 synthetic sequences over a 10,000-object vocabulary.

    .venv/bin/python bench/train_large.py [--sequences 1000000] [--objects 10000] [--min-support 2e-5]

Targets (issue 3): training under 60 s and 2 GB peak memory; a 40-object plan under 10 ms.

The generator is a latent "packing" chain: every object has a rank (big/robust first) and eight preferred
successors a little further down the ranking (so the chain is top-down, like BoxED's); a sequence starts
among the top-ranked objects and follows a preferred successor 90% of the time, a uniformly random object
otherwise, for 5 to 25 steps (~15M tokens).
The data is written to a parquet file (``sequence_id, position, object``), and ``packseq train`` is run on it
in a fresh process so that its peak memory (ru_maxrss) is its own. The chain-only model is what is timed
(``--families none``): the thesis model; the other families are benchmarked by their own helpers.
The baseline, measured in the same run, is a plain-Python dict-of-Counter count of the same sequences,
the obvious way to write the mining step.

The default threshold is 2e-5 (a pair in at least 20 of the million sequences): at BoxED's 0.032, with ten
thousand objects each in ~0.15% of sequences, every item would be pruned.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np


def generate(n_seq: int, n_obj: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Tokens (int codes) and offsets of ``n_seq`` synthetic sequences."""
    rng = np.random.default_rng(seed)
    k = 8
    spread = max(n_obj // 30, k + 1)
    # forward only (a top-down chain, as packing is: thesis guideline 2); the last objects loop among themselves
    succ = np.minimum(np.arange(n_obj)[:, None] + rng.integers(1, spread, size=(n_obj, k)), n_obj - 1)
    succ[-spread:] = rng.integers(n_obj - spread, n_obj, size=(spread, k))
    lengths = rng.integers(5, 26, size=n_seq)
    width = int(lengths.max())
    seqs = np.empty((n_seq, width), dtype=np.int32)
    cur = rng.integers(0, max(n_obj // 20, 1), size=n_seq)
    for t in range(width):
        seqs[:, t] = cur
        follow = rng.random(n_seq) < 0.9
        nxt = succ[cur, rng.integers(0, k, size=n_seq)]
        cur = np.where(follow, nxt, rng.integers(0, n_obj, size=n_seq))
    mask = np.arange(width)[None, :] < lengths[:, None]
    offsets = np.zeros(n_seq + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return seqs[mask], offsets


def write_parquet(path: Path, tokens: np.ndarray, offsets: np.ndarray, n_obj: int) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    lengths = np.diff(offsets)
    seq_id = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)
    position = np.arange(tokens.size, dtype=np.int64) - np.repeat(offsets[:-1], lengths)
    names = pa.array([f"obj{i:05d}" for i in range(n_obj)])
    objects = pa.DictionaryArray.from_arrays(pa.array(tokens, type=pa.int32()), names)
    pq.write_table(pa.table({"sequence_id": seq_id, "position": position, "object": objects}), path)


def baseline_count(sequences: list[tuple[str, ...]]) -> float:
    """Seconds for a plain-Python count of items and consecutive pairs (occurrences and sequences)."""
    t0 = time.perf_counter()
    items: Counter[str] = Counter()
    pairs: Counter[tuple[str, str]] = Counter()
    pair_seqs: Counter[tuple[str, str]] = Counter()
    for seq in sequences:
        items.update(set(seq))
        here = list(zip(("<start>", *seq), seq, strict=False))
        pairs.update(here)
        pair_seqs.update(set(here))
    return time.perf_counter() - t0


def child_train(parquet: str, out: str, min_support: float) -> None:
    """Run in a fresh process: train from the parquet file, print timings and peak memory as JSON."""
    from packseq.cli.main import main

    t0 = time.perf_counter()
    code = main(["train", parquet, "-o", out, "--min-support", str(min_support), "--families", "none", "--json"])
    elapsed = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"code": code, "seconds": elapsed, "peak_bytes": peak}), file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=1_000_000)
    parser.add_argument("--objects", type=int, default=10_000)
    parser.add_argument("--min-support", type=float, default=2e-5)
    parser.add_argument("--plans", type=int, default=200)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child_train(args.child[0], args.child[1], float(args.child[2]))
        return

    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        t0 = time.perf_counter()
        tokens, offsets = generate(args.sequences, args.objects)
        parquet = tmpdir / "sequences.parquet"
        write_parquet(parquet, tokens, offsets, args.objects)
        print(
            f"generated {args.sequences:,} sequences, {tokens.size:,} tokens over {args.objects:,} objects "
            f"in {time.perf_counter() - t0:.1f} s"
        )

        model_path = tmpdir / "model.json"
        proc = subprocess.run(
            [sys.executable, __file__, "--child", str(parquet), str(model_path), str(args.min_support)],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONHASHSEED": "0"},
            check=False,
        )
        report = json.loads(proc.stderr.strip().splitlines()[-1])
        trained = json.loads(proc.stdout)
        if report["code"] != 0:
            sys.exit(f"packseq train failed: {proc.stderr}")
        print(
            f"packseq train (parquet -> model.json, chain only): {report['seconds']:.1f} s, "
            f"peak memory {report['peak_bytes'] / 2**30:.2f} GB  [targets: < 60 s, < 2 GB]"
        )
        print(
            f"  chain: {trained['states'] - 1:,} objects kept, {trained['transitions']:,} transitions, "
            f"model file {model_path.stat().st_size / 2**20:.0f} MB"
        )

        from packseq.markov.chain import MarkovChain
        from packseq.markov.mining import Encoded
        from packseq.modelfile import load_model
        from packseq.planning.planner import Planner

        t0 = time.perf_counter()
        model = load_model(model_path)
        print(f"load_model: {time.perf_counter() - t0:.1f} s")
        planner = Planner(model, method="beam", max_length=3)
        rng = np.random.default_rng(1)
        kept = list(model.chain.objects)
        requests = [[kept[i] for i in rng.choice(len(kept), size=40, replace=False)] for _ in range(args.plans)]
        timings = {}
        # cold: the first time these objects are seen, their level tables are built on demand; warm: 20 requests
        # seen before (their ~800 source states fit the default table cache of this chain)
        for label, batch in (("cold", requests), ("warm", requests[:20] * 5)):
            if label == "warm":
                for r in requests[:20]:  # prime: the cold run's later requests evicted these
                    planner.plan(r)
            wall, cpu = [], []
            for r in batch:
                t0, c0 = time.perf_counter(), time.process_time()
                planner.plan(r)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            timings[label] = (np.median(wall) * 1e3, np.median(cpu) * 1e3, np.percentile(cpu, 95) * 1e3)
        load = os.getloadavg()[0]
        print(f"40-object Beam-3 plans ({args.plans}), load average {load:.1f} on {os.cpu_count()} cores:")
        for label, (wall, cpu, p95) in timings.items():
            print(f"  {label}: median {wall:.2f} ms wall, {cpu:.2f} ms CPU (p95 {p95:.2f} ms CPU)  [target: < 10 ms]")
        chain = model.chain
        print(
            f"  level tables cached: {len(chain._cache)} source states (capacity {chain._cache_size} at "
            f"cache_bytes={chain.cache_bytes / 2**20:.0f} MB)"
        )

        names = tuple(f"obj{i:05d}" for i in range(args.objects))
        enc = Encoded(names, tokens, offsets)
        sequences = enc.sequences()
        t0 = time.perf_counter()
        MarkovChain.fit(sequences, min_support=args.min_support)
        fit_s = time.perf_counter() - t0
        base_s = baseline_count(sequences)
        print(
            f"mining + chain from Python sequences: {fit_s:.1f} s; plain-Python counting baseline {base_s:.1f} s "
            f"(x{base_s / fit_s:.1f})"
        )
        del sequences


if __name__ == "__main__":
    main()
