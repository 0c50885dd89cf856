"""The Markov chain as a Graphviz graph, top-down in layers of breadth-first depth from ``<start>`` (Figure 4.14).

Graphviz ``dot`` does the layout; this module only writes the graph. Each state sits in the layer of its
shortest hop distance from ``<start>`` (``rank=same`` per layer), edges are labelled with their transition
probability and drawn thicker when more likely. Edges that climb back to the same or a shallower layer (the
cycles the thesis's guideline 2 wants few of) are dashed vermillion; self-loops (two of one object packed back
to back) stay plain. States ``<start>`` cannot reach go in a last, dotted layer. ``.dot`` output needs no
Graphviz; SVG and PNG call the ``dot`` program.
"""

from __future__ import annotations

import shutil
import subprocess
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from packseq.catalogue import CATALOGUE, START
from packseq.errors import InputError
from packseq.plots import style

FORMATS = (".svg", ".png", ".dot")
_KEYS = frozenset(CATALOGUE.keys)
LEGEND = (
    "rows: hops from start (breadth-first); numbers: transition probabilities; ↻: same object again; "
    "dashed: back to the same or an earlier row"
)
INSTALL_HINT = "Graphviz's `dot` program is not installed: apt-get install graphviz (or write a .dot file instead)"


def _label(state: str) -> str:
    """Display name for catalogue objects (``"Cracker Box"``), the raw key for other vocabularies."""
    if state == START:
        return "start"
    if state in _KEYS:
        return CATALOGUE[state].name
    return state


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dot_available() -> bool:
    """Whether Graphviz's ``dot`` program is on PATH."""
    return shutil.which("dot") is not None


def bfs_depths(states: Iterable[str], successors: Any, root: str = START) -> dict[str, int]:
    """Shortest hop distance from ``root`` for every reachable state; states are visited in ``states`` order."""
    order = {s: i for i, s in enumerate(states)}
    depths = {root: 0}
    queue = deque([root])
    while queue:
        state = queue.popleft()
        for nxt in sorted(successors(state), key=lambda s: order.get(s, len(order))):
            if nxt not in depths:
                depths[nxt] = depths[state] + 1
                queue.append(nxt)
    return depths


class ChainDisplay:
    """The chain's layered graph; the numbers drawn are in ``depths_``, ``layers_``, ``edges_``, ``unreachable_``.

    Build with :meth:`from_chain` or :meth:`from_model`, then :meth:`save` to ``.svg``, ``.png`` or ``.dot``.
    """

    def __init__(self, *, title: str | None = None, probability_format: str = "{:.2f}") -> None:
        self.title = title
        self.probability_format = probability_format

    @classmethod
    def from_chain(cls, chain: Any, *, title: str | None = None, min_probability: float = 0.0) -> ChainDisplay:
        """Lay out a :class:`packseq.markov.chain.MarkovChain` (anything with ``states`` and ``successors(state)``)."""
        self = cls(title=title)
        states = list(chain.states)
        if START not in states:
            raise InputError(f"the chain has no {START!r} state; states start with {states[:3]!r}")
        edges: list[tuple[str, str, float]] = []
        for a in states:
            for b, p in chain.successors(a).items():
                if float(p) > min_probability:
                    edges.append((a, b, float(p)))
        succ: dict[str, list[str]] = {}
        for a, b, _ in edges:
            succ.setdefault(a, []).append(b)
        self.states_ = states
        self.edges_ = edges
        self.depths_ = bfs_depths(states, lambda s: succ.get(s, []))
        n_layers = max(self.depths_.values()) + 1
        self.layers_ = [[s for s in states if self.depths_.get(s) == k] for k in range(n_layers)]
        self.unreachable_ = [s for s in states if s not in self.depths_]
        self.back_edges_ = [
            (a, b, p)
            for a, b, p in edges
            if a != b and a in self.depths_ and b in self.depths_ and self.depths_[b] <= self.depths_[a]
        ]
        self.dot_source_ = self._dot()
        return self

    @classmethod
    def from_model(cls, model: Any, *, title: str | None = None, min_probability: float = 0.0) -> ChainDisplay:
        """Lay out a :class:`packseq.model.Model`'s chain; the title names its threshold when known."""
        if title is None:
            provenance = getattr(model, "provenance", {}) or {}
            options = provenance.get("options", {}) if isinstance(provenance, dict) else {}
            threshold = (
                getattr(model.chain, "min_support", None)
                or provenance.get("min_support")
                or (options.get("min_support") if isinstance(options, dict) else None)
            )
            title = "Markov chain of the packing order"
            if threshold is not None:
                title += f" (support threshold {float(threshold):g})"
        return cls.from_chain(model.chain, title=title, min_probability=min_probability)

    def _dot(self) -> str:
        fmt = self.probability_format
        lines = [
            "digraph packseq_chain {",
            "  graph [rankdir=TB, newrank=true, nodesep=0.3, ranksep=0.9, fontname=Helvetica, fontsize=18, labelloc=t"
            + (f", label={_quote(self.title + chr(10) + LEGEND)}" if self.title else f", label={_quote(LEGEND)}")
            + "];",
            f'  node [shape=box, style="rounded,filled", fillcolor="#ffffff", color="{style.OKABE_ITO["blue"]}", '
            'fontname=Helvetica, fontsize=13, penwidth=1.4, margin="0.12,0.05"];',
            f'  edge [color="{style.OKABE_ITO["blue"]}", fontname=Helvetica, fontsize=10, fontcolor="#222222", '
            "arrowsize=0.6];",
        ]
        ids = {s: f"s{i}" for i, s in enumerate(self.states_)}
        loops = {a: p for a, b, p in self.edges_ if a == b}
        for s in self.states_:
            text = _label(s) + (f"\n↻ {fmt.format(loops[s])}" if s in loops else "")
            attrs = [f"label={_quote(text)}"]
            if s == START:
                attrs += ["shape=ellipse", f'fillcolor="{style.OKABE_ITO["sky blue"]}"']
            elif s in self.unreachable_:
                attrs += ['style="rounded,dotted"', f'color="{style.MUTED}"']
            lines.append(f"  {ids[s]} [{', '.join(attrs)}];  // {s}")
        for k, layer in enumerate(self.layers_):
            if layer:
                lines.append(f"  {{ rank=same; // depth {k}\n    " + "; ".join(ids[s] for s in layer) + "; }")
        if self.unreachable_:
            lines.append(
                "  { rank=sink; // unreachable from <start>\n    "
                + "; ".join(ids[s] for s in self.unreachable_)
                + "; }"
            )
        back = {(a, b) for a, b, _ in self.back_edges_}
        for a, b, p in self.edges_:
            if a == b:
                continue  # self-loops are written in the node (one fewer curve per state)
            width = f"penwidth={0.5 + 3.0 * p:.2f}"
            if (a, b) in back:
                attrs = [
                    f"xlabel={_quote(fmt.format(p))}",
                    width,
                    "style=dashed",
                    "constraint=false",
                    f'color="{style.ACCENT}80"',
                    f'fontcolor="{style.ACCENT}"',
                    "fontsize=8",
                ]
            else:
                attrs = [f"label={_quote(fmt.format(p))}", width]
            lines.append(f"  {ids[a]} -> {ids[b]} [{', '.join(attrs)}];")
        lines.append("}")
        return "\n".join(lines) + "\n"

    def render(self, fmt: str) -> bytes:
        """The graph as ``"dot"`` source, or laid out by Graphviz as ``"svg"``/``"png"``."""
        if fmt == "dot":
            return self.dot_source_.encode()
        if fmt not in ("svg", "png"):
            raise InputError(f"unknown chain format {fmt!r}; expected svg, png or dot")
        exe = shutil.which("dot")
        if exe is None:
            raise InputError(INSTALL_HINT)
        args = [exe, f"-T{fmt}"] + (["-Gdpi=110"] if fmt == "png" else [])
        proc = subprocess.run(args, input=self.dot_source_.encode(), capture_output=True, timeout=120, check=False)
        if proc.returncode != 0:
            message = proc.stderr.decode(errors="replace").strip().splitlines()
            raise InputError(f"Graphviz dot failed (exit {proc.returncode}): {message[-1] if message else ''}")
        return proc.stdout

    def to_bytes(self, fmt: str = "svg") -> bytes:
        """Same as :meth:`render` (the name the other displays use)."""
        return self.render(fmt)

    def save(self, path: str | Path) -> Path:
        """Write ``.dot`` source, or an ``.svg``/``.png`` laid out by Graphviz, into an existing folder."""
        fmt = style.image_format(path, FORMATS)
        style.check_output(path)  # before Graphviz runs
        return style.write_bytes(path, self.render(fmt))

    def summary(self) -> dict[str, Any]:
        """States per layer, edges and what is unreachable, as plain data."""
        return {
            "states": len(self.states_),
            "transitions": len(self.edges_),
            "layers": self.layers_,
            "unreachable": self.unreachable_,
            "back_edges": [[a, b, p] for a, b, p in self.back_edges_],
        }
