"""The evaluation table's one definition: which figures each method gets, in which order, under which heading,
and how a cell is written. The runner, the markdown report, the CLI table and the HTML report all read it."""

from __future__ import annotations

__all__ = ["METRICS", "METRIC_LABELS", "UNSEEN_LABELS", "UNSEEN_METRICS", "format_cell"]


__all__ = ["METRICS", "METRIC_LABELS", "UNSEEN_LABELS", "UNSEEN_METRICS", "format_cell"]

METRIC_LABELS: dict[str, str] = {
    "kendall_tau": "Kendall τ-b",
    "footrule": "footrule sim.",
    "first_object": "first object",
    "next_top1": "next top-1",
    "next_top3": "next top-3",
    "nll": "NLL/step (nats)",
}
"""Per-scene figures of ``evaluate`` (definitions: docs/evaluation.md) and their column headings, in order."""

METRICS: tuple[str, ...] = tuple(METRIC_LABELS)
"""The per-scene figures of `packseq evaluate`, in table order."""

UNSEEN_LABELS: dict[str, str] = {
    "position_mae": "position MAE (unseen)",
    "seen_position_mae": "position MAE (seen)",
    "kendall_tau": "Kendall τ-b (unseen)",
}
"""Columns of the ``--unseen`` overall table (``seen_position_mae`` is the same records with the object kept)."""

UNSEEN_METRICS: tuple[str, ...] = ("position_mae", "kendall_tau")
"""Per-record figures of ``evaluate --unseen``."""


def _fixed(value: float) -> str:
    """Three decimals, and never ``-0.000``: a value that rounds to zero is written ``0.000``."""
    text = f"{value:.3f}"
    return "0.000" if text == "-0.000" else text


def format_cell(mean: float | None, lo: float | None = None, hi: float | None = None) -> str:
    """``0.512 [0.471, 0.553]``; the mean alone without an interval; ``n/a`` for a figure a method lacks."""
    if mean is None:
        return "n/a"
    if lo is None or hi is None:
        return _fixed(mean)
    return f"{_fixed(mean)} [{_fixed(lo)}, {_fixed(hi)}]"
