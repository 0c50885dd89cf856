"""The position-prior and pairwise-precedence baselines as OrderModel families."""

from __future__ import annotations

import math

import numpy as np
import pytest

from packseq import models
from packseq.errors import ModelError
from packseq.models.position import PositionModel, fit_inverse_temperature, mean_positions
from packseq.models.precedence import PrecedenceModel

GLOBAL = list("abcdefgh")


def planted(n_orders: int = 60, seed: int = 1) -> list[list[str]]:
    """Random subsets of one global order, with an occasional copy."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_orders):
        keep = sorted(rng.choice(len(GLOBAL), size=int(rng.integers(3, 7)), replace=False).tolist())
        seq = [GLOBAL[i] for i in keep]
        if rng.random() < 0.3:
            seq.insert(seq.index(seq[0]), seq[0])  # a copy, adjacent
        out.append(seq)
    return out


@pytest.mark.parametrize("kind", ["position", "precedence"])
def test_registered_and_recover_a_planted_order(kind):
    assert kind in models.available()
    model = models.get(kind)().fit(planted())
    assert model.order(list("hdbfa")) == list("abdfh")
    assert model.order(["c", "a", "c"]) == ["a", "c", "c"]
    dist = model.next_distribution(["a"], list("gbbe"))
    assert set(dist) == {"b", "e", "g"}
    assert sum(dist.values()) == pytest.approx(1.0)
    assert max(dist, key=dist.get) == "b"
    assert model.beta_ > 1.0  # an informative order makes the softmax sharp


@pytest.mark.parametrize("kind", ["position", "precedence"])
def test_round_trip_and_bad_files(kind):
    cls = models.get(kind)
    model = cls().fit(planted())
    again = cls.from_dict(model.to_dict())
    assert again.order(list("hgfedcba")) == model.order(list("hgfedcba"))
    assert again.next_distribution([], list("abc")) == pytest.approx(model.next_distribution([], list("abc")))
    with pytest.raises(ModelError, match=kind):
        cls.from_dict({"kind": kind})
    # beta can be fixed; options meant for other families are refused
    assert cls(beta=2.5).fit(planted()).beta_ == 2.5
    with pytest.raises(ModelError, match="'attributes'"):
        cls().set_params(attributes="x.json")
    with pytest.raises(ModelError, match="beta"):
        cls(beta=-1).fit(planted())


def test_mean_positions_average_copies_and_skip_single_objects():
    positions, counts = mean_positions([["a", "b", "a"], ["b", "a"], ["c"]])
    # order 1: a at (0 + 2) / 2 / 2 = 0.5, b at 0.5; order 2: b 0, a 1
    assert positions == {"a": pytest.approx(0.75), "b": pytest.approx(0.25)}
    assert counts == {"a": 2, "b": 2}


def test_unseen_objects_go_to_the_middle():
    pos = PositionModel().fit([list("abc")] * 5)
    assert pos.order(["c", "z", "a"]) == ["a", "z", "c"]  # z at 0.5 sits between a (0) and c (1)
    prec = PrecedenceModel().fit([list("abc")] * 5)
    assert prec.before("z", "a") == 0.5
    assert prec.order(["c", "z", "a"]) == ["a", "z", "c"]


def test_precedence_is_laplace_smoothed_and_ties_count_half():
    model = PrecedenceModel().fit([["a", "b"], ["a", "b"], ["b", "a"], ["a", "b", "b", "a"]])
    # a before b in 2 orders, b before a in 1, the last is a tie (both at 1.5): wins a 2.5, b 1.5
    assert model.before("a", "b") == pytest.approx((2.5 + 1) / (4 + 2))
    assert model.before("a", "b") + model.before("b", "a") == pytest.approx(1.0)


def test_inverse_temperature_is_maximum_likelihood():
    # two candidates with utilities 0 and -1; the first is chosen 3 times in 4 -> sigmoid(beta) = 3/4
    steps = [(np.array([0.0, -1.0]), 0)] * 3 + [(np.array([0.0, -1.0]), 1)]
    assert fit_inverse_temperature(steps) == pytest.approx(math.log(3), abs=1e-3)
    # the worse object chosen more often: the best non-negative beta is 0 (uniform)
    assert fit_inverse_temperature([(np.array([0.0, -1.0]), 1)] * 3) == pytest.approx(0.0, abs=1e-3)
    assert fit_inverse_temperature([]) == 0.0
