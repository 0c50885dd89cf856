"""``packseq model``: model files (import the thesis's own model).

packseq model import-legacy all_transitions.pkl -o thesis.json
"""

from __future__ import annotations

from pathlib import Path

import typer

from packseq.cli import _validate as v

model_app = typer.Typer(name="model", help="Model files: import the thesis's own model.", no_args_is_help=True)


@model_app.command("import-legacy")
def import_legacy_command(
    pickle_file: Path = typer.Argument(
        ..., metavar="FILE.pkl", help="The thesis's pickled level tables.", callback=v.input_file()
    ),
    output: Path = typer.Option(..., "-o", "--output", help="Model file to write (JSON).", callback=v.output_file()),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Convert the thesis's own model (a pickle of level tables) to a packseq model file, levels kept exactly."""
    from packseq.cli._output import console, print_json
    from packseq.markov.thesis_pickle import import_legacy
    from packseq.modelfile import save_model

    model = import_legacy(pickle_file)
    save_model(model, output)
    summary = {
        "model": str(output),
        "states": len(model.chain.states),
        "transitions": model.chain.n_transitions,
        "provenance": model.provenance,
    }
    if as_json:
        print_json(summary)
        return
    console.print(
        f"wrote [bold]{output}[/bold]: {len(model.chain.states)} states, {model.chain.n_transitions} first-level "
        f"transitions, level tables kept as given ({model.provenance['content_hash'][:19]}…)"
    )


def register(app: typer.Typer) -> None:
    """Add the ``model`` group to the root app."""
    app.add_typer(model_app, name="model")
