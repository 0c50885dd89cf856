"""Run the evaluation: fit every method per fold, score every test scene, bootstrap the means.

Every test scene is scored exactly once (by models that never saw its participant), so the per-scene
figures of all folds are pooled and each scene weighs the same in a mean. Randomness (the random
baseline's draws, a family's sampling decoder) comes from a generator seeded by ``(seed, scene, method)``,
so a method's figures do not change when other methods are added to the run.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.errors import InputError, ModelError, PackseqError
from packseq.evaluation.bootstrap import Interval, cluster_weights, summarise
from packseq.evaluation.methods import FitContext, fit_method
from packseq.evaluation.splits import EvalScene, Fold
from packseq.evaluation.table import METRICS

__all__ = ["Evaluation", "evaluate", "method_rng"]

Progress = Callable[[str, int], None]
"""``progress(description, advance)``; the total is ``len(folds) * len(methods)``."""


def method_rng(seed: int, scene: str, method: str) -> np.random.Generator:
    """The generator a method uses on a scene: independent of which other methods run."""
    return np.random.default_rng([seed, zlib.crc32(scene.encode()), zlib.crc32(method.encode())])


@dataclass
class Evaluation:
    """Per-scene figures and their bootstrap summaries."""

    methods: list[str]
    folds: int
    scenes: list[EvalScene]
    values: dict[str, dict[str, np.ndarray]]
    """``values[method][metric][i]`` is the figure of ``scenes[i]`` (NaN where undefined)."""
    summary: dict[str, dict[str, Interval | None]] = field(default_factory=dict)
    seconds: float = 0.0
    seed: int = 0
    method_seconds: dict[str, float] = field(default_factory=dict)
    """Time spent fitting and scoring each method, over all folds."""

    def difference(self, a: str, b: str, metric: str = "kendall_tau") -> Interval:
        """Mean of ``a - b`` over the scenes both define, with a paired 95% session-bootstrap interval.

        This is how to say that one method beats another: an interval of the difference that excludes 0,
        not two separate intervals that happen not to overlap.
        """
        for name in (a, b):
            if name not in self.values:
                raise InputError(f"method {name!r} is not in this evaluation ({', '.join(self.methods)})")
        if metric not in self.values[a]:
            raise InputError(f"unknown metric {metric!r}; expected one of {', '.join(self.values[a])}")
        diff = self.values[a][metric] - self.values[b][metric]
        return summarise(diff, cluster_weights([s.group for s in self.scenes], seed=self.seed))

    def to_json(self) -> dict[str, Any]:
        """``{"methods": {NAME: {metric: {"mean", "ci95"} | null}}, "folds": n, "scenes": n}``."""
        return {
            "methods": {
                name: {metric: (iv.to_json() if iv is not None else None) for metric, iv in figures.items()}
                for name, figures in self.summary.items()
            },
            "folds": self.folds,
            "scenes": len(self.scenes),
        }


def evaluate(
    folds: Sequence[Fold],
    methods: Sequence[str],
    *,
    seed: int = 0,
    chain_options: dict[str, Any] | None = None,
    progress: Progress | None = None,
    model: Any = None,
) -> Evaluation:
    """Fit each of ``methods`` on each fold's training orders and score the fold's test scenes.

    With a fixed ``model`` nothing is fitted: every fold's test scenes are scored by that model (a fold's
    training orders are then unused; a model trained on the test people gives optimistic figures).
    """
    started = time.perf_counter()
    scenes = [s for fold in folds for s in fold.test]
    values = {m: {k: np.full(len(scenes), np.nan) for k in METRICS} for m in methods}
    probabilistic: dict[str, bool] = {}
    spent: dict[str, float] = {}
    offset = 0
    for fold in folds:
        ctx = FitContext(fold.train_orders, seed=seed, chain_options=dict(chain_options or {}), model=model)
        for name in methods:
            tick = time.perf_counter()
            fitted = fit_method(name, ctx)
            probabilistic[name] = fitted.probabilistic
            for i, scene in enumerate(fold.test):
                try:
                    figures = fitted.score(scene.order, method_rng(seed, scene.name, name))
                except PackseqError as exc:
                    raise ModelError(f"method {name!r} on scene {scene.name}: {exc}") from exc
                for metric, value in figures.items():
                    values[name][metric][offset + i] = value
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - tick
            if progress is not None:
                progress(f"fold {fold.index + 1}/{len(folds)}: {name}", 1)
        offset += len(fold.test)
    indices = cluster_weights([s.group for s in scenes], seed=seed)
    summary = {
        name: {
            metric: (summarise(values[name][metric], indices) if metric != "nll" or probabilistic[name] else None)
            for metric in METRICS
        }
        for name in methods
    }
    seconds = time.perf_counter() - started
    return Evaluation(list(methods), len(folds), scenes, values, summary, seconds, seed, spent)
