"""``packseq/Packing-v0``: the box as a Gymnasium environment, for reinforcement-learning packers.

An episode packs a set of objects (given, or drawn per reset from the catalogue). Each step the agent picks
the next object type; its pose comes from a placement policy (``action_mode="index"``, the default), or the
agent gives it too (``action_mode="pose"``). The physics is :class:`packseq.sim.engine.Simulator`.

Observation (a ``Dict``):

* ``heights``: ``(35, 23)`` height map of the box as simulated (bounding-box tops), in box heights, clipped to
  [0, 2];
* ``remaining``: ``(24,)`` how many of each catalogue object are still to pack (catalogue order);
* ``box``: ``(4,)`` fill height (box heights, clipped to 2), compactness, share of the objects placed, share of
  the placed objects still inside.

Action: ``Discrete(24)``, a catalogue index; or with ``action_mode="pose"`` a ``Dict`` of ``object``
(``Discrete(24)``) and ``pose`` (``Box([-1, -1, 0], [1, 1, 1])``: the bounding-box centre's x and z as a share
of the half width and half length, and the yaw as a share of a half turn; the face is the object's most
common one).

Reward per step: ``-1`` for an object not (or no longer) to pack (the box is unchanged); otherwise
``-1`` per object that left the box in this step, ``-0.5`` per fragile object newly crushed, and ``-2`` times
the summed displacement (m) of the objects already in the box (stability). When the last object is in:
``+1`` if every object is inside and the box is at rest (success), plus the compactness. The episode is
truncated after ``3 x`` its number of objects steps.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from packseq._extras import require

require("sim", "gymnasium", feature="packseq.sim.PackingEnv")
import gymnasium as gym  # noqa: E402
from gymnasium import spaces  # noqa: E402

from packseq.catalogue import CATALOGUE, resolve  # noqa: E402
from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M  # noqa: E402
from packseq.data.faces import ObjectGeometry, face_rotation  # noqa: E402
from packseq.data.heightmap import NX, NZ  # noqa: E402
from packseq.errors import InputError  # noqa: E402
from packseq.placement.candidates import origin_of  # noqa: E402
from packseq.sim.engine import Simulator  # noqa: E402
from packseq.sim.episode import make_simulator  # noqa: E402
from packseq.sim.measures import EpisodeResult, measure  # noqa: E402
from packseq.sim.scene import SimParams  # noqa: E402

__all__ = ["PackingEnv"]

KEYS = CATALOGUE.keys
OUT_PENALTY = 1.0
CRUSH_PENALTY = 0.5
MOVE_PENALTY = 2.0
INVALID_PENALTY = 1.0


class PackingEnv(gym.Env[dict[str, np.ndarray], Any]):
    """See the module docstring. ``objects`` fixes the set; else ``n_objects`` are drawn per reset."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012  (Gymnasium's own attribute)

    def __init__(
        self,
        objects: Sequence[str] | None = None,
        *,
        n_objects: int = 8,
        action_mode: str = "index",
        policy: Any = None,
        geometries: Mapping[str, ObjectGeometry] | None = None,
        params: SimParams | None = None,
        render_mode: str | None = None,
    ) -> None:
        if action_mode not in ("index", "pose"):
            raise InputError(f"action_mode must be 'index' or 'pose', got {action_mode!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.fixed = [resolve(o) for o in objects] if objects is not None else None
        if self.fixed is not None and not self.fixed:
            raise InputError("objects: expected at least one object")
        if not 1 <= int(n_objects) <= 40:
            raise InputError(f"n_objects must be between 1 and 40, got {n_objects}")
        self.n_objects = int(n_objects)
        self.action_mode = action_mode
        self.render_mode = render_mode
        if policy is None:
            from packseq.placement import LowestSpotBaseline

            policy = LowestSpotBaseline().fit([], geometries=geometries or {})
        self.policy = policy
        self.geometries = dict(geometries or getattr(policy, "geometries_", {}))
        self.params = params or SimParams()
        n = len(KEYS)
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {
                "heights": spaces.Box(0.0, 2.0, (NX, NZ), np.float32),
                "remaining": spaces.Box(0.0, 40.0, (n,), np.float32),
                "box": spaces.Box(0.0, 2.0, (4,), np.float32),
            }
        )
        if action_mode == "index":
            self.action_space: spaces.Space[Any] = spaces.Discrete(n)
        else:
            self.action_space = spaces.Dict(
                {
                    "object": spaces.Discrete(n),
                    "pose": spaces.Box(np.array([-1.0, -1.0, 0.0], np.float32), np.ones(3, np.float32)),
                }
            )
        self.sim: Simulator | None = None
        self.objects: list[str] = []
        self._steps = 0

    # --- gymnasium API ------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options and "objects" in options:
            self.objects = [resolve(o) for o in options["objects"]]
        elif self.fixed is not None:
            self.objects = list(self.fixed)
        else:
            self.objects = [KEYS[int(i)] for i in self.np_random.integers(0, len(KEYS), self.n_objects)]
        for key in self.objects:
            self.policy.geometry_of(key)
        self.geometries = {**self.geometries, **self.policy.geometries_}
        self.sim = make_simulator(self.objects, self.geometries, params=self.params)
        self._steps = 0
        self._inside = 0
        self._crushed = 0
        return self._obs(), {"objects": list(self.objects)}

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        sim = self._need()
        self._steps += 1
        if self.action_mode == "index":
            index, pose = int(action), None
        else:
            index, pose = int(action["object"]), np.asarray(action["pose"], dtype=float)
        key = KEYS[index] if 0 <= index < len(KEYS) else None
        free = [i for i, b in enumerate(sim.bodies) if b.obj.key == key and not b.placed]
        truncated = self._steps >= 3 * len(self.objects)
        if not free:
            return self._obs(), -INVALID_PENALTY, False, truncated, {"invalid": True}
        assert key is not None
        i = free[0]
        before = {k: sim.placed_object(k).centre for k in sim.order}
        position, rotation = self._pose(key, pose)
        sim.release(i, position, rotation)
        result = measure(sim, EpisodeResult("env", "env"), True)
        moved = sum(float(np.linalg.norm(sim.placed_object(k).centre - c)) for k, c in before.items())
        inside = sum(o.inside for o in result.objects)
        crushed = result.crushed
        reward = -OUT_PENALTY * max(0, (self._inside + 1) - inside) - CRUSH_PENALTY * max(0, crushed - self._crushed)
        reward -= MOVE_PENALTY * moved
        self._inside, self._crushed = inside, crushed
        terminated = all(b.placed for b in sim.bodies)
        info: dict[str, Any] = {"object": key, "inside": inside, "crushed": crushed}
        if terminated:
            at_rest = sim.settle(self.params.final_timeout_s)
            final = measure(sim, EpisodeResult("env", "env"), at_rest)
            reward += float(final.success) + (0.0 if math.isnan(final.compactness) else final.compactness)
            info["episode"] = final.to_json()
        return self._obs(), float(reward), terminated, truncated and not terminated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        from packseq.sim.render import render

        return render(self.sim, "perspective")

    # --- helpers ------------------------------------------------------------------------------------
    def _need(self) -> Simulator:
        if self.sim is None:
            raise InputError("call reset() before step()")
        return self.sim

    def _pose(self, key: str, pose: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        sim = self._need()
        if pose is None:
            s = self.policy.suggest(key, sim.box_state())
            return np.asarray(s.position, dtype=float), np.asarray(s.rotation, dtype=float)
        g = self.policy.geometry_of(key)
        raw = g.canonical_raw(self.policy.faces_by_prior(key)[0])
        rotation = face_rotation(raw, float(np.clip(pose[2], 0.0, 1.0)) * math.pi)
        centre = np.array(
            [float(np.clip(pose[0], -1, 1)) * BOX_WIDTH_M / 2, 0.0, float(np.clip(pose[1], -1, 1)) * BOX_LENGTH_M / 2]
        )
        return origin_of(g, rotation, centre), rotation

    def _obs(self) -> dict[str, np.ndarray]:
        sim = self._need()
        state = sim.box_state()
        heights = np.clip(state.heights / BOX_HEIGHT_M, 0.0, 2.0).astype(np.float32)
        remaining = np.zeros(len(KEYS), np.float32)
        for b in sim.bodies:
            if not b.placed:
                remaining[KEYS.index(b.obj.key)] += 1
        placed = len(sim.order)
        if placed:
            result = measure(sim, EpisodeResult("env", "env"), True)
            fill = min(2.0, result.fill_ratio)
            compact = 0.0 if math.isnan(result.compactness) else min(2.0, result.compactness)
            inside = sum(o.inside for o in result.objects) / placed
        else:
            fill = compact = 0.0
            inside = 1.0
        box = np.array([fill, compact, placed / len(sim.bodies), inside], np.float32)
        return {"heights": heights, "remaining": remaining, "box": box}

