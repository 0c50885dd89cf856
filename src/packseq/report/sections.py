"""The report's optional sections: placements (``evaluate --placements``), the Turing test (``evaluate --turing``)
and rendered simulator episodes (``packseq sim``).

Each takes results its caller computed (the slow part: cross-validation, judging, physics) and returns one
``<section>``; none of them runs an evaluation or a simulation. The numbers are shown as the markdown reports
show them (:func:`packseq.placement.evaluation.markdown`, :mod:`packseq.report.turing`).
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from packseq.sim.runner import Shot

__all__ = ["placements_section", "sim_section", "turing_section"]

PLACEMENT_COLUMNS = (
    ("error_cm_median", "median error (cm)", False),
    ("error_cm", "mean error (cm)", False),
    ("error_xz_cm_median", "median xz error (cm)", False),
    ("face", "face accuracy", True),
    ("yaw_deg", "yaw error (deg)", False),
    ("feasible", "feasible", True),
)
"""Figure key, column title, shown as a percentage: the columns of ``evaluate --placements --report``."""

LOWER_IS_BETTER = frozenset({"error_cm_median", "error_cm", "error_xz_cm_median", "yaw_deg"})
"""Placement columns whose best value is the smallest."""


def _placement_cell(d: Any, pct: bool) -> str:
    if not isinstance(d, Mapping) or d.get("value") is None:
        return "n/a"

    def f(x: Any) -> str:
        return "n/a" if x is None else (f"{100 * x:.1f}%" if pct else f"{x:.2f}")

    lo, hi = (d.get("ci95") or [None, None])[:2]
    return f"{f(d['value'])} [{f(lo)}, {f(hi)}]"


def _best(methods: Mapping[str, Any]) -> set[tuple[int, int]]:
    cells: set[tuple[int, int]] = set()
    for j, (key, _, pct) in enumerate(PLACEMENT_COLUMNS, start=1):
        shown = {}
        for i, m in enumerate(methods.values()):
            value = (m.get(key) or {}).get("value")
            if isinstance(value, int | float):
                shown[i] = round(100 * value, 1) if pct else round(value, 2)
        if shown:
            target = min(shown.values()) if key in LOWER_IS_BETTER else max(shown.values())
            cells |= {(i, j) for i, v in shown.items() if v == target}
    return cells


def placements_section(
    result: Mapping[str, Any],
    *,
    figure_format: str = "png",
    dpi: float = 110,
    command: str = "packseq evaluate DATASET --placements",
) -> str:
    """The ``evaluate --placements`` table (participant-grouped CV, teacher-forced) and the error per object type
    (``plot placement-errors``), from :func:`packseq.placement.evaluation.evaluate_placements`'s result."""
    from packseq.errors import InputError
    from packseq.plots.placement import PlacementErrorsDisplay
    from packseq.report.html import _doc_link, _embed, _esc, _table

    methods = result.get("methods", {})
    rows = [[name, *(_placement_cell(m.get(k), pct) for k, _, pct in PLACEMENT_COLUMNS)] for name, m in methods.items()]
    table = _table(["method", *(t for _, t, _ in PLACEMENT_COLUMNS)], rows, best=_best(methods))
    targets = ""
    for name, t in (result.get("targets") or {}).items():
        targets += (
            f"<p>{_esc(name)} against the best baseline ({_esc(t['best_baseline'])}): median error "
            f"{100 * t['median_error_reduction']:.1f}% lower (target 25%); face accuracy "
            f"{100 * t['face_accuracy_minus_mode']:+.1f} points against the per-type mode; "
            f"{100 * t['feasible']:.1f}% feasible (target 100%).</p>"
        )
    note = (
        f"<p>{_esc(result.get('folds', '?'))}-fold cross-validation grouped by participant, teacher-forced: every "
        "step is predicted on the box as the person really left it, and compared with the person's placement. "
        f"Each cell is the mean (or median) with its 95% bootstrap interval over {_esc(result.get('sessions', '?'))} "
        "participant sessions; the best value of each column is shaded. Feasible: inside the box, resting height "
        "within it, overlap at most 5 mm with the placed objects' boxes. Definitions: "
        f"{_doc_link('docs/placements.md')}. Command: <code>{_esc(command)}</code></p>"
    )
    try:
        display = PlacementErrorsDisplay.from_evaluation(result)
        image = _embed(display, figure_format, "median placement error per object type", dpi, "placement-errors")
        figure = (
            f"<figure>{image}"
            "<figcaption>Median position error per object type and method (the same cross-validation). Command: "
            f"<code>{_esc(command.replace('evaluate', 'plot placement-errors', 1).replace(' --placements', ''))}"
            " -o placement-errors.png</code></figcaption></figure>"
        )
    except InputError as exc:
        figure = f"<p>No per-object figure: {_esc(exc)}</p>"
    return f'<section id="placements-evaluation"><h2>Placements</h2>{note}{table}{targets}{figure}</section>'


def turing_section(
    result: Any,
    *,
    figure_format: str = "png",
    dpi: float = 110,
    command: str = "packseq evaluate DATASET --turing",
) -> str:
    """The ``evaluate --turing`` table and ``plot turing``'s ROC curves and τ profiles, from a
    :class:`packseq.evaluation.turing.TuringEvaluation`."""
    from packseq.plots.turing import TuringDisplay
    from packseq.report.html import _doc_link, _embed, _esc, _table
    from packseq.report.turing import turing_header, turing_rows

    table = _table(turing_header(result), turing_rows(result))
    note = (
        f"<p>{len(result.scenes)} test scenes, {result.folds} folds grouped by participant session, seed "
        f"{result.seed}. For each scene, the person's order and one order of the same objects by the method (fitted "
        "on the other folds' people); a judge (gradient boosting; logistic regression the second) on order-only "
        "features is cross-validated on the same folds. AUC 0.5: the judge cannot tell the method's orders from "
        "people's. p: permutation p-value of AUC &gt; 0.5. τ profile: the mean τ to <em>other</em> sessions' "
        "people on shared objects; a human-like method has the people's (last row), a more typical-than-human one a "
        f"higher one. T: the sampling temperature. {result.seconds:.0f} s. Definitions: "
        f"{_doc_link('docs/evaluation.md')}. Command: <code>{_esc(command)}</code></p>"
    )
    display = TuringDisplay.from_evaluation(result)
    plot = command.replace("evaluate", "plot turing", 1).replace(" --turing", "")
    figure = (
        f"<figure>{_embed(display, figure_format, 'ROC curves of the judge and τ profiles', dpi, 'turing')}"
        "<figcaption>Left: the judge's ROC curve per method (out-of-fold scores; dashed: sampled variants). Right: "
        "each method's τ profile beside the people's. Command: "
        f"<code>{_esc(plot)} -o turing.png</code></figcaption></figure>"
    )
    return f'<section id="turing"><h2>Turing test</h2>{note}{table}{figure}</section>'


def sim_section(shots: Sequence[Shot] | str, *, command: str = "packseq sim run DATASET SCENE") -> str:
    """Rendered episodes (:func:`packseq.sim.runner.shots`): per scene the replayed demonstration beside the
    model's order, each from above and in perspective; or, given a string, why the section has no images."""
    from packseq.report.html import _doc_link, _esc

    head = '<section id="simulation"><h2>Simulated boxes</h2>'
    if isinstance(shots, str):
        return f"{head}<p>No rendered episodes: {_esc(shots)}</p></section>"
    parts = [
        f"<p>Each scene packed in MuJoCo twice: the demonstration replayed (the person's order at their recorded "
        f"release poses) and the model's order at the placement policy's poses; the box at the end of each episode. "
        f"Measures and parameters: {_doc_link('docs/simulation.md')}. Command per episode: "
        f"<code>{_esc(command)}</code> (<code>--image box.png</code> writes these views).</p>"
    ]
    for shot in shots:
        r = shot.result
        if r.ok:
            outcome = (
                f"{'success' if r.success else 'not a success'}: {sum(o.inside for o in r.objects)}/{len(r.objects)} "
                f"inside, {r.crushed} crushed, fill {r.fill_ratio:.2f} box heights"
            )
        else:
            outcome = f"failed: {r.error}"
        who = "demonstration replayed" if shot.poses == "recorded" else f"{shot.method}, poses from {shot.poses}"
        images = "".join(
            f'<img src="data:image/png;base64,{base64.b64encode(data).decode("ascii")}" '
            f'alt="{_esc(shot.scene)} {_esc(shot.method)}, {view} view">'
            for view, data in (("perspective", shot.perspective), ("top", shot.top))
            if data
        )
        parts.append(
            f'<figure class="shots">{images}<figcaption>'
            f"{_esc(shot.scene)}, {_esc(who)}: {_esc(outcome)}.</figcaption></figure>"
        )
    return head + "".join(parts) + "</section>"
