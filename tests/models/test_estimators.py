"""Every registered order-model family follows scikit-learn's estimator contract (docs/models.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from packseq import models
from packseq.catalogue import CATALOGUE
from packseq.catalogue.attributes import default_path
from packseq.errors import ModelError, NotFittedError, PackseqError
from packseq.model import Model
from packseq.planning import Planner
from packseq.training import train_model

KINDS = models.available()
KEYS = list(CATALOGUE.keys)

EXTRA_VALUES = {"beta": 2.0, "attributes": str(default_path())}
"""A non-default value for hyperparameters whose default (None) says nothing about their type."""


def orders(n: int = 60, seed: int = 0) -> list[list[str]]:
    """Noisy orders of catalogue objects with a preferred order (so every family learns something)."""
    rng = np.random.default_rng(seed)
    prefer = rng.normal(size=10)
    out = []
    for _ in range(n):
        items = rng.choice(10, size=int(rng.integers(3, 8)), replace=False).tolist()
        out.append([KEYS[i] for i in sorted(items, key=lambda i: prefer[i] + 0.5 * rng.normal())])
    return out


def defaults(kind: str) -> dict:
    return models.get(kind)().get_params()


def changed(kind: str) -> dict:
    """A non-default value for every hyperparameter of ``kind``."""
    out = {}
    for name, value in defaults(kind).items():
        if isinstance(value, bool):
            out[name] = not value
        elif isinstance(value, int):
            out[name] = value + 1
        elif isinstance(value, float):
            out[name] = value * 2
        elif name in EXTRA_VALUES:
            out[name] = EXTRA_VALUES[name]
    return out


@pytest.fixture(scope="module")
def fitted() -> dict[str, models.OrderModel]:
    data = orders()
    return {kind: models.get(kind)().fit(data) for kind in KINDS}


def test_every_family_is_covered():
    assert {"attributes", "plackett-luce", "position", "precedence", "vmm"} <= set(KINDS)
    for kind in KINDS:
        assert set(changed(kind)) == set(defaults(kind)), f"{kind}: give EXTRA_VALUES a value for its options"


@pytest.mark.parametrize("kind", KINDS)
def test_the_constructor_stores_the_hyperparameters_unchanged_and_nothing_else(kind):
    given = changed(kind)
    model = models.get(kind)(**given)
    assert model.get_params() == {**defaults(kind), **given}
    assert vars(model) == model.get_params()  # no logic in __init__: no derived or fitted state
    assert all(model.get_params()[k] is v for k, v in given.items())
    assert repr(model).startswith(type(model).__name__ + "(")


@pytest.mark.parametrize("kind", KINDS)
def test_set_params_round_trip(kind):
    model = models.get(kind)()
    given = changed(kind)
    assert model.set_params(**given) is model
    assert model.get_params() == {**defaults(kind), **given}
    assert models.get(kind)(**model.get_params()).get_params() == model.get_params()
    model.set_params(**defaults(kind))
    assert model.get_params() == defaults(kind)


@pytest.mark.parametrize("kind", KINDS)
def test_unknown_options_are_refused_by_name(kind):
    with pytest.raises(ModelError, match="'l2_transtion'"):
        models.get(kind)().set_params(l2_transtion=50)
    with pytest.raises(TypeError, match="l2_transtion"):
        models.get(kind)(l2_transtion=50)


@pytest.mark.parametrize("kind", KINDS)
def test_bad_values_name_the_option_at_fit(kind):
    for name in defaults(kind):
        with pytest.raises(ModelError, match=rf"{kind} model: option '{name}' must be"):
            models.get(kind)(**{name: [1, 2]}).fit(orders(10))


@pytest.mark.parametrize("kind", KINDS)
def test_an_unfitted_model_raises_not_fitted(kind):
    model = models.get(kind)()
    for use in (
        lambda: model.next_distribution([], [KEYS[0], KEYS[1]]),
        lambda: model.next_distribution([], []),
        lambda: model.order([KEYS[0], KEYS[1]]),
        lambda: model.order([]),
        model.to_dict,
    ):
        with pytest.raises(NotFittedError, match=f"{kind} model is not fitted"):
            use()
    assert issubclass(NotFittedError, ValueError) and issubclass(NotFittedError, AttributeError)
    assert issubclass(NotFittedError, PackseqError)
    assert not hasattr(model, "vocabulary_")  # NotFittedError is an AttributeError: hasattr still works


@pytest.mark.parametrize("kind", KINDS)
def test_fit_returns_self_sets_only_trailing_underscore_state_and_keeps_the_params(kind):
    given = changed(kind)
    model = models.get(kind)(**given)
    before = dict(vars(model))
    assert model.fit(orders()) is model
    assert model.get_params() == before  # fit validates the hyperparameters, it does not rewrite them
    state = set(vars(model)) - set(before)
    assert state, "fit set no fitted state"
    assert all(k.endswith("_") or k.startswith("_") for k in state), sorted(state)
    assert any(k.endswith("_") for k in state)


@pytest.mark.parametrize("kind", KINDS)
def test_refitting_forgets_the_previous_fit(kind):
    first, second = orders(seed=1), orders(seed=2)
    model = models.get(kind)().fit(first)
    objs = KEYS[:8]
    model.order(objs)  # fills any per-object-set cache
    model.fit(second)
    fresh = models.get(kind)().fit(second)
    assert model.order(objs) == fresh.order(objs)
    assert model.next_distribution(objs[:2], objs[2:]) == pytest.approx(fresh.next_distribution(objs[:2], objs[2:]))


@pytest.mark.parametrize("kind", KINDS)
def test_to_dict_from_dict_plans_identically(fitted, kind):
    model = fitted[kind]
    doc = json.loads(json.dumps(model.to_dict()))
    again = models.get(kind).from_dict(doc)
    assert again.to_dict() == doc
    rng = np.random.default_rng(4)
    for _ in range(20):
        objs = [KEYS[i] for i in rng.choice(12, size=int(rng.integers(1, 9))).tolist()]
        assert again.order(objs) == model.order(objs)
        assert again.next_distribution(objs[:1], objs) == pytest.approx(model.next_distribution(objs[:1], objs))
    chain = train_model(orders(), families=[]).chain
    plans = [
        Planner(Model(chain, {kind: m}, vocabulary=chain.vocabulary), method=kind).plan(KEYS[:6]).plan
        for m in (model, again)
    ]
    assert plans[0] == plans[1]


@pytest.mark.parametrize("kind", ["plackett-luce", "vmm", "attributes"])
def test_from_dict_refuses_an_unknown_option_in_the_file(fitted, kind):
    doc = json.loads(json.dumps(fitted[kind].to_dict()))
    doc["options"]["l2_transtion"] = 50
    with pytest.raises(ModelError, match="'l2_transtion'"):
        models.get(kind).from_dict(doc)


def test_the_options_applied_are_what_the_file_records():
    model = models.get("plackett-luce")(l2=5, beam_width=2.0).fit(orders())
    assert model.get_params()["l2"] == 5 and model.get_params()["beam_width"] == 2.0  # as given
    assert model.to_dict()["options"] == {"l2": 5.0, "l2_slope": 1.0, "l2_transition": 3.0, "beam_width": 2}
    again = models.get("plackett-luce").from_dict(model.to_dict())
    assert again.beam_width_ == 2 and again.get_params()["l2"] == 5.0


def test_planning_with_the_default_model_imports_no_scipy():
    code = (
        "import sys\n"
        "from packseq.cli.main import main\n"
        "assert main(['plan', 'banana', 'apple', '--json']) == 0\n"
        "import packseq.models\n"
        "packseq.models.available()\n"
        "print('scipy' in sys.modules, 'threadpoolctl' in sys.modules, file=sys.stderr)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)  # the plan was printed
    assert out.stderr.strip().splitlines()[-1] == "False False"
