"""``packseq evaluate --placements``: teacher-forced, participant-grouped cross-validation of placement methods.

Each test step gets the person's own history (the box as they had filled it); every method is fitted on the
other folds' people (geometry included) and suggests one pose. Per method: median and mean bounding-box centre
error (cm), face accuracy, yaw error (degrees, modulo a half turn, where the same mesh axis is up) and the
feasibility rate (footprint inside the walls, bottom at or above the floor and top within the box height plus
the margin, at most 5 mm overlap with the placed objects' boxes), also restricted to the steps where some pose
passes that rule at all (:func:`pose_exists`: in some people's recorded boxes none does). Yaw is not scored
for near-cubic bounding boxes (fruit, balls), whose turn about the vertical is arbitrary.
Intervals resample participant sessions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.faces import fit_geometries, geometry, raw_face, yaw_difference, yaw_of
from packseq.data.heightmap import OVERLAP_M, PlacedObject, Step, dataset_steps, max_penetration, place
from packseq.evaluation.bootstrap import bootstrap_indices
from packseq.evaluation.splits import EvalScene, grouped_folds
from packseq.placement.base import YAWS
from packseq.placement.candidates import HEIGHT_MARGIN_M, TOP_LIMIT_M
from packseq.placement.learned import fit_all

__all__ = ["evaluate_placements", "feasible", "markdown", "per_object", "pose_exists", "score_step", "summarise"]


TOLERANCE_M = 0.001


def feasible(obj: PlacedObject, placed: Sequence[PlacedObject]) -> bool:
    """The feasibility rule of the issue, on exact bounding boxes."""
    corners = obj.corners()
    inside = (np.abs(corners[:, 0]).max() <= BOX_WIDTH_M / 2 + TOLERANCE_M) and (
        np.abs(corners[:, 2]).max() <= BOX_LENGTH_M / 2 + TOLERANCE_M
    )
    height = corners[:, 1].min() >= -TOLERANCE_M and corners[:, 1].max() <= BOX_HEIGHT_M + HEIGHT_MARGIN_M + TOLERANCE_M
    return bool(inside and height and max_penetration(obj, placed) <= OVERLAP_M)


def pose_exists(method: Any, step: Step) -> bool:
    """Whether any face and yaw of the shared search has a window that passes the rule exactly in the step's
    box (the person's own recorded state): when none does, no method can suggest a feasible pose there."""
    g = method.geometry_of(step.object)
    for face in g.faces:
        for yaw in YAWS:
            found = method.rest_grid(step.object, step.state, g.canonical_raw(face), yaw)
            if found is not None and float(found[1].min()) + found[0].height <= TOP_LIMIT_M:
                return True
    return False


def _round(g: Any) -> bool:
    """A bounding box within 10% of a cube (fruit, balls): its yaw means nothing and is not scored."""
    return max(g.extents_m) <= 1.1 * min(g.extents_m)


def score_step(method: Any, step: Step) -> dict[str, float]:
    """One suggestion against the person's placement."""
    g = method.geometry_of(step.object)
    s = method.suggest(step.object, step.state)
    truth = place(g, step.position, step.rotation)
    mine = place(g, s.position, s.rotation)
    same_axis = raw_face(s.rotation)[1] == raw_face(step.rotation)[1] and not _round(g)
    return {
        "error_cm": 100 * float(np.linalg.norm(mine.centre - truth.centre)),
        "error_xz_cm": 100 * float(np.linalg.norm((mine.centre - truth.centre)[[0, 2]])),
        "face": float(s.face == g.raw_face_name(raw_face(step.rotation))),
        "yaw_deg": math.degrees(yaw_difference(yaw_of(s.rotation), yaw_of(step.rotation))) if same_axis else math.nan,
        "feasible": float(feasible(mine, step.state.placed)),
    }


def evaluate_placements(
    scenes: Sequence[Any],
    *,
    folds: int = 5,
    seed: int = 0,
    resamples: int = 2000,
    factory: Callable[[Sequence[Any], Any], dict[str, Any]] = fit_all,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Cross-validated figures per method, with participant-session bootstrap intervals."""
    scenes = [s for s in scenes if len(s.placements) > 0]
    by_name = {s.name: s for s in scenes}
    splits = grouped_folds([EvalScene(s.name, int(s.participant), tuple(s.order)) for s in scenes], folds, seed=seed)
    rows: dict[str, list[dict[str, float]]] = {}
    sessions: list[int] = []
    objects: list[str] = []
    for fold in splits:
        train = [by_name[s.name] for s in fold.train]
        test = [by_name[s.name] for s in fold.test]
        geoms = fit_geometries(train)
        methods = factory(train, geoms)
        seen = dict(geoms)
        for key in {p.object for sc in test for p in sc.placements} - set(seen):
            seen[key] = geometry(key)  # a type no training person packed: sizes only, origin at the centre
        steps = dataset_steps(test, seen)
        possible = [pose_exists(next(iter(methods.values())), st) for st in steps]
        for name, m in methods.items():
            scored = [score_step(m, st) for st in steps]
            for r, ok in zip(scored, possible, strict=True):
                r["possible"] = float(ok)
                r["feasible_if_possible"] = r["feasible"] if ok else math.nan
            rows.setdefault(name, []).extend(scored)
        sessions.extend(st.participant for st in steps)
        objects.extend(st.object for st in steps)
        if progress is not None:
            progress(1)
    result = summarise(rows, np.array(sessions), seed=seed, resamples=resamples, folds=folds)
    result["per_object"] = per_object(rows, objects)
    return result


def per_object(rows: dict[str, list[dict[str, float]]], objects: Sequence[str]) -> dict[str, Any]:
    """Per method and object type: steps, median position error (cm), face accuracy, feasibility rate."""
    keys = np.array(objects)
    out: dict[str, Any] = {}
    for name, items in rows.items():
        error = np.array([r["error_cm"] for r in items])
        face = np.array([r["face"] for r in items])
        ok = np.array([r["feasible"] for r in items])
        out[name] = {
            key: {
                "n": int((keys == key).sum()),
                "error_cm_median": round(float(np.median(error[keys == key])), 3),
                "face": round(float(face[keys == key].mean()), 4),
                "feasible": round(float(ok[keys == key].mean()), 4),
            }
            for key in sorted(set(objects))
        }
    return out


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    order = np.argsort(values)
    v, w = values[order], weights[:, order]
    cum = w.cumsum(axis=1)
    half = cum[:, -1:] / 2
    return v[np.argmax(cum >= half, axis=1)]


def summarise(
    rows: dict[str, list[dict[str, float]]], sessions: np.ndarray, *, seed: int, resamples: int, folds: int
) -> dict[str, Any]:
    """Point figures and 95% intervals from resampling whole participant sessions (paired across methods)."""
    groups, inverse = np.unique(sessions, return_inverse=True)
    idx = bootstrap_indices(len(groups), resamples=resamples, seed=seed)
    counts = np.stack([np.bincount(r, minlength=len(groups)) for r in idx])  # (resamples, groups)
    weights = counts[:, inverse].astype(float)  # (resamples, steps)
    out: dict[str, Any] = {}
    for name, items in rows.items():
        fig: dict[str, Any] = {}
        for metric in ("error_cm", "error_xz_cm", "face", "yaw_deg", "feasible", "possible", "feasible_if_possible"):
            if not items or metric not in items[0]:
                continue
            v = np.array([r[metric] for r in items])
            ok = ~np.isnan(v)
            w = weights[:, ok]
            vv = v[ok]
            means = (w @ vv) / np.maximum(w.sum(axis=1), 1)
            fig[metric] = _interval(float(vv.mean()) if vv.size else math.nan, means)
            if metric in ("error_cm", "error_xz_cm", "yaw_deg") and vv.size:
                fig[metric + "_median"] = _interval(float(np.median(vv)), _weighted_median(vv, w))
        fig["n"] = len(items)
        out[name] = fig
    baselines = [n for n in out if not n.startswith("learned")]
    result = {"folds": folds, "seed": seed, "resamples": resamples, "sessions": len(groups), "methods": out}
    if baselines:
        best = min(baselines, key=lambda n: out[n]["error_cm_median"]["value"])
        mode = out.get("type-mean", {}).get("face", {}).get("value")
        result["targets"] = {
            name: {
                "best_baseline": best,
                "median_error_reduction": round(
                    1 - out[name]["error_cm_median"]["value"] / out[best]["error_cm_median"]["value"], 4
                ),
                "face_accuracy_minus_mode": None if mode is None else round(out[name]["face"]["value"] - mode, 4),
                "feasible": out[name]["feasible"]["value"],
                "feasible_if_possible": out[name].get("feasible_if_possible", {}).get("value"),
                "pose_exists": out[name].get("possible", {}).get("value"),
            }
            for name in out
            if name.startswith("learned")
        }
    return result


def _interval(value: float, sample: np.ndarray) -> dict[str, Any]:
    lo, hi = np.percentile(sample, [2.5, 97.5]) if sample.size else (math.nan, math.nan)
    return {"value": round(value, 4), "ci95": [round(float(lo), 4), round(float(hi), 4)]}


def markdown(result: dict[str, Any]) -> str:
    """The table of :func:`evaluate_placements` as markdown."""
    lines = [
        f"## Placements ({result['folds']}-fold participant-grouped CV, teacher-forced; "
        f"95% intervals over {result['sessions']} participant sessions)",
        "",
        "| method | median error (cm) | mean error (cm) | median xz error (cm) | face accuracy | yaw error (deg) "
        "| feasible | feasible where a pose exists |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def cell(d: dict[str, Any], pct: bool = False) -> str:
        f = (lambda x: f"{100 * x:.1f}%") if pct else (lambda x: f"{x:.2f}")
        return f"{f(d['value'])} [{f(d['ci95'][0])}, {f(d['ci95'][1])}]"

    for name, m in result["methods"].items():
        lines.append(
            f"| {name} | {cell(m['error_cm_median'])} | {cell(m['error_cm'])} | {cell(m['error_xz_cm_median'])} "
            f"| {cell(m['face'], True)} | {cell(m['yaw_deg'])} | {cell(m['feasible'], True)} "
            f"| {cell(m['feasible_if_possible'], True) if 'feasible_if_possible' in m else '-'} |"
        )
    for name, t in (result.get("targets") or {}).items():
        lines += [
            "",
            f"{name} vs the best baseline ({t['best_baseline']}): median error "
            f"{100 * t['median_error_reduction']:.1f}% lower (target 25%); face accuracy "
            f"{100 * t['face_accuracy_minus_mode']:+.1f} points vs the per-type mode; {100 * t['feasible']:.1f}% "
            "feasible (target 100%)"
            + (
                f"; {100 * t['feasible_if_possible']:.1f}% where any pose passes the rule "
                f"({100 * t['pose_exists']:.1f}% of the steps)."
                if t.get("feasible_if_possible") is not None
                else "."
            ),
        ]
    return "\n".join(lines) + "\n"
