"""The families on the real BoxED orders: held-out people, the thesis's packing hypotheses, the volume fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from packseq import models
from packseq.catalogue.attributes import estimate_volumes, load_attributes
from packseq.data import Dataset
from packseq.evaluation.metrics import kendall_tau, normalised_position

pytestmark = pytest.mark.realdata
KINDS = ["vmm", "plackett-luce", "attributes"]


@pytest.fixture(scope="module")
def scenes(boxed_root):
    return list(Dataset.open(boxed_root))


@pytest.fixture(scope="module")
def split(scenes):
    """Even participant sessions train, odd ones test: nobody is on both sides."""
    train = [s.order for s in scenes if s.participant % 2 == 0]
    test = [s.order for s in scenes if s.participant % 2 == 1 and len(set(s.order)) > 1]
    return train, test


def test_shipped_volumes_are_the_fit_of_the_boxed_scene_generation_rule(boxed_root, scenes):
    from packseq.modelfile import load_model
    from packseq.sequences import content_hash, read_sequences

    if content_hash(read_sequences(boxed_root)) != load_model(None).provenance["content_hash"]:
        pytest.skip("the shipped volumes were fitted on the copy of BoxED the default model was trained on")
    fitted = estimate_volumes([[o.object for o in s.initial] for s in scenes])
    table = load_attributes()
    for obj in table:
        value, se = fitted[obj.name]
        if obj.volume_cm3 is not None:
            assert obj.volume_cm3 == round(value)
            assert value >= 2 * se
        else:
            assert value < 2 * se


@pytest.mark.parametrize("kind", KINDS)
def test_held_out_people_are_predicted_far_better_than_chance(split, kind):
    train, test = split
    model = models.get(kind)().fit(train)
    taus = [kendall_tau(model.order(list(seq)), seq) for seq in test]
    assert np.nanmean(taus) > 0.5  # a random order scores 0; the thesis's Beam-N about 0.3
    nll, uniform = [], []
    for seq in test[:40]:
        for i in range(len(seq)):
            left = seq[i:]
            if len(set(left)) > 1:
                nll.append(-math.log(model.next_distribution(seq[:i], left)[seq[i]]))
                uniform.append(math.log(len(set(left))))
    assert np.mean(nll) < 0.75 * np.mean(uniform)


def test_attribute_weights_say_heavy_and_large_first_and_fragile_last(split):
    """The thesis's account of human packing (§4.1.1, §4.3.3), learned from the orders, not assumed."""
    model = models.get("attributes")().fit(split[0])
    weights = dict(zip(model.feature_names_, model.weights_, strict=True))
    assert weights["log mass"] > 0 and weights["log volume"] > 0
    assert weights["log mass"] + weights["log volume"] > 0.4
    assert weights["fragility"] < -0.2
    assert model.same_ > 1.0  # copies of one object go in one after another


def test_objects_left_out_of_training_are_placed_better_than_mid_way(split):
    train, test = split
    errors, mid = [], []
    for obj in ("004 sugar box", "058 golf ball", "012 strawberry", "006 mustard bottle"):
        model = models.get("attributes")().fit([[o for o in seq if o != obj] for seq in train])
        assert obj not in model.trained_
        for seq in test:
            if obj in seq:
                true = normalised_position(seq, obj)
                errors.append(abs(normalised_position(model.order(list(seq)), obj) - true))
                mid.append(abs(0.5 - true))
    assert np.mean(errors) < 0.8 * np.mean(mid)
