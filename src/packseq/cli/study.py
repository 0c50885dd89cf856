"""CLI commands: ``packseq study`` (the human-likeness study of thesis §4.3.3, run again on any model).

packseq study create turing.db --scenes Dataset --conditions real,random,beam-n,beam-3 --trials 24
packseq study next turing.db --participant P01
packseq study answer turing.db 7 human --participant P01
packseq study report turing.db --pair beam-3:beam-n --alternative greater
"""

from __future__ import annotations

import csv
import shlex
import sys
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from packseq.cli import _validate as v
from packseq.markov.decoding import DEFAULT_BEAM_WIDTH
from packseq.planning.options import MAX_BEAM_WIDTH

__all__ = [
    "AlternativeChoice",
    "ExportFormat",
    "Judgement",
    "ObjectSetsChoice",
    "answer_command",
    "create_command",
    "export_command",
    "next_command",
    "register",
    "release_command",
    "report_command",
    "status_command",
]


study_app = typer.Typer(name="study", help="Run the human-likeness (Turing-style) study.", no_args_is_help=True)

DB = typer.Argument(
    ..., help="The study database (SQLite file).", show_default=False, callback=v.sqlite_file(output=False)
)
NEW_DB = typer.Argument(
    ..., help="The study database to create (SQLite file).", show_default=False, callback=v.output_file()
)
TRIAL = typer.Argument(..., help="The trial id from 'next'.", callback=v.integer(1))
MAX_TRIALS = 100_000
LEASE = v.number(0.0, low_open=True)  # the store refuses more than a year (study.store.MAX_LEASE_MINUTES)
PARTICIPANT = typer.Option(None, "--participant", "-p", help="Who judges; their unanswered trial comes back first.")
JSON = typer.Option(False, "--json", help="Print JSON.")


class Judgement(StrEnum):
    """What a participant answers for a trial."""

    human = "human"
    computer = "computer"


class AlternativeChoice(StrEnum):
    """``--alternative``: the hypothesis about p1 relative to p2."""

    two_sided = "two-sided"
    greater = "greater"
    less = "less"


class ObjectSetsChoice(StrEnum):
    """``study create --object-sets``: a BoxED scene's objects, or random sets filling a band of the box."""

    boxed = "boxed"
    random = "random"


class ExportFormat(StrEnum):
    """``study export --format``."""

    csv = "csv"
    json = "json"


@study_app.command("create")
def create_command(
    db: Path = NEW_DB,
    scenes: Path = typer.Option(
        ..., "--scenes", help="BoxED dataset folder the scenes come from.", callback=v.input_folder()
    ),
    conditions: str = typer.Option(
        "real,random,beam-n,beam-3", "--conditions", help="Comma-separated: real, random, METHOD, METHOD-n, METHOD-K."
    ),
    trials: int = typer.Option(
        ...,
        "--trials",
        help="Trials per condition (see docs/study.md for the power analysis).",
        callback=v.integer(1, MAX_TRIALS),
    ),
    model: Path | None = typer.Option(
        None, "--model", "-m", help="Model file for generated orders (default model if unset).", callback=v.input_file()
    ),
    seed: int | None = typer.Option(
        None,
        "--seed",
        help="Seed for schedule and orders (drawn and recorded if unset).",
        callback=v.integer(0, v.INT64_MAX),
    ),
    name: str | None = typer.Option(None, "--name", help="Study id used in URLs (default: the file name)."),
    beam_width: int = typer.Option(
        DEFAULT_BEAM_WIDTH,
        "--beam-width",
        help="Beam width for beam conditions.",
        callback=v.integer(1, MAX_BEAM_WIDTH),
    ),
    lease: float = typer.Option(
        30.0, "--lease-minutes", help="After this long unanswered, a trial can go to another.", callback=LEASE
    ),
    object_sets: ObjectSetsChoice = typer.Option(
        ObjectSetsChoice.boxed,
        "--object-sets",
        help="boxed: each trial shows a BoxED scene's objects; random: sets filling --volume of the box.",
    ),
    volume: str | None = typer.Option(
        None,
        "--volume",
        help="LOW:HIGH fraction of the box volume a random set fills (default 0.7:0.9, the thesis's band).",
    ),
    as_json: bool = JSON,
) -> None:
    """Create a study database: a balanced, blocked schedule with every trial's order."""
    from rich.progress import Progress

    from packseq.cli._output import console, err_console, print_json
    from packseq.study.create import create_study
    from packseq.study.errors import StudyConfigError
    from packseq.study.objectsets import DEFAULT_VOLUME, parse_volume_range

    if volume is not None and object_sets is not ObjectSetsChoice.random:
        raise StudyConfigError("--volume applies only to --object-sets random")
    band = DEFAULT_VOLUME if volume is None else parse_volume_range(volume)
    # only on a terminal: a transient bar on a file or pipe leaves a stray empty line in it
    with Progress(console=err_console, transient=True, disable=as_json or not err_console.is_terminal) as bar:
        task = bar.add_task("making trial orders", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        store = create_study(
            db,
            scenes=scenes,
            conditions=conditions,
            trials_per_condition=trials,
            model=model,
            seed=seed,
            study_id=name,
            beam_width=beam_width,
            lease_minutes=lease,
            progress=progress,
            object_sets=object_sets.value,
            volume=band,
        )
    info, status = store.info, store.status()
    skipped = info.config.get("scenes_skipped", [])
    if as_json:
        print_json({"study": info.to_dict(), "path": str(store.path), "trials": status["trials"], "skipped": skipped})
        return
    for s in skipped:  # every scene left out, and why: nothing is dropped silently
        err_console.print(
            f"warning: skipped scene {s['scene']}: {s['reason']}", highlight=False, markup=False, soft_wrap=True
        )
    console.print(
        f"created study [bold]{info.id}[/] in {store.path}: {status['trials']} trials, "
        f"{info.trials_per_condition} per condition ({', '.join(info.condition_names)}), seed {info.seed}"
    )
    if info.config.get("object_sets") == "random":
        low, high = info.config["volume"]
        console.print(
            f"object sets: random, filling {low:g}-{high:g} of the box volume (real trials show BoxED scenes)",
            highlight=False,
        )
    if info.model is not None:
        source = "default model" if info.model.get("default") else info.model.get("file")
        console.print(f"generated orders from {source}")
    if not info.config["scene_balanced"]:
        err_console.print(
            f"note: {info.trials_per_condition} trials per condition is not a multiple of {len(info.conditions)} "
            "conditions, so conditions are shown only approximately the same scenes"
        )
    if info.config["scenes_reused"]:
        err_console.print("note: the dataset has fewer usable scenes than the schedule needs; some scenes repeat")


@study_app.command("next")
def next_command(
    db: Path = DB,
    participant: str | None = PARTICIPANT,
    reveal: bool = typer.Option(False, "--reveal", help="Also show the condition and scene (unblinds!)."),
    lease: float | None = typer.Option(
        None, "--lease-minutes", help="Override the study's lease for reclaiming.", callback=LEASE
    ),
    as_json: bool = JSON,
) -> None:
    """Hand out the next trial (the participant's unanswered one first)."""
    from packseq.cli._output import console, print_json
    from packseq.study.store import StudyStore

    handout = StudyStore(db).next_trial(participant, lease_minutes=lease)
    if as_json:
        print_json(handout.to_dict(reveal=reveal))
        return
    if handout.trial_id is None:
        if handout.done:
            console.print(f"all {handout.total} trials are answered")
        else:
            console.print(f"no free trial: the {handout.remaining} unanswered trials are held by other participants")
        return
    answered = handout.total - handout.remaining
    head = f"[bold]trial {handout.trial_id}[/]" + (" (resumed)" if handout.resumed else "")
    console.print(f"{head}   {answered} of {handout.total} answered")
    if reveal:
        console.print(f"condition: {escape(str(handout.condition))}   scene: {escape(str(handout.scene))}")
    for step, obj in enumerate(handout.order, start=1):
        console.print(f"  {step:2d}. {escape(obj)}")
    who = f" --participant {shlex.quote(participant)}" if participant else ""
    console.print(
        f"record with: packseq study answer {shlex.quote(str(db))} {handout.trial_id} human|computer{who}",
        highlight=False,
        markup=False,
        soft_wrap=True,
    )


@study_app.command("answer")
def answer_command(
    db: Path = DB,
    trial: int = TRIAL,
    judgement: Judgement = typer.Argument(..., help="human or computer."),
    participant: str | None = PARTICIPANT,
    amend: bool = typer.Option(False, "--amend", help="Replace an earlier answer (it is kept in the audit table)."),
    as_json: bool = JSON,
) -> None:
    """Record a judgement. "recorded" is printed only after the answer is committed."""
    from packseq.cli._output import console, print_json
    from packseq.study.store import StudyStore

    result = StudyStore(db).answer(trial, judgement.value, participant=participant, amend=amend)
    if as_json:
        print_json(result.to_dict())
        return
    verb = f"amended (revision {result.revision})" if result.amended else "recorded"
    console.print(f"{verb}: trial {result.trial_id} = {result.judgement} at {result.answered_at}")


@study_app.command("release")
def release_command(
    db: Path = DB,
    trial: int = typer.Argument(..., help="An unanswered trial id.", callback=v.integer(1)),
    as_json: bool = JSON,
) -> None:
    """Give a handed-out but unanswered trial back to the pool."""
    from packseq.cli._output import console, print_json
    from packseq.study.store import StudyStore

    previous = StudyStore(db).release(trial)
    if as_json:
        print_json({"trial_id": trial, "released": True, "previous": previous})
        return
    held = f" (was handed to participant {previous})" if previous else ""
    console.print(f"released trial {trial}{held}", highlight=False, markup=False)


@study_app.command("status")
def status_command(db: Path = DB, as_json: bool = JSON) -> None:
    """Progress: answered, in progress and pending trials, overall and per condition."""
    from packseq.cli._output import Table, console, print_json
    from packseq.study.store import StudyStore

    store = StudyStore(db)
    status = store.status()
    if as_json:
        print_json({**status, "study": store.info.to_dict()})
        return
    table = Table(title=f"study {status['study_id']}: {status['answered']} of {status['trials']} answered")
    for column in ("condition", "answered", "in progress", "scheduled"):
        table.add_column(column, justify="left" if column == "condition" else "right")
    for name, c in status["conditions"].items():
        table.add_row(name, str(c["n"]), str(c["in_progress"]), str(c["scheduled"]))
    console.print(table)
    console.print(
        f"pending {status['pending']}, in progress {status['in_progress']}, amendments {status['amendments']}, "
        f"participants {status['participants']}"
    )


@study_app.command("report")
def report_command(
    db: Path = DB,
    alternative: AlternativeChoice = typer.Option(
        AlternativeChoice.two_sided, "--alternative", help="H1 for each pair A:B (greater: A judged human more often)."
    ),
    alpha: float = typer.Option(0.05, "--alpha", help="Significance level.", callback=v.probability()),
    pair: list[str] | None = typer.Option(None, "--pair", help="A:B to compare (repeatable; default every pair)."),
    as_json: bool = JSON,
) -> None:
    """Thesis Table 4.2 (judged human / computer per condition) and pairwise tests, h and power."""
    from packseq.cli._output import console, print_json
    from packseq.study.report import build_report
    from packseq.study.store import StudyStore

    report = build_report(StudyStore(db), alternative=alternative.value, alpha=alpha, pairs=pair)
    if as_json:
        print_json(report)
        return
    for table in _report_tables(report, console.width):
        console.print(table)
    for skipped in report["not_compared"]:
        console.print(f"not compared: {skipped['a']} vs {skipped['b']} ({skipped['reason']})")


_COMPARISON_LEGEND = (
    "Boschloo p: Boschloo's exact test (the thesis's; Fisher's mid-p beyond 100 trials per condition); "
    "Holm p: Boschloo p Holm-adjusted over the pairs shown; "
    "h: Cohen's h; post-hoc power: at the observed h and sizes (observed power: it restates the p-value, it is "
    "no evidence of absence; plan trials with the a-priori `packseq stats power`); n for 80%: per condition, "
    "for 80% power at the observed h"
)
_FULL_ONLY = ("z p", "Fisher p")


def _report_tables(report: dict[str, Any], width: int = 80) -> list[Any]:
    """Table 4.2 and the comparisons, readable in ``width`` columns: no header is ever cut short.

    The comparison table leaves out the z-test and Fisher p-values when all columns would not fit side by
    side (they stay in ``--json`` and ``packseq stats compare``), rather than squeezing condition names.
    """
    from rich import box
    from rich.console import Console

    from packseq.cli._output import Table

    def pct(value: float | None) -> str:
        return "—" if value is None else f"{value:.0f}%"

    def p(value: float) -> str:
        return f"{value:.2e}" if value < 1e-4 else f"{value:.4f}"

    style = {"box": box.SIMPLE_HEAD, "show_edge": False, "pad_edge": False, "collapse_padding": True}

    def build(title: str, headers: tuple[str, ...], rows: list[list[str]], names: int, caption: str | None) -> Any:
        # Each column is as wide as its whole header when everything fits on one line, else as its longest
        # header word: headers then wrap between words but are never truncated. Values never wrap.
        content = [max([len(row[i]) for row in rows], default=0) for i in range(len(headers))]
        whole = [max(len(h), c) for h, c in zip(headers, content, strict=True)]
        words = [max([len(w) for w in h.split()] + [c]) for h, c in zip(headers, content, strict=True)]
        widths = whole if sum(whole) + 2 * (len(headers) - 1) <= width else words
        table = Table(title=title, caption=caption, caption_justify="left", **style)
        for i, header in enumerate(headers):
            table.add_column(header, justify="left" if i < names else "right", width=widths[i], overflow="fold")
        for row in rows:
            table.add_row(*row)
        return table

    rows = [
        [name, pct(c["human_pct"]), pct(c["computer_pct"]), str(c["n"])] for name, c in report["conditions"].items()
    ]
    title = f"study {report['study_id']}: {report['answered']} of {report['trials']} trials answered"
    headers: tuple[str, ...] = ("sequence type", "human generated", "computer generated", "number of evaluations")
    tables = [build(title, headers, rows, 1, None)]
    if report["comparisons"]:
        relation = {"two-sided": "≠", "greater": ">", "less": "<"}[report["alternative"]]
        title = f"P(judged human): H1 A {relation} B, α = {report['alpha']:g}"
        headers = ("A", "B", "z p", "Fisher p", "Boschloo p", "Holm p", "h", "post-hoc power", "n for 80%")
        rows = [
            [
                c["a"],
                c["b"],
                p(c["z_p"]),
                p(c["fisher_p"]),
                p(c["boschloo_p"]),
                p(c["boschloo_p_holm"]),
                f"{c['cohens_h']:+.2f}",
                f"{c['power']:.0%}",
                "—" if c["n_for_80_power"] is None else str(c["n_for_80_power"]),
            ]
            for c in report["comparisons"]
        ]
        full = build(
            title, headers, rows, 2, "z p: two-proportion z-test; Fisher p: Fisher's exact test; " + _COMPARISON_LEGEND
        )
        if Console(width=10_000).measure(full).maximum > width:
            keep = [i for i, h in enumerate(headers) if h not in _FULL_ONLY]
            legend = _COMPARISON_LEGEND + "; z-test and Fisher p: --json or packseq stats compare"
            full = build(title, tuple(headers[i] for i in keep), [[r[i] for i in keep] for r in rows], 2, legend)
        tables.append(full)
    return tables


@study_app.command("export")
def export_command(
    db: Path = DB,
    fmt: ExportFormat = typer.Option(ExportFormat.csv, "--format", help="csv (one row per trial) or json (all)."),
    output: Path | None = typer.Option(
        None, "--output", "-o", help="Write here instead of stdout.", callback=v.output_file()
    ),
    as_json: bool = typer.Option(False, "--json", help="Same as --format json."),
) -> None:
    """Every trial with its condition and answer (CSV), or everything incl. audit and hand-outs (JSON)."""
    from packseq.cli._output import dumps
    from packseq.study.store import StudyStore

    data = StudyStore(db).export()
    _add_volume_fractions(data)
    if as_json or fmt is ExportFormat.json:
        payload = dumps(data, indent=True) + b"\n"
        if output is None:
            sys.stdout.buffer.write(payload)
            sys.stdout.buffer.flush()
        else:
            v.write_bytes(output, payload)
        return
    columns = [
        "trial_id",
        "position",
        "block",
        "condition",
        "scene",
        "volume_fraction",
        "judgement",
        "participant",
        "answered_at",
        "revision",
        "handed_at",
        "hand_count",
        "order",
    ]
    if output is None:
        _write_csv(sys.stdout, data, columns)
        return
    with v.atomic_output(output) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        _write_csv(handle, data, columns)


def _add_volume_fractions(data: dict[str, Any]) -> None:
    """Each trial's ``volume_fraction``: as recorded at creation, else from the shipped attribute file."""
    from packseq.study.objectsets import volume_fraction

    for trial in data["trials"]:
        recorded = (trial.get("detail") or {}).get("volume_fraction")
        if recorded is None:
            fraction = volume_fraction(trial.get("objects") or ())
            recorded = None if fraction is None else round(fraction, 4)
        trial["volume_fraction"] = recorded


_FORMULA_LEAD = ("=", "+", "-", "@", "\t", "\r")
"""What a spreadsheet reads as the start of a formula (OWASP's CSV-injection rule)."""


def csv_cell(value: Any) -> Any:
    """A text cell a spreadsheet will show as text: one starting like a formula gets a leading ``'``.

    Participant ids come from whoever took part (``=HYPERLINK(...)``, ``@SUM(...)``, ``+1+1``); numbers are
    left alone. The JSON export keeps every value exactly as stored.
    """
    if isinstance(value, str) and value.startswith(_FORMULA_LEAD):
        return "'" + value
    return value


def _write_csv(handle: Any, data: dict[str, Any], columns: list[str]) -> None:
    writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for trial in data["trials"]:
        row = {**trial, "order": " > ".join(trial["order"])}
        writer.writerow({k: csv_cell(row.get(k)) for k in columns})


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.add_typer(study_app, name="study")
