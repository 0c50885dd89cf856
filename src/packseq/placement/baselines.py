"""Three baselines: the box centre, the per-type mean position with the most common face, and lowest free spot."""

from __future__ import annotations

import numpy as np

from packseq.data.heightmap import BoxState
from packseq.placement.base import PlacementMethod, Suggestion

__all__ = ["CentreBaseline", "LowestSpotBaseline", "TypeMeanBaseline"]


class CentreBaseline(PlacementMethod):
    """The object's most common face, set down at the centre of the box on whatever is there."""

    name = "centre"

    def suggest(self, key: str, state: BoxState) -> Suggestion:
        return self._at(key, state, np.zeros(2))


class TypeMeanBaseline(PlacementMethod):
    """The mean position of the type's placements in training, with its most common face and yaw."""

    name = "type-mean"

    def suggest(self, key: str, state: BoxState) -> Suggestion:
        self._check()
        mean = self.mean_centre_.get(key)
        return self._at(key, state, np.zeros(2) if mean is None else mean[[0, 2]])


class LowestSpotBaseline(PlacementMethod):
    """Bottom-left fill: the feasible window resting lowest, ties to the smallest x then z (most common face first)."""

    name = "lowest-spot"

    def suggest(self, key: str, state: BoxState) -> Suggestion:
        self._check()
        fallback = None
        for face in self.faces_by_prior(key):
            for yaw in self.yaw_order(key, face):
                c = self.candidates_for(key, face, yaw, state)
                if c is None:
                    continue
                ok = c.feasible
                if ok.any():
                    surface = np.where(ok, c.surface, np.inf)
                    i, j = np.unravel_index(int(np.argmin(surface)), surface.shape)  # row-major: smallest x first
                    return self.suggestion(key, state, c, int(i), int(j), True)
                if fallback is None or c.top.min() < fallback[0].top.min():
                    i, j = np.unravel_index(int(np.argmin(c.top)), c.top.shape)
                    fallback = (c, int(i), int(j))
        if fallback is None:
            raise ValueError(f"{key}: no face of its bounding box fits inside the box")
        return self.suggestion(key, state, *fallback, False)
