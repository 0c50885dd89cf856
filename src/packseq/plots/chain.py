"""The Markov chain as a Graphviz graph, top-down in layers of breadth-first depth from ``<start>`` (Figure 4.14).

Graphviz ``dot`` does the layout; this module only writes the graph. Each state sits in the layer of its
shortest hop distance from ``<start>`` (``rank=same`` per layer), edges are labelled with their transition
probability and drawn thicker when more likely. Edges that climb back to the same or a shallower layer (the
cycles the thesis's guideline 2 wants few of) are dashed vermillion; self-loops (two of one object packed back
to back) stay plain. States ``<start>`` cannot reach go in a last, dotted layer. ``.dot`` output needs no
Graphviz; SVG and PNG call the ``dot`` program.
"""

from __future__ import annotations

import io
import shutil
import subprocess
import textwrap
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from packseq.catalogue import CATALOGUE, START
from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame

__all__ = ["DEFAULT_MIN_PROBABILITY", "DEFAULT_TOP_K", "ChainDisplay", "bfs_depths", "dot_available"]


FORMATS = (".svg", ".png", ".dot")
_KEYS = frozenset(CATALOGUE.keys)
LEGEND = (
    "rows: hops from start (breadth-first); numbers: transition probabilities; ↻: same object again; "
    "dashed: back to the same or an earlier row"
)
GRAPHVIZ_DPI = 110
"""Resolution of Graphviz's PNG output unless one is asked for."""
PLOT_DPI = 100
"""Resolution of the PNG :meth:`ChainDisplay.plot` shows (figure size = the picture at this many pixels per inch)."""
DEFAULT_TOP_K = 3
"""Edges drawn per state by default: its strongest transitions (the full chain at 0.032 has about 176 edges)."""
DEFAULT_MIN_PROBABILITY = 0.05
"""Edges at or below this probability are left out of the drawing by default."""
TITLE_CHARS = 90
"""A title line longer than this is wrapped, so the title stays whole when the SVG is scaled to a page."""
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


class ChainDisplay(Display):
    """The chain's layered graph, laid out by Graphviz. Data: ``states`` (in the chain's order), ``edges``
    (``(a, b, p)`` drawn), ``depths`` (hops from ``<start>`` of every reachable state), ``title`` and
    ``probability_format``. Views: ``layers`` (states per depth), ``unreachable``, ``back_edges`` (to the same
    or a shallower layer) and ``dot_source`` (the Graphviz graph).

    Build with :meth:`from_chain` or :meth:`from_model`; :meth:`save` writes ``.svg``, ``.png`` (Graphviz) or
    ``.dot``; :meth:`render` gives the bytes. :meth:`plot` shows Graphviz's PNG in a matplotlib axes like every
    other Display, and a notebook shows the SVG (``_repr_svg_``). Both need the ``dot`` program.
    """

    figsize = (9.0, 7.0)

    def __init__(
        self,
        states: Sequence[str],
        edges: Sequence[tuple[str, str, float]],
        depths: Mapping[str, int],
        *,
        title: str | None = None,
        probability_format: str = "{:.2f}",
        total_transitions: int | None = None,
        top_k: int | None = None,
        min_probability: float = 0.0,
    ) -> None:
        self.states = list(states)
        self.edges = [(a, b, float(p)) for a, b, p in edges]
        self.depths = dict(depths)
        self.title = title
        self.probability_format = probability_format
        self.total_transitions = total_transitions
        self.top_k = top_k
        self.min_probability = min_probability

    @property
    def pruning(self) -> str | None:
        """What the drawing leaves out, in words (``None`` when it shows every transition)."""
        total = self.total_transitions
        if total is None or total == len(self.edges):
            return None
        rules = []
        if self.top_k:
            rules.append(f"the {self.top_k} most likely transitions out of each state")
        if self.min_probability > 0:
            rules.append(f"those above p = {self.min_probability:g}")
        return (
            f"showing {len(self.edges)} of {total} transitions: " + (", ".join(rules) or "a selection")
            + " (all: --top-k 0 --min-probability 0)"
        )
    @property
    def layers(self) -> list[list[str]]:
        """States per breadth-first depth from ``<start>``, in the chain's state order."""
        n_layers = max(self.depths.values(), default=-1) + 1
        return [[s for s in self.states if self.depths.get(s) == k] for k in range(n_layers)]

    @property
    def unreachable(self) -> list[str]:
        """States ``<start>`` cannot reach."""
        return [s for s in self.states if s not in self.depths]

    @property
    def back_edges(self) -> list[tuple[str, str, float]]:
        """Edges (not self-loops) to the same or a shallower layer: the cycles guideline 2 wants few of."""
        d = self.depths
        return [(a, b, p) for a, b, p in self.edges if a != b and a in d and b in d and d[b] <= d[a]]

    @property
    def dot_source(self) -> str:
        """The graph in Graphviz's language."""
        return self._dot()

    @classmethod
    def from_chain(
        cls,
        chain: Any,
        *,
        title: str | None = None,
        min_probability: float = DEFAULT_MIN_PROBABILITY,
        top_k: int | None = DEFAULT_TOP_K,
    ) -> ChainDisplay:
        """Lay out a :class:`packseq.markov.chain.MarkovChain` (anything with ``states`` and ``successors(state)``).

        Only the ``top_k`` most likely transitions out of each state (``None`` or 0: all) with probability above
        ``min_probability`` are drawn (ties by the chain's state order); the title says what was left out.
        """
        states = list(chain.states)
        if START not in states:
            raise InputError(f"the chain has no {START!r} state; states start with {states[:3]!r}")
        order = {s: i for i, s in enumerate(states)}
        edges: list[tuple[str, str, float]] = []
        total = 0
        for a in states:
            row = [(b, float(p)) for b, p in chain.successors(a).items()]
            total += len(row)
            row = sorted((e for e in row if e[1] > min_probability), key=lambda e: (-e[1], order.get(e[0], 0)))
            kept = {b for b, _ in (row[:top_k] if top_k else row)}
            edges += [(a, b, float(p)) for b, p in chain.successors(a).items() if b in kept]
        succ: dict[str, list[str]] = {}
        for a, b, _ in edges:
            succ.setdefault(a, []).append(b)
        return cls(
            states,
            edges,
            bfs_depths(states, lambda s: succ.get(s, [])),
            title=title,
            total_transitions=total,
            top_k=top_k or None,
            min_probability=min_probability,
        )

    @classmethod
    def from_model(
        cls,
        model: Any,
        *,
        title: str | None = None,
        min_probability: float = DEFAULT_MIN_PROBABILITY,
        top_k: int | None = DEFAULT_TOP_K,
    ) -> ChainDisplay:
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
        return cls.from_chain(model.chain, title=title, min_probability=min_probability, top_k=top_k)

    def _dot(self) -> str:
        fmt = self.probability_format
        heading = [t for t in (self.title, self.pruning, LEGEND) if t]
        label = "\n".join(textwrap.fill(t, TITLE_CHARS) for t in heading)
        lines = [
            "digraph packseq_chain {",
            "  graph [rankdir=TB, newrank=true, nodesep=0.35, ranksep=0.9, fontname=Helvetica, fontsize=16, labelloc=t"
            f", forcelabels=true, label={_quote(label)}];",
            f'  node [shape=box, style="rounded,filled", fillcolor="#ffffff", color="{style.OKABE_ITO["blue"]}", '
            'fontname=Helvetica, fontsize=13, penwidth=1.4, margin="0.12,0.05"];',
            f'  edge [color="{style.OKABE_ITO["blue"]}", fontname=Helvetica, fontsize=10, fontcolor="#222222", '
            "arrowsize=0.6];",
        ]
        ids = {s: f"s{i}" for i, s in enumerate(self.states)}
        unreachable = self.unreachable
        loops = {a: p for a, b, p in self.edges if a == b}
        for s in self.states:
            text = _label(s) + (f"\n↻ {fmt.format(loops[s])}" if s in loops else "")
            attrs = [f"label={_quote(text)}"]
            if s == START:
                attrs += ["shape=ellipse", f'fillcolor="{style.OKABE_ITO["sky blue"]}"']
            elif s in unreachable:
                attrs += ['style="rounded,dotted"', f'color="{style.MUTED}"']
            lines.append(f"  {ids[s]} [{', '.join(attrs)}];  // {s}")
        for k, layer in enumerate(self.layers):
            if layer:
                lines.append(f"  {{ rank=same; // depth {k}\n    " + "; ".join(ids[s] for s in layer) + "; }")
        if unreachable:
            lines.append(
                "  { rank=sink; // unreachable from <start>\n    " + "; ".join(ids[s] for s in unreachable) + "; }"
            )
        back = {(a, b) for a, b, _ in self.back_edges}
        for a, b, p in self.edges:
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

    def render(self, fmt: str, *, dpi: float | None = None) -> bytes:
        """The graph as ``"dot"`` source, or laid out by Graphviz as ``"svg"``/``"png"`` (``dpi``: PNG only)."""
        if fmt == "dot":
            return self.dot_source.encode()
        if fmt not in ("svg", "png"):
            raise InputError(f"unknown chain format {fmt!r}; expected svg, png or dot")
        exe = shutil.which("dot")
        if exe is None:
            raise InputError(INSTALL_HINT)
        args = [exe, f"-T{fmt}"] + ([f"-Gdpi={dpi or GRAPHVIZ_DPI:g}"] if fmt == "png" else [])
        proc = subprocess.run(args, input=self.dot_source.encode(), capture_output=True, timeout=120, check=False)
        if proc.returncode != 0:
            message = proc.stderr.decode(errors="replace").strip().splitlines()
            raise InputError(f"Graphviz dot failed (exit {proc.returncode}): {message[-1] if message else ''}")
        return proc.stdout

    def to_bytes(self, fmt: str = "svg", *, dpi: float | None = None) -> bytes:
        """Same as :meth:`render` (the name the other displays use); ``dpi`` is Graphviz's, for PNG."""
        return self.render(fmt, dpi=dpi)

    def save(self, path: str | Path, *, dpi: float | None = None) -> Path:
        """Write ``.dot`` source, or an ``.svg``/``.png`` laid out by Graphviz, into an existing folder."""
        fmt = style.image_format(path, FORMATS)
        style.check_output(path)  # before Graphviz runs
        return style.write_bytes(path, self.render(fmt, dpi=dpi))

    def _repr_svg_(self) -> str:
        """What a notebook shows: Graphviz's SVG (an :class:`InputError` naming the install when dot is missing)."""
        return self.render("svg").decode("utf-8")

    def _repr_png_(self) -> bytes:
        """Graphviz's PNG, for front ends that show no SVG."""
        return self.render("png")

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        from matplotlib.image import imread

        self._image = imread(io.BytesIO(self.render("png", dpi=PLOT_DPI)), format="png")
        height, width = self._image.shape[:2]
        return (1, 1), (width / PLOT_DPI, height / PLOT_DPI)

    def _draw(self, axes: Any, frame: Frame) -> None:
        ax = axes[0, 0]
        ax.imshow(self.__dict__.pop("_image"), interpolation="antialiased")
        ax.set_axis_off()  # the title and the legend are part of Graphviz's picture

    def summary(self) -> dict[str, Any]:
        """States per layer, edges and what is unreachable, as plain data."""
        return {
            "states": len(self.states),
            "transitions": len(self.edges),
            "layers": self.layers,
            "unreachable": self.unreachable,
            "back_edges": [[a, b, p] for a, b, p in self.back_edges],
            "all_transitions": self.total_transitions,
            "pruning": self.pruning,
        }
