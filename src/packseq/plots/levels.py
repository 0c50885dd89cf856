"""One object's level table as a small layered graph (thesis Figure 4.15 and §4.3.2).

The modified beam search stores, for every state, every state reachable from it in *levels*: level 1 holds the
direct successors, level 2 the states first reached in two steps, and so on, each with its level-table
probability (:meth:`packseq.markov.chain.MarkovChain.levels`). When none of a state's children is still on the
table, the search can still go on to a grandchild: the figure shows why. The object sits on top, each level is
a row below it, and a line joins two states of consecutive rows when the chain has that transition, so every
state of level k+1 is seen to be reached through some state of level k.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from packseq.catalogue import START
from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame
from packseq.plots.chain import _label

__all__ = ["DEFAULT_PER_LEVEL", "LevelsDisplay"]

DEFAULT_PER_LEVEL = 6
"""States drawn per level by default (the most likely first); the rest are counted in the row's label."""


class LevelsDisplay(Display):
    """Figure 4.15. Data: ``source`` (the state whose table is shown), ``levels`` (per level, the drawn
    ``(state, probability)`` pairs, most likely first), ``hidden`` (per level, how many states were left out),
    ``links`` (``(a, b, p)``: the chain's transitions from a state of one row to a state of the next) and
    ``title``. Views: ``depth`` (number of levels)."""

    def __init__(
        self,
        source: str,
        levels: Sequence[Sequence[tuple[str, float]]],
        links: Sequence[tuple[str, str, float]],
        *,
        hidden: Sequence[int] | None = None,
        title: str | None = None,
    ) -> None:
        self.source = source
        self.levels = [[(s, float(p)) for s, p in level] for level in levels]
        self.links = [(a, b, float(p)) for a, b, p in links]
        self.hidden = list(hidden) if hidden is not None else [0] * len(self.levels)
        self.title = title

    @property
    def depth(self) -> int:
        """How many levels the table has."""
        return len(self.levels)

    @classmethod
    def from_chain(
        cls, chain: Any, state: str, *, per_level: int | None = DEFAULT_PER_LEVEL, title: str | None = None
    ) -> LevelsDisplay:
        """The level table of ``state`` in ``chain``; ``per_level`` (``None`` or 0: all) caps each row."""
        if state not in chain.states:
            raise InputError(f"{state!r} is not a state of the chain")
        table = chain.levels(state)
        if not table:
            raise InputError(f"{_label(state)}: the chain has no transition out of it, so its level table is empty")
        drawn = [list(level[:per_level]) if per_level else list(level) for level in table]
        hidden = [len(level) - len(shown) for level, shown in zip(table, drawn, strict=True)]
        rows = [[state], *([s for s, _ in level] for level in drawn)]
        links = [
            (a, b, float(chain.probability(a, b)))
            for upper, lower in itertools.pairwise(rows)
            for a in upper
            for b in lower
            if a != b and float(chain.probability(a, b)) > 0
        ]
        return cls(state, drawn, links, hidden=hidden, title=title)

    @classmethod
    def from_model(
        cls, model: Any, obj: str, *, per_level: int | None = DEFAULT_PER_LEVEL, title: str | None = None
    ) -> LevelsDisplay:
        """The level table of object ``obj`` (any spelling the model resolves) in a model's chain."""
        state = obj if obj == START else model.resolve(obj)
        return cls.from_chain(model.chain, state, per_level=per_level, title=title)

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        widest = max([1, *(len(level) for level in self.levels)])
        return (1, 1), (max(6.4, 1.75 * widest + 1.6), 1.3 * (self.depth + 1) + 1.2)

    def _positions(self) -> dict[tuple[int, str], tuple[float, float]]:
        rows = [[self.source], *([s for s, _ in level] for level in self.levels)]
        out = {}
        for k, row in enumerate(rows):
            for i, state in enumerate(row):
                out[(k, state)] = (i - (len(row) - 1) / 2, -float(k))
        return out

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        ax = axes.flat[0]
        pos = self._positions()
        row_of: dict[str, int] = {self.source: 0}
        for k, level in enumerate(self.levels, start=1):
            for s, _ in level:
                row_of.setdefault(s, k)
        segments, widths = [], []
        for a, b, p in self.links:
            ka = 0 if a == self.source else row_of.get(a)
            kb = row_of.get(b)
            if ka is None or kb is None or (ka, a) not in pos or (kb, b) not in pos:
                continue
            (x0, y0), (x1, y1) = pos[(ka, a)], pos[(kb, b)]
            segments.append([(x0, y0 - 0.2), (x1, y1 + 0.2)])  # downwards: from a row to the next
            widths.append(0.6 + 2.5 * p)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segments, linewidths=widths, colors=style.PRIMARY, alpha=0.5, zorder=1))
        box = {"boxstyle": "round,pad=0.35", "fc": "white", "ec": style.PRIMARY, "lw": 1.2}
        ax.text(*pos[(0, self.source)], _label(self.source), ha="center", va="center", fontsize=10, weight="bold",
                bbox={**box, "fc": style.OKABE_ITO["sky blue"]})  # fmt: skip
        for k, level in enumerate(self.levels, start=1):
            for s, p in level:
                x, y = pos[(k, s)]
                again = " (again)" if s == self.source else ""  # a self-loop: the same object packed next
                ax.text(x, y, f"{_label(s)}{again}\n{p:.3f}", ha="center", va="center", fontsize=8.5, bbox=box)
            more = f" (+{self.hidden[k - 1]} more)" if self.hidden[k - 1] else ""
            ax.text(
                -0.5 - max([1, *(len(level) for level in self.levels)]) / 2,
                -float(k),
                f"level {k}{more}",
                ha="right",
                va="center",
                fontsize=8.5,
                color=style.MUTED,
            )
        widest = max([1, *(len(level) for level in self.levels)])
        ax.set_xlim(-widest / 2 - 1.6, widest / 2 + 0.2)
        ax.set_ylim(-self.depth - 0.6, 0.6)
        ax.set_axis_off()
        ax.set_title("every state it reaches, by the number of steps (level k: first reached in k steps)", fontsize=10)
        frame.title(self.title or f"Level table of {_label(self.source)} (thesis Figure 4.15)")
        frame.footnote(
            "numbers: level-table probabilities (most likely first); lines: the chain's transitions from a state "
            "to one of the next level, thicker when more likely"
        )

    def summary(self) -> dict[str, Any]:
        """The table as drawn, and how many states each level leaves out."""
        return {
            "source": self.source,
            "levels": [[[s, p] for s, p in level] for level in self.levels],
            "hidden": self.hidden,
            "links": [[a, b, p] for a, b, p in self.links],
        }
