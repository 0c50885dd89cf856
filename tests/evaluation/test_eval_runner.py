"""The harness on synthetic data: planted orders, grouping, the random baseline's expectations, chain states."""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from packseq import models
from packseq.catalogue import CATALOGUE, START
from packseq.errors import InputError
from packseq.evaluation import EvalScene, evaluate, evaluate_unseen, grouped_folds, metrics, resolve_methods
from packseq.evaluation.methods import RANDOM_DRAWS, ChainMethod, FitContext, RandomMethod, fit_method, restarted_chain
from packseq.models.base import OrderModel

GLOBAL = CATALOGUE.keys  # the planted order: every scene packs a subset of it, in this order
BASELINES = ["random", "position", "precedence", "greedy", "beam-n", "beam-3"]


def planted_scenes(groups: int = 12, per_group: int = 3, seed: int = 0, copies: float = 0.2) -> list[EvalScene]:
    """Each scene: a random subset of 6-12 objects, packed in the global order (with copies, adjacent)."""
    rng = random.Random(seed)
    out = []
    for g in range(1, groups + 1):
        for s in range(1, per_group + 1):
            chosen = sorted(rng.sample(range(len(GLOBAL)), rng.randint(6, 12)))
            order: list[str] = []
            for i in chosen:
                order.extend([GLOBAL[i]] * (2 if rng.random() < copies else 1))
            out.append(EvalScene(f"p{g}_s{s}", g, tuple(order)))
    return out


@pytest.fixture(scope="module")
def planted_result():
    scenes = planted_scenes()
    return evaluate(grouped_folds(scenes, 3, seed=0), BASELINES, seed=0)


def test_planted_order_is_recovered_by_the_right_models(planted_result):
    s = planted_result.summary
    for name in ("position", "precedence"):  # the models of "one global order"
        assert s[name]["kendall_tau"].mean > 0.95, name
        assert s[name]["footrule"].mean > 0.95, name
        assert s[name]["next_top1"].mean > 0.9, name
    # random is exactly 0 in expectation; its footrule similarity sits near 1/3, far below the models
    assert s["random"]["kendall_tau"].mean == 0.0
    assert 0.2 < s["random"]["footrule"].mean < 0.45
    # the chain learns the order only through observed neighbours: a decoder that jumps over an object it
    # has no direct transition to can never come back to it, so it is well above random but not near 1
    for name in ("position", "precedence", "greedy", "beam-n", "beam-3"):
        assert s[name]["kendall_tau"].lo > 0.5, name
        assert s[name]["nll"].mean < s["random"]["nll"].mean, name
    # every interval brackets its mean and stays in the metric's range
    for name in BASELINES:
        for metric, iv in s[name].items():
            assert iv.lo <= iv.mean <= iv.hi, (name, metric)
            if metric != "nll":
                assert iv.lo >= -1.0 and iv.hi <= 1.0


def test_a_fixed_order_is_learnt_exactly_by_every_model():
    order = tuple(GLOBAL[:8])
    scenes = [EvalScene(f"p{g}_s1", g, order) for g in range(1, 7)]
    result = evaluate(grouped_folds(scenes, 3), BASELINES)
    for name in BASELINES[1:]:
        for metric in ("kendall_tau", "footrule", "first_object", "next_top1", "next_top3"):
            assert result.summary[name][metric].mean == pytest.approx(1.0), (name, metric)
    assert result.summary["random"]["first_object"].mean == pytest.approx(1 / 8)
    assert result.summary["random"]["nll"].mean == pytest.approx(np.mean([math.log(d) for d in range(8, 1, -1)]))


def test_json_shape(planted_result):
    doc = planted_result.to_json()
    assert set(doc) == {"methods", "folds", "scenes"}
    assert doc["folds"] == 3 and doc["scenes"] == 36
    assert list(doc["methods"]) == BASELINES
    for figures in doc["methods"].values():
        assert list(figures) == ["kendall_tau", "footrule", "first_object", "next_top1", "next_top3", "nll"]
        for value in figures.values():
            assert set(value) == {"mean", "ci95"} and len(value["ci95"]) == 2


def test_folds_never_split_a_participant():
    scenes = planted_scenes(groups=11, per_group=1) + planted_scenes(groups=4, per_group=5, seed=2)
    scenes = [EvalScene(f"{s.name}-{i}", s.group, s.order) for i, s in enumerate(scenes)]
    folds = grouped_folds(scenes, 4, seed=7)
    tested = [s.name for f in folds for s in f.test]
    assert sorted(tested) == sorted(s.name for s in scenes)  # every scene tested exactly once
    for f in folds:
        assert {s.group for s in f.train}.isdisjoint({s.group for s in f.test})
        assert len(f.train) + len(f.test) == len(scenes)
    sizes = [len(f.test) for f in folds]
    assert max(sizes) - min(sizes) <= 5  # balanced up to the largest group
    again = grouped_folds(scenes, 4, seed=7)
    assert [[s.name for s in f.test] for f in again] == [[s.name for s in f.test] for f in folds]
    with pytest.raises(InputError, match="exceeds"):
        grouped_folds(scenes, 16)
    with pytest.raises(InputError, match="at least 2"):
        grouped_folds(scenes, 1)


def test_random_expectations_match_brute_force():
    actual = ["a", "a", "b", "c", "c", "c", "d", "e"]
    expected = RandomMethod().score(actual, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    draws = [list(rng.permutation(actual)) for _ in range(4000)]
    taus = [metrics.kendall_tau(d, actual) for d in draws]
    assert expected["kendall_tau"] == 0.0
    assert abs(np.mean(taus)) < 0.02  # the exact expectation is 0 (reversal symmetry)
    assert expected["first_object"] == pytest.approx(np.mean([d[0] == "a" for d in draws]), abs=0.02)
    assert expected["footrule"] == pytest.approx(np.mean([metrics.footrule(d, actual) for d in draws]), abs=0.02)
    # distinct objects left at the scored steps: 5 5 4 3 3 3 2 (the last step is forced)
    ds = [5, 5, 4, 3, 3, 3, 2]
    assert expected["next_top1"] == pytest.approx(np.mean([1 / d for d in ds]))
    assert expected["next_top3"] == pytest.approx(np.mean([min(3, d) / d for d in ds]))
    assert expected["nll"] == pytest.approx(np.mean([math.log(d) for d in ds]))
    assert RANDOM_DRAWS >= 100


def test_random_unseen_position_error_is_its_expectation():
    actual = ["a", "b", "c", "d", "e"]  # 'a' truly first: E|U - 0| over a uniform slot of 5 = mean(0, .25, .5, .75, 1)
    error, tau, note = RandomMethod().score_unseen(actual, "a", np.random.default_rng(0))
    assert error == pytest.approx(0.5, abs=0.05)
    assert tau == 0.0 and note is None


def test_restarted_chain_has_the_level_table_of_the_state():
    ctx = FitContext([tuple(s.order) for s in planted_scenes()])
    chain = fit_method("beam-n", ctx).chain
    for state in chain.states[1:6]:
        assert restarted_chain(chain, state).levels(START) == chain.levels(state)


def test_chain_teacher_forcing_states_and_smoothing():
    ctx = FitContext([tuple(s.order) for s in planted_scenes()])
    beam3 = fit_method("beam-3", ctx)
    beamn = fit_method("beam-n", ctx)
    assert isinstance(beam3, ChainMethod)
    a, b, c, d = GLOBAL[:4]
    assert [beam3.state(h) for h in ([], [a], [a, b], [a, b, c], [a, b, c, d])] == [START, a, b, START, d]
    assert [beamn.state(h) for h in ([], [a], [a, b, c])] == [START, a, c]
    assert beamn.state(["not in the chain"]) == START
    remaining = list(GLOBAL[4:10])
    ranking, probs = beamn.next_ranking([a, b, c, d], remaining)
    assert sorted(ranking) == sorted(remaining)
    assert ranking[0] == GLOBAL[4]  # the planted successor
    succ = beamn.chain.successors(d)
    weights = {o: succ.get(o, 0.0) + 0.01 for o in remaining}
    assert probs == pytest.approx({o: w / sum(weights.values()) for o, w in weights.items()})


class _ReverseAlphabet(OrderModel):
    """A deliberately silly family: proves any registered family is evaluated with no harness change."""

    kind = "test-reverse-alphabet"

    def fit(self, sequences: Sequence[Sequence[str]]) -> _ReverseAlphabet:
        self.fitted_ = True
        return self

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        distinct = sorted(set(remaining), reverse=True)
        weights = [2.0**-i for i in range(len(distinct))]
        return {o: w / sum(weights) for o, w in zip(distinct, weights, strict=True)}

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> _ReverseAlphabet:
        return cls()


@pytest.fixture
def extra_family():
    from packseq.models import base

    models.register(_ReverseAlphabet)
    yield _ReverseAlphabet.kind
    base._REGISTRY.pop(_ReverseAlphabet.kind, None)


def test_any_registered_family_is_evaluated(extra_family):
    assert extra_family in resolve_methods(None)
    scenes = planted_scenes(groups=10, per_group=3)
    result = evaluate(grouped_folds(scenes, 2), ["position", extra_family])
    # the planted order is the catalogue's, and reverse-alphabetical is close to its reverse
    assert result.summary[extra_family]["kendall_tau"].mean < -0.5
    assert result.summary[extra_family]["nll"].mean is not None
    assert result.summary["position"]["kendall_tau"].mean > 0.9


def test_resolve_methods():
    # beam is the beam decoder with the default max_length 3, as in packseq plan: Beam-3 (no second row)
    assert resolve_methods("Beam-3, position,beam") == ["beam-3", "position"]
    assert resolve_methods("BEAM, Beam-N, beamn, uniform") == ["beam-3", "beam-n", "random"]
    assert resolve_methods(None)[: len(BASELINES)] == BASELINES
    with pytest.raises(InputError, match=r"unknown method 'nope'.*beam-3"):
        resolve_methods("beam-3,nope")
    with pytest.raises(InputError, match="empty"):
        resolve_methods(" , ")


def test_unseen_on_planted_orders():
    scenes = planted_scenes(groups=6, per_group=3)
    result = evaluate_unseen(grouped_folds(scenes, 3), ["random", "position", "beam-3"])
    overall = result.overall()
    # the position prior puts a never-seen object in the middle; random is worse on average
    assert overall["position"]["position_mae"].mean < overall["random"]["position_mae"].mean
    assert overall["position"]["kendall_tau"].mean > 0.7
    n_records = sum(1 for s in scenes for _ in set(s.order))
    assert len(result.records["position"]) == n_records  # every (object, scene containing it) once
    assert len(result.seen["position"]) == n_records
    # having seen the object in training places it far better (the planted order gives its exact rank)
    assert overall["position"]["seen_position_mae"].hi < overall["position"]["position_mae"].lo
    doc = result.to_json()
    assert set(doc["overall"]["beam-3"]) == {"position_mae", "seen_position_mae", "kendall_tau"}
    assert set(doc["objects"]) == {o for s in scenes for o in s.order}
    for entry in doc["objects"].values():
        assert entry["scenes"] >= 1
        mae = entry["methods"]["position"]["position_mae"]
        assert 0.0 <= mae["ci95"][0] <= mae["mean"] <= mae["ci95"][1] <= 1.0


def test_paired_difference(planted_result):
    diff = planted_result.difference("position", "random")
    s = planted_result.summary
    assert diff.mean == pytest.approx(s["position"]["kendall_tau"].mean - s["random"]["kendall_tau"].mean, abs=1e-6)
    assert diff.lo > 0.5
    same = planted_result.difference("beam-n", "beam-n", "next_top1")
    assert same.mean == same.lo == same.hi == 0.0
    with pytest.raises(InputError, match="not in this evaluation"):
        planted_result.difference("position", "nope")


class _Broken(_ReverseAlphabet):
    kind = "test-broken"

    def order(self, objects, *, history=(), rng=None):
        return list(objects)[1:]  # drops an object


def test_a_family_that_drops_objects_is_named():
    from packseq.errors import ModelError
    from packseq.models import base

    models.register(_Broken)
    try:
        with pytest.raises(ModelError, match=r"method 'test-broken' on scene p\d+_s\d+: .*not a permutation"):
            evaluate(grouped_folds(planted_scenes(groups=4, per_group=1), 2), ["test-broken"])
    finally:
        base._REGISTRY.pop(_Broken.kind, None)
