"""The schedule: conditions exactly balanced in blocks, scenes balanced across conditions, spaced out."""

from __future__ import annotations

import random
from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from packseq.study.errors import StudyConfigError
from packseq.study.schedule import make_schedule, parse_condition, parse_conditions

SCENES = [f"p{p}_s{s}" for p in range(1, 30) for s in range(1, 8)]  # 203 scene names


def test_parse_thesis_conditions() -> None:
    real, rand, beam_n, beam_3 = parse_conditions("real,random,beam-n,beam-3")
    assert (real.kind, rand.kind) == ("real", "random")
    assert (beam_n.kind, beam_n.method, beam_n.max_length) == ("planner", "beam", None)
    assert (beam_3.kind, beam_3.method, beam_3.max_length) == ("planner", "beam", 3)


def test_parse_other_methods() -> None:
    assert parse_condition("greedy").max_length is None
    assert parse_condition("Sample-2").name == "sample-2"
    assert parse_condition("plackett-luce", ["beam", "plackett-luce"]).method == "plackett-luce"
    assert parse_condition("position-4", ["position"]).max_length == 4


@pytest.mark.parametrize("bad", ["beam-0", "3beam", "", "beam--3", "beam 3"])
def test_parse_rejects_malformed(bad: str) -> None:
    with pytest.raises(StudyConfigError):
        parse_conditions(bad)


def test_parse_checks_methods_when_given() -> None:
    with pytest.raises(StudyConfigError, match="one of beam, greedy"):
        parse_condition("bean-3", ["beam", "greedy"])
    with pytest.raises(StudyConfigError):
        parse_condition("beam-x", ["beam", "greedy"])


def test_parse_rejects_repeats() -> None:
    with pytest.raises(StudyConfigError, match="twice"):
        parse_conditions("real,beam-3,REAL")


def check_schedule(conditions: list[str], n: int, seed: int) -> None:
    c = len(conditions)
    schedule = make_schedule(SCENES, conditions, n, random.Random(seed))
    trials = schedule.trials
    assert [t.position for t in trials] == list(range(n * c))
    # every block holds every condition exactly once, blocks in order
    for block in range(n):
        chunk = trials[block * c : (block + 1) * c]
        assert {t.block for t in chunk} == {block}
        assert sorted(t.condition for t in chunk) == sorted(conditions)
        assert len({t.scene for t in chunk}) == c  # different object sets within a block
    # at any prefix the condition counts differ by at most one
    seen: Counter[str] = Counter()
    for t in trials:
        seen[t.condition] += 1
        assert max(seen.values()) - min(seen[x] for x in conditions) <= 1
    # a condition never sees the same scene twice (there are scenes enough)
    for cond in conditions:
        scenes = [t.scene for t in trials if t.condition == cond]
        assert len(set(scenes)) == len(scenes)
    if n % c == 0:
        assert schedule.scene_balanced
        reference = sorted(t.scene for t in trials if t.condition == conditions[0])
        for cond in conditions[1:]:
            assert sorted(t.scene for t in trials if t.condition == cond) == reference
    else:
        assert not schedule.scene_balanced
    # the same scene never comes back in the next block when there are at least two squares
    if -(-n // c) >= 2:
        for a, b in zip(range(n - 1), range(1, n), strict=True):
            assert not {t.scene for t in trials if t.block == a} & {t.scene for t in trials if t.block == b}


@pytest.mark.parametrize(("conditions", "n"), [(["real", "random", "beam-n", "beam-3"], 24), (["a", "b"], 7)])
def test_schedule_balance(conditions: list[str], n: int) -> None:
    check_schedule(conditions, n, seed=1)


@settings(max_examples=60, deadline=None)
@given(c=st.integers(1, 6), n=st.integers(1, 25), seed=st.integers(0, 2**31))
def test_schedule_balance_property(c: int, n: int, seed: int) -> None:
    check_schedule([f"c{i}" for i in range(c)], n, seed)


def test_condition_order_within_blocks_is_randomised() -> None:
    schedule = make_schedule(SCENES, ["a", "b", "c", "d"], 40, random.Random(0))
    firsts = Counter(schedule.trials[b * 4].condition for b in range(40))
    assert len(firsts) == 4  # every condition sometimes comes first
    assert max(firsts.values()) < 25


def test_schedule_is_reproducible() -> None:
    one = make_schedule(SCENES, ["a", "b", "c"], 9, random.Random(42))
    two = make_schedule(SCENES, ["a", "b", "c"], 9, random.Random(42))
    other = make_schedule(SCENES, ["a", "b", "c"], 9, random.Random(43))
    assert one == two
    assert one != other


def test_few_scenes_are_reused_and_flagged() -> None:
    schedule = make_schedule(["s1", "s2", "s3"], ["a", "b"], 4, random.Random(0))
    assert schedule.scenes_reused
    assert len(schedule.trials) == 8
    assert not make_schedule(SCENES, ["a", "b"], 4, random.Random(0)).scenes_reused


def test_schedule_rejects_bad_sizes() -> None:
    with pytest.raises(StudyConfigError):
        make_schedule(SCENES, ["a"], 0, random.Random(0))
    with pytest.raises(StudyConfigError):
        make_schedule([], ["a"], 3, random.Random(0))
    with pytest.raises(StudyConfigError):
        make_schedule(SCENES, [], 3, random.Random(0))
