"""Base of the Display classes, scikit-learn's convention: the constructor takes the plotted data, ``from_*``
classmethods compute it and end in ``return cls(...)``, ``plot`` draws it.

The data lives under plain attribute names, exactly the constructor's parameters (so
``type(d)(**{name: getattr(d, name) for name in signature(type(d)).parameters})`` rebuilds ``d``); only what
``plot`` sets carries a trailing underscore, on every Display alike: ``figure_`` (the Figure), ``axes_`` (a flat
list of every panel drawn, in reading order: row by row, left to right) and ``ax_`` (the first, main panel,
``axes_[0]``). Grid cells left empty (small multiples that do not fill the last row) are hidden and not listed.

``plot(ax=None)`` makes a figure of its own, or draws inside the caller's axes: then nothing is added at the
figure level (no figure title, footnote or figure legend over the caller's other panels, no layout run), only
titles and legends of the given axes. That rule is kept in one place, :class:`Frame`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from packseq.errors import InputError
from packseq.plots import style

__all__ = ["Display", "Frame"]

NOTEBOOK_DPI = 100
"""Resolution of the PNG a notebook shows (``_repr_png_``)."""


@dataclass(frozen=True)
class Frame:
    """The figure a Display draws in, and whether packseq made it; figure-level decorations only on its own."""

    figure: Any
    own: bool

    def settle(self) -> None:
        """Run the layout on what is drawn so far (see :func:`style.settle`); a caller's figure is left alone."""
        if self.own:
            style.settle(self.figure)

    def title(self, text: str) -> None:
        """The figure's title (none on a caller's figure: the panels' own titles say what they show)."""
        if self.own:
            style.suptitle(self.figure, text)

    def footnote(self, text: str) -> None:
        """A note under every panel (none on a caller's figure)."""
        if self.own:
            style.footnote(self.figure, text)

    def legend(self, handles: list[Any], fallback: Any = None) -> None:
        """One legend for every panel: under them on packseq's figure, else inside ``fallback`` (an Axes) if given."""
        if self.own:
            labels = [h.get_label() for h in handles]
            columns = style.legend_columns(labels, 0.96 * self.figure.get_figwidth(), size=style.RC["legend.fontsize"])
            self.figure.legend(handles=handles, loc="outside lower center", ncols=columns)
        elif fallback is not None:
            fallback.legend(handles=handles, loc="best")


class Display:
    """Common drawing, saving and notebook display; subclasses implement ``_draw(axes, frame)`` and ``summary()``."""

    panels: ClassVar[tuple[int, int]] = (1, 1)
    """Grid of axes a fresh figure gets (rows, columns)."""
    figsize: ClassVar[tuple[float, float]] = (6.4, 4.4)
    subplot_kw: ClassVar[dict[str, Any] | None] = None

    figure_: Any
    """The matplotlib Figure drawn on (after :meth:`plot`)."""
    ax_: Any
    """The first (main) panel's Axes, ``axes_[0]``."""
    axes_: list[Any]
    """Every panel's Axes, flat, in reading order (hidden empty grid cells left out)."""

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        """Rows/columns and size of a new figure; displays whose panel count depends on the data override it."""
        return self.panels, self.figsize

    def plot(self, ax: Any = None) -> Display:
        """Draw; ``ax`` is one Axes for a one-panel figure, or a sequence with one Axes per panel.

        With ``ax`` given, only those axes are drawn in (see :class:`Frame`).
        """
        (rows, cols), size = self._grid()
        if ax is None:
            fig, axes = style.new_figure(rows, cols, figsize=size, subplot_kw=self.subplot_kw)
        else:
            axes = np.atleast_1d(np.asarray(ax, dtype=object))
            if axes.size != rows * cols:
                raise InputError(f"{type(self).__name__}.plot needs {rows * cols} axes, got {axes.size}")
            axes = axes.reshape(rows, cols)
            fig = axes.flat[0].figure
        with style.style():
            self._draw(axes, Frame(fig, own=ax is None))
        self.figure_ = fig
        self.axes_ = [a for a in axes.flat if a.get_visible()]
        self.ax_ = self.axes_[0]
        return self

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _figure(self) -> Any:
        if not hasattr(self, "figure_"):
            self.plot()
        return self.figure_

    def save(self, path: str | Path, *, dpi: float | None = None) -> Path:
        """Write the figure as PNG or SVG (by extension), drawing it first if needed."""
        style.image_format(path)
        return style.save_figure(self._figure(), path, dpi=dpi)

    def to_bytes(self, fmt: str = "svg", *, dpi: float | None = None) -> bytes:
        """The figure encoded as SVG or PNG (for the HTML report)."""
        return style.figure_bytes(self._figure(), fmt, dpi=dpi)

    def _repr_png_(self) -> bytes:
        """What a notebook shows: the figure as PNG, drawn first if needed (figures bypass pyplot's inline hook)."""
        return self.to_bytes("png", dpi=NOTEBOOK_DPI)

    def close(self) -> None:
        """Release the figure's memory (figures are not tracked by pyplot, so this only drops the reference)."""
        for name in ("figure_", "ax_", "axes_"):
            self.__dict__.pop(name, None)

    def summary(self) -> dict[str, Any]:  # pragma: no cover - abstract
        """The plotted numbers as plain JSON-able data."""
        raise NotImplementedError
