"""The 24 BoxED objects and the one place where object names are resolved.

Every entry point (CLI, service, model training on BoxED) goes through :func:`resolve`, so a user may
write ``"003"``, ``"cracker box"``, ``"Cracker Box"`` or ``"003 cracker box"`` and always get the
canonical key, spelled exactly as the dataset spells it.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

from packseq.errors import UnknownObjectError

__all__ = ["CATALOGUE", "START", "Catalogue", "ObjectInfo", "resolve", "resolve_in_vocabulary"]

START = "<start>"
"""The chain's initial state; never an object."""


@dataclass(frozen=True, slots=True)
class ObjectInfo:
    """One catalogue entry."""

    key: str
    """Canonical key as BoxED spells it, e.g. ``"003 cracker box"``."""
    ycb: str
    """Three-digit number; 100-103 are the non-YCB objects."""
    name: str
    """Display name."""
    aliases: tuple[str, ...] = field(default=())
    """Other spellings seen in the wild (Unity assets, YCB official names)."""

    @property
    def short(self) -> str:
        """The key without its number, e.g. ``"cracker box"``."""
        return self.key.split(" ", 1)[1]


_ENTRIES: tuple[ObjectInfo, ...] = (
    ObjectInfo("002 masterchef can", "002", "Master Chef Can", ("master chef can", "master chef coffee can")),
    ObjectInfo("003 cracker box", "003", "Cracker Box"),
    ObjectInfo("004 sugar box", "004", "Sugar Box"),
    ObjectInfo("005 tomato soup can", "005", "Tomato Soup Can", ("tomato coup can",)),
    ObjectInfo("006 mustard bottle", "006", "Mustard Bottle"),
    ObjectInfo("007 tuna fish can", "007", "Tuna Fish Can", ("tuna can",)),
    ObjectInfo("008 pudding box", "008", "Pudding Box"),
    ObjectInfo("010 potted meat can", "010", "Potted Meat Can"),
    ObjectInfo("011 banana", "011", "Banana"),
    ObjectInfo("012 strawberry", "012", "Strawberry"),
    ObjectInfo("013 apple", "013", "Apple"),
    ObjectInfo("014 lemon", "014", "Lemon"),
    ObjectInfo("015 peach", "015", "Peach"),
    ObjectInfo("016 pear", "016", "Pear"),
    ObjectInfo("017 orange", "017", "Orange"),
    ObjectInfo("018 plum", "018", "Plum"),
    ObjectInfo("021 bleach cleanser", "021", "Bleach Cleanser", ("bleach",)),
    ObjectInfo("025 mug", "025", "Mug"),
    ObjectInfo("057 racquetball", "057", "Racquetball", ("racquet ball",)),
    ObjectInfo("058 golf ball", "058", "Golf Ball", ("golfball",)),
    ObjectInfo("100 half egg carton", "100", "Half Egg Carton", ("egg carton",)),
    ObjectInfo("101 bread", "101", "Bread"),
    ObjectInfo("102 toothbrush", "102", "Toothbrush", ("tooth brush",)),
    ObjectInfo("103 toothpaste", "103", "Toothpaste", ("tooth paste",)),
)


def _norm(text: str) -> str:
    """Case-, space-, underscore- and hyphen-insensitive form of a name."""
    text = text.strip().lower().replace("_", " ").replace("-", " ")
    return re.sub(r"\s+", " ", text)


class Catalogue:
    """An ordered set of objects with name resolution."""

    def __init__(self, entries: Iterable[ObjectInfo]) -> None:
        self._entries = tuple(entries)
        self._by_key = {e.key: e for e in self._entries}
        lookup: dict[str, str] = {}
        for e in self._entries:
            spellings = {e.key, e.short, e.name, e.ycb, e.ycb.lstrip("0"), *e.aliases}
            spellings |= {f"{e.ycb} {a}" for a in e.aliases}
            spellings |= {f"{e.ycb} {e.name}"}
            for s in spellings:
                lookup[_norm(s)] = e.key
        self._lookup = lookup

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[ObjectInfo]:
        return iter(self._entries)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and _norm(name) in self._lookup

    def __getitem__(self, key: str) -> ObjectInfo:
        return self._by_key[self.resolve(key)]

    def __repr__(self) -> str:
        return f"Catalogue({len(self)} objects)"

    @property
    def keys(self) -> tuple[str, ...]:
        """Canonical keys in YCB-number order (the thesis's state order)."""
        return tuple(e.key for e in self._entries)

    def suggest(self, name: str, n: int = 3) -> list[str]:
        """The closest canonical keys to a name that did not resolve (a shared word counts most)."""
        target = _norm(name)
        words = {w for w in target.split() if len(w) >= 3}
        scores: dict[str, float] = {}
        for spelling, key in self._lookup.items():
            score = difflib.SequenceMatcher(None, target, spelling).ratio()
            if any(w in spelling for w in words):
                score += 1.0
            if score > scores.get(key, -1.0):
                scores[key] = score
        ranked = sorted(scores.items(), key=lambda kv: (-kv[1], kv[0]))
        close = [k for k, score in ranked[:n] if score >= 0.6]
        return close or [k for k, _ in ranked[:n]]

    def resolve(self, name: str) -> str:
        """The canonical key of ``name``; raises :class:`UnknownObjectError` with suggestions."""
        if not isinstance(name, str):
            raise UnknownObjectError(repr(name), where="catalogue (expected a string)")
        key = self._lookup.get(_norm(name))
        if key is None:
            # dataset and Unity ids: "003 cracker box(Clone)-8620", "003 cracker box(Clone)", "058 golf ball-23680"
            stripped = re.sub(r"\s*\(clone\)\s*", " ", _norm(name))
            stripped = re.sub(r"\s*[- ]\d+$", "", stripped.strip())
            key = self._lookup.get(_norm(stripped))
        if key is None:
            raise UnknownObjectError(name, self.suggest(name))
        return key

    def resolve_many(self, names: Sequence[str]) -> list[str]:
        """Resolve each name, keeping order and copies."""
        return [self.resolve(n) for n in names]


CATALOGUE = Catalogue(_ENTRIES)
"""The 24 BoxED objects."""


def resolve(name: str) -> str:
    """Canonical BoxED key for ``name`` (see :class:`Catalogue`)."""
    return CATALOGUE.resolve(name)


def resolve_in_vocabulary(name: str, vocabulary: Sequence[str]) -> str:
    """Resolve ``name`` against a model's own vocabulary (for models not trained on BoxED).

    Exact match first, then case-insensitive, then the BoxED catalogue if its key is in the vocabulary.
    """
    if name in vocabulary:
        return name
    normalised = {_norm(v): v for v in vocabulary}
    hit = normalised.get(_norm(name))
    if hit is not None:
        return hit
    if name in CATALOGUE:
        key = CATALOGUE.resolve(name)
        if key in vocabulary:
            return key
    close = difflib.get_close_matches(_norm(name), list(normalised), n=3, cutoff=0.5)
    raise UnknownObjectError(name, [normalised[c] for c in close], where="model vocabulary")
