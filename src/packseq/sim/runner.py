"""Many episodes: orders from methods, poses from a placement policy or the recording, run over processes.

The parent process reads the data, fits the placement policy and plans every order (all cheap next to the
physics); worker processes get the geometries and the policy once (pool initializer) and run one episode per
job. An episode that raises is recorded with its reason (``EpisodeResult.error``); a worker that dies takes
only its own episodes with it.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from packseq.data.boxframe import rotation_in_box, to_box_metres
from packseq.data.faces import ObjectGeometry
from packseq.errors import InputError, PackseqError
from packseq.sim.engine import nearest_rotation
from packseq.sim.episode import GivenPoses, PolicyPoses, run_episode
from packseq.sim.measures import EpisodeResult
from packseq.sim.scene import SimParams

__all__ = [
    "HEAVY_FIRST",
    "HUMAN",
    "POLICIES",
    "SAMPLE_SUFFIX",
    "Job",
    "Shot",
    "check_method",
    "compare_table",
    "fit_policy",
    "heavy_first",
    "order_for",
    "run_jobs",
    "scene_seed",
    "shots",
    "split_method",
]

HUMAN = "human"
"""The person's own order (with the placement policy's poses in ``compare``, the recorded poses in ``replay``)."""
HEAVY_FIRST = "heavy-first"
"""Heaviest first by the attribute file's mass (YCB masses), ties in the order given."""
SAMPLE_SUFFIX = "-sample"
"""``attributes-sample``: the method's order drawn from its next-object distribution (``PlanOptions.sample``),
as the study's conditions and ``evaluate --turing`` name it."""
POLICIES = ("auto", "learned", "lowest-spot", "centre", "type-mean")
"""Placement policies: ``auto`` is the model file's placement section when it has one, else ``lowest-spot``."""


@dataclass(frozen=True)
class Job:
    """One episode to run: the objects in order, and either recorded poses or the shared policy."""

    name: str
    method: str
    objects: tuple[str, ...]
    participant: str | None = None
    poses: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] | None = None
    """Recorded (position, flattened rotation) per object, or None to ask the placement policy."""
    snap_m: float = 0.0


@dataclass
class _Context:
    geometries: Mapping[str, ObjectGeometry]
    policy: Any
    params: SimParams
    meshes: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)


_CONTEXT: _Context | None = None


def _init(context: _Context) -> None:
    global _CONTEXT
    _CONTEXT = context


def heavy_first(objects: Sequence[str]) -> list[str]:
    """The objects sorted by mass, heaviest first (a simple packing rule of thumb)."""
    from packseq.catalogue.attributes import load_attributes

    table = load_attributes()
    return sorted(objects, key=lambda k: -table[k].mass_g)


def split_method(name: str) -> tuple[str, bool]:
    """``attributes-sample`` -> (``attributes``, True); any other name -> (name, False).

    ``sample`` alone is the chain's own sampling decoder, not a suffix."""
    key = name.strip().lower()
    if key.endswith(SAMPLE_SUFFIX) and len(key) > len(SAMPLE_SUFFIX):
        return key[: -len(SAMPLE_SUFFIX)], True
    return key, False


def check_method(name: str, families: Sequence[str]) -> str:
    """The method's canonical name (``human``, ``heavy-first``, a planning method, ``METHOD-sample``); unknown or
    unsampleable names raise :class:`InputError` in one line."""
    from packseq.planning.options import get_method

    base, sample = split_method(name)
    if base in (HUMAN, HEAVY_FIRST, "random") and sample:
        what = "the person's order" if base == HUMAN else ("a fixed rule" if base == HEAVY_FIRST else "a uniform draw")
        raise InputError(f"method {name!r}: {base} has no sampled variant ({what})")
    if base in (HUMAN, HEAVY_FIRST):
        return base
    method = get_method(base, families).name
    return method + (SAMPLE_SUFFIX if sample else "")


def scene_seed(seed: int, scene: str) -> int:
    """A seed of its own for each scene, from the run's seed and the scene's name: a scene's random and sampled
    orders are the same in every run (and with any ``--scenes`` subset or ``--jobs``), and scenes differ."""
    digest = hashlib.sha256(f"{seed}:{scene}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def order_for(method: str, objects: Sequence[str], model: Any, *, seed: int = 0) -> list[str]:
    """The order ``method`` packs ``objects`` in: ``human`` keeps them, ``heavy-first``, a planning method, or
    ``METHOD-sample`` (drawn at the model's calibrated temperature, from ``seed``)."""
    base, sample = split_method(method)
    if base == HUMAN and not sample:
        return list(objects)
    if base == HEAVY_FIRST and not sample:
        return heavy_first(objects)
    from packseq.planning.planner import Planner

    return list(Planner(model, method=base, seed=seed, sample=sample).plan(list(objects)).plan)


def fit_policy(name: str, scenes: Sequence[Any], model: Any = None) -> tuple[Any, str]:
    """A fitted placement method and the name it goes by (``auto`` resolved)."""
    from packseq.placement import CentreBaseline, LearnedPlacement, LowestSpotBaseline, TypeMeanBaseline

    if name == "auto":
        section = getattr(model, "placement", None)
        if section is not None:
            return section, "model"
        name = "lowest-spot"
    classes = {
        "learned": LearnedPlacement,
        "lowest-spot": LowestSpotBaseline,
        "centre": CentreBaseline,
        "type-mean": TypeMeanBaseline,
    }
    if name not in classes:
        raise InputError(f"--placements: unknown placement policy {name!r}; expected one of {', '.join(POLICIES)}")
    if not scenes:
        raise InputError(f"placement policy {name!r} is fitted on the dataset's placements, and it has none")
    return classes[name]().fit(list(scenes)), name


def recorded(scene: Any) -> tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]:
    """The scene's place poses (box frame) as plain tuples, ready to send to a worker."""
    out = []
    for p in scene.placements:
        pos = to_box_metres(p.place.translation)
        rot = nearest_rotation(rotation_in_box(p.place.rotation))
        out.append((tuple(float(v) for v in pos), tuple(float(v) for v in rot.ravel())))
    return tuple(out)


def _run(job: Job, context: _Context) -> EpisodeResult:
    try:
        if job.poses is not None:
            poses: Any = GivenPoses(job.objects, [(np.array(p), np.array(r).reshape(3, 3)) for p, r in job.poses])
            poses.name = "recorded"
            poses.snap_m = job.snap_m
        else:
            if context.policy is None:
                raise InputError("no placement policy for an episode without recorded poses")
            poses = PolicyPoses(context.policy)
        result = run_episode(
            list(job.objects),
            poses,
            context.geometries,
            name=job.name,
            method=job.method,
            meshes=context.meshes,
            params=context.params,
        )
    except PackseqError as exc:
        result = EpisodeResult(job.name, job.method, error=str(exc))
    except Exception as exc:  # one broken episode must not stop the others
        result = EpisodeResult(job.name, job.method, error=f"{type(exc).__name__}: {exc}")
    result.participant = job.participant
    return result


def _worker(job: Job) -> EpisodeResult:
    assert _CONTEXT is not None
    return _run(job, _CONTEXT)


def run_jobs(
    jobs: Sequence[Job],
    geometries: Mapping[str, ObjectGeometry],
    policy: Any = None,
    *,
    params: SimParams | None = None,
    meshes: Path | None = None,
    workers: int = 1,
    progress: Callable[..., None] | None = None,
) -> list[EpisodeResult]:
    """Run every job (``workers`` processes; 1 = in this process); results in the jobs' order."""
    context = _Context(dict(geometries), policy, params or SimParams(), meshes)
    results: list[EpisodeResult | None] = [None] * len(jobs)
    if workers <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            results[i] = _run(job, context)
            if progress:
                progress(1)
        return [r for r in results if r is not None]
    workers = min(workers, len(jobs), os.cpu_count() or 1)
    try:
        with ProcessPoolExecutor(max_workers=workers, initializer=_init, initargs=(context,)) as pool:
            futures = {pool.submit(_worker, job): i for i, job in enumerate(jobs)}
            for future in as_completed(futures):
                i = futures[future]
                try:
                    results[i] = future.result()
                except BrokenProcessPool:
                    results[i] = EpisodeResult(jobs[i].name, jobs[i].method, error="the worker process died")
                except Exception as exc:
                    results[i] = EpisodeResult(jobs[i].name, jobs[i].method, error=f"{type(exc).__name__}: {exc}")
                if progress:
                    progress(1)
    except BrokenProcessPool:
        pass
    out = []
    for i, r in enumerate(results):
        if r is None:
            r = EpisodeResult(jobs[i].name, jobs[i].method, error="the worker process died")
        r.participant = jobs[i].participant
        out.append(r)
    return out


MEASURES = {
    "success": "all objects inside and the box at rest",
    "inside": "share of objects inside the box",
    "displacement_cm": "mean displacement from the release pose (cm)",
    "crushed": "fragile objects under more than their crush load",
    "fill": "fill height over the box height",
    "compactness": "objects' volume over the box volume up to the fill height",
}


def _values(r: EpisodeResult) -> dict[str, float]:
    if not r.ok:
        return {k: math.nan for k in MEASURES}
    n = len(r.objects)
    return {
        "success": float(r.success),
        "inside": sum(o.inside for o in r.objects) / n if n else math.nan,
        "displacement_cm": 100 * r.mean_displacement_m,
        "crushed": float(r.crushed),
        "fill": r.fill_ratio,
        "compactness": r.compactness,
    }


def compare_table(
    results: Iterable[EpisodeResult], *, resamples: int = 2000, seed: int = 0
) -> dict[str, dict[str, Any]]:
    """Per method: each measure's mean with a participant-session bootstrap interval (paired across methods)."""
    from packseq.evaluation.bootstrap import cluster_weights, summarise

    by_method: dict[str, list[EpisodeResult]] = {}
    for r in results:
        by_method.setdefault(r.method, []).append(r)
    scenes = sorted({r.name for rs in by_method.values() for r in rs})
    participants = {r.name: str(r.participant) for rs in by_method.values() for r in rs}
    weights = cluster_weights([participants[s] for s in scenes], resamples=resamples, seed=seed)
    index = {s: i for i, s in enumerate(scenes)}
    out: dict[str, dict[str, Any]] = {}
    for method, rs in by_method.items():
        table = {k: np.full(len(scenes), math.nan) for k in MEASURES}
        for r in rs:
            for k, v in _values(r).items():
                table[k][index[r.name]] = v
        row: dict[str, Any] = {k: summarise(table[k], weights).to_json() for k in MEASURES}
        row["episodes"] = len(rs)
        row["errors"] = sum(not r.ok for r in rs)
        row["cpu_s"] = round(sum(r.cpu_time_s for r in rs), 2)
        out[method] = row
    return out


@dataclass
class Shot:
    """One rendered episode: what was packed, how it went, and its two views as PNG bytes."""

    scene: str
    method: str
    poses: str
    result: EpisodeResult
    perspective: bytes = b""
    top: bytes = b""

    def summary(self) -> dict[str, Any]:
        """The episode's headline figures (no images), for a report's JSON summary."""
        r = self.result
        return {
            "scene": self.scene,
            "method": self.method,
            "poses": self.poses,
            "success": r.success if r.ok else None,
            "inside": sum(o.inside for o in r.objects),
            "objects": len(r.objects),
            "crushed": r.crushed,
            "error": r.error,
        }


def shots(
    scenes: Sequence[Any],
    geometries: Mapping[str, ObjectGeometry],
    *,
    model: Any,
    method: str,
    policy: Any,
    policy_name: str,
    seed: int = 0,
    width: int = 480,
    height: int = 360,
    progress: Callable[[str], None] | None = None,
) -> list[Shot]:
    """For each scene: its demonstration replayed (the person's order and recorded poses), then ``method``'s order
    at ``policy``'s poses, each rendered at the end (perspective and top view). In this process: a handful of
    episodes for a report, not a batch. A failed episode keeps its reason and has no images."""
    from packseq.sim.episode import RecordedPoses
    from packseq.sim.render import png_bytes

    out: list[Shot] = []
    for scene in scenes:
        objects = [p.object for p in scene.placements]
        runs: list[tuple[str, list[str], Any, str]] = [(HUMAN, objects, RecordedPoses(scene), "recorded")]
        runs.append((method, order_for(method, objects, model, seed=scene_seed(seed, scene.name)), None, policy_name))
        for name, order, poses, poses_name in runs:
            if progress is not None:
                progress(f"{scene.name} {name}")
            kept: list[Any] = []
            try:
                result = run_episode(
                    order,
                    poses if poses is not None else PolicyPoses(policy, policy_name),
                    geometries,
                    name=scene.name,
                    method=name,
                    keep=kept,
                )
            except PackseqError as exc:
                result = EpisodeResult(scene.name, name, error=str(exc))
            result.participant = str(scene.participant)
            shot = Shot(scene.name, name, poses_name, result)
            if kept:
                shot.perspective = png_bytes(kept[0], "perspective", width=width, height=height)
                shot.top = png_bytes(kept[0], "top", width=width, height=height)
            out.append(shot)
    return out
