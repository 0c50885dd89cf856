"""``packseq train``: learn a model from demonstrations (chain + every model family), or --sweep the threshold.

packseq train ../shared/boxed/Dataset -o model.json
packseq train ../shared/boxed/Dataset --sweep 0.005:0.1:0.005
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from packseq.cli import _validate as v
from packseq.markov.mining import DEFAULT_MIN_SUPPORT


def train_command(
    source: Path = typer.Argument(
        ...,
        help="A BoxED folder, or a .jsonl / .csv / .parquet sequence file.",
        callback=v.input_folder(file_ok=True),
    ),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="Model file to write (JSON).", callback=v.output_file()
    ),
    min_support: float = typer.Option(
        DEFAULT_MIN_SUPPORT, "--min-support", help="Support threshold for items and pairs.", callback=v.fraction()
    ),
    no_self_loops: bool = typer.Option(False, "--no-self-loops", help="Drop A→A transitions (back-to-back copies)."),
    attributes: Path | None = typer.Option(
        None, "--attributes", help="Object attribute file for the families.", callback=v.input_file()
    ),
    families: str | None = typer.Option(
        None, "--families", metavar="KINDS", help="Families to train, comma-separated (default: all); 'none'."
    ),
    sweep: str | None = typer.Option(
        None, "--sweep", metavar="START:STOP:STEP", help="Report the chain at each threshold, e.g. 0.005:0.1:0.005."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Learn a model from demonstrations (chain + every model family); or --sweep the support threshold."""
    from packseq.cli._output import console, err_console, print_json
    from packseq.errors import InputError
    from packseq.markov import mining
    from packseq.modelfile import save_model
    from packseq.sequences import read_sequences
    from packseq.training import train_model

    if output is None and sweep is None:
        raise InputError("train: give -o MODEL.json to write a model, or --sweep START:STOP:STEP for a report")
    if not 0.0 <= min_support <= 1.0:
        raise InputError(f"--min-support must be between 0 and 1, got {min_support}")
    thresholds = mining.parse_range(sweep) if sweep is not None else None
    with err_console.status(f"reading {source} ..."):
        data = read_sequences(source)
    result: dict[str, Any] = {"source": str(source), "sequences": len(data)}
    if thresholds is not None:
        with err_console.status(f"counting supports over {len(data)} sequences ..."):
            table = mining.count_support(data.encoded)
        rows = mining.sweep(table, thresholds, self_loops=not no_self_loops)
        result["self_loops"] = not no_self_loops
        result["sweep"] = [r.as_dict() for r in rows]
        if not as_json:
            console.print(_sweep_table(rows, source, table.n_sequences, marked=min_support))
    if output is not None:
        options: dict[str, Any] = {}
        if attributes is not None:
            options["attributes"] = attributes
        kinds = None
        if families is not None:
            kinds = [] if families.strip().lower() == "none" else [k.strip() for k in families.split(",") if k.strip()]
        with err_console.status(f"training on {len(data)} sequences ..."):
            model = train_model(data, min_support=min_support, self_loops=not no_self_loops, families=kinds, **options)
        save_model(model, output)
        report = model.chain.report()
        result["model"] = str(output)
        result["objects"] = len(model.vocabulary)
        result["states"] = len(model.chain.states)
        result["transitions"] = model.chain.n_transitions
        result["families"] = sorted(model.families)
        result["report"] = report.as_dict()
        result["provenance"] = model.provenance
        if not as_json:
            _print_trained(console, model, output, report)
    if as_json:
        print_json(result)


_SWEEP_COLUMNS = ("support", "items", "trans.", "loops", "no out", "no in", "unreach.", "SCCs", "in SCCs", "SCC trans.")
_SWEEP_LEGEND = (
    "support: min support; items: kept / all; trans.: transitions kept; loops: self-loops; no out / no in: "
    "objects without a transition to / from another state; unreach.: no path from <start>; SCCs: strongly "
    "connected components of two or more states (cycles, self-loops ignored); in SCCs: states in them; "
    "SCC trans.: transitions inside them"
)


def _sweep_table(rows: list[Any], source: Path, n: int, *, marked: float) -> Any:
    """The sweep as a table that fits 80 columns: short headers (never cut), explained in the caption."""
    from rich import box
    from rich.table import Table

    cells = [
        [
            f"{r.min_support:g}",
            f"{r.items_kept}/{r.objects}",
            str(r.transitions),
            str(r.self_loops),
            str(r.no_outgoing),
            str(r.no_incoming),
            str(r.unreachable),
            str(r.cyclic_components),
            str(r.cyclic_states),
            str(r.cyclic_transitions),
        ]
        for r in rows
    ]
    table = Table(
        title=f"support threshold sweep: {source} ({n} sequences)",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
        caption=_SWEEP_LEGEND,
        caption_justify="left",
    )
    for i, name in enumerate(_SWEEP_COLUMNS):
        # as wide as the longest header word or value: headers wrap between words but are never cut short
        width = max([len(word) for word in name.split()] + [len(row[i]) for row in cells])
        table.add_column(name, justify="right", width=width, overflow="fold")
    for r, row in zip(rows, cells, strict=True):
        table.add_row(*row, style="bold" if abs(r.min_support - marked) < 1e-12 else None)
    return table


def _print_trained(console: Any, model: Any, output: Path, report: Any) -> None:
    p = model.provenance
    console.print(f"wrote [bold]{output}[/bold]")
    console.print(
        f"  trained on {p['sequences']} sequences from {p['source']} ({p['source_kind']}), {p['content_hash'][:19]}…"
    )
    console.print(
        f"  chain: {len(model.chain.states) - 1} of {len(model.vocabulary)} objects kept at min support "
        f"{model.options['min_support']:g}, {model.chain.n_transitions} transitions "
        f"({report.self_loops} self-loops)"
    )
    console.print(
        f"  unreachable from <start>: {report.unreachable}; cyclic components: {report.cyclic_components} "
        f"({report.cyclic_states} states)"
    )
    console.print(f"  families: {', '.join(sorted(model.families)) or 'none'}")
    for kind, reason in p.get("families_skipped", {}).items():
        console.print(f"  [yellow]family {kind} not trained[/yellow]: {reason}")


def register(app: typer.Typer) -> None:
    """Add ``train`` to the root app."""
    app.command("train")(train_command)
