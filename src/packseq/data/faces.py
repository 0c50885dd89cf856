"""Object geometry in its own (mesh) frame and the resting face: which object axis points up in the box.

Sizes come from ``resources/object_attributes.json`` (``dimensions_mm``; each value names its source there:
the five DOPE-measured YCB boxes, judgements for the rest), scaled uniformly to the file's ``volume_cm3`` where
it has one (the VR asset's volume fitted to BoxED's scene-generation rule): unscaled, the judged sizes of one
scene's objects add up to more than the box (118% in the first scene), while scenes were drawn at 70-90%.
That file lists sizes in any axis order, so the
mesh axis each size belongs to is decided here, and said plainly:

* The *upright axis* is the mesh axis that points up when the object stands on the table at the start of a
  scene (``initial_objects.json``; every copy of an object starts in the same pose). It takes the object's
  height: index 1 of a DOPE size (DOPE lists y as the tall axis), index 2 of a judged size (written
  width, depth, height as the object naturally rests).
* The other two sizes go to the other two mesh axes in the order listed, unless exchanging them lowers the
  fit's loss below (footprints through the walls) by 30%: the order of the file is not the asset's axis order,
  and a wrong guess turns the footprint by 90 degrees. On the shared copy the cracker box, sugar box, banana and
  bread are exchanged: e.g. the cracker box's mesh x spans at most 66 mm (origins of one orientation range over
  all but 66 mm of the box width), where the listed order gave it 158 mm.
* The mesh origin (BoxED's place translation is the origin, not the centre) starts at the base of the upright
  axis when objects standing upright on the floor have their origin at under a quarter of their height
  (true of the YCB meshes, whose origin is on the bottom face), else at the centre of the bounding box; it is
  then fitted to the placements (:func:`fit_geometries`).

Faces. The raw face is the mesh axis closest to the box's up direction, with its sign (``"+z"`` ...). It is
named per object: the upright axis gives ``upright`` / ``upside down`` (the pose it had on the table, which
for a toothbrush or a pudding box is lying on its back); of the other two, the one with the smaller size up is
``on its side`` (resting on its broad face) and the larger ``on its edge`` (both ``on its side`` when they are
within 10%, as for a can). Both signs of a sideways axis share a name.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from packseq.errors import UnknownObjectError

__all__ = [
    "ObjectGeometry",
    "face_rotation",
    "fit_geometries",
    "footprint",
    "geometry",
    "quaternion",
    "raw_face",
    "yaw_difference",
    "yaw_of",
]


FACE_NAMES = ("upright", "upside down", "on its side", "on its edge")
AXES = "xyz"
RAW_FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
TIE = 0.10
"""Relative size difference under which two sideways sizes count as equal (one face name)."""


@dataclass(frozen=True, slots=True)
class ObjectGeometry:
    """One object type's bounding box in its mesh frame and how its faces are named."""

    object: str
    extents_m: tuple[float, float, float]
    """Bounding-box size along mesh x, y, z."""
    upright_axis: int
    upright_sign: int
    centre_local_m: tuple[float, float, float]
    """Bounding-box centre in the mesh frame (the origin is where BoxED's translation points)."""
    size_source: str

    def raw_face_name(self, raw: str) -> str:
        """Named class of a raw face like ``"-x"``."""
        axis, sign = AXES.index(raw[1]), (1 if raw[0] == "+" else -1)
        if axis == self.upright_axis:
            return "upright" if sign == self.upright_sign else "upside down"
        other = 3 - axis - self.upright_axis
        e, f = self.extents_m[axis], self.extents_m[other]
        if abs(e - f) <= TIE * max(e, f) or e < f:
            return "on its side"
        return "on its edge"

    @property
    def faces(self) -> tuple[str, ...]:
        """The named classes this object has, in FACE_NAMES order."""
        return _faces(self)

    def canonical_raw(self, face: str) -> str:
        """The raw face used to build a pose for a named face (the first raw face with that name)."""
        raw = _canonical(self).get(face)
        if raw is None:
            raise ValueError(f"{self.object}: no face {face!r}; expected one of {', '.join(self.faces)}")
        return raw

    def to_dict(self) -> dict[str, Any]:
        return {
            "extents_m": list(self.extents_m),
            "upright_axis": self.upright_axis,
            "upright_sign": self.upright_sign,
            "centre_local_m": list(self.centre_local_m),
            "size_source": self.size_source,
        }

    @classmethod
    def from_dict(cls, key: str, d: Mapping[str, Any]) -> ObjectGeometry:
        return cls(
            key,
            tuple(float(v) for v in d["extents_m"]),  # type: ignore[arg-type]
            int(d["upright_axis"]),
            int(d["upright_sign"]),
            tuple(float(v) for v in d["centre_local_m"]),  # type: ignore[arg-type]
            str(d["size_source"]),
        )


@lru_cache(maxsize=1024)
def _faces(g: ObjectGeometry) -> tuple[str, ...]:
    names = {g.raw_face_name(r) for r in RAW_FACES}
    return tuple(n for n in FACE_NAMES if n in names)


@lru_cache(maxsize=1024)
def _canonical(g: ObjectGeometry) -> dict[str, str]:
    out: dict[str, str] = {}
    for raw in RAW_FACES:
        out.setdefault(g.raw_face_name(raw), raw)
    return out


@lru_cache(maxsize=1)
def _attribute_sizes() -> dict[str, tuple[list[float], str]]:
    """Sizes scaled to the fitted VR-asset volume where the attribute file has one (see the module docstring)."""
    text = resources.files("packseq.resources").joinpath("object_attributes.json").read_text(encoding="utf-8")
    doc = json.loads(text)
    out = {}
    for o in doc["objects"]:
        dims, source = list(o["dimensions_mm"]["value"]), o["dimensions_mm"]["source"]
        if "volume_cm3" in o:
            scale = (o["volume_cm3"]["value"] * 1000.0 / float(np.prod(dims))) ** (1 / 3)
            dims = [d * scale for d in dims]
            source = f"{source}; scaled by {scale:.2f} to volume_cm3 ({o['volume_cm3']['source']})"
        out[o["name"]] = (dims, source)
    return out


def raw_face(rotation_box: Any) -> str:
    """The mesh axis (with sign) closest to the box's up direction, for an object->box rotation."""
    up = np.asarray(rotation_box, dtype=float)[1].tolist()  # three floats: plain Python beats numpy calls
    size = [abs(v) for v in up]
    axis = size.index(max(size))  # the first of equal ones, as argmax
    return ("+" if up[axis] >= 0 else "-") + AXES[axis]


def geometry(key: str, *, upright: str = "+y", base_origin: bool = False) -> ObjectGeometry:
    """The geometry of ``key`` given its upright raw face and where its mesh origin is."""
    sizes = _attribute_sizes()
    if key not in sizes:
        raise UnknownObjectError(key, where="object attributes (resources/object_attributes.json)")
    dims, source = sizes[key]
    height_index = 1 if source.startswith("dope-bbox") else 2
    height = dims[height_index] / 1000.0
    rest = [d / 1000.0 for i, d in enumerate(dims) if i != height_index]
    axis, sign = AXES.index(upright[1]), (1 if upright[0] == "+" else -1)
    extents = [0.0, 0.0, 0.0]
    extents[axis] = height
    for a, size in zip([a for a in range(3) if a != axis], rest, strict=True):
        extents[a] = size
    centre = [0.0, 0.0, 0.0]
    if base_origin:
        centre[axis] = sign * height / 2
    return ObjectGeometry(key, tuple(extents), axis, sign, tuple(centre), source)  # type: ignore[arg-type]


def fit_geometries(scenes: Iterable[Any]) -> dict[str, ObjectGeometry]:
    """Geometry of every object type in ``scenes`` (Dataset scenes): upright axis and mesh origin from the data.

    The upright face is the most common raw face of the start poses. The bounding-box centre in the mesh
    frame (``c``) is fitted per type so that the boxes of the recorded placements rest on or above the floor
    (a 10% pinball loss on the bottom height) and inside the walls (a hinge on the footprint), starting from
    the base/centre rule above. Some mesh origins lie far from the object (the racquetball's 13 cm above the
    ball, the tomato soup can's 9 cm to one side on the shared copy), which is what most place translations
    outside the box frame are.
    """
    from collections import Counter

    from scipy.optimize import minimize

    from packseq.data.boxframe import HALF, rotation_in_box, to_box_metres

    start: dict[str, Counter[str]] = {}
    first_heights: dict[str, list[tuple[str, float]]] = {}
    poses: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for scene in scenes:
        for initial in scene.initial:
            start.setdefault(initial.object, Counter())[raw_face(rotation_in_box(initial.pose.rotation))] += 1
        for i, p in enumerate(scene.placements):
            position, rotation = to_box_metres(p.place.translation), rotation_in_box(p.place.rotation)
            poses.setdefault(p.object, []).append((position, rotation))
            if i == 0:
                first_heights.setdefault(p.object, []).append((raw_face(rotation), float(position[1])))
    out: dict[str, ObjectGeometry] = {}
    for key in sorted(set(start) | set(poses)):
        up = start[key].most_common(1)[0][0] if key in start else "+y"
        plain = geometry(key, upright=up)
        heights = [h for f, h in first_heights.get(key, []) if f == up]
        base = bool(heights) and float(np.median(heights)) < 0.25 * plain.extents_m[plain.upright_axis]
        g = geometry(key, upright=up, base_origin=base)
        items = poses.get(key, [])
        if len(items) >= MIN_ORIGIN_FIT:
            pos, rot = np.array([a for a, _ in items]), np.array([b for _, b in items])
            fitted, loss = _fit_centre(g, pos, rot, HALF, minimize)
            swapped, swapped_loss = _fit_centre(_swap_sideways(g), pos, rot, HALF, minimize)
            g = swapped if swapped_loss < SWAP_GAIN * loss else fitted
        out[key] = g
    return out


MIN_ORIGIN_FIT = 10
"""Placements of a type needed to fit its mesh origin; fewer keep the base/centre rule."""

SWAP_GAIN = 0.7
"""The two sideways sizes are exchanged when that lowers the fit's loss (footprints through the walls) by at least
30%. On the shared copy the loss ratios are 0.09-0.54 for the four objects exchanged and 1.0 or more for all others."""


def _swap_sideways(g: ObjectGeometry) -> ObjectGeometry:
    """``g`` with the sizes of its two sideways mesh axes exchanged (the file lists them in no fixed axis order)."""
    a, b = (i for i in range(3) if i != g.upright_axis)
    e = list(g.extents_m)
    e[a], e[b] = e[b], e[a]
    source = f"{g.size_source}; sideways sizes exchanged to fit the walls (fit_geometries)"
    return ObjectGeometry(g.object, tuple(e), g.upright_axis, g.upright_sign, g.centre_local_m, source)  # type: ignore[arg-type]


def _fit_centre(
    g: ObjectGeometry, pos: np.ndarray, rot: np.ndarray, half: np.ndarray, minimize: Any
) -> tuple[ObjectGeometry, float]:
    e = np.asarray(g.extents_m) / 2
    hup, hx, hz = np.abs(rot[:, 1, :]) @ e, np.abs(rot[:, 0, :]) @ e, np.abs(rot[:, 2, :]) @ e

    def loss(c: np.ndarray) -> float:
        bottom = pos[:, 1] + rot[:, 1, :] @ c - hup
        pinball = np.where(bottom < 0, -0.9 * bottom, 0.1 * bottom).mean()
        cx, cz = pos[:, 0] + rot[:, 0, :] @ c, pos[:, 2] + rot[:, 2, :] @ c
        wall = np.maximum(0, np.abs(cx) + hx - half[0]).mean() + np.maximum(0, np.abs(cz) + hz - half[2]).mean()
        return float(pinball + wall)

    fit = minimize(loss, np.asarray(g.centre_local_m), method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-8})
    centre = tuple(round(float(v), 4) for v in fit.x)
    fitted = ObjectGeometry(g.object, g.extents_m, g.upright_axis, g.upright_sign, centre, g.size_source)  # type: ignore[arg-type]
    return fitted, float(fit.fun)


# --- poses from a face and a yaw -------------------------------------------------------------------------


def face_rotation(raw: str, yaw_rad: float) -> np.ndarray:
    """Object->box rotation resting on raw face ``raw`` (that mesh axis up), turned by ``yaw_rad`` about box y.

    At yaw 0 the next mesh axis (cyclically) points along box x.
    """
    a, s = AXES.index(raw[1]), (1 if raw[0] == "+" else -1)
    b, c = (a + 1) % 3, (a + 2) % 3
    r0 = np.zeros((3, 3))
    r0[:, a] = [0.0, s, 0.0]
    r0[:, b] = [1.0, 0.0, 0.0]
    r0[:, c] = np.cross(r0[:, a], r0[:, b])
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rotation: np.ndarray = ry @ r0
    return rotation


def yaw_of(rotation_box: Any) -> float:
    """Heading (radians, in [0, pi)) of the first sideways mesh axis of the up axis, modulo a half turn.

    Bounding boxes are symmetric under a half turn about the vertical, so yaw is compared modulo pi.
    """
    r = np.asarray(rotation_box, dtype=float)
    a = AXES.index(raw_face(r)[1])
    col = r[:, (a + 1) % 3]
    return float(math.atan2(-col[2], col[0]) % math.pi)


def yaw_difference(a: float, b: float) -> float:
    """Smallest angle between two yaws modulo pi, radians in [0, pi/2]."""
    d = abs(a - b) % math.pi
    return min(d, math.pi - d)


def footprint(geom: ObjectGeometry, raw: str, yaw_rad: float) -> tuple[float, float, float]:
    """Axis-aligned footprint (along box x, z) and height of the bounding box on ``raw`` turned by yaw."""
    a = AXES.index(raw[1])
    e = geom.extents_m
    eb, ec = e[(a + 1) % 3], e[(a + 2) % 3]
    c, s = abs(math.cos(yaw_rad)), abs(math.sin(yaw_rad))
    return c * eb + s * ec, s * eb + c * ec, e[a]


def quaternion(rotation: Any) -> list[float]:
    """``[x, y, z, w]`` of a rotation matrix (scipy's order)."""
    from scipy.spatial.transform import Rotation

    return [float(v) for v in Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_quat()]
