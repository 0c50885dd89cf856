"""The box frame: BoxED's normalised place translations in metres, and place rotations relative to the box.

BoxED stores a place translation normalised to the box's inner size (index 0 and 2 in [-1, 1] across the
width and the length, index 1 in [0, 1] up the height) and a place rotation in Unity's world frame (Y up).
The box frame used here has its origin at the centre of the box floor, x along the width (index 0),
y up (index 1), z along the length (index 2), all in metres.

The box's pose in the world was found from the data, not assumed: a least-squares fit of the world-frame end
points of the object trajectories against the normalised place translations (every placement inside the box
frame, 207 scenes of the shared copy) gives ``world = BOX_ORIGIN_WORLD + BOX_ROTATION_WORLD @ box_metres`` with
scales 0.1723 / 0.1645 / 0.1135 m per unit (half width, height, half length of the published inner size:
0.1730 / 0.1638 / 0.1138) and a median residual of 8 mm. The box is turned 90 degrees about world Y: box x runs
along world -Z, box z along world +X. :func:`fit_box_pose` recomputes the fit.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "BoxPoseFit",
    "fit_box_pose",
    "out_of_frame_kind",
    "rotation_in_box",
    "rotation_in_world",
    "to_box_metres",
    "to_normalised",
    "world_to_box",
]


BOX_WIDTH_M = 0.345987
"""Inner size along box x (translation index 0); GitHub NunoDuarte/herb packingGame.py (object-facts.md)."""
BOX_HEIGHT_M = 0.1637639
"""Inner height along box y (index 1)."""
BOX_LENGTH_M = 0.227554
"""Inner size along box z (index 2)."""
BOX_SIZE_M = np.array([BOX_WIDTH_M, BOX_HEIGHT_M, BOX_LENGTH_M])
HALF = np.array([BOX_WIDTH_M / 2, BOX_HEIGHT_M, BOX_LENGTH_M / 2])
"""Metres per normalised unit, per axis."""

BOX_ROTATION_WORLD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Columns: the box's x, y, z axes in Unity world coordinates (box x = world -Z, box z = world +X)."""
BOX_ORIGIN_WORLD = np.array([2.1818, 0.7314, -0.6690])
"""Centre of the box floor in world coordinates (m), from the fit on the shared copy."""

FAR_MARGIN = 0.1
"""Normalised units beyond a wall within which a translation counts as 'on the rim' rather than outside."""


def to_box_metres(translation: Any) -> np.ndarray:
    """Normalised place translation(s) ``(..., 3)`` -> box-frame metres."""
    out: np.ndarray = np.asarray(translation, dtype=float) * HALF
    return out


def to_normalised(position_m: Any) -> np.ndarray:
    """Box-frame metres -> BoxED's normalised translation."""
    out: np.ndarray = np.asarray(position_m, dtype=float) / HALF
    return out


def rotation_in_box(world_rotation: Any) -> np.ndarray:
    """A world-frame rotation (object -> world) as object -> box frame."""
    out: np.ndarray = BOX_ROTATION_WORLD.T @ np.asarray(world_rotation, dtype=float)
    return out


def rotation_in_world(box_rotation: Any) -> np.ndarray:
    """Inverse of :func:`rotation_in_box`."""
    out: np.ndarray = BOX_ROTATION_WORLD @ np.asarray(box_rotation, dtype=float)
    return out


def world_to_box(points_world: Any) -> np.ndarray:
    """World points ``(..., 3)`` -> box-frame metres."""
    out: np.ndarray = (np.asarray(points_world, dtype=float) - BOX_ORIGIN_WORLD) @ BOX_ROTATION_WORLD
    return out


OUT_OF_FRAME_KINDS = {
    "above_rim": "inside the walls but above the box height (stacked or standing higher than the rim)",
    "below_floor": "below the floor (the object's origin sits under the floor, e.g. a mesh origin off-centre)",
    "on_rim": f"beyond a wall by at most {FAR_MARGIN} of the half size (leaning on or resting across the rim)",
    "outside": f"beyond a wall by more than {FAR_MARGIN} of the half size (put down outside the box)",
}


def out_of_frame_kind(translation: Any) -> str | None:
    """Why a normalised translation is outside BoxED's stated ranges, or ``None`` when it is inside."""
    t = np.asarray(translation, dtype=float)
    beyond = max(abs(t[0]), abs(t[2])) - 1.0
    if beyond > FAR_MARGIN:
        return "outside"
    if beyond > 0:
        return "on_rim"
    if t[1] > 1.0:
        return "above_rim"
    if t[1] < 0.0:
        return "below_floor"
    return None


@dataclass(frozen=True, slots=True)
class BoxPoseFit:
    """The world pose of the box fitted from trajectory end points; ``scale`` is metres per normalised unit."""

    origin_world: np.ndarray
    axes_world: np.ndarray
    """Rows: world direction of normalised x, y, z (unit vectors)."""
    scale: np.ndarray
    median_residual_m: float
    n: int


def fit_box_pose(pairs: Iterable[tuple[Any, Any]]) -> BoxPoseFit:
    """Fit ``world = origin + A @ normalised`` on ``(normalised place translation, world end point)`` pairs.

    Only translations inside the box frame are used; the columns of ``A`` give the box axes and scales.
    """
    t, w = [], []
    for tn, world in pairs:
        if out_of_frame_kind(tn) is None:
            t.append(np.asarray(tn, dtype=float))
            w.append(np.asarray(world, dtype=float))
    if len(t) < 4:
        raise ValueError("need at least 4 placements inside the box frame to fit the box pose")
    tt, ww = np.array(t), np.array(w)
    design = np.column_stack([tt, np.ones(len(tt))])
    coef, *_ = np.linalg.lstsq(design, ww, rcond=None)
    linear = coef[:3]  # rows: world displacement per normalised unit of x, y, z
    scale = np.linalg.norm(linear, axis=1)
    residual = np.linalg.norm(ww - design @ coef, axis=1)
    return BoxPoseFit(coef[3], linear / scale[:, None], scale, float(np.median(residual)), len(tt))
