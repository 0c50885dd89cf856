"""An episode: objects in a given order, each at the pose a *pose source* gives, then the measures.

Pose sources (all in the box frame, mesh origin and object->box rotation). A planned pose gives x, z and the
rotation, and the height is the resting height on the simulated box plus the release gap; a recorded pose (a
replay) is a release pose, height included, kept where it overlaps nothing and else moved the least
(``Simulator.cleared_position``; ``SimParams.replay_release = "drop"`` treats it as a planned one):

* :class:`PolicyPoses`: a ``packseq.placement`` method (the learned model, ``lowest-spot``, ...) asked on
  the height map of the box *as simulated* (so it sees where earlier objects really ended);
* :class:`RecordedPoses`: the person's own place poses of a BoxED scene (replay);
* :class:`GivenPoses`: a list of poses (a ``--placements`` JSON file).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M, rotation_in_box, to_box_metres
from packseq.data.faces import ObjectGeometry
from packseq.data.heightmap import BoxState, place
from packseq.errors import InputError, UnknownObjectError
from packseq.sim.engine import Simulator, nearest_rotation
from packseq.sim.measures import EpisodeResult, measure
from packseq.sim.objects import build_objects
from packseq.sim.scene import SimParams

__all__ = [
    "GivenPoses",
    "PolicyPoses",
    "PoseSource",
    "RecordedPoses",
    "check_inside",
    "load_poses",
    "make_simulator",
    "run_episode",
]


class PoseSource(Protocol):
    """Where the ``step``-th object (``key``) goes, given the box as simulated now."""

    name: str

    def pose(self, step: int, key: str, state: BoxState) -> tuple[np.ndarray, np.ndarray]: ...


class PolicyPoses:
    """Poses from a fitted ``packseq.placement`` method."""

    def __init__(self, method: Any, name: str | None = None) -> None:
        self.method = method
        self.name = name or getattr(method, "name", "policy")

    def pose(self, step: int, key: str, state: BoxState) -> tuple[np.ndarray, np.ndarray]:
        s = self.method.suggest(key, state)
        return np.asarray(s.position, dtype=float), np.asarray(s.rotation, dtype=float)


class RecordedPoses:
    """The place poses of a BoxED scene's cleaned placements, in order."""

    name = "recorded"

    def __init__(self, scene: Any, snap_m: float = 0.0) -> None:
        self.snap_m = snap_m
        self.poses = [
            (to_box_metres(p.place.translation), nearest_rotation(rotation_in_box(p.place.rotation)))
            for p in scene.placements
        ]
        self.objects = [p.object for p in scene.placements]

    def pose(self, step: int, key: str, state: BoxState) -> tuple[np.ndarray, np.ndarray]:
        return self.poses[step]


class GivenPoses:
    """A fixed pose per step (from a file); ``objects`` is their order."""

    name = "given"

    def __init__(self, objects: Sequence[str], poses: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        self.objects = list(objects)
        self.poses = list(poses)

    def pose(self, step: int, key: str, state: BoxState) -> tuple[np.ndarray, np.ndarray]:
        return self.poses[step]


def _quat_matrix(q: Sequence[float], where: str) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.isfinite(a).all() or abs(float(np.linalg.norm(a)) - 1.0) > 1e-3:
        raise InputError(f"{where}: expected a unit quaternion [x, y, z, w], got {list(q)!r}")
    out: np.ndarray = Rotation.from_quat(a).as_matrix()
    return out


def check_inside(key: str, position: np.ndarray, rotation: np.ndarray, geom: ObjectGeometry, where: str) -> None:
    """Refuse a pose whose bounding-box centre is outside the box: x, z beyond the inner walls, or y under
    the floor (1 cm slack) or above 3 box heights; the error names the coordinates that failed."""
    c = place(geom, position, rotation).centre
    hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
    low, high = -0.01, 3 * BOX_HEIGHT_M
    failed = [
        axis
        for axis, bad in (("x", abs(c[0]) > hw), ("y", not low <= c[1] <= high), ("z", abs(c[2]) > hl))
        if bad
    ]
    if failed:
        raise InputError(
            f"{where}: {key} at {[round(float(v), 4) for v in position]} puts its centre at "
            f"{[round(float(v), 4) for v in c]}, outside the box in {' and '.join(failed)} "
            f"(|x| <= {hw:.4f}, {low:g} <= y <= {high:.4f}, |z| <= {hl:.4f} m, box frame)"
        )


def load_poses(path: Path, geometries: Mapping[str, ObjectGeometry]) -> GivenPoses:
    """A ``--placements`` file: a JSON list of ``{"object", "position": [x,y,z], "quaternion": [x,y,z,w]}``.

    The file defines the episode: its objects, in its order (not a scene's objects, not a method's order).
    """
    from packseq.catalogue import resolve
    from packseq.data.faces import geometry

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"--placements {path}: cannot read it ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"--placements {path}: not valid JSON ({exc})") from None
    if isinstance(doc, dict):
        doc = doc.get("placements", doc.get("suggestions"))
    if not isinstance(doc, list) or not doc:
        raise InputError(f"--placements {path}: expected a non-empty JSON list of {{object, position, quaternion}}")
    objects, poses = [], []
    for i, item in enumerate(doc):
        where = f"--placements {path}: entry {i}"
        if not isinstance(item, dict) or not {"object", "position", "quaternion"} <= set(item):
            raise InputError(f"{where}: expected an object with 'object', 'position' and 'quaternion'")
        try:
            key = resolve(str(item["object"]))
        except UnknownObjectError as exc:  # named like the file's other errors: file and entry
            exc.message = f"{where}: {exc.message}"
            exc.args = (exc.message,)
            raise exc from None
        p = np.asarray(item["position"], dtype=float) if isinstance(item["position"], list) else np.zeros(0)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InputError(f"{where}: position must be three finite numbers (box frame, m), got {item['position']!r}")
        r = _quat_matrix(item["quaternion"], where + " quaternion")
        check_inside(key, p, r, geometries.get(key) or geometry(key), where)
        objects.append(key)
        poses.append((p, r))
    return GivenPoses(objects, poses)


def make_simulator(
    objects: Sequence[str],
    geometries: Mapping[str, ObjectGeometry],
    *,
    meshes: Path | None = None,
    params: SimParams | None = None,
) -> Simulator:
    """A :class:`Simulator` holding one body per entry of ``objects`` (canonical keys)."""
    specs = build_objects(objects, geometries, meshes)
    return Simulator([specs[k] for k in objects], params)


def run_episode(
    objects: Sequence[str],
    poses: PoseSource,
    geometries: Mapping[str, ObjectGeometry],
    *,
    name: str = "episode",
    method: str = "",
    meshes: Path | None = None,
    params: SimParams | None = None,
    keep: list[Simulator] | None = None,
    watch: Callable[[Simulator], Callable[[], None]] | None = None,
) -> EpisodeResult:
    """Simulate ``objects`` in order at the poses of ``poses``.

    ``keep`` receives the simulator (for images); ``watch(sim)`` returns a hook called at every settle check
    (a video recorder).
    """
    wall, cpu = time.perf_counter(), time.process_time()
    sim = make_simulator(objects, geometries, meshes=meshes, params=params)
    if watch is not None:
        sim.on_step = watch(sim)
    for i, key in enumerate(objects):
        state = sim.box_state()
        position, rotation = poses.pose(i, key, state)
        sim.bodies[i].sources["pose"] = poses.name
        snap = float(getattr(poses, "snap_m", 0.0))
        recorded = poses.name == "recorded" and snap <= 0 and sim.params.replay_release == "recorded"
        sim.release(i, position, rotation, snap_m=snap, recorded=recorded)
    at_rest = sim.settle(sim.params.final_timeout_s)
    result = measure(sim, EpisodeResult(name, method or poses.name), at_rest)
    result.wall_time_s = time.perf_counter() - wall
    result.cpu_time_s = time.process_time() - cpu
    if keep is not None:
        keep.append(sim)
    return result
