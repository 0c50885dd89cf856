"""Whole-episode planning, sessions with stack detection, name resolution, family methods."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from packseq.catalogue import CATALOGUE, START
from packseq.errors import InputError, UnknownObjectError
from packseq.markov.chain import MarkovChain
from packseq.model import Model
from packseq.models.base import OrderModel
from packseq.planning.planner import DEFAULT_STACK_HEIGHT, Plan, Planner
from packseq.training import train_model

CRACKER, SUGAR, SOUP, BANANA, STRAWBERRY, BREAD = (
    "003 cracker box",
    "004 sugar box",
    "005 tomato soup can",
    "011 banana",
    "012 strawberry",
    "101 bread",
)
TRAINING = [(CRACKER, SUGAR, SOUP, BANANA, STRAWBERRY, BREAD)] * 6 + [(CRACKER, SOUP, SUGAR, BANANA, BREAD)] * 4


@pytest.fixture(scope="module")
def model() -> Model:
    return train_model(TRAINING, min_support=0.1, families=[], source="tests")


class ReverseName(OrderModel):
    """A stand-in family: reverse alphabetical order (not registered, so it can't leak into other tests)."""

    kind = "reverse-name"

    def fit(self, sequences: Any) -> ReverseName:
        self.fitted_ = True
        return self

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        distinct = sorted(set(remaining), reverse=True)
        return {o: (1.0 if i == 0 else 0.0) for i, o in enumerate(distinct)}

    def order(self, objects: Sequence[str], *, history: Sequence[str] = (), rng: Any = None) -> list[str]:
        return sorted(objects, reverse=True)

    def to_dict(self) -> dict[str, Any]:
        return {}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReverseName:
        return cls()


def test_predict_is_one_chunk_and_plan_orders_everything(model):
    planner = Planner(model, max_length=3)
    objects = ["bread", "strawberry", "banana", "tomato soup can", "sugar box", "cracker box"]
    assert planner.predict(objects) == [CRACKER, SUGAR, SOUP]
    result = planner.plan(objects)
    assert result.plan == [CRACKER, SUGAR, SOUP, BANANA, STRAWBERRY, BREAD]
    assert result.chunks == [[CRACKER, SUGAR, SOUP], [BANANA, STRAWBERRY, BREAD]]
    assert result.unreachable == []
    assert result.to_dict() == {"plan": result.plan, "chunks": result.chunks, "unreachable": []}


def test_each_chunk_restarts_at_start(model):
    # Beam-1: after the cracker box the chain would go on to the sugar box; a new chunk starts from <start>
    planner = Planner(model, max_length=1)
    result = planner.plan([SUGAR, CRACKER, BANANA])
    assert result.chunks == [[CRACKER], [SUGAR], [BANANA]]


def test_unreachable_objects_go_last_in_the_given_order_and_are_listed(model):
    # the mug and the golf ball are catalogue objects the model never saw: not errors, but unreachable
    planner = Planner(model, max_length=3)
    result = planner.plan(["golf ball", "bread", "mug", "cracker box", "golf ball"])
    assert result.plan == [CRACKER, BREAD, "058 golf ball", "025 mug", "058 golf ball"]
    assert result.unreachable == ["058 golf ball", "025 mug", "058 golf ball"]
    assert result.chunks[-1] == ["058 golf ball", "025 mug", "058 golf ball"]
    assert planner.predict(["mug"]) == []


def test_beam_n_is_one_long_chunk(model):
    result = Planner(model, max_length=None).plan([BREAD, BANANA, SUGAR, CRACKER])
    assert result.chunks == [[CRACKER, SUGAR, BANANA, BREAD]]


def test_names_resolve_through_the_catalogue_for_boxed_models(model):
    planner = Planner(model)
    assert planner.predict(["003", "Sugar Box"]) == [CRACKER, SUGAR]
    with pytest.raises(UnknownObjectError, match="did you mean"):
        planner.plan(["crackr box"])


def test_names_resolve_through_the_vocabulary_for_other_models():
    m = train_model([("Flour", "Eggs"), ("Flour", "Milk", "Eggs")] * 3, min_support=0.1, families=[])
    assert m.names == "vocabulary"
    planner = Planner(m, max_length=None)
    assert planner.predict(["eggs", "flour"]) == ["Flour", "Eggs"]
    with pytest.raises(UnknownObjectError, match="model vocabulary"):
        planner.predict(["sugar"])


def test_family_methods_order_everything_and_chunks_are_cut(model):
    with_family = Model(model.chain, {"reverse-name": ReverseName()}, {}, model.vocabulary, {}, "catalogue")
    planner = Planner(with_family, method="reverse-name", max_length=2)
    objects = [CRACKER, BREAD, BANANA, "025 mug", SOUP]
    result = planner.plan(objects)
    assert result.plan == sorted(objects, reverse=True)
    assert result.chunks == [result.plan[:2], result.plan[2:4], result.plan[4:]]
    assert result.unreachable == []  # a family places every object itself
    assert planner.predict(objects) == result.plan[:2]


def test_random_method_is_seeded(model):
    objects = [CRACKER, BREAD, BANANA, SOUP, SUGAR]
    a = Planner(model, method="random", seed=5).plan(objects)
    assert a == Planner(model, method="random", seed=5).plan(objects)
    assert Counter(a.plan) == Counter(objects)
    assert len({tuple(Planner(model, method="random", seed=s).plan(objects).plan) for s in range(20)}) > 3


def test_sample_method_is_seeded(model):
    p = Planner(model, method="sample", seed=11, temperature=2.0)
    assert p.plan(TRAINING[0]) == p.plan(TRAINING[0])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"method": "nope"},
        {"beam_width": 0},
        {"max_length": -1},
        {"temperature": -1.0},
        {"stack_height": 0},
        {"seed": -3},
    ],
)
def test_bad_options_name_the_option(model, kwargs):
    with pytest.raises(InputError, match=next(iter(kwargs))):
        Planner(model, **kwargs)


def test_session_follows_chunks_and_restarts_on_a_stack(model):
    planner = Planner(model, max_length=3)
    session = planner.start([BREAD, STRAWBERRY, BANANA, SOUP, SUGAR, CRACKER])
    assert session.next == [CRACKER, SUGAR, SOUP]
    assert not session.done
    assert session.placed(CRACKER, 0.1) == [SUGAR, SOUP]
    # a placement at the stack height ends the chunk: what is left starts again from <start>
    after = session.placed(SUGAR, DEFAULT_STACK_HEIGHT)
    assert after == [SOUP, BANANA, STRAWBERRY]
    assert session.replans == 1
    assert session.chunks == [[CRACKER, SUGAR, SOUP], [SOUP, BANANA, STRAWBERRY]]
    # an off-plan placement is allowed; the chunk continues without it
    assert session.placed("banana", 0.2) == [SOUP, STRAWBERRY]
    session.placed(SOUP, 0.3)
    assert session.placed(STRAWBERRY, 0.4) == [BREAD]  # chunk used up: next prediction
    assert session.remaining == [BREAD]
    assert session.placed(BREAD) == []
    assert session.done
    assert [o for o, _ in session.history] == [CRACKER, SUGAR, BANANA, SOUP, STRAWBERRY, BREAD]


def test_session_below_the_stack_height_keeps_the_chunk(model):
    session = Planner(model, max_length=3, stack_height=0.9).start([SOUP, SUGAR, CRACKER, BANANA])
    assert session.placed(CRACKER, 0.89) == [SUGAR, SOUP]
    assert session.replans == 0


def test_session_refuses_objects_not_left(model):
    session = Planner(model).start([CRACKER, SUGAR])
    session.placed(CRACKER, 0.0)
    with pytest.raises(InputError, match="not left to pack"):
        session.placed(CRACKER, 0.0)
    with pytest.raises(InputError, match="height"):
        session.placed(SUGAR, float("nan"))


def test_session_places_unreachable_objects_last(model):
    session = Planner(model, max_length=3).start(["mug", CRACKER])
    assert session.unreachable == ["025 mug"]
    assert session.next == [CRACKER]
    assert session.placed(CRACKER, 0.1) == ["025 mug"]


def test_session_replay_is_deterministic_for_a_seed(model):
    objects = list(TRAINING[0])
    runs = []
    for _ in range(2):
        s = Planner(model, method="sample", seed=4, max_length=2).start(objects)
        seen = []
        while not s.done:
            seen.append(tuple(s.next))
            s.placed(s.next[0], 0.5)
        runs.append(seen)
    assert runs[0] == runs[1]


@st.composite
def chain_models(draw):
    keys = list(CATALOGUE.keys[:6])
    seqs = draw(st.lists(st.lists(st.sampled_from(keys), min_size=1, max_size=7), min_size=1, max_size=12))
    return train_model(seqs, min_support=draw(st.sampled_from([0.0, 0.2, 0.5])), families=[])


@settings(max_examples=60, deadline=None)
@given(
    chain_models(),
    st.lists(st.sampled_from(list(CATALOGUE.keys[:8])), max_size=10),
    st.sampled_from(["beam", "greedy", "sample", "random"]),
    st.one_of(st.none(), st.integers(1, 4)),
)
def test_a_plan_is_always_a_permutation_of_the_input(model_, objects, method, max_length):
    planner = Planner(model_, method=method, max_length=max_length, seed=1)
    result = planner.plan(objects)
    assert Counter(result.plan) == Counter(objects)
    assert [o for chunk in result.chunks for o in chunk] == result.plan
    assert all(chunk for chunk in result.chunks)
    assert max_length is None or all(len(c) <= max_length for c in result.chunks)
    assert not Counter(result.unreachable) - Counter(objects)
    if result.unreachable:
        assert result.plan[-len(result.unreachable) :] == result.unreachable


def test_planning_a_40_object_query_on_a_10000_state_chain():
    rng = np.random.default_rng(0)
    n = 10_000
    names = [f"o{i:05d}" for i in range(n)]
    transitions = {START: {names[i]: 0.01 for i in range(100)}}
    for i in range(n - 1):
        targets = sorted({min(int(t), n - 1) for t in i + rng.integers(1, 40, size=5)})
        transitions[names[i]] = {names[t]: 1 / len(targets) for t in targets}
    chain = MarkovChain.from_probabilities(transitions, states=[START, *names])
    model = Model(chain, {}, {}, tuple(names), {}, "vocabulary")
    objects = [names[i] for i in rng.choice(n, size=40, replace=False)]
    result = Planner(model).plan(objects)
    assert isinstance(result, Plan)
    assert Counter(result.plan) == Counter(objects)
    assert len(chain._cache) < 200  # only the tables this query needed were built
