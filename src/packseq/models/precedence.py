"""Pairwise precedence: sort objects by a Borda count of how often each came before each other in training.

For every pair of object types seen together in a training order, ``P(a before b)`` is estimated with a
Laplace-smoothed fraction ``(wins(a, b) + 1) / (orders with both + 2)``; a pair never seen together is 0.5.
Within an order a type sits at the mean position of its copies and a tie counts half to each side. An
object's Borda score among a set ``R`` is ``s(a) = mean over b in R, b != a, of P(a before b)``, and
objects are packed by decreasing score. The next-object distribution is ``p(a) ∝ exp(beta * s(a))`` over
the remaining objects, ``beta`` fitted by maximum likelihood on the training orders.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from packseq.errors import ModelError
from packseq.models.base import OrderModel, Sequences, register
from packseq.models.position import choice_steps, fit_beta, softmax

__all__ = ["PrecedenceModel"]


@register
class PrecedenceModel(OrderModel):
    """Borda ranking of pairwise before-probabilities.

    ``beta``: the softmax's inverse temperature; ``None`` fits it by maximum likelihood.
    """

    kind = "precedence"

    def __init__(self, *, beta: float | None = None) -> None:
        self.beta = beta

    def fit(self, sequences: Sequences) -> Self:
        """Count pairwise precedences; ``beta_`` by maximum likelihood unless the option ``beta`` fixes it."""
        beta = self._optional_non_negative("beta")
        vocabulary = sorted({o for seq in sequences for o in seq})
        index = {o: i for i, o in enumerate(vocabulary)}
        width = len(vocabulary)
        wins = np.zeros((width, width))
        for seq in sequences:
            codes = np.fromiter((index[o] for o in seq), dtype=np.int64, count=len(seq))
            count = np.bincount(codes, minlength=width)
            present = count > 0
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = np.bincount(codes, weights=np.arange(len(codes), dtype=float), minlength=width) / count
            both = present[:, None] & present[None, :]
            np.fill_diagonal(both, False)
            wins += both * ((mean[:, None] < mean[None, :]) + 0.5 * (mean[:, None] == mean[None, :]))
        self._set_state(vocabulary, wins, 0.0)
        if beta is not None:
            self.beta_ = beta
        else:
            mask, chosen = choice_steps(sequences, index)
            scores = (mask @ self.before_.T) / np.maximum(mask.sum(axis=1, keepdims=True) - 1, 1)
            self.beta_ = fit_beta(scores, mask, chosen)
        return self

    def _set_state(self, vocabulary: Sequence[str], wins: np.ndarray, beta: float) -> Self:
        self.vocabulary_ = list(vocabulary)
        self.index_ = {o: i for i, o in enumerate(self.vocabulary_)}
        self.wins_ = np.asarray(wins, dtype=float).reshape(len(self.vocabulary_), len(self.vocabulary_))
        together = self.wins_ + self.wins_.T
        self.before_ = (self.wins_ + 1.0) / (together + 2.0)
        np.fill_diagonal(self.before_, 0.0)
        self.beta_ = float(beta)
        return self

    def before(self, a: str, b: str) -> float:
        """Smoothed ``P(a packed before b)``; 0.5 for a pair (or object) never seen together."""
        i, j = self.index_.get(a), self.index_.get(b)
        if i is None or j is None:
            return 0.5
        return float(self.before_[i, j])

    def scores(self, objects: Sequence[str]) -> dict[str, float]:
        """Normalised Borda score of each distinct object among the distinct ``objects``."""
        distinct = sorted(set(objects))
        if len(distinct) == 1:
            return {distinct[0]: 0.5}
        known = [o for o in distinct if o in self.index_]
        idx = np.array([self.index_[o] for o in known], dtype=int)
        sub = self.before_[np.ix_(idx, idx)]
        n_unknown = len(distinct) - len(known)
        out: dict[str, float] = {}
        for row, obj in enumerate(known):
            out[obj] = (float(sub[row].sum()) + 0.5 * n_unknown) / (len(distinct) - 1)
        for obj in distinct:
            out.setdefault(obj, 0.5)
        return out

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """Softmax of ``beta`` times the Borda score among the distinct remaining objects."""
        self._check_fitted()
        if not remaining:
            raise ModelError("precedence model: next_distribution needs at least one remaining object")
        return softmax(self.scores(remaining), self.beta_)

    def order(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
    ) -> list[str]:
        """``objects`` by decreasing Borda score among themselves (ties by name); copies stay together."""
        self._check_fitted()
        if not objects:
            return []
        scores = self.scores(objects)
        return sorted(objects, key=lambda o: (-scores[o], o))

    def to_dict(self) -> dict[str, Any]:
        """Vocabulary, the pairwise win counts (row came before column) and ``beta``."""
        self._check_fitted()
        return {
            "kind": self.kind,
            "vocabulary": self.vocabulary_,
            "wins": self.wins_.tolist(),
            "beta": self.beta_,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`."""
        try:
            vocabulary = [str(v) for v in data["vocabulary"]]
            wins = np.asarray(data["wins"], dtype=float)
            beta = float(data["beta"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(
                f"precedence model: expected 'vocabulary', 'wins' (square matrix) and 'beta', got {exc!r}"
            ) from None
        if wins.shape != (len(vocabulary), len(vocabulary)) or (wins < 0).any():
            raise ModelError(
                f"precedence model: 'wins' must be a non-negative {len(vocabulary)}x{len(vocabulary)} matrix, "
                f"got shape {wins.shape}"
            )
        return cls()._set_state(vocabulary, wins, beta)
