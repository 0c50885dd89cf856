"""Where each object was put down, seen from above (thesis Figure 4.11).

Placement translations are normalised to the box: index 0 (x) and index 2 (z) run from -1 to 1 across the box,
index 1 (y, up) from 0 to 1. They are converted to metres from the box centre with the inner half-sizes: x along
the box width (0.346 m), z along its length (0.228 m); a fit of the object trajectories' world end points
against these translations confirms that mapping (1 cm residual). The height is ignored, as in the thesis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame
from packseq.plots._objects import (
    BOX_LENGTH_M,
    BOX_WIDTH_M,
    grid_shape,
    label,
    parse_objects,
    placements_by_object,
)

__all__ = ["PlacementsDisplay", "density_levels", "kde_grid", "to_metres"]


MARGIN = 0.2
"""Fraction of the box shown beyond each wall, at least."""
MAX_VIEW = 1.5
"""The view grows to show placements up to this many half-sizes from the centre; further ones are counted."""


DENSITY_GRID = (90, 60)
"""Points of the density grid across the view (x, z)."""
TABLE_SIDE = "table side (\u2212z)"
PARTICIPANT = "participant (+x, \u2212z)"
"""Where the table and the participant were: the table on the box's -z side, the headset on median above the
(+x, -z) corner at the moment of a placement (20 scenes with a headset trajectory; docs/figures.md)."""


def kde_grid(positions: np.ndarray, lim_x: float, lim_z: float) -> tuple[Any, Any, Any] | None:
    """A Gaussian kernel density (Scott's bandwidth) of ``positions`` on a grid over the view; ``None`` when
    there are fewer than 3 distinct points or they lie on a line (no 2-D density)."""
    from scipy.stats import gaussian_kde

    points = np.asarray(positions, dtype=float).reshape(-1, 2)
    points = points[np.isfinite(points).all(axis=1)]
    if len(np.unique(points, axis=0)) < 3:
        return None
    try:
        kde = gaussian_kde(points.T)
    except (np.linalg.LinAlgError, ValueError):
        return None
    xs = np.linspace(-lim_x, lim_x, DENSITY_GRID[0])
    zs = np.linspace(-lim_z, lim_z, DENSITY_GRID[1])
    gx, gz = np.meshgrid(xs, zs)
    values = kde(np.vstack([gx.ravel(), gz.ravel()])).reshape(gx.shape)
    return xs, zs, values


def density_levels(values: np.ndarray, count: int = 6) -> np.ndarray:
    """Contour levels from 10% to 90% of the peak: the faintest tenth stays white, so the box reads clearly."""
    peak = float(np.max(values))
    return np.linspace(0.1, 0.9, count) * peak


def _density_cmap() -> Any:
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list("packseq-density", ["#e6f1f8", style.PRIMARY])


def _mark_sides(ax: Any) -> None:
    """Name the table side and the participant's corner at the view's edge (outside the box walls)."""
    for x, ha, text in ((0.5, "center", TABLE_SIDE), (0.99, "right", PARTICIPANT)):
        ax.text(x, 0.015, text, transform=ax.transAxes, ha=ha, va="bottom", fontsize=7, color="#444444", zorder=4)


def to_metres(translations: np.ndarray) -> np.ndarray:
    """``(n, 3)`` box-normalised translations -> ``(n, 2)`` top-down (x, z) metres from the box centre."""
    t = np.asarray(translations, dtype=float).reshape(-1, 3)
    return np.column_stack([t[:, 0] * BOX_WIDTH_M / 2, t[:, 2] * BOX_LENGTH_M / 2])


class PlacementsDisplay(Display):
    """Figure 4.11, one panel per object. Data per object key, in panel order: ``positions_m`` (``(n, 2)`` x, z
    in m from the box centre), ``means_m`` and ``stds_m`` (per axis, sample SD with ddof=1, NaN below 2
    placements) and, when known, ``translations`` (raw, box-normalised, ``(n, 3)``); ``objects`` lists the keys,
    ``counts`` the placements per key."""

    max_cols: ClassVar[int] = 4

    def __init__(
        self,
        positions_m: Mapping[str, Any],
        means_m: Mapping[str, Any],
        stds_m: Mapping[str, Any],
        *,
        translations: Mapping[str, Any] | None = None,
    ) -> None:
        if not positions_m:
            raise InputError("no placements to plot")
        self.positions_m = {k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in positions_m.items()}
        self.means_m = {k: np.asarray(means_m[k], dtype=float) for k in self.positions_m}
        self.stds_m = {k: np.asarray(stds_m[k], dtype=float) for k in self.positions_m}
        self.translations = translations

    @property
    def objects(self) -> list[str]:
        """Object keys in panel order."""
        return list(self.positions_m)

    @property
    def counts(self) -> dict[str, int]:
        """Placements per object key."""
        return {k: len(p) for k, p in self.positions_m.items()}

    @classmethod
    def from_translations(cls, translations: Mapping[str, Any]) -> PlacementsDisplay:
        """From ``{object key: (n, 3) box-normalised place translations}``."""
        raw = {k: np.asarray(v, dtype=float).reshape(-1, 3) for k, v in translations.items()}
        positions = {k: to_metres(t) for k, t in raw.items()}
        return cls(
            positions,
            {k: p.mean(axis=0) for k, p in positions.items()},
            {k: p.std(axis=0, ddof=1) if len(p) > 1 else np.full(2, np.nan) for k, p in positions.items()},
            translations=raw,
        )

    @classmethod
    def from_dataset(cls, dataset: Any, *, objects: str | Sequence[str] | None = None) -> PlacementsDisplay:
        """Cleaned placements of ``objects`` (names or keys; all objects when ``None``) in a Dataset."""
        grouped = placements_by_object(dataset, parse_objects(objects))
        return cls.from_translations(
            {k: np.array([p.place.translation for _, p in items]) for k, items in grouped.items()}
        )

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        rows, cols = grid_shape(len(self.objects), self.max_cols)
        return (rows, cols), (3.7 * cols + 0.4, 2.75 * rows + 0.7)

    def _limits(self) -> tuple[float, float]:
        """Half-widths of the view (m), shared by every panel so all boxes are drawn at one scale."""
        everything = np.abs(np.vstack(list(self.positions_m.values())))
        half = np.array([BOX_WIDTH_M / 2, BOX_LENGTH_M / 2])
        seen = np.where(everything <= half * MAX_VIEW, everything, 0).max(axis=0) / half
        x, z = np.maximum(1 + MARGIN, np.minimum(seen + MARGIN / 2, MAX_VIEW)) * half
        return float(x), float(z)

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        hx, hz = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
        lim_x, lim_z = self._limits()
        flat = list(axes.flat)
        titles: list[str] = []
        cmap = _density_cmap()
        for ax, key in zip(flat, self.objects, strict=False):
            pos = self.positions_m[key]
            ax.add_patch(Rectangle((-hx, -hz), 2 * hx, 2 * hz, fill=False, edgecolor=style.MUTED, lw=2, zorder=3))
            density = kde_grid(pos, lim_x, lim_z)
            if density is not None:
                xs, zs, values = density
                levels = density_levels(values)
                ax.contourf(xs, zs, values, levels=levels, cmap=cmap, zorder=1, extend="max")
            ax.scatter(pos[:, 0], pos[:, 1], s=5, color="#222222", alpha=0.45, edgecolor="none", zorder=2)
            _mark_sides(ax)
            off = int(np.sum((np.abs(pos[:, 0]) > lim_x) | (np.abs(pos[:, 1]) > lim_z)))
            ax.set_xlim(-lim_x, lim_x)
            ax.set_ylim(-lim_z, lim_z)
            ax.set_aspect("equal")
            ax.grid(False)
            titles.append(
                f"{label(key)} (n = {self.counts[key]}" + (f", {off} outside the view)" if off else ")")
            )
            ax.set_xlabel("x, along box width (m)")
            ax.set_ylabel("z, along length (m)")
        for ax in flat[len(self.objects) :]:
            ax.set_visible(False)
        if frame.own and len(flat) > 1:  # every panel has the same limits, so inner tick labels only repeat
            for ax in flat[: len(self.objects)]:
                ax.label_outer()
        handles = [
            Line2D([], [], ls="", marker="o", ms=3, color="#222222", alpha=0.6, label="one placement"),
            Rectangle((0, 0), 1, 1, color=cmap(0.75), label="density (KDE; darker: more)"),
            Rectangle((0, 0), 1, 1, fill=False, edgecolor=style.MUTED, lw=2, label="box inner walls (to scale)"),
        ]
        frame.legend(handles, fallback=flat[0])
        frame.settle()
        for ax, title in zip(flat, titles, strict=False):
            style.panel_title(ax, title)
        frame.title("Where objects were placed in the box, seen from above (centre = 0 m)")

    def summary(self) -> dict[str, Any]:
        """Per object: count, mean and SD (m) per axis."""
        return {
            "box_m": {"width_x": BOX_WIDTH_M, "length_z": BOX_LENGTH_M},
            "objects": {
                k: {
                    "n": self.counts[k],
                    "mean_m": {"x": float(self.means_m[k][0]), "z": float(self.means_m[k][1])},
                    "sd_m": {"x": float(self.stds_m[k][0]), "z": float(self.stds_m[k][1])},
                }
                for k in self.objects
            },
        }
