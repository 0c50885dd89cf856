"""An episode driven by ``packseq serve``: the simulation is the service's client, as a robot would be.

It opens a session with the episode's objects, packs the object the service names next, at the pose in the
response's ``suggestion`` (docs/CONTRACT: box frame, mesh origin, ``[x, y, z, w]``) when it has one for that
object, else at the in-process placement policy's, and reports each placement with the height of the object's
origin *measured in the simulation* (box-normalised, as BoxED's place translation), so the service's stack
detection and re-planning run on real geometry. It also sends the measured ``position`` and ``quaternion``:
a service that does not know these fields (a 422 other than ``invalid_pose``, e.g. extra fields forbidden) is
sent only heights for the rest of the episode; a pose the service refuses as ``invalid_pose`` (an object that
ended outside the box) is reported for that placement by its height alone, later placements keep their poses,
and ``extra["poses_refused"]`` counts such placements.

A service that is down, refuses the token or answers an error ends the episode as a failed
:class:`EpisodeResult` with the reason; nothing is raised.
"""

from __future__ import annotations

import contextlib
import inspect
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M
from packseq.data.faces import ObjectGeometry, quaternion
from packseq.errors import PackseqError
from packseq.sim.episode import make_simulator
from packseq.sim.measures import EpisodeResult, measure
from packseq.sim.scene import SimParams

__all__ = ["service_episode"]


def _suggested(state: Any, raw: Mapping[str, Any] | None, obj: str) -> dict[str, Any] | None:
    s = getattr(state, "suggestion", None)
    if s is None and raw is not None:
        s = raw.get("suggestion")
    if not isinstance(s, dict) or s.get("object") != obj:
        return None
    if not isinstance(s.get("position"), list) or not isinstance(s.get("quaternion"), list):
        return None
    return s


def _pose_of(s: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial.transform import Rotation

    return np.asarray(s["position"], dtype=float), Rotation.from_quat(np.asarray(s["quaternion"], float)).as_matrix()


class _Session:
    """The client calls, through the contract's keywords when this client has them, else the raw route."""

    def __init__(self, client: Any) -> None:
        self.client = client
        self.poses_in_client = "position" in inspect.signature(client.placed).parameters

    def start(self, objects: Sequence[str]) -> tuple[Any, dict[str, Any] | None]:
        state = self.client.start_session(list(objects))
        raw = None
        if not hasattr(state, "suggestion"):  # a client from before the contract: the suggestion is in the body
            raw = self.client._request("GET", f"/v1/sessions/{state.id}")
        return state, raw

    def placed(
        self, sid: str, obj: str, height: float, pose: tuple[list[float], list[float]] | None
    ) -> tuple[Any, dict[str, Any] | None]:
        from packseq.client import SessionState

        if pose is None:
            return self.client.placed(sid, obj, height), None
        if self.poses_in_client:
            return self.client.placed(sid, obj, height, position=pose[0], quaternion=pose[1]), None
        body = {"object": obj, "height": height, "position": pose[0], "quaternion": pose[1]}
        data = self.client._request("POST", f"/v1/sessions/{sid}/placed", body)
        state = SessionState(sid, data["next"], data["remaining"], data["done"], replanned=bool(data.get("replanned")))
        return state, data


INVALID_POSE = "invalid_pose"
"""The server's code (``packseq.server.errors``) for a pose the box cannot hold: this placement's, not the API's."""


def _invalid_pose(exc: Exception) -> bool:
    """Whether a 422 refuses this one pose (the box cannot hold it), not the pose fields."""
    return getattr(exc, "status", None) == 422 and getattr(exc, "code", None) == INVALID_POSE


def _rejects_pose(exc: Exception) -> bool:
    """Whether a 422 says the service does not take pose fields at all (not that this one pose is refused)."""
    if getattr(exc, "status", None) != 422 or _invalid_pose(exc):
        return False
    where = f"{getattr(exc, 'field', '')} {exc}"
    return "position" in where or "quaternion" in where or "extra" in where.lower()


def service_episode(
    url: str,
    objects: Sequence[str],
    policy: Any,
    geometries: Mapping[str, ObjectGeometry],
    *,
    token: str | None = None,
    name: str = "episode",
    method: str = "service",
    params: SimParams | None = None,
    meshes: Path | None = None,
    keep: list[Any] | None = None,
    watch: Any = None,
) -> EpisodeResult:
    """One episode of ``objects`` as the service orders them (see the module docstring)."""
    from packseq.catalogue import resolve
    from packseq.client import Client

    wall, cpu = time.perf_counter(), time.process_time()
    result = EpisodeResult(name, method)
    log: dict[str, Any] = {
        "service": url,
        "suggested": 0,
        "policy": 0,
        "pose_reports": True,
        "replanned": 0,
        "poses_refused": 0,
    }
    result.extra = log
    try:
        sim = make_simulator(list(objects), geometries, meshes=meshes, params=params)
    except PackseqError as exc:
        result.error = str(exc)
        return result
    if watch is not None:
        sim.on_step = watch(sim)
    client = Client(url, token, timeout=30.0)
    send_pose = True
    try:
        session = _Session(client)
        state, raw = session.start(objects)
        log["session"] = state.id
        while not state.done:
            if not state.next:
                raise PackseqError("the service named no next object but the session is not done")
            obj = state.next[0]
            key = resolve(obj)
            free = [i for i, b in enumerate(sim.bodies) if b.obj.key == key and not b.placed]
            if not free:
                raise PackseqError(f"the service asked for {obj!r}, which is not (or no longer) in the episode")
            i = free[0]
            s = _suggested(state, raw, obj)
            if s is not None:
                position, rotation = _pose_of(s)
                log["suggested"] += 1
                sim.bodies[i].sources["pose"] = "service"
            else:
                sug = policy.suggest(key, sim.box_state())
                position, rotation = np.asarray(sug.position), np.asarray(sug.rotation)
                log["policy"] += 1
                sim.bodies[i].sources["pose"] = getattr(policy, "name", "policy")
            sim.release(i, position, rotation)
            at, rot = sim.pose(i)
            height = round(float(at[1] / BOX_HEIGHT_M), 5)
            pose = ([round(float(v), 5) for v in at], [round(v, 6) for v in quaternion(rot)]) if send_pose else None
            try:
                state, raw = session.placed(state.id, obj, height, pose)
            except PackseqError as exc:
                refused = _invalid_pose(exc)
                if pose is None or not (refused or _rejects_pose(exc)):
                    raise
                if refused:  # this pose only (the object ended outside the box): later poses are still sent
                    log["poses_refused"] += 1
                else:  # a service without pose reports
                    send_pose = False
                    log["pose_reports"] = False
                state, raw = session.placed(state.id, obj, height, None)
            log["replanned"] += bool(getattr(state, "replanned", False))
        with contextlib.suppress(PackseqError):
            client.delete_session(state.id)
    except PackseqError as exc:
        result.error = f"service {url}: {exc}"
    finally:
        client.close()
    at_rest = sim.settle(sim.params.final_timeout_s) if result.error is None else False
    measure(sim, result, at_rest)
    if result.error is not None:
        result.success = False
    result.wall_time_s = time.perf_counter() - wall
    result.cpu_time_s = time.process_time() - cpu
    if keep is not None:
        keep.append(sim)
    return result
