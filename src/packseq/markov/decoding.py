"""Decoders that turn a chain and a multiset of objects into an order: Algorithm 4.1 and its simpler kin.

**Beam search (thesis Algorithm 4.1, as the issue states it).** A beam is a sequence starting at
``<start>``, its probability, and the multiset of objects it has not packed (copies count). Repeat:

1. for every beam below ``max_length``, find the smallest level ``k`` of the level table of its last state
   that holds one of the beam's remaining objects; let ``K`` be the smallest such ``k`` over all beams;
2. if there is none, stop and return the most probable beam (the first, since the list is kept sorted);
3. extend every beam whose smallest level is ``K`` by each of its remaining objects at level ``K``, in
   level-table order (probability times that level's probability; a jump over ``K`` transitions appends
   only the target object). Every other beam is dropped: beams with nothing valid at ``K``, and beams that
   reached ``max_length``;
4. sort the new beams by probability, stable (ties keep beam order, then level-table order), keep the top
   ``beam_width``.

The thesis's pseudo-code keeps non-extended beams in the open list; the issue drops them, which is what the
thesis asks for in prose ("choose sequences that can still expand to the detriment of sequences that have
already reached a leaf node"). Beam-N is ``max_length=None``; Beam-3 is ``max_length=3``. A prediction may
hold fewer objects than given: objects no level table reaches stay unpacked (the planner handles them).

**Greedy** follows one path: at the smallest level with a remaining object, the most probable one (ties: the
first in level-table order), so ``beam_width=1`` gives exactly the greedy order. **Sampling** draws at that
same level with weights ``p ** (1 / temperature)``. **Random** is a uniform shuffle of the multiset.
Everything random goes through ``numpy.random.default_rng(seed)``: one seed, one answer.

Decoding works on a :class:`Query`, the chain restricted to the objects asked about, so each step costs a few
list look-ups however large the chain is.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from packseq.catalogue import START
from packseq.errors import InputError
from packseq.markov.chain import SMALL_CHAIN, MarkovChain

_START = -1

DEFAULT_BEAM_WIDTH = 5
"""Beams kept by Algorithm 4.1, as in the thesis (§4.3.2)."""

DEFAULT_TEMPERATURE = 1.0
"""Sampling temperature: 1 draws from the model's own probabilities."""


class _Row:
    """The targets of one query found so far from one source, sorted by (level, rank): final up to ``depth``."""

    __slots__ = ("depth", "done", "entries", "missing", "reach")

    def __init__(self, reach: Any, missing: np.ndarray) -> None:
        self.reach = reach
        self.entries: list[tuple[int, int, float]] = []
        self.missing = missing  # state indices of the targets not yet found
        self.depth = 0
        self.done = False


class Query:
    """A chain restricted to one multiset of objects (names as the chain spells them).

    ``names[j]`` is the j-th distinct object (first-seen order) and ``counts[j]`` its copies. Names the chain
    has no state for are kept: no level table reaches them. ``start`` is ``<start>`` unless the order
    continues from an object already packed (same tables, same tie-breaks). Level tables are grown only as far as the
    decoder needs (the first level holding a remaining object), so a query on a huge chain stays cheap.
    """

    def __init__(self, chain: MarkovChain, objects: Sequence[str], *, start: str = START) -> None:
        if isinstance(objects, str):
            raise InputError(f"objects must be a list of names, got the string {objects!r}")
        self.chain = chain
        self.start = chain.index(start)
        """State the decoders begin in (``<start>``; another state continues an order already begun)."""
        position: dict[str, int] = {}
        counts: list[int] = []
        for name in objects:
            j = position.setdefault(name, len(position))
            if j == len(counts):
                counts.append(0)
            counts[j] += 1
        self.names: list[str] = list(position)
        self.position = position
        """Local index of each distinct name."""
        self.counts: tuple[int, ...] = tuple(counts)
        index = chain.state_index
        self._state = [index.get(n, -1) for n in self.names]
        self._targets = [(j, s) for j, s in enumerate(self._state) if s > 0]
        self._local = {s: j for j, s in self._targets}
        self._target_states = np.array([s for _, s in self._targets], dtype=np.int64)
        self._small = len(chain.states) <= SMALL_CHAIN
        self._rows: dict[int, _Row] = {}

    def _row(self, source: int) -> _Row:
        row = self._rows.get(source)
        if row is None and self._small:
            state = self.start if source == _START else self._state[source]
            row = _Row(None, self._target_states[:0])
            local = self._local
            row.entries = [(local[j], k, p) for j, k, p in self.chain.ordered(state) if j in local]
            row.done = True
            self._rows[source] = row
        elif row is None:
            state = self.start if source == _START else self._state[source]
            reach = self.chain.reach(state, lazy=True) if state >= 0 and self._targets else None
            row = _Row(reach, self._target_states if reach is not None else self._target_states[:0])
            row.done = reach is None
            self._rows[source] = row
            if reach is not None:
                self._refresh(row)
        return row

    def _refresh(self, row: _Row) -> None:
        """Move the targets the (shared, cached) table now covers into the row."""
        reach = row.reach
        with self.chain.lock:
            depth, exhausted = reach.depth, reach.exhausted
            if depth > row.depth and row.missing.size:
                states = row.missing
                level = reach.level[states]
                found_mask = level > 0
                if found_mask.any():
                    hs = states[found_mask]
                    lv, rank, neg = level[found_mask].tolist(), reach.rank[hs].tolist(), (-reach.prob[hs]).tolist()
                    keys = (lv, rank, neg, hs.tolist())
                    # level, then level-table order: rank (explicit tables) or probability, then state index
                    found = sorted(zip(*keys, strict=True))
                    local = self._local
                    row.entries.extend((local[s], k, -neg) for k, _, neg, s in found)  # all beyond the old depth
                    row.missing = states[~found_mask]
            row.depth = depth
            row.done = exhausted or not row.missing.size

    def frontier(self, source: int, remaining: Sequence[int]) -> tuple[int, list[tuple[int, float]]]:
        """The smallest level of ``source``'s table holding a remaining object, and those objects in level
        order as ``(local index, probability)``; ``(0, [])`` when none is reachable."""
        row = self._row(source)
        while True:
            best = 0
            out: list[tuple[int, float]] = []
            for j, k, p in row.entries:
                if remaining[j]:
                    if not best:
                        best = k
                    elif k != best:
                        break
                    out.append((j, p))
            if best:
                return best, out
            if row.done:
                return 0, []
            self._grow(row)

    def _grow(self, row: _Row) -> None:
        if row.reach.depth <= row.depth:
            self.chain.expand(row.reach)
        self._refresh(row)

    def order(self, source: int) -> list[tuple[int, int, float]]:
        """``(target, level, probability)`` for every target reachable from local ``source``, by level then rank."""
        row = self._row(source)
        while not row.done:
            self._grow(row)
        return list(row.entries)

    def reachable_from_start(self) -> set[int]:
        """Local indices some path from ``<start>`` reaches."""
        return {j for j, _, _ in self.order(_START)}


@dataclass(frozen=True)
class Decoded:
    """An order (names) and the product of the level probabilities along it."""

    sequence: list[str]
    probability: float


def _check_length(max_length: int | None) -> None:
    if max_length is not None and (isinstance(max_length, bool) or not isinstance(max_length, int) or max_length < 1):
        raise InputError(f"max_length must be a positive integer or None, got {max_length!r}")


def beam_decode(
    query: Query,
    remaining: Sequence[int] | None = None,
    *,
    beam_width: int = DEFAULT_BEAM_WIDTH,
    max_length: int | None = None,
) -> Decoded:
    """Algorithm 4.1 on a :class:`Query` (``remaining``: copies left per distinct object; default all)."""
    if isinstance(beam_width, bool) or not isinstance(beam_width, int) or beam_width < 1:
        raise InputError(f"beam_width must be a positive integer, got {beam_width!r}")
    _check_length(max_length)
    rem = tuple(query.counts if remaining is None else remaining)
    beams: list[tuple[tuple[int, ...], float, Sequence[int], int]] = [((), 1.0, rem, _START)]
    while True:
        steps: list[tuple[int, list[tuple[int, float]]]] = []
        best = 0
        for seq, _, left, last in beams:
            if max_length is not None and len(seq) >= max_length:
                steps.append((0, []))
                continue
            k, cand = query.frontier(last, left)
            steps.append((k, cand))
            if k and (not best or k < best):
                best = k
        if not best:
            break
        # rank the extensions first (stable: ties keep beam order, then level order), build only the kept ones
        ranked = []
        n = 0
        for b, ((_, prob, _, _), (k, cand)) in enumerate(zip(beams, steps, strict=True)):
            if k != best:
                continue
            for j, p in cand:
                ranked.append((-(prob * p), n, b, j))
                n += 1
        ranked.sort()
        kept: list[tuple[tuple[int, ...], float, Sequence[int], int]] = []
        for neg, _, b, j in ranked[:beam_width]:
            seq, _, left, _ = beams[b]
            after = list(left)
            after[j] -= 1
            kept.append(((*seq, j), -neg, after, j))
        beams = kept
    seq, prob, _, _ = beams[0]
    return Decoded([query.names[j] for j in seq], prob)


def _walk(
    query: Query,
    remaining: Sequence[int] | None,
    max_length: int | None,
    choose: Callable[[list[tuple[int, float]]], tuple[int, float]],
) -> Decoded:
    """One object at a time: ``choose`` picks among the candidates at the smallest valid level."""
    _check_length(max_length)
    left = list(query.counts if remaining is None else remaining)
    seq: list[int] = []
    prob = 1.0
    last = _START
    while max_length is None or len(seq) < max_length:
        k, cand = query.frontier(last, left)
        if not k:
            break
        j, p = choose(cand)
        seq.append(j)
        prob *= p
        left[j] -= 1
        last = j
    return Decoded([query.names[j] for j in seq], prob)


def greedy_decode(query: Query, remaining: Sequence[int] | None = None, *, max_length: int | None = None) -> Decoded:
    """The most probable next object at the smallest valid level, step by step."""
    return _walk(query, remaining, max_length, lambda cand: max(cand, key=lambda c: c[1]))


def sample_decode(
    query: Query,
    remaining: Sequence[int] | None = None,
    *,
    temperature: float = DEFAULT_TEMPERATURE,
    rng: np.random.Generator | None = None,
    max_length: int | None = None,
) -> Decoded:
    """Like greedy, but draw among the objects at the smallest valid level with weights ``p ** (1/T)``."""
    _check_length(max_length)
    if isinstance(temperature, bool) or not isinstance(temperature, int | float) or not temperature > 0:
        raise InputError(f"temperature must be a positive number, got {temperature!r}")
    rng = rng if rng is not None else np.random.default_rng()

    def draw(cand: list[tuple[int, float]]) -> tuple[int, float]:
        probs = np.array([p for _, p in cand])
        if probs.max() > 0:  # p ** (1/T), scaled by the largest so that a low temperature cannot underflow
            with np.errstate(divide="ignore"):
                weights = np.exp((np.log(probs) - np.log(probs.max())) / temperature)
        else:
            weights = np.ones(len(cand))
        weights /= weights.sum()
        return cand[int(rng.choice(len(cand), p=weights)) if len(cand) > 1 else 0]

    return _walk(query, remaining, max_length, draw)


# --- the public, name-based interface (docs/architecture.md) -------------------------------------------


def beam_search(
    chain: MarkovChain,
    objects: Sequence[str],
    *,
    beam_width: int = DEFAULT_BEAM_WIDTH,
    max_length: int | None = None,
    start: str = START,
) -> list[str]:
    """Algorithm 4.1: one prediction for ``objects`` (may hold fewer objects than given)."""
    return beam_decode(Query(chain, objects, start=start), beam_width=beam_width, max_length=max_length).sequence


def greedy(
    chain: MarkovChain, objects: Sequence[str], *, max_length: int | None = None, start: str = START
) -> list[str]:
    """Greedy decoding over the level tables (equals ``beam_search(..., beam_width=1)``)."""
    return greedy_decode(Query(chain, objects, start=start), max_length=max_length).sequence


def sample(
    chain: MarkovChain,
    objects: Sequence[str],
    *,
    temperature: float = DEFAULT_TEMPERATURE,
    seed: int | np.random.Generator | None = None,
    max_length: int | None = None,
    start: str = START,
) -> list[str]:
    """Sample an order from the chain at ``temperature`` (deterministic for a given ``seed``)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    query = Query(chain, objects, start=start)
    return sample_decode(query, temperature=temperature, rng=rng, max_length=max_length).sequence


def random_order(objects: Sequence[str], *, seed: int | np.random.Generator | None = None) -> list[str]:
    """A uniformly random order of the multiset ``objects`` (the thesis's Random condition)."""
    if isinstance(objects, str):
        raise InputError(f"objects must be a list of names, got the string {objects!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    items = list(objects)
    return [items[i] for i in rng.permutation(len(items)).tolist()]


def sequence_probability(chain: MarkovChain, sequence: Sequence[str]) -> float:
    """Product of the level probabilities the decoders use for ``sequence`` from ``<start>`` (0 if impossible).

    Each step from the previous state uses the *smallest-level* entry for the next object, as the decoders do.
    """
    prob = 1.0
    prev = 0
    for name in sequence:
        j = chain.state_index.get(name)
        if j is None or j == 0:
            return 0.0
        reach = chain.reach(prev, targets=np.array([j]))
        if not reach.level[j]:
            return 0.0
        prob *= float(reach.prob[j])
        prev = j
    return prob


__all__ = [
    "START",
    "Decoded",
    "Query",
    "beam_decode",
    "beam_search",
    "greedy",
    "greedy_decode",
    "random_order",
    "sample",
    "sample_decode",
    "sequence_probability",
]
