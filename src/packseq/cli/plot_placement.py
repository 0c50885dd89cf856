"""CLI commands ``packseq plot placement`` and ``packseq plot placement-errors`` (docs/placements.md)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from packseq.cli import _validate as v
from packseq.errors import InputError

__all__ = ["placement_command", "placement_errors_command", "register"]


def placement_command(
    dataset: Path = typer.Argument(..., help="A BoxED folder (one sub-folder per scene).", callback=v.input_folder()),
    scene: str = typer.Argument(..., help="Scene folder name, like p1_s1."),
    output: Path = typer.Option(..., "-o", "--output", help="File to write; .png or .svg.", callback=v.output_file()),
    model: Path | None = typer.Option(
        None,
        "--model",
        "-m",
        help="Model file with a placement section (default: the learned model fitted on the other participants).",
        callback=v.input_file(),
    ),
    dpi: int = typer.Option(150, "--dpi", min=20, max=600, help="Resolution of PNG output."),
    skip_invalid: bool = typer.Option(False, "--skip-invalid", help="Skip malformed scenes instead of failing."),
    as_json: bool = typer.Option(False, "--json", help="Print what was plotted as JSON."),
) -> None:
    """Top and side view of the box after each step of one scene: the person's placement beside the model's."""
    from packseq.cli.plot import _check_output, _finish, _open
    from packseq.plots.placement import PlacementStepsDisplay

    _check_output(output)
    placement = None
    if model is not None:
        from packseq.modelfile import load_model

        placement = load_model(model).placement
        if placement is None:
            raise InputError(f"--model: {model} has no placement section; train with `packseq train ... --placements`")
    scenes = list(_open(dataset, skip_invalid))
    if placement is None:  # the fit takes seconds on BoxED: say what runs (stderr, on a terminal only)
        from packseq.cli._output import err_console
        from packseq.placement.learned import LearnedPlacement
        from packseq.plots.placement import held_out_scenes

        train = held_out_scenes(scenes, scene)
        with err_console.status(f"fitting the placement model on the {len(train)} scenes of other participants ..."):
            placement = LearnedPlacement().fit(train)
    display = PlacementStepsDisplay.from_scene(scenes, scene, placement)
    summary = display.summary()
    rows = [
        ("steps", str(summary["steps"])),
        ("median position error", f"{summary['median_error_cm']:.1f} cm"),
        ("feasible", f"{100 * summary['feasible']:.0f}%"),
    ]
    _finish(display, output, dpi, "placement", as_json, rows)


def placement_errors_command(
    source: Path = typer.Argument(
        ...,
        help="A BoxED folder (evaluated here) or the JSON of `packseq evaluate --placements --json`.",
        callback=v.input_file(folder_ok=True),
    ),
    output: Path = typer.Option(..., "-o", "--output", help="File to write; .png or .svg.", callback=v.output_file()),
    folds: int = typer.Option(5, "--folds", help="Participant-grouped folds (a BoxED folder only).", min=2, max=1000),
    dpi: int = typer.Option(150, "--dpi", min=20, max=600, help="Resolution of PNG output."),
    skip_invalid: bool = typer.Option(False, "--skip-invalid", help="Skip malformed scenes instead of failing."),
    as_json: bool = typer.Option(False, "--json", help="Print what was plotted as JSON."),
) -> None:
    """Median placement error per object type and method (participant-grouped CV, as evaluate --placements)."""
    from packseq.cli.plot import _check_output, _finish, _open
    from packseq.plots.placement import PlacementErrorsDisplay

    _check_output(output)
    if source.is_dir():
        from packseq.cli._output import progress

        scenes = _open(source, skip_invalid)
        with progress("evaluating placements", folds, not as_json) as bar:  # as evaluate --placements
            display = PlacementErrorsDisplay.from_dataset(scenes, folds=folds, progress=bar)
    else:
        try:
            doc = json.loads(source.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{source}: not the JSON of `packseq evaluate --placements --json` ({exc})") from None
        nested = doc.get("placements") if isinstance(doc, dict) else None
        evaluation = nested if isinstance(nested, dict) and "per_object" in nested else doc
        display = PlacementErrorsDisplay.from_evaluation(evaluation, source=str(source))
    rows = [(m, f"{len(per)} object types") for m, per in display.errors_cm.items()]
    _finish(display, output, dpi, "placement-errors", as_json, rows)


def register(app: typer.Typer) -> None:
    """Add both commands to ``packseq plot``."""
    app.command("placement")(placement_command)
    app.command("placement-errors")(placement_errors_command)
