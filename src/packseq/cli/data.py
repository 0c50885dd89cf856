"""CLI commands: ``packseq data ...`` (the BoxED dataset: statistics, export, checks).

packseq data stats ../shared/boxed/Dataset                 # thesis §4.2.1 as a table
packseq data stats ../shared/boxed/Dataset --json --skip-invalid
packseq data export ../shared/boxed/Dataset -o placements.parquet   # or .csv
packseq data check ../shared/boxed/Dataset                 # what the loader skipped and found odd
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from packseq.cli import _validate as v
from packseq.cli._output import progress
from packseq.errors import InputError

if TYPE_CHECKING:
    from packseq.data import Dataset

data_app = typer.Typer(name="data", help="The BoxED dataset: statistics, export and checks.", no_args_is_help=True)

DATASET = typer.Argument(
    ...,
    help="A BoxED folder (one p<P>_s<S> sub-folder per scene).",
    callback=v.input_folder(what="a BoxED root with p<P>_s<S> scene folders"),
)
SKIP = typer.Option(False, "--skip-invalid", help="Skip malformed scenes (each is reported) instead of failing.")
JSON = typer.Option(False, "--json", help="Print JSON.")
EXPORT_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


def _open_with_trajectories(root: Path, skip_invalid: bool, show_progress: bool, strict: bool = False) -> Dataset:
    from packseq.cli._output import err_console
    from packseq.data import Dataset

    with err_console.status(f"opening {root} ..."):
        ds = Dataset.open(root, skip_invalid=skip_invalid)
    total = sum(len(s.placements) for s in ds)
    with progress("reading trajectories", total, show_progress) as bar:
        return ds.load_trajectories(skip_invalid=skip_invalid, progress=bar, strict=strict)


@data_app.command("stats")
def stats_command(dataset: Path = DATASET, as_json: bool = JSON, skip_invalid: bool = SKIP) -> None:
    """Dataset statistics as in thesis §4.2.1: counts, durations, gamma fit, seconds per object."""
    from packseq.cli._output import console, print_json
    from packseq.data.stats import dataset_stats

    ds = _open_with_trajectories(dataset, skip_invalid, show_progress=True)
    result = dataset_stats(ds)
    if as_json:
        print_json(result)
        return
    console.print(render_stats(result, str(dataset)))
    anomalies = Counter(a.kind for a in ds.anomalies)
    if anomalies:
        kinds = ", ".join(f"{n} {kind}" for kind, n in anomalies.most_common())
        console.print(f"[dim]data anomalies kept as recorded: {kinds} (details: packseq data check)[/dim]")


def render_stats(result: dict[str, Any], title: str) -> Any:
    """Rich renderables for a :func:`packseq.data.stats.dataset_stats` result."""
    from rich.console import Group
    from rich.table import Table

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
        help="File to write: .csv or .parquet (the extension decides).",
        callback=v.output_file(),
    ),
    skip_invalid: bool = SKIP,
    as_json: bool = JSON,
) -> None:
    """Write one row per placement (the columns of ``Dataset.to_frame``) as CSV or Parquet."""
    from packseq.cli._output import console, print_json

    kind = EXPORT_FORMATS.get(output.suffix.lower())
    if kind is None:
        known = ", ".join(EXPORT_FORMATS)
        raise InputError(
            f"{output}: unknown output format {output.suffix or '(no extension)'!r}; expected one of {known}"
        )
    if not output.parent.is_dir():
        raise InputError(f"{output}: folder {str(output.parent)!r} does not exist")
    ds = _open_with_trajectories(dataset, skip_invalid, show_progress=True)
    frame = ds.to_frame()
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
    console.print(f"wrote {len(frame)} placements ({len(ds)} scenes) to {output} as {kind}")
    for s in ds.skipped:
        console.print(f"[yellow]skipped[/yellow] {s.scene}: {s.reason}")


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

    if trajectories:
        ds = _open_with_trajectories(dataset, True, show_progress=not as_json, strict=True)
    else:
        ds = Dataset.open(dataset, skip_invalid=True)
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
    from rich.table import Table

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


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.add_typer(data_app, name="data")
