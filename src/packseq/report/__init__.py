"""Reports: the one-page HTML report (:mod:`.html`) and the markdown evaluation report (:mod:`.evaluation`).

A consumer of :mod:`packseq.plots` and :mod:`packseq.evaluation`; neither imports it.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {"build_report": "packseq.report.html"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import the HTML report's module on first use (it pulls in matplotlib through the figures)."""
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'packseq.report' has no attribute {name!r}")
