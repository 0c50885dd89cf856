"""``packseq evaluate --turing``: the classifier two-sample test of every method's orders against people's."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from packseq.errors import InputError

__all__ = ["run_turing"]


def run_turing(
    dataset: Path,
    folds: int,
    methods: str | None,
    seed: int,
    temperature: float | None,
    chain_options: dict[str, Any],
    as_json: bool,
    report: Path | None,
    skip_invalid: bool,
    progress: bool,
) -> None:
    """Load, split, judge, print (a table, or ``--json``), and write ``--report`` when asked."""
    from packseq._extras import require
    from packseq.cli import _validate as v
    from packseq.cli._output import console, print_json
    from packseq.cli._output import progress as progress_bar
    from packseq.evaluation import api
    from packseq.evaluation.splits import grouped_folds
    from packseq.evaluation.turing import evaluate_turing, resolve_turing_methods
    from packseq.report.turing import turing_header, turing_markdown, turing_rows

    require("turing", "sklearn", feature="packseq evaluate --turing")
    if temperature is not None and not 0 < temperature <= 100:
        raise InputError(f"--temperature must be a number in (0, 100], got {temperature:g}")
    names = resolve_turing_methods(methods)
    splits = grouped_folds(api.load_scenes(dataset, skip_invalid=skip_invalid), folds, seed=seed)
    with progress_bar("judging", len(splits) * len(names), progress) as bar:
        advance = None if bar is None else (lambda description, step: bar(step, description))
        result = evaluate_turing(
            splits, names, seed=seed, temperature=temperature, chain_options=chain_options, progress=advance
        )
    if report is not None:
        try:
            v.write_bytes(report, turing_markdown(result, dataset=str(dataset)).encode("utf-8"))
        except OSError as exc:
            raise InputError(f"--report {report}: cannot write the markdown report ({exc.strerror or exc})") from None
    if as_json:
        print_json(result.to_json())
        return
    from packseq.cli.evaluate import _rich_table

    title = f"Turing test: {len(result.scenes)} scenes, {result.folds} participant-grouped folds"
    console.print(_rich_table(title, turing_header(result), turing_rows(result)))
    console.print(
        f"AUC 0.5 = a judge cannot tell the method from people; τ profile: people's own is the last row; "
        f"{result.seconds:.1f} s"
    )
