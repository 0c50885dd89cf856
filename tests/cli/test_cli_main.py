"""The CLI's error contract: one line on stderr, a non-zero exit code, never a traceback."""

from __future__ import annotations

import json

import pytest

from packseq.cli import main as cli_main
from packseq.cli.main import main


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["nope"], "No such command 'nope'"),
        (["plan", "--beam-width", "abc", "banana"], "'--beam-width'"),
        (["stats", "compare", "1/2", "3/4", "--alternative", "bigger"], "'bigger'"),
        (["data", "export", "."], "'--output'"),
        (["plan", "--no-such-option", "banana"], "--no-such-option"),
    ],
)
def test_usage_errors_are_one_line(argv, expected, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert expected in err
    assert "Traceback" not in err and "╭" not in err


def test_packseq_errors_are_one_line_with_exit_code_1(capsys) -> None:
    assert main(["plan", "strawbery"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "012 strawberry" in err


def test_no_arguments_prints_help(capsys) -> None:
    assert main([]) == 0
    assert "Usage" in capsys.readouterr().out


def test_warnings_are_one_line_without_source(capsys, tmp_path) -> None:
    from importlib.resources import files

    data = json.loads(files("packseq.resources").joinpath("default_model.json").read_text())
    data["families"]["martian"] = {"kind": "martian"}  # a family this packseq does not know: a warning
    path = tmp_path / "model.json"
    path.write_text(json.dumps(data))
    assert main(["plan", "banana", "cracker box", "--model", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["plan"]
    lines = captured.err.splitlines()
    assert lines and all(line.startswith("warning: ") for line in lines)
    assert any("martian" in line for line in lines)
    assert ".py:" not in captured.err  # no Python file and line


def test_unexpected_errors_are_one_line(capsys, monkeypatch) -> None:
    def boom(*args, **kwargs):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(cli_main, "app", boom)
    monkeypatch.delenv("PACKSEQ_DEBUG", raising=False)
    assert main(["plan", "banana"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RuntimeError: kaboom" in err


def test_names_from_files_are_printed_as_written_never_as_markup(tmp_path, capsys) -> None:
    from packseq.cli.main import main
    from tests.fixtures.factories import write_dataset

    write_dataset(tmp_path, participants=1, scenes_per_participant=1)
    (tmp_path / "[red]p3_s1").mkdir()
    (tmp_path / "[bold]notes.txt").write_text("")
    assert main(["data", "stats", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "[red]p3_s1" in out and "[bold]notes.txt" in out
