"""The Turing-test table (``packseq evaluate --turing``) as rows and as a markdown section."""

from __future__ import annotations

from typing import Any

from packseq.evaluation.bootstrap import Interval
from packseq.evaluation.turing import TuringEvaluation
from packseq.report.evaluation import cell

__all__ = ["TURING_COLUMNS", "turing_header", "turing_markdown", "turing_rows"]

TURING_COLUMNS = {
    "auc": "AUC (boosting)",
    "p_value": "p",
    "auc_logistic": "AUC (logistic)",
    "kendall_tau": "τ to person",
    "profile": "τ profile",
    "temperature": "T",
}
"""Column of each figure; the people's own τ profile is the reference row."""


def _value(value: Any, key: str) -> str:
    if isinstance(value, Interval):
        return cell(value)
    if value is None:
        return "—"
    if key.startswith("p_value"):
        return f"{value:.4f}" if value >= 0.0001 else f"{value:.1e}"
    return f"{value:.3g}"


def turing_rows(result: TuringEvaluation) -> list[list[str]]:
    """One row per method, then the people's reference row (their own τ profile)."""
    rows = [
        [name, *(_value(result.figures[name].get(k), k) for k in TURING_COLUMNS if k in _present(result))]
        for name in result.methods
    ]
    people = {"profile": result.people.get("profile")}
    rows.append(["people", *(_value(people.get(k), k) if k in people else "—" for k in _present(result))])
    return rows


def _present(result: TuringEvaluation) -> list[str]:
    first = result.figures[result.methods[0]] if result.methods else {}
    return [k for k in TURING_COLUMNS if k in first]


def turing_header(result: TuringEvaluation) -> list[str]:
    """The table's column titles."""
    return ["method", *(TURING_COLUMNS[k] for k in _present(result))]


def turing_markdown(result: TuringEvaluation, *, dataset: str = "") -> str:
    """The section: what was measured, the table, how to read it."""
    where = f" of `{dataset}`" if dataset else ""
    rows = turing_rows(result)
    header = turing_header(result)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(
        [
            "## Turing test: can a judge tell the method's orders from people's?",
            "",
            f"{len(result.scenes)} test scenes{where}, {result.folds} folds grouped by participant session, seed "
            f"{result.seed}. AUC: the judge's ROC AUC; p: permutation p-value of AUC > 0.5; τ profile: mean τ "
            "to other sessions' people. For each scene the person's order and one order of the same objects by the "
            "method (fitted on the other folds' people); a classifier on order-only features is cross-validated on the "
            "same folds. AUC 0.5 = indistinguishable; the interval resamples sessions, the p-value swaps the two "
            "labels of each scene. τ profile: mean τ to *other* sessions' people on shared objects — a human-like "
            "method has the people's profile, a more typical-than-human one a higher one. Definitions: "
            "docs/evaluation.md.",
            "",
            *lines,
            "",
            f"Runtime {result.seconds:.1f} s.",
            "",
        ]
    )
