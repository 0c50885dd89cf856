"""The box state before a placement: the objects already placed (oriented bounding boxes) and a height map.

The height map has ``NX x NZ`` cells over the box floor (just under 1 cm each: the box is split into whole
cells); a cell holds the highest top of any placed bounding box whose footprint covers it. Footprints are
grown by half a cell diagonal before rasterising, so an object set down on the highest cell under its
footprint cannot sink into a box it was not seen to touch (the map is conservative, never optimistic).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.data.boxframe import BOX_LENGTH_M, BOX_WIDTH_M, rotation_in_box, to_box_metres
from packseq.data.faces import ObjectGeometry, raw_face

__all__ = [
    "BoxState",
    "PlacedObject",
    "RestingAxes",
    "Step",
    "dataset_steps",
    "footprint_axes",
    "footprint_mask",
    "max_penetration",
    "obb_penetration",
    "penetrations",
    "place",
    "resting_bottom",
    "resting_bottoms",
    "resting_grid",
    "scene_steps",
]


NX = 35
NZ = 23
CELL_X = BOX_WIDTH_M / NX
CELL_Z = BOX_LENGTH_M / NZ
CENTRES_X = -BOX_WIDTH_M / 2 + CELL_X * (np.arange(NX) + 0.5)
CENTRES_Z = -BOX_LENGTH_M / 2 + CELL_Z * (np.arange(NZ) + 0.5)
_GX, _GZ = np.meshgrid(CENTRES_X, CENTRES_Z, indexing="ij")
_HALF_X = -BOX_WIDTH_M / 2 + np.arange(2 * NX + 1) * CELL_X / 2
_HALF_Z = -BOX_LENGTH_M / 2 + np.arange(2 * NZ + 1) * CELL_Z / 2
GROW = 0.5 * float(np.hypot(CELL_X, CELL_Z))
OVERLAP_M = 0.005
"""Overlap allowed between a new object's bounding box and a placed one's (the feasibility rule of issue 14)."""
SINK_M = 0.004
"""How far :func:`resting_bottom` lets a new box sink into the top of one under it (under :data:`OVERLAP_M`)."""
CORE_SHRINK = 0.5 * float(np.hypot(CELL_X, CELL_Z)) - OVERLAP_M
"""Footprints shrink by this before they mark the core map: cells a box covers by more than the allowed overlap."""
_COLUMNS = np.arange(NZ, dtype=np.int8)
_SIGNS = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])


@dataclass(frozen=True, slots=True)
class PlacedObject:
    """One object in the box: type, origin position (box frame, m) and object->box rotation."""

    object: str
    position: np.ndarray
    rotation: np.ndarray
    centre: np.ndarray
    """Bounding-box centre in the box frame."""
    half: np.ndarray
    """Half sizes along the mesh axes."""

    def corners(self) -> np.ndarray:
        """``(8, 3)`` corners of the bounding box in the box frame."""
        out: np.ndarray = self.centre + (_SIGNS * (2 * self.half)) @ self.rotation.T
        return out

    @property
    def top(self) -> float:
        return float(self.corners()[:, 1].max())

    @property
    def bottom(self) -> float:
        return float(self.corners()[:, 1].min())


def place(geom: ObjectGeometry, position: Any, rotation: Any) -> PlacedObject:
    """The bounding box of an object whose origin is at ``position`` with object->box ``rotation``."""
    r = np.asarray(rotation, dtype=float)
    p = np.asarray(position, dtype=float)
    centre = p + r @ np.asarray(geom.centre_local_m)
    return PlacedObject(geom.object, p, r, centre, np.asarray(geom.extents_m) / 2)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of 2-D points, Andrew's monotone chain."""
    pts = sorted(map(tuple, points))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, ...]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def footprint_mask(obj: PlacedObject, grow: float = GROW) -> np.ndarray:
    """Cells whose centre lies within ``grow`` of the object's footprint (its corners seen from above).

    The footprint of a box seen from above is the zonotope spanned by the horizontal parts of its three axes,
    so its edges are normal to the valid separating axes of :func:`footprint_axes` (2-4) and the offset polygon
    is ``|u . (q - c)| <= radius_u + grow`` on each of them: one vectorised test per axis instead of a hull."""
    return _mask(footprint_axes([obj]), grow)


def _mask(axes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], grow: float) -> np.ndarray:
    """:func:`footprint_mask` of the one box whose :func:`footprint_axes` are ``axes``."""
    u, radius, c, _ = axes
    valid = np.isfinite(radius[0, 2:])
    if int(valid.sum()) < 2:  # a footprint with no area (no real object): like a hull of fewer than 3 points
        return np.zeros((NX, NZ), dtype=bool)
    dx, dz = _GX - c[0, 0], _GZ - c[0, 1]
    mask = np.ones((NX, NZ), dtype=bool)
    for a in np.flatnonzero(valid) + 2:
        mask &= np.abs(dx * u[0, a, 0] + dz * u[0, a, 1]) <= radius[0, a] + grow
    return mask


@dataclass
class BoxState:
    """The box before a placement. ``heights[i, j]`` is the fill height (m) of cell ``i`` along x, ``j`` along z."""

    placed: list[PlacedObject] = field(default_factory=list)
    heights: np.ndarray = field(default_factory=lambda: np.zeros((NX, NZ)))
    core: np.ndarray = field(default_factory=lambda: np.zeros((NX, NZ)))
    """Like ``heights`` with footprints shrunk (:data:`CORE_SHRINK`) instead of grown: a close, optimistic
    estimate of where a box would rest, which :func:`resting_bottom` then makes exact."""

    def add(self, obj: PlacedObject) -> None:
        """Put an object in the box and raise the height maps under it (its separating axes are appended to
        :attr:`axes`: a state is built one object at a time)."""
        row = footprint_axes([obj])
        axes, rest = self.axes, self.resting
        nearest = self.nearest_sq if self.placed else None
        faces = self.raw_faces
        self.placed.append(obj)
        mask = _mask(row, GROW)
        if mask.any():
            self.heights[mask] = np.maximum(self.heights[mask], row[3][0])
        core = _mask(row, -CORE_SHRINK)
        if core.any():
            self.core[core] = np.maximum(self.core[core], row[3][0])
        self.__dict__.pop("_cache", None)
        self.__dict__["_axes"] = tuple(np.concatenate([a, b]) for a, b in zip(axes, row, strict=True))
        self.__dict__["_resting"] = rest.joined(RestingAxes(row))
        own = _centre_sq(obj)
        self.__dict__["_nearest"] = (len(self.placed), own if nearest is None else np.minimum(nearest, own))
        self.__dict__["_raw_faces"] = (*faces, raw_face(obj.rotation))

    def cached(self, name: str, build: Callable[[BoxState], Any]) -> Any:
        """``build(self)``, computed once per state: what every suggestion on this box shares (cleared by
        :meth:`add`)."""
        cache = self.__dict__.setdefault("_cache", {})
        if cache.get("n") != len(self.placed):
            cache.clear()
            cache["n"] = len(self.placed)
        if name not in cache:
            cache[name] = build(self)
        return cache[name]

    def copy(self) -> BoxState:
        """An independent state with the same objects (what :meth:`cached` built is not carried over)."""
        out = BoxState(list(self.placed), self.heights.copy(), self.core.copy())
        axes = self.__dict__.get("_axes")
        if axes is not None and len(axes[3]) == len(self.placed):
            out.__dict__["_axes"] = axes  # arrays never written in place: :meth:`add` concatenates
        rest = self.__dict__.get("_resting")
        if rest is not None and rest.n == len(self.placed):
            out.__dict__["_resting"] = rest
        nearest = self.__dict__.get("_nearest")
        if nearest is not None and nearest[0] == len(self.placed):
            out.__dict__["_nearest"] = nearest  # never written in place either
        faces = self.__dict__.get("_raw_faces")
        if faces is not None and len(faces) == len(self.placed):
            out.__dict__["_raw_faces"] = faces  # a tuple
        return out

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`footprint_axes` of the placed boxes: grown by :meth:`add`, rebuilt if ``placed`` was changed
        another way."""
        found: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = self.__dict__.get("_axes")
        if found is None or len(found[3]) != len(self.placed):
            found = footprint_axes(self.placed)
            self.__dict__["_axes"] = found
        return found

    @property
    def resting(self) -> RestingAxes:
        """:class:`RestingAxes` of the placed boxes: grown by :meth:`add` like :attr:`axes`."""
        found: RestingAxes | None = self.__dict__.get("_resting")
        if found is None or found.n != len(self.placed):
            found = RestingAxes(self.axes)
            self.__dict__["_resting"] = found
        return found

    @property
    def nearest_sq(self) -> np.ndarray:
        """Squared distance (m^2) from every point of the half-cell grid (the footprint centres of
        ``packseq.placement.candidates``, ``(2 NX + 1, 2 NZ + 1)``) to the nearest placed box's centre (x, z):
        lowered by :meth:`add` like :attr:`axes`; needs an object in the box."""
        found: tuple[int, np.ndarray] | None = self.__dict__.get("_nearest")
        if found is None or found[0] != len(self.placed):
            grid = _centre_sq(self.placed[0])
            for p in self.placed[1:]:
                np.minimum(grid, _centre_sq(p), out=grid)
            found = self.__dict__["_nearest"] = (len(self.placed), grid)
        return found[1]

    @property
    def raw_faces(self) -> tuple[str, ...]:
        """The raw face (``faces.raw_face``) each placed object rests on, in order: what a face model reads of
        the box, kept by :meth:`add` like :attr:`axes`."""
        found: tuple[str, ...] | None = self.__dict__.get("_raw_faces")
        if found is None or len(found) != len(self.placed):
            found = self.__dict__["_raw_faces"] = tuple(raw_face(p.rotation) for p in self.placed)
        return found

    @property
    def fill_height(self) -> float:
        """Mean height over the floor (m)."""
        return float(self.heights.mean())

    def surface_under(self, obj: PlacedObject) -> float:
        """Highest placed top under an object's (ungrown) footprint; 0 on the bare floor."""
        mask = footprint_mask(obj, grow=0.0)
        return float(self.heights[mask].max()) if mask.any() else 0.0


def _centre_sq(obj: PlacedObject) -> np.ndarray:
    """Squared distance from every point of the half-cell grid to the object's centre (x, z)."""
    out: np.ndarray = (_HALF_X[:, None] - obj.centre[0]) ** 2 + (_HALF_Z - obj.centre[2]) ** 2
    return out


def obb_penetration(a: PlacedObject, b: PlacedObject) -> float:
    """How deep two bounding boxes overlap (m, 0 when they are apart): the least overlap over the 15 axes."""
    axes = [a.rotation[:, i] for i in range(3)] + [b.rotation[:, i] for i in range(3)]
    axes += [np.cross(a.rotation[:, i], b.rotation[:, j]) for i in range(3) for j in range(3)]
    d = b.centre - a.centre
    depth = np.inf
    for axis in axes:
        n = float(np.linalg.norm(axis))
        if n < 1e-9:
            continue
        u = axis / n
        ra = float(np.abs(a.rotation.T @ u) @ a.half)
        rb = float(np.abs(b.rotation.T @ u) @ b.half)
        overlap = ra + rb - abs(float(d @ u))
        if overlap <= 0:
            return 0.0
        depth = min(depth, overlap)
    return float(depth)


def max_penetration(a: PlacedObject, others: Sequence[PlacedObject]) -> float:
    """``max(obb_penetration(a, b) for b in others)`` in one vectorised pass (0 when ``others`` is empty)."""
    if not others:
        return 0.0
    return float(penetrations(a, others).max())


def penetrations(a: PlacedObject, others: Sequence[PlacedObject]) -> np.ndarray:
    """``obb_penetration(a, b)`` for every ``b`` of ``others`` (non-empty), vectorised."""
    rb = np.stack([b.rotation for b in others])  # (n, 3, 3), columns are b's axes
    hb = np.stack([b.half for b in others])  # (n, 3)
    d = np.stack([b.centre for b in others]) - a.centre  # (n, 3)
    ra_axes = np.broadcast_to(a.rotation.T, (len(others), 3, 3))  # rows: a's axes
    rb_axes = np.transpose(rb, (0, 2, 1))  # rows: b's axes
    cross = np.cross(ra_axes[:, :, None, :], rb_axes[:, None, :, :]).reshape(len(others), 9, 3)
    axes = np.concatenate([ra_axes, rb_axes, cross], axis=1)  # (n, 15, 3)
    norm = np.linalg.norm(axes, axis=2)
    valid = norm > 1e-9
    u = axes / np.where(valid, norm, 1.0)[:, :, None]
    proj_a = np.abs(u @ a.rotation) @ a.half  # (n, 15)
    proj_b = (np.abs(np.einsum("nkj,nji->nki", u, rb)) * hb[:, None, :]).sum(axis=2)
    overlap = proj_a + proj_b - np.abs(np.einsum("nkj,nj->nk", u, d))
    overlap = np.where(valid, overlap, np.inf)
    depth: np.ndarray = np.clip(overlap.min(axis=1), 0.0, None)
    return depth


def resting_bottom(placed: Sequence[PlacedObject], cx: float, cz: float, fx: float, fz: float) -> float:
    """The lowest bottom (m) of an axis-aligned box with footprint ``fx x fz`` centred at ``(cx, cz)`` that
    overlaps no placed box by more than :data:`OVERLAP_M` (one window of :func:`resting_bottoms`)."""
    return float(resting_bottoms(footprint_axes(placed), np.array([[cx, cz]]), fx, fz)[0])


def footprint_axes(placed: Sequence[PlacedObject]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`resting_bottoms` needs of the placed boxes: per box, the five horizontal separating axes
    (box x, box z and the horizontal normal of each of its three axes), its half extent along each, its centre
    (x, z) and its top. ``BoxState.axes`` caches it per state."""
    n = len(placed)
    axes = np.zeros((n, 5, 2))
    axes[:, 0] = [1.0, 0.0]
    axes[:, 1] = [0.0, 1.0]
    if n == 0:
        return axes, np.zeros((n, 5)), np.zeros((n, 2)), np.zeros(n)
    rot = np.stack([p.rotation for p in placed])  # (n, 3, 3); column k is axis k in the box frame
    half = np.stack([p.half for p in placed])
    flat = rot[:, [0, 2], :]  # (n, 2, 3): the horizontal part of each axis
    normal = np.stack([-flat[:, 1, :], flat[:, 0, :]], axis=1)  # perpendicular in the floor plane
    length = np.linalg.norm(normal, axis=1)  # (n, 3)
    ok = length > 1e-9
    axes[:, 2:] = np.where(ok[:, :, None], (normal / np.where(ok, length, 1.0)[:, None, :]).transpose(0, 2, 1), 0)
    # half extent of each box along each axis: sum_k |u . a_k| h_k over the horizontal parts of its axes
    radius = np.abs(np.einsum("nad,ndk->nak", axes, flat)) @ half[:, :, None]
    radius = radius[..., 0]
    radius[:, 2:][~ok] = np.inf  # no such axis: never separates
    centres = np.stack([p.centre[[0, 2]] for p in placed])
    tops = np.array([p.top for p in placed])
    return axes, radius, centres, tops


class RestingAxes:
    """What :func:`resting_grid` needs of a box state, prepared once per state (``BoxState.resting``).

    Box x and z are tested exactly as :func:`resting_bottoms` does. Of the three other horizontal separating
    axes of each placed box, those along box x or z (level boxes, set square to the walls) give exactly the test
    of box x or z again and those of a vertical axis never separate, so only the slanted ones remain: a band
    ``|d . u| < slack`` which, along a row of windows, holds on an open interval of columns found in closed form.
    """

    _PER_BOX = ("bx", "bz", "rx", "rz", "q", "qx", "sx", "sz", "s0", "tops")
    centre: np.ndarray

    def __init__(self, axes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]) -> None:
        u, radius, c, tops = axes
        self.bx, self.bz = c[:, 0].copy(), c[:, 1].copy()
        self.rx, self.rz = radius[:, 0].copy(), radius[:, 1].copy()
        ux, uz = u[:, 2:, 0].T, u[:, 2:, 1].T  # (3, n)
        slanted = (ux != 0) & (uz != 0) & np.isfinite(radius[:, 2:].T)
        # column j of a row at x is in the band when |P - x ux - cz_j uz| < slack, cz_j = z0 + j CELL_Z; per
        # unit of j (zero for an axis that is not slanted, whose half width is infinite):
        inv = np.where(slanted, 1.0 / np.where(slanted, CELL_Z * np.abs(uz), 1.0), 0.0)
        sign = np.sign(uz)
        self.q = sign * (self.bx * ux + self.bz * uz) * inv  # centre of the band at x = 0, z = 0
        self.qx = sign * ux * inv  # its shift per metre of x
        self.sx = np.abs(ux) * inv / 2  # its half width per metre of fx and fz, and the fixed part
        self.sz = np.abs(uz) * inv / 2
        self.s0 = np.where(slanted, (np.where(slanted, radius[:, 2:].T, 0.0) - OVERLAP_M) * inv, np.inf)
        self.tops = np.asarray(tops, dtype=float)
        self._finish()

    def _finish(self) -> None:
        """Boxes in order of falling top (a window rests on the first that blocks it), then the floor."""
        self.n = len(self.tops)
        order = np.argsort(-self.tops, kind="stable")
        for name in self._PER_BOX:
            a = getattr(self, name)
            setattr(self, name, a[..., order])
        self.slanted = bool(np.isfinite(self.s0).any())
        self.level = np.append(np.maximum(self.tops - SINK_M, 0.0), 0.0)
        if self.slanted:  # the band's centre (in columns, at z0 = 0) for a window centred at every half cell
            self.centre = self.q[:, None, :] - _HALF_X[:, None] * self.qx[:, None, :]  # (3, 2 NX + 1, n)

    def joined(self, other: RestingAxes) -> RestingAxes:
        """The boxes of both (``other``'s after this one's): a state grows one object at a time."""
        out = RestingAxes.__new__(RestingAxes)
        for name in self._PER_BOX:
            a, b = getattr(self, name), getattr(other, name)
            setattr(out, name, np.concatenate([a, b], axis=a.ndim - 1))
        out._finish()
        return out

    def grid(self, cx: np.ndarray, cz: np.ndarray, fx: float, fz: float) -> np.ndarray:
        """:func:`resting_grid` of this state."""
        mx, mz = len(cx), len(cz)
        if self.n == 0:
            return np.zeros((mx, mz))
        rows = np.abs(self.bx - cx[:, None]) < fx / 2 + self.rx - OVERLAP_M  # (mx, n)
        cols = np.abs(self.bz - cz[:, None]) < fz / 2 + self.rz - OVERLAP_M  # (mz, n): one run per box
        first = cols.argmax(axis=0)
        lo = first.astype(float)
        hi = (first + cols.sum(axis=0)).astype(float)
        if self.slanted:
            half = (fx * self.sx + fz * self.sz + self.s0)[:, None, :]  # (3, 1, n), inf where no band
            k = round(float(cx[0] + BOX_WIDTH_M / 2) / (CELL_X / 2))  # cx on the half cells k, k + 2, ...
            centre = self.centre[:, k : k + 2 * mx - 1 : 2]  # (3, mx, n)
            shift = cz[0] / CELL_Z
            low = centre - (half + (shift - 1.0))  # open bands: the first column strictly inside, less one
            high = centre + (half - shift)
            lo = np.maximum(lo, np.floor(np.maximum(np.maximum(low[0], low[1]), low[2])))
            hi = np.minimum(hi, np.ceil(np.minimum(np.minimum(high[0], high[1]), high[2])))
        else:
            lo = np.broadcast_to(lo, (mx, self.n))
        lo = np.maximum(np.minimum(lo, mz), 0.0)  # the run of columns [lo, hi) inside the row, in bytes (mz < 128)
        start_i = np.zeros((mx, self.n + 1), dtype=np.int8)  # and a last column for the floor
        start_i[:, :-1] = lo
        width_i = np.full((mx, self.n + 1), mz, dtype=np.int8)
        width_i[:, :-1] = np.where(rows, np.maximum(np.minimum(hi, mz) - lo, 0.0), 0.0)
        cover = (_COLUMNS[None, :mz, None] - start_i[:, None, :]).view(np.uint8) < width_i.view(np.uint8)[:, None, :]
        out: np.ndarray = self.level[cover.argmax(axis=2)]
        return out


def resting_grid(
    axes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], cx: np.ndarray, cz: np.ndarray, fx: float, fz: float
) -> np.ndarray:
    """:func:`resting_bottoms` for every centre of the grid ``cx`` x ``cz``, ``(len(cx), len(cz))``, where ``cx``
    and ``cz`` are the window centres of a footprint (``placement.candidates.layout``: one cell apart, on the
    half-cell grid). See :class:`RestingAxes`, which ``BoxState.resting`` keeps per state."""
    return RestingAxes(axes).grid(cx, cz, fx, fz)


def resting_bottoms(
    axes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], centres: np.ndarray, fx: float, fz: float
) -> np.ndarray:
    """The lowest feasible bottom (m) for axis-aligned footprints ``fx x fz`` at each of ``centres`` ``(m, 2)``.

    Exact on the bounding boxes: a placed box blocks a footprint when their footprints overlap by more than
    :data:`OVERLAP_M` on every horizontal separating axis (the overlap of a box with an infinitely tall one);
    the new box then rests on the floor or :data:`SINK_M` into the top of the highest blocking box. A box that
    does not block cannot overlap the new one by more than the allowance at any height.
    """
    u, radius, c, tops = axes
    if len(tops) == 0:
        return np.zeros(len(centres))
    own = np.abs(u[..., 0]) * (fx / 2) + np.abs(u[..., 1]) * (fz / 2)  # (n, 5)
    d = c[None, :, :] - centres[:, None, :]  # (m, n, 2)
    along = d[:, :, None, 0] * u[None, :, :, 0] + d[:, :, None, 1] * u[None, :, :, 1]  # (m, n, 5)
    overlap = own + radius - np.abs(along)
    blocking = overlap.min(axis=2) > OVERLAP_M  # (m, n)
    bottom = np.where(blocking, tops[None, :] - SINK_M, 0.0).max(axis=1)
    out: np.ndarray = np.maximum(bottom, 0.0)
    return out


@dataclass(frozen=True, slots=True)
class Step:
    """One placement with the box as it was just before it (teacher forcing: the person's own history)."""

    scene: str
    participant: int
    step: int
    object: str
    position: np.ndarray
    """Where the person put the object's origin (box frame, m)."""
    rotation: np.ndarray
    """Object->box rotation the person chose."""
    state: BoxState
    """The box before this placement (the person's earlier placements)."""
    translation: np.ndarray
    """The raw normalised translation as recorded."""


def scene_steps(scene: Any, geometries: Mapping[str, ObjectGeometry]) -> Iterator[Step]:
    """Every cleaned placement of a scene with the box state before it (states are independent copies)."""
    state = BoxState()
    for p in scene.placements:
        position = to_box_metres(p.place.translation)
        rotation = rotation_in_box(p.place.rotation)
        yield Step(
            scene.name,
            int(scene.participant),
            p.step,
            p.object,
            position,
            rotation,
            state.copy(),
            np.asarray(p.place.translation, dtype=float),
        )
        state.add(place(geometries[p.object], position, rotation))


def dataset_steps(scenes: Sequence[Any], geometries: Mapping[str, ObjectGeometry]) -> list[Step]:
    """:func:`scene_steps` of every scene."""
    return [s for scene in scenes for s in scene_steps(scene, geometries)]
