"""Boschloo's exact test against the mid-p that replaces it on large tables, and how long `compare` takes.

    .venv/bin/python bench/boschloo.py [--tables 12] [--seed 1]

Two parts (issue 19):

1. Agreement, where both run. For group sizes up to the exact limit, draw ``--tables`` tables near the
   significance boundary (z between 1.3 and 3.2, where the choice of test decides anything) and print the
   largest |Δp| and how many reject-at-0.05 decisions differ, for Fisher's mid-p (what ``compare`` uses above
   the limit), the pooled z-test and Fisher's exact test, each against ``scipy.stats.boschloo_exact``.
2. Time. ``packseq.stats.compare`` (everything it reports) at n = 1,000 and 5,000 per group, beside the exact
   test at the largest equal groups it still runs on (the baseline), best of 3.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
from scipy.stats import boschloo_exact, fisher_exact
from statsmodels.stats.proportion import proportions_ztest

from packseq import stats

SIZES = [(16, 17), (50, 50), (100, 100), (150, 150), (60, 150), (16, 1000)]
_SM = {"two-sided": "two-sided", "greater": "larger"}


def near_boundary(n1: int, n2: int, count: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """Tables (k1, k2) whose pooled z lies between 1.3 and 3.2."""
    out: list[tuple[int, int]] = []
    while len(out) < count:
        p = rng.uniform(0.1, 0.8)
        k1 = int(rng.binomial(n1, p))
        se = math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
        k2 = round(n2 * (k1 / n1 - rng.uniform(1.3, 3.2) * se))
        if 0 <= k2 <= n2:
            out.append((k1, k2))
    return out


def agreement(count: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    print(f"{'n1':>5} {'n2':>5} {'alternative':<10} {'tables':>6} | max |Δp| vs exact (decisions at 0.05 that differ)")
    print(f"{'':>30} | {'mid-p':>14} {'z-test':>14} {'Fisher':>14}")
    for n1, n2 in SIZES:
        for alternative in ("two-sided", "greater"):
            rows = []
            for k1, k2 in near_boundary(n1, n2, count, rng):
                table = [[k1, k2], [n1 - k1, n2 - k2]]
                exact = float(boschloo_exact(table, alternative=alternative).pvalue)
                mid = stats.fisher_mid_p(k1, n1, k2, n2, alternative=alternative)
                z = float(proportions_ztest([k1, k2], [n1, n2], alternative=_SM[alternative])[1])
                fisher = float(fisher_exact(table, alternative=alternative).pvalue)
                rows.append((exact, mid, z, fisher))
            values = np.array(rows)
            cells = []
            for column in (1, 2, 3):
                delta = np.max(np.abs(values[:, column] - values[:, 0]))
                flips = int(np.sum((values[:, column] < 0.05) != (values[:, 0] < 0.05)))
                cells.append(f"{delta:>8.4f} ({flips:>2})")
            print(f"{n1:>5} {n2:>5} {alternative:<10} {len(rows):>6} | {' '.join(f'{c:>14}' for c in cells)}")


def best_of(runs: int, fn: Callable[[], object]) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def timing() -> None:
    side = math.isqrt(stats.BOSCHLOO_EXACT_TABLES) - 1
    stats.compare(1, 10, 2, 10)  # imports
    baseline = best_of(3, lambda: stats.compare(side // 3, side, side // 2, side))
    print(f"\ncompare() at n = {side} per group (exact Boschloo, the baseline): {baseline:.3f} s")
    for n in (1_000, 5_000):
        for k1, k2 in ((1, 2), (n // 2, n // 2 + n // 50)):
            seconds = best_of(3, lambda k1=k1, k2=k2, n=n: stats.compare(k1, n, k2, n))
            method = stats.compare(k1, n, k2, n).boschloo_method
            print(f"compare({k1}/{n}, {k2}/{n}) [{method}]: {seconds:.3f} s ({seconds / baseline:.2f}x the baseline)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tables", type=int, default=12, help="tables per size and alternative")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    agreement(args.tables, args.seed)
    timing()


if __name__ == "__main__":
    main()
