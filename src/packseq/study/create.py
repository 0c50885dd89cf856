"""Making a study: scenes from a BoxED dataset, a balanced schedule, and every trial's order computed up
front (so the study is reproducible from the database alone and the model is not needed while it runs)."""

from __future__ import annotations

import hashlib
import os
import random
import re
import secrets
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from packseq.catalogue.attributes import load_attributes
from packseq.errors import InputError, quote
from packseq.markov.decoding import DEFAULT_BEAM_WIDTH
from packseq.planning.options import PlanOptions
from packseq.study.errors import StudyConfigError, StudyExistsError
from packseq.study.objectsets import DEFAULT_VOLUME, ObjectSet, copy_limits, random_object_sets, volume_fraction
from packseq.study.schedule import Condition, make_schedule, parse_conditions
from packseq.study.store import DEFAULT_LEASE_MINUTES, NewTrial, StudyStore

__all__ = ["MAX_TRIALS_PER_CONDITION", "MIN_OBJECTS", "OBJECT_SETS", "create_study", "default_study_id", "trial_seed"]

MAX_TRIALS_PER_CONDITION = 100_000
"""Most trials per condition a study may schedule (every order is planned and stored at creation)."""

MIN_OBJECTS = 2
"""A scene needs at least this many packed objects: with one there is no order to judge."""
OBJECT_SETS = ("boxed", "random")
"""Where a trial's objects come from: a BoxED scene's table, or a random set filling a band of the box."""
VOLUME_SOURCE = (
    "shipped attribute file: volume_cm3, else the dimensions_mm bounding box; box 0.345987 x 0.227554 x 0.1637639 m"
)
_STUDY_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")

Progress = Callable[[int, int], None]


def default_study_id(path: str | os.PathLike[str]) -> str:
    """The database file's stem, reduced to URL-safe characters (``turing 2.db`` -> ``turing-2``)."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", Path(path).stem).strip("-.") or "study"
    return stem[:64]


def trial_seed(seed: int, position: int) -> int:
    """A per-trial seed derived from the study seed, stable across Python versions."""
    return int.from_bytes(hashlib.sha256(f"{seed}:{position}".encode()).digest()[:4], "big")


def create_study(
    db: str | os.PathLike[str],
    *,
    scenes: str | os.PathLike[str],
    conditions: str | Sequence[str],
    trials_per_condition: int,
    model: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    study_id: str | None = None,
    beam_width: int = DEFAULT_BEAM_WIDTH,
    lease_minutes: float = DEFAULT_LEASE_MINUTES,
    progress: Progress | None = None,
    object_sets: str = "boxed",
    volume: tuple[float, float] = DEFAULT_VOLUME,
) -> StudyStore:
    """Create the study database ``db`` and return its store.

    ``conditions`` as for :func:`packseq.study.schedule.parse_conditions`; ``model`` is a model file
    (``None`` = the default model) and is loaded only if some condition needs the planner. ``seed`` fixes
    the schedule, the random orders and any sampling; without one a seed is drawn and recorded.
    ``object_sets`` is ``"boxed"`` (each trial shows a BoxED scene's objects) or ``"random"`` (sets drawn to
    fill ``volume`` of the box, :mod:`packseq.study.objectsets`; a ``real`` trial still shows a BoxED scene,
    the only sets with a human order, as in the thesis's Turing test).
    """
    from packseq import __version__
    from packseq.data import Dataset

    db = Path(db)
    if db.exists():
        raise StudyExistsError(f"{db} already exists; refusing to overwrite a study (choose another path)")
    parsed = parse_conditions(conditions)
    study_id = study_id or default_study_id(db)
    if not _STUDY_ID.match(study_id):
        raise StudyConfigError(f"study id {study_id!r} must be 1-64 letters, digits, '_', '.' or '-'")
    if not 1 <= trials_per_condition <= MAX_TRIALS_PER_CONDITION:
        raise StudyConfigError(
            f"trials per condition must be from 1 to {MAX_TRIALS_PER_CONDITION:,}, got {quote(trials_per_condition)}"
        )
    try:
        PlanOptions(beam_width=beam_width)
    except InputError as exc:
        raise StudyConfigError(str(exc)) from None
    if object_sets not in OBJECT_SETS:
        raise StudyConfigError(f"object sets {object_sets!r}: expected one of {', '.join(OBJECT_SETS)}")
    if seed is None:
        seed = secrets.randbelow(2**31)

    needs_model = any(c.kind == "planner" for c in parsed)
    loaded = _load_model(model) if needs_model else None
    if loaded is not None:
        methods = [m for m in getattr(loaded, "methods", ()) if m != "random"]
        if methods:
            parse_conditions([c.name for c in parsed], methods)  # every method must be one this model has

    dataset = Dataset.open(scenes, skip_invalid=True)
    eligible = {s.name: s for s in dataset if len(s.order) >= MIN_OBJECTS}
    skipped = [{"scene": s.scene, "reason": s.reason} for s in dataset.skipped]
    skipped += [
        {"scene": s.name, "reason": f"{len(s.order)} packed object(s); a trial needs at least {MIN_OBJECTS}"}
        for s in dataset
        if s.name not in eligible
    ]
    if not eligible:
        listed = "; ".join(f"{s['scene']}: {s['reason']}" for s in skipped[:5]) + ("; ..." if len(skipped) > 5 else "")
        raise StudyConfigError(
            f"{scenes}: no scene has at least {MIN_OBJECTS} packed objects" + (f" (skipped {listed})" if listed else "")
        )
    rng = random.Random(seed)
    attributes = load_attributes()
    drawn: dict[str, ObjectSet] = {}
    if object_sets == "random":
        squares = -(-trials_per_condition // len(parsed))
        limits = copy_limits([o.object for o in s.initial] for s in dataset)
        drawn = {
            s.name: s
            for s in random_object_sets(
                squares * len(parsed), limits=limits, volume=volume, attributes=attributes, rng=rng
            )
        }
        schedule = make_schedule(list(drawn), [c.name for c in parsed], trials_per_condition, rng)
    else:
        schedule = make_schedule(list(eligible), [c.name for c in parsed], trials_per_condition, rng)

    real_scenes = _cycle(list(eligible), rng)  # random sets: the real condition's trials show BoxED scenes
    by_name = {c.name: c for c in parsed}
    trials: list[NewTrial] = []
    total = len(schedule.trials)
    for done, slot in enumerate(schedule.trials, start=1):
        condition = by_name[slot.condition]
        if drawn and condition.kind != "real":
            name, objects, human = slot.scene, list(drawn[slot.scene].objects), list(drawn[slot.scene].objects)
        else:
            name = next(real_scenes) if drawn else slot.scene
            human = list(eligible[name].order)
            objects = sorted(human)
        order, detail = _order_for(condition, human, objects, loaded, trial_seed(seed, slot.position), beam_width)
        detail["object_set"] = "random" if drawn and condition.kind != "real" else "boxed"
        fraction = volume_fraction(objects, attributes)
        if fraction is not None:
            detail["volume_fraction"] = round(fraction, 4)
        trials.append(NewTrial(slot.position, slot.block, slot.condition, name, objects, order, detail))
        if progress is not None:
            progress(done, total)

    config = {
        "dataset": str(Path(scenes).resolve()),
        "scenes_in_dataset": len(dataset),
        "scenes_skipped": skipped,
        "scenes_eligible": len(eligible),
        "min_objects": MIN_OBJECTS,
        "beam_width": beam_width,
        "schedule": "blocks of every condition, scenes in spread Latin squares (docs/study.md)",
        "scene_balanced": schedule.scene_balanced,
        "scenes_reused": schedule.scenes_reused,
        "object_sets": object_sets,
        **({"volume": list(volume), "volume_source": VOLUME_SOURCE} if drawn else {}),
        "packseq_version": __version__,
    }
    return StudyStore.create(
        db,
        study_id=study_id,
        seed=seed,
        conditions=[c.to_dict() for c in parsed],
        trials_per_condition=trials_per_condition,
        trials=trials,
        config=config,
        model=None if loaded is None else _provenance(loaded, model),
        lease_minutes=lease_minutes,
    )


def _cycle(names: list[str], rng: random.Random) -> Iterator[str]:
    """BoxED scenes for ``real`` trials: every scene once (shuffled) before any repeats."""
    while True:
        batch = names[:]
        rng.shuffle(batch)
        yield from batch


def _load_model(path: str | os.PathLike[str] | None) -> Any:
    from packseq.modelfile import load_model

    return load_model(path)


def _provenance(model: Any, path: str | os.PathLike[str] | None) -> dict[str, Any]:
    """Where the model came from and what it is, so the study says which model its orders came from."""
    record: dict[str, Any] = {"file": None if path is None else str(Path(path).resolve()), "default": path is None}
    if path is not None and Path(path).is_file():
        record["sha256"] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    record["provenance"] = dict(getattr(model, "provenance", {}) or {})
    families = getattr(model, "families", None)
    if families:
        record["families"] = sorted(families)
    return record


def _order_for(
    condition: Condition,
    human_order: Sequence[str],
    objects: list[str],
    model: Any,
    seed: int,
    beam_width: int,
) -> tuple[list[str], dict[str, Any]]:
    """The order a trial shows, and what to record about how it was made."""
    if condition.kind == "real":
        return list(human_order), {}
    if condition.kind == "random":
        order = objects[:]
        random.Random(seed).shuffle(order)
        return order, {"seed": seed}
    from packseq.planning.planner import Planner

    options = PlanOptions(
        method=condition.method,
        beam_width=beam_width,
        max_length=condition.max_length,
        seed=seed,
        sample=condition.sample,
    )
    planner = Planner(model, options)
    plan = planner.plan(objects)
    order = list(plan.plan)
    chunks = [list(c) for c in plan.chunks]
    unreachable = list(plan.unreachable)
    missing = Counter(objects) - Counter(order)
    extra = Counter(order) - Counter(objects)
    if extra:
        raise StudyConfigError(
            f"planner method {condition.method!r} returned objects not on the table: {sorted(extra.elements())}"
        )
    if missing:  # objects the model cannot place: shown last, as the planner reports them
        need = missing.copy()
        for obj in [*unreachable, *sorted(missing.elements())]:
            if need[obj] > 0:
                order.append(obj)
                need[obj] -= 1
    detail: dict[str, Any] = {
        "seed": seed,
        "method": condition.method,
        "max_length": condition.max_length,
        "chunks": chunks,
    }
    if condition.sample:
        detail["sample"] = True
        detail["temperature"] = planner.temperature
    if unreachable or missing:
        detail["unreachable"] = sorted(missing.elements()) if missing else unreachable
    return order, detail
