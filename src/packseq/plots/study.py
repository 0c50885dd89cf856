"""How participants judged each kind of sequence in the study (thesis Figures 4.16–4.19, one bar pair per
condition): the share judged human-generated and computer-generated, with the number of answers and a 95%
Wilson interval on each share."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display


def wilson(k: int, n: int) -> tuple[float, float]:
    """95% Wilson score interval for ``k`` of ``n``, in percent (NaN when ``n`` is 0)."""
    if n == 0:
        return float("nan"), float("nan")
    from statsmodels.stats.proportion import proportion_confint

    lo, hi = proportion_confint(k, n, alpha=0.05, method="wilson")
    return 100.0 * float(lo), 100.0 * float(hi)


class StudyDisplay(Display):
    """Attributes: ``conditions_`` (names, in the report's order), ``human_``, ``computer_``, ``n_`` (counts),
    ``human_pct_``, ``computer_pct_`` (NaN without answers), ``human_ci_``/``computer_ci_`` (``(k, 2)``, %)."""

    @classmethod
    def from_report(cls, report: Mapping[str, Any]) -> StudyDisplay:
        """From :func:`packseq.study.build_report`'s result, ``{"conditions": {NAME: {"human", "computer"}}}``.

        The CLI reads the database: plots import no study code (consumers never import one another).
        """
        conditions = report.get("conditions") if isinstance(report, Mapping) else None
        if not isinstance(conditions, Mapping) or not conditions:
            raise InputError("the study report has no conditions; expected {'conditions': {NAME: {'human', ...}}}")
        self = cls()
        self.study_id_ = report.get("study_id")
        self.conditions_ = list(conditions)
        self.human_ = np.array([int(c.get("human", 0)) for c in conditions.values()])
        self.computer_ = np.array([int(c.get("computer", 0)) for c in conditions.values()])
        self.n_ = self.human_ + self.computer_
        with np.errstate(invalid="ignore", divide="ignore"):
            self.human_pct_ = np.where(self.n_ > 0, 100.0 * self.human_ / self.n_, np.nan)
            self.computer_pct_ = np.where(self.n_ > 0, 100.0 * self.computer_ / self.n_, np.nan)
        self.human_ci_ = np.array([wilson(int(k), int(n)) for k, n in zip(self.human_, self.n_, strict=True)])
        self.computer_ci_ = np.array([wilson(int(k), int(n)) for k, n in zip(self.computer_, self.n_, strict=True)])
        return self

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        return (1, 1), (max(5.0, 1.5 * len(self.conditions_) + 2.0), 4.6)

    def _draw(self, axes: np.ndarray, fig: Any) -> None:
        ax = axes[0, 0]
        x = np.arange(len(self.conditions_))
        width = 0.38
        groups = (
            ("judged human-generated", self.human_pct_, self.human_ci_, self.human_, style.PRIMARY, -width / 2),
            (
                "judged computer-generated",
                self.computer_pct_,
                self.computer_ci_,
                self.computer_,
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
            [f"{c}\n(n = {n})" if n else f"{c}\n(no answers)" for c, n in zip(self.conditions_, self.n_, strict=True)],
        )
        ax.set_ylim(0, 118)
        ax.set_yticks(np.arange(0, 101, 20))
        ax.set_ylabel("share of answers (%)")
        ax.set_xlabel("sequence shown (condition)")
        where = f" ({self.study_id_})" if self.study_id_ else ""
        style.settle(fig)
        style.panel_legend(
            ax,
            f"How participants judged each kind of sequence{where}\n"
            "error bars: 95% Wilson intervals; labels: share (answers)",
        )

    def summary(self) -> dict[str, Any]:
        """Per condition: counts, percentages and intervals."""
        return {
            "study_id": self.study_id_,
            "conditions": {
                c: {
                    "human": int(self.human_[i]),
                    "computer": int(self.computer_[i]),
                    "n": int(self.n_[i]),
                    "human_pct": None if np.isnan(self.human_pct_[i]) else float(self.human_pct_[i]),
                    "human_ci95_pct": None if np.isnan(self.human_ci_[i, 0]) else self.human_ci_[i].tolist(),
                }
                for i, c in enumerate(self.conditions_)
            },
        }
