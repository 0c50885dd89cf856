"""One episode in MuJoCo: objects released one by one, each simulated until the box is quasi-static.

Objects wait weightless and without contacts far from the box until their turn (so one compiled model serves
the whole episode). Placing one sets its pose at the requested x, z and rotation, at its resting height on the
box as it is *now in the simulation* (a height map of the simulated objects' bounding boxes) plus
``release_gap_m``, turns gravity and contacts on and steps until every placed object is slower than the
settle thresholds (or the timeout). Loads on fragile objects are read from the contact forces at each of these
quasi-static states.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq._extras import require
from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.heightmap import BoxState, PlacedObject, footprint_mask, place
from packseq.errors import InputError
from packseq.sim.objects import SimObject
from packseq.sim.scene import TO_WORLD, WALL_M, SimParams, scene_xml

__all__ = ["CRUSH_LOAD_KG", "Simulator", "nearest_rotation"]

GRAVITY = 9.81
SCAN_M = 0.005
"""Step (m) of the downward scan for the resting height."""

CRUSH_LOAD_KG = {0: math.inf, 1: 1.0, 2: 0.3, 3: 0.1}
"""Fragility level (attribute file) -> the static load (kg resting on it) above which an object counts as crushed.

Judgements from the levels' meanings: 1 "dents or squeezes under a heavy load" (more than a kilogram: a bleach
bottle), 2 "bruises or chips under a load" (300 g: a can), 3 "crushed by any load" (100 g: more than a piece of
fruit). Level 0 is never crushed."""


def nearest_rotation(r: Any) -> np.ndarray:
    """The rotation closest to a 3x3 matrix (recorded VR rotations are orthonormal only to a few 1e-3)."""
    u, _, vt = np.linalg.svd(np.asarray(r, dtype=float))
    out: np.ndarray = u @ vt
    if np.linalg.det(out) < 0:
        u[:, -1] *= -1
        out = u @ vt
    return out


def _mujoco() -> Any:
    """The mujoco module (its GL backend defaults to EGL: offscreen rendering without a display)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return require("sim", "mujoco", feature="packseq sim")


def _quat_wxyz(rotation_world: np.ndarray) -> np.ndarray:
    mj = _mujoco()
    q = np.zeros(4)
    mj.mju_mat2Quat(q, np.ascontiguousarray(rotation_world, dtype=float).ravel())
    return q


@dataclass
class _Body:
    obj: SimObject
    body: int
    qadr: int
    dadr: int
    geoms: np.ndarray
    contype: np.ndarray
    conaffinity: np.ndarray
    placed: bool = False
    release_position: np.ndarray | None = None
    release_rotation: np.ndarray | None = None
    release_centre: np.ndarray | None = None
    settled: bool = False
    fallen: bool = False
    """It left the box onto the table and was frozen there (it cannot come back)."""
    max_load_kg: float = 0.0
    sources: dict[str, Any] = field(default_factory=dict)

    @property
    def reach(self) -> float:
        """Half the bounding-box diagonal: how fast a point of it moves per rad/s of spin."""
        return float(np.linalg.norm(self.obj.geometry.extents_m)) / 2


class Simulator:
    """A compiled scene for one episode's objects (``objects`` in the episode order; copies allowed)."""

    def __init__(self, objects: list[SimObject], params: SimParams | None = None) -> None:
        mj = _mujoco()
        self.params = params or SimParams()
        meshes = {i: o.mesh_file for i, o in enumerate(objects) if o.mesh_file}
        xml = scene_xml(objects, self.params, meshes)  # type: ignore[arg-type]
        try:
            self.model = mj.MjModel.from_xml_string(xml)
        except ValueError as exc:  # a mesh MuJoCo cannot use, or a degenerate size
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(f"MuJoCo refused the scene: {first}") from None
        self.data = mj.MjData(self.model)
        self.bodies: list[_Body] = []
        for i, obj in enumerate(objects):
            b = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, f"obj{i}")
            j = self.model.body_jntadr[b]
            geoms = np.arange(self.model.body_geomadr[b], self.model.body_geomadr[b] + self.model.body_geomnum[b])
            self.bodies.append(
                _Body(
                    obj,
                    b,
                    int(self.model.jnt_qposadr[j]),
                    int(self.model.jnt_dofadr[j]),
                    geoms,
                    self.model.geom_contype[geoms].copy(),
                    self.model.geom_conaffinity[geoms].copy(),
                )
            )
            self.model.geom_contype[geoms] = 0
            self.model.geom_conaffinity[geoms] = 0
            self.model.tree_sleep_policy[self.model.body_treeid[b]] = mj.mjtSleepPolicy.mjSLEEP_NEVER
        self._steps_per_check = max(1, round(self.params.check_every_s / self.params.timestep))
        mj.mj_forward(self.model, self.data)
        self.cpu_s = 0.0
        self.order: list[int] = []
        """Body indices in the order they were released."""
        self.on_step: Callable[[], None] | None = None
        """Called at every settle check (a video recorder)."""

    # --- poses ------------------------------------------------------------------------------------
    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Body ``i``'s mesh-origin position and object->box rotation, in the box frame."""
        b = self.bodies[i].body
        position = TO_WORLD.T @ self.data.xpos[b]
        rotation = TO_WORLD.T @ self.data.xmat[b].reshape(3, 3)
        return position, rotation

    def placed_object(self, i: int) -> PlacedObject:
        position, rotation = self.pose(i)
        return place(self.bodies[i].obj.geometry, position, rotation)

    def box_state(self) -> BoxState:
        """The height map of the placed objects' bounding boxes as they are now."""
        state = BoxState()
        for i, b in enumerate(self.bodies):
            if b.placed:
                state.add(self.placed_object(i))
        return state

    def _set_pose(self, i: int, position: np.ndarray, rotation: np.ndarray) -> None:
        b = self.bodies[i]
        q = self.data.qpos
        q[b.qadr : b.qadr + 3] = TO_WORLD @ position
        q[b.qadr + 3 : b.qadr + 7] = _quat_wxyz(TO_WORLD @ rotation)
        self.data.qvel[b.dadr : b.dadr + 6] = 0.0

    def _wake(self, i: int) -> None:
        """Objects waiting to be placed never sleep (a sleeping body ignores a new pose); placed ones may."""
        mj = _mujoco()
        tree = int(self.model.body_treeid[self.bodies[i].body])
        self.model.tree_sleep_policy[tree] = mj.mjtSleepPolicy.mjSLEEP_ALLOWED

    def _collides(self, i: int, position: np.ndarray, rotation: np.ndarray, tolerance: float = 1e-4) -> bool:
        """Whether body ``i`` at this pose overlaps anything by more than ``tolerance`` (m; contacts on,
        everything else where it is)."""
        mj = _mujoco()
        self._set_pose(i, position, rotation)
        mj.mj_kinematics(self.model, self.data)
        mj.mj_collision(self.model, self.data)
        geoms = self.bodies[i].geoms
        lo, hi = int(geoms[0]), int(geoms[-1])
        for c in range(self.data.ncon):
            con = self.data.contact[c]
            if con.dist < -tolerance and (lo <= con.geom1 <= hi or lo <= con.geom2 <= hi):
                return True
        return False

    def resting_position(
        self, i: int, position: Any, rotation: np.ndarray, state: BoxState | None = None
    ) -> np.ndarray:
        """``position`` (mesh origin, box frame) at the height where the object, lowered straight down, first
        touches what is there (the box, the table beside it, or placed objects), plus the release gap.

        The scan starts where the bounding box clears the height map of the placed objects' bounding boxes (and
        the rim, if it overhangs a wall), goes down in ``SCAN_M`` steps with the object's contacts on, and is
        bisected to 0.2 mm: a vertical drop, never into a pocket under an overhang.
        """
        b = self.bodies[i]
        saved = (self.model.geom_contype[b.geoms].copy(), self.model.geom_conaffinity[b.geoms].copy())
        self.model.geom_contype[b.geoms] = b.contype
        self.model.geom_conaffinity[b.geoms] = b.conaffinity
        try:
            p = np.array(position, dtype=float)
            p[1] = 0.0
            obj = place(b.obj.geometry, p, rotation)
            lift = -obj.bottom  # origin height above the bottom of the bounding box
            state = state if state is not None else self.box_state()
            mask = footprint_mask(obj)
            surface = float(state.heights[mask].max()) if mask.any() else 0.0
            corners = obj.corners()
            hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
            if np.abs(corners[:, 0]).max() > hw or np.abs(corners[:, 2]).max() > hl:
                surface = max(surface, BOX_HEIGHT_M)
            y = surface + lift + 0.002
            floor = -WALL_M + lift - 0.001
            p[1] = y
            if self._collides(i, p, rotation):  # a tilted neighbour pokes above its bounding box: start higher
                y += 0.05
            while y > floor:
                below = max(floor, y - SCAN_M)
                p[1] = below
                if self._collides(i, p, rotation):
                    lo, hi = below, y
                    while hi - lo > 2e-4:
                        mid = (lo + hi) / 2
                        p[1] = mid
                        lo, hi = (mid, hi) if self._collides(i, p, rotation) else (lo, mid)
                    y = hi
                    break
                y = below
            p[1] = max(y, floor) + self.params.release_gap_m
            return p
        finally:
            self.model.geom_contype[b.geoms], self.model.geom_conaffinity[b.geoms] = saved

    def cleared_position(self, i: int, position: Any, rotation: np.ndarray) -> tuple[np.ndarray, str]:
        """``position`` (a recorded release pose, height included) moved the least to overlap nothing.

        BoxED records where a person let an object go, and the object then fell and settled in Unity; the
        objects under it here are where they settled *in the simulation*. So the pose is kept where it overlaps
        nothing by more than ``params.overlap_m`` (the object falls from its recorded height, as in VR; sizes
        are uncertain by a few mm, and the contacts push a shallow overlap apart gently); else it moves by the
        smallest ``slide + lift``: a slide at the recorded height (8 directions, radii in 5 mm steps up to
        ``params.slide_m``, a centre inside the walls kept inside) followed by the lift straight up that clears
        it (bisected to 0.2 mm, plus the release gap). Returns the position and ``kept``, ``lifted`` or ``slid``.
        """
        b = self.bodies[i]
        saved = (self.model.geom_contype[b.geoms].copy(), self.model.geom_conaffinity[b.geoms].copy())
        self.model.geom_contype[b.geoms] = b.contype
        self.model.geom_conaffinity[b.geoms] = b.conaffinity
        tol = self.params.overlap_m
        try:
            p0 = np.array(position, dtype=float)
            if not self._collides(i, p0, rotation, tol):
                return p0, "kept"
            best = self._lift(i, p0, rotation, 1.0)
            assert best is not None
            best_p, best_cost = p0 + np.array([0.0, best + self.params.release_gap_m, 0.0]), best
            hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
            c0 = place(b.obj.geometry, p0, rotation).centre
            was_inside = abs(c0[0]) <= hw and abs(c0[2]) <= hl
            for r in np.arange(SCAN_M, self.params.slide_m + 1e-9, SCAN_M):
                if r >= best_cost:
                    break
                for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False):
                    p = p0 + np.array([r * math.cos(a), 0.0, r * math.sin(a)])
                    if was_inside:
                        c = place(b.obj.geometry, p, rotation).centre
                        if abs(c[0]) > hw or abs(c[2]) > hl:
                            continue
                    lift = self._lift(i, p, rotation, best_cost - r)
                    if lift is not None and r + lift < best_cost:
                        gap = self.params.release_gap_m if lift > 0 else 0.0
                        best_p, best_cost = p + np.array([0.0, lift + gap, 0.0]), r + lift
            moved = np.asarray(best_p - p0)
            return best_p, ("slid" if float(np.hypot(moved[0], moved[2])) > 0 else "lifted")
        finally:
            self.model.geom_contype[b.geoms], self.model.geom_conaffinity[b.geoms] = saved

    def _lift(self, i: int, p0: np.ndarray, rotation: np.ndarray, cap: float) -> float | None:
        """The smallest upward move (m) that clears body ``i`` (contacts on) at ``p0``; None if more than ``cap``."""
        tol = self.params.overlap_m
        p = p0.copy()
        if not self._collides(i, p, rotation, tol):
            return 0.0
        lo, hi = 0.0, min(SCAN_M, cap)
        while True:
            p[1] = p0[1] + hi
            if not self._collides(i, p, rotation, tol):
                break
            if hi >= cap:
                return None
            lo, hi = hi, min(hi + SCAN_M, cap)
        while hi - lo > 2e-4:
            mid = (lo + hi) / 2
            p[1] = p0[1] + mid
            lo, hi = (mid, hi) if self._collides(i, p, rotation, tol) else (lo, mid)
        return hi

    def snapped_position(self, i: int, position: Any, rotation: np.ndarray, radius: float) -> np.ndarray:
        """The resting position within ``radius`` (x, z) of ``position`` whose height is nearest ``position``'s.

        Recorded poses overlap the bounding boxes of earlier objects by centimetres (sizes are judged, and the
        earlier objects are where they settled here, not where they settled in VR); dropped straight down, such a
        pose lands on the neighbour it overlaps. Searched on a 5 x 5 grid; ties go to the smaller move.
        """
        p0 = np.asarray(position, dtype=float)
        best, best_cost = None, np.inf
        steps = np.linspace(-radius, radius, 5)
        hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
        state = self.box_state()
        for dx in steps:
            for dz in steps:
                p = p0 + np.array([dx, 0.0, dz])
                c = place(self.bodies[i].obj.geometry, p, rotation).centre
                if (abs(c[0]) > hw or abs(c[2]) > hl) and (dx or dz):
                    continue
                rest = self.resting_position(i, p, rotation, state)
                cost = abs(rest[1] - p0[1]) + 0.25 * float(np.hypot(dx, dz))
                if cost < best_cost:
                    best, best_cost = rest, cost
        assert best is not None
        return best

    def release(
        self, i: int, position: Any, rotation: Any, *, rest: bool = True, snap_m: float = 0.0, recorded: bool = False
    ) -> bool:
        """Let object ``i`` go at ``position``/``rotation`` (box frame; resting height if ``rest``); True if settled.

        ``recorded``: the position is a recorded release pose, height included, kept where it overlaps nothing
        and else moved the least (:meth:`cleared_position`). ``snap_m`` > 0 lets a dropped release point move
        that far (x, z) towards the recorded height (:meth:`snapped_position`).
        """
        mj = _mujoco()
        b = self.bodies[i]
        if b.placed:
            raise InputError(f"object {i} ({b.obj.key}) is already in the box")
        r = nearest_rotation(rotation)
        if not rest:
            p = np.asarray(position, dtype=float)
            b.sources["release"] = "as given"
        elif recorded:
            p, how = self.cleared_position(i, position, r)
            b.sources["release"] = how
        elif snap_m > 0:
            p = self.snapped_position(i, position, r, snap_m)
            b.sources["release"] = "snapped"
        else:
            p = self.resting_position(i, position, r)
        self._set_pose(i, p, r)
        self._wake(i)
        self.model.body_gravcomp[b.body] = 0.0
        self.model.geom_contype[b.geoms] = b.contype
        self.model.geom_conaffinity[b.geoms] = b.conaffinity
        b.placed = True
        self.order.append(i)
        b.release_position, b.release_rotation = p, r
        b.release_centre = place(b.obj.geometry, p, r).centre
        mj.mj_forward(self.model, self.data)
        b.settled = self.settle()
        return b.settled

    def settle(self, timeout_s: float | None = None) -> bool:
        """Step until quasi-static (no placed object faster than the threshold at consecutive checks) or timeout."""
        mj = _mujoco()
        prm = self.params
        start = self.data.time
        calm = 0
        cpu = time.process_time()
        settled = False
        lin, ang, reach = self._moving()
        timeout = prm.timeout_s if timeout_s is None else timeout_s
        while self.data.time - start < timeout:
            mj.mj_step(self.model, self.data, nstep=self._steps_per_check)
            if self.on_step is not None:
                self.on_step()
            if self._freeze_fallen():
                lin, ang, reach = self._moving()
            if not len(reach):
                settled = True
                break
            v = self.data.qvel
            speed = np.sqrt((v[lin].reshape(-1, 3) ** 2).sum(axis=1))
            spin = np.sqrt((v[ang].reshape(-1, 3) ** 2).sum(axis=1))
            fastest = float((speed + spin * reach).max())  # about the fastest point of any bounding box
            if fastest < prm.settle_speed:
                calm += 1
                if calm >= prm.settle_checks and self.data.time - start >= prm.min_settle_s:
                    settled = True
                    break
            else:
                calm = 0
        self.cpu_s += time.process_time() - cpu
        self._record_loads()
        return settled

    def _moving(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """qvel indices of the linear and angular velocities of the objects in play, and their reach."""
        active = [b for b in self.bodies if b.placed and not b.fallen]
        dofs = np.array([b.dadr for b in active], dtype=int)
        lin = (dofs[:, None] + np.arange(3)).ravel()
        ang = (dofs[:, None] + np.arange(3, 6)).ravel()
        return lin, ang, np.array([b.reach for b in active])

    def _freeze_fallen(self) -> bool:
        """Freeze objects that left the box below the rim (on the table): True if any was frozen now."""
        hw, hl = BOX_WIDTH_M / 2 + WALL_M, BOX_LENGTH_M / 2 + WALL_M
        frozen = False
        for b in self.bodies:
            if not b.placed or b.fallen:
                continue
            x, y, z = self.data.xipos[b.body]
            if (abs(x) > hw or abs(y) > hl) and z < BOX_HEIGHT_M / 2:
                b.fallen = True
                self.data.qvel[b.dadr : b.dadr + 6] = 0.0
                self.model.body_gravcomp[b.body] = 1.0
                self.model.geom_contype[b.geoms] = 0
                self.model.geom_conaffinity[b.geoms] = 0
                frozen = True
        return frozen

    def _record_loads(self) -> None:
        """Largest downward contact force from other objects on each fragile object, in kg, so far."""
        mj = _mujoco()
        owner = {b.body: k for k, b in enumerate(self.bodies)}
        load = np.zeros(len(self.bodies))
        f6 = np.zeros(6)
        geom_body = self.model.geom_bodyid
        for c in range(self.data.ncon):
            con = self.data.contact[c]
            b1, b2 = int(geom_body[con.geom1]), int(geom_body[con.geom2])
            if b1 not in owner or b2 not in owner:
                continue  # the box and the table are not loads
            mj.mj_contactForce(self.model, self.data, c, f6)
            frame = np.asarray(con.frame).reshape(3, 3)
            force_on_2 = frame.T @ f6[:3]  # the normal points from geom1 to geom2: this pushes geom2 away
            load[owner[b2]] += max(0.0, -force_on_2[2])
            load[owner[b1]] += max(0.0, force_on_2[2])
        for k, b in enumerate(self.bodies):
            if b.placed and b.obj.fragility > 0:
                b.max_load_kg = max(b.max_load_kg, float(load[k]) / GRAVITY)

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    def parked(self) -> list[int]:
        return [i for i, b in enumerate(self.bodies) if not b.placed]
