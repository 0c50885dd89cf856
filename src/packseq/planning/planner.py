"""Plan a whole packing episode the way the thesis's VR loop did (§4.3.3), with any method.

* :meth:`Planner.predict` makes one prediction from ``<start>``: a chunk of at most ``max_length`` objects
  (Beam-3 by default), possibly shorter than the input.
* :meth:`Planner.plan` repeats: take the chunk, ask again from ``<start>`` for what is left, until every
  object is ordered.
* :meth:`Planner.start` opens a :class:`PlanningSession` that is told each placement with its height;
  a placement at or above ``stack_height`` (box-normalised: 0 = floor, 1 = rim) ends the current chunk and
  the next one is predicted from ``<start>`` (stack detection: the next object goes next to the stack, at the
  bottom, so it should be a big one from the top of the chain).

**Objects the chain cannot reach.** With a chain method, an object that no path from ``<start>`` reaches
(one the catalogue knows but training never kept, or one pruned as too rare) can never be predicted. Such
objects are never dropped: they are listed in ``unreachable`` and placed *after* every reachable object, in
the order they were given, cut into chunks of ``max_length`` like the rest. Family methods
(:mod:`packseq.models`) order every object themselves, so they report none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from packseq.errors import InputError, ModelError
from packseq.markov.decoding import Query, beam_decode, greedy_decode, sample_decode
from packseq.model import Model
from packseq.modelfile import load_model
from packseq.planning.options import DEFAULT_STACK_HEIGHT, Method, PlanOptions

__all__ = ["DEFAULT_STACK_HEIGHT", "Plan", "Planner", "PlanningSession"]


@dataclass(frozen=True)
class Plan:
    """A whole episode: the full order, the chunks it was predicted in, and the objects the chain can't reach."""

    plan: list[str]
    chunks: list[list[str]]
    unreachable: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape of ``packseq plan --json``."""
        return {"plan": self.plan, "chunks": self.chunks, "unreachable": self.unreachable}


class Planner:
    """Orders objects with one model and one method; cheap to build, safe to reuse across requests.

    ``Planner(model, options)`` with a :class:`~packseq.planning.options.PlanOptions`; keyword arguments
    (``Planner(model, method="beam-3")``) replace single options. The method names one entry of the method
    registry (:mod:`packseq.planning.options`): a chain decoder, ``random``, or a family kind stored in the
    model (``model.methods``); ``None`` takes ``model.default_method``.
    Randomness (``random``, ``sample``, families that use it) is seeded afresh from ``seed`` by every call,
    so a given seed always gives the same answer. ``sample=True`` draws the order of any chain or family method
    step by step from its next-object distribution at ``temperature`` (None = the model file's calibrated one).
    """

    def __init__(
        self, model: Model | str | Path | None = None, options: PlanOptions | None = None, **changes: Any
    ) -> None:
        self.model = model if isinstance(model, Model) else load_model(model)
        options = options or PlanOptions()
        if changes:
            options = options.replace(**changes)
        self.options = options
        self.spec: Method = options.method_for(self.model)
        self.method = self.spec.name
        self.max_length = self.spec.chunk_length(options)

    @property
    def beam_width(self) -> int:
        return self.options.beam_width

    @property
    def seed(self) -> int | None:
        return self.options.seed

    @property
    def temperature(self) -> float:
        """The sampling temperature: the option, else the model file's calibrated one for this method, else 1."""
        return self.options.temperature_for(self.model, "chain" if self.uses_chain else self.method)

    @property
    def sample(self) -> bool:
        """Whether orders are drawn (``sample=True``, or a method that always draws)."""
        return self.spec.samples(self.options)

    @property
    def stack_height(self) -> float:
        return self.options.stack_height

    def __repr__(self) -> str:
        return (
            f"Planner(method={self.method!r}, beam_width={self.beam_width}, max_length={self.max_length}, "
            f"seed={self.seed}, sample={self.options.sample}, temperature={self.temperature}, "
            f"stack_height={self.stack_height})"
        )

    @property
    def uses_chain(self) -> bool:
        return self.spec.source == "chain"

    def resolve(self, objects: Sequence[str]) -> list[str]:
        """The model's spelling of each name (copies kept); unknown names raise with suggestions."""
        if isinstance(objects, str):
            raise InputError(f"objects must be a list of names, got the string {objects!r}")
        return [self.model.resolve(o) for o in objects]

    def _rng(self) -> np.random.Generator | None:
        """A fresh generator from ``seed`` (None for the deterministic methods: seeding costs ~0.1 ms)."""
        if self.spec.source == "chain" and self.spec.deterministic and not self.options.sample:
            return None
        return np.random.default_rng(self.seed)

    # --- one chunk ----------------------------------------------------------------------------------

    def _chain_chunk(self, query: Query, remaining: Sequence[int], rng: np.random.Generator | None) -> list[str]:
        drawn = self.options.sample  # every chain decoder samples the same chain, step by step
        if self.spec.decoder == "beam" and not drawn:
            return beam_decode(query, remaining, beam_width=self.beam_width, max_length=self.max_length).sequence
        if self.spec.decoder == "greedy" and not drawn:
            return greedy_decode(query, remaining, max_length=self.max_length).sequence
        return sample_decode(
            query, remaining, temperature=self.temperature, rng=rng, max_length=self.max_length
        ).sequence

    def _full_order(self, objects: list[str], history: Sequence[str], rng: np.random.Generator | None) -> list[str]:
        """Non-chain methods: the whole multiset in order."""
        assert rng is not None
        if self.spec.source == "random":
            return [objects[i] for i in rng.permutation(len(objects)).tolist()]
        family = self.model.families[self.method]
        if self.options.sample:
            order = family.sample(objects, history=tuple(history), rng=rng, temperature=self.temperature)
        else:
            order = family.order(objects, history=tuple(history), rng=rng)
        if sorted(order) != sorted(objects):
            raise ModelError(f"model family {self.method!r} returned an order that is not a permutation of its input")
        return list(order)

    def _cut(self, order: list[str]) -> list[list[str]]:
        step = self.max_length or max(len(order), 1)
        return [order[i : i + step] for i in range(0, len(order), step)]

    def predict(self, objects: Sequence[str]) -> list[str]:
        """One prediction from ``<start>`` (canonical names); may hold fewer objects than given."""
        names = self.resolve(objects)
        rng = self._rng()
        if not names:
            return []
        if self.uses_chain:
            query = Query(self.model.chain, names)
            return self._chain_chunk(query, query.counts, rng)
        return self._cut(self._full_order(names, (), rng))[0]

    # --- a whole episode ----------------------------------------------------------------------------

    def plan(self, objects: Sequence[str]) -> Plan:
        """Every object ordered: chunk after chunk from ``<start>``, then the unreachable ones (see module doc)."""
        names = self.resolve(objects)
        rng = self._rng()
        if not self.uses_chain:
            order = self._full_order(names, (), rng) if names else []
            return Plan(order, self._cut(order) if order else [], [])
        query = Query(self.model.chain, names)
        reachable = query.reachable_from_start()
        left = [c if j in reachable else 0 for j, c in enumerate(query.counts)]
        unreachable = [n for n in names if query.position[n] not in reachable]
        chunks: list[list[str]] = []
        while any(left):
            chunk = self._chain_chunk(query, left, rng)
            if not chunk:  # cannot happen for objects reachable from <start>; never loop forever
                break
            for name in chunk:
                left[query.position[name]] -= 1
            chunks.append(chunk)
        stuck = [n for j, n in enumerate(query.names) for _ in range(left[j])]
        tail = stuck + unreachable
        if tail:
            chunks.extend(self._cut(tail))
        return Plan([o for c in chunks for o in c], chunks, stuck + unreachable)

    def start(self, objects: Sequence[str]) -> PlanningSession:
        """A session that is told each placement (see :class:`PlanningSession`)."""
        return PlanningSession(self, self.resolve(objects))


class PlanningSession:
    """One packing episode, placement by placement.

    ``next`` is the rest of the current chunk (what to pack now, in order), ``remaining`` every object not yet
    placed, ``done`` whether all are placed. :meth:`placed` records a placement: the object leaves
    ``remaining`` (and the chunk, if it was in it — placing something other than the suggestion is allowed);
    when the chunk is used up, or the placement's height is at or above the planner's ``stack_height``, the
    next chunk is predicted from ``<start>`` for what is left.
    """

    def __init__(self, planner: Planner, objects: list[str]) -> None:
        self.planner = planner
        self._rng = planner._rng()
        self._left: list[str] = list(objects)
        self.history: list[tuple[str, float | None]] = []
        """Placements so far: ``(object, height)``."""
        self.chunks: list[list[str]] = []
        """Every chunk predicted, in order (the first is the start prediction)."""
        self.replans = 0
        """Chunks started early because a placement topped a stack."""
        self.unreachable: list[str] = []
        self._query = Query(planner.model.chain, objects) if planner.uses_chain else None
        if self._query is not None:
            reach = self._query.reachable_from_start()
            self.unreachable = [o for o in objects if self._query.position[o] not in reach]
        self._chunk: list[str] = []
        self._new_chunk()

    def __repr__(self) -> str:
        return f"PlanningSession(next={self.next}, remaining={len(self._left)}, placed={len(self.history)})"

    @property
    def next(self) -> list[str]:
        """The objects to pack now, in order (the rest of the current chunk)."""
        return list(self._chunk)

    @property
    def remaining(self) -> list[str]:
        """Objects not yet placed (copies kept)."""
        return list(self._left)

    @property
    def done(self) -> bool:
        return not self._left

    @property
    def placed_objects(self) -> list[str]:
        return [o for o, _ in self.history]

    def _new_chunk(self) -> None:
        if not self._left:
            self._chunk = []
            return
        p = self.planner
        if self._query is None:
            order = p._full_order(list(self._left), self.placed_objects, self._rng)
            chunk = p._cut(order)[0]
        else:
            q = self._query
            counts = [0] * len(q.names)
            for o in self._left:
                counts[q.position[o]] += 1
            for o in self.unreachable:
                if o in self._left:
                    counts[q.position[o]] = 0
            chunk = p._chain_chunk(q, counts, self._rng) if any(counts) else []
            if not chunk:  # only unreachable objects are left: the documented fallback order
                chunk = p._cut([o for o in self._left])[0]
        self._chunk = chunk
        self.chunks.append(list(chunk))

    def placed(self, obj: str, height: float | None = None) -> list[str]:
        """Record that ``obj`` went into the box at ``height`` (box-normalised); returns the new ``next``."""
        name = self.planner.model.resolve(obj)
        if name not in self._left:
            left = ", ".join(sorted(set(self._left))) or "nothing (the session is done)"
            raise InputError(f"object {name!r} is not left to pack; left: {left}")
        if height is not None and (isinstance(height, bool) or not isinstance(height, int | float)):
            raise InputError(f"height must be a number (box heights) or None, got {height!r}")
        if height is not None and not np.isfinite(height):
            raise InputError(f"height must be finite, got {height!r}")
        self._left.remove(name)
        self.history.append((name, None if height is None else float(height)))
        if name in self._chunk:
            self._chunk.remove(name)
        stacked = height is not None and height >= self.planner.stack_height
        if stacked and self._chunk and self._left:
            self.replans += 1
        if stacked or not self._chunk:
            self._new_chunk()
        return self.next
