"""How participants judged each kind of sequence in the study (thesis Figures 4.16–4.19, one bar pair per
condition): the share judged human-generated and computer-generated, with the number of answers and a 95%
Wilson interval on each share."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame

__all__ = ["StudyDisplay", "wilson"]


def wilson(k: int, n: int) -> tuple[float, float]:
    """95% Wilson score interval for ``k`` of ``n``, in percent (NaN when ``n`` is 0)."""
    if n == 0:
        return float("nan"), float("nan")
    from statsmodels.stats.proportion import proportion_confint

    lo, hi = proportion_confint(k, n, alpha=0.05, method="wilson")
    return 100.0 * float(lo), 100.0 * float(hi)


class StudyDisplay(Display):
    """Data: ``conditions`` (names, in the report's order), ``human`` and ``computer`` (answer counts),
    ``human_ci`` and ``computer_ci`` (``(k, 2)`` 95% Wilson intervals, %), ``study_id``. Views: ``n``,
    ``human_pct`` and ``computer_pct`` (NaN without answers)."""

    def __init__(
        self,
        conditions: Sequence[str],
        human: Sequence[int],
        computer: Sequence[int],
        human_ci: Any,
        computer_ci: Any,
        *,
        study_id: str | None = None,
    ) -> None:
        self.conditions = list(conditions)
        self.human = np.asarray(human, dtype=int)
        self.computer = np.asarray(computer, dtype=int)
        self.human_ci = np.asarray(human_ci, dtype=float).reshape(-1, 2)
        self.computer_ci = np.asarray(computer_ci, dtype=float).reshape(-1, 2)
        self.study_id = study_id

    @property
    def n(self) -> np.ndarray:
        """Answers per condition."""
        return self.human + self.computer

    @property
    def human_pct(self) -> np.ndarray:
        """Share judged human-generated, % (NaN without answers)."""
        return _percent(self.human, self.n)

    @property
    def computer_pct(self) -> np.ndarray:
        """Share judged computer-generated, % (NaN without answers)."""
        return _percent(self.computer, self.n)

    @classmethod
    def from_report(cls, report: Mapping[str, Any]) -> StudyDisplay:
        """From :func:`packseq.study.build_report`'s result, ``{"conditions": {NAME: {"human", "computer"}}}``.

        The CLI reads the database: plots import no study code (consumers never import one another).
        """
        conditions = report.get("conditions") if isinstance(report, Mapping) else None
        if not isinstance(conditions, Mapping) or not conditions:
            raise InputError("the study report has no conditions; expected {'conditions': {NAME: {'human', ...}}}")
        human = [int(c.get("human", 0)) for c in conditions.values()]
        computer = [int(c.get("computer", 0)) for c in conditions.values()]
        n = [h + c for h, c in zip(human, computer, strict=True)]
        return cls(
            list(conditions),
            human,
            computer,
            [wilson(k, t) for k, t in zip(human, n, strict=True)],
            [wilson(k, t) for k, t in zip(computer, n, strict=True)],
            study_id=report.get("study_id"),
        )

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        return (1, 1), (max(5.0, 1.5 * len(self.conditions) + 2.0), 4.6)

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        ax = axes[0, 0]
        x = np.arange(len(self.conditions))
        width = 0.38
        groups = (
            ("judged human-generated", self.human_pct, self.human_ci, self.human, style.PRIMARY, -width / 2),
            (
                "judged computer-generated",
                self.computer_pct,
                self.computer_ci,
                self.computer,
                style.SECONDARY,
                width / 2,
            ),
        )
        for name, pct, ci, counts, colour, offset in groups:
            heights = np.nan_to_num(pct)
            err = np.vstack([heights - np.nan_to_num(ci[:, 0], nan=0), np.nan_to_num(ci[:, 1], nan=0) - heights])
            err = np.where(np.isnan(pct), 0, err)
            bars = ax.bar(
                x + offset,
                heights,
                width,
                color=colour,
                label=name,
                yerr=err,
                capsize=3,
                error_kw={"elinewidth": 1, "ecolor": "#333333"},
            )
            tops = np.where(np.isnan(ci[:, 1]), heights, ci[:, 1])
            for xi, top, p, k in zip(x + offset, tops, pct, counts, strict=True):
                if np.isfinite(p):
                    ax.text(xi, top + 1.5, f"{p:.0f}%\n({k})", ha="center", va="bottom", fontsize=8, color="#222222")
            del bars
        ax.set_xticks(
            x,
            [f"{c}\n(n = {n})" if n else f"{c}\n(no answers)" for c, n in zip(self.conditions, self.n, strict=True)],
        )
        ax.set_ylim(0, 118)
        ax.set_yticks(np.arange(0, 101, 20))
        ax.set_ylabel("share of answers (%)")
        ax.set_xlabel("sequence shown (condition)")
        where = f" ({self.study_id})" if self.study_id else ""
        frame.settle()
        style.panel_legend(
            ax,
            f"How participants judged each kind of sequence{where}\n"
            "error bars: 95% Wilson intervals; labels: share (answers)",
        )

    def summary(self) -> dict[str, Any]:
        """Per condition: counts, percentages and intervals."""
        return {
            "study_id": self.study_id,
            "conditions": {
                c: {
                    "human": int(self.human[i]),
                    "computer": int(self.computer[i]),
                    "n": int(self.n[i]),
                    "human_pct": None if np.isnan(self.human_pct[i]) else float(self.human_pct[i]),
                    "human_ci95_pct": None if np.isnan(self.human_ci[i, 0]) else self.human_ci[i].tolist(),
                }
                for i, c in enumerate(self.conditions)
            },
        }


def _percent(k: np.ndarray, n: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, 100.0 * k / n, np.nan)
