"""``packseq train``: learn a model from demonstrations (chain + every model family), or --sweep the threshold.

packseq train ../shared/boxed/Dataset -o model.json
packseq train ../shared/boxed/Dataset -o model.json --family-option plackett-luce.l2=3 --family-option vmm.depth=1
packseq train ../shared/boxed/Dataset --sweep 0.005:0.1:0.005
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from packseq.cli import _validate as v
from packseq.markov.mining import DEFAULT_MIN_SUPPORT

__all__ = ["register", "train_command"]


def _source_arg(param: typer.CallbackParam, value: Path) -> Path:
    """A glob of Parquet logs is expanded by the engine; any other source must be a folder or a regular file."""
    if value is not None and not any(c in str(value) for c in "*?["):
        v.input_folder(file_ok=True)(param, value)
    return value


def train_command(
    source: Path = typer.Argument(
        ...,
        help="A BoxED folder, a .jsonl / .csv / .parquet sequence file, or a folder or glob of Parquet logs.",
        callback=_source_arg,
    ),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="Model file to write (JSON).", callback=v.output_file()
    ),
    min_support: float | None = typer.Option(
        None,
        "--min-support",
        help=f"Support threshold for items and pairs [default: {DEFAULT_MIN_SUPPORT}].",
        callback=v.fraction(),
    ),
    no_self_loops: bool = typer.Option(False, "--no-self-loops", help="Drop A→A transitions (back-to-back copies)."),
    events: str | None = typer.Option(
        None,
        "--events",
        metavar="cleaned|raw",
        help="BoxED scenes as cleaned orders (each object once) or raw PickPlace events [default: cleaned].",
    ),
    min_direction_ratio: float | None = typer.Option(
        None,
        "--min-direction-ratio",
        metavar="R",
        help="Keep A→B only if it occurs ≥ R times as often as B→A.",
        callback=v.number(0.0, low_open=True),
    ),
    participants: str | None = typer.Option(
        None, "--participants", metavar="SPEC", help="Only these participant sessions of a BoxED folder, e.g. 1-69,72."
    ),
    preset: str | None = typer.Option(
        None,
        "--preset",
        metavar="thesis",
        help="thesis = how the author trained the thesis's model: --events raw --min-direction-ratio 2 "
        "--participants 1-69 --min-support 0.032, self-loops kept (docs/planning.md).",
    ),
    attributes: Path | None = typer.Option(
        None,
        "--attributes",
        help="Object attribute file of the attributes family (= attributes.attributes=FILE).",
        callback=v.input_file(),
    ),
    family_option: list[str] | None = typer.Option(
        None,
        "--family-option",
        metavar="KIND.OPTION=VALUE",
        help="A family's hyperparameter, e.g. plackett-luce.l2=3 (repeatable; VALUE is JSON, else text).",
    ),
    families: str | None = typer.Option(
        None, "--families", metavar="KINDS", help="Families to train, comma-separated (default: all); 'none'."
    ),
    sweep: str | None = typer.Option(
        None, "--sweep", metavar="START:STOP:STEP", help="Report the chain at each threshold, e.g. 0.005:0.1:0.005."
    ),
    engine: str | None = typer.Option(
        None, "--engine", help="memory, duckdb or spark (default: duckdb for a folder or glob of Parquet logs)."
    ),
    memory_limit: str | None = typer.Option(None, "--memory-limit", help="Engine memory limit, e.g. 2GB."),
    master: str | None = typer.Option(None, "--master", help="Spark master, e.g. local[2] or spark://host:7077."),
    family_sample: int = typer.Option(
        100_000,
        "--family-sample",
        metavar="N",
        help="duckdb/spark: sequences the families fit on; 0 skips them.",
        callback=v.integer(0),
    ),
    family_max_objects: int = typer.Option(
        1000,
        "--family-max-objects",
        metavar="N",
        help="Past N objects train only the families that scale (position); 0: no limit.",
        callback=v.integer(0),
    ),
    calibrate: bool = typer.Option(
        True,
        "--calibrate/--no-calibrate",
        help="Choose each family's sampling temperature (for --sample) by participant-grouped CV of the held-out "
        "likelihood, and store it in the model (in-memory training only).",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    placements: bool = typer.Option(
        False, "--placements", help="Also learn where objects go (needs a BoxED folder; docs/placements.md)."
    ),
) -> None:
    """Learn a model from demonstrations (chain + every model family); or --sweep the support threshold."""
    from packseq.cli._output import console, err_console, print_json
    from packseq.errors import InputError
    from packseq.markov import mining
    from packseq.modelfile import save_model
    from packseq.sequences import parse_participants, read_sequences
    from packseq.training import train_model

    if output is None and sweep is None:
        raise InputError("train: give -o MODEL.json to write a model, or --sweep START:STOP:STEP for a report")
    chosen = _preset_options(preset, min_support, events, min_direction_ratio, participants, no_self_loops)
    min_support = chosen["min_support"]
    if not 0.0 <= min_support <= 1.0:
        raise InputError(f"--min-support must be between 0 and 1, got {min_support}")
    ratio = chosen["min_direction_ratio"]
    if ratio is not None and not (0 < ratio < float("inf")):
        raise InputError(f"--min-direction-ratio must be a positive finite number, got {ratio}")
    who = parse_participants(chosen["participants"]) if chosen["participants"] is not None else None
    thresholds = mining.parse_range(sweep) if sweep is not None else None
    options = parse_family_options(family_option or [])
    if attributes is not None:
        if "attributes" in options.get("attributes", {}):
            raise InputError("give the attribute file once: --attributes or --family-option attributes.attributes")
        options.setdefault("attributes", {})["attributes"] = attributes
    from packseq.cli.engines import EngineRun, resolve_engine

    run = EngineRun(source, resolve_engine(source, engine), memory_limit, master, family_sample)
    data: Any  # the sequences (in memory), or an engine's counts sized like them (.table)
    if run.engine == "memory":
        with err_console.status(f"reading {source} ..."):
            data = read_sequences(source, events=chosen["events"], participants=who)
    else:
        with err_console.status(f"counting {source} with {run.engine} ..."):
            data = run.count(wants_families=output is not None and (families or "").strip().lower() != "none")
    selection = {k: val for k, val in chosen.items() if k in ("events", "participants", "preset") and val is not None}
    result: dict[str, Any] = {"source": str(source), "sequences": len(data)}
    if run.engine != "memory":
        result["engine"] = run.engine
    if thresholds is not None:
        with err_console.status(f"counting supports over {len(data)} sequences ..."):
            table = mining.count_support(data.encoded) if run.engine == "memory" else data.table
        rows = mining.sweep(table, thresholds, self_loops=not no_self_loops)
        result["self_loops"] = not no_self_loops
        result["sweep"] = [r.as_dict() for r in rows]
        if not as_json:
            console.print(_sweep_table(rows, source, table.n_sequences, marked=min_support))
    if output is not None:
        kinds = None
        if families is not None:
            kinds = [] if families.strip().lower() == "none" else [k.strip() for k in families.split(",") if k.strip()]
        with err_console.status(f"training on {len(data)} sequences ..."):
            fit = train_model if run.engine == "memory" else run.build
            model = fit(
                data,
                min_support=min_support,
                self_loops=not no_self_loops,
                min_direction_ratio=ratio,
                selection=selection if selection != {"events": "cleaned"} else None,
                families=kinds,
                family_max_objects=family_max_objects or None,
                family_options=options,
            )
        if calibrate and model.families and run.engine == "memory":
            from packseq.calibration import calibrate_temperatures

            with err_console.status("calibrating the sampling temperatures ..."):
                groups = getattr(data, "groups", None)
                pairs = [(o, g) for o, g in zip(data.sequences, groups or range(len(data)), strict=True) if o]
                model.temperatures = calibrate_temperatures(
                    [o for o, _ in pairs],
                    [g for _, g in pairs],
                    sorted(model.families),
                    family_options={k: v for k, v in options.items() if k in model.families},
                )
            result["temperatures"] = model.temperatures
        if placements:
            from packseq.placement.section import train_placements

            model.placement = train_placements(source)
            result["placement"] = model.placement.provenance_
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


PRESETS: dict[str, dict[str, Any]] = {
    "thesis": {"events": "raw", "min_direction_ratio": 2.0, "participants": "1-69", "min_support": DEFAULT_MIN_SUPPORT}
}
"""Named training setups. ``thesis`` reproduces the model the author trained (all 99 transitions of the
thesis's pickle, identical probabilities, on the full public BoxED): see docs/planning.md."""


def _preset_options(
    preset: str | None,
    min_support: float | None,
    events: str | None,
    ratio: float | None,
    participants: str | None,
    no_self_loops: bool,
) -> dict[str, Any]:
    """The options in force: a preset's values, where the command line names none of its own."""
    from packseq.errors import InputError

    base: dict[str, Any] = {"events": "cleaned", "min_direction_ratio": None, "participants": None}
    base["min_support"] = DEFAULT_MIN_SUPPORT
    if preset is not None:
        if preset.strip().lower() not in PRESETS:
            raise InputError(f"--preset: unknown preset {preset!r}; expected one of {', '.join(PRESETS)}")
        if no_self_loops:
            raise InputError("--preset thesis keeps self-loops; drop --no-self-loops")
        base.update(PRESETS[preset.strip().lower()], preset=preset.strip().lower())
    given = {"min_support": min_support, "events": events, "min_direction_ratio": ratio, "participants": participants}
    base.update({k: val for k, val in given.items() if val is not None})
    return base


def parse_family_options(items: list[str]) -> dict[str, dict[str, Any]]:
    """``["plackett-luce.l2=3", ...]`` as ``{"plackett-luce": {"l2": 3}}``; a value that is not a JSON scalar is text.

    Kinds and option names are checked by :func:`packseq.training.train_model`, which names what it refuses.
    """
    import json

    from packseq.errors import InputError

    out: dict[str, dict[str, Any]] = {}
    for item in items:
        target, eq, text = item.partition("=")
        kind, dot, name = target.strip().rpartition(".")
        if not eq or not dot or not kind or not name:
            raise InputError(f"--family-option {item!r}: expected KIND.OPTION=VALUE, e.g. plackett-luce.l2=3")
        try:
            value = json.loads(text)
        except ValueError:
            value = text
        if isinstance(value, list | dict):
            value = text
        family = out.setdefault(kind, {})
        if name in family:
            raise InputError(f"--family-option {item!r}: {kind}.{name} is given twice")
        family[name] = value
    return out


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

    from packseq.cli._output import Table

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
    console.print(f"wrote [bold]{escape(str(output))}[/bold]")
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
        console.print(f"  [yellow]family {escape(kind)} not trained[/yellow]: {escape(reason)}")


def register(app: typer.Typer) -> None:
    """Add ``train`` to the root app."""
    app.command("train")(train_command)
