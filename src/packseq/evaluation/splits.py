"""Participant-grouped folds: one participant session's scenes are never split between training and test.

BoxED names a scene folder ``p<P>_s<S>``: ``P`` is the participant session, ``S`` the scene within it. The
dataset does not link two sessions of the same person (the thesis reports 43 people over 75 sessions), so
the session ``P`` is the finest grouping available and is what the folds keep together.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from packseq.errors import InputError

__all__ = ["EvalScene", "Fold", "grouped_folds", "scenes_from_dataset", "train_test_fold"]


@dataclass(frozen=True, slots=True)
class EvalScene:
    """What the evaluation needs of a scene: its name, its participant group and the person's order."""

    name: str
    group: int
    order: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Fold:
    """One train/test split; ``test`` scenes are scored by models fitted on ``train`` orders."""

    index: int
    train: tuple[EvalScene, ...]
    test: tuple[EvalScene, ...]

    @property
    def train_orders(self) -> list[tuple[str, ...]]:
        """The training orders, in scene order."""
        return [s.order for s in self.train]


def scenes_from_dataset(dataset: Iterable) -> list[EvalScene]:
    """:class:`EvalScene` for every scene of a :class:`packseq.data.Dataset` that packed at least one object."""
    return [EvalScene(s.name, int(s.participant), tuple(s.order)) for s in dataset if len(s.order) > 0]


def grouped_folds(scenes: Sequence[EvalScene], k: int, *, seed: int = 0) -> list[Fold]:
    """``k`` folds with every participant group wholly inside one fold, balanced by number of scenes.

    Groups are shuffled with ``seed``, then taken largest first and each put into the fold that has the
    fewest scenes so far (ties: the lower fold index), so the folds are near-equal in size and the
    assignment is reproducible.
    """
    by_group: dict[int, list[EvalScene]] = defaultdict(list)
    for s in scenes:
        by_group[s.group].append(s)
    if k < 2:
        raise InputError(f"--folds must be at least 2 for cross-validation, got {k}")
    if k > len(by_group):
        raise InputError(f"--folds {k} exceeds the number of participant groups ({len(by_group)}) in the dataset")
    groups = sorted(by_group)
    rng = np.random.default_rng(seed)
    rng.shuffle(groups)
    groups.sort(key=lambda g: -len(by_group[g]))  # stable: shuffled order breaks size ties
    members: list[list[int]] = [[] for _ in range(k)]
    sizes = [0] * k
    for g in groups:
        target = min(range(k), key=lambda f: (sizes[f], f))
        members[target].append(g)
        sizes[target] += len(by_group[g])
    folds = []
    for f, test_groups in enumerate(members):
        held = set(test_groups)
        test = tuple(s for s in scenes if s.group in held)
        train = tuple(s for s in scenes if s.group not in held)
        folds.append(Fold(f, train, test))
    return folds


def train_test_fold(train: Sequence[EvalScene], test: Sequence[EvalScene]) -> Fold:
    """The single split of ``--train A --test B``."""
    if not train:
        raise InputError("the training dataset has no scene with a packed object")
    if not test:
        raise InputError("the test dataset has no scene with a packed object")
    return Fold(0, tuple(train), tuple(test))
