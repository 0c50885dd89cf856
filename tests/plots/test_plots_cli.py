"""``packseq plot ...`` end to end through the CLI entry point: files written, --json summaries, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.modelfile import load_model
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_png_not_blank, assert_svg_not_blank, durations_from_files
from tests.fixtures.study_support import make_model, make_study

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot is not installed")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("boxed"), participants=3, scenes_per_participant=3, seed=4)


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_plot_durations_json(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_file = tmp_path / "d.png"
    code, out, _ = run(capsys, "plot", "durations", str(synthetic), "-o", str(out_file), "--dpi", "40", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["figure"] == "durations" and doc["output"] == str(out_file)
    durations, _ = durations_from_files(synthetic)
    assert sorted(doc["durations_s"].values()) == pytest.approx(sorted(durations))
    assert_png_not_blank(out_file)


def test_plot_placements_and_orientations(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    keys = list(dict.fromkeys(o for s in Dataset.open(synthetic) for o in s.order))[:2]
    code, out, _ = run(
        capsys,
        "plot",
        "placements",
        str(synthetic),
        "--objects",
        ",".join(keys),
        "-o",
        str(tmp_path / "p.svg"),
        "--json",
    )
    assert code == 0
    assert list(json.loads(out)["objects"]) == keys
    assert_svg_not_blank(tmp_path / "p.svg")
    first = keys[0]
    code, out, _ = run(
        capsys, "plot", "orientations", str(synthetic), "--objects", first, "-o", str(tmp_path / "o.png"), "--dpi", "40"
    )
    assert code == 0 and "wrote" in out
    assert_png_not_blank(tmp_path / "o.png")


def test_unknown_extension_and_object(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "plot", "durations", str(synthetic), "-o", str(tmp_path / "d.jpg"))
    assert code == 1 and "unknown output extension '.jpg'" in err and ".png, .svg" in err
    assert not (tmp_path / "d.jpg").exists()
    code, _, err = run(
        capsys, "plot", "placements", str(synthetic), "--objects", "teapot", "-o", str(tmp_path / "p.png")
    )
    assert code == 1 and "unknown object 'teapot'" in err


def test_plot_sweep_from_source_and_train_json(
    synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(
        capsys,
        "plot",
        "sweep",
        str(synthetic),
        "--range",
        "0.1:0.5:0.1",
        "--chosen",
        "0.2",
        "-o",
        str(tmp_path / "s.png"),
        "--dpi",
        "40",
        "--json",
    )
    assert code == 0
    direct = json.loads(out)
    assert direct["chosen_row"]["min_support"] == 0.2
    code, out, _ = run(capsys, "train", str(synthetic), "--sweep", "0.1:0.5:0.1", "--json")
    assert code == 0
    (tmp_path / "sweep.json").write_text(out)
    code, out, _ = run(
        capsys,
        "plot",
        "sweep",
        str(tmp_path / "sweep.json"),
        "--chosen",
        "0.2",
        "-o",
        str(tmp_path / "s2.svg"),
        "--json",
    )
    assert code == 0
    assert json.loads(out)["rows"] == direct["rows"]
    assert_svg_not_blank(tmp_path / "s2.svg")


def test_plot_chain_dot_and_model(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = make_model(synthetic, tmp_path / "model.json")
    code, out, _ = run(capsys, "plot", "chain", str(model), "-o", str(tmp_path / "c.dot"), "--json")
    assert code == 0
    doc = json.loads(out)
    chain = load_model(model).chain
    assert doc["all_transitions"] == chain.n_transitions
    assert doc["transitions"] <= chain.n_transitions  # pruned to each state's strongest by default
    assert (tmp_path / "c.dot").read_text().startswith("digraph")
    code, out, _ = run(
        capsys, "plot", "chain", str(model), "-o", str(tmp_path / "all.dot"), "--json", "--top-k", "0",
        "--min-probability", "0",
    )  # fmt: skip
    full = json.loads(out)
    assert full["transitions"] == chain.n_transitions and full["pruning"] is None
    code, out, _ = run(
        capsys, "plot", "chain", str(synthetic), "--min-support", "0.2", "-o", str(tmp_path / "t.dot"), "--json"
    )
    assert code == 0 and json.loads(out)["layers"][0] == ["<start>"]


def test_plot_chain_without_graphviz(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    code, _, err = run(capsys, "plot", "chain", "-o", str(tmp_path / "c.svg"))
    assert code == 1 and "apt-get install graphviz" in err
    code, _, _ = run(capsys, "plot", "chain", "-o", str(tmp_path / "c.dot"))
    assert code == 0 and (tmp_path / "c.dot").exists()


@needs_dot
def test_plot_chain_default_model_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "plot", "chain", "-o", str(tmp_path / "c.png"))
    assert code == 0 and "states" in out
    assert_png_not_blank(tmp_path / "c.png")


def test_plot_study(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = make_model(synthetic, tmp_path / "model.json")
    store = make_study(tmp_path / "study.db", synthetic, model, trials=3)
    answered = {"human": 0, "computer": 0}
    for i in range(5):
        handout = store.next_trial(f"person-{i}")
        judgement = "human" if i % 2 else "computer"
        store.answer(handout.trial_id, judgement, participant=f"person-{i}")
        answered[judgement] += 1
    code, out, _ = run(
        capsys, "plot", "study", str(tmp_path / "study.db"), "-o", str(tmp_path / "st.png"), "--dpi", "40", "--json"
    )
    assert code == 0
    doc = json.loads(out)
    assert sum(c["human"] for c in doc["conditions"].values()) == answered["human"]
    assert sum(c["n"] for c in doc["conditions"].values()) == 5
    for c in doc["conditions"].values():
        if c["n"]:
            assert c["human_pct"] == pytest.approx(100 * c["human"] / c["n"])
            lo, hi = c["human_ci95_pct"]
            assert 0 <= lo <= c["human_pct"] <= hi <= 100
    assert_png_not_blank(tmp_path / "st.png")


@pytest.mark.realdata
def test_plot_real_placements_three(boxed_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "plot",
        "placements",
        str(boxed_root),
        "--objects",
        "strawberry,pudding box,bleach cleanser",
        "-o",
        str(tmp_path / "p.png"),
        "--dpi",
        "40",
        "--json",
    )
    assert code == 0
    doc = json.loads(out)["objects"]
    assert list(doc) == ["012 strawberry", "008 pudding box", "021 bleach cleanser"]
    assert all(np.isfinite(v["mean_m"]["x"]) for v in doc.values())
    assert_png_not_blank(tmp_path / "p.png")


# --- the output's folder -------------------------------------------------------------------------------

OUTPUT_COMMANDS = {
    "durations": lambda data, out: ["plot", "durations", str(data), "-o", str(out)],
    "chain": lambda data, out: ["plot", "chain", str(data), "--min-support", "0.2", "-o", str(out.with_suffix(".dot"))],
    "report": lambda data, out: ["report", str(data), "-o", str(out.with_suffix(".html"))],
}


@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS))
def test_missing_output_folder_is_an_error(
    command: str, synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "nonexistent" / "dir"
    code, out, err = run(capsys, *OUTPUT_COMMANDS[command](synthetic, folder / "x.png"))
    assert code == 1, err
    assert f"folder '{folder}' does not exist" in err and "wrote" not in out
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "nonexistent").exists()  # no folder was made


@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS))
def test_output_folder_that_is_a_file(
    command: str, synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    somefile = tmp_path / "somefile"
    somefile.write_text("not a folder")
    for out in (somefile / "x.png", somefile / "deeper" / "x.png"):
        code, _, err = run(capsys, *OUTPUT_COMMANDS[command](synthetic, out))
        assert code == 1, err
        assert f"'{somefile}' is a file, not a folder" in err and "internal error" not in err
        assert len(err.strip().splitlines()) == 1
    assert somefile.read_text() == "not a folder"


def test_output_that_is_a_folder(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "looks-like.png"
    folder.mkdir()
    code, _, err = run(capsys, "plot", "durations", str(synthetic), "-o", str(folder))
    assert code == 1 and "is a folder, not a file" in err and "internal error" not in err


def test_display_save_does_not_create_folders(tmp_path: Path) -> None:
    from packseq.errors import InputError
    from packseq.plots import DurationsDisplay

    display = DurationsDisplay.from_durations([50.0, 70.0, 90.0], [5, 6, 8])
    with pytest.raises(InputError, match="does not exist"):
        display.save(tmp_path / "new" / "d.png", dpi=20)
    assert not (tmp_path / "new").exists()
    assert display.save(tmp_path / "d.png", dpi=20) == tmp_path / "d.png"
    assert_png_not_blank(tmp_path / "d.png", min_colours=5)
