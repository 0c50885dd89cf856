"""The choice families' fast decoder gives exactly what the straightforward step-by-step decoder gave.

The reference below is the decoder and the three scorers as they were before the speed-up (a beam search
that rebuilds every score from the parameters at every step), copied here verbatim in substance. The fast
path precomputes tables and caches them per object set; these tests compare it against the reference on the
shipped default model and on small fitted models over ~300 random multisets with copies, histories, unknown
objects and several beam widths: orders must be identical, next-object distributions equal to 1e-12.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from packseq.catalogue import CATALOGUE
from packseq.modelfile import load_model
from packseq.models.ranking import PlackettLuceModel
from packseq.models.vmm import VariableOrderMarkovModel
from tests.fixtures.bench import load_bench_module

_reference = load_bench_module("_reference_decoder")
ref_next_distribution, ref_order = _reference.ref_next_distribution, _reference.ref_order

KEYS = list(CATALOGUE.keys)
UNKNOWN = ["zz mystery box", "a strange thing"]
"""Names no model knows: unseen objects get neutral parameters, so several of them tie exactly."""


# --- random cases ---------------------------------------------------------------------------------------


def random_cases(n, *, seed, unknown=False):
    """Multisets of 1-30 objects (from few kinds, so with many copies, or from many) and short histories."""
    rng = np.random.default_rng(seed)
    pool = KEYS + (UNKNOWN if unknown else [])
    cases = []
    for _ in range(n):
        kinds = rng.choice(pool, size=int(rng.integers(1, len(pool) + 1)), replace=False).tolist()
        size = int(rng.integers(1, 31))
        objects = rng.choice(kinds, size=size).tolist()
        history = rng.choice(pool, size=int(rng.choice([0, 0, 1, 2, 3, 5]))).tolist()
        if unknown and rng.random() < 0.1:
            history.append("never heard of it")
        cases.append((objects, history))
    return cases


def assert_same_decoding(model, cases, *, check_distribution=True):
    for objects, history in cases:
        assert model.order(objects, history=history) == ref_order(model, objects, history), (objects, history)
        assert model.order(objects) == ref_order(model, objects), objects
        if check_distribution:
            got = model.next_distribution(history, objects)
            want = ref_next_distribution(model, history, objects)
            assert list(got) == list(want)
            assert np.allclose(list(got.values()), list(want.values()), rtol=0, atol=1e-12), (objects, history)


@pytest.fixture(scope="module")
def default_model():
    return load_model(None)


FAMILIES = ["attributes", "plackett-luce", "vmm"]


@pytest.mark.parametrize("kind", FAMILIES)
def test_default_model_decodes_exactly_as_the_reference(default_model, kind):
    model = default_model.families[kind]
    assert_same_decoding(model, random_cases(300, seed=1, unknown=kind != "attributes"))


@pytest.mark.parametrize("kind", FAMILIES)
@pytest.mark.parametrize("width", [1, 2, 5])
def test_other_beam_widths_decode_exactly_as_the_reference(default_model, kind, width):
    model = copy.copy(default_model.families[kind])
    model.beam_width_ = width
    assert_same_decoding(model, random_cases(60, seed=width, unknown=kind != "attributes"), check_distribution=False)


def test_attribute_model_accepts_aliases_and_unknown_history(default_model):
    model = default_model.families["attributes"]
    cases = [
        (["cracker box", "003 cracker box", "banana", "011 banana", "mug"], ["nothing known", "banana"]),
        (["cracker box"] * 4 + ["sugar box"], ["003 cracker box"]),
        (["banana"], []),
    ]
    assert_same_decoding(model, cases)


def test_repeated_calls_with_the_same_objects_stay_exact(default_model):
    """The per-object-set tables are cached: other histories and copies of the same kinds must not leak."""
    model = default_model.families["plackett-luce"]
    objects = KEYS[:6] * 2
    for history in ([], [KEYS[0]], [KEYS[10], KEYS[3]], UNKNOWN, [KEYS[5]] * 3):
        assert_same_decoding(model, [(objects, history), (objects[:7], history), (objects[::-1], history)])


def synthetic_orders(seed, n=120):
    rng = np.random.default_rng(seed)
    kinds = KEYS[:10]
    prefer = rng.normal(size=len(kinds))
    orders = []
    for _ in range(n):
        items = rng.choice(len(kinds), size=int(rng.integers(2, 12))).tolist()
        orders.append([kinds[i] for i in sorted(items, key=lambda i: prefer[i] + rng.normal())])
    return orders


@pytest.mark.parametrize("depth", [0, 1, 3])
def test_vmm_of_other_depths_decodes_exactly_as_the_reference(depth):
    model = VariableOrderMarkovModel(depth=depth).fit(synthetic_orders(depth))
    assert model.depth_ == depth
    assert_same_decoding(model, random_cases(80, seed=10 + depth, unknown=True))


def test_a_freshly_fitted_ranking_model_with_unseen_objects_decodes_exactly():
    model = PlackettLuceModel().fit(synthetic_orders(7))
    assert_same_decoding(model, random_cases(80, seed=20, unknown=True))


def test_models_with_warm_caches_still_pickle_and_copy(default_model):
    model = default_model.families["vmm"]
    objects = KEYS[:5] + KEYS[:2]
    want = model.order(objects)
    for other in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model)):
        assert other.order(objects) == want == ref_order(other, objects)


def test_the_paths_for_large_sets_decode_exactly_too(default_model, monkeypatch):
    """Without room for the precomputed tables, contexts are looked up per beam and fill levels broadcast."""
    from packseq.models import _choice, vmm

    monkeypatch.setattr(_choice, "TABLE_CELLS", 16)
    monkeypatch.setattr(vmm, "TABLE_CELLS", 16)
    monkeypatch.setattr(vmm, "MODEL_CELLS", 16)
    for kind in FAMILIES:
        model = copy.copy(default_model.families[kind])  # a copy starts without cached tables
        assert not any(key.startswith("_cached_") for key in vars(model))
        if kind == "vmm":
            assert model._tables(tuple(KEYS), tuple(KEYS)).dense == []  # every context order looked up lazily
        assert_same_decoding(model, random_cases(40, seed=30, unknown=kind != "attributes"))
