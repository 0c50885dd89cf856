"""Every pose an object could rest in on a height map, for one face and yaw: the shared search of all methods.

A candidate is a footprint window over the height-map cells (the axis-aligned footprint of the bounding box,
rounded up to whole cells, so it always lies inside the walls) resting on the highest cell under it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.faces import ObjectGeometry, face_rotation, footprint
from packseq.data.heightmap import CELL_X, CELL_Z, NX, NZ

HEIGHT_MARGIN_M = 0.02
"""A suggestion may stand this far above the rim (m): BoxED has no lid, and people's objects often stick out."""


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

    @property
    def top(self) -> np.ndarray:
        return self.surface + self.height

    @property
    def feasible(self) -> np.ndarray:
        return self.top <= BOX_HEIGHT_M + HEIGHT_MARGIN_M


def window(heights: np.ndarray, wx: int, wz: int) -> np.ndarray:
    """Max over every ``wx x wz`` window of the map (separable: rows, then columns)."""
    rows = sliding_window_view(heights, wx, axis=0).max(axis=-1)
    return sliding_window_view(rows, wz, axis=1).max(axis=-1)


def window_mean(heights: np.ndarray, wx: int, wz: int) -> np.ndarray:
    """Mean over every ``wx x wz`` window (summed-area table)."""
    c = np.zeros((heights.shape[0] + 1, heights.shape[1] + 1))
    c[1:, 1:] = heights.cumsum(0).cumsum(1)
    s = c[wx:, wz:] - c[:-wx, wz:] - c[wx:, :-wz] + c[:-wx, :-wz]
    return s / (wx * wz)


def candidates(geom: ObjectGeometry, raw: str, yaw: float, heights: np.ndarray) -> Candidates | None:
    """The candidates of one face and yaw, or ``None`` when the footprint does not fit in the box."""
    fx, fz, h = footprint(geom, raw, yaw)
    wx, wz = max(1, math.ceil(fx / CELL_X - 1e-9)), max(1, math.ceil(fz / CELL_Z - 1e-9))
    if wx > NX or wz > NZ:
        return None
    surface = window(heights, wx, wz)
    gap = surface - window_mean(heights, wx, wz)
    padded = np.pad(heights, 1, constant_values=BOX_HEIGHT_M)
    ring = window(padded, wx + 2, wz + 2)
    snug = np.clip(ring - surface, 0.0, 0.05)
    mx, mz = surface.shape
    cx = -BOX_WIDTH_M / 2 + (np.arange(mx) + wx / 2) * CELL_X
    cz = -BOX_LENGTH_M / 2 + (np.arange(mz) + wz / 2) * CELL_Z
    wall = np.minimum(
        (BOX_WIDTH_M / 2 - np.abs(cx) - fx / 2)[:, None], (BOX_LENGTH_M / 2 - np.abs(cz) - fz / 2)[None, :]
    ).clip(min=0.0)
    return Candidates(raw, yaw, face_rotation(raw, yaw), h, surface, cx, cz, gap, snug, wall)


def origin_of(geom: ObjectGeometry, rotation: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The mesh origin (what BoxED records) of a bounding box centred at ``centre`` with ``rotation``."""
    return centre - rotation @ np.asarray(geom.centre_local_m)
