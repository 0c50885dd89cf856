"""Beam-3 plans of 24 objects with the shipped model: per-plan time in-process and in ``--batch`` mode.

    .venv/bin/python bench/plan.py [--plans 2000]

Target (issue 3): under 1 ms per plan in ``--batch`` mode (the thesis reports under 100 ms per request).

The baseline, run in the same process on the same requests, is the straightforward implementation of
Algorithm 4.1: no level tables, every step of every beam searches the chain breadth-first from the beam's
last state (over ``chain.successors``) until it meets a level holding a remaining object. Its plans are
checked to be identical to packseq's, so the ratio compares equal work.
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

from packseq.catalogue import CATALOGUE, START
from packseq.markov.chain import MarkovChain
from packseq.modelfile import load_model
from packseq.planning.planner import Planner


def naive_level(chain: MarkovChain, state: str, remaining: Counter) -> tuple[int, list[tuple[str, float]]]:
    """Breadth-first from ``state`` until a level holds a remaining object: that level and its objects."""
    seen: set[str] = set()
    frontier = {state: 1.0}
    k = 0
    while frontier:
        k += 1
        nxt: dict[str, float] = {}
        for u, pu in frontier.items():
            for v, p in chain.successors(u).items():
                if v not in seen:
                    nxt[v] = max(nxt.get(v, 0.0), pu * p)
        seen |= set(nxt)
        hits = [(v, p) for v, p in nxt.items() if remaining[v] > 0]
        if hits:
            return k, sorted(hits, key=lambda vp: (-vp[1], chain.index(vp[0])))
        frontier = nxt
    return 0, []


def naive_beam(chain: MarkovChain, objects: list[str], beam_width: int, max_length: int | None) -> list[str]:
    beams = [([START], 1.0, Counter(objects))]
    while True:
        steps = []
        for seq, _, left in beams:
            at_max = max_length is not None and len(seq) - 1 >= max_length
            steps.append((0, []) if at_max else naive_level(chain, seq[-1], left))
        valid = [k for k, _ in steps if k]
        if not valid:
            break
        best = min(valid)
        new = []
        for (seq, prob, left), (k, cand) in zip(beams, steps, strict=True):
            if k != best:
                continue
            for obj, p in cand:
                after = left.copy()
                after[obj] -= 1
                new.append(([*seq, obj], prob * p, after))
        new.sort(key=lambda b: -b[1])
        beams = new[:beam_width]
    return beams[0][0][1:]


def naive_plan(chain: MarkovChain, objects: list[str], beam_width: int = 5, max_length: int | None = 3) -> list[str]:
    left = list(objects)
    plan: list[str] = []
    while left:
        chunk = naive_beam(chain, left, beam_width, max_length)
        if not chunk:
            break
        for o in chunk:
            left.remove(o)
        plan.extend(chunk)
    return plan + left


def requests(n: int, seed: int = 0) -> list[list[str]]:
    rng = np.random.default_rng(seed)
    keys = list(CATALOGUE.keys)
    return [[keys[i] for i in rng.permutation(len(keys))] for _ in range(n)]


def batch_seconds(lines: list[str], tmp: Path) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one ``packseq plan --batch`` process over ``lines``."""
    path = tmp / f"batch-{len(lines)}.jsonl"
    path.write_text("".join(lines))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "packseq.cli.main", "plan", "--method", "beam-3", "--batch", str(path)],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=2000)
    args = parser.parse_args()
    model = load_model(None)
    planner = Planner(model, method="beam", beam_width=5, max_length=3)
    reqs = requests(args.plans)

    planner.plan(reqs[0])
    t0, c0 = time.perf_counter(), time.process_time()
    plans = [planner.plan(r).plan for r in reqs]
    ours, ours_cpu = (time.perf_counter() - t0) / len(reqs), (time.process_time() - c0) / len(reqs)

    few = reqs[: max(20, len(reqs) // 20)]
    t0, c0 = time.perf_counter(), time.process_time()
    baseline_plans = [naive_plan(model.chain, r) for r in few]
    naive, naive_cpu = (time.perf_counter() - t0) / len(few), (time.process_time() - c0) / len(few)
    same = sum(a == b for a, b in zip(plans, baseline_plans, strict=False))

    with tempfile.TemporaryDirectory() as tmp:
        lines = [json.dumps({"objects": r}) + "\n" for r in reqs]
        one, one_cpu = batch_seconds(lines[:1], Path(tmp))
        many, many_cpu = batch_seconds(lines, Path(tmp))
    per_batch = (many - one) / (len(lines) - 1)
    per_batch_cpu = (many_cpu - one_cpu) / (len(lines) - 1)

    load = os.getloadavg()[0]
    print(f"Beam-3 plan of 24 objects, shipped model ({len(reqs)} random orders of the 24 BoxED objects)")
    print(f"  machine: {os.cpu_count()} cores, load average {load:.1f} (wall-clock times include waiting for a core)")
    print(f"  in-process Planner.plan: {ours * 1e3:.3f} ms per plan wall, {ours_cpu * 1e3:.3f} ms CPU")
    print(
        f"  packseq plan --batch:    {per_batch * 1e3:.3f} ms per plan wall, {per_batch_cpu * 1e3:.3f} ms CPU "
        f"(process start-up {one:.2f} s excluded)  [target: < 1 ms]"
    )
    print(
        f"  baseline (no level tables, search the chain every step): {naive * 1e3:.2f} ms wall, "
        f"{naive_cpu * 1e3:.2f} ms CPU per plan on {len(few)} of them; packseq is x{naive_cpu / ours_cpu:.1f} "
        f"faster (CPU); identical plans: {same}/{len(few)}"
    )
    if same != len(few):
        sys.exit("plans differ from the baseline")


if __name__ == "__main__":
    main()
