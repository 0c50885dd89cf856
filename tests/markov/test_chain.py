"""The Markov chain: probabilities from counts, level tables (golden and against a naive search), files."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from packseq.catalogue import START
from packseq.errors import ModelError, UnknownObjectError
from packseq.markov.chain import MarkovChain

# Figure 4.15: the bleach cleanser has two children; the masterchef can is a grandchild via the soup can
FIG_4_15 = {
    START: {"021 bleach cleanser": 1.0},
    "021 bleach cleanser": {"006 mustard bottle": 0.6, "005 tomato soup can": 0.4},
    "005 tomato soup can": {"002 masterchef can": 0.7, "006 mustard bottle": 0.3},
    "006 mustard bottle": {"011 banana": 1.0},
}


def test_probabilities_are_counts_normalised_over_kept_pairs():
    seqs = [("a", "b")] * 3 + [("a", "c")] * 2 + [("a", "d")] * 1 + [("a", "b", "c")] * 4
    chain = MarkovChain.fit(seqs, min_support=0.15)  # d (1 of 10 sequences) is pruned, and a→d with it
    assert chain.states == (START, "a", "b", "c")
    assert chain.vocabulary == ("a", "b", "c", "d")
    assert chain.count("a", "b") == 7
    assert chain.count("a", "d") == 0
    assert chain.probability("a", "b") == pytest.approx(7 / 9)
    assert chain.probability("a", "c") == pytest.approx(2 / 9)
    assert chain.probability("a", "d") == 0.0
    assert chain.probability(START, "a") == 1.0
    assert chain.successors("a") == pytest.approx({"b": 7 / 9, "c": 2 / 9})
    assert list(chain.successors("a")) == ["b", "c"]
    assert chain.support("a") == 1.0


def test_pruned_objects_are_known_but_have_no_transitions():
    chain = MarkovChain.fit([("a", "b")] * 9 + [("a", "rare")], min_support=0.2)
    assert "rare" not in chain.states
    assert "rare" in chain.vocabulary
    assert chain.probability("a", "rare") == 0.0
    assert chain.successors("rare") == {}
    assert chain.levels("rare") == []
    with pytest.raises(UnknownObjectError):
        chain.probability("a", "never seen")


def test_count_repeats_within_a_sequence():
    chain = MarkovChain.fit([("a", "b", "a", "b"), ("a", "c")], min_support=0.1)
    assert chain.count("a", "b") == 2
    assert chain.probability("a", "b") == pytest.approx(2 / 3)


def test_grandchild_levels_of_figure_4_15():
    chain = MarkovChain.from_probabilities(FIG_4_15)
    levels = chain.levels("021 bleach cleanser")
    assert levels[0] == [("006 mustard bottle", 0.6), ("005 tomato soup can", 0.4)]
    # masterchef first appears at level 2 via the soup can (0.4 * 0.7); the banana via the mustard (0.6 * 1.0)
    assert levels[1] == [("011 banana", pytest.approx(0.6)), ("002 masterchef can", pytest.approx(0.28))]
    assert len(levels) == 2


def test_level_probability_is_the_best_shortest_path_and_states_appear_once():
    chain = MarkovChain.from_probabilities(
        {
            START: {"x": 0.5, "y": 0.5},
            "x": {"t": 0.2, "y": 0.8},
            "y": {"t": 0.9, "x": 0.1},
            "t": {"x": 1.0},
        }
    )
    levels = chain.levels(START)
    assert levels[0] == [("x", 0.5), ("y", 0.5)]  # tie: state index order
    assert levels[1] == [("t", pytest.approx(0.45))]  # max(0.5*0.2, 0.5*0.9); x and y are not repeated
    assert len(levels) == 2
    # a state reappears in its own table through a cycle: x→y→x or x→t→x at level 2, the better one
    assert ("x", pytest.approx(max(0.8 * 0.1, 0.2 * 1.0))) in chain.levels("x")[1]


def test_self_loop_is_level_one_of_its_own_table():
    chain = MarkovChain.fit([("o", "o", "p")] * 4)
    assert chain.levels("o")[0] == [("o", 0.5), ("p", 0.5)]


def test_ties_within_a_level_follow_state_order():
    chain = MarkovChain.from_probabilities({START: {"c": 0.25, "a": 0.25, "b": 0.5}}, states=[START, "a", "b", "c"])
    assert chain.levels(START) == [[("b", 0.5), ("a", 0.25), ("c", 0.25)]]


def _naive_levels(transitions, source):
    """Plain breadth-first search with a best-product update, for comparison."""
    levels = []
    seen: set[str] = set()
    frontier = {source: 1.0}
    while frontier:
        nxt: dict[str, float] = {}
        for u, pu in frontier.items():
            for v, p in transitions.get(u, {}).items():
                if v not in seen:
                    nxt[v] = max(nxt.get(v, 0.0), pu * p)
        seen |= set(nxt)
        if nxt:
            levels.append(nxt)
        frontier = nxt
    return levels


@st.composite
def random_chains(draw):
    n = draw(st.integers(1, 8))
    names = [f"s{i}" for i in range(n)]
    transitions = {}
    for a in [START, *names]:
        targets = draw(st.lists(st.sampled_from(names), unique=True, max_size=n))
        if targets:
            weights = draw(st.lists(st.integers(1, 5), min_size=len(targets), max_size=len(targets)))
            transitions[a] = {t: w / sum(weights) for t, w in zip(targets, weights, strict=True)}
    return names, transitions


@settings(max_examples=80, deadline=None)
@given(random_chains())
def test_level_tables_equal_a_naive_breadth_first_search(chain_spec):
    names, transitions = chain_spec
    chain = MarkovChain.from_probabilities(transitions, states=[START, *names])
    for source in [START, *names]:
        got = chain.levels(source)
        want = _naive_levels(transitions, source)
        assert len(got) == len(want)
        for level, expected in zip(got, want, strict=True):
            assert {s: p for s, p in level} == pytest.approx(expected)
            probs = [p for _, p in level]
            assert probs == sorted(probs, reverse=True)
            order = [(-p, chain.index(s)) for s, p in level]
            assert order == sorted(order)


def test_to_dict_round_trip_keeps_everything():
    seqs = [("a", "b", "c"), ("a", "c"), ("b", "b", "c")] * 3
    chain = MarkovChain.fit(seqs, min_support=0.2)
    again = MarkovChain.from_dict(copy.deepcopy(chain.to_dict()))
    assert again.states == chain.states
    assert list(again.transitions()) == list(chain.transitions())
    assert again.item_sequences == chain.item_sequences
    assert (again.min_support, again.self_loops, again.n_sequences) == (0.2, True, 9)
    for s in chain.states:
        assert again.levels(s) == chain.levels(s)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.pop("states"), r"chain\.states: missing"),
        (lambda d: d["states"].__setitem__(0, "a"), r"chain\.states\[0\]: expected '<start>'"),
        (lambda d: d["states"].append("a"), r"chain\.states\[4\]: duplicate state 'a'"),
        (lambda d: d["transitions"][0].__setitem__(1, "zzz"), r"chain\.transitions\[0\]\[1\]: 'zzz' is not one"),
        (lambda d: d["transitions"][1].__setitem__(4, 1.5), r"chain\.transitions\[1\]\[4\]: expected a number"),
        (lambda d: d["transitions"][1].__setitem__(4, 0.5), r"chain\.transitions\[1\]\[4\]: probability 0.5 does"),
        (lambda d: d["transitions"][1].__setitem__(2, -1), r"chain\.transitions\[1\]\[2\]: expected a non-negative"),
        (lambda d: d["transitions"].append(list(d["transitions"][0])), r"duplicate transition"),
        (lambda d: d["transitions"][0].__setitem__(1, START), r"no transition may lead into"),
        (lambda d: d["transitions"][0].pop(), r"chain\.transitions\[0\]: expected \[from, to"),
        (lambda d: d.__setitem__("self_loops", "yes"), r"chain\.self_loops: expected true or false"),
        (lambda d: d["items"].__setitem__("a", 99), r"chain\.items\['a'\]: 99 sequences is more than"),
        (lambda d: d.__setitem__("levels", []), r"chain\.levels: expected null or an object"),
    ],
)
def test_from_dict_names_the_field_that_is_wrong(mutate, message):
    chain = MarkovChain.fit([("a", "b", "c"), ("a", "c"), ("a", "b")], min_support=0.3)
    data = copy.deepcopy(chain.to_dict())
    mutate(data)
    with pytest.raises(ModelError, match=message):
        MarkovChain.from_dict(data)


def test_hand_edited_probabilities_load_when_counts_are_null():
    chain = MarkovChain.fit([("a", "b"), ("a", "c")], min_support=0.1)
    data = chain.to_dict()
    for row in data["transitions"]:
        row[2] = row[3] = None
    data["transitions"][1][4] = 0.7
    data["transitions"][2][4] = 0.3
    edited = MarkovChain.from_dict(data)
    assert edited.probability("a", "b") == 0.7
    assert edited.count("a", "b") is None
    data["transitions"][1][4] = 0.9
    with pytest.raises(ModelError, match=r"sum to 1\.2"):
        MarkovChain.from_dict(data)


def test_level_tables_are_lazy_and_bounded_on_a_10000_state_chain():
    rng = np.random.default_rng(0)
    n = 10_000
    names = [f"o{i:05d}" for i in range(n)]
    transitions = {START: {names[i]: 0.1 for i in range(10)}}
    for i in range(n):
        targets = sorted({int(t) for t in (i + rng.integers(1, 50, size=4)) % n} - {i})
        transitions[names[i]] = {names[t]: 1 / len(targets) for t in targets}
    chain = MarkovChain.from_probabilities(transitions, states=[START, *names])
    assert len(chain._cache) == 0  # nothing is computed up front
    levels = chain.levels(START)
    from scipy.sparse.csgraph import breadth_first_order

    reachable = breadth_first_order(chain.probability_matrix, 0, directed=True, return_predecessors=False)
    assert sum(len(lv) for lv in levels) == len(reachable) - 1 > 9000
    for i in range(chain._cache_size + 10):
        chain.reach(i + 1, targets=np.array([i + 2]))
    assert len(chain._cache) == chain._cache_size
    # a partial table stops where its targets are found, and resumes later
    fresh = MarkovChain.from_probabilities(transitions, states=[START, *names])
    child = fresh.index(next(iter(transitions[names[0]])))
    partial = fresh.reach(1, targets=np.array([child]))
    assert not partial.exhausted and partial.depth == 1 and partial.level[child] == 1
    assert fresh.levels(names[0]) == chain.levels(names[0])


def test_a_chain_without_transitions_fits_and_plans():
    """Every pair pruned: the tables are empty (the numpy CSR must handle that as scipy did)."""
    chain = MarkovChain.fit([["a", "b"], ["c", "d"], ["e", "f"]], min_support=0.5)
    assert chain.n_transitions == 0
    assert chain.successors("<start>") == {}
    assert MarkovChain.from_dict(chain.to_dict()).n_transitions == 0
