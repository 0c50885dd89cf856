"""Fit and decode times of the order-model families, and the choice families' decoder against its old version.

    .venv/bin/python bench/models.py [--dataset ../shared/boxed/Dataset] [--repeats 300] [--skip-fit]

Targets: a family's fit well under a second (issue 8), so that ``packseq evaluate`` (5 folds x every family)
and ``--unseen`` stay quick; a 24-object ``Planner(method="attributes").plan`` at most 0.6 ms at the median
(``attributes`` is the default method of ``packseq plan`` and of the service, whose budget is p99 < 5 ms per
request including HTTP). Two baselines, measured in the same run: for fitting, the ``position`` family (sorting
by mean position: the cheapest thing that uses the data); for decoding, the choice families' previous decoder
(`bench/_reference_decoder.py`, as it was: every step rebuilds every beam's scores from the parameters and
concatenates the paths), run on the same requests alternately with the current one, and checked to give the same orders.
Without the dataset, synthetic orders of the 24 catalogue objects with the same lengths are used for the fits
(timings depend on sizes, not on the contents); the decoding part always uses the shipped default model.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from types import MethodType

import numpy as np

from _reference_decoder import ref_next_distribution as old_next_distribution  # a sibling: this script's folder
from _reference_decoder import ref_order
from packseq import models
from packseq.catalogue import CATALOGUE
from packseq.modelfile import load_model
from packseq.planning.planner import Planner

FAMILIES = ("position", "vmm", "plackett-luce", "attributes")
CHOICE = ("attributes", "plackett-luce", "vmm")


# --- the previous decoder of the choice families (baseline): kept once, in bench/_reference_decoder.py -----


def old_order(self, objects, *, history=(), rng=None):
    """``ChoiceModel.order`` before the speed-up (bound to a model instance as its ``order``)."""
    return ref_order(self, objects, history)


# --- measurement -----------------------------------------------------------------------------------------


def orders(dataset: Path | None) -> list[tuple[str, ...]]:
    """BoxED's cleaned orders, or synthetic ones of the same shape."""
    if dataset is not None and dataset.is_dir():
        from packseq.data import Dataset

        return [s.order for s in Dataset.open(dataset)]
    rng = np.random.default_rng(0)
    keys = list(CATALOGUE.keys)
    return [tuple(rng.choice(keys, size=int(rng.integers(6, 26)))) for _ in range(207)]


def ms(samples: list[float], q: float) -> float:
    return float(np.percentile(samples, q)) * 1000


def fit_table(data: list[tuple[str, ...]], repeats: int) -> None:
    """Fit times, and ``order`` / ``next_distribution`` of the freshly fitted models (baseline: position)."""
    objects = list(CATALOGUE.keys)  # 24 distinct objects, the largest BoxED scene has 25 items
    rng = np.random.default_rng(1)
    rows = []
    for kind in FAMILIES:
        cls = models.get(kind)
        fits = []
        for _ in range(5):
            t = time.perf_counter()
            model = cls().fit(data)
            fits.append(time.perf_counter() - t)
        times, dist = [], []
        for _ in range(repeats):
            objs = list(rng.permutation(objects))
            t = time.perf_counter()
            model.order(objs)
            times.append(time.perf_counter() - t)
            t = time.perf_counter()
            model.next_distribution(objects[:4], objects[4:])
            dist.append(time.perf_counter() - t)
        rows.append((kind, float(np.median(fits)), ms(times, 50), ms(times, 99), dist))
    base_fit, base_order = rows[0][1], rows[0][2]
    print(f"{len(data)} training orders; order() of {len(objects)} objects, {repeats} repeats")
    print(
        f"{'family':15s} {'fit (s)':>8s} {'x base':>7s} {'order p50 (ms)':>15s} {'p99 (ms)':>9s} {'x base':>7s}"
        f" {'next_dist p50 (us)':>19s}"
    )
    for kind, fit, p50, p99, dist in rows:
        print(
            f"{kind:15s} {fit:8.3f} {fit / base_fit:7.1f} {p50:15.2f} {p99:9.2f} {p50 / base_order:7.1f}"
            f" {np.median(dist) * 1e6:19.0f}"
        )
    print()


def requests(rng: np.random.Generator, n: int, kind: str) -> list[list[str]]:
    """``kind`` "24": permutations of the 24 catalogue objects; "mixed": 1-30 objects of a random subset."""
    keys = list(CATALOGUE.keys)
    if kind == "24":
        return [list(rng.permutation(keys)) for _ in range(n)]
    out = []
    for _ in range(n):
        pool = rng.choice(keys, size=int(rng.integers(1, 25)), replace=False)
        out.append(rng.choice(pool, size=int(rng.integers(1, 31))).tolist())
    return out


def time_plans(planner: Planner, family: models.base.OrderModel, batch: list[list[str]], *, cold: bool):
    """Per-request seconds of ``planner.plan``, current decoder and old decoder alternately; and the plans."""
    new, old, plans = [], [], []
    legacy = MethodType(old_order, family)
    for objects in batch:
        if cold:
            family.__dict__.pop("_cached_tables", None)
        t = time.perf_counter()
        got = planner.plan(objects).plan
        new.append(time.perf_counter() - t)
        family.order = legacy  # an instance attribute shadows the class's decoder
        try:
            t = time.perf_counter()
            want = planner.plan(objects).plan
            old.append(time.perf_counter() - t)
        finally:
            del family.order
        plans.append(got == want)
    return new, old, all(plans)


def decode_table(repeats: int) -> float:
    """``Planner.plan`` with each choice family of the shipped model, current vs old decoder.

    Returns the p50 (ms) of 24-object ``attributes`` plans. ``min`` is the fastest request: what an idle
    machine gives (the percentiles move with whatever else runs; the ratio much less).
    """
    model = load_model(None)
    rng = np.random.default_rng(2)
    print(f"Planner(load_model(None), method=...).plan, {repeats} requests each, current vs old decoder (ms)")
    print(
        f"{'family':14s} {'requests':21s} {'min':>6s} {'p50':>6s} {'p99':>6s} {'old min':>8s} {'old p50':>8s}"
        f" {'old p99':>8s} {'x faster (p50)':>15s}  same plans"
    )
    target = 0.0
    for kind in CHOICE:
        planner = Planner(model, method=kind)
        family = model.families[kind]
        for label, batch_kind, cold in (
            ("24 objects", "24", False),
            ("1-30 mixed", "mixed", False),
            ("1-30 mixed, no cache", "mixed", True),
        ):
            batch = requests(rng, repeats, batch_kind)
            for objects in batch[:20]:  # warm up both decoders (and the cache when it is used)
                planner.plan(objects)
            new, old, same = time_plans(planner, family, batch, cold=cold)
            p50, o50 = ms(new, 50), ms(old, 50)
            if kind == "attributes" and batch_kind == "24":
                target = p50
            print(
                f"{kind:14s} {label:21s} {ms(new, 0):6.3f} {p50:6.3f} {ms(new, 99):6.3f} {ms(old, 0):8.3f}"
                f" {o50:8.3f} {ms(old, 99):8.3f} {o50 / p50:15.1f}  {'yes' if same else 'NO'}"
            )
    print()
    print("next_distribution(history, remaining) of the shipped model, 1-30 mixed remaining, 0-3 placed before")
    print(f"{'family':14s} {'p50 (us)':>9s} {'old p50':>8s} {'x faster':>9s}  same values (1e-12)")
    keys = list(CATALOGUE.keys)
    for kind in CHOICE:
        family = model.families[kind]
        new, old, same = [], [], True
        for objects in requests(rng, repeats, "mixed"):
            history = rng.choice(keys, size=int(rng.integers(0, 4))).tolist()
            t = time.perf_counter()
            got = family.next_distribution(history, objects)
            new.append(time.perf_counter() - t)
            t = time.perf_counter()
            want = old_next_distribution(family, history, objects)
            old.append(time.perf_counter() - t)
            same &= list(got) == list(want) and np.allclose(list(got.values()), list(want.values()), atol=1e-12)
        p50, o50 = ms(new, 50) * 1000, ms(old, 50) * 1000
        print(f"{kind:14s} {p50:9.0f} {o50:8.0f} {o50 / p50:9.1f}  {'yes' if same else 'NO'}")
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=Path(__file__).resolve().parents[1] / "../shared/boxed/Dataset")
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--skip-fit", action="store_true", help="only the decoder comparison")
    args = parser.parse_args()
    if not args.skip_fit:
        fit_table(orders(args.dataset), args.repeats)
    p50 = decode_table(args.repeats)
    verdict = "met" if p50 <= 0.6 else "MISSED"
    print(f"target: attributes plan of 24 objects p50 <= 0.6 ms -> {p50:.3f} ms: {verdict}")


if __name__ == "__main__":
    main()
