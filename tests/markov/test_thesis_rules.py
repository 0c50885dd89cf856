"""The three rules the author's own model was trained with (issue 12): raw events, a participant selection and
a direction filter. Each is tested on data where it changes the chain; the preset combines them."""

from __future__ import annotations

import json

import pytest

from packseq.cli.main import main
from packseq.errors import InputError
from packseq.markov.chain import MarkovChain
from packseq.markov.mining import count_support
from packseq.sequences import parse_participants, read_sequences


def _transitions(chain: MarkovChain) -> dict[tuple[str, str], float]:
    return {(a, b): p for a, b, p, *_ in chain.transitions()}


def test_direction_filter_keeps_a_pair_only_when_it_dominates_its_reverse():
    seqs = [("a", "b", "c")] * 3 + [("b", "a", "c")] * 2 + [("c", "a")]
    plain = _transitions(MarkovChain.fit(seqs, min_support=0.0))
    filtered = _transitions(MarkovChain.fit(seqs, min_support=0.0, min_direction_ratio=2))
    assert ("a", "b") in plain and ("b", "a") in plain  # 3 vs 2: two-way
    assert ("a", "b") not in filtered and ("b", "a") not in filtered  # neither is twice the other
    assert ("a", "c") in filtered and ("c", "a") not in filtered  # 2 vs 1: exactly twice is kept
    assert filtered[("a", "c")] == 1.0  # renormalised over the kept pairs out of a
    assert not any((b, a) in filtered for a, b in filtered if a != b)  # no two-way pair survives R = 2


def test_direction_filter_leaves_self_loops_and_start_alone():
    seqs = [("a", "a", "b"), ("b", "a", "a")]
    chain = _transitions(MarkovChain.fit(seqs, min_support=0.0, min_direction_ratio=2))
    assert ("a", "a") in chain and ("<start>", "a") in chain and ("<start>", "b") in chain


def test_reverse_counts_match_a_direct_count():
    seqs = [("a", "b", "a", "b"), ("b", "a"), ("c", "b")]
    table = count_support(seqs)
    names = ("<start>", *table.items)
    pairs = {(names[s], names[d]): c for s, d, c in zip(table.pair_src, table.pair_dst, table.pair_count, strict=True)}
    for (s, d), rev in zip(zip(table.pair_src, table.pair_dst, strict=True), table.reverse_counts(), strict=True):
        a, b = names[s], names[d]
        assert rev == (0 if a == b else pairs.get((b, a), 0))


def _scenes_with_a_replacement(tmp_path):
    """Two participants; participant 2 re-places the sugar box (so raw events hold sugar -> sugar)."""
    from tests.fixtures.factories import write_scene

    root = tmp_path / "ds"
    write_scene(root, 1, 1, order=["003 cracker box", "013 apple", "011 banana"])
    write_scene(root, 2, 1, order=["004 sugar box", "013 apple"], replace=[0])  # events: sugar apple sugar
    return root


def test_raw_events_and_participants_change_what_a_boxed_folder_gives(tmp_path):
    root = _scenes_with_a_replacement(tmp_path)
    cleaned = read_sequences(root)
    raw = read_sequences(root, events="raw")
    assert len(raw) == len(cleaned) == 2
    assert ("013 apple", "004 sugar box") in cleaned.sequences
    assert ("004 sugar box", "013 apple", "004 sugar box") in raw.sequences
    only_1 = read_sequences(root, participants=parse_participants("1"))
    assert 0 < len(only_1) < len(cleaned)


def test_participant_specs():
    assert parse_participants("1-3,7") == {1, 2, 3, 7}
    for bad in ("x", "3-1", "0", "1-"):
        with pytest.raises(InputError, match="participants"):
            parse_participants(bad)


def test_selection_is_refused_for_sequence_files(tmp_path):
    path = tmp_path / "s.jsonl"
    path.write_text('["a", "b"]\n')
    with pytest.raises(InputError, match="select BoxED scenes"):
        read_sequences(path, events="raw")


def test_preset_thesis_is_recorded_in_the_model(tmp_path, capsys):
    root = _scenes_with_a_replacement(tmp_path)
    out = tmp_path / "m.json"
    assert main(["train", str(root), "--preset", "thesis", "--families", "none", "-o", str(out), "--json"]) == 0
    doc = json.loads(out.read_text())
    assert doc["provenance"]["selection"] == {"events": "raw", "participants": "1-69", "preset": "thesis"}
    assert doc["options"]["min_direction_ratio"] == 2.0 and doc["options"]["min_support"] == 0.032
    assert main(["train", str(root), "--preset", "nope", "-o", str(out)]) == 1
    assert "unknown preset" in capsys.readouterr().err
