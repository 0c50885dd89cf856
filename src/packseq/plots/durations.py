"""Scene durations (thesis Figure 4.9): their histogram with a fitted gamma density, and duration against the
number of objects packed with a least-squares line whose slope is the seconds each object adds."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame

__all__ = ["DurationsDisplay", "fit_gamma"]


def fit_gamma(durations_s: ArrayLike) -> tuple[float, float]:
    """Maximum-likelihood gamma fit with the location fixed at 0: ``(shape k, scale θ in s)``, NaN when undefined.

    This is :func:`packseq.data.stats.gamma_fit`, the fit ``packseq data stats`` prints (rounded to 4 decimals).
    """
    from packseq.data.stats import gamma_fit

    fit = gamma_fit(np.asarray(durations_s, dtype=float))
    return (float(fit["shape"]), float(fit["scale"])) if fit else (float("nan"), float("nan"))


MEAN_COLOUR = "#222222"
"""The mean's line: near-black over the blue bars and dots, so it stays visible where they are dense."""


class DurationsDisplay(Display):
    """Figure 4.9. Data: ``durations_s`` and ``n_objects`` (one per scene), ``scenes`` (names), the gamma fit
    ``gamma_shape`` and ``gamma_scale`` (s), ``mean_s``, ``std_s`` (sample SD), ``median_s``, and the least-squares line
    ``slope`` (s per object), ``intercept`` (s) and ``r`` (Pearson correlation). A fit left NaN is not drawn."""

    panels = (1, 2)
    figsize = (11.0, 4.2)

    def __init__(
        self,
        durations_s: ArrayLike,
        n_objects: ArrayLike,
        *,
        scenes: Sequence[str] | None = None,
        gamma_shape: float = float("nan"),
        gamma_scale: float = float("nan"),
        mean_s: float = float("nan"),
        std_s: float = float("nan"),
        median_s: float = float("nan"),
        slope: float = float("nan"),
        intercept: float = float("nan"),
        r: float = float("nan"),
    ) -> None:
        self.durations_s = np.asarray(durations_s, dtype=float)
        self.n_objects = np.asarray(n_objects, dtype=int)
        self.scenes = list(scenes) if scenes is not None else [str(i) for i in range(len(self.durations_s))]
        self.gamma_shape = gamma_shape
        self.gamma_scale = gamma_scale
        self.mean_s = mean_s
        self.std_s = std_s
        self.median_s = median_s
        self.slope = slope
        self.intercept = intercept
        self.r = r

    @classmethod
    def from_durations(
        cls, durations_s: Sequence[float], n_objects: Sequence[int], *, scenes: Sequence[str] | None = None
    ) -> DurationsDisplay:
        """From plain numbers: one duration (s) and one object count per scene; fits the gamma and the line."""
        from scipy import stats

        d = np.asarray(durations_s, dtype=float)
        n = np.asarray(n_objects, dtype=float)
        if d.ndim != 1 or d.shape != n.shape:
            raise InputError(f"durations ({d.shape}) and object counts ({n.shape}) must be equal-length 1-D lists")
        if len(d) < 2:
            raise InputError(f"need at least 2 scenes with a positive duration to fit, got {len(d)}")
        if not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise InputError("every duration must be a positive number of seconds")
        shape, scale = fit_gamma(d)
        slope = intercept = r = float("nan")  # every scene with the same number of objects: no line to fit
        if np.ptp(n) > 0:
            from packseq.data.stats import seconds_per_object

            fit = stats.linregress(n, d)  # intercept and r; the slope is the one ``packseq data stats`` prints
            per_object = seconds_per_object(n, d)
            assert per_object is not None  # two scenes or more, different object counts
            slope = float(per_object)
            intercept, r = float(fit.intercept), float(fit.rvalue)
        return cls(
            d,
            n.astype(int),
            scenes=scenes,
            gamma_shape=shape,
            gamma_scale=scale,
            mean_s=float(d.mean()),
            std_s=float(d.std(ddof=1)),
            median_s=float(np.median(d)),
            slope=slope,
            intercept=intercept,
            r=r,
        )

    @classmethod
    def from_dataset(
        cls, dataset: Any, *, skip_invalid: bool = False, progress: Callable[[int], None] | None = None
    ) -> DurationsDisplay:
        """From a :class:`packseq.data.Dataset` (reads every trajectory); scenes with no placement are left out."""
        dataset = dataset.load_trajectories(skip_invalid=skip_invalid, progress=progress)
        scenes = [s for s in dataset if len(s.placements) > 0]
        return cls.from_durations(
            [s.duration_s for s in scenes], [len(s.order) for s in scenes], scenes=[s.name for s in scenes]
        )

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        from scipy import stats

        ax_hist, ax_line = axes.flat
        d, n = self.durations_s, self.n_objects
        edges = np.histogram_bin_edges(d, bins="auto")
        ax_hist.hist(d, bins=edges, color=style.PRIMARY, alpha=0.75, edgecolor="white", label="scenes")
        grid = np.linspace(0, edges[-1] * 1.05, 400)
        if np.isfinite(self.gamma_shape):
            density = stats.gamma.pdf(grid, self.gamma_shape, scale=self.gamma_scale)
            ax_hist.plot(
                grid,
                density * len(d) * np.diff(edges).mean(),  # scaled to the histogram's counts
                color=style.ACCENT,
                label=f"gamma fit (MLE, loc 0): k = {self.gamma_shape:.2f}, θ = {self.gamma_scale:.1f} s",
            )
        if np.isfinite(self.mean_s):
            median = f", median {self.median_s:.1f} s" if np.isfinite(self.median_s) else ""
            ax_hist.axvline(
                self.mean_s, color=MEAN_COLOUR, ls="--", lw=2.0, zorder=3, label=f"mean {self.mean_s:.1f} s{median}"
            )
        ax_hist.set_xlim(0, grid[-1])
        ax_hist.set_xlabel("scene duration (s)")
        ax_hist.set_ylabel("scenes")
        frame.settle()
        sd = f" (SD {self.std_s:.0f} s)" if np.isfinite(self.std_s) else ""
        style.panel_legend(ax_hist, f"(a) Scene durations, {len(d)} scenes{sd}", ncols=1)

        ax_line.scatter(n, d, s=18, color=style.PRIMARY, alpha=0.55, edgecolor="none", label="scene")
        if np.isfinite(self.slope):
            xs = np.array([n.min() - 0.5, n.max() + 0.5])
            ax_line.plot(
                xs,
                self.intercept + self.slope * xs,
                color=style.ACCENT,
                label=f"least squares: {self.slope:+.1f} s per object (r = {self.r:.2f})",
            )
        if np.isfinite(self.mean_s):
            mean = f"mean {self.mean_s:.1f} s"
            ax_line.axhline(self.mean_s, color=MEAN_COLOUR, ls="--", lw=2.0, zorder=3, label=mean)
        ax_line.set_xlabel("objects packed (count)")
        ax_line.set_ylabel("scene duration (s)")
        ax_line.xaxis.get_major_locator().set_params(integer=True)
        ax_line.set_ylim(bottom=0)
        style.panel_legend(ax_line, "(b) Duration against objects packed", ncols=1)  # as many rows as (a)
        frame.title("How long packing a box took")

    def summary(self) -> dict[str, Any]:
        """The fitted numbers and the per-scene data."""
        return {
            "scenes": len(self.durations_s),
            "mean_s": self.mean_s,
            "std_s": self.std_s,
            "median_s": self.median_s,
            "gamma": {"shape": self.gamma_shape, "scale_s": self.gamma_scale, "loc": 0.0},
            "regression": {"slope_s_per_object": self.slope, "intercept_s": self.intercept, "r": self.r},
            "durations_s": dict(zip(self.scenes, self.durations_s.tolist(), strict=True)),
        }



