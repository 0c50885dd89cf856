"""Poses for a whole packing order: each object is suggested on the box as the earlier suggestions left it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from packseq.data.heightmap import BoxState, place
from packseq.placement.base import Suggestion

__all__ = ["place_sequence"]


def place_sequence(method: Any, objects: Sequence[str], state: BoxState | None = None) -> list[Suggestion]:
    """One suggestion per object of ``objects`` in order; the box state is updated after each (a copy is used)."""
    box = BoxState() if state is None else state.copy()
    out = []
    for key in objects:
        s = method.suggest(key, box)
        box.add(place(method.geometry_of(key), s.position, s.rotation))
        out.append(s)
    return out
