"""``packseq evaluate`` through the CLI entry point, on synthetic BoxED folders."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from packseq import models
from packseq.cli.main import main
from packseq.evaluation.methods import BASELINES
from tests.fixtures.factories import write_dataset

METRICS = ["kendall_tau", "footrule", "first_object", "next_top1", "next_top3", "nll"]


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("eval") / "boxed", participants=6, scenes_per_participant=3, seed=2)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_shape_and_default_methods(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "evaluate", str(root), "--folds", "3", "--json", "--no-progress")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"methods", "folds", "scenes"}
    assert doc["folds"] == 3 and doc["scenes"] == 18
    # every baseline, then every registered family, by default
    assert list(doc["methods"])[: len(BASELINES)] == list(BASELINES)
    assert set(doc["methods"]) == set(BASELINES) | set(models.available())
    for name, figures in doc["methods"].items():
        assert list(figures) == METRICS, name
        for metric, value in figures.items():
            assert set(value) == {"mean", "ci95"}, (name, metric)
            lo, hi = value["ci95"]
            assert lo <= value["mean"] <= hi, (name, metric)


def test_report_has_the_json_numbers(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "eval.md"
    argv = ["evaluate", str(root), "--folds", "3", "--methods", "random,position,beam-3", "--seed", "5"]
    code, out, _ = run(capsys, *argv, "--json", "--report", str(report), "--no-progress")
    assert code == 0
    doc = json.loads(out)
    text = report.read_text()
    assert "| method |" in text and "Kendall" in text
    tau = doc["methods"]["beam-3"]["kendall_tau"]
    assert f"| beam-3 | {tau['mean']:.3f} [{tau['ci95'][0]:.3f}, {tau['ci95'][1]:.3f}] |" in text
    # the same seed gives the same numbers; the rich table names every method
    code, again, _ = run(capsys, *argv, "--json", "--no-progress")
    assert json.loads(again) == doc
    code, table, _ = run(capsys, *argv, "--no-progress")
    assert code == 0 and all(m in table for m in ("random", "position", "beam-3"))


def test_train_on_one_dataset_test_on_another(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = write_dataset(tmp_path / "other", participants=2, scenes_per_participant=2, seed=9)
    code, out, _ = run(
        capsys, "evaluate", "--train", str(root), "--test", str(other), "-M", "position,greedy", "--json"
    )
    assert code == 0
    doc = json.loads(out)
    assert doc["folds"] == 1 and doc["scenes"] == 4 and list(doc["methods"]) == ["position", "greedy"]


def test_unseen_json_and_report(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "unseen.md"
    code, out, _ = run(
        capsys, "evaluate", str(root), "--unseen", "--folds", "3", "-M", "random,position,beam-3",
        "--json", "--report", str(report), "--no-progress",
    )  # fmt: skip
    assert code == 0
    doc = json.loads(out)
    assert list(doc["overall"]) == ["random", "position", "beam-3"]
    for figures in doc["overall"].values():
        assert set(figures) == {"position_mae", "seen_position_mae", "kendall_tau"}
        assert 0.0 <= figures["position_mae"]["mean"] <= 1.0
    assert doc["folds"] == 3 and doc["scenes"] == 18 and doc["records"] > 0
    text = report.read_text()
    assert "## Overall" in text and "Position MAE per left-out object" in text
    for obj in doc["objects"]:
        assert f"| {obj} |" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--train", "X"], "--train and --test go together"),
        (["--methods", "beam-3,bogus"], "unknown method 'bogus'"),
        (["--folds", "1"], "at least 2"),
        (["--folds", "99"], "exceeds the number of participant groups"),
        ([], None),  # DATASET missing is only an error without --train/--test: see below
    ],
)
def test_errors_are_one_line(root: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str | None):
    if message is None:
        code, _, err = run(capsys, "evaluate")
        assert code == 1 and "missing DATASET" in err
        return
    code, _, err = run(capsys, "evaluate", str(root), *argv)
    assert code == 1
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_unseen_refuses_train_test(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "evaluate", "--train", str(root), "--test", str(root), "--unseen")
    assert code == 1 and "--unseen" in err
