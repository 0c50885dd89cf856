"""Offline evaluation: how human-like are planned orders, measured on people the model never saw.

    from packseq.evaluation import evaluate_dataset
    result = evaluate_dataset("Dataset", folds=5, methods=["beam-3", "position"])
    result.to_json()["methods"]["beam-3"]["kendall_tau"]      # {"mean": ..., "ci95": [lo, hi]}

Definitions of every figure: ``docs/evaluation.md``.
"""

from packseq.evaluation.api import evaluate_dataset, evaluate_train_test, evaluate_unseen_dataset
from packseq.evaluation.bootstrap import Interval
from packseq.evaluation.methods import BASELINES, default_methods, known_methods, resolve_methods
from packseq.evaluation.runner import Evaluation, evaluate
from packseq.evaluation.splits import EvalScene, Fold, grouped_folds, scenes_from_dataset, train_test_fold
from packseq.evaluation.unseen import UnseenEvaluation, evaluate_unseen

__all__ = [
    "BASELINES",
    "EvalScene",
    "Evaluation",
    "Fold",
    "Interval",
    "UnseenEvaluation",
    "default_methods",
    "evaluate",
    "evaluate_dataset",
    "evaluate_train_test",
    "evaluate_unseen",
    "evaluate_unseen_dataset",
    "grouped_folds",
    "known_methods",
    "resolve_methods",
    "scenes_from_dataset",
    "train_test_fold",
]
