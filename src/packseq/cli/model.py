"""``packseq model``: model files (import the thesis's own model, describe one, compare two).

packseq model import-legacy all_transitions.pkl -o thesis.json
packseq model info
packseq model diff thesis.json reproduced.json --dataset BoxED/Dataset --json
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from packseq.cli import _validate as v

__all__ = ["diff_command", "import_legacy_command", "info_command", "register"]

model_app = typer.Typer(
    name="model", help="Model files: import the thesis's own model, describe one, compare two.", no_args_is_help=True
)

_MODEL_ARG_HELP = "A model file (.json), the thesis's pickle (.pkl), or 'default' (the model shipped with packseq)."


def _model_arg(param: typer.CallbackParam, value: str | None) -> str | None:
    """'default' names the packaged model; anything else must be a readable file (checked before any work)."""
    if value is not None and value.strip().lower() != "default":
        v.input_file()(param, value)
    return value


def _open_model(spec: str) -> Any:
    from packseq.modelfile import import_legacy, load_model

    if spec.strip().lower() == "default":
        return load_model(None)
    if spec.lower().endswith(".pkl"):
        return import_legacy(spec)
    return load_model(spec)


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
    from packseq.modelfile import import_legacy, save_model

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


@model_app.command("info")
def info_command(
    model: str = typer.Argument("default", metavar="MODEL", help=_MODEL_ARG_HELP, callback=_model_arg),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """What a model holds and where it came from (data hash, scene count, training options)."""
    from packseq.cli._output import Table, console, print_json

    loaded = _open_model(model)
    summary = {
        "model": model,
        "objects": len(loaded.vocabulary),
        "states": len(loaded.chain.states),
        "transitions": loaded.chain.n_transitions,
        "families": sorted(loaded.families),
        "default_method": loaded.default_method,
        "methods": loaded.methods,
        "options": loaded.options,
        "provenance": loaded.provenance,
    }
    if as_json:
        print_json(summary)
        return
    table = Table(title=f"model {model}", show_header=False)
    p = loaded.provenance
    rows = [
        (
            "trained on",
            f"{p.get('sequences', '?')} sequences from {p.get('source', '?')} ({p.get('source_kind', '?')})",
        ),
        ("data hash", str(p.get("content_hash", "?"))),
        ("created", f"{p.get('created', '?')} by packseq {p.get('packseq_version', '?')}"),
        ("chain", f"{summary['objects']} objects, {summary['transitions']} transitions"),
        ("options", ", ".join(f"{k}={val}" for k, val in loaded.options.items()) or "-"),
        ("families", ", ".join(summary["families"]) or "none"),
        ("default method", loaded.default_method),
    ]
    if p.get("selection"):
        rows.append(("selection", ", ".join(f"{k}={val}" for k, val in p["selection"].items())))
    for row in rows:
        table.add_row(*row)
    console.print(table)


@model_app.command("diff")
def diff_command(
    a: str = typer.Argument(..., metavar="A", help=_MODEL_ARG_HELP, callback=_model_arg),
    b: str = typer.Argument(..., metavar="B", help=_MODEL_ARG_HELP, callback=_model_arg),
    dataset: Path | None = typer.Option(
        None,
        "--dataset",
        help="Plan every scene's object set of this BoxED folder with both models.",
        callback=v.input_folder(),
    ),
    sets: int = typer.Option(200, "--sets", min=0, max=100_000, help="Random object sets, when no --dataset."),
    seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1, help="Seed of the random object sets."),
    method: str = typer.Option("beam-3", "--method", help="Method both models plan with."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Transitions in both / only in A / only in B, and how many object sets both plan identically."""
    import random

    from packseq.cli._output import Table, console, print_json
    from packseq.planning.diff import diff_models
    from packseq.planning.options import PlanOptions

    model_a, model_b = _open_model(a), _open_model(b)
    options = PlanOptions(method=method)
    if dataset is not None:
        from packseq.data import Dataset

        object_sets = [sorted(scene.order) for scene in Dataset.open(dataset)]
    else:
        names = sorted(set(model_a.chain.vocabulary) & set(model_b.chain.vocabulary))
        rng = random.Random(seed)
        object_sets = [rng.sample(names, rng.randint(1, len(names))) for _ in range(sets)] if names else []
    result = diff_models(model_a, model_b, object_sets, options=options).to_dict()
    result["a"], result["b"] = a, b
    if as_json:
        print_json(result)
        return
    t = result["transitions"]
    table = Table(title=f"{a} vs {b}", show_header=False)
    table.add_row("transitions in both", str(t["both"]))
    table.add_row("only in A", str(t["only_a"]))
    table.add_row("only in B", str(t["only_b"]))
    table.add_row("correlation of common p", "-" if t["correlation"] is None else f"{t['correlation']:.6f}")
    table.add_row("max |Δp| of common", "-" if t["max_abs_dp"] is None else f"{t['max_abs_dp']:.3g}")
    plans = result["plans"]
    table.add_row(f"identical {plans['method']} plans", f"{plans['identical']} of {plans['object_sets']} object sets")
    console.print(table)
    for side in ("only_a", "only_b"):
        for s, d, p in result[side][:20]:
            console.print(f"  {side.replace('_', ' ')}: {s} -> {d}  p={p:.3f}", markup=False, highlight=False)


def register(app: typer.Typer) -> None:
    """Add the ``model`` group to the root app."""
    app.add_typer(model_app, name="model")
