"""The choice families' decoder and scorers as they were before the speed-up: the reference that
``tests/test_models_decoding_speedup.py`` checks the fast decoder against and that ``bench/models.py`` times
as its baseline. A beam search that rebuilds every score from the parameters at every step; kept simple on
purpose.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from packseq.catalogue import START
from packseq.models.attributes import AttributeModel
from packseq.models.ranking import PlackettLuceModel
from packseq.models.vmm import VariableOrderMarkovModel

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
