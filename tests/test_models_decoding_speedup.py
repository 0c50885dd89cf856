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
from collections import Counter

import numpy as np
import pytest

from packseq.catalogue import CATALOGUE, START
from packseq.modelfile import load_model
from packseq.models.attributes import AttributeModel
from packseq.models.ranking import PlackettLuceModel
from packseq.models.vmm import VariableOrderMarkovModel

KEYS = list(CATALOGUE.keys)
UNKNOWN = ["zz mystery box", "a strange thing"]
"""Names no model knows: unseen objects get neutral parameters, so several of them tie exactly."""


# --- the reference: the decoder and scorers before the speed-up -----------------------------------------


def ref_softmax(scores):
    w = np.exp(scores - scores.max())
    return w / w.sum()


def ref_attributes_scorer(self, types, context):
    idx = np.array([self.index_[self._key(c)] for c in types])
    phi = self.features_[idx]
    static = phi @ self.weights_ + self.residual_[idx]
    drift = phi @ self.slope_weights_
    n_shapes = len(self.shapes_)
    table = np.vstack([self.shape_transition_[:n_shapes], np.zeros((1, n_shapes)), self.shape_transition_[n_shapes]])
    rows = []
    for c in context:
        key = self.table_.key(c)
        rows.append(n_shapes if key is None else int(self.shape_of_[self.index_[key]]))
    rows.append(n_shapes + 1)
    transition = table[np.array(rows)][:, self.shape_of_[idx]]
    own = np.arange(len(types))

    def score(counts, back, progress):
        last = back[:, 0]
        return (
            static
            + drift * (progress - 0.5)
            + transition[last]
            + self.same_ * (last[:, None] == own)
            + self.copies_ * np.log(np.maximum(counts, 1.0))
        )

    return score


def ref_ranking_scorer(self, types, context):
    n = len(self.vocabulary_)
    kinds = np.array([self.index_.get(c, n) for c in types])
    rows = np.array([self.index_.get(c, n) for c in context] + [n + 1])
    utility, slope = self.utility_[kinds], self.slope_[kinds]
    transition = self.transition_[rows][:, kinds]
    own = np.arange(len(types))

    def score(counts, back, progress):
        last = back[:, 0]
        return (
            utility
            + slope * (progress - 0.5)
            + transition[last]
            + self.same_ * (last[:, None] == own)
            + self.copies_ * np.log(np.maximum(counts, 1.0))
        )

    return score


def ref_vmm_scorer(self, types, context):
    base = np.array([self.base_utility_[self.index_[c]] if c in self.index_ else 0.0 for c in types])
    names = [*context, START]
    depth = self.depth_

    def vector(ctx):
        row = self.multipliers_[len(ctx) - 1].get(tuple(names[j] for j in ctx))
        return np.log([row.get(t, 1.0) for t in types]) if row else np.zeros(len(types))

    first = np.array([vector((j,)) for j in range(len(names))]) if depth else None
    deeper = {}

    def score(counts, back, progress):
        s = base + self.copies_ * np.log(np.maximum(counts, 1.0))
        if first is None:
            return s
        s = s + first[back[:, 0]]
        for k in range(2, depth + 1):
            rows = []
            for ctx in map(tuple, back[:, :k].tolist()):
                v = deeper.get(ctx)
                if v is None:
                    v = deeper[ctx] = vector(ctx)
                rows.append(v)
            s = s + np.array(rows)
        return s

    return score


REF_SCORERS = {
    AttributeModel: ref_attributes_scorer,
    PlackettLuceModel: ref_ranking_scorer,
    VariableOrderMarkovModel: ref_vmm_scorer,
}


def ref_prepare(model, objects, history):
    types = sorted(set(objects))
    depth = max(1, int(model.context_depth_))
    recent = list(history[-depth:])
    chosen = set(types)
    context = types + [h for h in dict.fromkeys(recent) if h not in chosen]
    where = {name: i for i, name in enumerate(context)}
    back = [where[h] for h in reversed(recent)] + [len(context)] * (depth - len(recent))
    return types, REF_SCORERS[type(model)](model, types, context), np.asarray(back, dtype=np.int64)


def ref_next_distribution(model, history, remaining):
    left = Counter(remaining)
    types, scorer, back = ref_prepare(model, remaining, history)
    counts = np.array([[left[t] for t in types]], dtype=float)
    s = scorer(counts, back[None, :], len(history) / (len(history) + len(remaining)))[0]
    p = np.maximum(ref_softmax(s), 1e-300)
    p /= p.sum()
    return dict(zip(types, p.tolist(), strict=True))


def ref_order(model, objects, history=()):
    if not objects:
        return []
    width = max(1, int(model.beam_width_))
    left = Counter(objects)
    types, scorer, back0 = ref_prepare(model, objects, history)
    n_types, total, done = len(types), len(objects), len(history)
    counts = np.array([[left[t] for t in types]], dtype=float)
    back = back0[None, :]
    logp = np.zeros(1)
    picks = np.zeros((1, 0), dtype=np.int64)
    for t in range(total):
        s = scorer(counts, back, (done + t) / (done + total))
        s = np.where(counts > 0, s, -np.inf)
        peak = s.max(axis=1, keepdims=True)
        step = s - peak - np.log(np.exp(s - peak).sum(axis=1, keepdims=True))
        grown = (logp[:, None] + step).ravel()
        alive = np.flatnonzero(np.isfinite(grown))
        best = alive[np.argsort(-grown[alive], kind="stable")[:width]]
        beam, pick = np.divmod(best, n_types)
        logp = grown[best]
        counts = counts[beam].copy()
        counts[np.arange(len(best)), pick] -= 1
        back = np.concatenate([pick[:, None], back[beam, :-1]], axis=1)
        picks = np.concatenate([picks[beam], pick[:, None]], axis=1)
    return [types[i] for i in picks[0]]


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
    model = VariableOrderMarkovModel.fit(synthetic_orders(depth), depth=depth)
    assert model.depth_ == depth
    assert_same_decoding(model, random_cases(80, seed=10 + depth, unknown=True))


def test_a_freshly_fitted_ranking_model_with_unseen_objects_decodes_exactly():
    model = PlackettLuceModel.fit(synthetic_orders(7))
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
