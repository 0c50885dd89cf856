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
from packseq.plots._display import Display

DEFAULT_RANGE = "0.005:0.1:0.005"
DEFAULT_THRESHOLD = DEFAULT_MIN_SUPPORT
"""The thesis's choice (§4.3.1), the one packseq trains with."""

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


class SweepDisplay(Display):
    """Figure 4.13 as curves. Attributes: ``thresholds_`` and one array per sweep column (``transitions_``,
    ``objects_``, ``unreachable_``, ``no_outgoing_``, ``cyclic_transitions_``, ``cyclic_components_``, ...);
    ``covered_`` = objects reachable from ``<start>``; ``chosen_`` and ``chosen_row_``."""

    panels = (3, 1)
    figsize = (7.4, 8.2)

    @classmethod
    def from_rows(cls, rows: Iterable[Any], *, chosen: float | None = DEFAULT_THRESHOLD) -> SweepDisplay:
        """From sweep rows (:class:`packseq.markov.mining.SweepRow` or dicts with its fields)."""
        table = [r.as_dict() if hasattr(r, "as_dict") else dict(r) for r in rows]
        if not table:
            raise InputError("the sweep has no threshold")
        missing = [c for c in COLUMNS if c not in table[0]]
        if missing:
            raise InputError(f"sweep rows lack {', '.join(missing)}; expected the fields of packseq train --sweep")
        table.sort(key=lambda r: r["min_support"])
        self = cls()
        self.rows_ = table
        self.thresholds_ = np.array([r["min_support"] for r in table], dtype=float)
        for column in COLUMNS[1:]:
            setattr(self, f"{column}_", np.array([r[column] for r in table], dtype=int))
        self.covered_ = self.objects_ - self.unreachable_
        self.chosen_ = chosen
        self.chosen_row_ = None
        if chosen is not None:
            near = int(np.argmin(np.abs(self.thresholds_ - chosen)))
            if np.isclose(self.thresholds_[near], chosen):
                self.chosen_row_ = table[near]
        return self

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
        self = cls.from_sequences(src.sequences, thresholds, chosen=chosen, self_loops=self_loops)
        self.source_ = src.name
        self.n_sequences_ = len(src)
        return self

    def _draw(self, axes: np.ndarray, fig: Any) -> None:
        ax_t, ax_o, ax_c = axes[:, 0]
        x = self.thresholds_
        ax_t.plot(x, self.transitions_, marker="o", ms=3, color=style.PRIMARY, label="transitions kept")
        ax_t.plot(x, self.self_loops_, marker="o", ms=3, color=style.SECONDARY, ls="--", label="of them self-loops")
        ax_t.set_ylabel("transitions (count)")

        total = int(self.objects_.max())
        ax_o.axhline(total, color=style.MUTED, lw=1, ls=":", label=f"objects in the data ({total})")
        ax_o.plot(x, self.covered_, marker="o", ms=3, color=style.PRIMARY, label="reachable from <start>")
        ax_o.plot(
            x,
            self.objects_ - self.no_outgoing_,
            marker="o",
            ms=3,
            color=style.OKABE_ITO["bluish green"],
            ls="--",
            label="with a transition to another object",
        )
        ax_o.set_ylabel("objects (count)")
        ax_o.set_ylim(bottom=0)

        ax_c.plot(x, self.cyclic_transitions_, marker="o", ms=3, color=style.PRIMARY, label="transitions on a cycle")
        ax_c.set_ylabel("transitions on a cycle (count)", color=style.PRIMARY)
        ax_c.set_xlabel("minimum support threshold (fraction of sequences)")
        twin = ax_c.twinx()
        twin.plot(
            x,
            self.cyclic_components_,
            marker="s",
            ms=3,
            color=style.SECONDARY,
            ls="--",
            label="separate cycles (right axis)",
        )
        twin.set_ylabel("separate cycles (count)", color=style.SECONDARY)
        twin.set_ylim(0, max(int(self.cyclic_components_.max()), 1) * 1.15 + 0.5)
        twin.yaxis.get_major_locator().set_params(integer=True)
        twin.grid(False)
        twin.spines["right"].set_visible(True)

        for ax in (ax_t, ax_o, ax_c):
            if self.chosen_ is not None:
                ax.axvline(self.chosen_, color=style.ACCENT, lw=1.5, label=f"chosen threshold {self.chosen_:g}")
            ax.set_xlim(0, x.max() * 1.03)
            ax.set_ylim(bottom=0)
        ax_o.set_ylim(0, total * 1.12)
        # legends above each panel, under its title: the threshold line and the curves stay clear of them
        style.settle(fig)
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
        where = f", {self.n_sequences_} sequences from {self.source_}" if getattr(self, "source_", None) else ""
        style.suptitle(fig, f"Effect of the support threshold on the chain{where}")

    def summary(self) -> dict[str, Any]:
        """The sweep table and the chosen threshold's row."""
        return {"chosen": self.chosen_, "chosen_row": self.chosen_row_, "rows": self.rows_}


def rows_from_mapping(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Plain-dict copies of sweep rows (for JSON)."""
    return [dict(r) for r in rows]
