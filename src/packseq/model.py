"""The ``Model`` aggregate: the chain, the order-model families, the vocabulary, provenance, name resolution.

Training is :mod:`packseq.training`; the file format and the packaged default are :mod:`packseq.modelfile`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from packseq.catalogue import CATALOGUE, resolve, resolve_in_vocabulary
from packseq.errors import UnknownObjectError
from packseq.markov.chain import MarkovChain
from packseq.models.base import OrderModel

__all__ = ["Model"]

PREFERRED_METHOD = "attributes"
"""The default method when the model has it: it ties the best whole-order baseline, predicts the next object
best and is the only one that places objects never seen in training (docs/models.md); else ``beam``."""


@dataclass(eq=False)
class Model:
    """Everything ``packseq predict`` / ``plan`` need, as stored in one model file."""

    chain: MarkovChain
    families: dict[str, OrderModel] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    vocabulary: tuple[str, ...] = ()
    """Every object seen in training (pruned ones included), sorted."""
    options: dict[str, Any] = field(default_factory=dict)
    """Training options: ``min_support``, ``self_loops`` and the family options."""
    names: str = "vocabulary"
    """``"catalogue"``: names resolve through the BoxED catalogue; ``"vocabulary"``: through the vocabulary."""
    unknown_families: dict[str, Any] = field(default_factory=dict)
    """Families of kinds this packseq does not know, kept verbatim so re-saving loses nothing."""
    placement: Any = None
    """The learned placement model (``packseq.placement.LearnedPlacement``), or ``None`` (section ``placement``)."""
    temperatures: dict[str, float] = field(default_factory=dict)
    """Calibrated sampling temperature per family kind (and ``chain``), chosen by ``train`` with grouped CV;
    ``--sample`` without ``--temperature`` uses it (section ``temperatures``; absent in older files)."""

    @property
    def methods(self) -> list[str]:
        """Every value ``Planner(method=...)`` accepts for this model."""
        from packseq.planning.options import methods_for

        return methods_for(self)

    @property
    def default_method(self) -> str:
        """``attributes`` when this model has that family, else the thesis's ``beam``."""
        return PREFERRED_METHOD if PREFERRED_METHOD in self.families else "beam"

    def resolve(self, name: str) -> str:
        """The model's spelling of ``name``: canonical catalogue key, or vocabulary entry.

        For a catalogue model any catalogue object resolves, trained on or not. For either kind of model a
        name that does not resolve is still accepted, as given, when a family says it knows it (a family
        may define ``knows(name) -> bool``, e.g. one that describes objects by attributes).
        """
        if self.names == "catalogue":
            cache = self.__dict__.setdefault("_resolved", {})
            key = cache.get(name)
            if key is None:
                try:
                    key = resolve(name)
                except UnknownObjectError:
                    if self._family_knows(name):
                        return name
                    raise
                if len(cache) < 10_000:
                    cache[name] = key
            return key
        known = self.__dict__.get("_known")
        if known is None or len(known) != len(self.vocabulary):
            known = self.__dict__["_known"] = frozenset(self.vocabulary)
        if name in known:
            return name
        try:
            return resolve_in_vocabulary(name, self.vocabulary)
        except UnknownObjectError:
            if self._family_knows(name):
                return name
            raise

    def _family_knows(self, name: str) -> bool:
        """Whether a family describes ``name`` although training never saw it (e.g. by its attributes)."""
        for family in self.families.values():
            knows = getattr(family, "knows", None)
            if callable(knows) and knows(name):
                return True
        return False

    def __repr__(self) -> str:
        source = self.provenance.get("source", "?")
        families = sorted(self.families)
        return f"Model({len(self.vocabulary)} objects, {self.chain!r}, families={families}, source={source!r})"


def names_mode(vocabulary: Sequence[str], kind: str) -> str:
    if kind in ("boxed", "legacy-pickle"):
        return "catalogue"
    keys = set(CATALOGUE.keys)
    return "catalogue" if vocabulary and all(v in keys for v in vocabulary) else "vocabulary"
