"""``packseq evaluate``'s rich tables at 80 columns: method names and header words are never cut short."""

from __future__ import annotations

import pytest
from rich.console import Console

from packseq import evaluation
from packseq.cli.evaluate import _rich_table
from packseq.report import evaluation as md


@pytest.mark.parametrize("columns", [md.COLUMNS, md.UNSEEN_COLUMNS])
def test_tables_keep_every_method_name_and_header_word_at_80_columns(columns: dict[str, str]) -> None:
    methods = evaluation.resolve_methods(None)
    assert "plackett-luce" in methods and "precedence" in methods
    rows = [[name, *(["0.512 [0.471, 0.553]"] * (len(columns) - 1)), "n/a"] for name in methods]
    console = Console(width=80, record=True)
    console.print(_rich_table("207 scenes, 5 participant-grouped folds", ["method", *columns.values()], rows))
    text = console.export_text()
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= 80
    words = set(text.split())
    assert set(methods) <= words
    for header in columns.values():
        assert set(header.split()) <= words, header
