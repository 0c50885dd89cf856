"""The packing-order Markov chain (thesis §4.3.1) and its level tables (§4.3.2).

A state is the last object packed; ``<start>`` means the box is empty. Transitions are the consecutive pairs
kept by :mod:`packseq.markov.mining`, with probability ``count / (sum of kept outgoing counts of the state)``.

**Level tables.** For a state ``s``, level ``k`` holds the states whose shortest path from ``s`` has exactly
``k`` transitions (breadth-first layers; a state appears once, at its shortest distance, and ``s`` itself
appears only if a cycle or a self-loop leads back to it). Each carries the probability of the most likely
shortest path: ``p_k(t) = max over u in level k-1 with u → t of p_{k-1}(u) · P(t | u)``. Within a level,
states are ordered by that probability, highest first, then by state index (position in ``states``).

Tables are computed lazily, one state at a time, and cached (bounded): memory grows with the states
actually used, never with ``len(states) ** 2`` up front. A chain imported from the thesis's pickle
(:mod:`packseq.markov.thesis_pickle`) instead carries *explicit* levels, used exactly as given.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from packseq.catalogue import START
from packseq.errors import ModelError, UnknownObjectError
from packseq.markov._sparse import CSR
from packseq.markov.mining import DEFAULT_MIN_SUPPORT, Encoded, SupportTable, count_support

__all__ = ["MarkovChain", "Reach"]


SMALL_CHAIN = 256
"""Chains with at most this many states keep complete level tables as Python lists (see :meth:`ordered`)."""

_CACHE_BYTES = 128 * 2**20
"""Bound on the cached level-table arrays of one chain (16 bytes per state per cached source state)."""


@dataclass(eq=False)
class Reach:
    """Level-table data of one source state, as dense arrays over state indices.

    ``level[t]`` is t's level (0: not reached), ``prob[t]`` the best shortest-path probability and
    ``rank[t]`` its position within its level for explicit tables (0 for computed ones, whose order within a
    level is by probability, then state index). For a computed chain the table may be partial: levels up to
    ``depth`` are final, and ``exhausted`` says whether the search has finished.
    """

    level: np.ndarray
    prob: np.ndarray
    rank: np.ndarray
    depth: int
    exhausted: bool
    frontier: np.ndarray
    frontier_prob: np.ndarray
    source: int = 0


class MarkovChain:
    """States, transition counts and probabilities, and level tables.

    Build with :meth:`fit` (from sequences), :meth:`from_probabilities` (hand-made chains),
    :meth:`from_dict` (a model file) or :func:`packseq.markov.thesis_pickle.load_chain`.
    """

    def __init__(
        self,
        states: Sequence[str],
        probabilities: Any,
        *,
        counts: Any = None,
        pair_sequences: Any = None,
        item_sequences: Mapping[str, int] | None = None,
        n_sequences: int | None = None,
        min_support: float | None = None,
        self_loops: bool = True,
        explicit_levels: list[list[list[tuple[int, float]]]] | None = None,
    ) -> None:
        self.states: tuple[str, ...] = tuple(states)
        if not self.states or self.states[0] != START:
            raise ModelError(f"a chain's first state must be {START!r}")
        self._index = {s: i for i, s in enumerate(self.states)}
        if len(self._index) != len(self.states):
            raise ModelError("chain states must be unique")
        self._p = CSR.of(probabilities)  # a scipy sparse matrix or a CSR: planning never imports scipy
        self._counts = _aligned(counts, self._p)
        self._pair_sequences = _aligned(pair_sequences, self._p)
        self.item_sequences: dict[str, int] = dict(item_sequences or {})
        """Sequences containing each object seen in training, pruned ones included."""
        self.n_sequences = n_sequences
        self.min_support = min_support
        self.self_loops = self_loops
        self._explicit = explicit_levels
        self._cache: OrderedDict[int, Reach] = OrderedDict()
        self._lock = threading.RLock()
        self._ordered: dict[int, list[tuple[int, int, float]]] = {}
        self.cache_bytes = _CACHE_BYTES
        """Bound on the cached level-table arrays (16 bytes per state per cached source state). With a big
        vocabulary and a big working set, raise it so that repeated queries find their tables cached."""

    # --- construction -------------------------------------------------------------------------------

    @classmethod
    def fit(
        cls,
        sequences: Iterable[Sequence[str]] | Encoded | SupportTable,
        *,
        min_support: float = DEFAULT_MIN_SUPPORT,
        self_loops: bool = True,
        min_direction_ratio: float | None = None,
    ) -> MarkovChain:
        """Mine items and pairs (see :mod:`packseq.markov.mining`), prune at ``min_support``, normalise.

        ``min_direction_ratio`` R keeps ``A → B`` only when it occurs at least R times as often as ``B → A``
        (the filter the thesis's own model was trained with: ``packseq train --preset thesis``).
        """
        if not 0.0 <= min_support <= 1.0:
            raise ModelError(f"min_support must be between 0 and 1, got {min_support}")
        if min_direction_ratio is not None and not (0 < min_direction_ratio < float("inf")):
            raise ModelError(f"min_direction_ratio must be a positive finite number, got {min_direction_ratio}")
        table = sequences if isinstance(sequences, SupportTable) else count_support(sequences)
        kept_items = table.kept_items(min_support)
        keep = table.kept_pairs(min_support, self_loops=self_loops, min_direction_ratio=min_direction_ratio)
        old_codes = np.concatenate(([0], np.flatnonzero(kept_items) + 1))
        new_code = np.full(len(table.items) + 1, -1, dtype=np.int64)
        new_code[old_codes] = np.arange(old_codes.size)
        states = [START, *(table.items[i - 1] for i in old_codes[1:])]
        src = new_code[table.pair_src[keep]]
        dst = new_code[table.pair_dst[keep]]
        n = len(states)
        counts = CSR.from_coo(table.pair_count[keep], src, dst, (n, n), dtype=np.int64)
        pair_sequences = CSR.from_coo(table.pair_sequences[keep], src, dst, (n, n), dtype=np.int64)
        return cls(
            states,
            _normalise(counts),
            counts=counts,
            pair_sequences=pair_sequences,
            item_sequences=dict(zip(table.items, table.item_sequences.tolist(), strict=True)),
            n_sequences=table.n_sequences,
            min_support=min_support,
            self_loops=self_loops,
        )

    @classmethod
    def from_probabilities(
        cls, transitions: Mapping[str, Mapping[str, float]], *, states: Sequence[str] | None = None
    ) -> MarkovChain:
        """A hand-made chain: ``{state: {next_state: probability}}``, used as given (not renormalised).

        States are ``<start>`` then, unless ``states`` is given, every other name in first-seen order.
        """
        if states is None:
            seen: dict[str, None] = {START: None}
            for a, row in transitions.items():
                seen.setdefault(a, None)
                for b in row:
                    seen.setdefault(b, None)
            states = list(seen)
        index = {s: i for i, s in enumerate(states)}
        rows, cols, vals = [], [], []
        for a, row in transitions.items():
            for b, p in row.items():
                for name in (a, b):
                    if name not in index:
                        raise ModelError(f"transition {a!r} -> {b!r}: {name!r} is not one of the states")
                if not 0.0 <= float(p) <= 1.0:
                    raise ModelError(f"transition {a!r} -> {b!r}: probability {p} is not in [0, 1]")
                rows.append(index[a])
                cols.append(index[b])
                vals.append(float(p))
        n = len(states)
        return cls(states, CSR.from_coo(vals, rows, cols, (n, n)))

    # --- basic queries ------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.states)

    def __contains__(self, state: object) -> bool:
        return state in self._index

    def __repr__(self) -> str:
        return f"MarkovChain({len(self.states) - 1} objects, {self._p.nnz} transitions)"

    @property
    def objects(self) -> tuple[str, ...]:
        """The states that are objects (all but ``<start>``)."""
        return self.states[1:]

    @property
    def vocabulary(self) -> tuple[str, ...]:
        """Every object the chain knows of: its states plus objects pruned in training (sorted)."""
        return tuple(sorted(set(self.states[1:]) | set(self.item_sequences)))

    @property
    def has_explicit_levels(self) -> bool:
        """True for imported chains whose level tables are kept exactly as given."""
        return self._explicit is not None

    @property
    def n_transitions(self) -> int:
        return int(self._p.nnz)

    def index(self, state: str) -> int:
        """Position of ``state`` in :attr:`states`."""
        try:
            return self._index[state]
        except KeyError:
            raise UnknownObjectError(state, where="chain's states") from None

    def _check_name(self, state: str) -> int | None:
        i = self._index.get(state)
        if i is None and state not in self.item_sequences:
            raise UnknownObjectError(state, where="chain's states")
        return i

    def probability(self, a: str, b: str) -> float:
        """P(b | a); 0 for pairs without a kept transition, including objects pruned in training."""
        i, j = self._check_name(a), self._check_name(b)
        if i is None or j is None:
            return 0.0
        return float(self._p.get(i, j))

    def count(self, a: str, b: str) -> int | None:
        """Occurrences of the kept pair ``a → b`` in training (``None`` for chains without counts)."""
        if self._counts is None:
            return None
        i, j = self._check_name(a), self._check_name(b)
        return 0 if i is None or j is None else int(self._counts.get(i, j))

    def support(self, item: str) -> float | None:
        """Training support of an object (``None`` when the chain has no training counts)."""
        if not self.n_sequences:
            return None
        return self.item_sequences.get(item, 0) / self.n_sequences

    def successors(self, state: str) -> dict[str, float]:
        """The kept transitions out of ``state``, most probable first (ties by state index)."""
        i = self._check_name(state)
        if i is None:
            return {}
        idx, vals = self._row(i)
        order = np.lexsort((idx, -vals))
        return {self.states[j]: float(v) for j, v in zip(idx[order].tolist(), vals[order].tolist(), strict=True)}

    def _row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = self._p.indptr[i], self._p.indptr[i + 1]
        return self._p.indices[a:b], self._p.data[a:b]

    def transitions(self) -> Iterable[tuple[str, str, float, int | None, int | None]]:
        """``(from, to, probability, count, sequences)`` for every kept transition, by source then probability."""
        p = self._p
        rows = p.rows()
        order = np.lexsort((p.indices, -p.data, rows))
        none = [None] * p.nnz
        counts = self._counts.data[order].tolist() if self._counts is not None else none
        seqs = self._pair_sequences.data[order].tolist() if self._pair_sequences is not None else none
        states = self.states
        for i, j, prob, c, s in zip(
            rows[order].tolist(), p.indices[order].tolist(), p.data[order].tolist(), counts, seqs, strict=True
        ):
            yield states[i], states[j], prob, c, s

    def report(self) -> Any:
        """Guideline check of this chain (:class:`packseq.markov.mining.SweepRow`): reachability and cycles."""
        from packseq.markov.mining import transition_report

        return transition_report(
            self.min_support if self.min_support is not None else float("nan"),
            len(self.vocabulary),
            len(self.states) - 1,
            self._p.rows().astype(np.int64),
            self._p.indices.astype(np.int64),
            len(self.states),
        )

    @property
    def probability_matrix(self) -> Any:
        """Sparse ``P[i, j] = P(states[j] | states[i])`` as a ``scipy.sparse.csr_matrix`` (a copy; imports scipy)."""
        return self._p.to_scipy()

    # --- level tables -------------------------------------------------------------------------------

    def levels(self, state: str) -> list[list[tuple[str, float]]]:
        """The full level table of ``state``: ``levels[k-1]`` lists ``(state, probability)`` at level ``k``."""
        i = self._check_name(state)
        if i is None:
            return []
        if self._explicit is not None:
            return [[(self.states[j], p) for j, p in level] for level in self._explicit[i]]
        reach = self.reach(i, complete=True)
        out: list[list[tuple[str, float]]] = [[] for _ in range(reach.depth)]
        hit = np.flatnonzero(reach.level)
        order = np.lexsort((hit, -reach.prob[hit], reach.rank[hit], reach.level[hit]))
        for j in hit[order].tolist():
            out[int(reach.level[j]) - 1].append((self.states[j], float(reach.prob[j])))
        return [lv for lv in out if lv]

    def reach(
        self, source: int, *, complete: bool = False, targets: np.ndarray | None = None, lazy: bool = False
    ) -> Reach:
        """Level-table arrays of state index ``source``, computed far enough to be final for ``targets``.

        With ``complete`` the whole table is built; with ``lazy`` nothing more than what is cached (grow it
        with :meth:`expand`); otherwise the search stops as soon as every target has a level (or nothing more
        is reachable). Results are cached (least recently used dropped first) and resumed on the next call.
        """
        with self._lock:
            reach = self._cache.get(source)
            if reach is None:
                reach = self._explicit_reach(source) if self._explicit is not None else self._new_reach(source)
                self._cache[source] = reach
                if len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
            else:
                self._cache.move_to_end(source)
            while not lazy and not reach.exhausted:
                if not complete and targets is not None and bool(np.all(reach.level[targets] > 0)):
                    break
                self._expand(reach)
            return reach

    def expand(self, reach: Reach) -> bool:
        """Add at least one level to a partial table; False when nothing more is reachable."""
        with self._lock:
            if not reach.exhausted:
                self._expand(reach)
            return not reach.exhausted

    @property
    def _cache_size(self) -> int:
        """Source states whose tables fit in :attr:`cache_bytes` (16 bytes per state each; at least 64)."""
        return max(64, self.cache_bytes // (16 * len(self.states)))

    def _new_reach(self, source: int) -> Reach:
        n = len(self.states)
        return Reach(
            level=np.zeros(n, dtype=np.int32),
            prob=np.zeros(n, dtype=np.float64),
            rank=np.zeros(n, dtype=np.int32),
            depth=0,
            exhausted=False,
            frontier=np.array([source], dtype=np.int64),
            frontier_prob=np.ones(1),
            source=source,
        )

    def _expand(self, reach: Reach) -> None:
        """Add one breadth-first layer, keeping the best path probability per new state."""
        indptr, indices, data = self._p.indptr, self._p.indices, self._p.data
        f = reach.frontier
        single = f.size == 1
        if single:  # one source row: a slice, and its targets are distinct
            a, b = indptr[f[0]], indptr[f[0] + 1]
            tgt = indices[a:b]
            prob = data[a:b] * reach.frontier_prob[0]
        else:
            starts = indptr[f]
            lens = indptr[f + 1] - starts
            total = int(lens.sum())
            offs = np.repeat(starts - (np.cumsum(lens) - lens), lens) + np.arange(total)
            tgt = indices[offs]
            prob = np.repeat(reach.frontier_prob, lens) * data[offs]
        new = reach.level[tgt] == 0
        tgt, prob = tgt[new], prob[new]
        if tgt.size == 0:
            reach.exhausted = True
            return
        best = reach.prob  # new states have 0 there: the running maximum lands in place
        if single:
            best[tgt] = prob
        else:
            np.maximum.at(best, tgt, prob)
        reach.depth += 1
        reach.level[tgt] = reach.depth  # duplicates write the same value
        if tgt.size > 64:
            tgt = np.flatnonzero(reach.level == reach.depth)
        else:
            tgt = np.array(sorted(set(tgt.tolist())), dtype=np.int64)
        reach.frontier, reach.frontier_prob = tgt, best[tgt]

    def _explicit_reach(self, source: int) -> Reach:
        """Arrays from an explicit table: a state listed twice keeps its first (lowest-level) entry."""
        n = len(self.states)
        level = np.zeros(n, dtype=np.int32)
        prob = np.zeros(n)
        rank = np.zeros(n, dtype=np.int32)
        table = self._explicit[source] if self._explicit is not None else []
        for k, entries in enumerate(table, start=1):
            for r, (j, p) in enumerate(entries):
                if level[j] == 0:
                    level[j], prob[j], rank[j] = k, p, r
        empty = np.zeros(0, dtype=np.int64)
        return Reach(level, prob, rank, len(table), True, empty, np.zeros(0), source)

    def ordered(self, source: int) -> list[tuple[int, int, float]]:
        """``(state index, level, probability)`` of the complete table of ``source`` in level-table order.

        Cached as plain lists (for chains up to :data:`SMALL_CHAIN` states, where scanning a whole table in
        Python is cheaper than a numpy call): the decoder's fast path.
        """
        cached = self._ordered.get(source)
        if cached is None:
            reach = self.reach(source, complete=True)
            with self._lock:
                hit = np.flatnonzero(reach.level)
                order = hit[np.lexsort((hit, -reach.prob[hit], reach.rank[hit], reach.level[hit]))]
                cached = list(zip(order.tolist(), reach.level[order].tolist(), reach.prob[order].tolist(), strict=True))
                self._ordered[source] = cached
        return cached

    def reachable_from_start(self) -> frozenset[str]:
        """Objects some path from ``<start>`` reaches."""
        reach = self.reach(0, complete=True)
        return frozenset(self.states[j] for j in np.flatnonzero(reach.level).tolist())

    # --- serialisation (the format lives in packseq.markov.serialise) ------------------------------------

    @property
    def explicit_levels(self) -> list[list[list[tuple[int, float]]]] | None:
        """The level tables given as data (the thesis's model), or None when they are computed."""
        return self._explicit

    @property
    def state_index(self) -> Mapping[str, int]:
        """Index of each state in :attr:`states` (read-only use; decoders look names up here)."""
        return self._index

    @property
    def lock(self) -> threading.RLock:
        """Guards the shared level-table cache; hold it while reading a :class:`Reach` that may grow."""
        return self._lock

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (see docs/model-format.md)."""
        from packseq.markov.serialise import chain_to_dict

        return chain_to_dict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, where: str = "chain") -> MarkovChain:
        """Inverse of :meth:`to_dict`; raises :class:`ModelError` naming the field that is wrong."""
        from packseq.markov.serialise import chain_from_dict

        return chain_from_dict(data, where=where, cls=cls)


def _aligned(matrix: Any, pattern: CSR) -> CSR | None:
    """``matrix`` with exactly ``pattern``'s sparsity (so their ``data`` arrays line up), or ``None``."""
    if matrix is None:
        return None
    m = CSR.of(matrix).copy()
    if m.same_pattern(pattern):
        return m
    # pick values at the pattern's positions (entries outside it are dropped: they have no probability)
    return m.at(pattern)


def _normalise(counts: CSR) -> CSR:
    """Row-normalise a count matrix (rows without transitions stay empty; zeros are not stored)."""
    data = counts.data.astype(np.float64)
    sums = CSR(data, counts.indices, counts.indptr, counts.shape).row_sums()
    scale = np.divide(1.0, sums, out=np.zeros_like(sums), where=sums > 0)
    values = data * scale[counts.rows()]
    keep = values != 0
    return CSR.from_coo(values[keep], counts.rows()[keep], counts.indices[keep], counts.shape)
