"""Decoders: the thesis's worked examples, the exact rules of Algorithm 4.1, and properties."""

from __future__ import annotations

from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from packseq.catalogue import START
from packseq.errors import InputError
from packseq.markov.chain import MarkovChain
from packseq.markov.decoding import (
    Query,
    beam_decode,
    beam_search,
    greedy,
    greedy_decode,
    random_order,
    sample,
    sequence_probability,
)

# Thesis §3.4, Table 3.3 and Figure 3.4: first step A 0.2, B 0.5, C 0.3; after B the best is C (0.4);
# after C the best is A (0.8).
SECTION_3_4 = MarkovChain.from_probabilities(
    {
        START: {"objA": 0.2, "objB": 0.5, "objC": 0.3},
        "objA": {"objA": 0.1, "objB": 0.6, "objC": 0.3},
        "objB": {"objA": 0.3, "objB": 0.3, "objC": 0.4},
        "objC": {"objA": 0.8, "objB": 0.1, "objC": 0.1},
    },
    states=[START, "objA", "objB", "objC"],
)
TABLE = ["objA", "objA", "objB", "objC"]  # two instances of objA


def test_section_3_4_beam_width_2_beats_greedy():
    g = greedy_decode(Query(SECTION_3_4, TABLE), max_length=2)
    assert g.sequence == ["objB", "objC"]
    assert g.probability == pytest.approx(0.2)
    b = beam_decode(Query(SECTION_3_4, TABLE), beam_width=2, max_length=2)
    assert b.sequence == ["objC", "objA"]
    assert b.probability == pytest.approx(0.24)
    assert beam_search(SECTION_3_4, TABLE, beam_width=2, max_length=2) == ["objC", "objA"]
    assert greedy(SECTION_3_4, TABLE, max_length=2) == ["objB", "objC"]


def test_figure_4_15_grandchild_is_reached_through_the_level_table():
    chain = MarkovChain.from_probabilities(
        {
            START: {"021 bleach cleanser": 1.0},
            "021 bleach cleanser": {"006 mustard bottle": 0.6, "005 tomato soup can": 0.4},
            "005 tomato soup can": {"002 masterchef can": 1.0},
        }
    )
    # neither child is on the table; the masterchef can is a grandchild (level 2, 0.4 * 1.0)
    objects = ["002 masterchef can", "021 bleach cleanser"]
    result = beam_decode(Query(chain, objects))
    assert result.sequence == ["021 bleach cleanser", "002 masterchef can"]
    assert result.probability == pytest.approx(0.4)
    assert greedy(chain, objects) == ["021 bleach cleanser", "002 masterchef can"]


def test_smallest_level_wins_even_when_a_deeper_one_is_more_probable():
    chain = MarkovChain.from_probabilities({START: {"a": 1.0}, "a": {"b": 0.1, "x": 0.9}, "x": {"c": 1.0}})
    # from a: b at level 1 (0.1), c at level 2 (0.9): the search takes the nearest level first
    assert beam_search(chain, ["a", "b", "c"], max_length=2) == ["a", "b"]


def test_beams_that_cannot_extend_are_dropped_in_favour_of_longer_ones():
    # <start>→a (0.6) leads nowhere; <start>→b (0.4)→c (0.1). Keeping the short beam would return [a] (0.6);
    # Algorithm 4.1 as specified prefers the beam that can still expand: [b, c] (0.04).
    chain = MarkovChain.from_probabilities({START: {"a": 0.6, "b": 0.4}, "b": {"c": 0.1}})
    result = beam_decode(Query(chain, ["a", "b", "c"]), beam_width=2)
    assert result.sequence == ["b", "c"]
    assert result.probability == pytest.approx(0.04)


def test_beams_at_max_length_stop_and_return_the_best():
    chain = MarkovChain.from_probabilities({START: {"a": 0.5, "b": 0.5}, "a": {"b": 1.0}, "b": {"a": 1.0}})
    assert len(beam_search(chain, ["a", "b"], max_length=1)) == 1
    assert beam_search(chain, ["a", "b"], max_length=None) == ["a", "b"]  # tie: state order


def test_copies_are_a_multiset_and_self_loops_place_them_back_to_back():
    chain = MarkovChain.fit([("017 orange", "017 orange", "011 banana")] * 5)
    objects = ["011 banana", "017 orange", "017 orange"]
    assert Counter(beam_search(chain, objects)) == Counter(objects)
    no_loops = MarkovChain.fit([("017 orange", "017 orange", "011 banana")] * 5, self_loops=False)
    # without A→A the second orange can't follow the first: it is left over
    assert beam_search(no_loops, objects) == ["017 orange", "011 banana"]


def test_unknown_objects_are_not_reached():
    assert beam_search(SECTION_3_4, ["objB", "mystery"], max_length=None) == ["objB"]
    assert beam_search(SECTION_3_4, [], max_length=None) == []


def test_ties_keep_level_table_order():
    chain = MarkovChain.from_probabilities({START: {"b": 0.5, "a": 0.5}}, states=[START, "a", "b"])
    assert beam_search(chain, ["b", "a"], max_length=1) == ["a"]
    assert greedy(chain, ["b", "a"], max_length=1) == ["a"]


def test_sample_is_deterministic_for_a_seed_and_greedy_when_cold():
    assert sample(SECTION_3_4, TABLE, seed=3) == sample(SECTION_3_4, TABLE, seed=3)
    draws = {tuple(sample(SECTION_3_4, TABLE, seed=s, max_length=1)) for s in range(40)}
    assert draws == {("objA",), ("objB",), ("objC",)}
    for s in range(10):
        cold = sample(SECTION_3_4, TABLE, seed=s, temperature=1e-3)
        assert cold == greedy(SECTION_3_4, TABLE)


def test_random_order_is_a_seeded_permutation():
    objects = ["a", "b", "b", "c", "d"]
    first = random_order(objects, seed=7)
    assert first == random_order(objects, seed=7)
    assert Counter(first) == Counter(objects)
    assert len({tuple(random_order(objects, seed=s)) for s in range(30)}) > 5


def test_sequence_probability_uses_the_nearest_level():
    assert sequence_probability(SECTION_3_4, ["objC", "objA"]) == pytest.approx(0.24)
    assert sequence_probability(SECTION_3_4, ["mystery"]) == 0.0


@pytest.mark.parametrize(
    "call",
    [
        lambda: beam_search(SECTION_3_4, TABLE, beam_width=0),
        lambda: beam_search(SECTION_3_4, TABLE, max_length=0),
        lambda: greedy(SECTION_3_4, TABLE, max_length=-1),
        lambda: sample(SECTION_3_4, TABLE, temperature=0, seed=1),
        lambda: beam_search(SECTION_3_4, "objA"),
    ],
)
def test_bad_arguments_raise_input_errors(call):
    with pytest.raises(InputError):
        call()


@st.composite
def chains_and_objects(draw):
    n = draw(st.integers(1, 6))
    names = [f"o{i}" for i in range(n)]
    transitions = {}
    for a in [START, *names]:
        targets = draw(st.lists(st.sampled_from(names), unique=True, max_size=n))
        if targets:
            weights = draw(st.lists(st.integers(1, 4), min_size=len(targets), max_size=len(targets)))
            transitions[a] = {t: w / sum(weights) for t, w in zip(targets, weights, strict=True)}
    chain = MarkovChain.from_probabilities(transitions, states=[START, *names])
    objects = draw(st.lists(st.sampled_from([*names, "stranger"]), max_size=9))
    return chain, objects


@settings(max_examples=150, deadline=None)
@given(chains_and_objects(), st.integers(1, 6), st.one_of(st.none(), st.integers(1, 5)))
def test_a_prediction_is_a_sub_multiset_in_reach(case, width, max_length):
    chain, objects = case
    out = beam_search(chain, objects, beam_width=width, max_length=max_length)
    assert not Counter(out) - Counter(objects)
    assert max_length is None or len(out) <= max_length
    if out:
        assert sequence_probability(chain, out) > 0


@settings(max_examples=150, deadline=None)
@given(chains_and_objects(), st.one_of(st.none(), st.integers(1, 5)))
def test_beam_width_one_is_greedy(case, max_length):
    chain, objects = case
    assert beam_search(chain, objects, beam_width=1, max_length=max_length) == greedy(
        chain, objects, max_length=max_length
    )


def test_decoding_can_continue_from_an_object_already_packed():
    # from objB the level table is objC (0.4), objA (0.3), objB (0.3)
    assert greedy(SECTION_3_4, ["objA", "objC"], start="objB", max_length=1) == ["objC"]
    assert beam_search(SECTION_3_4, ["objA", "objB"], start="objB", max_length=1) == ["objA"]  # tie: state order
    assert sample(SECTION_3_4, ["objA"], start="objC", seed=0) == ["objA"]
    with pytest.raises(KeyError):
        greedy(SECTION_3_4, ["objA"], start="nowhere")
