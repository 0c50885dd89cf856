"""The fast placement geometry (issue 14's 2 ms target) gives exactly what the plain versions it replaced give, on
the people's own box states: footprint masks, exact resting grids, the incremental state and the distance grid.

The reference functions below are the implementations before the speed-up (a convex hull per footprint, one
``(rows, columns, boxes)`` block per resting grid), kept here verbatim so that every later change is compared
against them; equality is exact (bit for bit), so the suggestions built on them cannot change.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from packseq.data import Dataset
from packseq.data.faces import face_rotation, fit_geometries, footprint, raw_face
from packseq.data.heightmap import (
    _GX,
    _GZ,
    CORE_SHRINK,
    GROW,
    NX,
    NZ,
    OVERLAP_M,
    SINK_M,
    BoxState,
    PlacedObject,
    RestingAxes,
    dataset_steps,
    footprint_axes,
    footprint_mask,
    place,
    resting_grid,
)
from packseq.placement import fit_all
from packseq.placement.base import YAWS
from packseq.placement.candidates import HALF_X, HALF_Z, layout
from packseq.placement.learned import LearnedPlacement

pytestmark = pytest.mark.realdata


def _hull(points: np.ndarray) -> np.ndarray:
    pts = sorted(map(tuple, points))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def reference_mask(obj: PlacedObject, grow: float) -> np.ndarray:
    hull = _hull(obj.corners()[:, [0, 2]])
    mask = np.ones((NX, NZ), dtype=bool)
    n = len(hull)
    if n < 3:
        return np.zeros((NX, NZ), dtype=bool)
    for i in range(n):
        p, q = hull[i], hull[(i + 1) % n]
        edge = q - p
        length = float(np.hypot(*edge))
        if length == 0:
            continue
        nx, nz = edge[1] / length, -edge[0] / length
        mask &= (_GX - p[0]) * nx + (_GZ - p[1]) * nz <= grow
    return mask


def reference_grid(placed: Sequence[PlacedObject], cx: np.ndarray, cz: np.ndarray, fx: float, fz: float) -> np.ndarray:
    u, radius, c, tops = footprint_axes(placed)
    if len(tops) == 0:
        return np.zeros((len(cx), len(cz)))
    dx = c[None, None, :, 0] - cx[:, None, None]
    dz = c[None, None, :, 1] - cz[None, :, None]
    block = (np.abs(dx) < fx / 2 + radius[:, 0] - OVERLAP_M) & (np.abs(dz) < fz / 2 + radius[:, 1] - OVERLAP_M)
    for a in range(2, 5):
        ux, uz = u[:, a, 0], u[:, a, 1]
        slack = np.abs(ux) * (fx / 2) + np.abs(uz) * (fz / 2) + radius[:, a] - OVERLAP_M
        block &= np.abs(dx * ux + dz * uz) < slack
    out: np.ndarray = np.maximum(np.where(block, tops - SINK_M, 0.0).max(axis=2), 0.0)
    return out


def reference_maps(placed: Sequence[PlacedObject]) -> tuple[np.ndarray, np.ndarray]:
    heights, core = np.zeros((NX, NZ)), np.zeros((NX, NZ))
    for obj in placed:
        for grid, grow in ((heights, GROW), (core, -CORE_SHRINK)):
            mask = reference_mask(obj, grow)
            if mask.any():
                grid[mask] = np.maximum(grid[mask], obj.top)
    return heights, core


@pytest.fixture(scope="module")
def scenes(boxed_root: Path) -> list:
    return [s for i, s in enumerate(Dataset.open(boxed_root)) if i % 6 == 0]


@pytest.fixture(scope="module")
def geoms(scenes: list) -> dict:
    return fit_geometries(scenes)


@pytest.fixture(scope="module")
def states(scenes: list, geoms: dict) -> list[BoxState]:
    """Every third teacher-forced state with something in the box, fullest last."""
    steps = [s for s in dataset_steps(scenes, geoms) if s.state.placed]
    return sorted((s.state for s in steps[::3]), key=lambda st: len(st.placed))


def footprints(geoms: dict) -> list[tuple]:
    out = []
    for g in geoms.values():
        for face in g.faces:
            raw = g.canonical_raw(face)
            for yaw in YAWS:
                lay = layout(g, raw, yaw)
                if lay is not None:
                    out.append((lay, footprint(g, raw, yaw)))
    return out


def test_height_maps_and_masks_match_the_hull_rasterisation(states: list[BoxState]) -> None:
    assert len(states) > 50
    for state in states[::4]:
        heights, core = reference_maps(state.placed)
        assert np.array_equal(state.heights, heights) and np.array_equal(state.core, core)
        for obj in state.placed[-3:]:
            for grow in (GROW, 0.0, -CORE_SHRINK):
                assert np.array_equal(footprint_mask(obj, grow), reference_mask(obj, grow))


def test_resting_grids_match_the_full_block_on_every_footprint(states: list[BoxState], geoms: dict) -> None:
    feet = footprints(geoms)
    assert len(feet) > 20
    checked = 0
    for n, state in enumerate(states[::3]):
        for lay, (fx, fz, _) in feet[n % 3 :: 3]:
            fast = state.resting.grid(lay.cx, lay.cz, fx, fz)
            assert np.array_equal(fast, reference_grid(state.placed, lay.cx, lay.cz, fx, fz)), (len(state.placed), fx)
            checked += 1
    assert checked > 500
    # level boxes set square to the walls (what lowest-spot packs) take the path without bands
    g = geoms["003 cracker box"]
    state = BoxState()
    for i, yaw in enumerate((0.0, np.pi / 2, 0.0)):
        state.add(place(g, [-0.08 + 0.08 * i, 0.0, 0.02 * i], np.round(face_rotation("+y", yaw), 12)))
    assert not state.resting.slanted
    for lay, (fx, fz, _) in feet:
        fast = state.resting.grid(lay.cx, lay.cz, fx, fz)
        assert np.array_equal(fast, reference_grid(state.placed, lay.cx, lay.cz, fx, fz))
        assert np.array_equal(resting_grid(state.axes, lay.cx, lay.cz, fx, fz), fast)


def test_a_state_grown_one_object_at_a_time_equals_one_built_at_once(states: list[BoxState]) -> None:
    for state in states[-20:]:
        fresh = BoxState(list(state.placed), state.heights.copy(), state.core.copy())  # nothing incremental
        for grown, built in zip(state.axes, footprint_axes(state.placed), strict=True):
            assert np.array_equal(grown, built)
        whole = RestingAxes(footprint_axes(state.placed))
        for name in (*RestingAxes._PER_BOX, "level"):
            assert np.array_equal(getattr(state.resting, name), getattr(whole, name)), name
        assert np.array_equal(state.nearest_sq, fresh.nearest_sq)
        assert state.raw_faces == fresh.raw_faces == tuple(raw_face(p.rotation) for p in state.placed)
        copy = state.copy()
        assert copy.resting is state.resting and copy.placed is not state.placed
        assert copy.__dict__["_raw_faces"] is state.raw_faces  # carried, not recomputed
        assert all(a is b for a, b in zip(copy.placed, state.placed, strict=True))
        dx = (HALF_X[:, None] - np.array([p.centre[0] for p in state.placed])) ** 2
        dz = (HALF_Z[:, None] - np.array([p.centre[2] for p in state.placed])) ** 2
        nearest = dx[:, :1] + dz[:, 0]
        for k in range(1, dx.shape[1]):
            np.minimum(nearest, dx[:, k : k + 1] + dz[:, k], out=nearest)
        assert np.array_equal(state.nearest_sq, nearest)


def test_suggestions_on_a_grown_state_equal_those_on_one_built_at_once(scenes: list, states: list[BoxState]) -> None:
    methods = fit_all(scenes)
    for state in states[-6:]:
        fresh = BoxState(list(state.placed), state.heights.copy(), state.core.copy())
        for key in sorted(methods["learned"].geometries_)[::3]:
            for name in ("learned", "learned-mode", "lowest-spot"):
                a, b = methods[name].suggest(key, state.copy()), methods[name].suggest(key, fresh)
                assert a.to_json() == b.to_json() and np.array_equal(a.position, b.position), (name, key)


def reference_face_context(model: LearnedPlacement, state: BoxState) -> tuple[np.ndarray, dict[str, float]]:
    """The face model's context as it was computed before it was memoised (the raw face of every placed object
    recomputed from its rotation)."""
    names = [
        (model.geometries_[p.object].raw_face_name(raw_face(p.rotation)), p.object)
        for p in state.placed
        if p.object in model.geometries_
    ]
    mean = model.face_model_["mean_share"]
    share = float(np.mean([n != model.faces_by_prior(k)[0] for n, k in names])) if names else mean
    per_face = {
        f: (sum(n == f for n, _ in names) / len(names) if names else m) - m
        for f, m in model.face_model_.get("face_mean", {}).items()
    }
    return np.array([share - mean, 10 * float(state.core.mean())]), per_face


def _same_context(a: tuple[np.ndarray, dict[str, float]], b: tuple[np.ndarray, dict[str, float]]) -> bool:
    return bool(np.array_equal(a[0], b[0])) and a[1] == b[1]


def test_the_face_context_equals_its_plain_computation(scenes: list, states: list[BoxState]) -> None:
    model = LearnedPlacement(max_steps=50).fit(scenes)
    assert model.face_model_["mean_share"] > 0
    shares = set()
    for state in [BoxState(), *states[::5]]:
        got = model._compute_face_context(state.copy())
        assert _same_context(got, reference_face_context(model, state))
        shares.add(float(got[0][0]))
    assert len(shares) > 3  # the context varies with the box
    # a refit (new face priors) is not served the memo of the old fit
    other = BoxState()
    for p in states[-1].placed:
        other.add(p)
    before = model._compute_face_context(other)
    model.face_prior_ = {k: {f: 1.0 - p for f, p in v.items()} for k, v in model.face_prior_.items()}  # new modes
    after = model._compute_face_context(other)
    assert _same_context(after, reference_face_context(model, other)) and after[0][0] != before[0][0]


def test_the_median_decision_computes_the_least_expected_distance_only_where_it_can_be(
    scenes: list, states: list[BoxState]
) -> None:
    """The lower bound is never above the exact expected distance, and pruning by it leaves the least (value and
    window) as the full computation has it, while computing a small share of the windows."""
    model = LearnedPlacement(max_steps=200).fit(scenes)
    kept = total = 0
    for n, state in enumerate(states[::6]):
        for key in sorted(model.geometries_)[n % 4 :: 4]:
            face = next((f for f in model._faces(key) if model.fits(key, state, f)), None)
            if face is None:
                continue
            mine = model.scores(key, state, [face])
            full = model.expected_distance(key, state, mine)
            least = model.expected_distance(key, state, mine, least_only=True)
            pts, w = model.human_points(key, state, mine)
            for (c, _), a, b in zip(mine, full, least, strict=True):
                rest = model.rest_grid(key, state, c.raw, c.yaw)
                assert rest is not None
                i, j = np.nonzero(np.isfinite(a))
                q = np.stack([c.cx[i], rest[1][i, j] + c.height / 2, c.cz[j]], axis=1)
                spread2 = model.height_model_["sd"] ** 2  # the height model's residual spread, in every distance
                assert spread2 > 0
                exact = np.sqrt(((q[:, None, :] - pts[None]) ** 2).sum(axis=2) + spread2) @ w
                assert np.allclose(a[i, j], exact, rtol=1e-12, atol=0)
                assert (model._distance_bound(q, pts, w, mine, spread2) <= exact + 1e-12).all()
                assert np.array_equal(b[np.isfinite(b)], a[np.isfinite(b)])
                kept += int(np.isfinite(b).sum())
                total += len(i)
            lowest = min(float(a.min()) for a in full)
            assert min(float(b.min()) for b in least) == lowest
            firsts = [int(np.argmin(a)) if a.min() == lowest else -1 for a in full]
            assert firsts == [int(np.argmin(b)) if b.min() == lowest else -1 for b in least]
    assert total > 2000 and kept < total / 5


def test_face_scores_kept_per_state_follow_the_fitted_face_model(scenes: list, states: list[BoxState]) -> None:
    model = LearnedPlacement(max_steps=50).fit(scenes)
    state = states[-1].copy()
    key = "003 cracker box"
    plain = model._face_scores(key, state)
    kept = model.face_scores(key, state)
    assert kept == plain and len(plain) > 1
    kept["upright"] = 99.0  # the caller's copy, not the state's
    assert model.face_scores(key, state) == plain
    model.face_model_ = {**model.face_model_, "weights": [w + 1.0 for w in model.face_model_["weights"]]}  # a refit
    after = model.face_scores(key, state)
    assert after == model._face_scores(key, state) and after != plain
