"""Sampling from every order model (issue 13): seeded draws repeat, other seeds differ, the default stays put."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from packseq.errors import InputError
from packseq.models.base import OrderModel
from packseq.planning.options import PlanOptions, get_method
from packseq.planning.planner import Planner
from tests.fixtures.server_support import OBJECTS, make_model

# copies make the sampler's bookkeeping non-trivial
TABLE = [*OBJECTS, "banana", "strawberry", "mug"]


@pytest.fixture(scope="module")
def model():
    return make_model()


def _methods(model) -> list[str]:
    return [m for m in model.methods if m != "random"]


def test_every_method_samples_reproducibly_and_seeds_differ(model) -> None:
    for method in _methods(model):
        plans = {seed: Planner(model, method=method, sample=True, seed=seed).plan(TABLE).plan for seed in range(12)}
        again = Planner(model, method=method, sample=True, seed=3).plan(TABLE).plan
        assert again == plans[3], method
        assert len({tuple(p) for p in plans.values()}) > 1, method  # twelve seeds, never one order
        for plan in plans.values():
            assert Counter(plan) == Counter(model.resolve(o) for o in TABLE), method


def test_deterministic_is_still_the_default(model) -> None:
    for method in _methods(model):
        if method == "sample":
            continue
        planner = Planner(model, method=method)
        assert not planner.sample
        assert planner.plan(TABLE).plan == Planner(model, method=method, seed=5).plan(TABLE).plan


def test_family_sampler_matches_next_distribution(model) -> None:
    """The batched sampler of the logit families draws exactly what the generic step-by-step walk draws."""
    names = [model.resolve(o) for o in TABLE]
    for kind, family in model.families.items():
        for seed in range(5):
            fast = family.sample(names, rng=np.random.default_rng(seed), temperature=0.7)
            slow = OrderModel.sample(family, names, rng=np.random.default_rng(seed), temperature=0.7)
            assert fast == slow, kind


def test_sampled_first_object_follows_the_distribution(model) -> None:
    """At temperature 1 the first object's frequency matches next_distribution; colder is sharper."""
    family = model.families["attributes"]
    names = sorted({model.resolve(o) for o in OBJECTS})
    expected = family.next_distribution([], names)
    rng = np.random.default_rng(0)
    draws = Counter(family.sample(names, rng=rng)[0] for _ in range(3000))
    for obj, p in expected.items():
        assert abs(draws[obj] / 3000 - p) < 0.03, (obj, p, draws[obj])
    best = max(expected, key=expected.__getitem__)
    cold = Counter(family.sample(names, rng=rng, temperature=0.2)[0] for _ in range(500))
    assert cold[best] / 500 > expected[best]


def test_a_temperature_must_be_positive(model) -> None:
    family = model.families["position"]
    for bad in (0, -1.0, float("nan"), True):
        with pytest.raises(InputError, match="temperature"):
            family.sample(["banana", "mug"], temperature=bad)


def test_the_model_files_temperature_is_used_unless_one_is_given(model) -> None:
    import copy

    tuned = copy.copy(model)
    tuned.temperatures = {"attributes": 0.5, "chain": 2.0}
    assert Planner(tuned, method="attributes", sample=True).temperature == 0.5
    assert Planner(tuned, method="beam", sample=True).temperature == 2.0
    assert Planner(tuned, method="attributes", sample=True, temperature=3.0).temperature == 3.0
    assert Planner(tuned, method="vmm", sample=True).temperature == 1.0


def test_sampled_requests_are_not_deterministic(model) -> None:
    spec = get_method("attributes", model.families)
    assert spec.is_deterministic(PlanOptions())
    assert not spec.is_deterministic(PlanOptions(sample=True))
    assert spec.is_deterministic(PlanOptions(sample=True, seed=1))


def test_the_service_does_not_cache_sampled_answers(model) -> None:
    from fastapi.testclient import TestClient

    from packseq.server.app import create_app

    with TestClient(create_app(model)) as client:
        seen = set()
        for _ in range(12):
            body = client.post("/v1/plan", json={"objects": TABLE, "sample": True}).json()
            seen.add(tuple(body["plan"]))
        assert len(seen) > 1
        one = client.post("/v1/plan", json={"objects": TABLE, "sample": True, "seed": 4}).json()["plan"]
        assert one == Planner(model, sample=True, seed=4).plan(TABLE).plan
        fixed = {tuple(client.post("/v1/plan", json={"objects": TABLE}).json()["plan"]) for _ in range(3)}
        assert fixed == {tuple(Planner(model).plan(TABLE).plan)}


def test_the_cli_samples(model, tmp_path) -> None:
    from packseq.cli.main import main
    from packseq.modelfile import save_model

    path = save_model(model, tmp_path / "m.json")
    base = ["plan", *TABLE, "--model", str(path), "--json", "--sample", "--seed", "7"]
    assert main(base) == 0
    assert main([*base, "--temperature", "0.5", "--method", "vmm"]) == 0


def test_study_conditions_name_sampled_methods() -> None:
    from packseq.study.schedule import parse_conditions

    methods = ["beam", "sample", "attributes", "plackett-luce"]
    found = {c.name: c for c in parse_conditions("attributes-sample,plackett-luce-sample-3,sample,beam-3", methods)}
    assert found["attributes-sample"].method == "attributes" and found["attributes-sample"].sample
    assert found["plackett-luce-sample-3"].max_length == 3 and found["plackett-luce-sample-3"].sample
    assert not found["sample"].sample and found["sample"].method == "sample"  # the chain's own sampler stays
    assert "sample" not in found["beam-3"].to_dict()  # configs written before issue 13 read alike
    assert found["attributes-sample"].to_dict()["sample"] is True
