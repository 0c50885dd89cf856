"""Nothing acknowledged is lost: writers killed with SIGKILL mid-stream, and many writers at once."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

from packseq.study import StudyStore
from packseq.study.errors import AlreadyAnsweredError
from tests.fixtures.study_support import make_study

# A writer that asks for trials and answers them as fast as it can, printing each trial id only after
# StudyStore.answer returned (i.e. after COMMIT): the acknowledgement the test holds the store to.
WRITER = """
import sys
from packseq.study import StudyStore

store = StudyStore(sys.argv[1])
who = sys.argv[2]
while True:
    handed = store.next_trial(who)
    if handed.trial_id is None:
        print("DONE", flush=True)
        break
    answer = store.answer(handed.trial_id, "human" if handed.trial_id % 2 else "computer", participant=who)
    print(answer.trial_id, flush=True)
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parents[2] / "src"), env.get("PYTHONPATH", "")])
    return env


def _answers(db: Path) -> dict[int, tuple[str, str | None]]:
    return {
        t["trial_id"]: (t["judgement"], t["participant"]) for t in StudyStore(db).export()["trials"] if t["judgement"]
    }


def test_sigkill_loses_no_acknowledged_answer(tmp_path: Path, data: tuple[Path, Path]) -> None:
    db = tmp_path / "kill.db"
    make_study(db, *data, conditions="real,random", trials=120)  # 240 trials
    rng = random.Random(5)
    acknowledged: list[int] = []
    kills = 0
    for round_ in range(4):
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(db), f"W{round_}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
        )
        assert proc.stdout is not None
        target = rng.randint(5, 25)
        finished = False
        for seen, line in enumerate(proc.stdout, start=1):
            if line.strip() == "DONE":
                finished = True
                break
            acknowledged.append(int(line))
            if seen >= target:
                # no pause: the writer is somewhere inside its next next()/answer() transaction
                proc.send_signal(signal.SIGKILL)
                kills += 1
                break
        proc.wait(timeout=30)
        if finished:
            break
        assert proc.returncode == -signal.SIGKILL, proc.stderr.read() if proc.stderr else ""
    assert kills >= 3
    answers = _answers(db)
    assert acknowledged, "the writer acknowledged nothing"
    missing = [t for t in acknowledged if t not in answers]
    assert not missing, f"acknowledged but not in the database: {missing}"
    for trial in acknowledged:
        assert answers[trial][0] == ("human" if trial % 2 else "computer")
    # the database is consistent after the kills and the study can go on
    store = StudyStore(db)
    handed = store.next_trial("after")
    assert handed.trial_id is not None and handed.trial_id not in answers


def test_sigkill_of_the_cli_loses_no_acknowledged_answer(tmp_path: Path, data: tuple[Path, Path]) -> None:
    db = tmp_path / "cli-kill.db"
    make_study(db, *data, conditions="real,random", trials=10)
    store = StudyStore(db)
    acknowledged, killed = [], 0
    for i, timeout in enumerate([0.15, 0.6, None]):  # kill at different moments; the last one runs out
        trial = store.next_trial(f"C{i}").trial_id
        argv = [
            sys.executable,
            "-m",
            "packseq.cli.main",
            "study",
            "answer",
            str(db),
            str(trial),
            "human",
            "-p",
            f"C{i}",
        ]
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        try:
            out, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            out, _ = proc.communicate()
            killed += 1
        if "recorded: trial" in out:
            acknowledged.append(trial)
    assert acknowledged and killed
    answers = _answers(db)
    assert [answers.get(t) for t in acknowledged] == [("human", f"C{t - 1}") for t in acknowledged]


def test_threads_hand_out_each_trial_once(tmp_path: Path, data: tuple[Path, Path]) -> None:
    db = tmp_path / "threads.db"
    make_study(db, *data, conditions="real,random,beam-n,beam-3", trials=10)  # 40 trials
    acks: dict[str, list[int]] = {}
    errors: list[BaseException] = []

    def experimenter(name: str) -> None:
        store = StudyStore(db)
        mine = acks.setdefault(name, [])
        try:
            while True:
                handed = store.next_trial(name)
                if handed.trial_id is None:
                    return
                mine.append(store.answer(handed.trial_id, "human", participant=name).trial_id)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=experimenter, args=(f"T{i}",)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors
    all_acks = [t for mine in acks.values() for t in mine]
    assert sorted(all_acks) == list(range(1, 41))  # every trial answered, none twice
    answers = _answers(db)
    for name, mine in acks.items():
        assert all(answers[t] == ("human", name) for t in mine)


def test_processes_write_concurrently(tmp_path: Path, data: tuple[Path, Path]) -> None:
    db = tmp_path / "procs.db"
    make_study(db, *data, conditions="real,random", trials=30)  # 60 trials
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", WRITER, str(db), f"P{i}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
        )
        for i in range(3)
    ]
    acked: Counter[int] = Counter()
    for i, proc in enumerate(procs):
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        lines = out.split()
        assert lines[-1] == "DONE"
        for trial in lines[:-1]:
            acked[int(trial)] += 1
            assert _answers(db)[int(trial)][1] == f"P{i}"
    assert sorted(acked) == list(range(1, 61)) and set(acked.values()) == {1}


def test_simultaneous_answers_to_one_trial(tmp_path: Path, data: tuple[Path, Path]) -> None:
    db = tmp_path / "race.db"
    make_study(db, *data, conditions="real,random", trials=4)
    store = StudyStore(db)
    trial = store.next_trial().trial_id
    barrier = threading.Barrier(8)
    outcomes: list[str] = []

    def answer(judgement: str) -> None:
        barrier.wait()
        try:
            StudyStore(db).answer(trial, judgement)
            outcomes.append("ok:" + judgement)
        except AlreadyAnsweredError:
            outcomes.append("refused")

    threads = [threading.Thread(target=answer, args=("human" if i % 2 else "computer",)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    winners = [o for o in outcomes if o.startswith("ok:")]
    assert len(winners) == 1 and outcomes.count("refused") == 7
    assert store.trial(trial)["judgement"] == winners[0][3:]
    assert store.export()["audit"] == []


def test_busy_timeout_waits_for_a_held_lock(tmp_path: Path, data: tuple[Path, Path]) -> None:
    import sqlite3

    db = tmp_path / "busy.db"
    make_study(db, *data, conditions="real,random", trials=2)
    store = StudyStore(db)
    trial = store.next_trial().trial_id
    blocker = sqlite3.connect(db, isolation_level=None, check_same_thread=False)
    blocker.execute("BEGIN IMMEDIATE")
    release = threading.Timer(0.5, lambda: blocker.execute("COMMIT"))
    release.start()
    start = time.monotonic()
    store.answer(trial, "human")  # waits for the lock instead of failing
    assert time.monotonic() - start >= 0.4
    release.join()
    blocker.close()
    assert store.trial(trial)["judgement"] == "human"
