"""Leave-one-object-out: how well does a method place an object it never saw in training?

For each object ``o`` in turn and each participant-grouped fold, every copy of ``o`` is removed from the
training orders (the rest of each order is kept, in its order) and the methods are fitted on what is
left. Each test scene of the fold that contains ``o`` is then ordered in full, ``o`` included, and scored
by the absolute error of ``o``'s normalised position (``position / (n - 1)``, copies averaged) against the
person's, and by Kendall's tau of the whole order. Scenes of one object are skipped (no position).

As a reference, the same records are also scored with nothing left out (ordinary grouped CV), so the
cost of never having seen an object reads as ``position_mae - seen_position_mae``.

A pair ``(object, scene)`` is one record. "Overall" pools all records of a method; its interval is a
bootstrap over *scenes* (a resampled scene brings all its records), since the records of one scene are
not independent.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.errors import ModelError, PackseqError
from packseq.evaluation.bootstrap import DEFAULT_RESAMPLES, Interval, cluster_weights
from packseq.evaluation.methods import FitContext, fit_method
from packseq.evaluation.runner import method_rng
from packseq.evaluation.splits import Fold
from packseq.evaluation.table import UNSEEN_METRICS

__all__ = ["UnseenEvaluation", "evaluate_unseen", "without"]

Progress = Callable[[str, int], None]
"""``progress(description, advance)``; the total is ``(objects + 1) * folds * methods``."""


def without(order: Sequence[str], obj: str) -> tuple[str, ...]:
    """``order`` with every copy of ``obj`` removed."""
    return tuple(o for o in order if o != obj)


@dataclass
class UnseenEvaluation:
    """Records per method and their summaries."""

    methods: list[str]
    folds: int
    scenes: int
    objects: list[str]
    records: dict[str, list[tuple[str, str, float, float]]]
    """``records[method]`` = ``(object, scene name, position error, tau)``."""
    seen: dict[str, list[tuple[str, str, float, float]]] = field(default_factory=dict)
    """The same records when the object is *not* left out (ordinary grouped CV): the reference."""
    notes: dict[str, str] = field(default_factory=dict)
    """Per method: how it coped with the unseen object when its own interface could not."""
    seconds: float = 0.0
    seed: int = 0
    method_seconds: dict[str, float] = field(default_factory=dict)
    """Time spent fitting and scoring each method, over all objects and folds."""
    groups: dict[str, Any] = field(default_factory=dict)
    """Participant session of each scene: the unit the intervals resample."""

    def per_object(self) -> dict[str, dict[str, Any]]:
        """``{object: {"scenes": n, "methods": {name: {metric: Interval}}}}``."""
        out: dict[str, dict[str, Any]] = {}
        for obj in self.objects:
            entry: dict[str, Any] = {"scenes": 0, "methods": {}}
            for name in self.methods:
                rows = [r for r in self.records[name] if r[0] == obj]
                entry["scenes"] = max(entry["scenes"], len(rows))
                entry["methods"][name] = {
                    metric: _summary([r[2:][k] for r in rows], [r[1] for r in rows], self.seed, self.groups)
                    for k, metric in enumerate(UNSEEN_METRICS)
                }
            out[obj] = entry
        return out

    def overall(self) -> dict[str, dict[str, Interval]]:
        """``{method: {metric: Interval}}`` over all records, bootstrapped over scenes.

        ``seen_position_mae`` is the reference: the same (object, scene) records, the object kept in training.
        """
        out: dict[str, dict[str, Interval]] = {}
        for name in self.methods:
            rows = self.records[name]
            figures = {
                metric: _summary([r[2:][k] for r in rows], [r[1] for r in rows], self.seed, self.groups)
                for k, metric in enumerate(UNSEEN_METRICS)
            }
            if name in self.seen:
                ref = self.seen[name]
                figures["seen_position_mae"] = _summary(
                    [r[2] for r in ref], [r[1] for r in ref], self.seed, self.groups
                )
            out[name] = figures
        return out

    def to_json(self) -> dict[str, Any]:
        """``{"overall": {NAME: {"position_mae", "kendall_tau"}}, "objects": {...}, "folds", "scenes", "records"}``."""
        per_object = self.per_object()
        return {
            "overall": {
                name: {metric: iv.to_json() for metric, iv in figures.items()}
                for name, figures in self.overall().items()
            },
            "objects": {
                obj: {
                    "scenes": entry["scenes"],
                    "methods": {
                        name: {metric: iv.to_json() for metric, iv in figures.items()}
                        for name, figures in entry["methods"].items()
                    },
                }
                for obj, entry in per_object.items()
            },
            "notes": self.notes,
            "folds": self.folds,
            "scenes": self.scenes,
            "records": len(self.records[self.methods[0]]) if self.methods else 0,
        }


def _summary(values: list[float], scenes: list[str], seed: int, groups: dict[str, Any] | None = None) -> Interval:
    """Pooled mean of ``values`` and a 95% bootstrap interval over the participant sessions they come from
    (``groups[scene]``; each scene is its own cluster when it is not listed)."""
    vals = np.asarray(values, dtype=float)
    keep = ~np.isnan(vals)
    vals = vals[keep]
    names = [s for s, k in zip(scenes, keep.tolist(), strict=True) if k]
    if not len(vals):
        return Interval(None, None, None)
    unique = sorted(set(names))
    where = {s: i for i, s in enumerate(unique)}
    cluster = np.array([where[s] for s in names])
    sums = np.bincount(cluster, weights=vals, minlength=len(unique))
    counts = np.bincount(cluster, minlength=len(unique)).astype(float)
    groups = groups or {}
    weights = cluster_weights([groups.get(s, s) for s in unique], resamples=DEFAULT_RESAMPLES, seed=seed)
    means = (weights @ sums) / (weights @ counts)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return Interval(round(float(vals.mean()), 6), round(float(lo), 6), round(float(hi), 6))


def evaluate_unseen(
    folds: Sequence[Fold],
    methods: Sequence[str],
    *,
    seed: int = 0,
    chain_options: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> UnseenEvaluation:
    """Leave each object out of training in turn and score the test scenes that contain it."""
    started = time.perf_counter()
    objects = sorted({o for fold in folds for s in fold.test for o in s.order})
    records: dict[str, list[tuple[str, str, float, float]]] = {m: [] for m in methods}
    notes: dict[str, str] = {}
    spent: dict[str, float] = {}
    seen: dict[str, list[tuple[str, str, float, float]]] = {m: [] for m in methods}
    for fold in folds:  # the reference: every object kept in training
        ctx = FitContext(fold.train_orders, seed=seed, chain_options=dict(chain_options or {}))
        for name in methods:
            tick = time.perf_counter()
            fitted = fit_method(name, ctx)
            for scene in fold.test:
                if len(scene.order) < 2:
                    continue
                rng = method_rng(seed, f"{scene.name}/seen", name)
                for obj, error in fitted.position_errors(scene.order, rng).items():
                    seen[name].append((obj, scene.name, error, math.nan))
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - tick
            if progress is not None:
                progress(f"reference: fold {fold.index + 1}/{len(folds)} {name}", 1)
    for obj in objects:
        for fold in folds:
            test = [s for s in fold.test if obj in s.order and len(s.order) >= 2]
            if not test:
                if progress is not None:
                    progress(f"{obj}: fold {fold.index + 1}", len(methods))
                continue
            train = [t for t in (without(s.order, obj) for s in fold.train) if t]
            ctx = FitContext(train, seed=seed, chain_options=dict(chain_options or {}))
            for name in methods:
                tick = time.perf_counter()
                fitted = fit_method(name, ctx)
                for scene in test:
                    rng = method_rng(seed, f"{scene.name}/{obj}", name)
                    try:
                        error, tau, note = fitted.score_unseen(scene.order, obj, rng)
                    except PackseqError as exc:
                        raise ModelError(f"--unseen {obj!r}, method {name!r}, scene {scene.name}: {exc}") from exc
                    if note:
                        notes[name] = note
                    records[name].append((obj, scene.name, error, tau))
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - tick
                if progress is not None:
                    progress(f"{obj}: fold {fold.index + 1}/{len(folds)} {name}", 1)
    groups = {s.name: s.group for fold in folds for s in fold.test}
    seconds = time.perf_counter() - started
    return UnseenEvaluation(
        list(methods), len(folds), len(groups), objects, records, seen, notes, seconds, seed, spent, groups
    )
