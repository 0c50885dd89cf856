"""The planner and the shipped model against the real BoxED data (run with PACKSEQ_BOXED set)."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest

from packseq.catalogue import CATALOGUE
from packseq.modelfile import load_model
from packseq.planning.planner import DEFAULT_STACK_HEIGHT, Planner
from packseq.sequences import content_hash, read_sequences
from packseq.training import train_model

pytestmark = pytest.mark.realdata

DROP = 0.4
"""A stack ends where the next placement is at least this many box heights lower."""


@pytest.fixture(scope="module")
def heights(boxed_root):
    from packseq.data import Dataset

    pairs = []
    for scene in Dataset.open(boxed_root):
        h = [float(p.place.translation[1]) for p in scene.placements]
        pairs.extend(itertools.pairwise(h))
    return np.array(pairs)


def test_default_stack_height_is_the_median_height_of_stack_tops(heights):
    current, following = heights[:, 0], heights[:, 1]
    tops = current[current - following >= DROP]
    assert len(tops) > 100
    assert abs(np.median(tops) - DEFAULT_STACK_HEIGHT) <= 0.05
    # and it separates: above it the next object goes back down far more often than below it
    drop = current - following >= DROP
    above = current >= DEFAULT_STACK_HEIGHT
    assert drop[above].mean() > 4 * drop[~above].mean()


def test_shipped_model_is_trained_on_this_data(boxed_root):
    shipped = load_model(None)
    data = read_sequences(boxed_root)
    if shipped.provenance["content_hash"] != content_hash(data):
        pytest.skip("another copy of BoxED than the default model was trained on (the full public one, say)")
    fresh = train_model(data, families=[])
    assert list(fresh.chain.transitions()) == list(shipped.chain.transitions()), (
        "the default model is stale: run `packseq train ../shared/boxed/Dataset -o "
        "src/packseq/resources/default_model.json`"
    )


def test_default_model_meets_guideline_1_and_plans_every_scene(boxed_root):
    shipped = load_model(None)
    assert shipped.chain.report().unreachable == 0  # every object reachable from <start>
    planner = Planner(shipped)
    for order in read_sequences(boxed_root).sequences[:60]:
        result = planner.plan(list(order))
        assert Counter(result.plan) == Counter(order)
        assert result.unreachable == []


def test_cracker_box_tops_the_chain():
    """Thesis Figure 4.14: the topmost object is the cracker box."""
    shipped = load_model(None)
    first = next(iter(shipped.chain.successors("<start>")))
    assert first == CATALOGUE.resolve("cracker box")
