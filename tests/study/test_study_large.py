"""A study far larger than the thesis's: the report answers (Boschloo's exact test gives way to its mid-p)."""

from __future__ import annotations

import json
import random
import sqlite3
from pathlib import Path

import pytest

from packseq import stats
from packseq.cli.main import main
from packseq.study import report_from_counts
from tests.fixtures.study_support import make_dataset, make_model, make_study


def test_report_from_counts_with_1500_answers_per_condition() -> None:
    counts = {
        "real": {"human": 900, "computer": 600},
        "random": {"human": 450, "computer": 1050},
        "beam-n": {"human": 700, "computer": 800},
        "beam-3": {"human": 760, "computer": 740},
    }
    report = report_from_counts(counts)
    assert len(report["comparisons"]) == 6
    for comparison in report["comparisons"]:
        assert comparison["boschloo_method"] == "mid-p"
        assert comparison["boschloo_p"] == pytest.approx(
            stats.fisher_mid_p(comparison["k1"], comparison["n1"], comparison["k2"], comparison["n2"])
        )
        assert comparison["boschloo_p"] <= comparison["boschloo_p_holm"] <= 1.0


def test_study_report_cli_on_a_database_with_1500_answers_per_condition(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dataset = make_dataset(tmp_path / "Dataset")
    store = make_study(
        tmp_path / "big.db",
        dataset,
        make_model(dataset, tmp_path / "model.json"),
        trials=1500,
        conditions="real,random",
    )
    rng = random.Random(5)
    with sqlite3.connect(store.path) as conn:  # answering 3,000 trials one request at a time is not the point
        ids = [row[0] for row in conn.execute("SELECT id FROM trials")]
        conn.executemany(
            "INSERT INTO answers (trial_id, judgement, participant, answered_at) VALUES (?, ?, 'p', ?)",
            [(i, rng.choice(["human", "computer"]), "2026-01-01T00:00:00Z") for i in ids],
        )
    assert main(["study", "report", str(store.path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    (comparison,) = report["comparisons"]
    assert comparison["n1"] == comparison["n2"] == 1500
    assert comparison["boschloo_method"] == "mid-p"
    assert main(["study", "report", str(store.path)]) == 0
    assert "mid-p" in capsys.readouterr().out
