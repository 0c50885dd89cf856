"""CLI command ``packseq evaluate``: how human-like are the planned orders, on people the model never saw.

packseq evaluate Dataset --folds 5 --report evaluation.md
packseq evaluate Dataset --methods beam-3,position --json
packseq evaluate --train Dataset --test OtherDataset
packseq evaluate Dataset --unseen
packseq evaluate Dataset --model model.json     # one fixed model scores every scene (no training)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import typer

from packseq.cli import _validate as v
from packseq.cli._output import progress as progress_bar
from packseq.errors import InputError
from packseq.markov.mining import DEFAULT_MIN_SUPPORT

__all__ = ["evaluate_command", "register"]


def _write_report(path: Path, text: str) -> None:
    try:
        v.write_bytes(path, text.encode("utf-8"))
    except OSError as exc:
        raise InputError(f"--report {path}: cannot write the markdown report ({exc.strerror or exc})") from None


def _rich_table(title: str, header: list[str], rows: list[list[str]]) -> object:
    """Method names are never cut (``precede…``): their column does not wrap, the figures wrap instead."""
    from packseq.cli._output import Table

    table = Table(title=title)
    for i, column in enumerate(header):
        if i == 0:
            table.add_column(column, justify="left", no_wrap=True)
        else:
            table.add_column(column, justify="right")
    for row in rows:
        table.add_row(*row)
    return table


def evaluate_command(
    dataset: Path | None = typer.Argument(
        None, help="BoxED root to cross-validate on (omit with --train/--test).", callback=v.input_folder()
    ),
    folds: int = typer.Option(5, "--folds", "-k", help="Participant-grouped folds.", callback=v.integer(2, 1000)),
    methods: str | None = typer.Option(
        None,
        "--methods",
        "-M",
        help="Comma-separated methods (default: all baselines and all registered families; "
        "with --model, the chain decoders and the model's families).",
    ),
    model: Path | None = typer.Option(
        None,
        "--model",
        "-m",
        help="Score this saved model file on every scene of DATASET instead of training per fold "
        "(optimistic if the model was trained on these people).",
        callback=v.input_file(),
    ),
    seed: int = typer.Option(
        0, "--seed", help="Seed for folds, random draws and bootstrap.", callback=v.integer(0, 2**32 - 1)
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    report: Path | None = typer.Option(
        None, "--report", help="Also write a markdown report to this file.", callback=v.output_file()
    ),
    train: Path | None = typer.Option(None, "--train", help="Train on this dataset (with --test) instead of CV."),
    test: Path | None = typer.Option(None, "--test", help="Test on this dataset (with --train)."),
    unseen: bool = typer.Option(False, "--unseen", help="Leave-one-object-out: place objects never seen in training."),
    min_support: float | None = typer.Option(
        None, "--min-support", help=f"Chain pruning threshold (default {DEFAULT_MIN_SUPPORT}).", callback=v.fraction()
    ),
    skip_invalid: bool = typer.Option(False, "--skip-invalid", help="Skip malformed scenes instead of failing."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar on stderr."),
    placements: bool = typer.Option(
        False, "--placements", help="Score placement methods (where each object goes) instead of orders."
    ),
    turing: bool = typer.Option(
        False,
        "--turing",
        help="Turing test: can a classifier tell each method's orders from people's? (METHOD-sample = sampled; "
        "docs/evaluation.md)",
    ),
    temperature: float | None = typer.Option(
        None,
        "--temperature",
        help="--turing: every sampled method's temperature (default: calibrated on each fold's training people).",
    ),
) -> None:
    """Score each method's orders against the person's own order, with 95% bootstrap intervals."""
    from packseq import evaluation
    from packseq.cli._output import console, print_json
    from packseq.evaluation import api
    from packseq.evaluation.splits import grouped_folds
    from packseq.report import evaluation as md

    if (train is None) != (test is None):
        raise InputError("--train and --test go together: give both, or neither and a DATASET")
    if train is not None and dataset is not None:
        raise InputError(f"give either DATASET ({dataset}) or --train/--test, not both")
    if train is None and dataset is None:
        raise InputError("missing DATASET (a BoxED root), or --train A --test B")
    if unseen and train is not None:
        raise InputError(
            "--unseen runs inside cross-validation of one DATASET; it does not combine with --train/--test"
        )
    if model is not None:
        if train is not None:
            raise InputError("--model scores a fixed model on DATASET; it does not combine with --train/--test")
        for option, given in (("--unseen", unseen), ("--placements", placements), ("--turing", turing)):
            if given:
                raise InputError(f"{option} trains per fold; it does not combine with --model (a fixed model)")
        if min_support is not None:
            raise InputError("--min-support prunes a chain trained per fold; with --model the model's chain is used")
        if temperature is not None:
            raise InputError("--temperature applies to --turing only")
        _evaluate_model(model, dataset, methods, seed, as_json, report, skip_invalid, progress)
        return
    if placements:
        from packseq.cli.placements_view import evaluate_placements_command

        if dataset is None:
            raise InputError("--placements cross-validates one DATASET; --train/--test are not supported with it")
        for flag, value in (
            ("--methods", methods),
            ("--unseen", unseen or None),
            ("--min-support", min_support),
            ("--temperature", temperature),
        ):
            if value is not None:
                raise InputError(f"{flag} does not apply to --placements (it scores every placement method)")
        evaluate_placements_command(dataset, folds, seed, as_json, report, skip_invalid, progress)
        return
    chain_options = {} if min_support is None else {"min_support": min_support}
    if temperature is not None and not turing:
        raise InputError("--temperature applies to --turing only")
    if turing:
        from packseq.cli.evaluate_turing import run_turing

        if unseen or train is not None:
            raise InputError(
                "--turing cross-validates one DATASET; it does not combine with --unseen or --train/--test"
            )
        assert dataset is not None
        run_turing(dataset, folds, methods, seed, temperature, chain_options, as_json, report, skip_invalid, progress)
        return
    names = evaluation.resolve_methods(methods)

    if train is not None and test is not None:
        fold = evaluation.train_test_fold(
            api.load_scenes(train, skip_invalid=skip_invalid), api.load_scenes(test, skip_invalid=skip_invalid)
        )
        splits = [fold]
        label, design = str(test), f"trained on `{train}`"
    else:
        assert dataset is not None
        splits = grouped_folds(api.load_scenes(dataset, skip_invalid=skip_invalid), folds, seed=seed)
        label, design = str(dataset), ""

    if unseen:
        n_objects = len({o for f in splits for s in f.test for o in s.order})
        with progress_bar("evaluating", (n_objects + 1) * len(splits) * len(names), progress) as bar:
            found = evaluation.evaluate_unseen(
                splits, names, seed=seed, chain_options=chain_options, progress=_relabel(bar)
            )
        if report is not None:
            _write_report(report, md.unseen_markdown(found, dataset=label))
        if as_json:
            print_json(found.to_json())
            return
        console.print(
            _rich_table(
                f"Objects never seen in training: {len(found.objects)} objects, {found.folds} grouped folds",
                ["method", *md.UNSEEN_COLUMNS.values()],
                md.unseen_rows(found),
            )
        )
        console.print(f"{found.seconds:.1f} s; per-object tables with --report FILE.md or --json")
        return

    with progress_bar("evaluating", len(splits) * len(names), progress) as bar:
        result = evaluation.evaluate(splits, names, seed=seed, chain_options=chain_options, progress=_relabel(bar))
    if report is not None:
        _write_report(report, md.evaluation_markdown(result, dataset=label, design=design))
    if as_json:
        print_json(result.to_json())
        return
    title = (
        f"{len(result.scenes)} scenes, {result.folds} participant-grouped folds"
        if not design
        else f"{len(result.scenes)} scenes of {label}, {design}"
    )
    console.print(_rich_table(title, ["method", *md.COLUMNS.values()], md.evaluation_rows(result)))
    console.print(f"mean [95% bootstrap interval over participant sessions]; {result.seconds:.1f} s")


FIXED_MODEL_NOTE = (
    "one fixed model scored every scene (nothing trained per fold); if that model was trained on these "
    "people (the default model was trained on BoxED), the figures are optimistic: use cross-validation "
    "(no --model) for figures on people the model never saw"
)


def _evaluate_model(
    path: Path,
    dataset: Path | None,
    methods: str | None,
    seed: int,
    as_json: bool,
    report: Path | None,
    skip_invalid: bool,
    progress: bool,
) -> None:
    """``evaluate DATASET --model FILE``: every scene of DATASET scored by the model in FILE, as it is."""
    from packseq import evaluation
    from packseq.cli._output import console, err_console, print_json
    from packseq.evaluation import api
    from packseq.evaluation.splits import Fold
    from packseq.modelfile import load_model
    from packseq.report import evaluation as md

    if dataset is None:
        raise InputError("--model needs a DATASET to score the model on")
    loaded = load_model(path)
    names = evaluation.resolve_methods(methods, model=loaded)
    scenes = api.load_scenes(dataset, skip_invalid=skip_invalid)
    if not scenes:
        raise InputError(f"{dataset}: no scene with a packed object to score")
    fold = Fold(0, (), tuple(scenes))
    with progress_bar("evaluating", len(names), progress) as bar:
        result = evaluation.evaluate([fold], names, seed=seed, progress=_relabel(bar), model=loaded)
    design = f"scored by the fixed model `{path}` (not trained per fold; optimistic if it saw these people)"
    if report is not None:
        _write_report(report, md.evaluation_markdown(result, dataset=str(dataset), design=design))
    if as_json:
        print_json({**result.to_json(), "model": str(path), "trained_per_fold": False, "note": FIXED_MODEL_NOTE})
        return
    title = f"{len(result.scenes)} scenes of {dataset}, fixed model {path}"
    console.print(_rich_table(title, ["method", *md.COLUMNS.values()], md.evaluation_rows(result)))
    console.print(f"mean [95% bootstrap interval over participant sessions]; {result.seconds:.1f} s")
    err_console.print(f"note: {FIXED_MODEL_NOTE}", highlight=False, markup=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.command("evaluate")(evaluate_command)


def _relabel(advance: Callable[..., None] | None) -> Callable[[str, int], None] | None:
    """The evaluation's ``progress(description, step)`` callback on a shared progress bar."""
    if advance is None:
        return None
    return lambda description, step: advance(step, description)
