"""``packseq study ...`` end to end through the CLI entry point."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.study import StudyStore
from tests.fixtures.study_support import make_dataset


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def create(capsys: pytest.CaptureFixture[str], db: Path, data: tuple[Path, Path], *extra: str) -> dict:
    code, out, err = run(
        capsys,
        "study",
        "create",
        str(db),
        "--scenes",
        str(data[0]),
        "--trials",
        "4",
        "--model",
        str(data[1]),
        "--seed",
        "3",
        "--json",
        *extra,
    )
    assert code == 0, err
    return json.loads(out)


def test_full_cycle(tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "turing.db"
    created = create(capsys, db, data)
    assert created["trials"] == 16 and created["study"]["id"] == "turing"
    assert [c["name"] for c in created["study"]["conditions"]] == ["real", "random", "beam-n", "beam-3"]

    code, out, _ = run(capsys, "study", "next", str(db), "--participant", "P1", "--json")
    handed = json.loads(out)
    assert code == 0 and {"trial_id", "objects", "order"} <= set(handed) and "condition" not in handed
    code, out, _ = run(capsys, "study", "next", str(db), "--participant", "P1", "--json", "--reveal")
    revealed = json.loads(out)
    assert revealed["trial_id"] == handed["trial_id"]
    assert revealed["condition"] in {"real", "random", "beam-n", "beam-3"}

    trial = str(handed["trial_id"])
    code, out, _ = run(capsys, "study", "answer", str(db), trial, "human", "--participant", "P1")
    assert code == 0 and f"recorded: trial {trial} = human" in out
    code, _, err = run(capsys, "study", "answer", str(db), trial, "computer", "-p", "P1")
    assert code == 1 and "already answered" in err and err.count("\n") == 1
    code, out, _ = run(capsys, "study", "answer", str(db), trial, "computer", "--amend", "-p", "P1", "--json")
    assert code == 0 and json.loads(out)["revision"] == 2

    code, _, err = run(capsys, "study", "answer", str(db), "999", "human")
    assert code == 1 and "unknown trial 999" in err
    code, _, err = run(capsys, "study", "answer", str(db), trial, "maybe")
    assert code == 2  # typer's usage error for a value outside human|computer

    code, out, _ = run(capsys, "study", "status", str(db), "--json")
    status = json.loads(out)
    assert status["answered"] == 1 and status["amendments"] == 1 and status["study"]["seed"] == 3

    code, out, _ = run(capsys, "study", "report", str(db), "--json")
    report = json.loads(out)
    judged = report["conditions"][revealed["condition"]]
    assert (judged["human"], judged["computer"], judged["n"]) == (0, 1, 1)
    assert set(report) >= {"conditions", "comparisons"}

    code, out, _ = run(capsys, "study", "report", str(db))
    assert code == 0 and "human generated" in out

    code, out, _ = run(capsys, "study", "export", str(db))
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 16 and rows[0]["trial_id"] == trial and rows[0]["judgement"] == "computer"
    out_file = tmp_path / "export.json"
    assert run(capsys, "study", "export", str(db), "--format", "json", "-o", str(out_file))[0] == 0
    assert json.loads(out_file.read_text())["audit"][0]["judgement"] == "human"


def test_report_with_the_thesis_counts(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """A study answered like the thesis's Beam-3 (15/17) and Beam-N (8/16) reports what stats compare does."""
    db = tmp_path / "thesis.db"
    code, _, err = run(
        capsys,
        "study",
        "create",
        str(db),
        "--scenes",
        str(data[0]),
        "--conditions",
        "beam-3,beam-n",
        "--trials",
        "17",
        "--model",
        str(data[1]),
        "--seed",
        "1",
    )
    assert code == 0, err
    store = StudyStore(db)
    wanted = {"beam-3": ["human"] * 15 + ["computer"] * 2, "beam-n": ["human"] * 8 + ["computer"] * 8}
    for i in range(34):  # one participant per trial; the one surplus Beam-N trial stays unanswered
        handed = store.next_trial(f"P{i}")
        condition = store.trial(handed.trial_id)["condition"]
        if wanted[condition]:
            store.answer(handed.trial_id, wanted[condition].pop(), participant=f"P{i}")
    assert not wanted["beam-3"] and not wanted["beam-n"]
    code, out, _ = run(
        capsys, "study", "report", str(db), "--pair", "beam-3:beam-n", "--alternative", "greater", "--json"
    )
    (comparison,) = json.loads(out)["comparisons"]
    code, out, _ = run(capsys, "stats", "compare", "15/17", "8/16", "--alternative", "greater", "--json")
    direct = json.loads(out)
    for key in ("z_p", "fisher_p", "boschloo_p", "cohens_h", "power", "n_for_80_power"):
        assert comparison[key] == pytest.approx(direct[key])


def test_create_errors(tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "e.db"
    create(capsys, db, data)
    code, _, err = run(capsys, "study", "create", str(db), "--scenes", str(data[0]), "--trials", "2")
    assert code == 1 and "already exists" in err
    bad = [
        (["--conditions", "real,bean-3", "--trials", "2"], "bean-3"),
        (["--trials", "0"], "at least 1"),
        (["--name", "bad name!", "--trials", "2"], "study id"),
    ]
    for extra, message in bad:
        args = ["study", "create", str(tmp_path / "n.db"), "--scenes", str(data[0]), "--model", str(data[1])]
        code, _, err = run(capsys, *args, *extra)
        assert code == 1 and message in err, err
        assert not (tmp_path / "n.db").exists()
    code, _, err = run(capsys, "study", "next", str(tmp_path / "absent.db"))
    assert code == 1 and "no study database" in err


def test_next_when_done(tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "d.db"
    code, _, _ = run(
        capsys, "study", "create", str(db), "--scenes", str(data[0]), "--conditions", "real", "--trials", "1"
    )
    assert code == 0
    code, out, _ = run(capsys, "study", "next", str(db))
    assert "trial 1" in out and "record with: packseq study answer" in out
    run(capsys, "study", "answer", str(db), "1", "human")
    code, out, _ = run(capsys, "study", "next", str(db))
    assert code == 0 and "all 1 trials are answered" in out


def test_create_writes_no_stray_line_to_stderr(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--scenes", str(data[0]), "--trials", "4", "--model", str(data[1]), "--seed", "3"]
    code, out, err = run(capsys, "study", "create", str(tmp_path / "a.db"), *args)
    assert code == 0 and "created study" in out
    assert err == ""  # not a terminal: no (transient) progress bar, so not even an empty line


def test_answer_without_participant_for_a_handed_trial(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "p.db"
    create(capsys, db, data)
    code, out, _ = run(capsys, "study", "next", str(db), "--participant", "P08")
    assert code == 0
    trial = out.split()[1]
    # the hint is the command to type, participant included
    assert f"record with: packseq study answer {db} {trial} human|computer --participant P08" in out
    code, out, err = run(capsys, "study", "answer", str(db), trial, "human")
    assert code == 1 and out == "" and err.count("\n") == 1
    assert err.startswith(f"error: trial {trial} was handed to participant P08; repeat with --participant P08")
    assert StudyStore(db).trial(int(trial))["judgement"] is None
    code, out, _ = run(capsys, "study", "answer", str(db), trial, "human", "--participant", "P08")
    assert code == 0 and f"recorded: trial {trial} = human" in out
    # an anonymous hand-out needs no participant, and its hint names none
    code, out, _ = run(capsys, "study", "next", str(db))
    assert "human|computer\n" in out and "--participant" not in out


def test_create_lists_every_skipped_scene(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tests.fixtures.factories import write_scene

    dataset = make_dataset(tmp_path / "Dataset")
    write_scene(dataset, 9, 1, broken="truncated_json")
    write_scene(dataset, 9, 2, order=["013 apple"])  # loads, but one object is no order to judge
    (dataset / "notes").mkdir()
    args = ["--scenes", str(dataset), "--conditions", "real,random", "--trials", "2", "--seed", "1"]
    code, out, err = run(capsys, "study", "create", str(tmp_path / "a.db"), *args)
    assert code == 0 and "created study" in out
    warnings = err.splitlines()
    assert len(warnings) == 3 and all(line.startswith("warning: skipped scene ") for line in warnings)
    assert {line.split()[3].rstrip(":") for line in warnings} == {"p9_s1", "p9_s2", "notes"}
    assert "1 packed object(s); a trial needs at least 2" in err
    code, out, err = run(capsys, "study", "create", str(tmp_path / "b.db"), *args, "--json")
    assert code == 0 and err == ""
    skipped = json.loads(out)["skipped"]
    assert {s["scene"] for s in skipped} == {"p9_s1", "p9_s2", "notes"} and all(s["reason"] for s in skipped)
    assert StudyStore(tmp_path / "b.db").info.config["scenes_skipped"] == skipped


def test_create_with_no_usable_scene_says_why(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tests.fixtures.factories import write_scene

    write_scene(tmp_path / "bad", 1, 1, broken="truncated_json")
    write_scene(tmp_path / "bad", 1, 2, order=["013 apple"])
    code, out, err = run(
        capsys,
        "study",
        "create",
        str(tmp_path / "c.db"),
        "--scenes",
        str(tmp_path / "bad"),
        "--conditions",
        "real",
        "--trials",
        "1",
    )
    assert code == 1 and out == "" and err.count("\n") == 1
    assert "no scene has at least 2 packed objects" in err and "p1_s1: " in err and "p1_s2: 1 packed object" in err
    assert not (tmp_path / "c.db").exists()


def test_release_json(tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "r.db"
    create(capsys, db, data)
    trial = json.loads(run(capsys, "study", "next", str(db), "-p", "P08", "--json")[1])["trial_id"]
    code, out, _ = run(capsys, "study", "release", str(db), str(trial), "--json")
    assert code == 0 and json.loads(out) == {"trial_id": trial, "released": True, "previous": "P08"}
    assert StudyStore(db).trial(trial)["handed_to"] is None
    code, out, err = run(capsys, "study", "release", str(db), str(trial), "--json")
    assert code == 1 and out == "" and "not handed out" in err
    trial = json.loads(run(capsys, "study", "next", str(db), "--json")[1])["trial_id"]
    code, out, _ = run(capsys, "study", "release", str(db), str(trial))
    assert code == 0 and out == f"released trial {trial}\n"


def _rendered(counts: dict, width: int) -> str:
    from rich.console import Console

    from packseq.cli.study import _report_tables
    from packseq.study.report import report_from_counts

    report = {**report_from_counts(counts, alternative="greater"), "study_id": "turing", "answered": 96, "trials": 96}
    console = Console(width=width, record=True)
    for table in _report_tables(report, width):
        console.print(table)
    text = console.export_text()
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= width
    return text


FULL = ("z p", "Fisher p", "Boschloo p", "Holm p", "post-hoc power", "n for 80%")


def test_report_tables_fit_80_columns_with_every_header_word() -> None:
    thesis = {
        "real": {"human": 26, "computer": 7},
        "random": {"human": 2, "computer": 28},
        "beam-n": {"human": 8, "computer": 8},
        "beam-3": {"human": 15, "computer": 2},
    }
    text = _rendered(thesis, 80)
    words = set(text.split())
    for header in ("sequence type", "human generated", "computer generated", "number of evaluations", *FULL):
        assert set(header.split()) <= words, header
    assert "beam-3" in words and "4.37e-09" in words  # the real-vs-random z-test p is shown


def test_report_with_long_condition_names_drops_columns_not_letters() -> None:
    long = {
        "plackett-luce-n": {"human": 8, "computer": 8},
        "precedence-3": {"human": 10, "computer": 3},
        "real": {"human": 26, "computer": 7},
    }
    text = _rendered(long, 80)
    words = set(text.split())
    assert {"plackett-luce-n", "precedence-3", "Boschloo", "Holm", "power"} <= words
    header = next(line for line in text.splitlines() if line.startswith("A "))
    assert "Holm" in header and "Fisher" not in header and "z p" not in header
    assert "Fisher p: --json or packseq stats compare" in " ".join(text.split())  # says where the rest is
    wide = set(_rendered(long, 120).split())
    assert {"Fisher", "z"} <= wide


@pytest.mark.parametrize("participant", ['=HYPERLINK("http://x","y")', "@SUM(A1)", "+1+1", "-2+3", "\tx"])
def test_csv_export_neutralises_formula_cells(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str], participant: str
) -> None:
    from tests.fixtures.study_support import make_study

    db = tmp_path / "s.db"
    store = make_study(db, *data)
    handout = store.next_trial(participant)
    store.answer(handout.trial_id, "human", participant=participant)
    code, out, _ = run(capsys, "study", "export", str(db))
    assert code == 0
    cells = [row["participant"] for row in csv.DictReader(io.StringIO(out)) if row["participant"]]
    assert cells == ["'" + participant]  # shown as text by a spreadsheet, the value readable after the quote
    stored = next(t for t in StudyStore(db).export()["trials"] if t["trial_id"] == handout.trial_id)
    assert stored["participant"] == participant  # the database and the JSON export keep it as given
