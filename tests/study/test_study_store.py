"""The study store: creation, orders per condition, hand-out semantics, answers, amendments, report."""

from __future__ import annotations

import sqlite3
from collections import Counter
from datetime import timedelta
from pathlib import Path

import pytest

from packseq.data import Dataset
from packseq.modelfile import load_model
from packseq.planning.planner import Planner
from packseq.study import StudyStore, build_report, create_study
from packseq.study.create import trial_seed
from packseq.study.errors import (
    AlreadyAnsweredError,
    HandedToOtherError,
    InvalidJudgementError,
    NotAStudyError,
    NotHandedOutError,
    StudyConfigError,
    StudyExistsError,
    StudyNotFoundError,
    UnknownStudyError,
    UnknownTrialError,
)
from packseq.study.store import utc_now
from tests.fixtures.study_support import make_study


@pytest.fixture
def store(tmp_path: Path, data: tuple[Path, Path]) -> StudyStore:
    return make_study(tmp_path / "study.db", *data)


def test_create_records_configuration_and_provenance(store: StudyStore, data: tuple[Path, Path]) -> None:
    info = store.info
    assert info.id == "study"
    assert info.condition_names == ["real", "random", "beam-n", "beam-3"]
    assert info.trials_per_condition == 4 and info.seed == 7
    assert info.model is not None
    assert info.model["file"] == str(data[1].resolve())
    assert len(info.model["sha256"]) == 64
    assert info.model["provenance"]["source"] == "synthetic test data"
    assert info.config["scene_balanced"] is True
    assert store.status()["trials"] == 16
    with sqlite3.connect(store.path) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_orders_follow_their_condition(store: StudyStore, data: tuple[Path, Path]) -> None:
    dataset = Dataset.open(data[0])
    model = load_model(data[1])
    trials = store.export()["trials"]
    assert Counter(t["condition"] for t in trials) == {"real": 4, "random": 4, "beam-n": 4, "beam-3": 4}
    for t in trials:
        scene = dataset[t["scene"]]
        assert t["objects"] == sorted(scene.order)
        assert Counter(t["order"]) == Counter(t["objects"])  # every object shown exactly once
        if t["condition"] == "real":
            assert t["order"] == list(scene.order)
        elif t["condition"] == "beam-n":
            plan = Planner(model, method="beam", max_length=None).plan(t["objects"])
            assert t["order"] == plan.plan
        elif t["condition"] == "beam-3":
            plan = Planner(model, method="beam", max_length=3).plan(t["objects"])
            assert t["order"] == plan.plan
            assert all(len(chunk) <= 3 for chunk in t["detail"]["chunks"])
        else:
            assert t["detail"]["seed"] == trial_seed(7, t["position"])


def test_same_seed_same_study(tmp_path: Path, data: tuple[Path, Path]) -> None:
    one = make_study(tmp_path / "a.db", *data, seed=11).export()["trials"]
    two = make_study(tmp_path / "b.db", *data, seed=11).export()["trials"]
    three = make_study(tmp_path / "c.db", *data, seed=12).export()["trials"]
    strip = ("handed_at", "handed_to")
    assert [{k: v for k, v in t.items() if k not in strip} for t in one] == [
        {k: v for k, v in t.items() if k not in strip} for t in two
    ]
    assert [t["order"] for t in one] != [t["order"] for t in three]


def test_other_methods_as_conditions(tmp_path: Path, data: tuple[Path, Path]) -> None:
    store = make_study(tmp_path / "m.db", *data, conditions="greedy,sample-2,position-3", trials=3)
    model = load_model(data[1])
    for t in store.export()["trials"]:
        assert Counter(t["order"]) == Counter(t["objects"])
        if t["condition"] == "greedy":
            assert t["order"] == Planner(model, method="greedy", max_length=None).plan(t["objects"]).plan
        if t["condition"] == "sample-2":
            seed = trial_seed(7, t["position"])
            expected = Planner(model, method="sample", max_length=2, seed=seed).plan(t["objects"]).plan
            assert t["order"] == expected


def test_create_refuses_unknown_method_and_existing_file(tmp_path: Path, data: tuple[Path, Path]) -> None:
    with pytest.raises(StudyConfigError, match="bean"):
        make_study(tmp_path / "x.db", *data, conditions="real,bean-3")
    assert not (tmp_path / "x.db").exists()
    make_study(tmp_path / "y.db", *data)
    with pytest.raises(StudyExistsError):
        make_study(tmp_path / "y.db", *data)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # no temporary file left behind


def test_real_and_random_need_no_model(tmp_path: Path, data: tuple[Path, Path]) -> None:
    store = create_study(
        tmp_path / "r.db", scenes=data[0], conditions="real,random", trials_per_condition=2, model=tmp_path / "none"
    )
    assert store.info.model is None


def test_open_errors(tmp_path: Path) -> None:
    with pytest.raises(StudyNotFoundError, match="no study database"):
        StudyStore(tmp_path / "missing.db")
    assert not (tmp_path / "missing.db").exists()  # opening never creates a file
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(NotAStudyError):
        StudyStore(junk)
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE x (a)")
    with pytest.raises(NotAStudyError):
        StudyStore(other)


def test_next_resumes_until_answered(store: StudyStore) -> None:
    first = store.next_trial("P1")
    assert first.trial_id == 1 and not first.resumed and first.remaining == 16
    again = store.next_trial("P1")
    assert again.trial_id == 1 and again.resumed
    other = store.next_trial("P2")
    assert other.trial_id == 2
    store.answer(1, "human", participant="P1")
    assert store.next_trial("P1").trial_id == 3
    assert "condition" not in first.to_dict()
    assert first.to_dict(reveal=True)["condition"] == store.trial(1)["condition"]


def test_answers_and_refusals(store: StudyStore) -> None:
    with pytest.raises(NotHandedOutError):
        store.answer(1, "human")
    with pytest.raises(UnknownTrialError, match=r"1\.\.16"):
        store.answer(99, "human")
    handed = store.next_trial("P1")
    with pytest.raises(InvalidJudgementError):
        store.answer(handed.trial_id, "robot")
    with pytest.raises(HandedToOtherError):
        store.answer(handed.trial_id, "human", participant="P2")
    answer = store.answer(handed.trial_id, " Human ", participant="P1")
    assert (answer.judgement, answer.participant, answer.revision, answer.amended) == ("human", "P1", 1, False)
    with pytest.raises(AlreadyAnsweredError, match="--amend"):
        store.answer(handed.trial_id, "computer", participant="P1")
    assert store.trial(handed.trial_id)["judgement"] == "human"


def test_amend_keeps_the_earlier_answer(store: StudyStore) -> None:
    trial = store.next_trial("P1").trial_id
    store.answer(trial, "human", participant="P1")
    amended = store.answer(trial, "computer", participant="P1", amend=True)
    assert amended.amended and amended.revision == 2 and amended.participant == "P1"
    store.answer(trial, "human", participant="P1", amend=True)
    export = store.export()
    assert export["trials"][0]["judgement"] == "human" and export["trials"][0]["revision"] == 3
    audit = export["audit"]
    assert [(a["judgement"], a["revision"], a["superseded_by"]) for a in audit] == [
        ("human", 1, "computer"),
        ("computer", 2, "human"),
    ]
    assert store.status()["amendments"] == 2
    assert store.counts()[store.trial(trial)["condition"]]["human"] == 1  # counted once, as the latest answer


def test_an_answer_naming_nobody_is_refused_for_a_trial_handed_to_a_participant(store: StudyStore) -> None:
    held = store.next_trial("P08").trial_id
    message = f"trial {held} was handed to participant P08; repeat with --participant P08"
    with pytest.raises(HandedToOtherError, match=message):
        store.answer(held, "human")
    assert store.trial(held)["judgement"] is None
    assert store.answer(held, "human", participant="P08").participant == "P08"
    with pytest.raises(HandedToOtherError, match=message):  # an amendment must name the participant too
        store.answer(held, "computer", amend=True)
    assert store.trial(held)["judgement"] == "human"


def test_anonymous_handout_needs_no_participant(store: StudyStore) -> None:
    trial = store.next_trial().trial_id
    assert store.answer(trial, "human").participant is None


def test_anonymous_handout_accepts_a_named_answer(store: StudyStore) -> None:
    trial = store.next_trial().trial_id
    assert store.next_trial().trial_id == trial  # the anonymous experimenter resumes too
    assert store.answer(trial, "computer", participant="P9").participant == "P9"


def test_lease_expiry_reclaims_and_logs(store: StudyStore) -> None:
    held = store.next_trial("P1").trial_id
    assert store.next_trial("P2").trial_id != held
    later = utc_now() + timedelta(minutes=store.info.lease_minutes + 1)
    reclaimed = store.next_trial("P3", now=later)
    assert reclaimed.trial_id == held
    with pytest.raises(HandedToOtherError):  # P1 came back too late; P3 holds it now
        store.answer(held, "human", participant="P1")
    store.answer(held, "human", participant="P3")
    reasons = [(h["trial_id"], h["participant"], h["reason"], h["previous"]) for h in store.export()["handouts"]]
    assert (held, "P3", "reclaimed", "P1") in reasons


def test_release(store: StudyStore) -> None:
    trial = store.next_trial("P1").trial_id
    store.release(trial)
    assert store.next_trial("P2").trial_id == trial
    with pytest.raises(NotHandedOutError):
        store.release(5)
    store.answer(trial, "human", participant="P2")
    with pytest.raises(AlreadyAnsweredError):
        store.release(trial)


def test_done_and_waiting(tmp_path: Path, data: tuple[Path, Path]) -> None:
    store = make_study(tmp_path / "small.db", *data, conditions="real,random", trials=1)
    a, b = store.next_trial("A"), store.next_trial("B")
    waiting = store.next_trial("C")
    assert waiting.trial_id is None and not waiting.done and waiting.remaining == 2
    store.answer(a.trial_id, "human", participant="A")
    store.answer(b.trial_id, "computer", participant="B")
    done = store.next_trial("C")
    assert done.trial_id is None and done.done and done.remaining == 0 and done.total == 2


def test_check_study(store: StudyStore) -> None:
    store.check_study("study")
    with pytest.raises(UnknownStudyError):
        store.check_study("other")


def test_report_counts_answers(store: StudyStore) -> None:
    truth: Counter[tuple[str, str]] = Counter()
    for i in range(16):
        handed = store.next_trial("P")
        judgement = "human" if i % 3 else "computer"
        store.answer(handed.trial_id, judgement, participant="P")
        truth[(store.trial(handed.trial_id)["condition"], judgement)] += 1
    report = build_report(store, alternative="greater", pairs=["beam-3:beam-n"])
    for name, entry in report["conditions"].items():
        assert entry["human"] == truth[(name, "human")]
        assert entry["computer"] == truth[(name, "computer")]
        assert entry["n"] == 4
    (comparison,) = report["comparisons"]
    assert (comparison["a"], comparison["b"], comparison["alternative"]) == ("beam-3", "beam-n", "greater")
    assert comparison["k1"] == truth[("beam-3", "human")]
    assert comparison["boschloo_p_holm"] == pytest.approx(comparison["boschloo_p"])
    assert len(build_report(store)["comparisons"]) == 6


@pytest.mark.realdata
def test_study_from_the_real_dataset_with_the_default_model(tmp_path: Path, boxed_root: Path) -> None:
    store = create_study(
        tmp_path / "boxed.db", scenes=boxed_root, conditions="real,random,beam-n,beam-3", trials_per_condition=4, seed=1
    )
    info = store.info
    assert info.model is not None and info.model["default"] is True and info.model["provenance"]
    assert info.config["scenes_eligible"] > 100
    dataset = Dataset.open(boxed_root, skip_invalid=True)
    model = load_model(None)
    for t in store.export()["trials"]:
        assert Counter(t["order"]) == Counter(t["objects"]) == Counter(dataset[t["scene"]].order)
        if t["condition"] == "real":
            assert t["order"] == list(dataset[t["scene"]].order)
        if t["condition"] == "beam-3":
            assert t["order"] == Planner(model, method="beam", max_length=3).plan(t["objects"]).plan
