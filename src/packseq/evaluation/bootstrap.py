"""Percentile bootstrap intervals over scenes, paired across methods.

Every method is resampled with the *same* scene indices (one seeded draw per evaluation), so the
intervals of two methods describe the same hypothetical re-collections of scenes. Scenes where a figure
is undefined (NaN) are left out of that figure's mean, in the point estimate and in every resample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Interval", "bootstrap_indices", "summarise"]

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


def summarise(values: np.ndarray, indices: np.ndarray) -> Interval:
    """Mean of the finite per-scene ``values`` and the 2.5/97.5 percentiles of the resampled means."""
    values = np.asarray(values, dtype=float)
    finite = ~np.isnan(values)
    if not finite.any():
        return Interval(None, None, None)
    mean = float(values[finite].mean())
    sample = values[indices]
    ok = ~np.isnan(sample)
    counts = ok.sum(axis=1)
    sums = np.where(ok, sample, 0.0).sum(axis=1)
    means = sums[counts > 0] / counts[counts > 0]
    lo, hi = np.percentile(means, [2.5, 97.5]) if means.size else (math.nan, math.nan)
    return Interval(_clean(mean), _clean(float(lo)), _clean(float(hi)))


def _clean(x: float) -> float | None:
    return None if not math.isfinite(x) else round(x, 6)
