"""What an episode is judged by, per object and for the whole box (docs/simulation.md, "Measures")."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.sim.engine import CRUSH_LOAD_KG, Simulator

__all__ = ["TOPPLED_DEG", "EpisodeResult", "ObjectResult", "measure"]

TOPPLED_DEG = 45.0
"""Rotation from the release pose above which an object counts as toppled (it changed face)."""


@dataclass
class ObjectResult:
    """One object at the end of an episode."""

    step: int
    object: str
    inside: bool
    """Its bounding-box centre lies within the inner walls (seen from above)."""
    settled: bool
    """The box came to rest (quasi-static) after its release, before the timeout."""
    displacement_m: float
    """Distance of its bounding-box centre from where it was released."""
    rotation_deg: float
    """Angle between its final orientation and the release orientation."""
    toppled: bool
    top_m: float
    fragility: int
    max_load_kg: float
    """Largest load from other objects resting on it at any quasi-static state of the episode (kg)."""
    crushed: bool
    source: str = ""
    """Where its pose came from (``recorded``, ``suggested``, the policy's name...)."""
    release: str = "dropped"
    """How its release point was found: ``dropped`` (lowered from above everything at the pose's x, z), ``snapped``
    (``--snap``), ``as given``, or for a recorded pose ``kept``, ``slid`` or ``lifted``
    (``Simulator.cleared_position``)."""

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        for k in ("displacement_m", "rotation_deg", "top_m", "max_load_kg"):
            out[k] = round(float(out[k]), 5)
        return out


@dataclass
class EpisodeResult:
    """A whole episode; ``error`` is set (and the measures empty) when it could not run."""

    name: str
    method: str
    objects: list[ObjectResult] = field(default_factory=list)
    success: bool = False
    """Every object inside the box and the box at rest at the end."""
    at_rest: bool = False
    """The box came to rest after the last release (within ``SimParams.final_timeout_s``)."""
    unsettled: int = 0
    """Releases after which the box was still moving at the timeout (the next object was placed anyway)."""
    fill_height_m: float = math.nan
    fill_ratio: float = math.nan
    compactness: float = math.nan
    """Volume of the objects inside over the box's volume up to the fill height."""
    mean_displacement_m: float = math.nan
    crushed: int = 0
    toppled: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    session: str | None = None
    participant: str | None = None
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.error is None

    def to_json(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k != "objects"}
        for k in ("fill_height_m", "fill_ratio", "compactness", "mean_displacement_m"):
            v = out[k]
            out[k] = None if v is None or not math.isfinite(v) else round(float(v), 5)
        for k in ("sim_time_s", "wall_time_s", "cpu_time_s"):
            out[k] = round(float(out[k]), 4)
        out["inside"] = sum(o.inside for o in self.objects)
        out["n_objects"] = len(self.objects)
        out["objects"] = [o.to_json() for o in self.objects]
        return out


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = (float(np.trace(a @ b.T)) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def measure(sim: Simulator, result: EpisodeResult, at_rest: bool = True) -> EpisodeResult:
    """Fill ``result`` with the measures of the placed objects of ``sim`` as it is now."""
    hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
    tops, volume, shifts = [], 0.0, []
    for i in sim.order:
        b = sim.bodies[i]
        obj = sim.placed_object(i)
        assert b.release_centre is not None and b.release_rotation is not None
        inside = bool(abs(obj.centre[0]) <= hw and abs(obj.centre[2]) <= hl and obj.centre[1] > -0.001)
        shift = float(np.linalg.norm(obj.centre - b.release_centre))
        turn = _angle_deg(obj.rotation, b.release_rotation)
        limit = CRUSH_LOAD_KG.get(b.obj.fragility, math.inf)
        result.objects.append(
            ObjectResult(
                step=len(result.objects),
                object=b.obj.key,
                inside=inside,
                settled=b.settled,
                displacement_m=shift,
                rotation_deg=turn,
                toppled=turn > TOPPLED_DEG,
                top_m=obj.top,
                fragility=b.obj.fragility,
                max_load_kg=b.max_load_kg,
                crushed=b.max_load_kg > limit,
                source=str(b.sources.get("pose", "")),
                release=str(b.sources.get("release", "dropped")),
            )
        )
        shifts.append(shift)
        if inside:
            tops.append(obj.top)
            volume += b.obj.volume_m3
    objs = result.objects
    result.at_rest = at_rest
    result.unsettled = sum(not o.settled for o in objs)
    result.success = bool(objs) and at_rest and all(o.inside for o in objs)
    result.fill_height_m = max(tops) if tops else 0.0
    result.fill_ratio = result.fill_height_m / BOX_HEIGHT_M
    floor = BOX_WIDTH_M * BOX_LENGTH_M
    result.compactness = volume / (floor * result.fill_height_m) if result.fill_height_m > 0 else math.nan
    result.mean_displacement_m = float(np.mean(shifts)) if shifts else math.nan
    result.crushed = sum(o.crushed for o in objs)
    result.toppled = sum(o.toppled for o in objs)
    result.sim_time_s = sim.sim_time
    return result
