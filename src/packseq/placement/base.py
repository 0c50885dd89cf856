"""What every placement method shares: the suggestion it returns and the per-type statistics it fits."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Self

import numpy as np

from packseq.data.faces import ObjectGeometry, fit_geometries, footprint, geometry, quaternion, raw_face, yaw_of
from packseq.data.heightmap import BoxState, Step, dataset_steps, place
from packseq.errors import NotFittedError
from packseq.placement.candidates import TOP_LIMIT_M, Candidates, Layout, candidates, layout, origin_of

__all__ = ["PlacementMethod", "Suggestion", "yaw_bin"]


YAWS = (0.0, math.pi / 2)
"""Yaws searched, relative to the box walls: people set most objects square to the walls."""


@dataclass(frozen=True, slots=True)
class Suggestion:
    """A pose for one object: mesh origin and rotation in the box frame, its face, and the fill height after it."""

    object: str
    position: np.ndarray
    rotation: np.ndarray
    centre: np.ndarray
    face: str
    raw_face: str
    yaw: float
    height: float
    """Highest point of the box's contents after this object is in (m)."""
    feasible: bool
    """Whether the search found a pose inside the walls within the height limit (else the lowest it found)."""

    def to_json(self) -> dict[str, Any]:
        return {
            "object": self.object,
            "position": [round(float(v), 5) for v in self.position],
            "quaternion": [round(v, 6) for v in quaternion(self.rotation)],
            "face": self.face,
            "height": round(self.height, 5),
            "feasible": self.feasible,
        }


def yaw_bin(rotation: np.ndarray) -> int:
    """0 when the object is nearer square to the width, 1 when turned a quarter."""
    y = yaw_of(rotation)
    return int(abs(y - math.pi / 2) < math.pi / 4)


class PlacementMethod:
    """Base class: ``fit(scenes) -> self`` learns the geometry and per-type face, yaw and position statistics."""

    name = "base"
    surface = "heights"
    """Which map of the box state the candidates rest on: ``heights`` (conservative: footprints grown, every
    window feasible as it stands) or ``core`` (footprints shrunk: close to the exact resting height, which
    :meth:`pick` then computes for the windows it considers)."""

    def __init__(self, *, face_alpha: float = 1.0) -> None:
        self.face_alpha = face_alpha

    # --- fitting --------------------------------------------------------------------------------------
    def fit(self, scenes: Sequence[Any], *, geometries: Mapping[str, ObjectGeometry] | None = None) -> Self:
        """Fit on BoxED scenes (``packseq.data.Scene``); ``geometries`` default to :func:`fit_geometries`."""
        self.geometries_ = dict(geometries) if geometries is not None else fit_geometries(scenes)
        steps = dataset_steps(scenes, self.geometries_)
        self._fit_stats(steps)
        self._fit_model(steps)
        return self

    def _fit_stats(self, steps: Sequence[Step]) -> None:
        faces: dict[str, Counter[str]] = {}
        yaws: dict[tuple[str, str], Counter[int]] = {}
        centres: dict[str, list[np.ndarray]] = {}
        for s in steps:
            g = self.geometries_[s.object]
            name = g.raw_face_name(raw_face(s.rotation))
            faces.setdefault(s.object, Counter())[name] += 1
            yaws.setdefault((s.object, name), Counter())[yaw_bin(s.rotation)] += 1
            centres.setdefault(s.object, []).append(place(g, s.position, s.rotation).centre)
        self.face_prior_ = {}
        for key, g in self.geometries_.items():
            counts = faces.get(key, Counter())
            total = sum(counts.values()) + self.face_alpha * len(g.faces)
            self.face_prior_[key] = {f: (counts[f] + self.face_alpha) / total for f in g.faces}
        self.yaw_prior_ = {
            f"{k}|{f}": [(c[0] + 1) / (sum(c.values()) + 2), (c[1] + 1) / (sum(c.values()) + 2)]
            for (k, f), c in yaws.items()
        }
        self.mean_centre_ = {k: np.mean(v, axis=0) for k, v in centres.items()}

    def _fit_model(self, steps: Sequence[Step]) -> None:
        """Subclasses fit their own state here."""

    def _check(self) -> None:
        if not hasattr(self, "geometries_"):
            raise NotFittedError(f"{type(self).__name__} is not fitted; call fit(scenes) first")

    # --- shared helpers -------------------------------------------------------------------------------
    def geometry_of(self, key: str) -> ObjectGeometry:
        self._check()
        if key not in self.geometries_:
            self.geometries_[key] = geometry(key)  # raises UnknownObjectError for a name with no size
        return self.geometries_[key]

    def faces_by_prior(self, key: str) -> list[str]:
        """The type's named faces, most common first (kept per type until ``face_prior_`` is replaced)."""
        memo = self.__dict__.get("_by_prior")
        if memo is not None and memo[0] is self.__dict__.get("face_prior_") and key in memo[1]:
            return list(memo[1][key])
        self._check()
        if memo is None or memo[0] is not self.face_prior_:
            memo = (self.face_prior_, {})
            self.__dict__["_by_prior"] = memo
        known: dict[str, tuple[str, ...]] = memo[1]
        found = known.get(key)
        if found is None:
            g = self.geometry_of(key)
            prior = self.face_prior_.get(key) or {f: 1.0 / len(g.faces) for f in g.faces}
            found = tuple(sorted(prior, key=lambda f: (-prior[f], g.faces.index(f))))
            known[key] = found
        return list(found)

    def yaw_order(self, key: str, face: str) -> list[float]:
        p = self.yaw_prior_.get(f"{key}|{face}", [0.5, 0.5])
        return [YAWS[0], YAWS[1]] if p[0] >= p[1] else [YAWS[1], YAWS[0]]

    def suggestion(
        self, key: str, state: BoxState, cands: Candidates, i: int, j: int, feasible: bool, bottom: float | None = None
    ) -> Suggestion:
        g = self.geometry_of(key)
        bottom = float(cands.surface[i, j]) if bottom is None else bottom
        centre = np.array([cands.cx[i], bottom + cands.height / 2, cands.cz[j]])
        top = bottom + cands.height
        position = origin_of(g, cands.rotation, centre)
        return Suggestion(
            key,
            position,
            cands.rotation,
            centre,
            g.raw_face_name(cands.raw),
            cands.raw,
            cands.yaw,
            max(top, float(state.heights.max())),
            feasible,
        )

    def candidates_for(
        self, key: str, face: str, yaw: float, state: BoxState, memo: dict | None = None
    ) -> Candidates | None:
        g = self.geometry_of(key)
        return candidates(g, g.canonical_raw(face), yaw, getattr(state, self.surface), self._windows(state))

    def _windows(self, state: BoxState) -> dict:
        """The window maxima of this method's map of ``state`` by footprint size, shared by every call on it
        (the ``memo`` of :func:`~packseq.placement.candidates.candidates`)."""
        found: dict = state.cached(f"windows:{self.surface}", lambda s: {})
        return found

    def rest_grid(self, key: str, state: BoxState, raw: str, yaw: float) -> tuple[Layout, np.ndarray] | None:
        """The exact lowest bottom of every window of one face and yaw under the feasibility rule
        (``resting_grid``; computed once per box state and footprint), or ``None`` when it does not fit."""
        keys = self.__dict__.get("_rest_keys")
        if keys is None or keys[0] is not self.geometries_:
            keys = self.__dict__["_rest_keys"] = (self.geometries_, {})
        memo: dict[tuple[str, str, float], tuple[Layout, float, float, str]] = keys[1]
        found = memo.get((key, raw, yaw))
        if found is None:
            g = self.geometry_of(key)
            lay = layout(g, raw, yaw)
            if lay is None:
                return None
            fx, fz, _ = footprint(g, raw, yaw)
            found = memo[(key, raw, yaw)] = (lay, fx, fz, f"rest:{fx:.6f}:{fz:.6f}:{lay.wx}:{lay.wz}")
        lay, fx, fz, name = found
        grid: np.ndarray = state.cached(name, lambda s: s.resting.grid(lay.cx, lay.cz, fx, fz))
        return lay, grid

    def fits(self, key: str, state: BoxState, face: str) -> bool:
        """Whether some window of the named ``face`` (either yaw) passes the feasibility rule exactly."""
        raw = self.geometry_of(key).canonical_raw(face)
        for yaw in YAWS:
            found = self.rest_grid(key, state, raw, yaw)
            if found is not None and float(found[1].min()) + found[0].height <= TOP_LIMIT_M:
                return True
        return False

    def pick(
        self,
        key: str,
        state: BoxState,
        found: Sequence[Candidates],
        keys: Sequence[np.ndarray],
        target: np.ndarray | None = None,
    ) -> Suggestion | None:
        """Among the windows of ``found`` whose exact resting pose passes the rule, the one with the lowest
        ``keys`` (one array per candidate set), or, given a ``target`` bounding-box centre, the one nearest it."""
        best: tuple[float, Candidates, int, int, float] | None = None
        for c, k in zip(found, keys, strict=True):
            rest = self.rest_grid(key, state, c.raw, c.yaw)
            if rest is None:
                continue
            bottom = rest[1]
            ok = bottom + c.height <= TOP_LIMIT_M
            if not ok.any():
                continue
            if target is not None:
                k = (
                    ((c.cx - target[0]) ** 2)[:, None]
                    + (bottom + c.height / 2 - target[1]) ** 2
                    + ((c.cz - target[2]) ** 2)[None, :]
                )
            masked = np.where(ok, k, np.inf)
            n = int(np.argmin(masked))
            if best is None or masked.flat[n] < best[0]:
                i, j = np.unravel_index(n, masked.shape)
                best = (float(masked.flat[n]), c, int(i), int(j), float(bottom[i, j]))
        if best is None:
            return None
        return self.suggestion(key, state, best[1], best[2], best[3], True, best[4])

    def search(self, key: str, state: BoxState) -> Suggestion:
        """The last resort when the preferred faces have no feasible pose: the lowest-standing window of every
        face and yaw, made exact (flagged infeasible when even that stands above the limit)."""
        g = self.geometry_of(key)
        lowest: tuple[float, str, float, int, int] | None = None
        for face in g.faces:
            raw = g.canonical_raw(face)
            for yaw in YAWS:
                found = self.rest_grid(key, state, raw, yaw)
                if found is None:
                    continue
                lay, bottom = found
                n = int(np.argmin(bottom))
                top = float(bottom.flat[n]) + lay.height
                if lowest is None or top < lowest[0]:
                    i, j = np.unravel_index(n, bottom.shape)
                    lowest = (top, raw, yaw, int(i), int(j))
        if lowest is None:
            raise ValueError(f"{key}: no face of its bounding box fits inside the box")
        c = candidates(g, lowest[1], lowest[2], state.core, state.cached("windows:core", lambda s: {}))
        assert c is not None
        return self.suggestion(key, state, c, lowest[3], lowest[4], lowest[0] <= TOP_LIMIT_M, lowest[0] - c.height)

    def suggest(self, key: str, state: BoxState) -> Suggestion:
        """Where ``key`` goes in the box ``state``."""
        raise NotImplementedError

    def _at(self, key: str, state: BoxState, target: np.ndarray) -> Suggestion:
        """The modal face and yaw with the window nearest ``target`` (x, z), resting on the map (no filter)."""
        for face in self.faces_by_prior(key):
            for yaw in self.yaw_order(key, face):
                c = self.candidates_for(key, face, yaw, state)
                if c is None:
                    continue
                i, j = int(np.argmin(np.abs(c.cx - target[0]))), int(np.argmin(np.abs(c.cz - target[1])))
                return self.suggestion(key, state, c, i, j, bool(c.feasible[i, j]))
        raise ValueError(f"{key}: no face of its bounding box fits inside the box")
