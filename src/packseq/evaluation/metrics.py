"""How close one packing order is to another: the per-scene figures the evaluation averages.

Orders are compared over object *types*. Copies of one object (three golf balls) are interchangeable, so
a type is placed at the mean position of its copies and the order among copies carries no information.
Two types can then share a mean position (``A B B A``: both at 1.5), so the rank statistics below are the
tie-aware variants; ``docs/evaluation.md`` states every definition and why.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from functools import lru_cache

import numpy as np

from packseq.errors import InputError

PROBABILITY_FLOOR = 1e-15
"""A probability of 0 for the true next object is scored as this (NLL about 34.5 nats) so means stay finite."""

__all__ = [
    "first_object",
    "footrule",
    "kendall_tau",
    "normalised_position",
    "normalised_positions",
    "step_scores",
    "type_positions",
]


def type_positions(order: Sequence[str], types: Sequence[str]) -> np.ndarray:
    """Mean 0-based position of each of ``types`` in ``order`` (NaN for a type that is absent)."""
    index = {t: i for i, t in enumerate(types)}
    total = np.zeros(len(types))
    count = np.zeros(len(types))
    for pos, obj in enumerate(order):
        i = index[obj]
        total[i] += pos
        count[i] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        return total / count


def _check_same_multiset(predicted: Sequence[str], actual: Sequence[str]) -> None:
    if Counter(predicted) != Counter(actual):
        missing = Counter(actual) - Counter(predicted)
        extra = Counter(predicted) - Counter(actual)
        raise InputError(
            f"predicted order is not a permutation of the actual objects (missing {dict(missing)}, extra {dict(extra)})"
        )


def _types(actual: Sequence[str]) -> list[str]:
    return sorted(set(actual))


@lru_cache(maxsize=64)
def _pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(k, 1)


def _pair_signs(pos: np.ndarray) -> np.ndarray:
    """sign(p_i - p_j) for i < j along the last axis (works on a batch of position vectors)."""
    i, j = _pairs(pos.shape[-1])
    return np.sign(pos[..., i] - pos[..., j])


def tau_b(predicted_pos: np.ndarray, actual_pos: np.ndarray) -> np.ndarray:
    """Kendall's tau-b between position vectors (last axis = types); broadcasts over leading axes.

    NaN when the actual order has no untied pair (nothing to agree with); 0 when only the prediction is
    fully tied (it expresses no order).
    """
    sx = _pair_signs(np.asarray(predicted_pos, dtype=float))
    sy = _pair_signs(np.asarray(actual_pos, dtype=float))
    num = (sx * sy).sum(axis=-1)
    untied_x = np.count_nonzero(sx, axis=-1)
    untied_y = np.count_nonzero(sy, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = num / np.sqrt(untied_x * untied_y)
    tau = np.where(untied_x == 0, 0.0, tau)
    return np.where(untied_y == 0, np.nan, tau)


def kendall_tau(predicted: Sequence[str], actual: Sequence[str]) -> float:
    """Kendall's tau-b over object types, each type at the mean position of its copies.

    1 = same type order, -1 = reversed, about 0 for an unrelated order; NaN when ``actual`` has fewer than
    two types at distinct positions (the scene says nothing about order).
    """
    _check_same_multiset(predicted, actual)
    types = _types(actual)
    return float(tau_b(type_positions(predicted, types), type_positions(actual, types)))


def _average_ranks(pos: np.ndarray) -> np.ndarray:
    """1-based ranks along the last axis, tied values sharing the mean of their ranks."""
    less = (pos[..., None, :] < pos[..., :, None]).sum(axis=-1)
    equal = (pos[..., None, :] == pos[..., :, None]).sum(axis=-1)
    return less + (equal + 1) / 2.0


def footrule_similarity(predicted_pos: np.ndarray, actual_pos: np.ndarray) -> np.ndarray:
    """``1 - F / floor(k**2 / 2)`` where ``F`` is Spearman's footrule between the type ranks (ties averaged)."""
    k = np.asarray(actual_pos).shape[-1]
    if k < 2:
        return np.full(np.broadcast_shapes(np.shape(predicted_pos)[:-1], np.shape(actual_pos)[:-1]), np.nan)
    distance = np.abs(_average_ranks(np.asarray(predicted_pos, float)) - _average_ranks(np.asarray(actual_pos, float)))
    return 1.0 - distance.sum(axis=-1) / (k * k // 2)


def footrule(predicted: Sequence[str], actual: Sequence[str]) -> float:
    """Normalised Spearman footrule *similarity* over object types, in [0, 1]; 1 = same type order.

    The type ranks (by mean position of copies, ties averaged) of the two orders are compared with
    ``F = sum |rank_pred - rank_actual|`` and ``1 - F / floor(k^2/2)`` is returned, ``floor(k^2/2)`` being the
    largest footrule between two orders of ``k`` items (a reversal). NaN for a single type.
    """
    _check_same_multiset(predicted, actual)
    types = _types(actual)
    return float(footrule_similarity(type_positions(predicted, types), type_positions(actual, types)))


def first_object(predicted: Sequence[str], actual: Sequence[str]) -> float:
    """1.0 when the predicted order starts with the same object type as the actual one, else 0.0."""
    if not actual:
        return math.nan
    return 1.0 if predicted and predicted[0] == actual[0] else 0.0


def normalised_position(order: Sequence[str], obj: str) -> float:
    """Mean of ``position / (n - 1)`` over the copies of ``obj`` (0 = packed first, 1 = packed last)."""
    n = len(order)
    spots = [i for i, o in enumerate(order) if o == obj]
    if not spots:
        raise InputError(f"object {obj!r} is not in the order {list(order)!r}")
    if n < 2:
        return math.nan
    return sum(spots) / len(spots) / (n - 1)


def normalised_positions(order: Sequence[str]) -> dict[str, float]:
    """:func:`normalised_position` of every type in ``order``."""
    return {obj: normalised_position(order, obj) for obj in dict.fromkeys(order)}


def step_scores(
    actual: str,
    ranking: Sequence[str],
    probabilities: Mapping[str, float] | None,
) -> tuple[float, float, float | None]:
    """Top-1 hit, top-3 hit and negative log-likelihood of one teacher-forced step.

    ``actual`` is the true next object, ``ranking`` the method's distinct remaining objects, best first;
    ``probabilities`` its distribution over them (``None`` for a method without probabilities).
    """
    top1 = 1.0 if ranking and ranking[0] == actual else 0.0
    top3 = 1.0 if actual in ranking[:3] else 0.0
    nll: float | None = None
    if probabilities is not None:
        nll = -math.log(max(probabilities.get(actual, 0.0), PROBABILITY_FLOOR))
    return top1, top3, nll
