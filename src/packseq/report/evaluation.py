"""Markdown reports with the same numbers as the JSON (rounded to 3 decimals for reading)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from packseq.evaluation.bootstrap import Interval
from packseq.evaluation.runner import Evaluation
from packseq.evaluation.table import METRIC_LABELS, UNSEEN_LABELS, format_cell
from packseq.evaluation.unseen import UnseenEvaluation

__all__ = ["COLUMNS", "cell", "evaluation_markdown", "evaluation_rows", "unseen_markdown", "unseen_rows"]

COLUMNS = METRIC_LABELS
"""The evaluation table's columns: :data:`packseq.evaluation.table.METRIC_LABELS` (one definition)."""
UNSEEN_COLUMNS = UNSEEN_LABELS
"""The ``--unseen`` overall table's columns: :data:`packseq.evaluation.table.UNSEEN_LABELS`."""


def cell(iv: Interval | None) -> str:
    """``0.512 [0.471, 0.553]``, or ``n/a`` for a figure the method does not define."""
    return "n/a" if iv is None else format_cell(iv.mean, iv.lo, iv.hi)


def evaluation_rows(result: Evaluation) -> list[list[str]]:
    """One row per method: name, then each metric's cell."""
    return [[name, *(cell(result.summary[name][m]) for m in COLUMNS)] for name in result.methods]


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def evaluation_markdown(result: Evaluation, *, dataset: str = "", design: str = "") -> str:
    """The evaluation table with a header that says what was measured."""
    where = f" of `{dataset}`" if dataset else ""
    design = design or f"{result.folds}-fold cross-validation grouped by participant session"
    return "\n".join(
        [
            "# packseq evaluation",
            "",
            f"{len(result.scenes)} test scenes{where}, {design}, seed {result.seed}. Each cell is the mean over "
            "scenes and its 95% percentile-bootstrap interval (2000 resamples of participant sessions, shared by all "
            "methods). "
            "Higher is better except NLL. Definitions: docs/evaluation.md.",
            "",
            _table(["method", *COLUMNS.values()], evaluation_rows(result)),
            "",
            f"Runtime {result.seconds:.1f} s ({_timings(result.method_seconds)}).",
            "",
        ]
    )


def unseen_rows(result: UnseenEvaluation) -> list[list[str]]:
    """Overall rows: method, then position MAE and tau cells."""
    overall = result.overall()
    return [[name, *(cell(overall[name].get(m)) for m in UNSEEN_COLUMNS)] for name in result.methods]


def unseen_markdown(result: UnseenEvaluation, *, dataset: str = "") -> str:
    """Overall table, then per-object tables of position MAE and of tau (means only)."""
    where = f" of `{dataset}`" if dataset else ""
    per_object: dict[str, Any] = result.per_object()
    mae_rows = [
        [obj, str(entry["scenes"]), *(_mean(entry["methods"][m]["position_mae"]) for m in result.methods)]
        for obj, entry in per_object.items()
    ]
    tau_rows = [
        [obj, str(entry["scenes"]), *(_mean(entry["methods"][m]["kendall_tau"]) for m in result.methods)]
        for obj, entry in per_object.items()
    ]
    n_records = len(result.records[result.methods[0]]) if result.methods else 0
    parts = [
        "# packseq evaluation: objects never seen in training (--unseen)",
        "",
        f"Leave-one-object-out within {result.folds}-fold participant-grouped cross-validation{where}: "
        f"{len(result.objects)} objects, {n_records} (object, test scene) records over {result.scenes} scenes, "
        f"seed {result.seed}. Position MAE: mean absolute error of the left-out object's normalised position "
        '(0 = first, 1 = last; lower is better); "seen" is the same records with the object kept in training. '
        "Kendall τ-b: of the whole order. Intervals: 95% bootstrap over participant sessions.",
        "",
        "## Overall",
        "",
        _table(["method", *UNSEEN_COLUMNS.values()], unseen_rows(result)),
        "",
        "## Position MAE per left-out object",
        "",
        _table(["object", "scenes", *result.methods], mae_rows),
        "",
        "## Kendall τ-b per left-out object",
        "",
        _table(["object", "scenes", *result.methods], tau_rows),
        "",
    ]
    if result.notes:
        parts += ["Notes:", "", *(f"- {name}: {note}" for name, note in result.notes.items()), ""]
    parts += [f"Runtime {result.seconds:.1f} s ({_timings(result.method_seconds)}).", ""]
    return "\n".join(parts)


def _mean(iv: Interval) -> str:
    return format_cell(iv.mean)


def _timings(seconds: dict[str, float]) -> str:
    return ", ".join(f"{name} {t:.1f} s" for name, t in seconds.items()) or "no method"
