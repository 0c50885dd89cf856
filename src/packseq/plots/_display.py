"""Base of the Display classes: scikit-learn's pattern (compute in ``from_*``, draw in ``plot``).

A Display holds the plotted numbers as trailing-underscore attributes as soon as it is built, so tests and
notebooks read the data without drawing. ``plot(ax=None)`` draws on the caller's axes when given, else on a
new figure, and returns ``self`` with, on every Display alike: ``figure_`` (the Figure), ``axes_`` (a flat list
of every panel drawn, in reading order: row by row, left to right) and ``ax_`` (the first, main panel, which is
``axes_[0]``). Grid cells left empty (small multiples that do not fill the last row) are hidden and not listed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from packseq.errors import InputError
from packseq.plots import style


class Display:
    """Common saving and summarising; subclasses implement ``_draw(axes)`` and ``summary()``."""

    panels: tuple[int, int] = (1, 1)
    """Grid of axes a fresh figure gets (rows, columns)."""
    figsize: tuple[float, float] = (6.4, 4.4)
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
        """Draw; ``ax`` is one Axes for a one-panel figure, or a sequence with one Axes per panel."""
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
            self._draw(axes, fig)
        self.figure_ = fig
        self.axes_ = [a for a in axes.flat if a.get_visible()]
        self.ax_ = self.axes_[0]
        return self

    def _draw(self, axes: np.ndarray, fig: Any) -> None:  # pragma: no cover - abstract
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

    def close(self) -> None:
        """Release the figure's memory (figures are not tracked by pyplot, so this only drops the reference)."""
        for name in ("figure_", "ax_", "axes_"):
            self.__dict__.pop(name, None)

    def summary(self) -> dict[str, Any]:  # pragma: no cover - abstract
        """The plotted numbers as plain JSON-able data."""
        raise NotImplementedError
