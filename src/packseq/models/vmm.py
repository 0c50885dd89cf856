"""Variable-order Markov model over choices: how the last few objects change what is picked from what is left.

The thesis's chain counts transitions ``a -> b`` and normalises them over *all* objects, then restricts the
result to the objects on the table. That estimate ignores availability: ``b`` may rarely follow ``a`` only
because ``b`` was usually packed already. A classic interpolated Kneser–Ney n-gram model inherits the same
flaw (on BoxED it orders worse than sorting by mean position, ``docs/models.md``). This family keeps the
n-gram idea, contexts of 0..``depth`` previous objects with backoff to shorter ones, but estimates every
context effect against what was actually available, PPM-style with counts instead of an optimiser:

* order 0: a context-free Plackett–Luce choice over the remaining multiset,
  ``P0(o | R) ∝ exp(u[o]) * copies(o)^b`` (penalised maximum likelihood);
* order k (context ``h`` = the last ``k`` objects, ``<start>`` padding the beginning): over the training
  steps whose context was ``h``, ``c(h, o)`` counts how often ``o`` was picked and ``e(h, o)`` is how often
  order ``k - 1`` expected it to be picked, given what was on the table each time. The multiplier
  ``m(h, o) = (c + a) / (e + a)`` is the posterior mean of a Gamma(a, a) prior centred on 1 ("as the shorter
  context says"), so a context seen once barely moves the estimate, and one seen often speaks for itself;
* ``P_k(o | h, R) ∝ P_{k-1}(o | h', R) * m(h, o)`` over the distinct remaining objects ``R``.

An unseen context or object has every multiplier at 1 and base utility 0: it falls back on the shorter
context, down to the neutral base.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Self

import numpy as np

from packseq.catalogue import START
from packseq.errors import ModelError
from packseq.models._choice import (
    TABLE_CELLS,
    Block,
    ChoiceModel,
    Design,
    StepScorer,
    Tables,
    build_steps,
    field_array,
    field_scalar,
    field_strings,
    fit_logit,
    group_normalise,
    row_probabilities,
)
from packseq.models.base import Sequences, register

__all__ = ["BackoffTables", "VariableOrderMarkovModel"]


MODEL_CELLS = 1 << 22
"""Largest dense table of one context order a model keeps for decoding (32 MiB; BoxED's order 2: 17,000 cells)."""

DEFAULTS: dict[str, float] = {"depth": 2, "prior": 1.0, "l2": 1.0, "beam_width": 3}
"""Longest context, Gamma prior strength ``a``, the base model's penalty and the decoder's beam width; depth and
prior as participant-grouped inner cross-validation of the next-object log-likelihood chose them on BoxED."""

_SEP = "\x1f"
"""Joins a context's object names into one JSON key (the ASCII unit separator cannot occur in a name)."""


class BackoffTables(Tables):
    """``s = base + log_copies[counts] + sum over k of log m_k(context of the last k objects)``.

    The first orders are dense tables over the call's context indices when small enough (a step is then one
    look-up per order); longer contexts are looked up per beam, as they are reached, and kept for the call.
    """

    def __init__(
        self,
        base: np.ndarray,
        dense: list[np.ndarray],
        depth: int,
        vector: Callable[[tuple[int, ...]], np.ndarray],
    ) -> None:
        self.base = base
        self.dense = dense
        self.depth = depth
        self.vector = vector

    def row(self, progress: float, copies: np.ndarray, back: list[int]) -> np.ndarray:
        """The scores of one partial order (``next_distribution``): the same sum, on vectors."""
        s: np.ndarray = self.base + copies
        for k in range(1, self.depth + 1):
            s += self.dense[k - 1][tuple(back[:k])] if k <= len(self.dense) else self.vector(tuple(back[:k]))
        return s

    def scorer(self, progress: np.ndarray, distinct: bool, width: int) -> StepScorer:
        """Scores do not depend on the fill level: ``progress`` is not used."""
        base, dense, depth, vector = self.base, self.dense, self.depth, self.vector
        seen: dict[tuple[int, ...], np.ndarray] = {}

        def score(t: int, copies: np.ndarray, back: list[np.ndarray]) -> np.ndarray:
            s: np.ndarray = base + copies
            for k in range(1, depth + 1):
                if k == 1 and dense:
                    s += dense[0].take(back[0], axis=0)
                    continue
                if k <= len(dense):
                    s += dense[k - 1][tuple(back[:k])]
                    continue
                rows = []
                for key in zip(*(b.tolist() for b in back[:k]), strict=True):
                    v = seen.get(key)
                    if v is None:
                        v = seen[key] = vector(key)
                    rows.append(v)
                s += np.array(rows)
            return s

        return score


@register
class VariableOrderMarkovModel(ChoiceModel):
    """Contexts of up to ``depth`` objects, each estimated against what was available, with backoff.

    ``depth``: longest context (0 = the base model alone); ``prior``: strength ``a`` of the Gamma prior on each
    multiplier; ``l2``: the base model's penalty; ``beam_width``: the decoder's beam.
    """

    kind = "vmm"

    def __init__(
        self,
        *,
        depth: int = 2,
        prior: float = DEFAULTS["prior"],
        l2: float = DEFAULTS["l2"],
        beam_width: int = 3,
    ) -> None:
        self.depth = depth
        self.prior = prior
        self.l2 = l2
        self.beam_width = beam_width

    def _validated(self) -> dict[str, Any]:
        """The hyperparameters as applied (and recorded in the model file's ``options``)."""
        return {
            "depth": self._integer("depth", minimum=0),
            "prior": self._positive("prior"),
            "l2": self._positive("l2"),
            "beam_width": self._integer("beam_width", minimum=1),
        }

    def fit(self, sequences: Sequences) -> Self:
        """Base by penalised likelihood, then each context order's multipliers; see the module docstring."""
        opts = self._validated()
        depth = opts["depth"]
        vocabulary = sorted({o for seq in sequences for o in seq})
        if len(vocabulary) < 2:
            raise ModelError("vmm model: training orders must contain at least two distinct objects")
        index = {o: i for i, o in enumerate(vocabulary)}
        n = len(vocabulary)
        steps = build_steps(sequences, index, depth=max(depth, 1))
        log_count = np.log(steps.count)[:, None]
        theta = fit_logit(
            Design(blocks=[Block("utility", steps.obj, n, opts["l2"])], dense=log_count, dense_l2=opts["l2"]), steps
        )
        utility, copies = theta["utility"], float(theta["dense"][0])
        prob = row_probabilities(utility[steps.obj] + copies * log_count[:, 0], steps)
        chosen = steps.chosen.astype(float)
        names = [*vocabulary, START]
        multipliers: list[dict[tuple[str, ...], dict[str, float]]] = []
        a = opts["prior"]
        for k in range(1, depth + 1):
            # one integer per (context of the last k objects, candidate); radix n + 1 covers <start>
            code = steps.obj.copy()
            for j in range(k):
                code = code * (n + 1) + steps.back[:, j]
            keys, inverse = np.unique(code, return_inverse=True)
            c = np.bincount(inverse, weights=chosen)
            e = np.bincount(inverse, weights=prob)
            m = (c + a) / (e + a)
            prob = group_normalise(prob * m[inverse], steps)
            table: dict[tuple[str, ...], dict[str, float]] = {}
            for key, value in zip(keys.tolist(), m.tolist(), strict=True):
                ctx = []
                for _ in range(k):
                    key, last = divmod(key, n + 1)
                    ctx.append(names[last])
                table.setdefault(tuple(reversed(ctx)), {})[vocabulary[key]] = value
            multipliers.append(table)
        return self._set_state(vocabulary, utility, copies, multipliers, opts)

    def _set_state(
        self,
        vocabulary: Sequence[str],
        base_utility: np.ndarray,
        copies: float,
        multipliers: Sequence[dict[tuple[str, ...], dict[str, float]]],
        options: dict[str, Any],
    ) -> Self:
        self._forget()
        self.vocabulary_ = list(vocabulary)
        self.index_ = {o: i for i, o in enumerate(self.vocabulary_)}
        self.base_utility_ = np.asarray(base_utility, dtype=float)
        self.copies_ = float(copies)
        self.multipliers_ = [dict(level) for level in multipliers]
        """``multipliers_[k - 1][context of the last k objects, most recent first][o]``."""
        self.options_ = dict(options)
        self.depth_ = len(self.multipliers_)
        self.context_depth_ = max(1, self.depth_)
        self.beam_width_ = int(options["beam_width"])
        return self

    def _tables(self, types: tuple[str, ...], context: tuple[str, ...]) -> BackoffTables:
        n = len(self.vocabulary_)
        kinds = np.array([self.index_.get(c, n) for c in types])  # n: an unseen object (base 0, multipliers 1)
        base = self._cached("base", lambda: np.append(self.base_utility_, 0.0))[kinds]
        names = [*context, START]
        where = self._cached("where", lambda: {**self.index_, START: n})
        ctx = np.array([where.get(c, n + 1) for c in names])  # n + 1: a name the model never saw
        dense = []
        for k in range(1, min(self.depth_, 2) + 1):
            full = self._dense(k)
            if full is None or len(names) ** k * len(types) > TABLE_CELLS:
                break
            code = ctx  # row of each k-tuple of context indices in `full` viewed as (contexts, objects)
            for _ in range(k - 1):
                code = (code[:, None] * (n + 2) + ctx).ravel()
            rows = full.reshape(-1, n + 1).take(code, axis=0)[:, kinds]
            dense.append(rows.reshape((len(names),) * k + (len(types),)))

        def vector(back: tuple[int, ...]) -> np.ndarray:
            row = self.multipliers_[len(back) - 1].get(tuple(names[j] for j in back))
            return np.log([row.get(t, 1.0) for t in types]) if row else np.zeros(len(types))

        return BackoffTables(base, dense, self.depth_, vector)

    def _dense(self, k: int) -> np.ndarray | None:
        """Order ``k``'s log-multipliers as one array over (context names..., object), built on first use.

        Axes of names have ``<start>`` at index ``n`` and a zero row ``n + 1`` for a name the model never saw;
        the object axis a zero column ``n`` for an unseen object; absent entries are 0 (= log 1). ``None`` when
        the array would exceed :data:`MODEL_CELLS` (such contexts are then looked up as they are reached).
        """
        cache: dict[int, np.ndarray | None] = self._cached("levels", dict)
        if k not in cache:
            n = len(self.vocabulary_)
            if (n + 2) ** k * (n + 1) > MODEL_CELLS:
                cache[k] = None
            else:
                table = np.zeros((n + 2,) * k + (n + 1,))
                where = {**self.index_, START: n}
                for context, row in self.multipliers_[k - 1].items():
                    at = tuple(where[c] for c in context)
                    table[at][[self.index_[o] for o in row]] = np.log(list(row.values()))
                cache[k] = table
        return cache[k]

    def to_dict(self) -> dict[str, Any]:
        """Vocabulary, base utilities, copies coefficient, multipliers per order (contexts joined by U+001F)."""
        self._check_fitted()
        return {
            "kind": self.kind,
            "vocabulary": self.vocabulary_,
            "base_utility": self.base_utility_.tolist(),
            "copies": self.copies_,
            "multipliers": [{_SEP.join(ctx): row for ctx, row in level.items()} for level in self.multipliers_],
            "options": dict(self.options_),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; raises :class:`ModelError` naming the bad field."""
        if not isinstance(data, dict):
            raise ModelError(f"vmm model: expected an object, got {type(data).__name__}")
        vocabulary = field_strings(cls.kind, data, "vocabulary")
        base = field_array(cls.kind, data, "base_utility", (len(vocabulary),))
        copies = field_scalar(cls.kind, data, "copies")
        raw = data.get("multipliers")
        if not isinstance(raw, list):
            raise ModelError(f"vmm model: field 'multipliers' must be a list of tables, got {raw!r:.60}")
        known = {*vocabulary, START}
        multipliers: list[dict[tuple[str, ...], dict[str, float]]] = []
        for k, level in enumerate(raw, start=1):
            field = f"multipliers[{k - 1}]"
            if not isinstance(level, dict):
                raise ModelError(f"vmm model: field {field!r} must be an object, got {type(level).__name__}")
            table: dict[tuple[str, ...], dict[str, float]] = {}
            for key, row in level.items():
                ctx = tuple(key.split(_SEP))
                if len(ctx) != k or not set(ctx) <= known:
                    raise ModelError(f"vmm model: field {field!r} has a bad context {key!r} (expected {k} names)")
                if not isinstance(row, dict) or not all(
                    o in vocabulary and isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < np.inf
                    for o, v in row.items()
                ):
                    raise ModelError(
                        f"vmm model: field {field}[{key!r}] must map vocabulary objects to positive numbers"
                    )
                table[ctx] = {o: float(v) for o, v in row.items()}
            multipliers.append(table)
        model = cls._from_file_options(data)
        return model._set_state(vocabulary, base, copies, multipliers, model._validated())
