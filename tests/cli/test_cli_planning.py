"""CLI: packseq train / predict / plan / model import-legacy, through packseq.cli.main.main."""

from __future__ import annotations

import io
import json
import pickle

import pytest

from packseq.catalogue import CATALOGUE
from packseq.cli.main import main

K = CATALOGUE.keys
CRACKER, SUGAR, BANANA, BREAD = "003 cracker box", "004 sugar box", "011 banana", "101 bread"
ORDERS = [[CRACKER, SUGAR, BANANA, BREAD]] * 5 + [[CRACKER, BANANA, SUGAR, BREAD]] * 3


@pytest.fixture
def source(tmp_path):
    path = tmp_path / "orders.jsonl"
    path.write_text("".join(json.dumps(o) + "\n" for o in ORDERS))
    return path


@pytest.fixture
def model(tmp_path, source, capsys):
    out = tmp_path / "model.json"
    assert main(["train", str(source), "-o", str(out), "--min-support", "0.1", "--families", "none"]) == 0
    capsys.readouterr()
    return out


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def _lines(capsys):
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_train_writes_a_model_and_reports_json(tmp_path, source, capsys):
    out = tmp_path / "m.json"
    code = main(["train", str(source), "-o", str(out), "--min-support", "0.2", "--families", "position", "--json"])
    assert code == 0
    report = _json(capsys)
    assert report["model"] == str(out) and out.exists()
    assert report["sequences"] == 8
    assert report["families"] == ["position"]
    assert report["report"]["unreachable"] == 0
    assert report["provenance"]["source"] == "orders.jsonl"
    assert json.loads(out.read_text())["options"]["min_support"] == 0.2


def test_train_no_self_loops(tmp_path, capsys):
    src = tmp_path / "copies.jsonl"
    src.write_text(json.dumps([BANANA, BANANA, BREAD]) + "\n")
    out = tmp_path / "m.json"
    assert main(["train", str(src), "-o", str(out), "--no-self-loops", "--families", "none", "--json"]) == 0
    assert _json(capsys)["report"]["self_loops"] == 0


def test_train_sweep_table_and_json(source, capsys):
    assert main(["train", str(source), "--sweep", "0.1:0.5:0.2", "--json"]) == 0
    report = _json(capsys)
    assert [row["min_support"] for row in report["sweep"]] == [0.1, 0.3, 0.5]
    assert {"transitions", "no_outgoing", "no_incoming", "unreachable", "cyclic_components"} <= set(report["sweep"][0])
    assert "model" not in report
    assert main(["train", str(source), "--sweep", "0.1:0.5:0.2"]) == 0
    assert "support threshold sweep" in capsys.readouterr().out


def test_sweep_table_is_readable_at_80_columns():
    from pathlib import Path

    from rich.console import Console

    from packseq.cli.train import _SWEEP_COLUMNS, _sweep_table
    from packseq.markov import mining

    orders = [[f"o{i}" for i in range(j, j + 30)] for j in range(40)]  # 69 objects: "69/69" and 4-digit counts
    table = mining.count_support(orders)
    rows = mining.sweep(table, mining.parse_range("0.005:0.1:0.005"), self_loops=True)
    console = Console(width=80, record=True)
    console.print(_sweep_table(rows, Path("a/very/long/path/to/the/Dataset"), 40, marked=0.03))
    text = console.export_text()
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= 80
    words = set(text.split())
    for header in _SWEEP_COLUMNS:
        assert set(header.split()) <= words, header
    assert "unreach.: no path from <start>" in " ".join(text.split())


def test_train_needs_an_output_or_a_sweep(source, capsys):
    assert main(["train", str(source)]) == 1
    assert "give -o MODEL.json" in capsys.readouterr().err
    assert main(["train", str(source), "--sweep", "1:0:1"]) == 1


def test_predict_and_plan_json(model, capsys):
    assert main(["predict", "sugar box", "bread", "cracker box", "banana", "--model", str(model), "--json"]) == 0
    assert _json(capsys) == {"sequence": [CRACKER, SUGAR, BANANA]}
    assert main(["plan", "sugar box", "bread", "cracker box", "banana", "--model", str(model), "--json"]) == 0
    assert _json(capsys) == {
        "plan": [CRACKER, SUGAR, BANANA, BREAD],
        "chunks": [[CRACKER, SUGAR, BANANA], [BREAD]],
        "unreachable": [],
    }
    args = ["plan", "bread", "mug", "cracker box", "--model", str(model), "--max-length", "0", "--json"]
    assert main(args) == 0
    assert _json(capsys) == {"plan": [CRACKER, BREAD, "025 mug"], "chunks": [[CRACKER, BREAD], ["025 mug"]],
                             "unreachable": ["025 mug"]}  # fmt: skip


def test_predict_methods_and_options(model, capsys):
    base = ["predict", "banana", "sugar box", "cracker box", "bread", "--model", str(model), "--json"]
    assert main([*base, "--method", "greedy", "--max-length", "2"]) == 0
    assert _json(capsys)["sequence"] == [CRACKER, SUGAR]
    assert main([*base, "--method", "random", "--seed", "3", "--max-length", "0"]) == 0
    first = _json(capsys)["sequence"]
    assert main([*base, "--method", "random", "--seed", "3", "--max-length", "0"]) == 0
    assert _json(capsys)["sequence"] == first
    assert sorted(first) == sorted([BANANA, SUGAR, CRACKER, BREAD])
    assert main([*base, "--method", "sample", "--seed", "1", "--temperature", "0.5"]) == 0
    assert len(_json(capsys)["sequence"]) == 3


def test_human_readable_output(model, capsys):
    assert main(["plan", "bread", "cracker box", "mug", "--model", str(model)]) == 0
    out = capsys.readouterr().out
    assert "packing plan" in out and CRACKER in out and "cannot reach" in out
    assert main(["predict", "bread", "cracker box", "sugar box", "banana", "--model", str(model)]) == 0
    assert "1. 003 cracker box" in capsys.readouterr().out


def test_errors_are_one_line_with_exit_code_1(model, capsys):
    assert main(["plan", "crackr box", "--model", str(model)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: unknown object 'crackr box'") and "003 cracker box" in err
    assert main(["plan", "banana", "--model", str(model), "--method", "nope"]) == 1
    assert "--method: unknown method 'nope'; expected one of beam, " in capsys.readouterr().err
    assert main(["plan", "--model", str(model)]) == 1
    assert main(["plan", "banana", "--model", str(model.parent / "absent.json")]) == 1
    assert "no such model file" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["plan", "predict"])
@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--beam-width", "0"], "error: --beam-width must be an integer in [1, 64], got 0"),
        (["--seed", "-1"], "error: --seed must be an integer in [0, 9223372036854775807], got -1"),
        (["--temperature", "0"], "error: --temperature must be a number in (0.0, 100.0], got 0.0"),
        (["--max-length", "-1"], "error: --max-length must be an integer in [0, 10000], got -1"),
        (["--method", "nope"], "error: --method: unknown method 'nope'; expected one of beam, "),
    ],
)
def test_bad_options_are_named_as_typed(tmp_path, model, capsys, command, option, message):
    batch = tmp_path / "one.jsonl"
    batch.write_text(json.dumps({"objects": ["banana"]}) + "\n")
    for args in (["banana"], ["--batch", str(batch)]):  # the batch stops before its first line, too
        assert main([command, *args, "--model", str(model), *option]) == 1
        captured = capsys.readouterr()
        assert captured.err.startswith(message), captured.err
        assert captured.out == ""


def test_default_model_is_used_without_model(capsys):
    assert main(["plan", "banana", "cracker box", "strawberry", "--json"]) == 0
    result = _json(capsys)
    assert sorted(result["plan"]) == sorted([BANANA, CRACKER, "012 strawberry"])
    assert result["plan"][0] == CRACKER


def test_batch_file_one_line_per_request_with_errors_by_line(tmp_path, model, capsys):
    batch = tmp_path / "requests.jsonl"
    batch.write_text(
        "\n".join(
            [
                json.dumps({"objects": ["banana", "cracker box"]}),
                json.dumps({"objects": ["bananna"]}),
                "not json",
                "",
                json.dumps({"objects": ["bread", "sugar box", "cracker box"], "method": "greedy", "max_length": 1}),
                json.dumps({"objects": ["bread"], "beamwidth": 3}),
                json.dumps({"objects": ["bread"], "max_length": -2}),
            ]
        )
        + "\n"
    )
    assert main(["plan", "--batch", str(batch), "--model", str(model)]) == 1  # some lines failed
    captured = capsys.readouterr()
    lines = [json.loads(line) for line in captured.out.splitlines()]
    assert len(lines) == 6  # the blank line is skipped, every other line answered in order
    # every output line names its physical input line, so the blank line 4 leaves a gap rather than a shift
    assert [line["line"] for line in lines] == [1, 2, 3, 5, 6, 7]
    assert lines[0] == {"line": 1, "plan": [CRACKER, BANANA], "chunks": [[CRACKER, BANANA]], "unreachable": []}
    assert set(lines[1]) == {"line", "error"} and "unknown object 'bananna'" in lines[1]["error"]
    assert lines[2]["line"] == 3 and "not valid JSON" in lines[2]["error"]
    assert lines[3] == {
        "line": 5,
        "plan": [CRACKER, SUGAR, BREAD],
        "chunks": [[CRACKER], [SUGAR], [BREAD]],
        "unreachable": [],
    }
    assert lines[4]["line"] == 6 and "unknown key(s) beamwidth" in lines[4]["error"]
    assert lines[5]["line"] == 7 and "max_length" in lines[5]["error"]
    assert "4 line(s) failed" in captured.err


def test_batch_from_stdin_predict(monkeypatch, model, capsys):
    data = "".join(json.dumps({"objects": ["banana", "bread", "cracker box"]}) + "\n" for _ in range(50))
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(data.encode())))
    assert main(["predict", "--batch", "-", "--model", str(model)]) == 0
    lines = _lines(capsys)
    assert lines == [{"line": n, "sequence": [CRACKER, BANANA, BREAD]} for n in range(1, 51)]


def test_batch_and_objects_together_is_an_error(model, capsys):
    assert main(["plan", "banana", "--batch", "-", "--model", str(model)]) == 1
    assert "either as arguments or with --batch" in capsys.readouterr().err


def test_import_legacy(tmp_path, capsys):
    tables = [[] for _ in range(25)]
    tables[0] = [[(2, 0.6), (17, 0.4)]]
    tables[2] = [[(17, 1.0)]]
    pkl = tmp_path / "thesis.pkl"
    pkl.write_bytes(pickle.dumps(tables))
    out = tmp_path / "imported.json"
    assert main(["model", "import-legacy", str(pkl), "-o", str(out), "--json"]) == 0
    summary = _json(capsys)
    assert summary["states"] == 25 and summary["transitions"] == 3
    assert main(["plan", "bleach", "cracker box", "--model", str(out), "--json"]) == 0
    assert _json(capsys)["plan"] == [CRACKER, "021 bleach cleanser"]


def test_import_legacy_refuses_hostile_pickles(tmp_path, capsys):
    pkl = tmp_path / "evil.pkl"
    pkl.write_bytes(b"cos\nsystem\n(Vtouch /tmp/packseq-pwned\ntR.")
    assert main(["model", "import-legacy", str(pkl), "-o", str(tmp_path / "x.json")]) == 1
    assert "refusing to load os.system" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
