"""One-call entry points from a dataset folder (what the CLI uses)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from packseq.evaluation.methods import resolve_methods
from packseq.evaluation.runner import Evaluation, Progress, evaluate
from packseq.evaluation.splits import EvalScene, grouped_folds, scenes_from_dataset, train_test_fold
from packseq.evaluation.unseen import UnseenEvaluation, evaluate_unseen

__all__ = ["evaluate_dataset", "evaluate_train_test", "evaluate_unseen_dataset", "load_scenes"]

Root = str | os.PathLike[str]


def load_scenes(root: Root, *, skip_invalid: bool = False) -> list[EvalScene]:
    """The scenes of a BoxED root that packed at least one object."""
    from packseq.data import Dataset

    return scenes_from_dataset(Dataset.open(root, skip_invalid=skip_invalid))


def evaluate_dataset(
    root: Root,
    *,
    folds: int = 5,
    methods: str | Sequence[str] | None = None,
    seed: int = 0,
    skip_invalid: bool = False,
    chain_options: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> Evaluation:
    """Participant-grouped ``folds``-fold cross-validation of ``methods`` on one dataset."""
    scenes = load_scenes(root, skip_invalid=skip_invalid)
    splits = grouped_folds(scenes, folds, seed=seed)
    return evaluate(splits, resolve_methods(methods), seed=seed, chain_options=chain_options, progress=progress)


def evaluate_train_test(
    train: Root,
    test: Root,
    *,
    methods: str | Sequence[str] | None = None,
    seed: int = 0,
    skip_invalid: bool = False,
    chain_options: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> Evaluation:
    """Fit on every scene of ``train``, score every scene of ``test`` (reported as one fold)."""
    fold = train_test_fold(load_scenes(train, skip_invalid=skip_invalid), load_scenes(test, skip_invalid=skip_invalid))
    return evaluate([fold], resolve_methods(methods), seed=seed, chain_options=chain_options, progress=progress)


def evaluate_unseen_dataset(
    root: Root,
    *,
    folds: int = 5,
    methods: str | Sequence[str] | None = None,
    seed: int = 0,
    skip_invalid: bool = False,
    chain_options: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> UnseenEvaluation:
    """Leave-one-object-out inside participant-grouped cross-validation."""
    scenes = load_scenes(root, skip_invalid=skip_invalid)
    splits = grouped_folds(scenes, folds, seed=seed)
    return evaluate_unseen(splits, resolve_methods(methods), seed=seed, chain_options=chain_options, progress=progress)
