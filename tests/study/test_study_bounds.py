"""Bounds that issue 19 asks for and that were already in place, checked once more: lease minutes finite,
positive and at most a year (library and CLI), and a trial count too large to schedule refused in one line."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.study.errors import StudyConfigError
from packseq.study.store import MAX_LEASE_MINUTES
from tests.fixtures.study_support import make_study


@pytest.mark.parametrize("minutes", [math.inf, 1e300, MAX_LEASE_MINUTES * 2, 0.0, -5.0, math.nan])
def test_lease_minutes_are_bounded_at_creation(tmp_path: Path, data: tuple[Path, Path], minutes: float) -> None:
    with pytest.raises(StudyConfigError, match="lease must be a number of minutes"):
        make_study(tmp_path / "s.db", *data, lease_minutes=minutes)


@pytest.mark.parametrize("minutes", [-5.0, math.inf, 0.0])
def test_lease_minutes_are_bounded_when_handing_out(tmp_path: Path, data: tuple[Path, Path], minutes: float) -> None:
    store = make_study(tmp_path / "s.db", *data)
    first = store.next_trial("A")
    with pytest.raises(StudyConfigError, match="lease must be a number of minutes"):
        store.next_trial("B", lease_minutes=minutes)  # -5 must not reclaim A's trial
    assert store.next_trial("A").trial_id == first.trial_id


@pytest.mark.parametrize("trials", [str(10**30), "100001"])
def test_study_create_refuses_a_huge_trial_count_in_one_line(
    tmp_path: Path, data: tuple[Path, Path], capsys: pytest.CaptureFixture[str], trials: str
) -> None:
    assert main(["study", "create", str(tmp_path / "s.db"), "--scenes", str(data[0]), "--trials", trials]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --trials") and "\n" not in err
    assert not (tmp_path / "s.db").exists()


@pytest.mark.parametrize("trials", [10**30, 100_001, 0])
def test_create_study_refuses_a_trial_count_it_cannot_schedule(
    tmp_path: Path, data: tuple[Path, Path], trials: int
) -> None:
    with pytest.raises(StudyConfigError, match="trials per condition must be from 1 to 100,000"):
        make_study(tmp_path / "s.db", *data, trials=trials)
