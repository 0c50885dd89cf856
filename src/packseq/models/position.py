"""Position prior: pack objects in the order of their mean normalised position in the training orders.

The simplest order model that uses the data at all, and a strong one (heavy, robust objects are packed
early by nearly everybody). It ignores what is already in the box. Its next-object distribution is a
softmax over the remaining objects' mean positions, ``p(o) ∝ exp(-beta * mu_o)``, whose single parameter
``beta`` is fitted by maximum likelihood on the training orders, so that it can be scored by likelihood
like any other family. An object never seen in training sits at ``mu = 0.5`` (the middle).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from packseq.errors import ModelError
from packseq.models.base import OrderModel, Sequences, register

__all__ = [
    "PositionModel",
    "choice_steps",
    "compact_steps",
    "fit_beta",
    "fit_inverse_temperature",
    "mean_positions",
    "softmax",
]


MAX_BETA = 200.0
"""Largest inverse temperature fitted (a near-deterministic softmax); keeps probabilities above 0."""

UNSEEN_POSITION = 0.5
"""Mean normalised position assumed for an object absent from the training orders."""

COMPACT_ABOVE = 1000
"""Past this many objects ``beta`` is fitted on compact steps (one column per distinct object left in the
order, not per object of the vocabulary) of the first orders up to :data:`BETA_CELLS` cells; below it the
steps are a full candidate mask, as they always were (the same numbers to the last bit)."""

BETA_CELLS = 4_000_000
"""Most (step, candidate) cells ``beta`` is fitted on past :data:`COMPACT_ABOVE` objects (~100 MB a copy)."""


def choice_steps(sequences: Sequences, index: dict[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """Every teacher-forced step with a real choice: ``(candidates, chosen)``.

    ``candidates[s, i]`` says whether object code ``i`` (``index``) is still on the table at step ``s``
    (only steps with at least two distinct objects left); ``chosen[s]`` is the code the person packed.
    """
    width = len(index)
    masks: list[np.ndarray] = []
    chosen: list[np.ndarray] = []
    for seq in sequences:
        if len(seq) < 2:
            continue
        codes = np.fromiter((index[o] for o in seq), dtype=np.int64, count=len(seq))
        onehot = np.zeros((len(codes), width), dtype=bool)
        onehot[np.arange(len(codes)), codes] = True
        suffix = np.logical_or.accumulate(onehot[::-1], axis=0)[::-1]
        keep = suffix.sum(axis=1) > 1
        masks.append(suffix[keep])
        chosen.append(codes[keep])
    if not masks:
        return np.zeros((0, width), dtype=bool), np.zeros(0, dtype=np.int64)
    return np.concatenate(masks), np.concatenate(chosen)


def compact_steps(
    sequences: Sequences, positions: dict[str, float], max_cells: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(utilities, mask, chosen)`` for :func:`fit_beta` with one column per distinct object left in the order.

    The utilities are ``-mu`` of the candidates; the steps are those of the first orders whose cells
    (steps x longest order so far) fit in ``max_cells``, so memory is bounded whatever the vocabulary.
    """
    rows: list[tuple[list[float], int]] = []
    width = 1
    for seq in sequences:
        steps = []
        for t in range(len(seq) - 1):
            left = list(dict.fromkeys(seq[t:]))  # distinct objects still on the table, the chosen one first
            if len(left) > 1:
                steps.append(([-positions.get(o, UNSEEN_POSITION) for o in left], 0))
        if not steps:
            continue
        wider = max(width, len(seq))
        if rows and (len(rows) + len(steps)) * wider > max_cells:
            break
        rows += steps
        width = wider
    utilities = np.zeros((len(rows), width))
    mask = np.zeros((len(rows), width), dtype=bool)
    for r, (u, _) in enumerate(rows):
        utilities[r, : len(u)] = u
        mask[r, : len(u)] = True
    return utilities, mask, np.array([c for _, c in rows], dtype=np.int64)


def fit_inverse_temperature(steps: list[tuple[np.ndarray, int]]) -> float:
    """:func:`fit_beta` for a list of ``(utilities of the candidates, index of the chosen one)``."""
    steps = [(np.asarray(u, dtype=float), t) for u, t in steps if len(u) > 1]
    if not steps:
        return 0.0
    width = max(len(u) for u, _ in steps)
    utilities = np.zeros((len(steps), width))
    mask = np.zeros((len(steps), width), dtype=bool)
    for row, (u, _) in enumerate(steps):
        utilities[row, : len(u)] = u
        mask[row, : len(u)] = True
    return fit_beta(utilities, mask, np.array([t for _, t in steps]))


def fit_beta(utilities: np.ndarray, mask: np.ndarray, chosen: np.ndarray) -> float:
    """Maximum-likelihood ``beta >= 0`` of ``p(i) ∝ exp(beta * u_i)`` over the rows of ``utilities``.

    Each row is one choice among its ``mask``-ed candidates, ``chosen`` the column picked. The negative
    log-likelihood is convex in ``beta`` (its second derivative is the summed variance of ``u`` under ``p``),
    so a safeguarded Newton iteration from ``beta = 0`` finds the optimum in ``[0, MAX_BETA]``. With no
    informative step the answer is 0, the uniform distribution.
    """
    keep = mask.sum(axis=1) > 1
    if not keep.any():
        return 0.0
    utilities, mask, chosen = np.where(mask, utilities, 0.0)[keep], mask[keep], chosen[keep]
    true = utilities[np.arange(len(chosen)), chosen]
    n_steps = len(chosen)

    def derivatives(beta: float) -> tuple[float, float, float]:
        z = np.where(mask, beta * utilities, -np.inf)
        top = z.max(axis=1, keepdims=True)
        w = np.exp(z - top)
        total = w.sum(axis=1, keepdims=True)
        p = w / total
        mean = (p * utilities).sum(axis=1)
        var = (p * utilities**2).sum(axis=1) - mean**2
        nll = float(np.sum(np.log(total[:, 0]) + top[:, 0] - beta * true))
        return nll, float(np.sum(mean - true)), float(np.sum(np.maximum(var, 0.0)))

    lo, hi = 0.0, MAX_BETA
    beta = 0.0
    for _ in range(100):
        _, grad, hess = derivatives(beta)
        if grad > 0:
            hi = beta
        else:
            lo = beta
        if abs(grad) < 1e-9 * n_steps or hi - lo < 1e-9:
            break
        step = beta - grad / hess if hess > 0 else hi
        beta = step if lo < step < hi else (lo + min(hi, max(2 * lo, 1.0))) / 2
    return float(beta)


def softmax(utilities: dict[str, float], beta: float) -> dict[str, float]:
    """``exp(beta * u) / sum`` over the keys, computed stably."""
    keys = list(utilities)
    u = beta * np.array([utilities[k] for k in keys])
    w = np.exp(u - u.max())
    w /= w.sum()
    return dict(zip(keys, w.tolist(), strict=True))


def mean_positions(sequences: Sequences) -> tuple[dict[str, float], dict[str, int]]:
    """Mean over training orders of each object's normalised position (copies averaged within an order).

    Orders of one object carry no position and are skipped.
    """
    total: dict[str, float] = defaultdict(float)
    count: dict[str, int] = defaultdict(int)
    for seq in sequences:
        n = len(seq)
        if n < 2:
            continue
        spots: dict[str, list[int]] = defaultdict(list)
        for i, obj in enumerate(seq):
            spots[obj].append(i)
        for obj, where in spots.items():
            total[obj] += sum(where) / len(where) / (n - 1)
            count[obj] += 1
    return {o: total[o] / count[o] for o in sorted(total)}, {o: count[o] for o in sorted(count)}


@register
class PositionModel(OrderModel):
    """Objects sorted by their mean normalised position in the training orders.

    ``beta``: the softmax's inverse temperature; ``None`` fits it by maximum likelihood.
    """

    kind = "position"
    scales = True

    def __init__(self, *, beta: float | None = None) -> None:
        self.beta = beta

    def fit(self, sequences: Sequences) -> Self:
        """Mean positions from ``sequences``; ``beta_`` by maximum likelihood unless the option ``beta`` fixes it."""
        beta = self._optional_non_negative("beta")
        positions, counts = mean_positions(sequences)
        self._set_state(positions, counts, 0.0)
        if beta is not None:
            self.beta_ = beta
        elif len(positions) > COMPACT_ABOVE:
            self.beta_ = fit_beta(*compact_steps(sequences, self.positions_, BETA_CELLS))
        else:
            vocabulary = sorted({o for seq in sequences for o in seq})
            mask, chosen = choice_steps(sequences, {o: i for i, o in enumerate(vocabulary)})
            mu = np.array([self.position(o) for o in vocabulary])
            self.beta_ = fit_beta(np.broadcast_to(-mu, mask.shape), mask, chosen)
        return self

    def _set_state(self, positions: dict[str, float], counts: dict[str, int], beta: float) -> Self:
        self.positions_ = dict(positions)
        self.counts_ = dict(counts)
        self.beta_ = float(beta)
        return self

    def position(self, obj: str) -> float:
        """Mean normalised position of ``obj`` (0.5 if never seen)."""
        return self.positions_.get(obj, UNSEEN_POSITION)

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """Softmax of ``-beta * mean position`` over the distinct remaining objects (history is ignored)."""
        self._check_fitted()
        distinct = sorted(set(remaining))
        if not distinct:
            raise ModelError("position model: next_distribution needs at least one remaining object")
        return softmax({o: -self.position(o) for o in distinct}, self.beta_)

    def order(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
    ) -> list[str]:
        """``objects`` sorted by mean position (ties by name); copies stay together."""
        self._check_fitted()
        return sorted(objects, key=lambda o: (self.position(o), o))

    def to_dict(self) -> dict[str, Any]:
        """Positions, their support counts and ``beta``."""
        self._check_fitted()
        return {"kind": self.kind, "positions": self.positions_, "counts": self.counts_, "beta": self.beta_}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`."""
        try:
            positions = {str(k): float(v) for k, v in data["positions"].items()}
            counts = {str(k): int(v) for k, v in data.get("counts", {}).items()}
            beta = float(data["beta"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ModelError(
                f"position model: expected 'positions' (object -> number) and 'beta' (number), got {exc!r}"
            ) from None
        bad = {k: v for k, v in positions.items() if not 0.0 <= v <= 1.0}
        if bad:
            raise ModelError(f"position model: positions must lie in [0, 1], got {bad}")
        return cls()._set_state(positions, counts, beta)
