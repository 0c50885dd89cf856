"""The dataset statistics of thesis §4.2.1, computed on whatever dataset is given.

Definitions (the thesis leaves some implicit; these are the ones used here):

- ``placements``: objects packed, i.e. cleaned placements (a re-placed object counts once);
  ``replacements``: the extra placement events (``events - placements``).
- ``duration_s`` of a scene: first sample of any of its object trajectories to the last sample of any;
  ``sd`` is the sample standard deviation (``ddof=1``).
- ``gamma``: maximum-likelihood fit with location fixed at 0 (``scipy.stats.gamma.fit(d, floc=0)``).
- ``seconds_per_object``: least-squares slope of duration on the number of objects packed.
Scenes with no placement have no duration and are left out of the duration figures.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from packseq.catalogue import CATALOGUE
from packseq.data.dataset import Dataset

__all__ = ["dataset_stats", "gamma_fit", "seconds_per_object"]


def dataset_stats(ds: Dataset) -> dict[str, Any]:
    """The §4.2.1 figures as a JSON-ready dict (reads every object trajectory not read yet)."""
    scenes = list(ds)
    counts = np.array([len(s.placements) for s in scenes], dtype=float)
    timed = [s for s in scenes if s.placements]
    durations = np.array([s.duration_s for s in timed], dtype=float)
    objects_timed = np.array([len(s.placements) for s in timed], dtype=float)
    per_object = Counter(p.object for s in scenes for p in s.placements)
    order = {k: i for i, k in enumerate(CATALOGUE.keys)}
    return {
        "scenes": len(scenes),
        "participants": len({s.participant for s in scenes}),
        "placements": int(counts.sum()),
        "replacements": sum(len(s.events) - len(s.placements) for s in scenes),
        "left_on_table": sum(len(s.left_on_table) for s in scenes),
        "objects": len(per_object),
        "objects_per_scene": {
            "mean": _round(counts.mean()) if len(counts) else None,
            "min": int(counts.min()) if len(counts) else None,
            "max": int(counts.max()) if len(counts) else None,
        },
        "duration_s": {
            "mean": _round(durations.mean()) if len(durations) else None,
            "sd": _round(durations.std(ddof=1)) if len(durations) > 1 else None,
        },
        "gamma": gamma_fit(durations),
        "seconds_per_object": seconds_per_object(objects_timed, durations),
        "per_object": {k: per_object[k] for k in sorted(per_object, key=lambda k: order.get(k, len(order)))},
        "skipped": [{"scene": s.scene, "reason": s.reason} for s in ds.skipped],
    }


def gamma_fit(durations: np.ndarray) -> dict[str, float] | None:
    """Maximum-likelihood gamma ``{shape, scale}`` with location 0, or ``None`` with too little data."""
    positive = durations[durations > 0]
    if len(positive) < 2 or np.ptp(positive) == 0:
        return None
    from scipy import stats

    shape, _, scale = stats.gamma.fit(positive, floc=0)
    return {"shape": _round(shape), "scale": _round(scale)}


def seconds_per_object(objects: np.ndarray, durations: np.ndarray) -> float | None:
    """Least-squares slope of duration (s) on objects packed, or ``None`` when it is undefined."""
    if len(objects) < 2 or np.ptp(objects) == 0:
        return None
    slope, _ = np.polyfit(objects, durations, 1)
    return _round(slope)


def _round(x: float) -> float:
    return round(float(x), 4)
