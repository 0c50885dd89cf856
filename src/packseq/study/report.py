"""The study's results as in thesis Table 4.2, plus pairwise comparisons between conditions.

For each condition: how many answered trials were judged human-generated and computer-generated. For each
pair of conditions (A, B): :func:`packseq.stats.compare` on "judged human" in A versus in B, so
``alternative="greater"`` tests whether A is judged human more often than B. With several pairs the
Boschloo p-values are also given Holm-adjusted (``boschloo_p_holm``), since testing all pairs of four
conditions makes six tests.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import combinations
from typing import Any

from packseq import stats
from packseq.errors import InputError
from packseq.study.store import StudyStore

__all__ = ["build_report", "parse_pair", "report_from_counts"]


def parse_pair(text: str, names: Sequence[str]) -> tuple[str, str]:
    """``"beam-3:beam-n"`` -> ``("beam-3", "beam-n")``, both being conditions of the study."""
    parts = [p.strip().lower() for p in text.split(":")]
    if len(parts) != 2 or not all(parts):
        raise InputError(f"a pair must look like A:B (e.g. beam-3:beam-n), got {text!r}")
    for part in parts:
        if part not in names:
            raise InputError(f"pair {text!r}: {part!r} is not a condition of this study ({', '.join(names)})")
    if parts[0] == parts[1]:
        raise InputError(f"pair {text!r} compares a condition with itself")
    return parts[0], parts[1]


def report_from_counts(
    counts: Mapping[str, Mapping[str, int]],
    *,
    alternative: str = "two-sided",
    alpha: float = 0.05,
    pairs: Sequence[tuple[str, str]] | None = None,
) -> dict[str, Any]:
    """Table 4.2 and comparisons from ``{condition: {"human": k, "computer": m, ...}}`` (order kept)."""
    from packseq._extras import require

    require("study", "statsmodels", feature="the study report")
    from statsmodels.stats.multitest import multipletests

    conditions: dict[str, dict[str, Any]] = {}
    for name, c in counts.items():
        human, computer = int(c.get("human", 0)), int(c.get("computer", 0))
        n = human + computer
        entry: dict[str, Any] = {
            "human": human,
            "computer": computer,
            "n": n,
            "human_pct": 100.0 * human / n if n else None,
            "computer_pct": 100.0 * computer / n if n else None,
        }
        if "scheduled" in c:
            entry["scheduled"] = int(c["scheduled"])
        conditions[name] = entry
    chosen = list(pairs) if pairs is not None else list(combinations(conditions, 2))
    comparisons: list[dict[str, Any]] = []
    not_compared: list[dict[str, str]] = []
    for a, b in chosen:
        empty = [x for x in (a, b) if conditions[x]["n"] == 0]
        if empty:
            not_compared.append({"a": a, "b": b, "reason": f"no answers yet for {', '.join(empty)}"})
            continue
        result = stats.compare(
            conditions[a]["human"],
            conditions[a]["n"],
            conditions[b]["human"],
            conditions[b]["n"],
            alternative=alternative,
            alpha=alpha,
        )
        comparisons.append({"a": a, "b": b, **result.to_dict()})
    if comparisons:
        adjusted = multipletests([c["boschloo_p"] for c in comparisons], alpha=alpha, method="holm")[1]
        for comparison, p in zip(comparisons, adjusted, strict=True):
            comparison["boschloo_p_holm"] = float(p)
    return {
        "alternative": alternative,
        "alpha": alpha,
        "conditions": conditions,
        "comparisons": comparisons,
        "not_compared": not_compared,
    }


def build_report(
    store: StudyStore,
    *,
    alternative: str = "two-sided",
    alpha: float = 0.05,
    pairs: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The report for a study database; ``pairs`` as ``"A:B"`` strings (default: every pair)."""
    counts = store.counts()
    names = list(counts)
    chosen = [parse_pair(p, names) for p in pairs] if pairs else None
    report = report_from_counts(counts, alternative=alternative, alpha=alpha, pairs=chosen)
    status = store.status()
    return {
        "study_id": store.info.id,
        "trials": status["trials"],
        "answered": status["answered"],
        "in_progress": status["in_progress"],
        "amendments": status["amendments"],
        **report,
    }
