"""The ``placement`` section of a model file: the learned placement model with its provenance.

A model file without the section loads as before (``Model.placement is None``). The section carries its own
schema tag (``packseq-placement/1``), so a newer layout is refused by name without touching the rest of the
file, and a section written for another box size is refused (see ``LearnedPlacement.from_dict``).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

from packseq.errors import ModelError, kind

__all__ = ["Fields", "section_from_dict", "section_to_dict", "train_placements", "train_section"]

T = TypeVar("T")
_MISSING: Any = object()


class Fields:
    """Reads a section's JSON field by field; a missing or wrong field raises ModelError naming its path (like
    ``placement.box_m``) and what was expected there, never Python's own exception text."""

    def __init__(self, origin: str) -> None:
        self.origin = origin

    def error(self, path: str, expected: str, value: Any = _MISSING) -> ModelError:
        where = f"{self.origin}.{path}" if path else self.origin
        if value is _MISSING:
            return ModelError(f"{where}: missing (expected {expected})")
        return ModelError(f"{where}: expected {expected}; got {kind(value)}")

    def get(self, doc: Mapping[str, Any], path: str, expected: str, *, default: Any = _MISSING) -> Any:
        """``doc``'s last key of ``path``; missing raises unless a ``default`` is given."""
        key = path.rsplit(".", 1)[-1]
        if key not in doc:
            if default is _MISSING:
                raise self.error(path, expected)
            return default
        return doc[key]

    def obj(self, value: Any, path: str, expected: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(path, expected, value)
        return value

    def number(self, value: Any, path: str, expected: str = "a number") -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(path, expected, value)
        return float(value)

    def integer(self, value: Any, path: str, expected: str = "a whole number") -> int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise self.error(path, expected, value)
        return int(value)

    def numbers(self, value: Any, path: str, expected: str, length: int | None = None) -> list[float]:
        """A list of numbers (of ``length`` if given)."""
        if not isinstance(value, list) or (length is not None and len(value) != length):
            if isinstance(value, list):
                raise ModelError(f"{self.origin}.{path}: expected {expected}; got a list of {len(value)}")
            raise self.error(path, expected, value)
        return [self.number(v, f"{path}[{n}]", expected) for n, v in enumerate(value)]

    def table(self, value: Any, path: str, expected: str, item: Callable[[Any, str], T]) -> dict[str, T]:
        """An object of named entries, each read by ``item(value, its path)``."""
        return {str(k): item(v, f"{path}.{k}") for k, v in self.obj(value, path, expected).items()}


def train_section(scenes: Sequence[Any], *, source: str) -> Any:
    """Fit the learned placement model on BoxED scenes and record where it came from."""
    from packseq import __version__
    from packseq.placement.learned import LearnedPlacement

    model = LearnedPlacement().fit(scenes)
    model.provenance_ = {
        "source": source,
        "scenes": len(scenes),
        "placements": sum(len(s.placements) for s in scenes),
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    return model


def section_to_dict(model: Any) -> dict[str, Any]:
    """The section's JSON (the model's dict plus its provenance)."""
    doc = model.to_dict()
    doc["provenance"] = dict(getattr(model, "provenance_", {}))
    return doc


def section_from_dict(doc: Any) -> Any:
    """Read the section; a malformed one raises ModelError starting with ``placement``."""
    from packseq.placement.learned import LearnedPlacement

    model = LearnedPlacement.from_dict(doc, origin="placement")
    if not isinstance(doc.get("provenance", {}), dict):
        raise ModelError("placement.provenance: expected an object")
    model.provenance_ = dict(doc.get("provenance", {}))
    return model


def train_placements(root: Any) -> Any:
    """``packseq train ROOT --placements``: the section fitted on every scene of a BoxED folder."""
    from pathlib import Path

    from packseq.data import Dataset
    from packseq.errors import InputError

    root = Path(root)
    if not root.is_dir():
        raise InputError(f"--placements needs a BoxED folder to learn poses from; {root} is a sequence file")
    scenes = [s for s in Dataset.open(root) if s.placements]
    if not scenes:
        raise InputError(f"--placements: {root} has no scene with a placement")
    return train_section(scenes, source=root.name)  # as the chain's provenance: no local path in the file
