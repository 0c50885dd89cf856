"""Random object sets for ``study create --object-sets random`` (issue 12, item 3)."""

from __future__ import annotations

import json
import random
from collections import Counter
from pathlib import Path

import pytest

from packseq.catalogue.attributes import load_attributes
from packseq.cli.main import main
from packseq.data import Dataset
from packseq.study import StudyStore
from packseq.study.errors import StudyConfigError
from packseq.study.objectsets import (
    box_volume_cm3,
    copy_limits,
    parse_volume_range,
    random_object_sets,
    volume_fraction,
)


def test_copy_limits_are_the_most_copies_on_one_table() -> None:
    assert copy_limits([["a", "a", "b"], ["a", "b", "b", "b"], ["c"]]) == {"a": 2, "b": 3, "c": 1}


def test_sets_fill_the_band_and_respect_copy_limits() -> None:
    table = load_attributes()
    limits = {o.name: 2 for o in table}
    limits["003 cracker box"] = 1
    sets = random_object_sets(200, limits=limits, volume=(0.7, 0.9), rng=random.Random(5))
    assert len({s.name for s in sets}) == 200
    fractions = []
    for s in sets:
        total = sum(table[o].volume for o in s.objects) / box_volume_cm3()
        assert 0.7 <= total <= 0.9 and s.volume_fraction == pytest.approx(total)
        assert all(Counter(s.objects)[o] <= limits[o] for o in s.objects)
        fractions.append(total)
    # the draws spread over the band instead of piling up just above its lower end
    assert sum(f > 0.8 for f in fractions) > 40
    assert sets == random_object_sets(200, limits=limits, volume=(0.7, 0.9), rng=random.Random(5))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0.9:0.7", "LOW <= HIGH"),
        ("0:0.5", "0 < LOW"),
        ("0.5:1.5", "HIGH <= 1"),
        ("nan:0.9", "0 < LOW"),
        ("0.7", "LOW:HIGH"),
        ("a:b", "numbers"),
    ],
)
def test_bad_ranges_are_refused(text: str, message: str) -> None:
    with pytest.raises(StudyConfigError, match=message):
        parse_volume_range(text)


def test_unreachable_band_is_refused() -> None:
    limits = {"003 cracker box": 1}  # one cracker box fills about 17% of the box
    with pytest.raises(StudyConfigError, match="fill only"):
        random_object_sets(1, limits=limits, volume=(0.7, 0.9), rng=random.Random(0))
    limits = {"003 cracker box": 3, "021 bleach cleanser": 3}
    with pytest.raises(StudyConfigError, match="no set"):
        random_object_sets(1, limits=limits, volume=(0.5, 0.51), rng=random.Random(0))


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_random_sets_and_export(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "random.db"
    code, out, err = run(
        capsys, "study", "create", str(db), "--scenes", str(data[0]), "--trials", "4", "--model", str(data[1]),
        "--object-sets", "random", "--volume", "0.75:0.85", "--seed", "2", "--json",
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["study"]["config"]["object_sets"] == "random"
    dataset = Dataset.open(data[0])
    limits = copy_limits([o.object for o in s.initial] for s in dataset)
    trials = StudyStore(db).export()["trials"]
    scenes = {s.name: s for s in dataset}
    for trial in trials:
        if trial["condition"] == "real":  # a human order exists only for a BoxED scene's set
            assert trial["scene"] in scenes and trial["order"] == list(scenes[trial["scene"]].order)
        else:
            assert trial["scene"].startswith("set-")
            assert 0.75 <= trial["detail"]["volume_fraction"] <= 0.85
            assert all(n <= limits[o] for o, n in Counter(trial["objects"]).items())
            assert sorted(trial["order"]) == sorted(trial["objects"])
    code, out, err = run(capsys, "study", "export", str(db))
    assert code == 0, err
    header, *rows = out.splitlines()
    column = header.split(",").index("volume_fraction")
    assert len(rows) == len(trials)
    assert all(0 < float(row.split(",")[column]) < 2 for row in rows)
    code, out, _ = run(capsys, "study", "export", str(db), "--json")
    assert all(t["volume_fraction"] is not None for t in json.loads(out)["trials"])


def test_default_sets_are_boxed_scenes_with_their_fraction(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "boxed.db"
    code, _, err = run(
        capsys, "study", "create", str(db), "--scenes", str(data[0]), "--trials", "2", "--conditions", "real,random"
    )
    assert code == 0, err
    code, out, _ = run(capsys, "study", "export", str(db), "--json")
    for trial in json.loads(out)["trials"]:
        assert not trial["scene"].startswith("set-")
        assert trial["volume_fraction"] == pytest.approx(volume_fraction(trial["objects"]), abs=1e-4)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--volume", "0.7:0.9"], "--volume applies only to --object-sets random"),
        (["--object-sets", "random", "--volume", "0.9:0.7"], "LOW <= HIGH"),
        (["--object-sets", "random", "--volume", "1:2"], "HIGH <= 1"),
        (["--object-sets", "random", "--volume", "x"], "LOW:HIGH"),
    ],
)
def test_cli_bad_volume_is_one_line(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    db = tmp_path / "bad.db"
    code, _, err = run(
        capsys, "study", "create", str(db), "--scenes", str(data[0]), "--trials", "2", "--conditions", "random", *extra
    )
    assert code == 1 and len(err.strip().splitlines()) == 1 and message in err and err.startswith("error:")
    assert not db.exists()


@pytest.mark.realdata
def test_random_sets_on_boxed(boxed_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "real.db"
    code, _, err = run(
        capsys, "study", "create", str(db), "--scenes", str(boxed_root), "--trials", "3", "--conditions",
        "real,random", "--object-sets", "random", "--seed", "1",
    )  # fmt: skip
    assert code == 0, err
    limits = copy_limits([o.object for o in s.initial] for s in Dataset.open(boxed_root, skip_invalid=True))
    for trial in StudyStore(db).export()["trials"]:
        if trial["condition"] == "random":
            assert 0.7 <= trial["detail"]["volume_fraction"] <= 0.9
            assert all(n <= limits[o] for o, n in Counter(trial["objects"]).items())
