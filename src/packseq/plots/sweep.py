"""What the support threshold does to the chain (thesis Figure 4.13 and its two guidelines): transitions
kept, objects covered and cycles against the threshold, with the chosen threshold marked.

The numbers are :func:`packseq.markov.mining.sweep`'s, the same table ``packseq train SOURCE --sweep`` prints.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.markov.mining import DEFAULT_MIN_SUPPORT
from packseq.plots import style
from packseq.plots._display import Display, Frame

__all__ = ["SweepDisplay", "rows_from_mapping"]


DEFAULT_RANGE = "0.005:0.1:0.005"
DEFAULT_THRESHOLD = DEFAULT_MIN_SUPPORT
"""The threshold marked unless told otherwise: the thesis's choice (§4.3.1), the training default."""

COLUMNS = (
    "min_support",
    "objects",
    "items_kept",
    "transitions",
    "self_loops",
    "no_outgoing",
    "no_incoming",
    "unreachable",
    "cyclic_components",
    "cyclic_states",
    "cyclic_transitions",
)


def _column(name: str) -> property:
    def get(self: SweepDisplay) -> np.ndarray:
        return np.array([r[name] for r in self.rows], dtype=int)

    return property(get, doc=f"The sweep's ``{name}`` column, one value per threshold.")


class SweepDisplay(Display):
    """Figure 4.13 as curves. Data: ``rows`` (the sweep table, one dict per threshold in increasing order, with
    the fields of :class:`packseq.markov.mining.SweepRow`), ``chosen`` (the threshold marked, or ``None``),
    ``source`` and ``n_sequences`` (named in the title when known). Views of the rows: ``thresholds``, one array
    per column (``transitions``, ``objects``, ``unreachable``, ``no_outgoing``, ``cyclic_transitions``,
    ``cyclic_components``, ...), ``covered`` (objects reachable from ``<start>``) and ``chosen_row``."""

    panels = (3, 1)
    figsize = (7.4, 8.2)

    def __init__(
        self,
        rows: Sequence[Mapping[str, Any]],
        *,
        chosen: float | None = DEFAULT_THRESHOLD,
        source: str | None = None,
        n_sequences: int | None = None,
    ) -> None:
        self.rows = [dict(r) for r in rows]
        self.chosen = chosen
        self.source = source
        self.n_sequences = n_sequences

    objects = _column("objects")
    items_kept = _column("items_kept")
    transitions = _column("transitions")
    self_loops = _column("self_loops")
    no_outgoing = _column("no_outgoing")
    no_incoming = _column("no_incoming")
    unreachable = _column("unreachable")
    cyclic_components = _column("cyclic_components")
    cyclic_states = _column("cyclic_states")
    cyclic_transitions = _column("cyclic_transitions")

    @property
    def thresholds(self) -> np.ndarray:
        """The minimum support of each row."""
        return np.array([r["min_support"] for r in self.rows], dtype=float)

    @property
    def covered(self) -> np.ndarray:
        """Objects reachable from ``<start>`` at each threshold."""
        return self.objects - self.unreachable

    @property
    def chosen_row(self) -> dict[str, Any] | None:
        """The row of the chosen threshold, or ``None`` when it was not swept."""
        if self.chosen is None or not self.rows:
            return None
        thresholds = self.thresholds
        near = int(np.argmin(np.abs(thresholds - self.chosen)))
        return self.rows[near] if np.isclose(thresholds[near], self.chosen) else None

    @classmethod
    def from_rows(cls, rows: Iterable[Any], *, chosen: float | None = DEFAULT_THRESHOLD) -> SweepDisplay:
        """From sweep rows (:class:`packseq.markov.mining.SweepRow` or dicts with its fields), in any order."""
        table = [r.as_dict() if hasattr(r, "as_dict") else dict(r) for r in rows]
        if not table:
            raise InputError("the sweep has no threshold")
        missing = [c for c in COLUMNS if c not in table[0]]
        if missing:
            raise InputError(f"sweep rows lack {', '.join(missing)}; expected the fields of packseq train --sweep")
        table.sort(key=lambda r: r["min_support"])
        return cls(table, chosen=chosen)

    @classmethod
    def from_sequences(
        cls,
        sequences: Sequence[Sequence[str]],
        thresholds: Iterable[float] | str = DEFAULT_RANGE,
        *,
        chosen: float | None = DEFAULT_THRESHOLD,
        self_loops: bool = True,
    ) -> SweepDisplay:
        """Sweep ``thresholds`` (a list or ``"START:STOP:STEP"``) over plain sequences; ``chosen`` is swept too."""
        from packseq.markov import mining

        grid = mining.parse_range(thresholds) if isinstance(thresholds, str) else [float(t) for t in thresholds]
        if chosen is not None and not np.any(np.isclose(grid, chosen)):
            grid.append(float(chosen))
        return cls.from_rows(mining.sweep(sequences, sorted(grid), self_loops=self_loops), chosen=chosen)

    @classmethod
    def from_source(
        cls,
        source: str | Path,
        thresholds: Iterable[float] | str = DEFAULT_RANGE,
        *,
        chosen: float | None = DEFAULT_THRESHOLD,
        self_loops: bool = True,
    ) -> SweepDisplay:
        """From a BoxED folder or a ``.jsonl``/``.csv``/``.parquet`` sequence file (as ``packseq train`` reads)."""
        from packseq.sequences import read_sequences

        src = read_sequences(source)
        swept = cls.from_sequences(src.sequences, thresholds, chosen=chosen, self_loops=self_loops)
        return cls(swept.rows, chosen=chosen, source=src.name, n_sequences=len(src))

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        ax_t, ax_o, ax_c = axes[:, 0]
        x = self.thresholds
        ax_t.plot(x, self.transitions, marker="o", ms=3, color=style.PRIMARY, label="transitions kept")
        ax_t.plot(x, self.self_loops, marker="o", ms=3, color=style.SECONDARY, ls="--", label="of them self-loops")
        ax_t.set_ylabel("transitions (count)")

        total = int(self.objects.max())
        ax_o.axhline(total, color=style.MUTED, lw=1, ls=":", label=f"objects in the data ({total})")
        ax_o.plot(x, self.covered, marker="o", ms=3, color=style.PRIMARY, label="reachable from <start>")
        ax_o.plot(
            x,
            self.objects - self.no_outgoing,
            marker="o",
            ms=3,
            color=style.OKABE_ITO["bluish green"],
            ls="--",
            label="with a transition to another object",
        )
        ax_o.set_ylabel("objects (count)")
        ax_o.set_ylim(bottom=0)

        ax_c.plot(x, self.cyclic_transitions, marker="o", ms=3, color=style.PRIMARY, label="transitions on a cycle")
        ax_c.set_ylabel("transitions on a cycle (count)", color=style.PRIMARY)
        ax_c.set_xlabel("minimum support threshold (fraction of sequences)")
        twin = ax_c.twinx()
        twin.plot(
            x,
            self.cyclic_components,
            marker="s",
            ms=3,
            color=style.SECONDARY,
            ls="--",
            label="separate cycles (right axis)",
        )
        twin.set_ylabel("separate cycles (count)", color=style.SECONDARY)
        twin.set_ylim(0, max(int(self.cyclic_components.max()), 1) * 1.15 + 0.5)
        twin.yaxis.get_major_locator().set_params(integer=True)
        twin.grid(False)
        twin.spines["right"].set_visible(True)

        for ax in (ax_t, ax_o, ax_c):
            if self.chosen is not None:
                ax.axvline(self.chosen, color=style.ACCENT, lw=1.5, label=f"chosen threshold {self.chosen:g}")
            ax.set_xlim(0, x.max() * 1.03)
            ax.set_ylim(bottom=0)
        ax_o.set_ylim(0, total * 1.12)
        # legends above each panel, under its title: the threshold line and the curves stay clear of them
        frame.settle()
        style.panel_legend(ax_t, "(a) Transitions kept in the chain")
        style.panel_legend(ax_o, "(b) Objects covered (guideline 1: all of them)")
        handles, labels = ax_c.get_legend_handles_labels()
        more, more_labels = twin.get_legend_handles_labels()
        style.panel_legend(
            ax_c,
            "(c) Cycles other than self-loops (guideline 2: few)",
            handles[:1] + more + handles[1:],
            labels[:1] + more_labels + labels[1:],
        )
        for ax in (ax_t, ax_o):
            ax.tick_params(labelbottom=False)
        where = f", {self.n_sequences} sequences from {self.source}" if self.source else ""
        frame.title(f"Effect of the support threshold on the chain{where}")

    def summary(self) -> dict[str, Any]:
        """The sweep table and the chosen threshold's row."""
        return {"chosen": self.chosen, "chosen_row": self.chosen_row, "rows": self.rows}


def rows_from_mapping(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Plain-dict copies of sweep rows (for JSON)."""
    return [dict(r) for r in rows]
