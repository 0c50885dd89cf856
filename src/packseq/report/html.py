"""One self-contained HTML page about a dataset (and a model): statistics, every figure, the chain and,
when given, the evaluation table. Nothing is fetched when the page is opened: figures are embedded as
base64 PNG or inline SVG, the style sheet is inline, and there is no script.

It trains nothing and runs no evaluation: the caller (``packseq report``) hands in the model whose chain to
show and the evaluation's JSON. The table's columns are :mod:`packseq.evaluation.table`'s, as in the markdown
report and ``packseq evaluate``.
"""

from __future__ import annotations

import base64
import html
import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from packseq import __version__
from packseq.evaluation.table import METRIC_LABELS, METRICS, format_cell
from packseq.plots._objects import THESIS_OBJECTS, label
from packseq.plots.style import OKABE_ITO

if TYPE_CHECKING:
    from packseq.sim.runner import Shot

__all__ = ["build_report", "dataset_statistics", "object_rows"]

CSS = f"""
body {{ font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #222;
       max-width: 1200px; margin: 2em auto; padding: 0 1.5em; line-height: 1.45; }}
h1 {{ font-size: 1.7em; margin-bottom: 0.2em; }}
h2 {{ font-size: 1.3em; border-bottom: 2px solid {OKABE_ITO["blue"]}; padding-bottom: 0.2em; margin-top: 2em; }}
p.meta {{ color: #555; margin-top: 0; }}
table {{ border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }}
th, td {{ border-bottom: 1px solid #ddd; padding: 0.3em 0.7em; text-align: right; }}
th:first-child, td:first-child {{ text-align: left; }}
thead th {{ background: #f3f6f9; }}
figure {{ margin: 1.2em 0 2em; }}
figure img, figure svg {{ max-width: 100%; height: auto; }}
figcaption {{ color: #444; font-size: 0.92em; margin-top: 0.4em; }}
code {{ background: #f3f3f3; padding: 0 0.25em; border-radius: 3px; }}
nav a {{ margin-right: 1em; }}
details pre {{ max-height: 30em; overflow: auto; background: #f7f7f7; padding: 0.6em; }}
.scroll {{ overflow-x: auto; }}
.chain svg {{ width: 100%; height: auto; }}
td.best {{ font-weight: 600; background: #eef5fb; }}
figure.shots img {{ max-width: 49%; margin-right: 1%; }}
"""


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _doc_link(path: str) -> str:
    """A link to a page of packseq's docs, by its path in the source tree (``docs/figures.md``)."""
    return f'<a href="{_esc(path)}">{_esc(path)}</a>'


def _signed(value: float, digits: int = 3) -> str:
    """``+0.123`` / ``-0.123``, and ``0.000`` (never ``-0.000`` or ``+0.000``) for what rounds to zero."""
    text = f"{value:+.{digits}f}"
    return text[1:] if float(text) == 0 else text


def _table(
    header: Sequence[str],
    rows: Sequence[Sequence[Any]],
    *,
    raw: bool = False,
    best: set[tuple[int, int]] | None = None,
) -> str:
    """A table; ``best`` holds (row, column) cells to mark as the best of their column."""
    marked = best or set()
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "".join(
        "<tr>"
        + "".join(
            ("<td class=best>" if (i, j) in marked else "<td>") + f"{cell if raw else _esc(cell)}</td>"
            for j, cell in enumerate(row)
        )
        + "</tr>"
        for i, row in enumerate(rows)
    )
    return f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def _strip_svg(svg: bytes, prefix: str) -> str:
    """SVG document -> the ``<svg>`` element alone (no XML prolog or doctype), for inline HTML.

    Element ids get ``prefix`` so that several inline SVGs on one page cannot refer to each other's
    clip paths or glyphs.
    """
    text = svg.decode("utf-8")
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    text = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r'href="#([^"]+)"', rf'href="#{prefix}-\1"', text)
    return re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)


def _embed(display: Any, fmt: str, alt: str, dpi: float, prefix: str) -> str:
    if fmt == "svg":
        out = _strip_svg(display.to_bytes("svg"), prefix)
    else:
        data = base64.b64encode(display.to_bytes("png", dpi=dpi)).decode("ascii")
        out = f'<img src="data:image/png;base64,{data}" alt="{_esc(alt)}">'
    display.close()
    return out


def _figure(anchor: str, title: str, body: str, caption: str, command: str) -> str:
    return (
        f'<section id="{anchor}"><h2>{_esc(title)}</h2><figure>{body}<figcaption>{caption} '
        f"Command: <code>{_esc(command)}</code></figcaption></figure></section>"
    )


def dataset_statistics(dataset: Any) -> dict[str, Any]:
    """:func:`packseq.data.stats.dataset_stats` (what ``packseq data stats`` prints) plus what the page adds."""
    from packseq.data.stats import dataset_stats

    scenes = list(dataset)
    stats = dataset_stats(dataset)
    stats.update(
        root=str(getattr(dataset, "root", "")),
        raw_events=sum(len(s.events) for s in scenes),
        with_headset=sum(1 for s in scenes if s.has_headset),
        with_image=sum(1 for s in scenes if s.has_image),
        anomalies=dict(sorted(Counter(a.kind for a in getattr(dataset, "anomalies", ())).items())),
    )
    return stats


def object_rows(dataset: Any, placements: Any) -> list[list[str]]:
    """Per object: placements, scenes with it, mean relative position in the order, mean top-down position."""
    scenes = list(dataset)
    rank: dict[str, list[float]] = {}
    present: Counter[str] = Counter()
    for s in scenes:
        n = len(s.order)
        for i, o in enumerate(s.order):
            rank.setdefault(o, []).append(i / (n - 1) if n > 1 else 0.0)
        present.update(set(s.order))
    rows = []
    for key in placements.objects:
        mx, mz = placements.means_m[key]
        rows.append(
            [
                label(key),
                str(placements.counts[key]),
                f"{100 * present[key] / max(len(scenes), 1):.0f}%",
                f"{np.mean(rank.get(key, [np.nan])):.2f}",
                _signed(mx),
                _signed(mz),
            ]
        )
    return rows


LOWER_IS_BETTER = frozenset({"nll"})
"""Columns whose best value is the smallest."""


def _best_cells(methods: Mapping[str, Any], metrics: Sequence[str]) -> set[tuple[int, int]]:
    """(row, column) of each column's best mean (every method tied at it is marked; column 0 is the name)."""
    cells: set[tuple[int, int]] = set()
    names = list(methods)
    for j, metric in enumerate(metrics, start=1):
        means = {}
        for i, name in enumerate(names):
            value = methods[name].get(metric)
            mean = value.get("mean") if isinstance(value, Mapping) else None
            if isinstance(mean, int | float) and np.isfinite(mean):
                means[i] = round(float(mean), 3)  # as shown: a tie in the table is a tie here
        if not means:
            continue
        target = min(means.values()) if metric in LOWER_IS_BETTER else max(means.values())
        cells |= {(i, j) for i, v in means.items() if v == target}
    return cells


def _evaluation_html(evaluation: Mapping[str, Any], command: str = "packseq evaluate DATASET") -> str:
    methods = evaluation.get("methods", {})
    given = list(dict.fromkeys(m for figures in methods.values() for m in figures))
    metrics: list[str] = [m for m in METRICS if m in given] + [m for m in given if m not in METRICS]

    def cell(v: Any) -> str:
        if not isinstance(v, Mapping):
            return format_cell(None)
        ci = v.get("ci95")
        lo, hi = ci if isinstance(ci, Sequence) and len(ci) == 2 else (None, None)
        return format_cell(v.get("mean"), lo, hi)

    rows = [[name, *(cell(figures.get(m)) for m in metrics)] for name, figures in methods.items()]
    best = _best_cells(methods, metrics)
    table = _table(["method", *(METRIC_LABELS.get(m, m) for m in metrics)], rows, best=best)
    note = (
        f"<p>{_esc(evaluation.get('scenes', '?'))} test scenes, {_esc(evaluation.get('folds', '?'))}-fold "
        "cross-validation grouped by participant session; each cell is the mean over scenes with its 95% "
        "bootstrap interval over participant sessions. Higher is better except NLL; the best mean of each "
        "column is shaded (every method tied at it). Each fold trains its own models, so this table does "
        f"not use the chain shown above. Definitions: {_doc_link('docs/evaluation.md')}. "
        f"Command: <code>{_esc(command)}</code></p>"
    )
    return f'<section id="evaluation"><h2>Evaluation</h2>{note}{table}</section>'


def _num(value: Any, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _stats_table(stats: Mapping[str, Any]) -> str:
    ops, dur, gamma = stats["objects_per_scene"], stats["duration_s"], stats["gamma"]
    rows = [
        ["scenes", stats["scenes"]],
        ["participant sessions", stats["participants"]],
        ["objects packed (cleaned placements: one per object copy)", stats["placements"]],
        ["placement events (re-placements included)", stats["raw_events"]],
        ["extra placement events (an object put down again)", stats["replacements"]],
        ["objects left on the table", stats["left_on_table"]],
        ["distinct objects", stats["objects"]],
        ["objects per scene", f"{_num(ops['mean'], '.1f')} (from {ops['min']} to {ops['max']})"],
        ["scenes with a headset trajectory / a top-down image", f"{stats['with_headset']} / {stats['with_image']}"],
        ["scene duration", f"mean {_num(dur['mean'], '.1f')} s, SD {_num(dur['sd'], '.1f')} s"],
        [
            "gamma fit of durations (MLE, loc 0)",
            f"shape {gamma['shape']:.3f}, scale {gamma['scale']:.2f} s" if gamma else "n/a",
        ],
        ["least-squares slope of duration on objects", f"{_num(stats['seconds_per_object'], '.2f')} s per object"],
        ["scenes skipped as malformed", len(stats["skipped"])],
    ]
    for kind, n in stats["anomalies"].items():
        rows.append([f"anomaly kept: {kind}", n])
    return _table(["", "value"], rows)


def build_report(
    dataset: Any,
    *,
    model: Any = None,
    model_source: str = "the given model",
    evaluation: Mapping[str, Any] | None = None,
    figure_format: str = "png",
    title: str = "packseq report",
    dpi: float = 110,
    scene: str | None = None,
    chain_command: str = "packseq plot chain MODEL -o chain.svg",
    evaluation_command: str = "packseq evaluate DATASET",
    placements: Mapping[str, Any] | None = None,
    placements_command: str = "packseq evaluate DATASET --placements",
    turing: Any = None,
    turing_command: str = "packseq evaluate DATASET --turing",
    sim: Sequence[Shot] | str | None = None,
    sim_command: str = "packseq sim run DATASET SCENE",
    progress: Callable[[str], None] | None = None,
) -> tuple[str, dict[str, Any]]:
    """The HTML page and a compact summary of what went in it.

    ``model`` (a :class:`packseq.model.Model`) supplies the chain and the threshold the sweep marks; without it
    the page has no chain section. ``model_source`` says in the chain's caption where it comes from.
    ``evaluation`` is the JSON of :meth:`packseq.evaluation.Evaluation.to_json`. ``chain_command`` and
    ``evaluation_command`` are the commands the chain's caption and the evaluation's note name;
    ``placements`` (:func:`packseq.placement.evaluation.evaluate_placements`'s result), ``turing`` (a
    :class:`packseq.evaluation.turing.TuringEvaluation`) and ``sim`` (:func:`packseq.sim.runner.shots`, or a
    string saying why there are none) add their sections (:mod:`packseq.report.sections`); the ``*_command``
    arguments are the commands their notes name. ``progress(figure)`` is called before each figure is drawn.
    The summary: ``figures`` (section names), ``dataset`` (:func:`dataset_statistics`), ``chain`` (counts of
    states, transitions, layers, unreachable states and edges back up; ``None`` without orders),
    ``evaluation`` (the numbers given, or ``None``), ``placements`` (each method's headline figures),
    ``turing`` (each method's AUC) and ``sim`` (each episode's outcome, or why there is none); ``None`` for a
    section not asked for. The chain's edges are in the page, not in the summary.
    """
    from packseq.errors import PackseqError
    from packseq.plots.chain import ChainDisplay, dot_available
    from packseq.plots.durations import DurationsDisplay
    from packseq.plots.orientations import OrientationsDisplay
    from packseq.plots.placements import PlacementsDisplay
    from packseq.plots.sweep import DEFAULT_THRESHOLD, SweepDisplay

    stats = dataset_statistics(dataset)
    root = stats["root"] or "DATASET"
    sections: list[str] = []
    figures: list[str] = []
    scenes = [s for s in dataset if s.placements]

    def step(name: str) -> None:
        if progress is not None:
            progress(name)

    durations = None
    if len(scenes) >= 2:
        step("durations")
        durations = DurationsDisplay.from_dataset(dataset)
        figures.append("durations")
        sections.append(
            _figure(
                "durations",
                "Scene durations (thesis Figure 4.9)",
                _embed(durations, figure_format, "histogram of durations; duration against objects", dpi, "durations"),
                "Left: how long each scene took (first to last trajectory sample) with the maximum-likelihood "
                "gamma density, scaled to counts. Right: duration against the number of objects packed with the "
                "least-squares line; its slope is the time each object adds.",
                f"packseq plot durations {root} -o durations.png",
            )
        )

    step("placements")
    all_placements = PlacementsDisplay.from_dataset(dataset)
    present = set(all_placements.objects)
    chosen = [k for k in THESIS_OBJECTS if k in present]
    if len(chosen) < len(THESIS_OBJECTS):
        chosen = sorted(present, key=lambda k: -all_placements.counts[k])[:3]
    names = ",".join(label(k).lower() for k in chosen)
    three = PlacementsDisplay.from_dataset(dataset, objects=chosen)
    figures.append("placements")
    sections.append(
        _figure(
            "placements",
            "Placement positions, seen from above (thesis Figure 4.11)",
            _embed(three, figure_format, "top-down placement positions of three objects", dpi, "placements"),
            "Each dot is where one object was put down, in metres from the box centre; x runs along the box "
            "width (0.346 m), z along its length (0.228 m); the outline is the box's inner walls to scale. The "
            "large dot is the mean and the dashed bars one standard deviation along each axis. Height is ignored.",
            f'packseq plot placements {root} --objects "{names}" -o placements.png',
        )
    )
    object_table = object_rows(dataset, all_placements)
    step("placements-all")
    figures.append("placements-all")
    sections.append(
        _figure(
            "placements-all",
            "Placement positions of every object",
            _embed(all_placements, figure_format, "top-down positions of every object", dpi, "placements-all"),
            "The same view for every object, at one scale.",
            f"packseq plot placements {root} -o placements-all.png",
        )
    )
    step("orientations")
    orientations = OrientationsDisplay.from_dataset(dataset, objects=chosen)
    figures.append("orientations")
    sections.append(
        _figure(
            "orientations",
            "Placement orientations (thesis Figure 4.12)",
            _embed(orientations, figure_format, "dials of placement rotations", dpi, "orientations"),
            "One segment per placement: the rotation about X, Y (up) and Z as Unity's Euler angles (intrinsic "
            "Y-X-Z, left-handed, degrees, clockwise positive seen from the axis's positive end), relative to the "
            "object's pose on the table at the start of its scene; X lies in [−90°, +90°], drawn on a half "
            "circle. The black line is the circular mean, its length the concentration. Tight fans are "
            "preferred orientations.",
            f'packseq plot orientations {root} --objects "{names}" -o orientations.png',
        )
    )

    orders = [o for o in dataset.orders() if o]
    if orders:
        step("sweep")
        marked = DEFAULT_THRESHOLD if model is None else _threshold(model)
        sweep = SweepDisplay.from_sequences(orders, chosen=marked)
        figures.append("sweep")
        sections.append(
            _figure(
                "sweep",
                "The support threshold (thesis Figure 4.13)",
                _embed(sweep, figure_format, "transitions, objects and cycles against the threshold", dpi, "sweep"),
                "How many transitions the chain keeps, how many objects it still reaches from the start, and how "
                "many transitions lie on cycles, as the minimum support threshold grows; the vertical line is the "
                "chain's threshold.",
                f"packseq plot sweep {root} -o sweep.png",
            )
        )

    chain_summary: dict[str, Any] | None = None
    chain_display = ChainDisplay.from_model(model) if model is not None else None
    if chain_display is not None:
        step("chain")
        chain_summary = chain_display.summary()
        if dot_available():
            try:
                body = _fit_width(_strip_svg(chain_display.render("svg"), "chain"))
            except PackseqError as exc:
                body = f"<p>Graphviz failed: {_esc(exc)}</p>"
        else:
            body = (
                "<p>Graphviz's <code>dot</code> is not installed (apt-get install graphviz), so the chain is given "
                "as Graphviz source only.</p>"
            )
        body += f"<details><summary>Graphviz source</summary><pre>{_esc(chain_display.dot_source)}</pre></details>"
        figures.append("chain")
        sections.append(
            _figure(
                "chain",
                "The Markov chain (thesis Figure 4.14)",
                f'<div class="scroll chain">{body}</div>',
                f"From {_esc(model_source)}: {chain_summary['states']} states; "
                + (
                    f"{_esc(chain_summary['pruning'])}. "
                    if chain_summary.get("pruning")
                    else f"all {chain_summary['transitions']} transitions. "
                )
                + "Scaled to the page width. Rows are hops from the start (breadth-first); numbers are transition "
                "probabilities; ↻ is the probability of the same object again; dashed edges go back to the same or "
                "an earlier row.",
                chain_command,
            )
        )

    if scene is not None:  # one demonstration end to end (packseq.view.page)
        from packseq.view.page import scene_section

        step("scene")
        figures.append("scene")
        sections.append(scene_section(dataset[scene]))

    if evaluation is not None:
        sections.append(_evaluation_html(evaluation, evaluation_command))
    extra: list[tuple[str, str]] = []
    if placements is not None:
        from packseq.report.sections import placements_section

        step("placement-errors")
        extra.append(("placements-evaluation", "placement evaluation"))
        sections.append(
            placements_section(placements, figure_format=figure_format, dpi=dpi, command=placements_command)
        )
    if turing is not None:
        from packseq.report.sections import turing_section

        step("turing")
        extra.append(("turing", "turing"))
        sections.append(turing_section(turing, figure_format=figure_format, dpi=dpi, command=turing_command))
    if sim is not None:
        from packseq.report.sections import sim_section

        extra.append(("simulation", "simulation"))
        sections.append(sim_section(sim, command=sim_command))

    stats_html = (
        '<section id="statistics"><h2>Dataset statistics</h2>'
        + _stats_table(stats)
        + "<h3>Objects</h3><p>Placements, the share of scenes that packed the object, its mean position in the "
        "packing order (0 = first, 1 = last) and its mean top-down position (m from the box centre).</p>"
        + _table(["object", "placements", "scenes", "mean order position", "mean x (m)", "mean z (m)"], object_table)
        + "</section>"
    )
    nav = " ".join(
        f'<a href="#{a}">{_esc(t)}</a>'
        for a, t in [("statistics", "statistics"), *((f, f) for f in figures)]
        + ([("evaluation", "evaluation")] if evaluation is not None else [])
        + extra
    )
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    page = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{_esc(title)}</title><style>{CSS}</style></head><body>"
        f'<h1>{_esc(title)}</h1><p class="meta">{_esc(stats["root"])} · {stats["scenes"]} scenes · '
        f"packseq {__version__} · {when}</p><nav>{nav}</nav>"
        + stats_html
        + "".join(sections)
        + f'<p class="meta">Conventions of every figure: {_doc_link("docs/figures.md")}.</p></body></html>\n'
    )
    summary = {
        "figures": figures,
        "dataset": stats,
        "chain": None
        if chain_summary is None
        else {
            "states": chain_summary["states"],
            "transitions": chain_summary["transitions"],
            "layers": len(chain_summary["layers"]),
            "unreachable": len(chain_summary["unreachable"]),
            "back_edges": len(chain_summary["back_edges"]),
        },
        "evaluation": dict(evaluation) if evaluation is not None else None,
        "placements": _placements_summary(placements),
        "turing": None if turing is None else {m: _auc(turing.figures[m]) for m in turing.methods},
        "sim": None if sim is None else (sim if isinstance(sim, str) else [shot.summary() for shot in sim]),
    }
    return page, summary


def _placements_summary(result: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """Each placement method's median error (cm), face accuracy and feasible share: the headline figures."""
    if result is None:
        return None
    keys = ("error_cm_median", "face", "feasible")
    return {name: {k: (m.get(k) or {}).get("value") for k in keys} for name, m in (result.get("methods") or {}).items()}


def _auc(figures: Mapping[str, Any]) -> float | None:
    value = figures.get("auc", figures.get("auc_logistic"))
    mean = getattr(value, "mean", None)
    return None if mean is None or not np.isfinite(mean) else round(float(mean), 4)


def _fit_width(svg: str) -> str:
    """Graphviz's ``<svg width="..pt" height="..pt" viewBox=...>`` scaled to the page: the viewBox keeps the
    aspect and the whole drawing (title included) in view at any width."""
    return re.sub(r'<svg width="[^"]*" height="[^"]*"', '<svg width="100%"', svg, count=1)


def _threshold(model: Any) -> float | None:
    value = getattr(getattr(model, "chain", None), "min_support", None)
    if value is None:
        value = (getattr(model, "options", None) or {}).get("min_support")
    return float(value) if value is not None else None
