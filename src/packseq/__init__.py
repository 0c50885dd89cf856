"""packseq: learn the order in which people pack groceries into a box, and predict it.

    import packseq
    model = packseq.load_model()                       # the default model shipped in the package
    plan = packseq.Planner(model, method="beam-3").plan(["cracker box", "banana", "mug"])

The public names below are loaded on first use (module ``__getattr__``), so ``import packseq`` costs only
the error classes; ``docs/api.md`` lists them with what each is for.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from packseq._extras import MissingExtraError
from packseq.errors import (
    DataError,
    InputError,
    ModelError,
    NotFittedError,
    PackseqError,
    SessionError,
    StudyError,
    UnknownObjectError,
)

if TYPE_CHECKING:
    from packseq.catalogue import CATALOGUE, START, ObjectInfo, resolve
    from packseq.data.dataset import Dataset
    from packseq.evaluation.api import evaluate_dataset
    from packseq.evaluation.api import evaluate_dataset as evaluate
    from packseq.markov.chain import MarkovChain
    from packseq.model import Model
    from packseq.modelfile import load_model, save_model
    from packseq.planning.options import PlanOptions
    from packseq.planning.planner import Plan, Planner, PlanningSession
    from packseq.training import train_model

__version__ = "0.1.0"


__all__ = [
    "CATALOGUE",
    "START",
    "DataError",
    "Dataset",
    "InputError",
    "MarkovChain",
    "MissingExtraError",
    "Model",
    "ModelError",
    "NotFittedError",
    "ObjectInfo",
    "PackseqError",
    "Plan",
    "PlanOptions",
    "Planner",
    "PlanningSession",
    "SessionError",
    "StudyError",
    "UnknownObjectError",
    "__version__",
    "evaluate",
    "evaluate_dataset",
    "load_model",
    "resolve",
    "save_model",
    "train_model",
]

_LAZY: dict[str, tuple[str, str]] = {
    "CATALOGUE": ("packseq.catalogue", "CATALOGUE"),
    "START": ("packseq.catalogue", "START"),
    "ObjectInfo": ("packseq.catalogue", "ObjectInfo"),
    "resolve": ("packseq.catalogue", "resolve"),
    "Dataset": ("packseq.data.dataset", "Dataset"),
    "MarkovChain": ("packseq.markov.chain", "MarkovChain"),
    "Model": ("packseq.model", "Model"),
    "load_model": ("packseq.modelfile", "load_model"),
    "save_model": ("packseq.modelfile", "save_model"),
    "train_model": ("packseq.training", "train_model"),
    "PlanOptions": ("packseq.planning.options", "PlanOptions"),
    "Plan": ("packseq.planning.planner", "Plan"),
    "Planner": ("packseq.planning.planner", "Planner"),
    "PlanningSession": ("packseq.planning.planner", "PlanningSession"),
    "evaluate": ("packseq.evaluation.api", "evaluate_dataset"),
    "evaluate_dataset": ("packseq.evaluation.api", "evaluate_dataset"),
}
"""Public name -> (module, attribute) it is loaded from on first use (``packseq.evaluate`` is
``evaluate_dataset``: cross-validation on a BoxED folder)."""


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = getattr(import_module(module), attribute)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
