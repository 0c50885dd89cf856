"""Fit and decode times of the order-model families on BoxED-sized data.

    .venv/bin/python bench/models.py [--dataset ../shared/boxed/Dataset] [--repeats 300]

Targets (issue 8): a family's fit well under a second, so that ``packseq evaluate`` (5 folds x every
family) and ``--unseen`` (24 objects x 5 folds) stay quick; ``order`` of 24 objects under 5 ms at the 99th
percentile, for the service. The baseline, measured in the same run, is the ``position`` family (sorting
by mean position: the cheapest thing that uses the data). Without the dataset, synthetic orders of the
24 catalogue objects with the same lengths are used (timings depend on sizes, not on the contents).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from packseq import models
from packseq.catalogue import CATALOGUE

FAMILIES = ("position", "vmm", "plackett-luce", "attributes")


def orders(dataset: Path | None) -> list[tuple[str, ...]]:
    """BoxED's cleaned orders, or synthetic ones of the same shape."""
    if dataset is not None and dataset.is_dir():
        from packseq.data import Dataset

        return [s.order for s in Dataset.open(dataset)]
    rng = np.random.default_rng(0)
    keys = list(CATALOGUE.keys)
    return [tuple(rng.choice(keys, size=int(rng.integers(6, 26)))) for _ in range(207)]


def percentile_ms(samples: list[float], q: float) -> float:
    return float(np.percentile(samples, q)) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=Path(__file__).resolve().parents[1] / "../shared/boxed/Dataset")
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    data = orders(args.dataset)
    objects = list(CATALOGUE.keys)  # 24 distinct objects, the largest BoxED scene has 25 items
    rng = np.random.default_rng(1)
    rows = []
    for kind in FAMILIES:
        cls = models.get(kind)
        fits = []
        for _ in range(5):
            t = time.perf_counter()
            model = cls.fit(data)
            fits.append(time.perf_counter() - t)
        times = []
        for _ in range(args.repeats):
            objs = list(rng.permutation(objects))
            t = time.perf_counter()
            model.order(objs)
            times.append(time.perf_counter() - t)
        dist = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            model.next_distribution(objects[:4], objects[4:])
            dist.append(time.perf_counter() - t)
        rows.append((kind, float(np.median(fits)), percentile_ms(times, 50), percentile_ms(times, 99), dist))
    base_fit, base_order = rows[0][1], rows[0][2]
    print(f"{len(data)} training orders; order() of {len(objects)} objects, {args.repeats} repeats")
    print(
        f"{'family':15s} {'fit (s)':>8s} {'x base':>7s} {'order p50 (ms)':>15s} {'p99 (ms)':>9s} {'x base':>7s}"
        f" {'next_dist p50 (us)':>19s}"
    )
    for kind, fit, p50, p99, dist in rows:
        print(
            f"{kind:15s} {fit:8.3f} {fit / base_fit:7.1f} {p50:15.2f} {p99:9.2f} {p50 / base_order:7.1f}"
            f" {np.median(dist) * 1e6:19.0f}"
        )
    worst = max(r[3] for r in rows[1:])
    print(f"target: order p99 < 5 ms for 24 objects -> worst family {worst:.2f} ms: {'met' if worst < 5 else 'MISSED'}")


if __name__ == "__main__":
    main()
