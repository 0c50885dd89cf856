"""Support counting and pruning (thesis §3.2, §4.3.1): golden values on hand-made data, and the vectorised
counter against a plain-Python one on random data."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from packseq.catalogue import START
from packseq.errors import InputError
from packseq.markov.mining import count_support, encode, graph_report, parse_range, sweep

SEQS = [
    ("a", "b", "a", "b"),  # a→b twice in one sequence: count 2, one sequence
    ("a", "b", "c"),
    ("b", "c", "c"),  # self-loop c→c
    ("a", "c"),
    (),  # ignored
]


def _pairs(table):
    names = (START, *table.items)
    return {
        (names[s], names[d]): (int(c), int(q))
        for s, d, c, q in zip(table.pair_src, table.pair_dst, table.pair_count, table.pair_sequences, strict=True)
    }


def test_item_support_is_the_fraction_of_sequences_containing_the_item():
    table = count_support(SEQS)
    assert table.n_sequences == 4
    assert table.n_empty == 1
    assert table.items == ("a", "b", "c")
    assert table.item_sequences.tolist() == [3, 3, 3]
    assert table.support_of("a") == pytest.approx(0.75)
    assert table.support_of("zzz") == 0.0


def test_pair_counts_occurrences_and_sequences_separately():
    pairs = _pairs(count_support(SEQS))
    assert pairs == {
        (START, "a"): (3, 3),
        (START, "b"): (1, 1),
        ("a", "b"): (3, 2),  # twice in the first sequence, once in the second
        ("b", "a"): (1, 1),
        ("b", "c"): (2, 2),
        ("c", "c"): (1, 1),
        ("a", "c"): (1, 1),
    }
    table = count_support(SEQS)
    assert table.pair_support_of("a", "b") == pytest.approx(0.5)
    assert table.pair_support_of(START, "b") == pytest.approx(0.25)
    assert table.pair_support_of("c", "a") == 0.0


def test_pruning_items_then_pairs_among_kept_items():
    # "r" is in 1 of 5 sequences; the pair a→r passes the pair threshold only if r survives item pruning
    seqs = [("a", "r"), ("a", "b"), ("a", "b"), ("b", "a"), ("a", "b")]
    table = count_support(seqs)
    assert table.kept_items(0.2).tolist() == [True, True, True]  # support of r is exactly 0.2: kept
    assert table.kept_items(0.21).tolist() == [True, True, False]
    kept = {p for p, k in zip(_pairs(table), table.kept_pairs(0.2), strict=True) if k}
    assert ("a", "r") in kept
    kept = {p for p, k in zip(_pairs(table), table.kept_pairs(0.21), strict=True) if k}
    assert kept == {(START, "a"), ("a", "b")}  # a→r pruned with r; b→a and <start>→b have support 0.2


def test_self_loops_kept_by_default_and_optional():
    table = count_support([("o", "o", "x")] * 3)
    pairs = list(_pairs(table))
    assert {p for p, k in zip(pairs, table.kept_pairs(0.5), strict=True) if k} == {(START, "o"), ("o", "o"), ("o", "x")}
    without = {p for p, k in zip(pairs, table.kept_pairs(0.5, self_loops=False), strict=True) if k}
    assert without == {(START, "o"), ("o", "x")}


def test_encode_sorts_items_and_round_trips():
    enc = encode([("z", "a"), ("a",)])
    assert enc.items == ("a", "z")
    assert enc.codes.tolist() == [1, 0, 0]
    assert enc.sequences() == [("z", "a"), ("a",)]
    with pytest.raises(InputError, match="string"):
        encode(["abc"])


def test_graph_report_counts_reachability_and_cycles():
    # <start>→a→b→a (cycle a,b), b→c, d only as its own sequence start... d→d self-loop only
    seqs = [("a", "b", "a", "b", "c")] * 4 + [("d", "d")] * 4 + [("e",)]
    table = count_support(seqs)
    row = graph_report(table, 0.3)
    assert row.objects == 5
    assert row.items_kept == 4  # e is in 1/9 < 0.3
    # kept: <start>→a, a→b, b→a, b→c, <start>→d, d→d
    assert row.transitions == 6
    assert row.self_loops == 1
    assert row.no_outgoing == 3  # c, d (self-loop only), e
    assert row.no_incoming == 1  # e; d is entered from <start>
    assert row.unreachable == 1  # e
    assert (row.cyclic_components, row.cyclic_states, row.cyclic_transitions) == (1, 2, 2)


def test_sweep_counts_once_and_reports_each_threshold():
    seqs = [("a", "b")] * 3 + [("b", "a")]
    rows = sweep(seqs, [0.2, 0.5, 0.8])
    assert [r.min_support for r in rows] == [0.2, 0.5, 0.8]
    assert [r.transitions for r in rows] == [4, 2, 0]
    assert rows[0].cyclic_components == 1 and rows[1].cyclic_components == 0
    assert set(rows[0].as_dict()) >= {"min_support", "transitions", "no_outgoing", "no_incoming", "unreachable"}


def test_parse_range():
    assert parse_range("0.005:0.02:0.005") == [0.005, 0.01, 0.015, 0.02]
    assert parse_range("0.03:0.03:0.01") == [0.03]
    for bad in ("0.1:0.05:0.01", "a:b:c", "0.1:0.2", "0:1:0"):
        with pytest.raises(InputError):
            parse_range(bad)


def _naive(seqs):
    seqs = [s for s in seqs if s]
    items = Counter(x for s in seqs for x in set(s))
    occurrences = Counter(p for s in seqs for p in zip((START, *s), s, strict=False))
    sequences = Counter(p for s in seqs for p in set(zip((START, *s), s, strict=False)))
    return len(seqs), items, occurrences, sequences


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.sampled_from("abcdef"), max_size=8), max_size=25))
def test_vectorised_counts_equal_a_plain_python_count(seqs):
    table = count_support([tuple(s) for s in seqs])
    n, items, occurrences, sequences = _naive(seqs)
    assert table.n_sequences == n
    assert dict(zip(table.items, table.item_sequences.tolist(), strict=True)) == dict(items)
    got = _pairs(table)
    assert {p: c for p, (c, _) in got.items()} == dict(occurrences)
    assert {p: q for p, (_, q) in got.items()} == dict(sequences)


def test_many_sequences_use_integer_keys_without_overflow():
    rng = np.random.default_rng(0)
    seqs = [tuple(f"o{i}" for i in rng.integers(0, 500, size=6)) for _ in range(3000)]
    table = count_support(seqs)
    _, items, occurrences, _ = _naive(seqs)
    assert int(table.pair_count.sum()) == sum(occurrences.values())
    assert int(table.item_sequences.sum()) == sum(items.values())
