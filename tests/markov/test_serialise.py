"""The chain's JSON form refuses hostile values with the field's path instead of crashing."""

from __future__ import annotations

import pytest

from packseq.catalogue import START
from packseq.errors import ModelError
from packseq.markov.chain import MarkovChain
from packseq.markov.serialise import chain_from_dict, chain_to_dict


def _chain() -> dict:
    return MarkovChain.fit([("a", "b"), ("a", "b", "c"), ("b", "c")], min_support=0.0).to_dict()


def test_round_trip_is_exact():
    doc = _chain()
    assert chain_to_dict(chain_from_dict(doc)) == doc


@pytest.mark.parametrize("count", [2**63, 2**64, 10**30])
def test_counts_beyond_int64_name_the_field(count):
    doc = _chain()
    doc["transitions"][0][2] = count
    with pytest.raises(ModelError, match=r"chain\.transitions\[0\]\[2\]: expected a non-negative integer"):
        chain_from_dict(doc)


@pytest.mark.parametrize("state", [["a"], {"a": 1}, 3])
def test_a_state_that_is_not_a_name_names_the_field(state):
    doc = _chain()
    doc["transitions"][0][1] = state
    with pytest.raises(ModelError, match=r"chain\.transitions\[0\]\[1\]: .* is not one of chain\.states"):
        chain_from_dict(doc)


def test_a_level_entry_that_is_not_a_name_names_the_field():
    doc = _chain()
    doc["levels"] = {START: [[[["a"], 0.5]]]}
    with pytest.raises(ModelError, match=r"chain\.levels\['<start>'\]\[0\]\[0\]: expected \[state, probability\]"):
        chain_from_dict(doc)


def test_error_messages_quote_at_most_a_short_excerpt():
    doc = _chain()
    doc["transitions"][0][4] = "x" * 10_000
    with pytest.raises(ModelError) as info:
        chain_from_dict(doc)
    assert len(str(info.value)) < 200
