"""Rich tables for ``packseq data placements`` and ``packseq evaluate --placements``."""

from __future__ import annotations

from typing import Any

__all__ = ["evaluate_placements_command", "render_placements"]


def render_placements(result: dict[str, Any], title: str) -> Any:
    """The summary of :func:`packseq.data.placements.placement_summary` as tables."""
    from rich.console import Group
    from rich.table import Table

    oof = result["out_of_frame"]
    head = Table(title=f"placements: {title}", show_header=False)
    head.add_column("figure")
    head.add_column("value", justify="right")
    head.add_column("note", style="dim")
    head.add_row("scenes", str(result["scenes"]), "")
    head.add_row("events", str(result["events"]), "raw placement events")
    head.add_row("placements", str(result["placements"]), "cleaned (re-placements collapsed)")
    head.add_row(
        "outside the box frame",
        str(oof["events"]),
        f"events ({oof['kept_placements']} kept placements); {oof['centre_inside']} have their bounding-box centre "
        "inside the box (the mesh origin is off the object)",
    )
    for kind, v in oof["by_kind"].items():
        head.add_row(f"  {kind}", str(v["events"]), f"{v['meaning']}; centre inside: {v['centre_inside']}")

    table = Table(title="per object type")
    for col in ("object", "n", "faces", "zones", "bottom (cm)", "on another", "outside frame"):
        table.add_column(col, justify="left" if col in ("object", "faces", "zones") else "right")
    for key, o in result["objects"].items():
        faces = ", ".join(f"{f} {v:.0%}" for f, v in list(o["faces"].items())[:2])
        zones = ", ".join(f"{z} {v:.0%}" for z, v in o["zones"].items())
        out = sum(o["out_of_frame_events"].values())
        table.add_row(
            key, str(o["n"]), faces, zones, f"{100 * o['mean_bottom_m']:.1f}", f"{o['on_object']:.0%}", str(out)
        )
    return Group(head, table)


def evaluate_placements_command(
    dataset: Any, folds: int, seed: int, as_json: bool, report: Any, skip_invalid: bool, show_progress: bool
) -> None:
    """``packseq evaluate DATASET --placements``."""
    from pathlib import Path

    from rich.table import Table

    from packseq.cli._output import console, print_json, progress
    from packseq.cli._validate import write_bytes
    from packseq.data import Dataset
    from packseq.errors import InputError
    from packseq.placement.evaluation import evaluate_placements, markdown

    scenes = list(Dataset.open(dataset, skip_invalid=skip_invalid))
    with progress("evaluating placements", folds, show_progress) as bar:
        result = evaluate_placements(scenes, folds=folds, seed=seed, progress=bar)
    if report is not None:
        try:
            write_bytes(Path(report), markdown(result).encode("utf-8"))  # atomic: no half-written report
        except OSError as exc:
            raise InputError(f"--report {report}: cannot write the markdown report ({exc.strerror or exc})") from None
    if as_json:
        print_json(result)
        return
    table = Table(title=f"placements: {folds}-fold participant-grouped CV, teacher-forced")
    cols = ("method", "median err (cm)", "mean err (cm)", "face acc", "yaw err (deg)", "feasible", "where possible")
    for col in cols:
        table.add_column(col, justify="left" if col == "method" else "right")
    for name, m in result["methods"].items():
        table.add_row(
            name,
            f"{m['error_cm_median']['value']:.2f}",
            f"{m['error_cm']['value']:.2f}",
            f"{m['face']['value']:.1%}",
            f"{m['yaw_deg']['value']:.1f}",
            f"{m['feasible']['value']:.1%}",
            f"{m['feasible_if_possible']['value']:.1%}" if "feasible_if_possible" in m else "-",
        )
    console.print(table)
    console.print(f"95% intervals over {result['sessions']} participant sessions: --json or --report FILE.md")
