"""Compare two models: their chains' transitions, and whether they plan the same object sets alike.

What ``packseq model diff A B`` prints, so a user can check a reproduction (``train --preset thesis``
against the imported thesis model) transition by transition and plan by plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from packseq.model import Model
from packseq.planning.options import PlanOptions
from packseq.planning.planner import Planner

__all__ = ["ModelDiff", "diff_models"]


@dataclass(frozen=True)
class ModelDiff:
    """Transitions in both / only in A / only in B, agreement of the common ones, and of the plans."""

    both: int
    only_a: list[tuple[str, str, float]]
    only_b: list[tuple[str, str, float]]
    correlation: float | None
    """Pearson correlation of the common transitions' probabilities (None below two, or with no variance)."""
    max_abs_dp: float | None
    method: str
    object_sets: int
    identical_plans: int

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape of ``packseq model diff --json``."""
        return {
            "transitions": {
                "both": self.both,
                "only_a": len(self.only_a),
                "only_b": len(self.only_b),
                "correlation": self.correlation,
                "max_abs_dp": self.max_abs_dp,
            },
            "only_a": [list(t) for t in self.only_a],
            "only_b": [list(t) for t in self.only_b],
            "plans": {"method": self.method, "object_sets": self.object_sets, "identical": self.identical_plans},
        }


def _pearson(x: Sequence[float], y: Sequence[float]) -> float | None:
    n = len(x)
    if n < 2:
        return None
    mx, my = sum(x) / n, sum(y) / n
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y, strict=True))
    sxx = sum((a - mx) ** 2 for a in x)
    syy = sum((b - my) ** 2 for b in y)
    return None if sxx == 0 or syy == 0 else sxy / math.sqrt(sxx * syy)


def diff_models(
    a: Model, b: Model, object_sets: Sequence[Sequence[str]] = (), *, options: PlanOptions | None = None
) -> ModelDiff:
    """Compare ``a`` and ``b``; plan each object set with both under ``options`` (default: Beam-3)."""
    options = options or PlanOptions(method="beam-3")
    pa = {(s, t): p for s, t, p, *_ in a.chain.transitions()}
    pb = {(s, t): p for s, t, p, *_ in b.chain.transitions()}
    common = sorted(pa.keys() & pb.keys())
    xs, ys = [pa[k] for k in common], [pb[k] for k in common]
    planner_a, planner_b = Planner(a, options), Planner(b, options)
    identical = sum(planner_a.plan(objs).plan == planner_b.plan(objs).plan for objs in object_sets)
    return ModelDiff(
        both=len(common),
        only_a=sorted((s, t, p) for (s, t), p in pa.items() if (s, t) not in pb),
        only_b=sorted((s, t, p) for (s, t), p in pb.items() if (s, t) not in pa),
        correlation=_pearson(xs, ys),
        max_abs_dp=max((abs(x - y) for x, y in zip(xs, ys, strict=True)), default=None),
        method=planner_a.method,
        object_sets=len(object_sets),
        identical_plans=identical,
    )
