"""The context-aware families (vmm, plackett-luce) and the attribute family behind the OrderModel interface."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from packseq import models
from packseq.catalogue import CATALOGUE
from packseq.errors import ModelError
from packseq.evaluation.metrics import kendall_tau

KINDS = ["vmm", "plackett-luce", "attributes"]
KEYS = list(CATALOGUE.keys)
PLANTED = [KEYS[i] for i in (16, 1, 2, 9, 5, 17, 12, 20)]  # any fixed order of eight catalogue objects


def planted_orders(n_orders: int = 80, seed: int = 3, swap: float = 0.1) -> list[list[str]]:
    """Random subsets of ``PLANTED`` in its order, an occasional adjacent swap, sometimes a copy next to itself."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_orders):
        keep = sorted(rng.choice(len(PLANTED), size=int(rng.integers(4, 8)), replace=False).tolist())
        seq = [PLANTED[i] for i in keep]
        for i in range(len(seq) - 1):
            if rng.random() < swap:
                seq[i], seq[i + 1] = seq[i + 1], seq[i]
        if rng.random() < 0.4:
            j = int(rng.integers(len(seq)))
            seq.insert(j, seq[j])
        out.append(seq)
    return out


@pytest.fixture(scope="module")
def fitted() -> dict[str, models.OrderModel]:
    data = planted_orders()
    return {kind: models.get(kind)().fit(data) for kind in KINDS}


def test_registered():
    assert set(KINDS) <= set(models.available())


@pytest.mark.parametrize("kind", KINDS)
def test_recovers_a_planted_order(fitted, kind):
    model = fitted[kind]
    shuffled = [PLANTED[i] for i in (5, 0, 7, 2, 6, 1, 4, 3)]
    assert model.order(shuffled) == PLANTED
    # a subset it never saw in exactly this composition, with copies: copies stay next to each other
    subset = [PLANTED[6], PLANTED[1], PLANTED[6], PLANTED[3]]
    assert model.order(subset) == [PLANTED[1], PLANTED[3], PLANTED[6], PLANTED[6]]
    dist = model.next_distribution([PLANTED[0]], [PLANTED[4], PLANTED[2], PLANTED[7]])
    assert max(dist, key=dist.get) == PLANTED[2]


@pytest.mark.parametrize("kind", KINDS)
def test_noisy_planted_order_is_recovered_on_average(kind):
    model = models.get(kind)().fit(planted_orders(200, seed=5, swap=0.3))
    rng = np.random.default_rng(0)
    taus = []
    for _ in range(30):
        objs = list(rng.permutation(PLANTED)[:6])
        taus.append(kendall_tau(model.order(objs), sorted(objs, key=PLANTED.index)))
    assert np.mean(taus) > 0.9


@pytest.mark.parametrize("kind", ["vmm", "plackett-luce"])
def test_context_the_object_just_placed_changes_what_comes_next(kind):
    """In training, b follows a immediately whenever both are there; otherwise b is packed last."""
    a, b, c, d, e = KEYS[:5]
    rng = np.random.default_rng(0)
    data = []
    for _ in range(120):
        others = list(rng.permutation([c, d, e]))
        if rng.random() < 0.5:
            cut = int(rng.integers(0, 3))
            data.append([*others[:cut], a, b, *others[cut:]])
        else:
            data.append([*others, b])
    model = models.get(kind)().fit(data)
    after_a = model.next_distribution([c, a], [b, d, e])
    after_c = model.next_distribution([a, c], [b, d, e])
    assert max(after_a, key=after_a.get) == b
    assert after_a[b] > 0.6
    assert after_c[b] < 0.3


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    objects=st.lists(st.sampled_from(PLANTED + KEYS[20:22]), min_size=0, max_size=14),
    history=st.lists(st.sampled_from(PLANTED), max_size=3),
)
def test_order_is_a_permutation_and_distribution_sums_to_one(fitted, kind, objects, history):
    model = fitted[kind]  # KEYS[20:22] never occur in the training orders
    order = model.order(objects, history=history)
    assert Counter(order) == Counter(objects)
    if objects:
        dist = model.next_distribution(history, objects)
        assert set(dist) == set(objects)
        assert all(p > 0 for p in dist.values())
        assert sum(dist.values()) == pytest.approx(1.0, abs=1e-9)
    assert model.order(objects, history=history) == order  # deterministic


@pytest.mark.parametrize("kind", ["vmm", "plackett-luce"])
def test_names_outside_the_vocabulary_are_ordered(kind):
    model = models.get(kind)().fit([["x", "y", "z"], ["x", "z"], ["y", "z"]] * 5)
    order = model.order(["z", "never seen", "x", "never seen"])
    assert Counter(order) == Counter(["z", "never seen", "x", "never seen"])
    assert order.index("x") < order.index("z")
    dist = model.next_distribution(["unknown history"], ["never seen", "x"])
    assert sum(dist.values()) == pytest.approx(1.0)


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_through_json(fitted, kind):
    model = fitted[kind]
    again = models.get(kind).from_dict(json.loads(json.dumps(model.to_dict())))
    objs = [PLANTED[i] for i in (3, 1, 1, 7, 0)]
    assert again.order(objs) == model.order(objs)
    hist = [PLANTED[2], PLANTED[5]]
    assert again.next_distribution(hist, objs) == pytest.approx(model.next_distribution(hist, objs))


@pytest.mark.parametrize(
    ("kind", "field", "value"),
    [
        ("vmm", "vocabulary", "not a list"),
        ("vmm", "base_utility", [1.0]),
        ("vmm", "multipliers", {"a": 1}),
        ("vmm", "copies", "many"),
        ("plackett-luce", "utility", [0.0, float("nan")]),
        ("plackett-luce", "transition", [[0.0]]),
        ("plackett-luce", "same", None),
        ("attributes", "weights", [1.0, 2.0]),
        ("attributes", "features", ["log mass", "colour=red"]),
        ("attributes", "center", [0.0]),
        ("attributes", "trained", ["no such object"]),
        ("attributes", "objects", {}),
    ],
)
def test_from_dict_names_the_bad_field(fitted, kind, field, value):
    data = json.loads(json.dumps(fitted[kind].to_dict()))
    data[field] = value
    with pytest.raises(ModelError, match=rf"{kind}.*{field}"):
        models.get(kind).from_dict(data)


def test_from_dict_rejects_a_bad_vmm_context(fitted):
    data = json.loads(json.dumps(fitted["vmm"].to_dict()))
    data["multipliers"][0] = {"nobody": {PLANTED[0]: 1.0}}
    with pytest.raises(ModelError, match=r"multipliers\[0\].*nobody"):
        models.get("vmm").from_dict(data)
    data["multipliers"][0] = {PLANTED[0]: {PLANTED[1]: -1.0}}
    with pytest.raises(ModelError, match=r"multipliers\[0\]"):
        models.get("vmm").from_dict(data)


def test_from_dict_rejects_bad_attributes_inside_the_model(fitted):
    data = json.loads(json.dumps(fitted["attributes"].to_dict()))
    data["objects"][PLANTED[0]]["mass_g"] = -3
    with pytest.raises(ModelError, match=r"mass_g"):
        models.get("attributes").from_dict(data)


@pytest.mark.parametrize("kind", KINDS)
def test_fit_refuses_what_it_cannot_learn_from(kind):
    with pytest.raises(ModelError, match="two distinct objects"):
        models.get(kind)().fit([[KEYS[0]], [KEYS[0], KEYS[0]]])
    with pytest.raises(ModelError, match="l2"):
        models.get(kind)(l2=-1).fit(planted_orders(10))


def test_options_are_stored_and_unknown_options_refused():
    data = planted_orders(30)
    model = models.get("plackett-luce")(l2_transition=50).fit(data)
    assert model.to_dict()["options"]["l2_transition"] == 50
    with pytest.raises(TypeError, match="l2_transtion"):  # a typo is no longer accepted and recorded as applied
        models.get("plackett-luce")(l2_transtion=50)
    with pytest.raises(ModelError, match="'attributes'"):
        models.get("plackett-luce")().set_params(attributes="meant for another family")
    assert models.get("vmm")(depth=1).fit(data).to_dict()["options"]["depth"] == 1
    with pytest.raises(ModelError, match="depth"):
        models.get("vmm")(depth=1.5).fit(data)


def test_vmm_multipliers_are_estimated_against_availability():
    """After ``a``, ``b`` is picked whenever it is still there, though ``a -> c`` is the commoner raw transition.

    A chain normalising raw counts would say ``c`` follows ``a`` (30 of 40 times); the choice-based estimate
    sees that ``c`` was only picked after ``a`` when ``b`` was gone.
    """
    a, b, c = KEYS[:3]
    data = [[c, b]] * 20 + [[a, b, c]] * 10 + [[a, c]] * 30
    model = models.get("vmm")(depth=1).fit(data)
    row = model.multipliers_[0][(a,)]
    assert row[b] > 1.5
    assert row[c] < 0.5
    assert model.next_distribution([], [b, c])[c] > 0.5  # without context c comes before b
    assert model.next_distribution([a], [b, c])[b] > 0.7


def test_planner_and_model_file_use_the_families(tmp_path):
    from packseq.modelfile import load_model, save_model
    from packseq.planning.planner import Planner
    from packseq.training import train_model

    model = train_model(planted_orders(), families=KINDS)
    path = tmp_path / "model.json"
    save_model(model, path)
    again = load_model(path)
    objs = [PLANTED[i] for i in (4, 0, 2)]
    for kind in KINDS:
        assert Planner(again, method=kind, max_length=None).predict(objs) == [PLANTED[0], PLANTED[2], PLANTED[4]]
