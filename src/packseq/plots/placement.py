"""Placement figures: one scene step by step (the person's poses beside the model's), and the error per object.

``PlacementStepsDisplay`` is teacher-forced like ``packseq evaluate --placements``: at every step the model sees
the box as the person had filled it and suggests a pose for the object the person put in next; each row shows
the box from above (x across, z along) and from the side (x across, y up) with the earlier objects in grey, the
person's object in blue and the model's suggestion in orange outline.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.errors import InputError, kind
from packseq.plots import style
from packseq.plots._display import Display, Frame
from packseq.plots._objects import label

__all__ = ["PlacementErrorsDisplay", "PlacementStepsDisplay", "held_out_scenes"]


MAX_STEPS = 30
"""Rows drawn at most (BoxED scenes have up to 24 placements)."""


def _outline(corners: np.ndarray, a: int, b: int) -> np.ndarray:
    """The convex outline of a box's corners projected on axes ``a``, ``b`` (closed polygon)."""
    from packseq.data.heightmap import _hull

    hull = _hull(np.asarray(corners)[:, [a, b]])
    return np.vstack([hull, hull[:1]])


def _scene(dataset: Any, scene: str) -> Any:
    names = [s.name for s in dataset]
    if scene not in names:
        raise InputError(f"scene {scene!r} is not in the dataset; scenes look like {', '.join(names[:3])}")
    target = next(s for s in dataset if s.name == scene)
    if not target.placements:
        raise InputError(f"scene {scene!r} has no placement to plot")
    return target


def held_out_scenes(dataset: Any, scene: str) -> list[Any]:
    """The scenes :meth:`PlacementStepsDisplay.from_scene` fits its default model on: every other participant's
    (so the person is held out). Public so a caller can say how many while the fit runs."""
    target = _scene(dataset, scene)
    train = [s for s in dataset if s.participant != target.participant and s.placements]
    if not train:
        raise InputError(f"no scene of another participant than {target.participant} to fit the model on")
    return train


class PlacementStepsDisplay(Display):
    """Data: ``objects`` (in packing order), ``person`` and ``model`` (``(8, 3)`` bounding-box corners per step,
    box frame, m), ``errors_cm`` (centre distance per step), ``feasible`` (the model's pose passes the rule),
    ``scene`` and ``method`` (names for the title)."""

    figsize: ClassVar[tuple[float, float]] = (6.4, 1.7)

    def __init__(
        self,
        objects: Sequence[str],
        person: Sequence[Any],
        model: Sequence[Any],
        errors_cm: Sequence[float],
        feasible: Sequence[bool],
        *,
        scene: str = "",
        method: str = "learned",
    ) -> None:
        if not objects:
            raise InputError("no placements to plot")
        if not len(objects) == len(person) == len(model) == len(errors_cm) == len(feasible):
            raise InputError("objects, person, model, errors_cm and feasible need one entry per step")
        self.objects = list(objects)
        self.person = [np.asarray(c, dtype=float) for c in person]
        self.model = [np.asarray(c, dtype=float) for c in model]
        self.errors_cm = [float(e) for e in errors_cm]
        self.feasible = [bool(f) for f in feasible]
        self.scene = scene
        self.method = method

    @classmethod
    def from_scene(cls, dataset: Any, scene: str, placement: Any = None, *, method: str = "learned") -> Any:
        """Teacher-forced suggestions for every step of ``scene``; ``placement`` defaults to the learned model fitted
        on the other participants' scenes (so the person is held out)."""
        from packseq.data.faces import fit_geometries, geometry
        from packseq.data.heightmap import place, scene_steps
        from packseq.placement.evaluation import feasible as rule
        from packseq.placement.learned import LearnedPlacement

        target = _scene(dataset, scene)
        if placement is None:
            placement = LearnedPlacement().fit(held_out_scenes(dataset, scene))
        geoms = dict(getattr(placement, "geometries_", {}) or fit_geometries([target]))
        for p in target.placements:
            geoms.setdefault(p.object, geometry(p.object))
        objects, person, model, errors, ok = [], [], [], [], []
        for step in scene_steps(target, geoms):
            g = placement.geometry_of(step.object)
            s = placement.suggest(step.object, step.state)
            truth, mine = place(g, step.position, step.rotation), place(g, s.position, s.rotation)
            objects.append(step.object)
            person.append(truth.corners())
            model.append(mine.corners())
            errors.append(100 * float(np.linalg.norm(mine.centre - truth.centre)))
            ok.append(rule(mine, step.state.placed))
        return cls(objects, person, model, errors, ok, scene=scene, method=method)

    def _grid(self) -> tuple[tuple[int, int], tuple[float, float]]:
        n = min(len(self.objects), MAX_STEPS)
        return (n, 2), (self.figsize[0], self.figsize[1] * n + 0.6)

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        n = min(len(self.objects), MAX_STEPS)
        hw, hl = BOX_WIDTH_M / 2, BOX_LENGTH_M / 2
        for k in range(n):
            top, side = axes[k, 0], axes[k, 1]
            for ax, (a, b), (lo, hi) in ((top, (0, 2), (-hl, hl)), (side, (0, 1), (0.0, BOX_HEIGHT_M))):
                ax.plot([-hw, hw, hw, -hw, -hw], [lo, lo, hi, hi, lo], color=style.MUTED, lw=1.0)
                for c in self.person[:k]:
                    o = _outline(c, a, b)
                    ax.fill(o[:, 0], o[:, 1], color="#bbbbbb", alpha=0.5, lw=0)
                o = _outline(self.person[k], a, b)
                ax.fill(o[:, 0], o[:, 1], color=style.PRIMARY, alpha=0.6, lw=0, label="person")
                o = _outline(self.model[k], a, b)
                ax.plot(o[:, 0], o[:, 1], color=style.SECONDARY, lw=1.6, label=self.method)
                ax.set_aspect("equal")
                ax.set_xlim(-hw - 0.03, hw + 0.03)
                ax.set_xticks([])
                ax.set_yticks([])
            top.set_ylim(-hl - 0.03, hl + 0.03)
            side.set_ylim(-0.01, BOX_HEIGHT_M + 0.12)
            flag = "" if self.feasible[k] else ", infeasible"
            top.set_title(f"{k + 1}. {label(self.objects[k])}: {self.errors_cm[k]:.1f} cm{flag}", loc="left")
            side.set_title("side (x, up)", loc="left")
        frame.title(f"Placements of {self.scene}: person (blue) and {self.method} (orange), top and side views")
        frame.footnote("Teacher-forced: each step sees the box as the person had filled it (grey).")
        frame.settle()

    def summary(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "method": self.method,
            "steps": len(self.objects),
            "median_error_cm": round(float(np.median(self.errors_cm)), 3),
            "feasible": round(float(np.mean(self.feasible)), 4),
            "per_step": [
                {"object": o, "error_cm": round(e, 3), "feasible": f}
                for o, e, f in zip(self.objects, self.errors_cm, self.feasible, strict=True)
            ],
        }


EXPECTED = (
    "expected the JSON of `packseq evaluate DATASET --placements --json`, "
    "with per_object.METHOD.OBJECT.error_cm_median (cm)"
)


def _per_object_errors(result: Any, source: str) -> dict[str, dict[str, float]]:
    """``per_object.METHOD.OBJECT.error_cm_median`` of an evaluation, checked level by level."""
    if not isinstance(result, Mapping):
        raise InputError(f"{source}: {EXPECTED}; got {kind(result)}")
    if "per_object" not in result:
        hint = ""
        if {"out_of_frame", "objects"} <= set(result):
            hint = " (this looks like `packseq data placements --json`)"
        elif "methods" in result:
            hint = " (an evaluation without per-object figures: evaluate again with this packseq)"
        raise InputError(f"{source}: no per_object{hint}; {EXPECTED}")
    per = result["per_object"]
    if not isinstance(per, Mapping) or not per:
        raise InputError(f"{source}: per_object is {'empty' if per == {} else kind(per)}; {EXPECTED}")
    out: dict[str, dict[str, float]] = {}
    for method, objects in per.items():
        if not isinstance(objects, Mapping):
            raise InputError(
                f"{source}: per_object.{method} is {kind(objects)}, not an object of object types; {EXPECTED}"
            )
        out[str(method)] = {}
        for obj, figures in objects.items():
            where = f"per_object.{method}.{obj}"
            if not isinstance(figures, Mapping) or "error_cm_median" not in figures:
                what = "has no error_cm_median" if isinstance(figures, Mapping) else f"is {kind(figures)}"
                raise InputError(f"{source}: {where} {what}; {EXPECTED}")
            value = figures["error_cm_median"]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{source}: {where}.error_cm_median is {kind(value)}, not a number of cm")
            out[str(method)][str(obj)] = float(value)
    return out


class PlacementErrorsDisplay(Display):
    """Data: ``errors_cm`` (method -> object -> median position error, cm) and ``objects`` (rows, in order)."""

    figsize: ClassVar[tuple[float, float]] = (6.4, 6.4)

    def __init__(self, errors_cm: Mapping[str, Mapping[str, float]], objects: Sequence[str] | None = None) -> None:
        if not errors_cm or not any(errors_cm.values()):
            raise InputError("no per-object placement errors to plot (run `packseq evaluate --placements --json`)")
        self.errors_cm = {m: {o: float(v) for o, v in per.items()} for m, per in errors_cm.items()}
        found = sorted({o for per in self.errors_cm.values() for o in per})
        self.objects = list(objects) if objects is not None else found

    @classmethod
    def from_evaluation(cls, result: Mapping[str, Any], *, source: str = "the evaluation") -> Any:
        """From :func:`packseq.placement.evaluation.evaluate_placements` (or its JSON): its ``per_object``.

        Anything else (another command's JSON, a hand-edited file) fails with one line naming ``source`` and the
        part that is not as ``evaluate --placements --json`` writes it."""
        return cls(_per_object_errors(result, source))

    @classmethod
    def from_dataset(cls, dataset: Any, *, folds: int = 5, seed: int = 0, progress: Any = None) -> Any:
        """Cross-validate every placement method here; ``progress(1)`` is called after each fold."""
        from packseq.placement.evaluation import evaluate_placements

        result = evaluate_placements(list(dataset), folds=folds, seed=seed, resamples=200, progress=progress)
        return cls.from_evaluation(result)

    def _draw(self, axes: np.ndarray, frame: Frame) -> None:
        ax = axes.flat[0]
        methods = list(self.errors_cm)
        height = 0.8 / max(1, len(methods))
        colours = [style.PRIMARY, style.SECONDARY, style.ACCENT, style.MUTED, "#009e73", "#cc79a7"]
        y = np.arange(len(self.objects))
        handles = []
        for n, m in enumerate(methods):
            values = [self.errors_cm[m].get(o, np.nan) for o in self.objects]
            bars = ax.barh(y + n * height - 0.4 + height / 2, values, height, label=m, color=colours[n % len(colours)])
            handles.append(bars)
        ax.set_yticks(y)
        ax.set_yticklabels([label(o) for o in self.objects])
        ax.invert_yaxis()
        ax.set_xlabel("median position error (cm)")
        frame.legend(handles, fallback=ax)  # under the panel, where it covers no bar (long bars reach the right edge)
        frame.title("Placement error per object type (participant-grouped CV)")
        frame.settle()

    def summary(self) -> dict[str, Any]:
        return {"objects": self.objects, "median_error_cm": self.errors_cm}
