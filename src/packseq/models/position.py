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

UNSEEN_POSITION = 0.5
"""Mean normalised position assumed for an object absent from the training orders."""


def fit_inverse_temperature(steps: list[tuple[np.ndarray, int]]) -> float:
    """Maximum-likelihood ``beta`` of ``p(i) ∝ exp(beta * u_i)`` over teacher-forced steps ``(u, true index)``.

    The negative log-likelihood is convex in ``beta``; it is minimised on ``[0, 200]``. With no informative
    step (or a degenerate optimum) ``beta`` is 0, i.e. the uniform distribution.
    """
    from scipy.optimize import minimize_scalar
    from scipy.special import logsumexp

    steps = [(u, t) for u, t in steps if len(u) > 1]
    if not steps:
        return 0.0
    width = max(len(u) for u, _ in steps)
    utilities = np.full((len(steps), width), -np.inf)
    true = np.empty(len(steps))
    for row, (u, t) in enumerate(steps):
        utilities[row, : len(u)] = u
        true[row] = u[t]
    mask = np.isfinite(utilities)
    filled = np.where(mask, utilities, 0.0)

    def nll(beta: float) -> float:
        scaled = np.where(mask, beta * filled, -np.inf)
        return float(np.sum(logsumexp(scaled, axis=1) - beta * true))

    result = minimize_scalar(nll, bounds=(0.0, 200.0), method="bounded", options={"xatol": 1e-4})
    beta = float(result.x)
    return beta if np.isfinite(beta) and nll(beta) <= nll(0.0) else 0.0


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


def teacher_forced_steps(sequences: Sequences) -> list[tuple[list[str], list[str], str]]:
    """``(history, distinct remaining, true next)`` for every step of every order with a real choice."""
    out: list[tuple[list[str], list[str], str]] = []
    for seq in sequences:
        seq = list(seq)
        for i, obj in enumerate(seq):
            remaining = sorted(set(seq[i:]))
            if len(remaining) > 1:
                out.append((seq[:i], remaining, obj))
    return out


@register
class PositionModel(OrderModel):
    """Objects sorted by their mean normalised position in the training orders."""

    kind = "position"

    def __init__(self, positions: dict[str, float], counts: dict[str, int], beta: float) -> None:
        self.positions_ = dict(positions)
        self.counts_ = dict(counts)
        self.beta_ = float(beta)

    @classmethod
    def fit(cls, sequences: Sequences, **options: Any) -> Self:
        """Mean positions from ``sequences``; ``beta`` by maximum likelihood unless given as an option."""
        unknown = set(options) - {"beta"}
        if unknown:
            raise ModelError(f"position model: unknown option(s) {sorted(unknown)}; expected 'beta'")
        positions, counts = mean_positions(sequences)
        model = cls(positions, counts, 0.0)
        if options.get("beta") is not None:
            model.beta_ = float(options["beta"])
        else:
            steps = [
                (np.array([-model.position(o) for o in remaining]), remaining.index(true))
                for _, remaining, true in teacher_forced_steps(sequences)
            ]
            model.beta_ = fit_inverse_temperature(steps)
        return model

    def position(self, obj: str) -> float:
        """Mean normalised position of ``obj`` (0.5 if never seen)."""
        return self.positions_.get(obj, UNSEEN_POSITION)

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """Softmax of ``-beta * mean position`` over the distinct remaining objects (history is ignored)."""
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
        return sorted(objects, key=lambda o: (self.position(o), o))

    def to_dict(self) -> dict[str, Any]:
        """Positions, their support counts and ``beta``."""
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
        return cls(positions, counts, beta)
