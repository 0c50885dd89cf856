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

from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from packseq.catalogue import START
from packseq.errors import ModelError
from packseq.models._choice import (
    Block,
    ChoiceModel,
    Design,
    Scorer,
    build_steps,
    field_array,
    field_scalar,
    field_strings,
    fit_logit,
    group_normalise,
    row_probabilities,
)
from packseq.models.base import Sequences, register

DEFAULTS: dict[str, float] = {"depth": 2, "prior": 1.0, "l2": 1.0, "beam_width": 3}
"""Longest context, Gamma prior strength ``a``, the base model's penalty and the decoder's beam width; depth and
prior as participant-grouped inner cross-validation of the next-object log-likelihood chose them on BoxED."""

_SEP = "\x1f"
"""Joins a context's object names into one JSON key (the ASCII unit separator cannot occur in a name)."""


@register
class VariableOrderMarkovModel(ChoiceModel):
    """Contexts of up to ``depth`` objects, each estimated against what was available, with backoff."""

    kind = "vmm"

    def __init__(
        self,
        vocabulary: Sequence[str],
        base_utility: np.ndarray,
        copies: float,
        multipliers: Sequence[dict[tuple[str, ...], dict[str, float]]],
        options: dict[str, float] | None = None,
    ) -> None:
        self.vocabulary_ = list(vocabulary)
        self.index_ = {o: i for i, o in enumerate(self.vocabulary_)}
        self.base_utility_ = np.asarray(base_utility, dtype=float)
        self.copies_ = float(copies)
        self.multipliers_ = [dict(level) for level in multipliers]
        """``multipliers_[k - 1][context of the last k objects, most recent first][o]``."""
        self.options_ = {**DEFAULTS, **(options or {})}
        self.depth_ = len(self.multipliers_)
        self.context_depth_ = max(1, self.depth_)
        self.beam_width_ = int(self.options_["beam_width"])

    @classmethod
    def fit(cls, sequences: Sequences, **options: Any) -> Self:
        """Base by penalised likelihood, then each context order's multipliers; see the module docstring."""
        opts = {**DEFAULTS, **{k: float(v) for k, v in options.items() if k in DEFAULTS and v is not None}}
        depth = int(opts["depth"])
        if depth < 0 or depth != opts["depth"]:
            raise ModelError(f"vmm model: option 'depth' must be a non-negative integer, got {opts['depth']!r}")
        for key in ("prior", "l2"):
            if not opts[key] > 0:
                raise ModelError(f"vmm model: option {key!r} must be positive, got {opts[key]!r}")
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
        return cls(vocabulary, utility, copies, multipliers, opts)

    def _scorer(self, types: list[str], context: list[str]) -> Scorer:
        base = np.array([self.base_utility_[self.index_[c]] if c in self.index_ else 0.0 for c in types])
        names = [*context, START]
        depth = self.depth_

        def vector(ctx: tuple[int, ...]) -> np.ndarray:
            row = self.multipliers_[len(ctx) - 1].get(tuple(names[j] for j in ctx))
            return np.log([row.get(t, 1.0) for t in types]) if row else np.zeros(len(types))

        # one context back is looked up for every beam at every step: a dense table over the context names
        first = np.array([vector((j,)) for j in range(len(names))]) if depth else None
        deeper: dict[tuple[int, ...], np.ndarray] = {}

        def score(counts: np.ndarray, back: np.ndarray, progress: float) -> np.ndarray:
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

    def to_dict(self) -> dict[str, Any]:
        """Vocabulary, base utilities, copies coefficient, multipliers per order (contexts joined by U+001F)."""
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
        options = data.get("options", {})
        if not isinstance(options, dict):
            raise ModelError(f"vmm model: field 'options' must be an object, got {options!r}")
        return cls(vocabulary, base, copies, multipliers, options)
