"""CLI commands: ``packseq data ...`` (the BoxED dataset: statistics, export, checks).

packseq data stats ../shared/boxed/Dataset                 # thesis §4.2.1 as a table
packseq data stats ../shared/boxed/Dataset --json --skip-invalid
packseq data export ../shared/boxed/Dataset -o placements.parquet   # or .csv
packseq data check ../shared/boxed/Dataset                 # what the loader skipped and found odd
packseq data placements ../shared/boxed/Dataset            # faces, regions, heights, stacking per object
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.markup import escape

from packseq.cli import _validate as v
from packseq.cli._output import progress
from packseq.errors import InputError

if TYPE_CHECKING:
    from packseq.data import Dataset

__all__ = ["check_command", "export_command", "register", "render_stats", "stats_command"]

data_app = typer.Typer(name="data", help="The BoxED dataset: statistics, export and checks.", no_args_is_help=True)

DATASET = typer.Argument(
    ...,
    help="A BoxED folder (one p<P>_s<S> sub-folder per scene).",
    callback=v.input_folder(what="a BoxED root with p<P>_s<S> scene folders"),
)
SKIP = typer.Option(False, "--skip-invalid", help="Skip malformed scenes (each is reported) instead of failing.")
JSON = typer.Option(False, "--json", help="Print JSON.")
NO_CACHE = typer.Option(
    False, "--no-cache", help="Read every file again; neither use nor fill the cache (see docs/data.md)."
)
EXPORT_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


def _export_output(param: typer.CallbackParam, value: Path) -> Path:
    """A file export's output is checked like any output; a folder export's is made by the command."""
    if value is not None and value.suffix.lower() in EXPORT_FORMATS:
        return v.output_file()(param, value)
    return value


def _open_with_trajectories(
    root: Path, skip_invalid: bool, show_progress: bool, strict: bool = False, cache: bool = False
) -> Dataset:
    from packseq.cli._output import err_console
    from packseq.data import Dataset

    with err_console.status(f"opening {root} ..."):
        ds = Dataset.open(root, skip_invalid=skip_invalid)
    total = sum(len(s.placements) for s in ds)
    with progress("reading trajectories", total, show_progress) as bar:
        return ds.load_trajectories(skip_invalid=skip_invalid, progress=bar, strict=strict, cache=cache)


def stats_memo_options(skip_invalid: bool) -> str:
    """The memo key's options part for ``data stats`` (shared with the fast entry point)."""
    return "skip" if skip_invalid else "strict"


@data_app.command("stats")
def stats_command(
    dataset: Path = DATASET, as_json: bool = JSON, skip_invalid: bool = SKIP, no_cache: bool = NO_CACHE
) -> None:
    """Dataset statistics as in thesis §4.2.1: counts, durations, gamma fit, seconds per object."""
    import orjson

    from packseq.cli._output import console, dumps
    from packseq.data import cache

    use_cache = not no_cache and not cache.disabled_by_env()
    options = stats_memo_options(skip_invalid)
    fingerprint = cache.dataset_fingerprint(dataset) if use_cache and dataset.is_dir() else None
    memo = cache.memo_get("stats", dataset, options, fingerprint)
    if memo is not None:
        saved = orjson.loads(memo)
    else:
        from packseq.data.stats import dataset_stats

        ds = _open_with_trajectories(dataset, skip_invalid, show_progress=True, cache=use_cache)
        anomalies = dict(Counter(a.kind for a in ds.anomalies).most_common())
        body = dumps({"result": dataset_stats(ds), "anomalies": anomalies})
        saved = orjson.loads(body)  # the same values a cached run prints
        cache.memo_put("stats", dataset, options, fingerprint, body)
        cache.memo_put("stats-json", dataset, options, fingerprint, stats_json(saved["result"]))
    result = saved["result"]
    if as_json:
        sys.stdout.buffer.write(stats_json(result))
        sys.stdout.buffer.flush()
        return
    console.print(render_stats(result, str(dataset)))
    anomalies = Counter(saved["anomalies"])
    if anomalies:
        kinds = ", ".join(f"{n} {kind}" for kind, n in anomalies.most_common())
        console.print(f"[dim]data anomalies kept as recorded: {kinds} (details: packseq data check)[/dim]")


def stats_json(result: dict[str, Any]) -> bytes:
    """The ``--json`` output of ``data stats`` (the fast entry point prints the same bytes)."""
    import orjson

    return orjson.dumps(result, option=orjson.OPT_INDENT_2 | orjson.OPT_NON_STR_KEYS) + b"\n"


def render_stats(result: dict[str, Any], title: str) -> Any:
    """Rich renderables for a :func:`packseq.data.stats.dataset_stats` result."""
    from rich.console import Group

    from packseq.cli._output import Table

    def num(x: float | None, fmt: str = ".2f") -> str:
        return "—" if x is None else format(x, fmt)

    main = Table(title=f"BoxED statistics: {title}", show_header=False)
    main.add_column("figure")
    main.add_column("value", justify="right")
    main.add_column("note", style="dim")
    ops, dur, gamma = result["objects_per_scene"], result["duration_s"], result["gamma"]
    main.add_row("scenes", str(result["scenes"]), "")
    main.add_row("participants", str(result["participants"]), "participant sessions")
    main.add_row("placements", str(result["placements"]), "objects packed, re-placements collapsed")
    main.add_row("re-placements", str(result["replacements"]), "extra placement events of an id already placed")
    main.add_row("left on table", str(result["left_on_table"]), "initial objects never packed")
    main.add_row("object types", str(result["objects"]), "distinct objects packed")
    main.add_row(
        "objects per scene",
        num(ops["mean"]),
        f"min {ops['min']}, max {ops['max']}" if ops["min"] is not None else "",
    )
    main.add_row("duration", f"{num(dur['mean'], '.1f')} s", f"SD {num(dur['sd'], '.1f')} s")
    main.add_row(
        "gamma fit (loc 0)",
        f"shape {num(gamma['shape'], '.3f')}" if gamma else "—",
        f"scale {num(gamma['scale'], '.2f')} s, mean {gamma['shape'] * gamma['scale']:.1f} s" if gamma else "",
    )
    main.add_row("seconds per object", num(result["seconds_per_object"]), "least-squares slope of duration on objects")
    main.add_row("skipped", str(len(result["skipped"])), "")

    per = Table(title="placements per object")
    per.add_column("object")
    per.add_column("placements", justify="right")
    for key, n in result["per_object"].items():
        per.add_row(key, str(n))
    parts: list[Any] = [main, per]
    if result["skipped"]:
        skipped = Table(title="skipped")
        skipped.add_column("entry")
        skipped.add_column("reason")
        for item in result["skipped"]:
            skipped.add_row(item["scene"], item["reason"])
        parts.append(skipped)
    return Group(*parts)


@data_app.command("export")
def export_command(
    dataset: Path = DATASET,
    output: Path = typer.Option(
        ...,
        "-o",
        "--output",
        help="A .csv or .parquet file (one table, the extension decides), or a folder (one file per scene and table).",
        callback=_export_output,
    ),
    what: str | None = typer.Option(
        None,
        "--what",
        help="Tables, comma-separated: placements,trajectories,headset,layout (a folder export writes all four "
        "by default; a file export without it writes the 12-column placement summary).",
    ),
    fmt: str = typer.Option("parquet", "--format", help="Folder export: parquet or csv."),
    skip_invalid: bool = SKIP,
    as_json: bool = JSON,
    no_cache: bool = NO_CACHE,
) -> None:
    """Write the dataset as tables: one file (CSV/Parquet) or a folder of long-format tables per scene."""
    from packseq.cli._output import console, print_json

    kind = EXPORT_FORMATS.get(output.suffix.lower())
    if kind is None and output.suffix and not output.is_dir():
        known = ", ".join(EXPORT_FORMATS)
        raise InputError(
            f"{output}: unknown output format {output.suffix!r}; expected one of {known}, or a folder (no extension)"
        )
    if kind is None:
        _export_folder(dataset, output, what, fmt, skip_invalid, as_json, not no_cache)
        return
    if not output.parent.is_dir():
        raise InputError(f"{output}: folder {str(output.parent)!r} does not exist")
    ds = _open_with_trajectories(dataset, skip_invalid, show_progress=True, cache=not no_cache)
    if what is None:
        frame = ds.to_frame()
    else:
        from packseq.data.export import parse_what

        names = parse_what(what)
        if len(names) != 1:
            raise InputError(f"{output}: a file holds one table, got --what {what!r}; give a folder for several")
        frame = ds.to_frame(what=names[0])
    with v.atomic_output(output) as tmp:
        if kind == "csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)
    summary = {
        "output": str(output),
        "format": kind,
        "rows": len(frame),
        "columns": list(frame.columns),
        "skipped": [{"scene": s.scene, "reason": s.reason} for s in ds.skipped],
    }
    if as_json:
        print_json(summary)
        return
    console.print(f"wrote {len(frame)} rows ({len(ds)} scenes) to {escape(str(output))} as {kind}")
    for s in ds.skipped:
        console.print(f"[yellow]skipped[/yellow] {escape(s.scene)}: {escape(s.reason)}")


def _export_folder(
    dataset: Path, output: Path, what: str | None, fmt: str, skip_invalid: bool, as_json: bool, cache: bool
) -> None:
    """The folder export: every scene that loads is written; what cannot be is listed, and exit 1 unless asked."""
    from packseq.cli._output import console, err_console, print_json
    from packseq.data import Dataset
    from packseq.data.export import export_dataset, parse_what

    names = parse_what(what)
    with err_console.status(f"opening {dataset} ..."):
        ds = Dataset.open(dataset, skip_invalid=skip_invalid)
    if {"placements", "trajectories"} & set(names):
        total = sum(len(s.placements) for s in ds)
        with progress("reading trajectories", total, True) as bar:
            loaded = ds.load_trajectories(skip_invalid=True, progress=bar, cache=cache)
        if skip_invalid:
            ds = loaded
        # otherwise a scene with a broken trajectory stays: its layout is written, the other tables report it
    with progress("writing tables", len(ds), True) as bar:
        result = export_dataset(
            ds, output, what=names, fmt=fmt, skipped=[(s.scene, s.reason) for s in ds.skipped], progress=bar
        )
    if as_json:
        print_json(result.to_dict())
    else:
        tables = ", ".join(f"{n} {result.rows[n]} rows in {result.files[n]} files" for n in names)
        console.print(f"wrote {output} ({fmt}): {tables}; metadata.json")
        for item in result.skipped:
            console.print(f"[yellow]skipped[/yellow] {item['scene']} ({item['table']}): {item['reason']}")
    if result.skipped and not skip_invalid:
        raise typer.Exit(1)


@data_app.command("check")
def check_command(
    dataset: Path = DATASET,
    as_json: bool = JSON,
    trajectories: bool = typer.Option(
        True, "--trajectories/--no-trajectories", help="Also read every trajectory (strictly, with orjson)."
    ),
) -> None:
    """Validate every scene: list what would be skipped and every anomaly kept as recorded.

    Exit code 1 when any entry of the folder is skipped (it would be missing from every analysis); anomalies
    alone are data kept as recorded and exit 0.
    """
    from packseq.cli._output import console, print_json
    from packseq.data import Dataset
    from packseq.data.payloads import unreadable_payloads

    if trajectories:
        ds = _open_with_trajectories(dataset, True, show_progress=not as_json, strict=True)
    else:
        ds = Dataset.open(dataset, skip_invalid=True)
    # the headset trajectory and the top-down image are read lazily elsewhere: read them here, every one
    unreadable = unreadable_payloads(ds, headset=trajectories)
    if unreadable:
        names = {u.scene for u in unreadable}
        ds = Dataset(ds.root, [s for s in ds if s.name not in names], [*ds.skipped, *unreadable])
    result = {
        "scenes": len(ds),
        "skipped": [{"scene": s.scene, "reason": s.reason} for s in ds.skipped],
        "anomalies": [{"scene": a.scene, "kind": a.kind, "message": a.message} for a in ds.anomalies],
        "anomaly_counts": dict(Counter(a.kind for a in ds.anomalies).most_common()),
    }
    if as_json:
        print_json(result)
    else:
        _print_check(console, ds)
    if ds.skipped:
        raise typer.Exit(1)


def _print_check(console: Any, ds: Dataset) -> None:
    from packseq.cli._output import Table

    console.print(f"{len(ds)} scenes load; {len(ds.skipped)} skipped; {len(ds.anomalies)} anomalies")
    if ds.skipped:
        table = Table(title="skipped")
        table.add_column("entry")
        table.add_column("reason")
        for s in ds.skipped:
            table.add_row(s.scene, s.reason)
        console.print(table)
    if ds.anomalies:
        table = Table(title="anomalies (data kept as recorded)")
        table.add_column("scene")
        table.add_column("kind")
        table.add_column("message")
        for a in ds.anomalies:
            table.add_row(a.scene, a.kind, a.message)
        console.print(table)


@data_app.command("placements")
def placements_command(dataset: Path = DATASET, as_json: bool = JSON, skip_invalid: bool = SKIP) -> None:
    """Per object type: resting faces, region in the box, height, how often on another object (docs/placements.md)."""
    from packseq.cli._output import console, print_json
    from packseq.data import Dataset
    from packseq.data.placements import placement_summary

    result = placement_summary(Dataset.open(dataset, skip_invalid=skip_invalid))
    if as_json:
        print_json(result)
        return
    from packseq.cli.placements_view import render_placements

    console.print(render_placements(result, str(dataset)))


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.add_typer(data_app, name="data")
