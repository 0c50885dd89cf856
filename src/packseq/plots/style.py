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

    with matplotlib.rc_context({**RC, "axes.prop_cycle": cycler(color=PALETTE)}):
        yield


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: Any) -> tuple[Any, Any]:
    """A figure and an array of axes, drawn in packseq's style; not registered with pyplot's state machine."""
    from matplotlib.figure import Figure

    with style():
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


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
