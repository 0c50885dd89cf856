"""The MuJoCo scene: a table, the open box fixed on it, and one free body per object of an episode.

Frames. MuJoCo's world is Z-up; packseq's box frame (``packseq.data.boxframe``) is Y-up with its origin at the
centre of the box floor. The world here has the same origin, X = box x (width), Y = -box z (length),
Z = box y (up): ``world = TO_WORLD @ box``. Bodies have their origin at the object's mesh origin, so a body
pose is exactly a BoxED place pose.

Box. Inner size from object-facts.md (0.346 x 0.228 x 0.164 m), walls and floor of ``WALL_M`` (5 mm, single-wall
corrugated cardboard), fixed to the table (the box of BoxED does not move). The table is a plane under the
box floor.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.sim.objects import Part, SimObject

__all__ = ["TO_WORLD", "SimParams", "box_to_world", "scene_xml", "world_to_box"]


TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Box frame -> MuJoCo world (a proper rotation: box y up becomes world Z)."""

WALL_M = 0.005
"""Thickness of the box walls and floor (m)."""

PARK_Z = 2.0
"""Height (m) at which objects not yet placed wait, weightless and without contacts."""


@dataclass(frozen=True, slots=True)
class SimParams:
    """Physics and episode settings; docs/simulation.md says why each has its value."""

    timestep: float = 0.004
    """s. Contacts of 2 cm objects stay stable at 4 ms with the implicit-fast integrator."""
    cone: str = "elliptic"
    """Friction cone: elliptic with a high ``impratio`` stops the slow creep of resting objects that pyramidal
    cones allow (MuJoCo's advice for grasping and stacking); it also settles sooner, so costs less overall."""
    impratio: float = 10.0
    iterations: int = 20
    """Newton solver iterations per step (it converges in a few on resting stacks)."""
    friction: float = 0.5
    """Sliding friction of every contact (cardboard and plastic packaging on cardboard, about 0.3-0.6)."""
    torsional: float = 0.005
    rolling: float = 0.005
    """Rolling friction (m) of round objects, so fruit comes to rest as real fruit does instead of rolling on."""
    release_gap_m: float = 0.003
    """Height above its resting height at which an object is let go."""
    replay_release: str = "recorded"
    """Replays: ``recorded`` releases an object at its recorded pose, height included, moved the least to
    overlap nothing (``Simulator.cleared_position``); ``drop`` lowers it straight down from above everything
    at its recorded x, z (the release of planned poses)."""
    slide_m: float = 0.03
    """Replays: how far (x, z) a recorded release pose may slide at its height to clear an overlap."""
    overlap_m: float = 0.002
    """Replays: overlap (m) a recorded release pose may keep (the sizes are uncertain by a few mm)."""
    settle_speed: float = 0.02
    """m/s: quasi-static when no point of any placed object's bounding box moves faster than this (the centre's
    speed plus the spin times half the diagonal)..."""
    settle_checks: int = 3
    """...at this many consecutive checks..."""
    check_every_s: float = 0.02
    """...made this often (simulated time)..."""
    min_settle_s: float = 0.06
    """...and not before this long after the release."""
    sleep: bool = True
    sleep_tolerance: float = 0.002
    """MuJoCo puts an island of touching objects to sleep (no cost) when its velocities stay below this."""
    timeout_s: float = 1.0
    """Simulated seconds after a release after which the episode moves on unsettled."""
    final_timeout_s: float = 2.0
    """Simulated seconds the box has after the last release to come to rest."""


def box_to_world(v: np.ndarray) -> np.ndarray:
    """Box-frame vectors ``(..., 3)`` -> world."""
    out: np.ndarray = np.asarray(v, dtype=float) @ TO_WORLD.T
    return out


def world_to_box(v: np.ndarray) -> np.ndarray:
    """World vectors ``(..., 3)`` -> box frame."""
    out: np.ndarray = np.asarray(v, dtype=float) @ TO_WORLD
    return out


def _vec(v: Sequence[float]) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


_AXIS_ZAXIS = {0: "1 0 0", 1: "0 1 0", 2: "0 0 1"}


def _geom_xml(obj: SimObject, part: Part, index: int, params: SimParams, mass: float, rgba: str) -> str:
    """One geom of an object body, in the body (= mesh) frame; box-frame vectors map to world only at the body."""
    pos = _vec(part.pos)
    round_ = part.kind in ("sphere", "ellipsoid", "cylinder")
    condim = 6 if round_ else 3
    friction = f"{params.friction} {params.torsional} {params.rolling}"
    common = f'mass="{mass:.6g}" friction="{friction}" condim="{condim}"'
    common += f' rgba="{rgba}"'
    if part.kind == "mesh":
        return f'<geom type="mesh" mesh="m{index}" {common}/>'
    if part.kind == "cylinder":
        return f'<geom type="cylinder" size="{_vec(part.size)}" pos="{pos}" zaxis="{_AXIS_ZAXIS[part.axis]}" {common}/>'
    return f'<geom type="{part.kind}" size="{_vec(part.size)}" pos="{pos}" {common}/>'


PALETTE = {
    "box": "0.92 0.78 0.45 1",
    "can": "0.7 0.72 0.78 1",
    "bottle": "0.95 0.85 0.2 1",
    "cup": "0.3 0.5 0.85 1",
    "ball": "0.9 0.3 0.3 1",
    "round fruit": "0.95 0.55 0.15 1",
    "elongated": "0.6 0.85 0.4 1",
}


def scene_xml(objects: Sequence[SimObject], params: SimParams, meshes: Mapping[int, Path] | None = None) -> str:
    """MJCF of the box, the table and one free body per entry of ``objects`` (copies are separate bodies)."""
    w, ln, h, t = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2, BOX_HEIGHT_M, WALL_M
    assets = []
    for i, path in (meshes or {}).items():
        assets.append(f'<mesh name="m{i}" file={quoteattr(str(path))}/>')
    walls = [
        ("floor", (w + t, ln + t, t / 2), (0, 0, -t / 2)),
        ("wall_px", (t / 2, ln + t, h / 2), (w + t / 2, 0, h / 2)),
        ("wall_nx", (t / 2, ln + t, h / 2), (-w - t / 2, 0, h / 2)),
        ("wall_py", (w, t / 2, h / 2), (0, ln + t / 2, h / 2)),
        ("wall_ny", (w, t / 2, h / 2), (0, -ln - t / 2, h / 2)),
    ]
    friction = f"{params.friction} {params.torsional} {params.rolling}"
    box = "\n".join(
        f'<geom name="{n}" type="box" size="{_vec(s)}" pos="{_vec(p)}" friction="{friction}" rgba="0.55 0.38 0.22 1"/>'
        for n, s, p in walls
    )
    bodies = []
    for i, obj in enumerate(objects):
        total = sum(p.volume for p in obj.parts) or 1.0
        rgba = PALETTE.get(obj.shape, "0.6 0.6 0.6 1")
        geoms = "\n".join(
            _geom_xml(obj, p, i, params, obj.mass_kg * (p.volume / total if p.kind != "mesh" else 1.0), rgba)
            for p in obj.parts
        )
        pos = _vec((10.0 + 0.5 * i, 0.0, PARK_Z))
        bodies.append(f'<body name="obj{i}" pos="{pos}" gravcomp="1"><freejoint name="j{i}"/>\n{geoms}\n</body>')
    sleep = "enable" if params.sleep else "disable"
    return f"""<mujoco model="packseq-box">
<compiler angle="radian" autolimits="true"/>
<option timestep="{params.timestep}" integrator="implicitfast" solver="Newton" iterations="{params.iterations}"
        cone="{params.cone}" impratio="{params.impratio}" ls_iterations="8" tolerance="1e-6"
        sleep_tolerance="{params.sleep_tolerance}"><flag sleep="{sleep}"/></option>
<visual><global offwidth="800" offheight="600"/><quality shadowsize="1024"/>
<headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/></visual>
<asset>
<texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.74 0.74 0.72" width="64" height="64"/>
<material name="table" texture="grid" texrepeat="8 8"/>
{chr(10).join(assets)}
</asset>
<worldbody>
<light pos="0.3 -0.5 1.2" dir="-0.25 0.4 -1" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1" castshadow="true"/>
<geom name="table" type="plane" size="3 3 0.05" pos="0 0 {-t:.6g}" material="table" friction="{friction}"/>
{box}
{chr(10).join(bodies)}
</worldbody>
</mujoco>"""
