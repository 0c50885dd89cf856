"""Figures of the dataset and the model as scikit-learn-style Display objects (matplotlib imported lazily).

scikit-learn's convention: ``XDisplay(...)`` takes the plotted data (plain attribute names), each
``XDisplay.from_*`` computes it and returns ``cls(...)``; ``.plot(ax=None)`` draws it and returns the display
with ``figure_``, ``axes_`` (a flat list of every panel) and ``ax_`` (the first panel) set, and on a caller's
axes adds nothing at the figure level; ``.save(path)`` writes PNG or SVG by extension; a notebook shows
``_repr_png_``. :class:`ChainDisplay` is laid out by Graphviz (``save``/``render`` call ``dot``; ``plot`` shows
its picture in an axes). See docs/figures.md.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "DurationsDisplay": "packseq.plots.durations",
    "PlacementsDisplay": "packseq.plots.placements",
    "OrientationsDisplay": "packseq.plots.orientations",
    "SweepDisplay": "packseq.plots.sweep",
    "ChainDisplay": "packseq.plots.chain",
    "LevelsDisplay": "packseq.plots.levels",
    "StudyDisplay": "packseq.plots.study",
    "PlacementStepsDisplay": "packseq.plots.placement",
    "PlacementErrorsDisplay": "packseq.plots.placement",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import each display's module on first use, so ``import packseq.plots`` stays cheap."""
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'packseq.plots' has no attribute {name!r}")
