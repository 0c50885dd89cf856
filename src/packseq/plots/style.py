"""The one look every packseq figure shares, and where figures are made and written.

matplotlib is imported lazily (importing :mod:`packseq.plots` costs nothing). Figures are built as
``matplotlib.figure.Figure`` objects without pyplot, so no GUI backend is ever selected: files are rendered by
the Agg (PNG) and SVG canvases, on machines without a screen, and a notebook's own backend is left alone.
The palette is Okabe and Ito's colour-blind-safe set.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from packseq.errors import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "check_output",
    "figure_bytes",
    "footnote",
    "image_format",
    "legend_columns",
    "new_figure",
    "panel_legend",
    "panel_title",
    "save_figure",
    "settle",
    "style",
    "suptitle",
    "text_width",
    "wrap",
    "write_bytes",
]


OKABE_ITO: dict[str, str] = {
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
    "black": "#000000",
}
"""Okabe & Ito (2008), distinguishable under the common colour-vision deficiencies."""

PALETTE: tuple[str, ...] = (
    OKABE_ITO["blue"],
    OKABE_ITO["orange"],
    OKABE_ITO["bluish green"],
    OKABE_ITO["vermillion"],
    OKABE_ITO["reddish purple"],
    OKABE_ITO["sky blue"],
    OKABE_ITO["yellow"],
    OKABE_ITO["black"],
)
"""Cycle order: the darker, most distinct colours first (yellow is weak on white)."""

PRIMARY = OKABE_ITO["blue"]
"""Data (bars, points, segments)."""
ACCENT = OKABE_ITO["vermillion"]
"""Fits, means and marked values (the thesis's pink line)."""
SECONDARY = OKABE_ITO["orange"]
MUTED = "#666666"
"""Outlines and reference lines."""

RC: dict[str, Any] = {
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "savefig.bbox": None,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
    "figure.constrained_layout.use": True,
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.titleweight": "bold",
    "axes.labelsize": 10,
    "figure.titlesize": 13,
    "figure.titleweight": "bold",
    "legend.fontsize": 9,
    "legend.frameon": True,
    "legend.framealpha": 0.85,
    "legend.edgecolor": "none",
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.color": "#dddddd",
    "grid.linewidth": 0.6,
    "axes.axisbelow": True,
    "lines.linewidth": 1.8,
    "svg.fonttype": "path",
    "svg.hashsalt": "packseq",
}
"""rcParams applied while a packseq figure is drawn (never changed globally)."""

FORMATS = (".png", ".svg")
"""Image formats matplotlib figures are written in, chosen by the output's extension."""


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Apply packseq's rcParams (and the palette as the colour cycle) inside the block only."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
        raise InputError("plotting needs matplotlib: pip install matplotlib") from exc
    from cycler import cycler

    # matplotlib's stub types rc keys as literals; RC is a plain dict that matplotlib validates when it is set
    with matplotlib.rc_context({**RC, "axes.prop_cycle": cycler(color=PALETTE)}):  # type: ignore[dict-item]
        yield


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: Any) -> tuple[Any, Any]:
    """A figure and an array of axes, drawn in packseq's style; not registered with pyplot's state machine."""
    from matplotlib.figure import Figure

    with style():
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


def text_width(text: str, *, size: float, weight: str = "normal") -> float:
    """Width in points of one line of ``text`` in the current font (no renderer needed, so PNG and SVG agree)."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    prop = FontProperties(size=size, weight=weight)
    return float(text_to_path.get_text_width_height_descent(text, prop, ismath=False)[0])


def wrap(text: str, width_in: float, *, size: float, weight: str = "normal") -> str:
    """``text`` with line breaks between words so that no line is wider than ``width_in`` inches.

    matplotlib's constrained layout makes room for a figure title's height but not its width: a title wider
    than the figure is cut at both edges. Existing line breaks are kept; a single word is never split.
    """
    return "\n".join(_wrap_balanced(p, width_in * 72.0, size, weight) for p in text.split("\n"))


def _wrap_greedy(words: list[str], limit: float, size: float, weight: str) -> list[str]:
    lines: list[str] = []
    line = ""
    for word in words:
        candidate = f"{line} {word}" if line else word
        if line and text_width(candidate, size=size, weight=weight) > limit:
            lines.append(line)
            line = word
        else:
            line = candidate
    return [*lines, line]


def _wrap_balanced(paragraph: str, limit: float, size: float, weight: str) -> str:
    """As few lines as a greedy wrap at ``limit`` points gives, but of similar lengths (no orphan word)."""
    words = paragraph.split(" ")
    lines = _wrap_greedy(words, limit, size, weight)
    if len(lines) == 1:
        return paragraph
    low, high = 0.0, limit
    for _ in range(12):  # the narrowest width that needs no more lines
        middle = (low + high) / 2
        if len(_wrap_greedy(words, middle, size, weight)) <= len(lines):
            high = middle
        else:
            low = middle
    return "\n".join(_wrap_greedy(words, high, size, weight))


def suptitle(fig: Any, text: str) -> Any:
    """The figure's title, wrapped to its width."""
    import matplotlib

    size = matplotlib.rcParams["figure.titlesize"]
    return fig.suptitle(wrap(text, 0.96 * fig.get_figwidth(), size=size, weight="bold"))


def footnote(fig: Any, text: str) -> Any:
    """A small grey note under every panel (conventions, units), wrapped to the figure's width."""
    return fig.supxlabel(wrap(text, 0.96 * fig.get_figwidth(), size=9), fontsize=9, color=MUTED)


def settle(fig: Any) -> None:
    """Run the figure's layout once on what is drawn so far (ticks, axis labels), so that panel widths are final.

    Constrained layout otherwise runs only when the figure is saved; titles and legends added above the
    panels afterwards (:func:`panel_title`, :func:`panel_legend`) are wrapped to these widths and change only
    the heights. A figure without a layout engine (the caller's own axes) keeps its positions.
    """
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)


def _panel_width_in(ax: Any) -> float:
    """The width of a panel's plotting area in inches (final once :func:`settle` has run)."""
    return ax.get_position().width * ax.figure.get_figwidth()


def panel_title(ax: Any, text: str, **kwargs: Any) -> Any:
    """A panel's title, wrapped to about the panel's width."""
    import matplotlib

    size = kwargs.get("fontsize", matplotlib.rcParams["axes.titlesize"])
    return ax.set_title(wrap(text, _panel_width_in(ax), size=size, weight="bold"), **kwargs)


def legend_columns(labels: list[str], width_in: float, *, size: float) -> int:
    """The most columns (up to one per entry) that keep a legend of ``labels`` within ``width_in`` inches."""
    widths = [text_width(t, size=size) for t in labels]
    handle = (2.0 + 0.8) * size  # handlelength + handletextpad, in font sizes
    for ncols in range(len(labels), 1, -1):
        rows, long_columns = divmod(len(labels), ncols)  # matplotlib's split: the first columns get one more
        sizes = [rows + 1] * long_columns + [rows] * (ncols - long_columns)
        starts = [sum(sizes[:i]) for i in range(ncols)]
        columns = [widths[a : a + n] for a, n in zip(starts, sizes, strict=True) if n]
        total = sum(max(c) + handle for c in columns) + (len(columns) - 1) * 2.0 * size + 2 * 0.4 * size
        if total <= width_in * 72.0:
            return ncols
    return 1


def panel_legend(
    ax: Any,
    title: str,
    handles: list[Any] | None = None,
    labels: list[str] | None = None,
    *,
    ncols: int | None = None,
) -> Any:
    """The panel's title with its legend right under it, both above the plotting area.

    ``ncols`` fixes the columns (e.g. one, so that panels side by side with as many entries get their titles
    at one height); by default as many as fit the panel's width.

    A legend inside the axes hides data (and the marked threshold line runs through it); above the axes,
    constrained layout makes room for it and nothing overlaps. The legend's title is the panel's title.
    """
    import matplotlib

    if handles is None or labels is None:
        handles, labels = ax.get_legend_handles_labels()
    width = 0.92 * _panel_width_in(ax)
    size = matplotlib.rcParams["legend.fontsize"]
    title_size = matplotlib.rcParams["axes.titlesize"]
    return ax.legend(
        handles,
        labels,
        title=wrap(title, width, size=title_size, weight="bold"),
        title_fontproperties={"size": title_size, "weight": "bold"},
        alignment="left",
        loc="lower left",
        bbox_to_anchor=(0.0, 1.01),
        borderaxespad=0.0,
        ncols=ncols or legend_columns(labels, width, size=size),
        frameon=False,
    )


def image_format(path: str | Path, allowed: tuple[str, ...] = FORMATS) -> str:
    """The format named by ``path``'s extension (``"png"``/``"svg"``), or a clear error."""
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        raise InputError(
            f"{path}: unknown output extension {suffix or '(none)'!r}; expected one of {', '.join(allowed)}"
        )
    return suffix[1:]


def check_output(path: str | Path) -> Path:
    """``path`` as a Path once its folder is known to exist, or a clear error.

    Folders are never created: a typo in ``-o`` should fail, not leave a new directory tree behind.
    """
    out = Path(path)
    if out.is_dir():
        raise InputError(f"{out}: is a folder, not a file; give a file name such as {out / 'figure.png'}")
    folder = out.parent
    if folder.is_dir():
        return out
    for ancestor in (folder, *folder.parents):
        if ancestor.exists() and not ancestor.is_dir():
            raise InputError(f"{out}: '{ancestor}' is a file, not a folder")
        if ancestor.is_dir():
            break
    raise InputError(f"{out}: folder '{folder}' does not exist (packseq does not create folders)")


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` (whose folder must exist); OS errors become an :class:`InputError`."""
    out = check_output(path)
    try:
        out.write_bytes(data)
    except OSError as exc:
        raise InputError(f"{out}: cannot write ({exc.strerror or exc})") from None
    return out


def save_figure(fig: Figure, path: str | Path, *, dpi: float | None = None) -> Path:
    """Write ``fig`` as PNG or SVG according to the extension, into an existing folder."""
    fmt = image_format(path)
    return write_bytes(path, figure_bytes(fig, fmt, dpi=dpi))


def figure_bytes(fig: Figure, fmt: str = "svg", *, dpi: float | None = None) -> bytes:
    """The figure encoded as ``fmt`` (``"svg"`` or ``"png"``), for embedding in HTML."""
    if f".{fmt}" not in FORMATS:
        raise InputError(f"unknown image format {fmt!r}; expected png or svg")
    buffer = io.BytesIO()
    with style():
        fig.savefig(buffer, format=fmt, dpi=dpi or RC["savefig.dpi"])
    return buffer.getvalue()
