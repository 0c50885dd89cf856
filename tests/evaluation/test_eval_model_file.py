"""``packseq evaluate DATASET --model FILE``: a saved model scores every scene, nothing is trained (issue 12)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.modelfile import save_model
from packseq.training import train_model
from tests.fixtures.factories import write_dataset


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    root = tmp_path_factory.mktemp("eval-model")
    train = write_dataset(root / "train", participants=5, scenes_per_participant=3, seed=4)
    test = write_dataset(root / "test", participants=3, scenes_per_participant=2, seed=8)
    model = root / "model.json"
    save_model(train_model(Dataset.open(train).orders(), families=["position"], source="synthetic"), model)
    return train, test, model


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_fixed_model_scores_like_training_on_its_data(
    data: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    train, test, model = data
    code, out, err = run(capsys, "evaluate", str(test), "-m", str(model), "--json", "--no-progress")
    assert code == 0, err
    fixed = json.loads(out)
    assert fixed["trained_per_fold"] is False and "optimistic" in fixed["note"]
    # the model's methods: random, the chain decoders and the one family it holds
    assert list(fixed["methods"]) == ["random", "greedy", "beam-n", "beam-3", "position"]
    code, out, _ = run(capsys, "evaluate", "--train", str(train), "--test", str(test), "-M", "greedy,beam-3", "--json")
    trained = json.loads(out)
    for method in ("greedy", "beam-3"):  # the same chain, whether fitted here or loaded from the file
        assert fixed["methods"][method] == trained["methods"][method]
    code, out, err = run(capsys, "evaluate", str(test), "--model", str(model), "-M", "beam-3", "--no-progress")
    # the table's title wraps where the temporary folder's path (longer under pytest-xdist) ends a line
    words = " ".join(out.split())
    assert code == 0 and "beam-3" in words and "fixed model" in words and "optimistic" in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["-M", "precedence"], "the model has no method 'precedence'"),
        (["--unseen"], "--unseen trains per fold"),
        (["--placements"], "--placements trains per fold"),
        (["--min-support", "0.1"], "--min-support"),
    ],
)
def test_what_a_fixed_model_cannot_do_is_one_line(
    data: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    _, test, model = data
    code, _, err = run(capsys, "evaluate", str(test), "--model", str(model), "--no-progress", *extra)
    assert code == 1 and err.startswith("error:") and len(err.strip().splitlines()) == 1 and message in err


def test_report_names_the_fixed_model(
    data: tuple[Path, Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, test, model = data
    report = tmp_path / "fixed.md"
    code, _, err = run(capsys, "evaluate", str(test), "-m", str(model), "--report", str(report), "--no-progress")
    assert code == 0, err
    text = report.read_text()
    assert str(model) in text and "not trained per fold" in text
