"""The Turing test as a figure: each method's ROC curve under the judge, and its τ profile beside people's.

The numbers are those of ``packseq evaluate --turing --json`` (:class:`packseq.evaluation.turing.TuringEvaluation`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from packseq.errors import InputError
from packseq.plots import style
from packseq.plots._display import Display, Frame

__all__ = ["TuringDisplay"]


class TuringDisplay(Display):
    """Data: ``roc`` (method -> ``{"fpr": [...], "tpr": [...]}``), ``auc`` (method -> AUC), ``profiles`` (method ->
    share of (scene, other person) pairs per τ bin), ``people`` (the people's own profile), ``bins`` (τ edges)."""

    panels = (1, 2)
    figsize = (11.0, 4.8)

    def __init__(
        self,
        roc: Mapping[str, Mapping[str, list[float]]],
        auc: Mapping[str, float],
        profiles: Mapping[str, list[float]],
        people: list[float],
        bins: list[float],
    ) -> None:
        self.roc = dict(roc)
        self.auc = dict(auc)
        self.profiles = dict(profiles)
        self.people = list(people)
        self.bins = list(bins)

    @classmethod
    def from_json(cls, doc: Mapping[str, Any], *, where: str = "turing JSON") -> TuringDisplay:
        """From the JSON of ``packseq evaluate --turing --json``."""
        try:
            methods = doc["methods"]
            judge = "" if all("roc" in f for f in methods.values()) else "_logistic"  # the boosting judge if run
            roc = {m: f["roc" + judge] for m, f in methods.items()}
            auc = {m: float(f["auc" + judge]["mean"]) for m, f in methods.items()}
            profiles = {m: list(f["histogram"]) for m, f in methods.items()}
            people, bins = list(doc["people"]["histogram"]), list(doc["profile_bins"])
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(
                f"{where}: expected the JSON of `packseq evaluate --turing --json` (methods with roc, auc, histogram)"
            ) from None
        if not methods:
            raise InputError(f"{where}: no method to plot")
        return cls(roc, auc, profiles, people, bins)

    @classmethod
    def from_evaluation(cls, result: Any) -> TuringDisplay:
        """From a :class:`packseq.evaluation.turing.TuringEvaluation`."""
        return cls.from_json(result.to_json())

    @classmethod
    def from_file(cls, path: str | Path) -> TuringDisplay:
        """From a file holding the ``--json`` output."""
        import orjson

        try:
            doc = orjson.loads(Path(path).read_bytes())
        except FileNotFoundError:
            raise InputError(f"{path}: no such file") from None
        except orjson.JSONDecodeError as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_json(doc, where=str(path))

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        roc_ax, profile_ax = axes.flat[0], axes.flat[1]
        colours = list(style.OKABE_ITO.values())
        order = sorted(self.roc, key=lambda m: self.auc[m])
        for i, name in enumerate(order):
            curve = self.roc[name]
            dashed = "--" if name.endswith("-sample") else "-"
            roc_ax.plot(
                curve["fpr"],
                curve["tpr"],
                dashed,
                color=colours[i % len(colours)],
                label=f"{name} ({self.auc[name]:.2f})",
            )
        roc_ax.plot([0, 1], [0, 1], ":", color=style.MUTED, label="chance (0.50)")
        roc_ax.set_xlabel("false positive rate (people judged machine)")
        roc_ax.set_ylabel("true positive rate (machine judged machine)")
        roc_ax.set_xlim(0, 1)
        roc_ax.set_ylim(0, 1)
        style.panel_title(roc_ax, "Judge ROC per method (AUC in the legend)")
        roc_ax.legend(loc="lower right", fontsize="x-small")
        centres = (np.asarray(self.bins[:-1]) + np.asarray(self.bins[1:])) / 2
        for i, name in enumerate(order):
            profile_ax.plot(centres, self.profiles[name], color=colours[i % len(colours)], alpha=0.8, label=name)
        profile_ax.plot(centres, self.people, color="black", linewidth=2.5, label="people")
        profile_ax.set_xlabel("Kendall τ to other sessions' people (shared objects)")
        profile_ax.set_ylabel("share of pairs")
        style.panel_title(profile_ax, "τ profile: a human-like method follows the black curve")
        frame.title("Turing test: can a judge tell each method's orders from people's?")
        frame.settle()

    def summary(self) -> dict[str, Any]:
        """AUC per method and the profile bins."""
        return {"auc": self.auc, "methods": list(self.roc)}
