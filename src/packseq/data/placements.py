"""What the placements show, before any model: ``packseq data placements``.

Per object type: the resting-face distribution, where in the box it goes (a 3 x 3 grid over the floor, and
corner / wall / centre), its mean height, how often it lands on another object, and the place translations
outside BoxED's stated ranges with what they are. Raw events are counted for the out-of-frame figures (the
dataset's own unit); everything else uses the cleaned placements. ``centre_inside`` counts the out-of-frame
translations whose bounding-box centre (the mesh origin moved by the fitted offset, packseq.data.faces) lies
inside the box: for those the translation is outside only because the mesh origin is off the object.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any

import numpy as np

from packseq.data.boxframe import (
    BOX_HEIGHT_M,
    HALF,
    OUT_OF_FRAME_KINDS,
    out_of_frame_kind,
    rotation_in_box,
    to_box_metres,
)
from packseq.data.faces import fit_geometries, raw_face
from packseq.data.heightmap import dataset_steps, place

__all__ = ["placement_summary", "region"]


ON_OBJECT_M = 0.02
"""A placement lands on another object when the bottom of its own bounding box is this high above the floor (m):
it cannot float, so something is under it. (The height map under its footprint is not used: neighbours' boxes,
with judged sizes, often reach a cell into the footprint without being under the object.)"""
THIRDS = ("-", "0", "+")


def region(translation: Any) -> tuple[str, str]:
    """``(grid cell, zone)``: thirds along x and z like ``"-x+z"``, and ``corner`` / ``wall`` / ``centre``."""
    t = np.clip(np.asarray(translation, dtype=float), -1, 1)
    ix = min(int((t[0] + 1) / (2 / 3)), 2)
    iz = min(int((t[2] + 1) / (2 / 3)), 2)
    outer = (ix != 1) + (iz != 1)
    return f"{THIRDS[ix]}x{THIRDS[iz]}z", ("centre", "wall", "corner")[outer]


def placement_summary(scenes: Iterable[Any]) -> dict[str, Any]:
    """The report as a JSON-ready dict."""
    scenes = list(scenes)
    geometries = fit_geometries(scenes)
    steps = dataset_steps(scenes, geometries)
    events = [(s.name, e) for s in scenes for e in s.events]
    kept = {(s.name, p.event) for s in scenes for p in s.placements}
    out_events: Counter[str] = Counter()
    out_kept: Counter[str] = Counter()
    out_by_object: dict[str, Counter[str]] = {}
    centred: Counter[str] = Counter()
    for name, e in events:
        kind = out_of_frame_kind(e.place.translation)
        if kind is None:
            continue
        box = place(geometries[e.object], to_box_metres(e.place.translation), rotation_in_box(e.place.rotation))
        centred[kind] += bool(
            abs(box.centre[0]) <= HALF[0] and abs(box.centre[2]) <= HALF[2] and 0 <= box.centre[1] <= BOX_HEIGHT_M
        )
        out_events[kind] += 1
        out_kept[kind] += (name, e.index) in kept
        out_by_object.setdefault(e.object, Counter())[kind] += 1

    per: dict[str, dict[str, Any]] = {}
    for step in steps:
        g = geometries[step.object]
        obj = place(g, step.position, step.rotation)
        entry = per.setdefault(
            step.object,
            {
                "n": 0,
                "faces": Counter(),
                "cells": Counter(),
                "zones": Counter(),
                "heights": [],
                "bottoms": [],
                "on_object": 0,
            },
        )
        entry["n"] += 1
        entry["faces"][g.raw_face_name(raw_face(step.rotation))] += 1
        cell, zone = region(step.translation)
        entry["cells"][cell] += 1
        entry["zones"][zone] += 1
        entry["heights"].append(float(step.position[1]))
        entry["bottoms"].append(obj.bottom)
        entry["on_object"] += obj.bottom >= ON_OBJECT_M

    objects = {}
    for key in sorted(per):
        e = per[key]
        n = e["n"]
        objects[key] = {
            "n": n,
            "faces": {f: round(c / n, 4) for f, c in e["faces"].most_common()},
            "zones": {z: round(c / n, 4) for z, c in e["zones"].most_common()},
            "cells": dict(sorted(e["cells"].items())),
            "mean_height_m": round(float(np.mean(e["heights"])), 4),
            "mean_bottom_m": round(float(np.mean(e["bottoms"])), 4),
            "on_object": round(e["on_object"] / n, 4),
            "out_of_frame_events": dict(out_by_object.get(key, Counter())),
            "geometry": geometries[key].to_dict(),
        }
    return {
        "scenes": len(scenes),
        "events": len(events),
        "placements": len(steps),
        "out_of_frame": {
            "events": sum(out_events.values()),
            "kept_placements": sum(out_kept.values()),
            "centre_inside": sum(centred.values()),
            "by_kind": {
                k: {
                    "events": out_events[k],
                    "kept": out_kept[k],
                    "centre_inside": centred[k],
                    "meaning": OUT_OF_FRAME_KINDS[k],
                }
                for k in OUT_OF_FRAME_KINDS
            },
        },
        "on_object_threshold_m": ON_OBJECT_M,
        "objects": objects,
    }
