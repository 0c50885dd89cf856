"""Where things are in the world: object sizes, the box's estimated pose, the table's estimated extent.

BoxED records object poses in the world but the box only through the normalised place translations.
On the real data the last trajectory sample of each placed object is, within 3 mm (residual SD),
``origin + BOX_TO_WORLD @ box_metres(place)``: the box's width axis runs along world -z, its length along
world +x, its height along world +y. The rotation is fixed; the origin (centre of the box floor) is
estimated per scene as the median over its placements.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from packseq.data.export import BOX_INNER_M, box_frame_metres

if TYPE_CHECKING:
    from packseq.data.scene import Placement, Scene

__all__ = ["box_half_sizes_world", "box_origin", "object_size_m", "table_extent"]


BOX_TO_WORLD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Box-frame metres (x width, y height, z length) to world axes (fitted on the 207-scene copy)."""
DEFAULT_BOX_ORIGIN = np.array([2.1825, 0.7233, -0.6688])
"""The fitted centre of the box floor in the world, for a scene with no placement to estimate it from."""
DEFAULT_SIZE_M = 0.06


@functools.lru_cache(maxsize=64)
def object_size_m(key: str) -> tuple[float, float, float]:
    """Bounding-box sides in metres (from the packaged object attributes; a 6 cm cube if unknown)."""
    from packseq.catalogue.attributes import load_attributes

    table = load_attributes()
    name = table.key(key)
    if name is None:
        return (DEFAULT_SIZE_M,) * 3
    a, b, c = table.objects[name].dimensions_mm
    return (a / 1000.0, b / 1000.0, c / 1000.0)


def box_origin(placements: Sequence[Placement]) -> np.ndarray:
    """The world position of the centre of the box floor, estimated from where the objects ended up."""
    if not placements:
        return DEFAULT_BOX_ORIGIN.copy()
    end = np.array([p.trajectory.translations[-1] for p in placements])
    local = box_frame_metres(np.array([p.place.translation for p in placements])) @ BOX_TO_WORLD.T
    return np.median(end - local, axis=0)


def box_half_sizes_world() -> np.ndarray:
    """Half the box's inner size along the world axes."""
    width, length, height = BOX_INNER_M
    return np.abs(BOX_TO_WORLD @ np.array([width, height, length])) / 2


def table_extent(scene: Scene, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(centre, half_sizes)`` of a thin slab under the initial objects and the box (an estimate)."""
    points = [origin + box_half_sizes_world() * s for s in ([1, 0, 1], [-1, 0, -1])]
    points += [o.pose.translation for o in scene.initial]
    pts = np.array(points)
    top = min(float(origin[1]), float(pts[:, 1].min()))
    lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
    centre = np.array([(lo[0] + hi[0]) / 2, top - 0.01, (lo[2] + hi[2]) / 2])
    half = np.array([(hi[0] - lo[0]) / 2, 0.01, (hi[2] - lo[2]) / 2])
    return centre, half
