"""The estimator contract every order-model family follows, and the registry that names them.

A family is fitted on plain sequences of object names (no knowledge of BoxED), can say how likely each
remaining object is to come next given what is already in the box, and can order a multiset of objects.
The planner, the evaluation harness, the CLI's ``--method`` and the service all reach families through
:func:`get`, so a new family is usable everywhere once it is registered.

The contract is scikit-learn's: hyperparameters are keyword-only constructor arguments stored unchanged
(``get_params`` / ``set_params``), ``fit(sequences)`` validates them, learns, sets the fitted state as
attributes ending in ``_`` and returns the model; using a model before ``fit`` raises
:class:`~packseq.errors.NotFittedError`.
"""

from __future__ import annotations

import inspect
import math
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Sequence
from typing import Any, ClassVar, Self

import numpy as np

from packseq.errors import InputError, ModelError, NotFittedError

__all__ = ["OrderModel", "Sequences", "available", "check_temperature", "draw", "get", "register"]

Sequences = Sequence[Sequence[str]]
"""What a family fits on: orders of object names."""


class OrderModel(ABC):
    """An order-model family: hyperparameters in the constructor, fitted state after :meth:`fit`.

    Subclasses set ``kind`` (the name used by ``--method`` and in model files), declare their hyperparameters
    as keyword-only ``__init__`` arguments with defaults that only store them (``self.l2 = l2``), and implement
    ``fit``, ``next_distribution``, ``to_dict`` and ``from_dict``; ``order`` defaults to greedy decoding of
    ``next_distribution`` and may be overridden by a family with a better decoder. ``next_distribution``,
    ``order`` and ``to_dict`` start with :meth:`_check_fitted`.
    """

    kind: ClassVar[str]
    scales: ClassVar[bool] = False
    """Whether the fit's time and memory stay bounded at any number of objects (linear in the tokens, a
    bounded sample for anything more): only such families are trained past ``train``'s object limit
    (:data:`packseq.training.FAMILY_MAX_OBJECTS`)."""

    @classmethod
    def _param_names(cls) -> list[str]:
        """The hyperparameters: the keyword-only arguments of ``__init__``, in declaration order."""
        if cls.__init__ is object.__init__:
            return []
        names = []
        for p in inspect.signature(cls.__init__).parameters.values():
            if p.name == "self":
                continue
            if p.kind is not p.KEYWORD_ONLY or p.default is p.empty:
                raise TypeError(f"{cls.__name__}: hyperparameter {p.name!r} must be keyword-only with a default")
            names.append(p.name)
        return names

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyperparameters as given (``deep`` is accepted for scikit-learn; families hold no estimators)."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> Self:
        """Change hyperparameters (they take effect at the next ``fit``); an unknown name is a :class:`ModelError`."""
        names = self._param_names()
        for name in params:
            if name not in names:
                raise ModelError(f"{self.kind} model: unknown option {name!r}; expected one of {_listing(names)}")
        for name, value in params.items():
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = {
            p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values() if p.name != "self"
        }
        changed = [f"{k}={v!r}" for k, v in self.get_params().items() if not _same(v, defaults.get(k))]
        return f"{type(self).__name__}({', '.join(changed)})"

    def __sklearn_is_fitted__(self) -> bool:
        """Fitted once any attribute ending in ``_`` is set (scikit-learn's rule)."""
        return any(k.endswith("_") and not k.startswith("__") for k in self.__dict__)

    def _check_fitted(self) -> None:
        if not self.__sklearn_is_fitted__():
            raise NotFittedError(
                f"this {self.kind} model is not fitted yet: call fit(sequences) first, or load it with from_dict"
            )

    def __getattr__(self, name: str) -> Any:
        # only reached when normal lookup fails: a missing fitted attribute means the model was never fitted
        if name.endswith("_") and not name.startswith("__") and not self.__sklearn_is_fitted__():
            raise NotFittedError(f"this {self.kind} model is not fitted yet: {name!r} is set by fit(sequences)")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @abstractmethod
    def fit(self, sequences: Sequences) -> Self:
        """Validate the hyperparameters, learn from training orders, set the fitted state; return ``self``."""

    @abstractmethod
    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """P(next object = o) for each distinct ``o`` in ``remaining``; values are positive and sum to 1."""

    def order(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
    ) -> list[str]:
        """A full order of the multiset ``objects`` (copies kept), after ``history``."""
        self._check_fitted()
        left = Counter(objects)
        done = list(history)
        out: list[str] = []
        while left:
            dist = self.next_distribution(done, list(left.elements()))
            best = max(dist, key=lambda o: (dist[o], -_first_index(objects, o)))
            out.append(best)
            done.append(best)
            left[best] -= 1
            if not left[best]:
                del left[best]
        return out

    def sample(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
        temperature: float = 1.0,
    ) -> list[str]:
        """A random order of the multiset ``objects``, drawn object by object from :meth:`next_distribution`.

        Each step draws the next object with probability ``p ** (1 / temperature)`` (renormalised): 1 is the
        model's own distribution, lower is sharper (towards :meth:`order`'s greedy walk), higher flatter.
        People do not pack one fixed order per object set; a sampler can look like them where the most
        probable order cannot (docs/evaluation.md, "Turing test").
        """
        self._check_fitted()
        inverse = 1.0 / check_temperature(temperature)
        rng = rng if rng is not None else np.random.default_rng()
        left = Counter(objects)
        done = list(history)
        out: list[str] = []
        while left:
            if len(left) == 1:
                only = next(iter(left))
                out.extend([only] * left[only])
                break
            dist = self.next_distribution(done, list(left.elements()))
            keys = list(dist)
            pick = keys[draw(np.log(np.maximum(np.array([dist[k] for k in keys]), 1e-300)) * inverse, rng)]
            out.append(pick)
            done.append(pick)
            left[pick] -= 1
            if not left[pick]:
                del left[pick]
        return out

    def step_logits(self, order: Sequence[str], *, history: Sequence[str] = ()) -> list[tuple[np.ndarray, int]]:
        """Teacher-forced: for each step of ``order`` with two or more distinct objects left, the log-probabilities
        of those objects and the index of the one packed (what a temperature is calibrated on)."""
        self._check_fitted()
        out: list[tuple[np.ndarray, int]] = []
        done = list(history)
        order = list(order)
        for i, obj in enumerate(order):
            remaining = order[i:]
            if len(set(remaining)) > 1:
                dist = self.next_distribution(done, remaining)
                keys = list(dist)
                out.append((np.log(np.maximum([dist[k] for k in keys], 1e-300)), keys.index(obj)))
            done.append(obj)
        return out

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fitted state (numbers and strings only)."""

    @classmethod
    @abstractmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of ``to_dict``: a fitted model; raises :class:`ModelError` naming what is wrong."""

    # --- validation helpers for fit ---------------------------------------------------------------------

    def _positive(self, name: str) -> float:
        """Hyperparameter ``name`` as a positive finite float."""
        value = getattr(self, name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
            raise ModelError(f"{self.kind} model: option {name!r} must be a positive number, got {value!r}")
        return float(value)

    def _integer(self, name: str, *, minimum: int) -> int:
        """Hyperparameter ``name`` as an integer ``>= minimum`` (an integral float such as ``3.0`` is accepted)."""
        value = getattr(self, name)
        ok = not isinstance(value, bool) and (
            isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        )
        if not ok or value < minimum:
            raise ModelError(f"{self.kind} model: option {name!r} must be an integer >= {minimum}, got {value!r}")
        return int(value)

    def _optional_non_negative(self, name: str) -> float | None:
        """Hyperparameter ``name`` as ``None`` or a non-negative finite float."""
        value = getattr(self, name)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < math.inf:
            raise ModelError(f"{self.kind} model: option {name!r} must be null or a number >= 0, got {value!r}")
        return float(value)

    @classmethod
    def _from_file_options(cls, data: dict[str, Any]) -> Self:
        """An unfitted model with the hyperparameters a model file's ``options`` field records."""
        options = data.get("options", {})
        if not isinstance(options, dict):
            raise ModelError(f"{cls.kind} model: field 'options' must be an object, got {options!r}")
        names = cls._param_names()
        for name in options:
            if name not in names:
                raise ModelError(
                    f"{cls.kind} model: field 'options' has unknown option {name!r}; expected {_listing(names)}"
                )
        return cls(**options)


def check_temperature(temperature: Any) -> float:
    """``temperature`` as a positive finite float; anything else is an :class:`InputError` naming it."""
    if isinstance(temperature, bool) or not isinstance(temperature, int | float) or not 0 < temperature < math.inf:
        raise InputError(f"temperature must be a positive number, got {temperature!r}")
    return float(temperature)


def draw(scores: np.ndarray, rng: np.random.Generator) -> int:
    """An index drawn with probability ``softmax(scores)`` (``-inf`` = impossible), by one uniform number."""
    weights = np.exp(scores - scores.max())
    cumulative = np.cumsum(weights)
    return min(int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right")), len(scores) - 1)


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b) and type(a) is type(b)
    except Exception:  # e.g. arrays: show them
        return False


def _listing(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names) if names else "none (this family has no options)"


def _first_index(items: Sequence[str], item: str) -> int:
    return list(items).index(item)


_REGISTRY: dict[str, type[OrderModel]] = {}


def register(cls: type[OrderModel]) -> type[OrderModel]:
    """Class decorator: make a family available under its ``kind`` (its hyperparameters are checked here)."""
    cls._param_names()
    _REGISTRY[cls.kind] = cls
    return cls


def available() -> list[str]:
    """Registered family kinds."""
    _load_builtin()
    return sorted(_REGISTRY)


def get(kind: str) -> type[OrderModel]:
    """The family registered as ``kind``."""
    _load_builtin()
    try:
        return _REGISTRY[kind]
    except KeyError:
        raise ModelError(f"unknown model family {kind!r}; expected one of {', '.join(sorted(_REGISTRY))}") from None


def _load_builtin() -> None:
    """Import every module of :mod:`packseq.models` once, so their ``@register`` runs."""
    import importlib
    import pkgutil

    import packseq.models as package

    for info in pkgutil.iter_modules(package.__path__):
        if info.name != "base":
            importlib.import_module(f"packseq.models.{info.name}")
