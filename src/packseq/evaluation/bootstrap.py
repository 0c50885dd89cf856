"""Percentile cluster-bootstrap intervals over participant sessions, paired across methods.

The scenes of one participant session are correlated (the same person, the same habits), so resampling
scenes makes intervals too narrow (about 20% on BoxED). Each resample draws *sessions* with replacement and
a drawn session brings all its scenes: a resample is a weight per scene, the number of times its session was
drawn. Every method is resampled with the *same* weights (one seeded draw per evaluation), so the intervals
of two methods describe the same hypothetical re-collections of people. Scenes where a figure is undefined
(NaN) are left out of that figure's mean, in the point estimate and in every resample.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Interval", "bootstrap_indices", "cluster_weights", "summarise"]

DEFAULT_RESAMPLES = 2000


@dataclass(frozen=True, slots=True)
class Interval:
    """A mean with its 95% percentile-bootstrap interval (``None`` when no scene defines the figure)."""

    mean: float | None
    lo: float | None
    hi: float | None

    def to_json(self) -> dict[str, object]:
        """``{"mean": x, "ci95": [lo, hi]}``."""
        return {"mean": self.mean, "ci95": [self.lo, self.hi]}


def bootstrap_indices(n: int, *, resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> np.ndarray:
    """``(resamples, n)`` scene indices drawn with replacement, reproducible from ``seed``."""
    rng = np.random.default_rng([seed, 0xB007])
    return rng.integers(0, n, size=(resamples, n)) if n else np.zeros((resamples, 0), dtype=int)


def cluster_weights(groups: Sequence[Hashable], *, resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> np.ndarray:
    """``(resamples, n)`` weights: how often each item's group (participant session) is drawn per resample."""
    if not len(groups):
        return np.zeros((resamples, 0))
    _, codes = np.unique(np.asarray([str(g) for g in groups]), return_inverse=True)
    k = int(codes.max()) + 1
    rng = np.random.default_rng([seed, 0xC1057E])
    draws = rng.integers(0, k, size=(resamples, k)) + (np.arange(resamples) * k)[:, None]
    counts = np.bincount(draws.ravel(), minlength=resamples * k).reshape(resamples, k)
    return counts[:, codes].astype(float)


def summarise(values: np.ndarray, resample: np.ndarray) -> Interval:
    """Mean of the finite per-scene ``values`` and the 2.5/97.5 percentiles of the resampled means.

    ``resample`` is either weights from :func:`cluster_weights` (float, one row per resample) or integer
    indices from :func:`bootstrap_indices` (a plain bootstrap over the items).
    """
    values = np.asarray(values, dtype=float)
    finite = ~np.isnan(values)
    if not finite.any():
        return Interval(None, None, None)
    mean = float(values[finite].mean())
    if resample.dtype.kind == "f":
        weights = resample * finite
        counts = weights.sum(axis=1)
        sums = weights @ np.where(finite, values, 0.0)
    else:
        sample = values[resample]
        ok = ~np.isnan(sample)
        counts = ok.sum(axis=1)
        sums = np.where(ok, sample, 0.0).sum(axis=1)
    means = sums[counts > 0] / counts[counts > 0]
    lo, hi = np.percentile(means, [2.5, 97.5]) if means.size else (math.nan, math.nan)
    return Interval(_clean(mean), _clean(float(lo)), _clean(float(hi)))


def _clean(x: float) -> float | None:
    return None if not math.isfinite(x) else round(x, 6)
