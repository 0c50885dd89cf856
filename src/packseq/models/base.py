"""The interface every order-model family implements, and the registry that names them.

A family is fitted on plain sequences of object names (no knowledge of BoxED), can say how likely each
remaining object is to come next given what is already in the box, and can order a multiset of objects.
The planner, the evaluation harness, the CLI's ``--method`` and the service all reach families through
:func:`get`, so a new family is usable everywhere once it is registered.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Sequence
from typing import Any, ClassVar, Self

import numpy as np

from packseq.errors import ModelError

Sequences = Sequence[Sequence[str]]


class OrderModel(ABC):
    """A fitted model that orders a multiset of objects.

    Subclasses set ``kind`` (the name used by ``--method`` and in model files), implement ``fit``,
    ``next_distribution``, ``to_dict`` and ``from_dict``; ``order`` defaults to greedy decoding of
    ``next_distribution`` and may be overridden by a family with a better decoder.
    """

    kind: ClassVar[str]

    @classmethod
    @abstractmethod
    def fit(cls, sequences: Sequences, **options: Any) -> Self:
        """Learn from training orders."""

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

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready state (numbers and strings only)."""

    @classmethod
    @abstractmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of ``to_dict``; raises :class:`ModelError` naming what is wrong."""


def _first_index(items: Sequence[str], item: str) -> int:
    return list(items).index(item)


_REGISTRY: dict[str, type[OrderModel]] = {}


def register(cls: type[OrderModel]) -> type[OrderModel]:
    """Class decorator: make a family available under its ``kind``."""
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
