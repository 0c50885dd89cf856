"""Which objects a per-object figure shows, and the box they are placed in."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from packseq.catalogue import CATALOGUE, resolve
from packseq.errors import InputError

BOX_WIDTH_M = 0.345987
"""Inner size along the box's x axis (placement translation index 0), m (shared/reference/object-facts.md)."""
BOX_LENGTH_M = 0.227554
"""Inner size along the box's z axis (placement translation index 2), m."""
BOX_HEIGHT_M = 0.1637639
"""Inner height along y (translation index 1, normalised to [0, 1]), m."""

THESIS_OBJECTS = ("012 strawberry", "008 pudding box", "021 bleach cleanser")
"""The three objects of thesis Figures 4.11 and 4.12."""


def parse_objects(objects: str | Sequence[str] | None) -> list[str] | None:
    """Canonical keys from ``"strawberry, pudding box"`` or a list; ``None`` means every object."""
    if objects is None:
        return None
    names = [n.strip() for n in objects.split(",")] if isinstance(objects, str) else [str(n).strip() for n in objects]
    names = [n for n in names if n]
    if not names:
        raise InputError(f"--objects {objects!r} names no object; expected e.g. 'strawberry,pudding box'")
    keys: list[str] = []
    for n in names:
        key = resolve(n)
        if key not in keys:
            keys.append(key)
    return keys


def label(key: str) -> str:
    """Display name of a catalogue key (other vocabularies show as written)."""
    return CATALOGUE[key].name if key in set(CATALOGUE.keys) else key


def placements_by_object(dataset: Iterable[Any], objects: Sequence[str] | None) -> dict[str, list[Any]]:
    """Cleaned placements grouped by object key, in catalogue order (or the order asked for)."""
    grouped: dict[str, list[Any]] = {}
    for scene in dataset:
        for placement in scene.placements:
            grouped.setdefault(placement.object, []).append((scene, placement))
    if objects is None:
        order = {k: i for i, k in enumerate(CATALOGUE.keys)}
        return {k: grouped[k] for k in sorted(grouped, key=lambda k: (order.get(k, len(order)), k))}
    missing = [k for k in objects if k not in grouped]
    if missing:
        raise InputError(f"the dataset has no placement of {', '.join(map(repr, missing))}")
    return {k: grouped[k] for k in objects}


def grid_shape(n: int, max_cols: int) -> tuple[int, int]:
    """Rows and columns for ``n`` small multiples."""
    cols = min(n, max_cols)
    return int(np.ceil(n / cols)), cols
