"""Random object sets for a study, drawn the way BoxED drew its scenes (thesis §4.1.1, §4.3.3).

BoxED's scenes, and the thesis's Turing test after them, put on the table a random subset of the 24 objects
whose bounding-box volumes sum to 70-90% of the box's inner volume. Here an object's volume is
:attr:`packseq.catalogue.attributes.ObjectAttributes.volume` from the attribute file (the shipped file's
``volume_cm3`` figures, each with its source, else the bounding box of ``dimensions_mm``), and the box is the
BoxED inner size :data:`packseq.catalogue.attributes.BOXED_BOX_M` (0.345987 × 0.227554 × 0.1637639 m, from
GitHub ``NunoDuarte/herb``; docs/study.md). A set never holds more copies of an object than some BoxED scene
had on its table (:func:`copy_limits`).
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from packseq.catalogue.attributes import BOXED_BOX_M, AttributeTable, load_attributes
from packseq.study.errors import StudyConfigError

__all__ = [
    "DEFAULT_VOLUME",
    "MAX_ATTEMPTS",
    "ObjectSet",
    "box_volume_cm3",
    "copy_limits",
    "parse_volume_range",
    "random_object_sets",
    "volume_fraction",
]

DEFAULT_VOLUME = (0.7, 0.9)
"""The thesis's band: objects fill 70-90% of the box volume."""
MAX_ATTEMPTS = 10_000
"""Draws tried per set before the band is declared unreachable with these objects."""


@dataclass(frozen=True, slots=True)
class ObjectSet:
    """One drawn set: sorted object keys (with copies) and the fraction of the box their volumes fill."""

    name: str
    objects: tuple[str, ...]
    volume_fraction: float


def box_volume_cm3(box_m: Sequence[float] = BOXED_BOX_M) -> float:
    """The box's inner volume in cm³."""
    return math.prod(box_m) * 1e6


def parse_volume_range(text: str) -> tuple[float, float]:
    """``"0.7:0.9"`` -> ``(0.7, 0.9)``: fractions of the box volume, 0 < low <= high."""
    parts = text.split(":")
    if len(parts) != 2:
        raise StudyConfigError(f"--volume {text!r}: expected LOW:HIGH fractions of the box volume, e.g. 0.7:0.9")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise StudyConfigError(f"--volume {text!r}: LOW and HIGH must be numbers, e.g. 0.7:0.9") from None
    if not (math.isfinite(low) and math.isfinite(high)) or low <= 0 or low > high or high > 1:
        raise StudyConfigError(f"--volume {text!r}: expected 0 < LOW <= HIGH <= 1 (fractions of the box), e.g. 0.7:0.9")
    return low, high


def copy_limits(initial_sets: Iterable[Iterable[str]]) -> dict[str, int]:
    """Most copies of each object seen on one scene's table."""
    limits: dict[str, int] = {}
    for objects in initial_sets:
        for name, count in Counter(objects).items():
            limits[name] = max(limits.get(name, 0), count)
    return limits


def volume_fraction(
    objects: Iterable[str], attributes: AttributeTable | None = None, *, box_m: Sequence[float] = BOXED_BOX_M
) -> float | None:
    """Fraction of the box the objects' volumes fill; ``None`` when an object is not in the attribute file."""
    table = attributes or load_attributes()
    total = 0.0
    for name in objects:
        if name not in table:
            return None
        total += table[name].volume
    return total / box_volume_cm3(box_m)


def random_object_sets(
    count: int,
    *,
    limits: Mapping[str, int],
    volume: tuple[float, float] = DEFAULT_VOLUME,
    attributes: AttributeTable | None = None,
    rng: random.Random,
    min_objects: int = 2,
    box_m: Sequence[float] = BOXED_BOX_M,
) -> list[ObjectSet]:
    """``count`` sets filling ``volume`` of the box, each within ``limits`` copies per object.

    Each draw picks a target uniformly in the band, shuffles every allowed copy and adds objects until the
    volume reaches the target; a draw that overshoots the upper bound (or has fewer than ``min_objects``) is
    rejected and redrawn. The uniform target spreads the sets over the whole band (stopping at the lower bound
    would pile them up just above it); rejection, unlike trimming, does not favour small objects.
    """
    table = attributes or load_attributes()
    low, high = volume
    box = box_volume_cm3(box_m)
    missing = sorted(n for n in limits if n not in table)
    if missing:
        raise StudyConfigError(f"no volume for {missing} in the attribute file {table.path}")
    pool = sorted(name for name, copies in limits.items() for _ in range(copies))
    sizes = {name: table[name].volume / box for name in limits}
    if sum(sizes[n] for n in pool) < low:
        raise StudyConfigError(
            f"--volume {low:g}:{high:g}: all allowed copies fill only {sum(sizes[n] for n in pool):.0%} of the box"
        )
    sets: list[ObjectSet] = []
    for i in range(count):
        for _ in range(MAX_ATTEMPTS):
            target = rng.uniform(low, high)
            rng.shuffle(pool)
            chosen: list[str] = []
            filled = 0.0
            for name in pool:
                if filled >= target:
                    break
                chosen.append(name)
                filled += sizes[name]
            if low <= filled <= high and len(chosen) >= min_objects:
                sets.append(ObjectSet(f"set-{i + 1:03d}", tuple(sorted(chosen)), filled))
                break
        else:
            raise StudyConfigError(
                f"--volume {low:g}:{high:g}: no set of at least {min_objects} objects in that band found in "
                f"{MAX_ATTEMPTS} draws (widen the band)"
            )
    return sets
