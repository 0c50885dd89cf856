"""CLI commands: ``packseq plot ...`` (one figure each) and ``packseq report`` (one self-contained HTML page).

packseq plot durations ../shared/boxed/Dataset -o durations.png
packseq plot placements ../shared/boxed/Dataset --objects "strawberry,pudding box,bleach cleanser" -o pos.svg
packseq plot orientations ../shared/boxed/Dataset --objects strawberry -o rot.png
packseq plot sweep ../shared/boxed/Dataset -o sweep.png
packseq plot chain -o chain.svg                      # the default model; or MODEL.json, or a BoxED folder
packseq plot levels model.json bleach -o levels.png   # one object's level table (thesis Figure 4.15)
packseq plot study study.db -o study.png
packseq report ../shared/boxed/Dataset -o report.html --evaluate

The image format follows the output's extension (.png or .svg; .dot too for the chain).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import typer

from packseq.cli import _validate as v
from packseq.cli._output import progress
from packseq.errors import InputError
from packseq.markov.mining import DEFAULT_MIN_SUPPORT

CHAIN_TOP_K = 3
"""``plot chain --top-k`` default (packseq.plots.chain.DEFAULT_TOP_K; matplotlib-free here for a fast --help)."""
LEVELS_PER_ROW = 6
"""``plot levels --per-level`` default (packseq.plots.levels.DEFAULT_PER_LEVEL)."""
CHAIN_MIN_PROBABILITY = 0.05
"""``plot chain --min-probability`` default (packseq.plots.chain.DEFAULT_MIN_PROBABILITY)."""

__all__ = [
    "chain_command",
    "durations_command",
    "levels_command",
    "orientations_command",
    "placements_command",
    "register",
    "report_command",
    "study_command",
    "sweep_command",
]

plot_app = typer.Typer(name="plot", help="Figures of the dataset, the model and the study.", no_args_is_help=True)

OUTPUT = typer.Option(
    ..., "-o", "--output", help="File to write; .png or .svg (the extension decides).", callback=v.output_file()
)
JSON = typer.Option(False, "--json", help="Print what was plotted as JSON.")
MAX_FOLDS = 1000
DPI = typer.Option(150, "--dpi", min=20, max=600, help="Resolution of PNG output.")
SKIP = typer.Option(False, "--skip-invalid", help="Skip malformed scenes instead of failing.")
OBJECTS = typer.Option(
    None, "--objects", help="Comma-separated object names (default: every object, as small multiples)."
)
DATASET = typer.Argument(..., help="A BoxED folder (one sub-folder per scene).", callback=v.input_folder())


def _open(root: Path, skip_invalid: bool) -> Any:
    from packseq.cli._output import err_console
    from packseq.data import Dataset

    with err_console.status(f"reading {root} ..."):
        return Dataset.open(root, skip_invalid=skip_invalid)


def _finish(
    display: Any,
    output: Path,
    dpi: int,
    figure: str,
    as_json: bool,
    rows: list[tuple[str, str]],
    saved: Path | None = None,
) -> None:
    """Save (unless ``saved`` says where it already was), then print JSON (summary + path) or a short table."""
    from packseq.cli._output import console, print_json

    path = saved or (display.save(output, dpi=dpi) if dpi else display.save(output))
    if as_json:
        print_json({"figure": figure, "output": str(path), **display.summary()})
        return
    from packseq.cli._output import Table

    table = Table(title=f"{figure}: wrote {path}", show_header=False)
    table.add_column("what")
    table.add_column("value", justify="right")
    for what, value in rows:
        table.add_row(what, value)
    console.print(table)


def _check_output(output: Path, allowed: tuple[str, ...] | None = None) -> str:
    """Fail before any work when the output's extension or folder is wrong; the format's name."""
    from packseq._extras import require

    require("plots", "matplotlib", feature="packseq plot")
    from packseq.plots import style

    fmt = style.image_format(output, allowed or style.FORMATS)
    style.check_output(output)
    return fmt


# --- dataset figures ---------------------------------------------------------------------------------


@plot_app.command("durations")
def durations_command(
    dataset: Path = DATASET, output: Path = OUTPUT, dpi: int = DPI, skip_invalid: bool = SKIP, as_json: bool = JSON
) -> None:
    """Scene durations with a fitted gamma density, and duration against objects packed (thesis Figure 4.9)."""
    from packseq.plots.durations import DurationsDisplay

    _check_output(output)
    ds = _open(dataset, skip_invalid)
    total = sum(len(s.placements) for s in ds)
    with progress("reading trajectories", total, not as_json) as bar:
        display = DurationsDisplay.from_dataset(ds, skip_invalid=skip_invalid, progress=bar)
    _finish(
        display,
        output,
        dpi,
        "durations",
        as_json,
        [
            ("scenes", str(len(display.durations_s))),
            ("mean duration", f"{display.mean_s:.1f} s (SD {display.std_s:.1f} s)"),
            ("gamma fit (loc 0)", f"shape {display.gamma_shape:.3f}, scale {display.gamma_scale:.2f} s"),
            ("least-squares slope", f"{display.slope:.2f} s per object"),
        ],
    )


@plot_app.command("placements")
def placements_command(
    dataset: Path = DATASET,
    output: Path = OUTPUT,
    objects: str | None = OBJECTS,
    dpi: int = DPI,
    skip_invalid: bool = SKIP,
    as_json: bool = JSON,
) -> None:
    """Top-down placement positions in the box drawn to scale, mean ± 1 SD per axis (thesis Figure 4.11)."""
    from packseq.plots._objects import label
    from packseq.plots.placements import PlacementsDisplay

    _check_output(output)
    display = PlacementsDisplay.from_dataset(_open(dataset, skip_invalid), objects=objects)
    rows = [
        (
            f"{label(k)} (n={display.counts[k]})",
            "mean x {:+.3f} z {:+.3f} m, SD {:.3f} / {:.3f} m".format(*display.means_m[k], *display.stds_m[k]),
        )
        for k in display.objects
    ]
    _finish(display, output, dpi, "placements", as_json, rows)


@plot_app.command("orientations")
def orientations_command(
    dataset: Path = DATASET,
    output: Path = OUTPUT,
    objects: str | None = OBJECTS,
    reference: str = typer.Option(
        "initial", "--reference", help="initial: relative to the object's start pose on the table; world: as recorded."
    ),
    dpi: int = DPI,
    skip_invalid: bool = SKIP,
    as_json: bool = JSON,
) -> None:
    """Placement rotation about X, Y (up) and Z, one segment per placement (thesis Figure 4.12)."""
    from packseq.plots._objects import label
    from packseq.plots.orientations import OrientationsDisplay

    _check_output(output)
    ds = _open(dataset, skip_invalid)
    with progress("orientations: computing angles", 3, not as_json) as bar:
        display = OrientationsDisplay.from_dataset(ds, objects=objects, reference=reference)
        if bar is not None:
            bar(1, f"orientations: drawing {len(display.objects)} objects")
        display.plot()
        if bar is not None:
            bar(1, f"orientations: writing {output.name}")
        saved = display.save(output, dpi=dpi)
        if bar is not None:
            bar(1)
    rows = [
        (
            f"{label(k)} (n={display.counts[k]})",
            "concentration X {:.2f}  Y {:.2f}  Z {:.2f}".format(*display.resultant_length[k]),
        )
        for k in display.objects
    ]
    _finish(display, output, dpi, "orientations", as_json, rows, saved)


# --- model figures -----------------------------------------------------------------------------------


@plot_app.command("sweep")
def sweep_command(
    source: Path = typer.Argument(
        ...,
        help="A BoxED folder, a .jsonl/.csv/.parquet sequence file, or the JSON of `packseq train --sweep`.",
        callback=v.input_folder(file_ok=True),
    ),
    output: Path = OUTPUT,
    thresholds: str = typer.Option("0.005:0.1:0.005", "--range", metavar="START:STOP:STEP", help="Thresholds."),
    chosen: float = typer.Option(DEFAULT_MIN_SUPPORT, "--chosen", help="The threshold to mark.", callback=v.fraction()),
    no_self_loops: bool = typer.Option(False, "--no-self-loops", help="Drop A→A transitions, as train does."),
    dpi: int = DPI,
    as_json: bool = JSON,
) -> None:
    """Transitions kept, objects covered and cycles against the support threshold (thesis Figure 4.13)."""
    from packseq.plots.sweep import SweepDisplay

    _check_output(output)
    if source.suffix.lower() == ".json":
        display = SweepDisplay.from_rows(_sweep_rows(source), chosen=chosen)
    else:
        display = SweepDisplay.from_source(source, thresholds, chosen=chosen, self_loops=not no_self_loops)
    row = display.chosen_row or {}
    rows = [
        ("thresholds", f"{len(display.thresholds)} from {display.thresholds[0]:g} to {display.thresholds[-1]:g}"),
        (f"at {chosen:g}: transitions", str(row.get("transitions", "-"))),
        (f"at {chosen:g}: unreachable objects", str(row.get("unreachable", "-"))),
        (f"at {chosen:g}: transitions on a cycle", str(row.get("cyclic_transitions", "-"))),
    ]
    _finish(display, output, dpi, "sweep", as_json, rows)


@plot_app.command("turing")
def turing_command(
    source: Path = typer.Argument(
        ...,
        help="The JSON of `packseq evaluate --turing --json`, or a BoxED folder (the test is run first).",
        callback=v.input_folder(file_ok=True),
    ),
    output: Path = OUTPUT,
    methods: str | None = typer.Option(None, "--methods", help="With a BoxED folder: methods to judge."),
    folds: int = typer.Option(
        5, "--folds", help="With a BoxED folder: grouped folds.", callback=v.integer(2, MAX_FOLDS)
    ),
    dpi: int = DPI,
    as_json: bool = JSON,
) -> None:
    """ROC curves of the Turing judge per method, and the τ profiles beside people's (docs/evaluation.md)."""
    from packseq.plots.turing import TuringDisplay

    _check_output(output)
    if source.is_dir():
        from packseq.evaluation import api
        from packseq.evaluation.splits import grouped_folds
        from packseq.evaluation.turing import evaluate_turing, resolve_turing_methods

        names = resolve_turing_methods(methods)
        result = evaluate_turing(grouped_folds(api.load_scenes(source), folds), names)
        display = TuringDisplay.from_evaluation(result)
    else:
        display = TuringDisplay.from_file(source)
    best = min(display.auc, key=display.auc.__getitem__)
    rows = [("methods", str(len(display.auc))), ("lowest AUC", f"{best} ({display.auc[best]:.3f})")]
    _finish(display, output, dpi, "turing", as_json, rows)


def _sweep_rows(path: Path) -> list[dict[str, Any]]:
    import orjson

    try:
        doc = orjson.loads(path.read_bytes())
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except orjson.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    rows = doc.get("sweep") if isinstance(doc, dict) else doc
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise InputError(f"{path}: expected the JSON of `packseq train --sweep` (an object with a 'sweep' list)")
    return rows


def _load_chain_display(model: str | None, min_support: float, min_probability: float, top_k: int = 0) -> Any:
    from packseq.plots.chain import ChainDisplay

    if model is not None and model != "-":
        path = Path(model)
        if path.is_dir() or path.suffix.lower() in (".jsonl", ".csv", ".parquet"):
            from packseq.markov.chain import MarkovChain
            from packseq.sequences import read_sequences

            data = read_sequences(path)
            chain = MarkovChain.fit(data.sequences, min_support=min_support)
            title = f"Markov chain trained on {data.name} ({len(data)} sequences, support threshold {min_support:g})"
            return ChainDisplay.from_chain(chain, title=title, min_probability=min_probability, top_k=top_k)
    from packseq import modelfile

    if model == "-":
        loaded = modelfile.loads_model(sys.stdin.buffer.read(), origin="stdin")
    else:
        loaded = modelfile.load_model(model)
    return ChainDisplay.from_model(loaded, min_probability=min_probability, top_k=top_k)


@plot_app.command("chain")
def chain_command(
    model: str | None = typer.Argument(
        None,
        help="Model file (default: the model shipped with packseq; '-' reads one from stdin), "
        "or a BoxED folder / sequence file to train a chain from.",
        callback=v.input_file(folder_ok=True, stdin_ok=True),
    ),
    output: Path = typer.Option(
        ..., "-o", "--output", help="File to write: .svg, .png (Graphviz dot) or .dot.", callback=v.output_file()
    ),
    min_support: float = typer.Option(
        DEFAULT_MIN_SUPPORT, "--min-support", help="Threshold when MODEL is training data.", callback=v.fraction()
    ),
    min_probability: float = typer.Option(
        CHAIN_MIN_PROBABILITY,
        "--min-probability",
        help="Leave out edges at or below this probability (drawing only; 0 keeps all).",
        callback=v.number(0.0, 1.0, high_open=True),
    ),
    top_k: int = typer.Option(
        CHAIN_TOP_K,
        "--top-k",
        help="Draw only each state's K most likely transitions (0: all; drawing only).",
        callback=v.integer(0, 10_000),
    ),
    as_json: bool = JSON,
) -> None:
    """The Markov chain top-down in layers of hops from <start>, with edge probabilities (thesis Figure 4.14)."""
    from packseq.cli._output import console, print_json
    from packseq.plots import chain as chain_plot

    fmt = _check_output(output, chain_plot.FORMATS)
    if fmt != "dot" and not chain_plot.dot_available():
        raise InputError(f"{output}: {chain_plot.INSTALL_HINT}")
    display = _load_chain_display(model, min_support, min_probability, top_k)
    path = display.save(output)
    summary = display.summary()
    if as_json:
        print_json({"figure": "chain", "output": str(path), **summary})
        return
    console.print(
        f"chain: wrote {path} ({summary['states']} states, {summary['transitions']} transitions, "
        f"{len(summary['layers'])} layers, {len(summary['unreachable'])} unreachable, "
        f"{len(summary['back_edges'])} edges back up)"
    )
    if display.pruning:
        console.print(display.pruning, highlight=False, markup=False)


@plot_app.command("levels")
def levels_command(
    model: str = typer.Argument(
        ..., help="Model file ('-' reads one from stdin).", callback=v.input_file(stdin_ok=True)
    ),
    obj: str = typer.Argument(..., metavar="OBJECT", help="The object whose level table to draw, e.g. bleach."),
    output: Path = OUTPUT,
    per_level: int = typer.Option(
        LEVELS_PER_ROW,
        "--per-level",
        help="States drawn per level, most likely first (0: all).",
        callback=v.integer(0, 10_000),
    ),
    dpi: int = DPI,
    as_json: bool = JSON,
) -> None:
    """One object's level table as a small layered graph: states by the steps needed (thesis Figure 4.15)."""
    from packseq import modelfile
    from packseq.plots.chain import _label
    from packseq.plots.levels import LevelsDisplay

    _check_output(output)
    if model == "-":
        loaded = modelfile.loads_model(sys.stdin.buffer.read(), origin="stdin")
    else:
        loaded = modelfile.load_model(model)
    display = LevelsDisplay.from_model(loaded, obj, per_level=per_level or None)
    rows = [
        (f"level {k}", ", ".join(f"{_label(s)} {p:.3f}" for s, p in level) + (f" (+{hidden} more)" if hidden else ""))
        for k, (level, hidden) in enumerate(zip(display.levels, display.hidden, strict=True), start=1)
    ]
    _finish(display, output, dpi, "levels", as_json, rows)


# --- study -------------------------------------------------------------------------------------------


@plot_app.command("study")
def study_command(
    db: Path = typer.Argument(..., help="A study database made by `packseq study create`.", callback=v.input_file()),
    output: Path = OUTPUT,
    dpi: int = DPI,
    as_json: bool = JSON,
) -> None:
    """Share of answers judged human- and computer-generated per condition, with n (thesis Figures 4.16–4.19)."""
    from packseq.plots.study import StudyDisplay
    from packseq.study import StudyStore, build_report

    _check_output(output)
    display = StudyDisplay.from_report(build_report(StudyStore(db)))
    rows = [
        (c, f"{display.human_pct[i]:.0f}% human of {display.n[i]}" if display.n[i] else "no answers")
        for i, c in enumerate(display.conditions)
    ]
    _finish(display, output, dpi, "study", as_json, rows)


# --- report ------------------------------------------------------------------------------------------


def report_command(
    dataset: Path = DATASET,
    output: Path = typer.Option(..., "-o", "--output", help="HTML file to write.", callback=v.output_file()),
    model: str | None = typer.Option(
        None,
        "--model",
        "-m",
        help="Model file whose chain to show (default: a chain trained on DATASET).",
        callback=v.input_file(),
    ),
    min_support: float = typer.Option(
        DEFAULT_MIN_SUPPORT, "--min-support", help="Threshold of the chain trained on DATASET.", callback=v.fraction()
    ),
    evaluate: bool = typer.Option(False, "--evaluate", help="Also cross-validate the methods (slower)."),
    folds: int = typer.Option(
        5, "--folds", help="Participant-grouped folds for --evaluate.", callback=v.integer(2, MAX_FOLDS)
    ),
    methods: str | None = typer.Option(
        None, "--methods", help="Comma-separated methods for --evaluate and --turing (METHOD-sample: --turing)."
    ),
    placements: bool = typer.Option(
        False, "--placements/--no-placements", help="Add the placement CV table and figure (minutes on BoxED)."
    ),
    turing: bool = typer.Option(
        False, "--turing/--no-turing", help="Add the Turing test table and figure (extra turing; about 2 min)."
    ),
    sim: int = typer.Option(
        0,
        "--sim",
        help="Add N scenes packed in MuJoCo, replayed and in the model's order, rendered (extra sim).",
        callback=v.integer(0, 50),
    ),
    figures: str = typer.Option("png", "--figures", help="How figures are embedded: png (base64) or svg (inline)."),
    dpi: int = typer.Option(110, "--dpi", min=20, max=600, help="Resolution of the embedded PNG figures."),
    scene: str | None = typer.Option(None, "--scene", help="Also show this scene end to end, e.g. p10_s2."),
    skip_invalid: bool = SKIP,
    as_json: bool = JSON,
) -> None:
    """One self-contained HTML page: statistics, every figure, the chain; optionally the evaluation, placements,
    the Turing test and rendered simulator episodes."""
    from packseq.cli._output import console, print_json
    from packseq.plots import style
    from packseq.report.html import build_report

    if output.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"{output}: the report is HTML; expected a .html output")
    style.check_output(output)
    if figures not in ("png", "svg"):
        raise InputError(f"--figures {figures!r}: expected png or svg")
    from packseq.cli import report_sections as extras

    extras.check_extras(turing=turing, sim=sim)
    ds = _open(dataset, skip_invalid)
    if scene is not None:
        from packseq.cli.view import _find_scene

        scene = _find_scene(ds, scene).name
    total = sum(len(s.placements) for s in ds)
    with progress("reading trajectories", total, not as_json) as bar:
        ds = ds.load_trajectories(skip_invalid=skip_invalid, progress=bar)
    chain_model, model_source = _report_model(ds, model, min_support)
    evaluation = None
    if evaluate:
        evaluation = _evaluate(dataset, folds, methods, skip_invalid, not as_json)
    turing_result = extras.turing_result(dataset, folds, methods, skip_invalid, not as_json) if turing else None
    placement_result = extras.placements_result(dataset, folds, skip_invalid, not as_json) if placements else None
    shots, sim_command = extras.sim_shots(ds, sim, model, scene, not as_json) if sim else (None, "")
    import shlex

    quoted = shlex.quote(str(dataset))
    chain_source = shlex.quote(model) if model is not None else f"{quoted} --min-support {min_support:g}"
    evaluation_command = f"packseq evaluate {quoted} --folds {folds}" + (
        f" --methods {shlex.quote(methods)}" if methods else ""
    )
    steps = 5 + (chain_model is not None) + (scene is not None) + placements + turing
    with progress("drawing the figures", steps, not as_json) as bar:
        html, summary = build_report(
            ds,
            model=chain_model,
            model_source=model_source,
            evaluation=evaluation,
            figure_format=figures,
            dpi=dpi,
            title=f"packseq report: {dataset.name}",
            scene=scene,
            chain_command=f"packseq plot chain {chain_source} -o chain.svg",
            evaluation_command=evaluation_command,
            placements=placement_result,
            placements_command=f"packseq evaluate {quoted} --placements --folds {folds}",
            turing=turing_result,
            turing_command=f"packseq evaluate {quoted} --turing --folds {folds}"
            + (f" --methods {shlex.quote(methods)}" if methods else ""),
            sim=shots,
            sim_command=sim_command,
            progress=None if bar is None else (lambda name: bar(1, f"drawing the figures: {name}")),
        )
    data = html.encode("utf-8")
    style.write_bytes(output, data)
    if as_json:
        print_json({"output": str(output), "bytes": len(data), **summary})
        return
    console.print(f"report: wrote {output} ({len(data) / 1e6:.1f} MB, {len(summary['figures'])} figures)")


def _report_model(ds: Any, model: str | None, min_support: float) -> tuple[Any, str]:
    """The model whose chain the report shows: ``--model``'s, else a chain trained on the dataset's orders."""
    if model is not None:
        from packseq import modelfile

        return modelfile.load_model(model), "the given model"
    orders = [o for o in ds.orders() if o]
    if not orders:
        return None, ""
    from packseq.training import train_model

    trained = train_model(orders, min_support=min_support, families=(), source=str(getattr(ds, "root", "dataset")))
    return trained, f"this dataset, trained at support threshold {min_support:g}"


def _evaluate(dataset: Path, folds: int, methods: str | None, skip_invalid: bool, show: bool) -> dict[str, Any]:
    from packseq import evaluation
    from packseq.evaluation import api

    names = evaluation.resolve_methods(methods)
    splits = evaluation.grouped_folds(api.load_scenes(dataset, skip_invalid=skip_invalid), folds, seed=0)

    with progress("evaluating", len(splits) * len(names), show) as bar:
        relabel = None if bar is None else (lambda d, n: bar(n, d))
        result = evaluation.evaluate(splits, names, seed=0, progress=relabel)
    return result.to_json()


def register(app: typer.Typer) -> None:
    """Add ``plot`` (a group) and ``report`` to the root app."""
    from packseq.cli import plot_placement

    plot_placement.register(plot_app)
    app.add_typer(plot_app, name="plot")
    app.command("report")(report_command)
