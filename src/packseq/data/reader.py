"""Reading one scene folder into a :class:`~packseq.data.scene.Scene` (metadata only, no trajectories).

This is also where the cleaning rule lives: a unique id placed more than once is kept once in the
order, at its final placement, and the scene records a :class:`Replacement` (see docs/data.md).
"""

from __future__ import annotations

import functools
import os
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from packseq.catalogue import resolve
from packseq.data import layout
from packseq.data.poses import Pose
from packseq.data.scene import Anomaly, Event, InitialObject, Placement, Replacement, Scene
from packseq.data.trajectory import Lazy, lazy_trajectory
from packseq.data.validate import (
    expect_dict,
    expect_list,
    expect_rotation,
    expect_str,
    expect_vector,
    parse_json,
    read_bytes,
    stack,
)
from packseq.errors import DataError, UnknownObjectError

__all__ = ["ROTATION_TOLERANCE", "clean", "read_scene"]

EVENT_KEYS = ("id", "pickRotation", "pickTranslation", "placeRotation", "placeTranslation")
INITIAL_KEYS = ("name", "rotation", "translation")
ROTATION_TOLERANCE = 0.02
"""Largest |R Rᵀ - I| entry accepted silently; above it the loader reports an anomaly."""


def read_scene(path: Path, participant: int, scene: int) -> Scene:
    """Read and check one scene folder; raises :class:`DataError` naming the file and field."""
    name = layout.scene_name(participant, scene)
    try:
        files = set(os.listdir(path))
    except OSError as exc:
        raise DataError(f"cannot list scene folder ({exc.strerror})", path=path) from None
    anomalies: list[Anomaly] = []

    events = _read_events(path / layout.PICKPLACE)
    placements, replacements = clean(events, path)
    initial = _read_initial(path / layout.INITIAL)

    traj_files = {layout.trajectory_file(e.id) for e in events}
    for e in events:
        if layout.trajectory_file(e.id) not in files:
            raise DataError(
                f"missing trajectory file for event {e.index} ({e.id!r})",
                path=path / layout.trajectory_file(e.id),
            )
    known = traj_files | {layout.PICKPLACE, layout.INITIAL, layout.HEADSET, layout.IMAGE}
    for extra in sorted(files - known):
        kind = "orphan_trajectory" if extra.endswith(layout.TRAJECTORY_SUFFIX) else "unexpected_file"
        anomalies.append(Anomaly(name, kind, f"{extra!r} is not referenced by {layout.PICKPLACE}"))

    left, surplus = _left_on_table(initial, placements)
    for key, n in surplus.items():
        anomalies.append(
            Anomaly(name, "packed_not_on_table", f"{n} more {key!r} packed than {layout.INITIAL} lists on the table")
        )
    anomalies.extend(_pose_anomalies(name, events))

    headset = lazy_trajectory(path / layout.HEADSET) if layout.HEADSET in files else None
    image = Lazy(lambda: _read_image(path / layout.IMAGE)) if layout.IMAGE in files else None
    return Scene(
        participant=participant,
        scene=scene,
        path=path,
        events=events,
        placements=placements,
        replacements=replacements,
        initial=initial,
        left_on_table=left,
        anomalies=tuple(anomalies),
        _headset=headset,
        _image=image,
    )


def _read_events(file: Path) -> tuple[Event, ...]:
    raw = read_bytes(file)
    data = expect_list(parse_json(raw, file), file, None)
    columns = _columns(
        data,
        raw,
        EVENT_KEYS,
        {"pickRotation": (3, 3), "pickTranslation": (3,), "placeRotation": (3, 3), "placeTranslation": (3,)},
    )
    if columns is None:
        return tuple(_read_events_strict(data, file))
    events = []
    for i, item in enumerate(data):
        ident = item["id"]
        match = layout.EVENT_ID_RE.match(ident)
        if not match:
            raise DataError(
                f"id {ident!r} does not look like '<number> <name>(Clone)-<unique id>'", path=file, field=f"[{i}].id"
            )
        key = _resolve(match.group("name"), file, f"[{i}].id")
        pick = Pose(columns["pickRotation"][i], columns["pickTranslation"][i])
        place = Pose(columns["placeRotation"][i], columns["placeTranslation"][i])
        events.append(Event(i, ident, key, match.group("uid"), pick, place))
    return tuple(events)


def _columns(
    data: list[Any], raw: bytes, keys: tuple[str, ...], shapes: dict[str, tuple[int, ...]]
) -> dict[str, Any] | None:
    """Every field of every record as one array per key (strings stay lists), or ``None`` if anything is off.

    This is the quick path; ``None`` sends the caller to the per-field checks that name the bad field.
    """
    if b"true" in raw or b"false" in raw:
        return None
    try:
        if not all(type(d) is dict and len(d) == len(keys) for d in data):
            return None
        columns: dict[str, Any] = {k: [d[k] for d in data] for k in keys}
    except KeyError:
        return None
    for key, shape in shapes.items():
        arr = stack(columns[key], (len(data), *shape)) if data else np.empty((0, *shape))
        if arr is None:
            return None
        columns[key] = arr
    if not all(type(v) is str for k in keys if k not in shapes for v in columns[k]):
        return None
    return columns


def _read_events_strict(data: list[Any], file: Path) -> list[Event]:
    events = []
    for i, raw in enumerate(data):
        where = f"[{i}]"
        item = expect_dict(raw, file, where, EVENT_KEYS)
        ident = expect_str(item["id"], file, f"{where}.id")
        match = layout.EVENT_ID_RE.match(ident)
        if not match:
            raise DataError(
                f"id {ident!r} does not look like '<number> <name>(Clone)-<unique id>'", path=file, field=f"{where}.id"
            )
        key = _resolve(match.group("name"), file, f"{where}.id")
        pick = Pose(
            expect_rotation(item["pickRotation"], file, f"{where}.pickRotation"),
            expect_vector(item["pickTranslation"], file, f"{where}.pickTranslation"),
        )
        place = Pose(
            expect_rotation(item["placeRotation"], file, f"{where}.placeRotation"),
            expect_vector(item["placeTranslation"], file, f"{where}.placeTranslation"),
        )
        events.append(Event(i, ident, key, match.group("uid"), pick, place))
    return events


def _read_initial(file: Path) -> tuple[InitialObject, ...]:
    raw = read_bytes(file)
    data = expect_list(parse_json(raw, file), file, None)
    columns = _columns(data, raw, INITIAL_KEYS, {"rotation": (3, 3), "translation": (3,)})
    if columns is None:
        return tuple(_read_initial_strict(data, file))
    out = []
    for i, name in enumerate(columns["name"]):
        match = layout.INITIAL_NAME_RE.match(name)
        key = _resolve(match.group("name") if match else name, file, f"[{i}].name")
        out.append(InitialObject(name, key, Pose(columns["rotation"][i], columns["translation"][i])))
    return tuple(out)


def _read_initial_strict(data: list[Any], file: Path) -> list[InitialObject]:
    out = []
    for i, raw in enumerate(data):
        where = f"[{i}]"
        item = expect_dict(raw, file, where, INITIAL_KEYS)
        name = expect_str(item["name"], file, f"{where}.name")
        match = layout.INITIAL_NAME_RE.match(name)
        key = _resolve(match.group("name") if match else name, file, f"{where}.name")
        pose = Pose(
            expect_rotation(item["rotation"], file, f"{where}.rotation"),
            expect_vector(item["translation"], file, f"{where}.translation"),
        )
        out.append(InitialObject(name, key, pose))
    return out


@functools.lru_cache(maxsize=512)
def _resolve_cached(name: str) -> str:
    return resolve(name)


def _resolve(name: str, file: Path, field: str) -> str:
    try:
        return _resolve_cached(name)
    except UnknownObjectError as exc:
        raise DataError(str(exc), path=file, field=field) from None


def clean(events: tuple[Event, ...], folder: Path) -> tuple[tuple[Placement, ...], tuple[Replacement, ...]]:
    """The cleaned placements (each unique id once, at its last event, in the order of those events)."""
    by_id: dict[str, list[int]] = {}
    for e in events:
        by_id.setdefault(e.id, []).append(e.index)
    finals = sorted((indices[-1], ident) for ident, indices in by_id.items())
    placements = []
    replacements = []
    for step, (index, ident) in enumerate(finals):
        e = events[index]
        replaced = len(by_id[ident]) > 1
        placements.append(
            Placement(
                step=step,
                event=index,
                id=ident,
                object=e.object,
                unique_id=e.unique_id,
                pick=e.pick,
                place=e.place,
                replaced=replaced,
                trajectory_path=folder / layout.trajectory_file(ident),
                _trajectory=lazy_trajectory(folder / layout.trajectory_file(ident)),
            )
        )
        if replaced:
            replacements.append(Replacement(ident, e.object, e.unique_id, tuple(by_id[ident]), step))
    return tuple(placements), tuple(replacements)


def _left_on_table(
    initial: tuple[InitialObject, ...], placements: tuple[Placement, ...]
) -> tuple[tuple[str, ...], dict[str, int]]:
    """Initial multiset minus packed multiset, and what was packed beyond what was on the table."""
    remaining = Counter(o.object for o in initial)
    remaining.subtract(Counter(p.object for p in placements))
    left = tuple(sorted(Counter({k: n for k, n in remaining.items() if n > 0}).elements()))
    surplus = {k: -n for k, n in sorted(remaining.items()) if n < 0}
    return left, surplus


def _pose_anomalies(name: str, events: tuple[Event, ...]) -> list[Anomaly]:
    out: list[Anomaly] = []
    if not events:
        return out
    place = np.array([e.place.translation for e in events])
    outside = (np.abs(place[:, 0]) > 1.0) | (place[:, 1] < 0.0) | (place[:, 1] > 1.0) | (np.abs(place[:, 2]) > 1.0)
    for i in np.flatnonzero(outside):
        e = events[i]
        x, y, z = (float(v) for v in e.place.translation)
        # the values as written (shortest round-trip repr): y = 1.0000003 must not print as an in-range 1.000
        off = [
            f"{axis} = {v!r}" for axis, v, lo in (("x", x, -1.0), ("y", y, 0.0), ("z", z, -1.0)) if not lo <= v <= 1.0
        ]
        out.append(
            Anomaly(
                name,
                "place_out_of_range",
                f"event {e.index} ({e.id!r}) placeTranslation ({x!r}, {y!r}, {z!r}) is outside the box frame "
                f"(x, z in [-1, 1], y in [0, 1]): {', '.join(off)}",
            )
        )
    for label, attr in (("pickRotation", "pick"), ("placeRotation", "place")):
        r = np.array([getattr(e, attr).rotation for e in events])
        err = np.abs(r @ r.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
        for i in np.flatnonzero(err > ROTATION_TOLERANCE):
            out.append(
                Anomaly(name, "not_a_rotation", f"event {i} {label} is not orthonormal (max |RRᵀ-I| = {err[i]:.3f})")
            )
    return out


def _read_image(path: Path) -> Any:
    from packseq._extras import require

    require("plots", "PIL", feature="reading the top-down images")
    import io

    from PIL import Image, UnidentifiedImageError

    data = read_bytes(path)  # a regular file of bounded size: a FIFO or /dev/zero must not hang or fill memory
    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
            return img.copy()
    except UnidentifiedImageError:
        raise DataError(
            "cannot read image (not an image format Pillow knows, or its header is corrupt)", path=path
        ) from None
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise DataError(f"cannot read image ({exc})", path=path) from None
