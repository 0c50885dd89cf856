"""The learned placement model: a conditional logit over every pose the box allows, fitted to people's choices.

For an object and a box state, every (face, yaw, footprint window) of the height map is a candidate with twelve
features: the type's face and yaw frequencies (log), the density of the type's human placements at the window
(a Gaussian kernel density in box coordinates, mixed with 5% uniform), the height it rests at, the empty space
under it, how snugly placed objects (or walls) surround it, its distance to the nearest wall and to the
farther of the two nearest walls (0 in a corner), how far it would stand above the rim, and its distance to
the last and the nearest placed object. The weights maximise
the likelihood of the candidates people chose (the window nearest the person's bounding-box centre, their face
and nearer yaw) on the training folds. A suggestion is
the candidate of the most probable fitting face with the least expected distance to a person's pose under the
model (``decision="median"``; see :data:`DECISIONS`) among those that pass the feasibility filter (inside the
walls by construction, resting on the height map so it cannot overlap what is under it, top within the box height plus
:data:`~packseq.placement.candidates.HEIGHT_MARGIN_M`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.faces import FACE_NAMES, ObjectGeometry, raw_face
from packseq.data.heightmap import BoxState, Step, place
from packseq.errors import ModelError, kind
from packseq.placement.base import YAWS, PlacementMethod, Suggestion, yaw_bin
from packseq.placement.candidates import HALF_X as GX
from packseq.placement.candidates import HALF_Z as GZ
from packseq.placement.candidates import TOP_LIMIT_M, Candidates, candidates

__all__ = ["LearnedPlacement", "fit_all"]


FEATURES = (
    "log_face",
    "log_yaw",
    "log_density",
    "surface_dm",
    "lowest_dm",
    "gap_dm",
    "snug_dm",
    "wall_dm",
    "above_rim_dm",
    "to_last_dm",
    "to_nearest_dm",
    "corner_dm",
)
ADDED_FEATURES = 1
"""Features added at the end since the first sections (``corner_dm``): a section without them loads with weight 0."""
DECISIONS = ("mode", "mean", "median")
"""How a pose is chosen from the scores: the most probable feasible window of the chosen face (``mode``), the
feasible window nearest the expected bounding-box centre under the model (``mean``: the decision that minimises
the expected squared distance to where a person would put it, among feasible poses), or the feasible window with
the least expected distance (``median``: the Bayes decision for the distance itself, the error that is scored;
a spatial median, which improbable far-away windows pull less than they pull the mean)."""
DEFAULT_DECISION = "median"
MEDIAN_STRIDE = 2
"""The ``median`` decision integrates over every second window in x and z (a quarter of them): the model's
distribution is broad, so it has to be covered, not truncated to its most probable windows."""
BOUND_BLOCK = 3
"""The ``median`` decision's lower bound (:meth:`LearnedPlacement._distance_bound`) puts the points in blocks of
3 x 3 (about 6 cm square): a few windows of a hundred or more are left to compute exactly."""
BOUND_TOLERANCE_M = 1e-9
"""Windows whose bound exceeds the exact expected distance of another by more than this (m, far above rounding)
cannot be the least and are not computed."""
NO_NEIGHBOUR_DM = 2.0
"""Distance feature (dm) of an empty box, about the mean distance between two points of the floor."""
SCHEMA = "packseq-placement/1"


BANDWIDTH_SCALES = (0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2)
"""Bandwidths tried for a type's density, as multiples of Scott's rule (:func:`_bandwidth`)."""
MIN_BANDWIDTH_M = 0.005
"""Least bandwidth: half a height-map cell, the grid the density is evaluated on."""


def _bandwidth(points: np.ndarray, people: np.ndarray, mix: float) -> tuple[float, float] | None:
    """The kernel bandwidth (x, z in m) of one type's density that best predicts where a person not seen puts
    it: the multiple of Scott's rule in :data:`BANDWIDTH_SCALES` with the highest leave-one-participant-out
    log-likelihood of the mixture the model uses. People set objects against the walls and into the corners,
    so the density has ridges that Scott's rule (right for one Gaussian) smooths away. ``None`` when fewer than
    two people placed the type (nothing to leave out)."""
    if len(np.unique(people)) < 2:
        return None
    n = len(points)
    scott = points.std(axis=0) * n ** (-1 / 6)
    other = people[:, None] != people[None, :]
    d2 = (points[:, None, :] - points[None, :, :]) ** 2
    uniform = mix / (BOX_WIDTH_M * BOX_LENGTH_M)
    best: tuple[float, tuple[float, float]] | None = None
    for scale in BANDWIDTH_SCALES:
        bw = np.maximum(scale * scott, MIN_BANDWIDTH_M)
        k = np.exp(-0.5 * (d2 / bw**2).sum(axis=-1)) / (2 * np.pi * bw[0] * bw[1]) * other
        ll = float(np.log((1 - mix) * k.sum(axis=1) / np.maximum(other.sum(axis=1), 1) + uniform).sum())
        if best is None or ll > best[0]:
            best = (ll, (float(bw[0]), float(bw[1])))
    assert best is not None
    return best[1]


def _distance_grids(state: BoxState) -> tuple[np.ndarray, np.ndarray]:
    """Distance (dm) from every half-cell to the last placed object's centre and to the nearest one's (the
    state keeps the squared distance to the nearest, lowered one object at a time)."""
    c = state.placed[-1].centre
    last = (GX[:, None] - c[0]) ** 2 + (GZ - c[2]) ** 2
    return 10 * np.sqrt(last), 10 * np.sqrt(state.nearest_sq)


def _distances(q: np.ndarray, pts: np.ndarray, w: np.ndarray, spread2: float = 0.0) -> np.ndarray:
    """Expected distance from each of ``q`` (``(n, 3)``) to the points ``pts`` weighted by ``w``, each distance
    ``sqrt(d**2 + spread2)`` (:meth:`LearnedPlacement.expected_distance`). Each row is
    summed on its own (not by a matrix product, whose rounding may depend on how many rows it is given), so a
    window's value does not depend on which others are computed with it: equal windows (the two yaws of a
    square footprint) tie exactly and the first is chosen."""
    d = (q[:, 0, None] - pts[:, 0]) ** 2 + (q[:, 2, None] - pts[:, 2]) ** 2 + (q[:, 1, None] - pts[:, 1]) ** 2
    out: np.ndarray = (np.sqrt(d + spread2) * w).sum(axis=1)
    return out


def _core_mean(state: BoxState) -> float:
    """The box's mean fill height on the core map (m), once per state."""
    found: float = state.cached("core_mean", lambda s: float(s.core.mean()))
    return found


class LearnedPlacement(PlacementMethod):
    """Conditional logit over candidate poses. Hyperparameters are keyword-only; fitted state ends in ``_``."""

    face_model_: dict[str, Any]
    """``mean_share`` and ``weights`` of the face model (:meth:`_fit_faces`)."""
    height_model_: dict[str, Any]
    """``intercept`` per type, ``default``, ``fill`` and ``surface`` slopes of the human height model."""

    name = "learned"
    surface = "core"
    provenance_: dict[str, Any]
    """Where a packaged model came from (set by :mod:`packseq.placement.section`; absent on a plain fit)."""

    def __init__(
        self,
        *,
        face_alpha: float = 1.0,
        min_face_prior: float = 0.02,
        uniform_mix: float = 0.05,
        l2: float = 1e-3,
        max_steps: int = 2000,
        stride: int = 2,
        seed: int = 0,
        decision: str = DEFAULT_DECISION,
    ) -> None:
        super().__init__(face_alpha=face_alpha)
        if decision not in DECISIONS:
            raise ValueError(f"decision must be one of {', '.join(DECISIONS)}, got {decision!r}")
        self.decision = decision
        self.min_face_prior = min_face_prior
        self.uniform_mix = uniform_mix
        self.l2 = l2
        self.max_steps = max_steps
        self.stride = stride
        self.seed = seed

    # --- fitting --------------------------------------------------------------------------------------
    def _fit_model(self, steps: Sequence[Step]) -> None:
        from scipy.optimize import minimize

        points: dict[str, list[np.ndarray]] = {}
        people: dict[str, list[int]] = {}
        for s in steps:
            c = place(self.geometries_[s.object], s.position, s.rotation).centre
            points.setdefault(s.object, []).append(
                np.clip(c[[0, 2]], [-BOX_WIDTH_M / 2, -BOX_LENGTH_M / 2], [BOX_WIDTH_M / 2, BOX_LENGTH_M / 2])
            )
            people.setdefault(s.object, []).append(s.participant)
        self.points_ = {k: np.array(v) for k, v in points.items()}
        self.bandwidth_ = {
            k: found for k, v in self.points_.items() if (found := _bandwidth(v, np.array(people[k]), self.uniform_mix))
        }
        self._build_density()
        self._fit_heights(steps)
        self._fit_faces(steps)
        rng = np.random.default_rng(self.seed)
        order = rng.permutation(len(steps))[: self.max_steps]
        blocks = []
        for idx in order:
            block = self._training_block(steps[int(idx)])
            if block is not None:
                blocks.append(block)
        if not blocks:
            raise ModelError("no placement to fit the learned placement model on")

        def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
            nll, grad = self.l2 * float(w @ w), 2 * self.l2 * w
            for x, chosen in blocks:
                s = x @ w
                m = s.max()
                p = np.exp(s - m)
                z = p.sum()
                nll += float(np.log(z) + m - s[chosen])
                grad += (p / z) @ x - x[chosen]
            return nll / len(blocks), grad / len(blocks)

        w0 = np.zeros(len(FEATURES))
        w0[:3] = 1.0
        fit = minimize(objective, w0, jac=True, method="L-BFGS-B")
        self.__dict__.pop("_static", None)
        self.weights_ = fit.x
        self.train_nll_ = float(fit.fun)
        self.n_train_ = len(blocks)

    def _fit_heights(self, steps: Sequence[Step]) -> None:
        """Least squares of the bottom height people gave an object on a per-type intercept, the box's mean fill
        height and the core-map surface under their footprint. People's recorded objects sink deep into each
        other (at their own spot the exact resting height is a median 10 cm above their object on the shared
        copy), so the expected human pose is below any feasible one; :meth:`_ranked` aims at it. ``sd`` is the
        residual spread, the person's height about the model's (:meth:`expected_distance`)."""
        keys = sorted({s.object for s in steps})
        index = {k: n for n, k in enumerate(keys)}
        rows, target = [], []
        for s in steps:
            g = self.geometries_[s.object]
            obj = place(g, s.position, s.rotation)
            c = candidates(g, raw_face(s.rotation), YAWS[yaw_bin(s.rotation)], s.state.core)
            if c is None:
                continue
            i, j = int(np.argmin(np.abs(c.cx - obj.centre[0]))), int(np.argmin(np.abs(c.cz - obj.centre[2])))
            row = np.zeros(len(keys) + 2)
            row[index[s.object]] = 1.0
            row[-2:] = [s.state.core.mean(), c.surface[i, j]]
            rows.append(row)
            target.append(max(obj.bottom, 0.0))
        x, y = np.array(rows), np.array(target)
        ridge = 1e-3 * np.eye(x.shape[1])
        coef = np.linalg.solve(x.T @ x + ridge, x.T @ y)
        spread = float(np.std(np.maximum(x @ coef, 0.0) - y))
        self.height_model_ = {
            "intercept": {k: round(float(coef[index[k]]), 6) for k in keys},
            "default": round(float(np.mean(coef[: len(keys)])), 6),
            "fill": round(float(coef[-2]), 6),
            "surface": round(float(coef[-1]), 6),
            "sd": round(spread, 6),
        }

    def _face_context(self, state: BoxState) -> tuple[np.ndarray, dict[str, float]]:
        found: tuple[np.ndarray, dict[str, float]] = state.cached(
            f"face_context:{id(self)}", self._compute_face_context
        )
        return found

    def _compute_face_context(self, state: BoxState) -> tuple[np.ndarray, dict[str, float]]:
        """Context of the face decision: the share of the objects already in the box that the person put on a
        face other than their type's most common one (people who lay things down keep doing so), less the
        training mean, and the core map's mean fill height (dm); and per face name, the share of those objects
        resting on a face of that name, less its training mean (people who set things on their edge keep doing
        so; empty for a section fitted before it, whose face model has no ``face_mean``). Each placed object's
        face name and off-mode flag are memoised per (type, raw face) and fit."""
        memo = self.__dict__.get("_off_mode")
        if memo is None or memo[0] is not self.__dict__.get("face_prior_"):
            memo = self.__dict__["_off_mode"] = (self.__dict__.get("face_prior_"), {})
        known: dict[tuple[str, str], tuple[str, bool]] = memo[1]  # (type, raw face) -> (face name, off the mode)
        names: list[str] = []
        off = 0
        for p, raw in zip(state.placed, state.raw_faces, strict=True):
            found = known.get((p.object, raw))
            if found is None:
                if p.object not in self.geometries_:
                    continue
                name = self.geometries_[p.object].raw_face_name(raw)
                found = known[(p.object, raw)] = (name, name != self.faces_by_prior(p.object)[0])
            names.append(found[0])
            off += found[1]
        n = len(names)
        mean = self.face_model_["mean_share"]
        share = off / n if n else mean
        per_face = {f: (names.count(f) / n if n else m) - m for f, m in self.face_model_.get("face_mean", {}).items()}
        return np.array([share - mean, 10 * _core_mean(state)]), per_face

    def _face_lift(self, face: str, context: tuple[np.ndarray, dict[str, float]]) -> float:
        """The face model's term for a face other than the type's mode (:meth:`_compute_face_context`)."""
        w = self.face_model_["weights"]
        lift = float(context[0] @ np.array(w[:2]))
        return lift + w[2] * context[1].get(face, 0.0) if len(w) > 2 else lift

    def _fit_faces(self, steps: Sequence[Step]) -> None:
        """The face model: log prior of the face plus, for faces other than the type's mode, a linear term in
        :meth:`_face_context` (the context's two values and the share of placed objects on a face of the same
        name); the weights maximise the likelihood of people's faces (zero weights give the per-type mode, so
        the context has to earn its place)."""
        from scipy.optimize import minimize

        truths = [self.geometries_[s.object].raw_face_name(raw_face(s.rotation)) for s in steps]
        off = [t != self.faces_by_prior(s.object)[0] for s, t in zip(steps, truths, strict=True)]
        self.face_model_ = {
            "mean_share": float(np.mean(off)) if off else 0.0,
            "face_mean": {f: round(float(np.mean([t == f for t in truths])), 6) if truths else 0.0 for f in FACE_NAMES},
            "weights": [0.0, 0.0, 0.0],
        }
        blocks = []
        for s, truth in zip(steps, truths, strict=True):
            faces = self.faces_by_prior(s.object)
            prior = self.face_prior_.get(s.object, {})
            base = np.array([np.log(prior.get(f, 1.0 / len(faces))) for f in faces])
            ctx, per_face = self._face_context(s.state)
            x = np.array([[*ctx, per_face.get(f, 0.0)] if n else [0.0, 0.0, 0.0] for n, f in enumerate(faces)])
            blocks.append((base, x, faces.index(truth)))

        def nll(w: np.ndarray) -> tuple[float, np.ndarray]:
            total, grad = self.l2 * float(w @ w) * len(blocks), 2 * self.l2 * w * len(blocks)
            for base, x, chosen in blocks:
                z = base + x @ w
                m = z.max()
                p = np.exp(z - m)
                total += float(m + np.log(p.sum()) - z[chosen])
                grad += (p / p.sum()) @ x - x[chosen]
            return total / len(blocks), grad / len(blocks)

        fit = minimize(nll, np.zeros(3), jac=True, method="L-BFGS-B")
        self.face_model_["weights"] = [round(float(v), 6) for v in fit.x]

    def face_scores(self, key: str, state: BoxState) -> dict[str, float]:
        """Log-probability (unnormalised) of each named face of ``key`` in this box state (kept per state: a
        suggestion asks more than once)."""
        known: dict[str, tuple[Any, Any, dict[str, float]]] = state.cached(f"face_scores:{id(self)}", lambda s: {})
        found = known.get(key)
        if found is None or found[0] is not self.face_model_ or found[1] is not self.face_prior_:  # not refitted
            found = known[key] = (self.face_model_, self.face_prior_, self._face_scores(key, state))
        return dict(found[2])

    def _face_scores(self, key: str, state: BoxState) -> dict[str, float]:
        faces = self.faces_by_prior(key)
        prior = self.face_prior_.get(key, {})
        context = self._face_context(state)
        return {
            f: float(np.log(prior.get(f, 1.0 / len(faces)))) + (self._face_lift(f, context) if n else 0.0)
            for n, f in enumerate(faces)
        }

    def expected_bottom(self, key: str, state: BoxState, surface: np.ndarray) -> np.ndarray:
        """Where a person's object would have its bottom, over windows whose core surface is ``surface``."""
        h = self.height_model_
        base = h["intercept"].get(key, h["default"]) + h["fill"] * _core_mean(state)
        out: np.ndarray = np.maximum(base + h["surface"] * surface, 0.0)
        return out

    def _build_density(self) -> None:
        """Forget the density grids; :meth:`_density` builds each type's on first use (a model file loads
        without computing 24 kernel densities, and a session needs only its own objects')."""
        self.density_: dict[str, np.ndarray] = {}

    def _density(self, key: str) -> np.ndarray | None:
        found = self.density_.get(key)
        if found is not None or key not in self.points_:
            return found
        pts = self.points_[key]
        n = len(pts)
        chosen = self.bandwidth_.get(key)
        if chosen is not None:
            bw = np.array(chosen)
        else:  # a section fitted before the bandwidths were chosen, or too few people: Scott's rule, at least 1 cm
            sd = pts.std(axis=0) if n > 1 else np.array([BOX_WIDTH_M, BOX_LENGTH_M]) / 4
            bw = np.maximum(sd * n ** (-1 / 6), 0.01)
        kx = np.exp(-0.5 * ((GX[:, None] - pts[None, :, 0]) / bw[0]) ** 2)
        kz = np.exp(-0.5 * ((GZ[:, None] - pts[None, :, 1]) / bw[1]) ** 2)
        dens = (kx @ kz.T) / (n * 2 * np.pi * bw[0] * bw[1])
        area_uniform = 1.0 / (BOX_WIDTH_M * BOX_LENGTH_M)
        grid: np.ndarray = np.log((1 - self.uniform_mix) * dens + self.uniform_mix * area_uniform)
        self.density_[key] = grid
        return grid

    def _log_density(self, key: str, c: Candidates) -> np.ndarray:
        grid = self._density(key)
        if grid is None:
            return np.zeros(c.surface.shape)
        return grid[np.ix_(c.kx, c.kz)]

    def _faces(self, key: str, extra: str | None = None) -> list[str]:
        prior = self.face_prior_.get(key, {})
        faces = [f for f in self.faces_by_prior(key) if prior.get(f, 1.0) >= self.min_face_prior]
        faces = faces or self.faces_by_prior(key)[:1]
        if extra is not None and extra not in faces:
            faces.append(extra)
        return faces

    def _scored(self, key: str, state: BoxState, faces: Sequence[str]) -> list[tuple[str, int, Candidates, np.ndarray]]:
        """``(face, yaw bin, candidates, features)`` for every face and yaw that fits in the box."""
        found = []
        for face in faces:
            for b, yaw in enumerate(YAWS):
                c = self.candidates_for(key, face, yaw, state)
                if c is not None:
                    found.append((face, b, c))
        prior = self.face_prior_.get(key, {})
        if state.placed:
            last_grid, nearest_grid = _distance_grids(state)
        lowest = min((float(c.surface.min()) for _, _, c in found), default=0.0)
        out = []
        for face, b, c in found:
            shape = c.surface.shape
            if state.placed:
                at = np.ix_(c.kx, c.kz)
                to_last, to_nearest = last_grid[at], nearest_grid[at]
            else:
                to_last = to_nearest = np.full(shape, NO_NEIGHBOUR_DM)
            feats = np.stack(
                [
                    np.full(shape, np.log(prior.get(face, 1.0 / len(faces)))),
                    np.full(shape, np.log(self.yaw_prior_.get(f"{key}|{face}", [0.5, 0.5])[b])),
                    self._log_density(key, c),
                    10 * c.surface,
                    10 * (c.surface - lowest),
                    10 * c.gap,
                    10 * c.snug,
                    10 * c.wall,
                    10 * np.maximum(c.top - BOX_HEIGHT_M, 0.0),
                    to_last,
                    to_nearest,
                    10 * c.corner,
                ],
                axis=-1,
            )
            out.append((face, b, c, feats))
        return out

    def _training_block(self, step: Step) -> tuple[np.ndarray, int] | None:
        g = self.geometries_[step.object]
        face = g.raw_face_name(raw_face(step.rotation))
        target = place(g, step.position, step.rotation).centre
        chosen_bin = yaw_bin(step.rotation)
        rows, chosen = [], None
        offset = 0
        for f, b, c, feats in self._scored(step.object, step.state, self._faces(step.object, face)):
            sub = feats[:: self.stride, :: self.stride]
            cx, cz = c.cx[:: self.stride], c.cz[:: self.stride]
            if f == face and b == chosen_bin:
                i, j = int(np.argmin(np.abs(cx - target[0]))), int(np.argmin(np.abs(cz - target[2])))
                chosen = offset + i * sub.shape[1] + j
            rows.append(sub.reshape(-1, len(FEATURES)))
            offset += sub.shape[0] * sub.shape[1]
        if chosen is None:
            return None
        return np.concatenate(rows), chosen

    # --- suggesting -----------------------------------------------------------------------------------
    def scores(
        self, key: str, state: BoxState, only: Sequence[str] | None = None
    ) -> list[tuple[Candidates, np.ndarray]]:
        """Every candidate's score (``features @ weights_`` less a term shared by all candidates of the call),
        for the faces ``only`` (named faces; default: every face with a prior of at least ``min_face_prior``).

        The state-free part (face and yaw priors, density, wall distance) is cached per object, face and yaw;
        the distance grids once per box state.
        """
        self._check()
        w = dict(zip(FEATURES, self.weights_, strict=True))
        cache = self.__dict__.setdefault("_static", {})
        faces = self._faces(key)
        prior = self.face_prior_.get(key, {})
        grids = state.cached("distance_grids", _distance_grids) if state.placed else None
        memo: dict = {}
        out = []
        for face in faces if only is None else only:
            for b, yaw in enumerate(YAWS):
                c = self.candidates_for(key, face, yaw, state, memo)
                if c is None:
                    continue
                static = cache.get((key, face, b))
                if static is None:
                    static = (
                        w["log_face"] * np.log(prior.get(face, 1.0 / len(faces)))
                        + w["log_yaw"] * np.log(self.yaw_prior_.get(f"{key}|{face}", [0.5, 0.5])[b])
                        + w["log_density"] * self._log_density(key, c)
                        + w["wall_dm"] * 10 * c.wall
                        + w["corner_dm"] * 10 * c.corner
                    )
                    cache[(key, face, b)] = static
                score = (
                    static
                    + (10 * (w["surface_dm"] + w["lowest_dm"])) * c.surface
                    + (10 * w["gap_dm"]) * c.gap
                    + (10 * w["snug_dm"]) * c.snug
                    + (10 * w["above_rim_dm"]) * np.maximum(c.top - BOX_HEIGHT_M, 0.0)
                )
                if grids is not None:
                    at = np.ix_(c.kx, c.kz)
                    score = score + w["to_last_dm"] * grids[0][at] + w["to_nearest_dm"] * grids[1][at]
                else:
                    score = score + (w["to_last_dm"] + w["to_nearest_dm"]) * NO_NEIGHBOUR_DM
                out.append((c, score))
        return out

    def suggest(self, key: str, state: BoxState) -> Suggestion:
        """The most probable face (:meth:`face_scores`) with a window under the height limit, then its best
        windows by the decision rule, each made exact
        (:meth:`~packseq.placement.base.PlacementMethod.pick`); then any face by score; then the last-resort
        search over every face, flagged infeasible only when no pose passes the rule."""
        self._check()
        allowed = set(self._faces(key))
        for face, _ in sorted(self.face_scores(key, state).items(), key=lambda kv: -kv[1]):
            if face in allowed and self.fits(key, state, face):
                mine = self.scores(key, state, [face])
                if self.decision == "mean":
                    target = self.expected_centre(key, state, mine)
                    found = self.pick(key, state, [c for c, _ in mine], [np.zeros(0)] * len(mine), target)
                elif self.decision == "median":
                    costs = self.expected_distance(key, state, mine, least_only=True)
                    found = self.pick(key, state, [c for c, _ in mine], costs)
                else:
                    found = self.pick(key, state, [c for c, _ in mine], [-s for _, s in mine])
                if found is not None:
                    return found
        last = self.search(key, state)
        if last.feasible:
            return last
        # No face, yaw and window passes the rule: the box as recorded is full. Say so (feasible=False) with the
        # pose a person would most likely try, the most probable face at its lowest-standing window.
        face = max(self.face_scores(key, state).items(), key=lambda kv: kv[1])[0]
        raw = self.geometry_of(key).canonical_raw(face)
        lowest: tuple[float, float, int, int] | None = None
        for yaw in YAWS:
            found_grid = self.rest_grid(key, state, raw, yaw)
            if found_grid is not None:
                n = int(np.argmin(found_grid[1]))
                top = float(found_grid[1].flat[n]) + found_grid[0].height
                if lowest is None or top < lowest[0]:
                    i, j = np.unravel_index(n, found_grid[1].shape)
                    lowest = (top, yaw, int(i), int(j))
        if lowest is None:
            return last
        c = candidates(self.geometry_of(key), raw, lowest[1], state.core, self._windows(state))
        assert c is not None
        return self.suggestion(key, state, c, lowest[2], lowest[3], False, lowest[0] - c.height)

    def expected_centre(self, key: str, state: BoxState, scored: list[tuple[Candidates, np.ndarray]]) -> np.ndarray:
        """The bounding-box centre a person would give the object, in expectation under the model: windows
        weighted by probability, each at the height :meth:`expected_bottom` gives (not where it could rest)."""
        top = max(float(s.max()) for _, s in scored)
        total, mean = 0.0, np.zeros(3)
        for c, s in scored:
            p = np.exp(s - top)
            y = self.expected_bottom(key, state, c.surface) + c.height / 2
            total += float(p.sum())
            mean += [float(p.sum(axis=1) @ c.cx), float((p * y).sum()), float(p.sum(axis=0) @ c.cz)]
        out: np.ndarray = mean / total
        return out

    def human_points(
        self, key: str, state: BoxState, scored: list[tuple[Candidates, np.ndarray]]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The model's distribution of a person's bounding-box centre: every :data:`MEDIAN_STRIDE`-th window in x
        and z (each standing for its neighbours), at the height :meth:`expected_bottom` gives, with its probability
        (normalised)."""
        top = max(float(s.max()) for _, s in scored)
        k = MEDIAN_STRIDE
        shapes = [(len(c.cx[::k]), len(c.cz[::k])) for c, _ in scored]
        p = np.empty((sum(a * b for a, b in shapes), 3))
        w = np.empty(len(p))
        at = 0
        for (c, s), (nx, nz) in zip(scored, shapes, strict=True):
            part = p[at : at + nx * nz]
            part[:, 0] = np.repeat(c.cx[::k], nz)
            part[:, 1] = (self.expected_bottom(key, state, c.surface[::k, ::k]) + c.height / 2).ravel()
            part[:, 2] = np.tile(c.cz[::k], nx)
            w[at : at + nx * nz] = np.exp(s[::k, ::k] - top).ravel()
            at += nx * nz
        return p, w / w.sum()

    def expected_distance(
        self, key: str, state: BoxState, scored: list[tuple[Candidates, np.ndarray]], *, least_only: bool = False
    ) -> list[np.ndarray]:
        """For every window of ``scored`` at its exact resting height, the expected distance (m) to a person's
        bounding-box centre under the model (:meth:`human_points`); ``inf`` where the face does not fit. Each
        distance is ``sqrt(d**2 + sd**2)``, its root mean square over the height model's residual spread ``sd``.

        With ``least_only`` it is computed only where a lower bound (:meth:`_distance_bound`) does not rule out
        that it is the least, and is ``inf`` elsewhere: the least, and which window has it, are the same, for a
        few percent of the work (the ``median`` decision needs no more)."""
        pts, w = self.human_points(key, state, scored)
        spread2 = self.height_model_.get("sd", 0.0) ** 2  # the person's height about the model's (0: a section before)
        out, windows, qs = [], [], []
        for c, _ in scored:
            cost = np.full(c.surface.shape, np.inf)
            out.append(cost)
            rest = self.rest_grid(key, state, c.raw, c.yaw)
            if rest is None:
                continue
            ok = rest[1] + c.height <= TOP_LIMIT_M  # only windows that pass the rule can be chosen
            i, j = np.nonzero(ok)
            if len(i):
                windows.append((cost, i, j))
                qs.append(np.stack([c.cx[i], rest[1][i, j] + c.height / 2, c.cz[j]], axis=1))
        if not qs:
            return out
        q = np.concatenate(qs)
        if least_only:
            bound = self._distance_bound(q, pts, w, scored, spread2)
            first = int(np.argmin(bound))
            best = float(_distances(q[first : first + 1], pts, w, spread2)[0])
            keep = np.flatnonzero(bound <= best + BOUND_TOLERANCE_M)
            values = np.full(len(q), np.inf)
            values[keep] = _distances(q[keep], pts, w, spread2)
        else:
            values = _distances(q, pts, w, spread2)
        at = 0
        for cost, i, j in windows:
            cost[i, j] = values[at : at + len(i)]
            at += len(i)
        return out

    def _distance_bound(
        self,
        q: np.ndarray,
        pts: np.ndarray,
        w: np.ndarray,
        scored: list[tuple[Candidates, np.ndarray]],
        spread2: float = 0.0,
    ) -> np.ndarray:
        """A lower bound of the expected distance from each of ``q`` (``(n, 3)``) to the points ``pts`` (weights
        ``w``, laid out by :meth:`human_points`): the points in blocks of :data:`BOUND_BLOCK` x
        :data:`BOUND_BLOCK` neighbours, each block's weight at its weighted mean. The distance is convex, so a
        block's expected distance is at least its mean's (Jensen; ``sqrt(d**2 + spread2)`` is convex too): the bound
        is never above the exact value, and close to it away from the block a window sits in."""
        k, b = MEDIAN_STRIDE, BOUND_BLOCK
        weighted = w[:, None] * np.concatenate([np.ones((len(w), 1)), pts], axis=1)  # (P, 4): w, w x, w y, w z
        blocks, at = [], 0
        for c, _ in scored:
            nx, nz = len(c.cx[::k]), len(c.cz[::k])
            grid = weighted[at : at + nx * nz].reshape(nx, nz, 4)
            at += nx * nz
            summed = np.add.reduceat(np.add.reduceat(grid, np.arange(0, nx, b), axis=0), np.arange(0, nz, b), axis=1)
            blocks.append(summed.reshape(-1, 4))
        g = np.concatenate(blocks)
        g = g[g[:, 0] > 0]  # blocks whose probability underflowed weigh nothing
        mean = g[:, 1:] / g[:, :1]
        d = (q[:, 0, None] - mean[:, 0]) ** 2 + (q[:, 2, None] - mean[:, 2]) ** 2 + (q[:, 1, None] - mean[:, 1]) ** 2
        bound: np.ndarray = np.sqrt(d + spread2) @ g[:, 0]
        return bound

    def with_decision(self, decision: str) -> LearnedPlacement:
        """The same fitted model choosing poses by ``decision`` (no refit)."""
        self._check()
        other = type(self).from_dict(self.to_dict())
        if decision not in DECISIONS:
            raise ValueError(f"decision must be one of {', '.join(DECISIONS)}, got {decision!r}")
        other.decision = decision
        other.name = "learned" if decision == DEFAULT_DECISION else f"learned-{decision}"
        return other

    # --- serialisation --------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The model-file section ``placement`` (see docs/placements.md)."""
        self._check()
        return {
            "schema": SCHEMA,
            "hyperparameters": {
                "face_alpha": self.face_alpha,
                "min_face_prior": self.min_face_prior,
                "uniform_mix": self.uniform_mix,
                "l2": self.l2,
                "max_steps": self.max_steps,
                "stride": self.stride,
                "seed": self.seed,
                "decision": self.decision,
            },
            "features": list(FEATURES),
            "weights": [float(w) for w in self.weights_],
            "geometries": {k: g.to_dict() for k, g in self.geometries_.items()},
            "face_prior": self.face_prior_,
            "yaw_prior": self.yaw_prior_,
            "points": {k: np.round(v, 5).tolist() for k, v in self.points_.items()},
            "bandwidth": {k: [round(float(b), 6) for b in v] for k, v in self.bandwidth_.items()},
            "mean_centre": {k: np.round(v, 5).tolist() for k, v in self.mean_centre_.items()},
            "box_m": [BOX_WIDTH_M, BOX_HEIGHT_M, BOX_LENGTH_M],
            "n_train": self.n_train_,
            "height_model": self.height_model_,
            "face_model": self.face_model_,
        }

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], *, origin: str = "placement") -> LearnedPlacement:
        """Read :meth:`to_dict`'s output; a wrong schema, box size or field raises ModelError naming the field
        and what was expected there (sections written before the added fields still load, as they scored)."""
        from collections.abc import Callable

        from packseq.placement.section import Fields

        r = Fields(origin)
        if not isinstance(doc, Mapping):
            raise ModelError(f"{origin}: expected an object (the placement section); got {kind(doc)}")
        if doc.get("schema") != SCHEMA:
            raise ModelError(
                f"{origin}.schema: expected {SCHEMA!r}, got {doc.get('schema')!r} "
                "(retrain it with packseq train --placements)"
            )
        box_m = [BOX_WIDTH_M, BOX_HEIGHT_M, BOX_LENGTH_M]
        box = r.numbers(
            r.get(doc, "box_m", "[width, height, length] in metres"), "box_m", "[width, height, length] in metres", 3
        )
        if not np.allclose(box, box_m, atol=1e-6):
            raise ModelError(f"{origin}.box_m: the section is for a box of {box} m; this packseq's box is {box_m} m")
        names = r.get(doc, "features", f"the list of feature names {list(FEATURES)}")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise r.error("features", f"the list of feature names {list(FEATURES)}", names)
        old = names == list(FEATURES[:-ADDED_FEATURES])
        if names != list(FEATURES) and not old:
            raise ModelError(f"{origin}.features: expected {list(FEATURES)}, got {names!r}")
        weights = r.numbers(
            r.get(doc, "weights", "one number per feature"),
            "weights",
            f"{len(names)} numbers (one per feature)",
            len(names),
        )
        if old:
            weights += [0.0] * ADDED_FEATURES  # a section from before the added features scores as it did

        hp = r.obj(
            r.get(doc, "hyperparameters", "an object of the fitting settings", default={}),
            "hyperparameters",
            "an object of the fitting settings",
        )
        settings: dict[str, Any] = {}
        for key, value in hp.items():
            path = f"hyperparameters.{key}"
            if key in ("face_alpha", "min_face_prior", "uniform_mix", "l2"):
                settings[key] = r.number(value, path)
            elif key in ("max_steps", "stride", "seed"):
                settings[key] = r.integer(value, path)
            elif key == "decision":
                if value not in DECISIONS:
                    raise ModelError(f"{origin}.{path}: expected one of {', '.join(DECISIONS)}, got {value!r}")
                settings[key] = value
            else:
                raise ModelError(
                    f"{origin}.{path}: unknown setting (expected face_alpha, min_face_prior, uniform_mix, l2, "
                    "max_steps, stride, seed or decision)"
                )
        self = cls(**settings)
        self.weights_ = np.array(weights)

        def geometry(value: Any, path: str) -> ObjectGeometry:
            want = "an object with extents_m, upright_axis, upright_sign, centre_local_m, size_source"
            g = r.obj(value, path, want)
            axis = r.integer(r.get(g, f"{path}.upright_axis", "0, 1 or 2"), f"{path}.upright_axis", "0, 1 or 2")
            sign = r.integer(r.get(g, f"{path}.upright_sign", "1 or -1"), f"{path}.upright_sign", "1 or -1")
            if axis not in (0, 1, 2) or sign not in (1, -1):
                raise ModelError(f"{origin}.{path}: upright_axis must be 0, 1 or 2 and upright_sign 1 or -1")
            source = r.get(g, f"{path}.size_source", "a string")
            if not isinstance(source, str):
                raise r.error(f"{path}.size_source", "a string", source)
            for field, want in (("extents_m", "3 sizes in metres"), ("centre_local_m", "3 coordinates in metres")):
                r.numbers(r.get(g, f"{path}.{field}", want), f"{path}.{field}", want, 3)
            return ObjectGeometry.from_dict(path.split(".", 1)[1], g)  # every field checked above

        def points(value: Any, path: str) -> np.ndarray:
            if not isinstance(value, list):
                raise r.error(path, "a list of [x, z] points", value)
            flat = [x for n, p in enumerate(value) for x in r.numbers(p, f"{path}[{n}]", "an [x, z] point", 2)]
            return np.array(flat, dtype=float).reshape(-1, 2)

        def section(key: str, want: str, item: Callable[[Any, str], Any], optional: bool = False) -> dict[str, Any]:
            expected = f"an object of {want} per object type"
            given = doc.get(key, {}) if optional else r.get(doc, key, expected)
            return r.table(given, key, expected, item)

        self.geometries_ = section("geometries", "bounding boxes", geometry)
        self.face_prior_ = section(
            "face_prior", "face shares", lambda v, p: r.table(v, p, "an object of face shares", r.number)
        )
        self.yaw_prior_ = section("yaw_prior", "yaw shares", lambda v, p: r.numbers(v, p, "a list of yaw shares"))
        self.points_ = section("points", "point lists", points)
        self.bandwidth_ = section(
            "bandwidth", "[x, z] bandwidths", lambda v, p: tuple(r.numbers(v, p, "[x, z] in metres", 2)), True
        )
        self.mean_centre_ = section(
            "mean_centre",
            "mean centres",
            lambda v, p: np.array(r.numbers(v, p, "[x, y, z] (box-normalised)", 3), dtype=float),
        )
        self.n_train_ = r.integer(r.get(doc, "n_train", "the number of training steps"), "n_train")

        want = "an object with mean_share, weights (face_mean optional)"
        f = r.obj(r.get(doc, "face_model", want), "face_model", want)
        self.face_model_ = {
            "mean_share": r.number(r.get(f, "face_model.mean_share", "a number"), "face_model.mean_share"),
            "weights": r.numbers(
                r.get(f, "face_model.weights", "a list of numbers"), "face_model.weights", "a list of numbers"
            ),
        }
        if "face_mean" in f:  # absent in a section fitted before the same-face share: two weights, as then
            self.face_model_["face_mean"] = r.table(
                f["face_mean"], "face_model.face_mean", "an object of face shares", r.number
            )
        want = "an object with intercept, default, fill, surface (sd optional)"
        h = r.obj(r.get(doc, "height_model", want), "height_model", want)
        self.height_model_ = {
            "intercept": r.table(
                r.get(h, "height_model.intercept", "an object of heights per object type"),
                "height_model.intercept",
                "an object of heights per object type",
                r.number,
            ),
            **{
                k: r.number(r.get(h, f"height_model.{k}", "a number"), f"height_model.{k}")
                for k in ("default", "fill", "surface")
            },
        }
        if "sd" in h:  # absent in a section fitted before: the person's height taken as exactly the model's
            self.height_model_["sd"] = r.number(h["sd"], "height_model.sd")
        self._build_density()
        self.__dict__.pop("_static", None)
        return self


def fit_all(scenes: Sequence[Any], geometries: Mapping[str, ObjectGeometry] | None = None) -> dict[str, Any]:
    """Every method fitted on the same scenes and geometry (used by the evaluation and the bench)."""
    from packseq.data.faces import fit_geometries
    from packseq.placement.baselines import CentreBaseline, LowestSpotBaseline, TypeMeanBaseline

    geoms = dict(geometries) if geometries is not None else fit_geometries(scenes)
    methods = [CentreBaseline(), TypeMeanBaseline(), LowestSpotBaseline(), LearnedPlacement()]
    fitted = {m.name: m.fit(scenes, geometries=geoms) for m in methods}
    learned = fitted["learned"]
    assert isinstance(learned, LearnedPlacement)
    fitted["learned-mean"] = learned.with_decision("mean")
    fitted["learned-mode"] = learned.with_decision("mode")
    return fitted
