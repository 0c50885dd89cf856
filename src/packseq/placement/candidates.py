"""Every pose an object could rest in on a height map, for one face and yaw: the shared search of all methods.

A candidate is a footprint window over the height-map cells (the axis-aligned footprint of the bounding box,
rounded up to whole cells, so it always lies inside the walls) resting on the highest cell under it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.faces import ObjectGeometry, face_rotation, footprint
from packseq.data.heightmap import _HALF_X, _HALF_Z, CELL_X, CELL_Z, NX, NZ

__all__ = ["TOP_LIMIT_M", "Candidates", "Layout", "candidates", "layout", "origin_of", "window", "window_mean"]


HEIGHT_MARGIN_M = 0.085
"""How far a suggestion may stand above the rim (m). BoxED's box has no lid and four objects are taller than it:
the bleach cleanser (24.6 cm after scaling), mustard bottle, cracker box and sugar box stand out of it when
upright, as 95%, 95%, 67% and 74% of their placements are. The margin lets the tallest stand upright on the floor
(8.2 cm above the rim) and no more; 7% of people's placements on the shared copy reach higher."""
TOP_LIMIT_M = BOX_HEIGHT_M + HEIGHT_MARGIN_M
"""Highest a suggestion's top may stand (m)."""


@dataclass(frozen=True, slots=True)
class Candidates:
    """All windows of one (face, yaw): surface under each, its centre, and the features the learned model scores."""

    raw: str
    yaw: float
    rotation: np.ndarray
    height: float
    surface: np.ndarray
    """``(mx, mz)`` highest placed top under each window."""
    cx: np.ndarray
    """``(mx,)`` footprint centre x of each window row."""
    cz: np.ndarray
    gap: np.ndarray
    """Mean empty height between the surface and the map under the window (wasted space), m."""
    snug: np.ndarray
    """How far the ring of cells round the window rises above the surface (0..0.05 m): contact with neighbours."""
    wall: np.ndarray
    """Distance from the footprint to the nearest wall, m."""
    kx: np.ndarray
    """Half-cell index of each window row's centre (see :data:`HALF_X`)."""
    kz: np.ndarray
    corner: np.ndarray
    """Distance from the footprint to the farther of its nearest side wall and nearest end wall, m: 0 in a corner."""

    @property
    def top(self) -> np.ndarray:
        return self.surface + self.height

    @property
    def feasible(self) -> np.ndarray:
        return self.top <= TOP_LIMIT_M


def _running_max(a: np.ndarray, w: int) -> np.ndarray:
    """Max over every run of ``w`` along axis 0 by doubling: about log2(w) array maxima."""
    n = a.shape[0] - w + 1
    out, span = a, 1
    while span * 2 <= w:  # out[i] = max(a[i : i + span])
        out = np.maximum(out[:-span], out[span:])
        span *= 2
    if span < w:
        out = np.maximum(out[:n], out[w - span : w - span + n])
    return out[:n]


def window(heights: np.ndarray, wx: int, wz: int) -> np.ndarray:
    """Max over every ``wx x wz`` window of the map (separable: rows, then columns)."""
    return _running_max(_running_max(heights, wx).T, wz).T


def window_mean(heights: np.ndarray, wx: int, wz: int) -> np.ndarray:
    """Mean over every ``wx x wz`` window (summed-area table)."""
    c = np.zeros((heights.shape[0] + 1, heights.shape[1] + 1))
    c[1:, 1:] = heights.cumsum(0).cumsum(1)
    s = c[wx:, wz:] - c[:-wx, wz:] - c[wx:, :-wz] + c[:-wx, :-wz]
    return s / (wx * wz)


@dataclass(frozen=True, slots=True)
class Layout:
    """What does not depend on the box state: window size, centres, wall distances, rotation."""

    wx: int
    wz: int
    height: float
    cx: np.ndarray
    cz: np.ndarray
    wall: np.ndarray
    rotation: np.ndarray
    kx: np.ndarray
    """Index of each window's centre x in :data:`HALF_X` (centres fall on half cells)."""
    kz: np.ndarray
    corner: np.ndarray


HALF_X = _HALF_X
"""Every x a footprint centre can have: the half-cell grid."""
HALF_Z = _HALF_Z


@lru_cache(maxsize=4096)
def layout(geom: ObjectGeometry, raw: str, yaw: float) -> Layout | None:
    """The state-free part of :func:`candidates` (cached: geometries are immutable)."""
    fx, fz, h = footprint(geom, raw, yaw)
    wx, wz = max(1, math.ceil(fx / CELL_X - 1e-9)), max(1, math.ceil(fz / CELL_Z - 1e-9))
    if wx > NX or wz > NZ:
        return None
    cx = -BOX_WIDTH_M / 2 + (np.arange(NX - wx + 1) + wx / 2) * CELL_X
    cz = -BOX_LENGTH_M / 2 + (np.arange(NZ - wz + 1) + wz / 2) * CELL_Z
    to_side = (BOX_WIDTH_M / 2 - np.abs(cx) - fx / 2)[:, None]
    to_end = (BOX_LENGTH_M / 2 - np.abs(cz) - fz / 2)[None, :]
    wall = np.minimum(to_side, to_end).clip(min=0.0)
    corner = np.maximum(to_side, to_end).clip(min=0.0)
    kx, kz = 2 * np.arange(len(cx)) + wx, 2 * np.arange(len(cz)) + wz
    for arr in (cx, cz, wall, kx, kz, corner):
        arr.flags.writeable = False
    return Layout(wx, wz, h, cx, cz, wall, face_rotation(raw, yaw), kx, kz, corner)


def _widen(runs: np.ndarray, w: int) -> np.ndarray:
    """Maxima over runs of ``w + 2`` along axis 0 from those over runs of ``w``: two overlapping runs cover one
    two longer (with the middle one too when ``w`` is 1)."""
    out = np.maximum(runs[:-2], runs[2:])
    if w == 1:
        out = np.maximum(out, runs[1:-1])
    return out


def _map(heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What every footprint size shares of one height map: its summed-area table (:func:`window_mean`) and the
    map inside walls as high as the box."""
    sat = np.zeros((heights.shape[0] + 1, heights.shape[1] + 1))
    sat[1:, 1:] = heights.cumsum(0).cumsum(1)
    padded = np.full((NX + 2, NZ + 2), BOX_HEIGHT_M)
    padded[1:-1, 1:-1] = heights
    return sat, padded


def candidates(
    geom: ObjectGeometry, raw: str, yaw: float, heights: np.ndarray, memo: dict | None = None
) -> Candidates | None:
    """The candidates of one face and yaw, or ``None`` when the footprint does not fit in the box.

    ``memo`` (a dict kept for one height map) shares the window maxima of footprints of the same size.
    """
    lay = layout(geom, raw, yaw)
    if lay is None:
        return None
    wx, wz = lay.wx, lay.wz
    found = memo.get((wx, wz)) if memo is not None else None
    if found is None:
        shared = memo.get("map") if memo is not None else None
        if shared is None:
            shared = _map(heights)
            if memo is not None:
                memo["map"] = shared
        sat, padded = shared
        inner = window(padded, wx, wz)  # the map's windows, ringed by those overlapping the walls
        surface = np.ascontiguousarray(inner[1 : NX - wx + 2, 1 : NZ - wz + 2])
        gap = surface - (sat[wx:, wz:] - sat[:-wx, wz:] - sat[wx:, :-wz] + sat[:-wx, :-wz]) / (wx * wz)
        snug = np.minimum(np.maximum(_widen(_widen(inner, wx).T, wz).T - surface, 0.0), 0.05)
        found = (surface, gap, snug)
        if memo is not None:
            memo[(wx, wz)] = found
    surface, gap, snug = found
    return Candidates(
        raw, yaw, lay.rotation, lay.height, surface, lay.cx, lay.cz, gap, snug, lay.wall, lay.kx, lay.kz, lay.corner
    )


def origin_of(geom: ObjectGeometry, rotation: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The mesh origin (what BoxED records) of a bounding box centred at ``centre`` with ``rotation``."""
    return centre - rotation @ np.asarray(geom.centre_local_m)
