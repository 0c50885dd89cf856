"""Sampling temperatures chosen by participant-grouped cross-validation: what ``train`` stores per family.

A family's sampler draws the next object with probability ``p ** (1 / T)`` (:meth:`OrderModel.sample`). The
temperature stored in the model file is the one whose tempered distribution gives the held-out people's
actual choices the highest likelihood: each family is refitted on the sessions of all folds but one and
scored, teacher-forced, on the held-out fold's orders (every session's orders in one fold). Likelihood is the
proper score for "draw what a person would draw"; it needs only the folds' fits (no judge), so ``train``
stays fast, and on BoxED its optimum agrees with the Turing judge's (docs/evaluation.md). The chain is not
calibrated: its sampler draws among the closest level only, which gives many people's orders probability 0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from packseq.errors import PackseqError

__all__ = ["CALIBRATION_FOLDS", "TEMPERATURES", "calibrate_temperatures", "tempered_nll"]

CALIBRATION_FOLDS = 3
"""Participant-grouped folds of the calibration (each fold refits every family once)."""

TEMPERATURES = np.round(np.exp(np.linspace(np.log(0.25), np.log(4.0), 81)), 4)
"""The temperatures tried: 0.25 to 4, 3.5% apart."""


def tempered_nll(steps: Sequence[tuple[np.ndarray, int]], temperatures: np.ndarray = TEMPERATURES) -> np.ndarray:
    """Total negative log-likelihood of the chosen objects under ``softmax(log p / T)`` for each ``T``."""
    if not steps:
        return np.zeros(len(temperatures))
    width = max(len(s) for s, _ in steps)
    logits = np.full((len(steps), width), -np.inf)
    for row, (s, _) in enumerate(steps):
        logits[row, : len(s)] = s
    chosen = logits[np.arange(len(steps)), [c for _, c in steps]]
    z = logits[None, :, :] / temperatures[:, None, None]
    top = z.max(axis=2, keepdims=True)
    lse = np.log(np.exp(z - top).sum(axis=2)) + top[:, :, 0]
    out: np.ndarray = (lse - chosen[None, :] / temperatures[:, None]).sum(axis=1)
    return out


def calibrate_temperatures(
    sequences: Sequence[Sequence[str]],
    groups: Sequence[Any] | None,
    kinds: Sequence[str],
    *,
    family_options: Mapping[str, Mapping[str, Any]] | None = None,
    folds: int = CALIBRATION_FOLDS,
    seed: int = 0,
) -> dict[str, float]:
    """The held-out-likelihood temperature of each family kind (see the module doc); {} when there are too few
    groups for ``folds`` folds. ``groups`` = the participant session of each sequence (None: each its own)."""
    from packseq import models

    orders = [tuple(s) for s in sequences]
    labels = [str(g) for g in groups] if groups is not None else [str(i) for i in range(len(orders))]
    distinct = sorted(set(labels))
    if len(distinct) < folds or not kinds:
        return {}
    rng = np.random.default_rng([seed, 0x7E3])
    fold_of_group = dict(zip(rng.permutation(distinct).tolist(), np.arange(len(distinct)) % folds, strict=True))
    fold = np.array([fold_of_group[g] for g in labels])
    options = family_options or {}
    out: dict[str, float] = {}
    for kind in kinds:
        steps: list[tuple[np.ndarray, int]] = []
        try:
            for f in range(folds):
                train = [o for o, k in zip(orders, fold, strict=True) if k != f and o]
                model = models.get(kind)().set_params(**dict(options.get(kind, {}))).fit(train)
                for o, k in zip(orders, fold, strict=True):
                    if k == f and len(set(o)) > 1:
                        steps.extend(model.step_logits(o))
        except PackseqError:
            continue  # a family that cannot fit on a fold keeps the model's own distribution (T = 1)
        if steps:
            out[kind] = float(TEMPERATURES[int(np.argmin(tempered_nll(steps)))])
    return out
