"""The ``placement`` section of a model file: the learned placement model with its provenance.

A model file without the section loads as before (``Model.placement is None``). The section carries its own
schema tag (``packseq-placement/1``), so a newer layout is refused by name without touching the rest of the
file, and a section written for another box size is refused (see ``LearnedPlacement.from_dict``).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from typing import Any

from packseq.errors import ModelError

__all__ = ["section_from_dict", "section_to_dict", "train_placements", "train_section"]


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
