"""The 24 objects as MuJoCo bodies: primitives sized from their bounding boxes, or a user's meshes.

Each object is built in its own mesh frame (the frame BoxED's place poses refer to), from its
:class:`~packseq.data.faces.ObjectGeometry`: the bounding box (``extents_m``) centred at ``centre_local_m``.
The primitive follows the object's shape class in the attribute file (``resources/object_attributes.json``):

============== ===================================================================================
shape          primitives (in the bounding box)
============== ===================================================================================
box            one box filling it (cracker, sugar and pudding boxes, egg carton, bread)
can            a cylinder along the upright axis, diameter the smaller sideways size
bottle         a box for the lower 75% of the height and a cylinder neck (diameter 40%) on top
cup            a cylinder of the smaller sideways size and a thin box handle on the remaining side
ball           a sphere of the smallest size
round fruit    an ellipsoid filling the box (apple, lemon, peach, pear, orange, plum, strawberry)
elongated      a box (toothbrush, toothpaste); the banana is an ellipsoid
============== ===================================================================================

Masses are the attribute file's ``mass_g`` (the YCB masses of object-facts.md for the YCB objects; judgements
for the four non-YCB ones), shared among an object's primitives by volume; MuJoCo derives the inertia.

A mesh folder (``--meshes DIR``) replaces the primitives by ``<id>.obj`` (``003.obj`` or ``003 cracker
box.obj``) in the mesh frame, metres; MuJoCo collides with its convex hull.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from packseq.data.faces import ObjectGeometry
from packseq.errors import InputError

__all__ = ["Part", "SimObject", "build_objects", "find_mesh", "load_obj", "mesh_object", "primitive_object"]


ELLIPSOID_OBJECTS = frozenset({"011 banana"})
"""Elongated objects drawn as an ellipsoid rather than a box."""


@dataclass(frozen=True, slots=True)
class Part:
    """One MuJoCo geom in the object's mesh frame."""

    kind: str
    """``box``, ``cylinder``, ``sphere``, ``ellipsoid`` or ``mesh``."""
    size: tuple[float, ...]
    """MuJoCo's ``size`` attribute (half sizes; radius and half length for a cylinder)."""
    pos: tuple[float, float, float]
    axis: int = 2
    """Mesh axis a cylinder runs along."""
    mesh: str | None = None

    @property
    def volume(self) -> float:
        s = self.size
        if self.kind == "box":
            return 8 * s[0] * s[1] * s[2]
        if self.kind == "cylinder":
            return math.pi * s[0] ** 2 * 2 * s[1]
        if self.kind == "sphere":
            return 4 / 3 * math.pi * s[0] ** 3
        if self.kind == "ellipsoid":
            return 4 / 3 * math.pi * s[0] * s[1] * s[2]
        return 0.0


@dataclass(frozen=True, slots=True)
class SimObject:
    """An object type as simulated: its geometry (for poses and the height map), parts, mass and fragility."""

    key: str
    geometry: ObjectGeometry
    parts: tuple[Part, ...]
    mass_kg: float
    fragility: int
    shape: str
    volume_m3: float
    mesh_file: str | None = None


def _along(axis: int, a: float, b: float, c: float) -> tuple[float, float, float]:
    """A vector with ``a`` on ``axis`` and ``b``, ``c`` on the other two axes (in order)."""
    out = [0.0, 0.0, 0.0]
    others = [i for i in range(3) if i != axis]
    out[axis], out[others[0]], out[others[1]] = a, b, c
    return (out[0], out[1], out[2])


def primitive_object(geom: ObjectGeometry, *, shape: str, mass_kg: float, fragility: int) -> SimObject:
    """The primitive composition of one object (see the module docstring)."""
    e = np.asarray(geom.extents_m, dtype=float)
    c = np.asarray(geom.centre_local_m, dtype=float)
    up, sign = geom.upright_axis, geom.upright_sign
    side = [i for i in range(3) if i != up]
    small, large = sorted(side, key=lambda i: e[i])
    parts: list[Part]
    kind = "ellipsoid" if geom.object in ELLIPSOID_OBJECTS else shape
    if kind in ("box", "elongated"):
        parts = [Part("box", tuple(e / 2), tuple(c))]
    elif kind in ("round fruit", "ellipsoid"):
        parts = [Part("ellipsoid", tuple(e / 2), tuple(c))]
    elif kind == "ball":
        parts = [Part("sphere", (float(e.min()) / 2,), tuple(c))]
    elif kind == "can":
        parts = [Part("cylinder", (float(e[small]) / 2, float(e[up]) / 2), tuple(c), axis=up)]
    elif kind == "bottle":
        h = float(e[up])
        body = e.copy()
        body[up] = 0.75 * h
        body_c = c.copy()
        body_c[up] -= sign * 0.125 * h
        neck_c = c.copy()
        neck_c[up] += sign * 0.375 * h
        parts = [
            Part("box", tuple(body / 2), tuple(body_c)),
            Part("cylinder", (0.2 * float(e[small]), 0.125 * h), tuple(neck_c), axis=up),
        ]
    elif kind == "cup":
        r = float(e[small]) / 2
        spare = float(e[large]) - 2 * r
        cup_c = c.copy()
        cup_c[large] -= spare / 2
        parts = [Part("cylinder", (r, float(e[up]) / 2), tuple(cup_c), axis=up)]
        if spare > 0.004:
            handle_c = c.copy()
            handle_c[large] += float(e[large]) / 2 - spare / 2
            handle = np.zeros(3)
            handle[up], handle[large], handle[small] = 0.3 * e[up], spare / 2, 0.006
            parts.append(Part("box", tuple(handle), tuple(handle_c)))
    else:
        parts = [Part("box", tuple(e / 2), tuple(c))]
    parts = [
        Part(p.kind, tuple(float(v) for v in p.size), (float(p.pos[0]), float(p.pos[1]), float(p.pos[2])), p.axis)
        for p in parts
    ]
    volume = sum(p.volume for p in parts)
    return SimObject(geom.object, geom, tuple(parts), mass_kg, fragility, shape, volume)


def load_obj(path: Path) -> tuple[np.ndarray, int]:
    """Vertices ``(n, 3)`` and face count of a Wavefront .obj; a file MuJoCo could not use raises InputError."""
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--meshes: cannot read {path} ({getattr(exc, 'strerror', None) or exc})") from None
    vertices: list[list[float]] = []
    faces = 0
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "v":
            try:
                xyz = [float(v) for v in fields[1:4]]
            except ValueError:
                xyz = []
            if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                raise InputError(f"--meshes: {path} line {number}: a vertex needs three finite numbers, got {line!r}")
            vertices.append(xyz)
        elif fields[0] == "f":
            faces += 1
    if len(vertices) < 4 or faces < 1:
        raise InputError(f"--meshes: {path} has {len(vertices)} vertices and {faces} faces; a solid needs 4 and 1")
    v = np.asarray(vertices)
    spread = v - v.mean(axis=0)
    if np.linalg.matrix_rank(spread, tol=1e-6) < 3:
        raise InputError(f"--meshes: {path} is flat (its vertices lie in a plane); a solid is needed")
    return v, faces


def find_mesh(folder: Path, key: str) -> Path:
    """``<folder>/<id>.obj`` or ``<folder>/<key>.obj`` for a catalogue key like ``"003 cracker box"``."""
    for name in (f"{key.split(' ', 1)[0]}.obj", f"{key}.obj"):
        if (folder / name).is_file():
            return folder / name
    raise InputError(f"--meshes: {folder} has no mesh for {key!r}; expected {key.split(' ', 1)[0]}.obj")


def mesh_object(geom: ObjectGeometry, path: Path, *, shape: str, mass_kg: float, fragility: int) -> SimObject:
    """An object drawn from a mesh file: its bounding box replaces the geometry's sizes and centre."""
    v, _ = load_obj(path)
    lo, hi = v.min(axis=0), v.max(axis=0)
    extents = tuple(float(x) for x in hi - lo)
    centre = tuple(float(x) for x in (hi + lo) / 2)
    g = ObjectGeometry(geom.object, extents, geom.upright_axis, geom.upright_sign, centre, f"mesh {path.name}")  # type: ignore[arg-type]
    # volume of the convex hull is what MuJoCo simulates; the bounding box bounds it from above
    try:
        from scipy.spatial import ConvexHull

        volume = float(ConvexHull(v).volume)
    except Exception:
        volume = float(np.prod(hi - lo))
    part = Part("mesh", (), (0.0, 0.0, 0.0), mesh=geom.object)
    return SimObject(geom.object, g, (part,), mass_kg, fragility, shape, volume, str(path))


def build_objects(
    keys: Sequence[str], geometries: Mapping[str, ObjectGeometry], meshes: Path | None = None
) -> dict[str, SimObject]:
    """The :class:`SimObject` of every distinct key (attributes from the shipped attribute file)."""
    from packseq.catalogue.attributes import load_attributes
    from packseq.data.faces import geometry

    table = load_attributes()
    out: dict[str, SimObject] = {}
    for key in dict.fromkeys(keys):
        attrs = table[key]  # UnknownObjectError for a name the attribute file does not know
        geom = geometries.get(key) or geometry(key)
        if meshes is not None:
            out[key] = mesh_object(
                geom, find_mesh(meshes, key), shape=attrs.shape, mass_kg=attrs.mass_g / 1000, fragility=attrs.fragility
            )
        else:
            out[key] = primitive_object(geom, shape=attrs.shape, mass_kg=attrs.mass_g / 1000, fragility=attrs.fragility)
    return out
