"""How each object was turned when it was put down (thesis Figure 4.12): one segment per placement, in three
dials, the rotation about X, about Y (up) and about Z.

Convention. ``place.rotation`` is the 3x3 matrix Unity recorded, world frame, mapping object coordinates to
world coordinates. Unity's world is left-handed with Y up; the matrix is used as recorded (no change of
handedness), so angles are exactly what Unity's own Euler angles (``transform.eulerAngles``) would show:
the intrinsic Y-X-Z sequence, ``R = Ry(y) @ Rx(x) @ Rz(z)``, from
``scipy.spatial.transform.Rotation.from_matrix(R).as_euler("YXZ", degrees=True)``; Y in (-180, 180],
X in [-90, 90], Z in (-180, 180]. A positive angle turns clockwise seen from the positive end of its axis
(the left-hand rule), and the dials are drawn clockwise from the right to match; X, in [-90, 90], on a half circle.

Reference. By default (``reference="initial"``) the rotation is taken relative to the object's pose on the
table when the scene started (``R_place @ R_initial.T``, a rotation about world axes): in BoxED that start
pose is the same for every copy of an object in every scene, the object standing as its model was built.
Without it, most YCB meshes carry Unity's -90 degree X turn from Z-up to Y-up, which puts the Y-X-Z
decomposition next to gimbal lock (X = -90) and spreads one turn about the vertical arbitrarily over Y and Z.
Relative to the start pose an object set down upright and turned shows as a clean rotation about Y.
``reference="world"`` decomposes the recorded matrix itself.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame
from packseq.plots._objects import label, parse_objects, placements_by_object

__all__ = ["OrientationsDisplay", "circular_stats", "degree_label", "euler_yxz"]


AXES = ("X", "Y", "Z")
REFERENCES = ("initial", "world")
TICKS = (0, 45, 90, 135, 180, -135, -90, -45)
HALF_TICKS = (-90, -45, 0, 45, 90)
"""X of the Y-X-Z decomposition lies in [-90, 90]: drawn on the right half circle."""
COLOURS = (style.OKABE_ITO["blue"], style.OKABE_ITO["vermillion"], style.OKABE_ITO["bluish green"])
"""Okabe & Ito blue, vermillion, bluish green: dark enough to stay visible at a low opacity."""
MIN_ALPHA = 0.25
"""Each segment's opacity is ``12 / n`` clipped to [MIN_ALPHA, 0.8]: a dense fan still shows every colour."""


def degree_label(angle: float) -> str:
    """Signed degrees, one style for every tick: ``+45°``, ``−90°`` (a true minus), ``0°`` and ``180°``."""
    value = round(angle)
    if value in (0, 180, -180):
        return f"{abs(value)}°"
    return f"+{value}°" if value > 0 else f"\u2212{-value}°"


def euler_yxz(rotations: np.ndarray) -> np.ndarray:
    """``(n, 3, 3)`` rotation matrices -> ``(n, 3)`` Unity Euler angles in degrees, columns (X, Y, Z)."""
    from scipy.spatial.transform import Rotation

    mats = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    if len(mats) == 0:
        return np.zeros((0, 3))
    with warnings.catch_warnings():  # at gimbal lock scipy sets Z to 0, which is a valid decomposition
        warnings.simplefilter("ignore", UserWarning)
        y, x, z = Rotation.from_matrix(mats).as_euler("YXZ", degrees=True).T
    return np.column_stack([x, y, z])


def circular_stats(angles_deg: np.ndarray) -> tuple[float, float]:
    """Circular mean (degrees) and mean resultant length (0 = spread all round, 1 = all the same angle)."""
    a = np.radians(np.asarray(angles_deg, dtype=float))
    if a.size == 0:
        return float("nan"), float("nan")
    c, s = np.cos(a).mean(), np.sin(a).mean()
    return float(np.degrees(np.arctan2(s, c))), float(np.hypot(c, s))


DIAL_CENTRES = (0.0, 2.95, 5.75)
"""Centres of the X (half), Y and Z dials, in dial radii: room for the tick labels between them."""


def _dials(ax: Any, angles: np.ndarray, means: np.ndarray, lengths: np.ndarray) -> None:
    """The three dials of one object side by side in one plain axes: X (a half circle), Y (up) and Z.

    Plain axes with three dials lay out many times faster than three polar projections per object. Angles turn
    clockwise from the right (positive = clockwise, as the left-hand rule looks from the axis's positive end).
    Every artist but the panel title is kept out of the layout: the limits hold the tick labels.
    """
    from matplotlib.collections import LineCollection

    def point(deg: Any, r: float = 1.0, cx: float = 0.0) -> tuple[Any, Any]:
        rad = np.radians(deg)
        return cx + r * np.cos(rad), -r * np.sin(rad)

    rings, spokes, texts = [], [], []
    for j, axis_name in enumerate(AXES):
        half = axis_name == "X"
        cx = DIAL_CENTRES[j]
        ring = np.linspace(-90, 90, 91) if half else np.linspace(-180, 180, 181)
        rings.append(np.column_stack(point(ring, cx=cx)))
        if half:
            rings.append(np.array([[cx, -1.0], [cx, 1.0]]))
        ticks = HALF_TICKS if half else TICKS
        spokes += [[(cx, 0.0), point(t, cx=cx)] for t in ticks]
        for t in ticks[::2]:  # every 90 degrees; the 45-degree spokes stay unlabelled
            x, y = point(t, 1.2, cx)
            texts.append((x, y, degree_label(t), 7, "#444444"))
        name = f"about {axis_name}" + (" (up)" if axis_name == "Y" else "")
        texts.append((cx + (0.5 if half else 0.0), -1.55, name, 8, "#222222"))
        values = np.asarray(angles[:, j], dtype=float)
        alpha = float(np.clip(12.0 / max(len(values), 1), MIN_ALPHA, 0.8))
        xs, ys = point(values, cx=cx)
        segments = np.stack([np.column_stack([np.full(len(xs), cx), np.zeros(len(xs))]), np.column_stack([xs, ys])], 1)
        ax.add_collection(LineCollection(list(segments), colors=COLOURS[j], alpha=alpha, linewidths=1.3, zorder=2))
        if np.isfinite(means[j]) and np.isfinite(lengths[j]):
            mx, my = point(means[j], lengths[j], cx)
            ax.add_collection(LineCollection([[(cx, 0.0), (mx, my)]], colors="#222222", linewidths=2.2, zorder=3))
    ax.add_collection(LineCollection(rings, colors="#bbbbbb", linewidths=0.8, zorder=1))
    ax.add_collection(LineCollection(spokes, colors="#e3e3e3", linewidths=0.6, zorder=0))
    for x, y, text, size, colour in texts:
        ax.text(x, y, text, ha="center", va="center", fontsize=size, color=colour).set_in_layout(False)
    for artist in ax.collections:
        artist.set_in_layout(False)
    ax.set_xlim(-0.3, DIAL_CENTRES[-1] + 1.45)
    ax.set_ylim(-1.75, 1.35)
    ax.set_aspect("equal", adjustable="box")
    ax.set_axis_off()


def _reference(scene: Any, key: str, fallback: dict[str, np.ndarray]) -> np.ndarray:
    for initial in getattr(scene, "initial", ()):
        if initial.object == key:
            return np.asarray(initial.pose.rotation, dtype=float)
    return fallback.get(key, np.eye(3))


class OrientationsDisplay(Display):
    """Figure 4.12. Data per object key, in panel order: ``angles_deg`` (``(n, 3)``, columns X, Y, Z),
    ``circular_mean_deg`` and ``resultant_length`` (per axis); ``reference`` (what the rotations are relative
    to); ``objects`` lists the keys, ``counts`` the placements per key."""

    def __init__(
        self,
        angles_deg: Mapping[str, Any],
        circular_mean_deg: Mapping[str, Any],
        resultant_length: Mapping[str, Any],
        *,
        reference: str = "given",
    ) -> None:
        if not angles_deg:
            raise InputError("no placements to plot")
        self.angles_deg = {k: np.asarray(v, dtype=float).reshape(-1, 3) for k, v in angles_deg.items()}
        self.circular_mean_deg = {k: np.asarray(circular_mean_deg[k], dtype=float) for k in self.angles_deg}
        self.resultant_length = {k: np.asarray(resultant_length[k], dtype=float) for k in self.angles_deg}
        self.reference = reference

    @property
    def objects(self) -> list[str]:
        """Object keys in panel order."""
        return list(self.angles_deg)

    @property
    def counts(self) -> dict[str, int]:
        """Placements per object key."""
        return {k: len(a) for k, a in self.angles_deg.items()}

    @classmethod
    def from_rotations(cls, rotations: Mapping[str, Any], *, reference: str = "given") -> OrientationsDisplay:
        """From ``{object key: (n, 3, 3) rotation matrices}`` (already relative to whatever reference)."""
        angles = {k: euler_yxz(v) for k, v in rotations.items()}
        stats = {k: [circular_stats(a[:, i]) for i in range(3)] for k, a in angles.items()}
        return cls(
            angles,
            {k: np.array([m for m, _ in v]) for k, v in stats.items()},
            {k: np.array([r for _, r in v]) for k, v in stats.items()},
            reference=reference,
        )

    @classmethod
    def from_dataset(
        cls, dataset: Any, *, objects: str | Sequence[str] | None = None, reference: str = "initial"
    ) -> OrientationsDisplay:
        """Cleaned placements of ``objects`` (all when ``None``); ``reference`` is ``"initial"`` or ``"world"``."""
        if reference not in REFERENCES:
            raise InputError(f"unknown rotation reference {reference!r}; expected one of {', '.join(REFERENCES)}")
        scenes = list(dataset)
        grouped = placements_by_object(scenes, parse_objects(objects))
        fallback: dict[str, np.ndarray] = {}
        if reference == "initial":
            for scene in scenes:
                for initial in getattr(scene, "initial", ()):
                    fallback.setdefault(initial.object, np.asarray(initial.pose.rotation, dtype=float))
        rotations = {}
        for key, items in grouped.items():
            mats = []
            for scene, placement in items:
                r = np.asarray(placement.place.rotation, dtype=float)
                mats.append(r @ _reference(scene, key, fallback).T if reference == "initial" else r)
            rotations[key] = np.array(mats)
        return cls.from_rotations(rotations, reference=reference)

    def _per_row(self) -> int:
        return 1 if len(self.objects) <= 4 else 3

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        per_row = self._per_row()
        rows = int(np.ceil(len(self.objects) / per_row))
        return (rows, per_row), (4.6 * per_row + 0.4, 1.95 * rows + 1.0)

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        flat = list(axes.flat)
        for ax, key in zip(flat, self.objects, strict=False):
            angles = self.angles_deg[key]
            _dials(ax, angles, self.circular_mean_deg[key], self.resultant_length[key])
            ax.set_title(f"{label(key)} (n={len(angles)})", fontsize=10, pad=2)
        for ax in flat[len(self.objects) :]:
            ax.set_visible(False)
        ref = {
            "initial": "relative to the pose on the table at the start",
            "world": "as recorded, world frame",
        }.get(self.reference, "")
        frame.title("Placement orientations: the rotation about each axis, one segment per placement")
        frame.footnote(
            "Unity Euler angles (intrinsic Y-X-Z, left-handed, Y up), degrees, positive = clockwise seen from the "
            "axis's positive end; X lies in [\u221290\u00b0, +90\u00b0], a half circle; black line: circular "
            f"mean, its length the concentration (1 = all alike){'; ' + ref if ref else ''}",
        )

    def summary(self) -> dict[str, Any]:
        """Per object and axis: count, circular mean (degrees) and mean resultant length."""
        return {
            "convention": "Unity Euler angles, intrinsic Y-X-Z (R = Ry Rx Rz), degrees, left-handed Y-up",
            "reference": self.reference,
            "objects": {
                k: {
                    "n": self.counts[k],
                    **{
                        a: {
                            "circular_mean_deg": float(self.circular_mean_deg[k][i]),
                            "resultant_length": float(self.resultant_length[k][i]),
                        }
                        for i, a in enumerate(AXES)
                    },
                }
                for k in self.objects
            },
        }
