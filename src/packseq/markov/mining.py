"""Apriori-style support of items and of ordered consecutive pairs over plain sequences (thesis §3.2, §4.3.1).

Definitions (these are what every number in a model file and in ``packseq train --sweep`` means):

* ``n`` is the number of non-empty sequences (empty ones carry no order and are ignored).
* The **support of an item** is the fraction of sequences that contain it at least once.
* The **support of a pair** ``A → B`` is the fraction of sequences in which ``B`` comes *immediately after*
  ``A`` at least once. ``<start> → A`` is the pair "the sequence begins with ``A``".
* The **count of a pair** is the number of times ``A`` is immediately followed by ``B`` over all sequences
  (a sequence with ``A B A B`` counts ``A → B`` twice). Transition probabilities are counts normalised over
  the kept outgoing pairs of ``A``.
* Pruning keeps an item when ``support >= min_support``; then keeps a pair when its own support is
  ``>= min_support`` and both ends are kept items (or ``<start>``). Pairs are counted in the original
  sequences: dropping a rare item does not join its neighbours into a new pair. Self-loops ``A → A``
  (two oranges back to back) are real pairs and kept unless ``self_loops=False``.

Everything is vectorised with numpy over integer codes, so a million sequences mine in seconds.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from packseq.catalogue import START
from packseq.errors import InputError

__all__ = [
    "Encoded",
    "SupportTable",
    "SweepRow",
    "count_support",
    "encode",
    "graph_report",
    "parse_range",
    "sweep",
    "transition_report",
]


_EPS = 1e-12

DEFAULT_MIN_SUPPORT = 0.032
"""The thesis's support threshold for items and pairs (§4.3.1): 3.2% of the sequences."""


@dataclass(frozen=True, eq=False)
class Encoded:
    """Sequences as integer codes: item ``i`` is ``items[i]``; sequence ``j`` is ``codes[offsets[j]:offsets[j+1]]``."""

    items: tuple[str, ...]
    codes: np.ndarray
    offsets: np.ndarray

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def sequences(self) -> list[tuple[str, ...]]:
        """Decode back to tuples of names."""
        names = np.array(self.items, dtype=object)
        flat = names[self.codes].tolist()
        return [tuple(flat[a:b]) for a, b in itertools.pairwise(self.offsets.tolist())]


def encode(sequences: Iterable[Sequence[str]] | Encoded) -> Encoded:
    """Integer-code sequences; items are numbered in sorted name order so codes never depend on input order."""
    if isinstance(sequences, Encoded):
        return sequences
    seqs = sequences if isinstance(sequences, list) else list(sequences)
    for i, s in enumerate(seqs):
        if isinstance(s, str):
            raise InputError(f"sequence {i} is a string ({s[:40]!r}); expected a list of object names")
    lengths = np.fromiter((len(s) for s in seqs), dtype=np.int64, count=len(seqs))
    offsets = np.zeros(len(seqs) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    lookup: dict[str, int] = {}
    setdefault = lookup.setdefault
    flat = itertools.chain.from_iterable(seqs)
    raw = np.fromiter((setdefault(x, len(lookup)) for x in flat), dtype=np.int64, count=int(offsets[-1]))
    for name in lookup:
        if not isinstance(name, str):
            raise InputError(f"object names must be strings, got {name!r} ({type(name).__name__})")
    items = sorted(lookup)
    remap = np.empty(len(items), dtype=np.int64)
    for new, name in enumerate(items):
        remap[lookup[name]] = new
    return Encoded(tuple(items), remap[raw].astype(np.int32), offsets)


@dataclass(frozen=True, eq=False)
class SupportTable:
    """Item and pair counts over a set of sequences, before any threshold.

    Pairs live in *state space*: code 0 is ``<start>``, code ``i + 1`` is ``items[i]``.
    """

    items: tuple[str, ...]
    n_sequences: int
    n_empty: int
    item_sequences: np.ndarray
    """Number of sequences containing each item."""
    pair_src: np.ndarray
    pair_dst: np.ndarray
    pair_count: np.ndarray
    """Occurrences of each consecutive pair over all sequences."""
    pair_sequences: np.ndarray
    """Number of sequences containing each consecutive pair."""

    @property
    def item_support(self) -> np.ndarray:
        support: np.ndarray = self.item_sequences / max(self.n_sequences, 1)
        return support

    @property
    def pair_support(self) -> np.ndarray:
        support: np.ndarray = self.pair_sequences / max(self.n_sequences, 1)
        return support

    def kept_items(self, min_support: float) -> np.ndarray:
        """Boolean mask over ``items``."""
        return self.item_support >= min_support - _EPS

    def kept_pairs(
        self, min_support: float, *, self_loops: bool = True, min_direction_ratio: float | None = None
    ) -> np.ndarray:
        """Boolean mask over the pairs: frequent pairs whose both ends are kept items or ``<start>``.

        With ``min_direction_ratio`` R, a pair ``A → B`` (``A ≠ B``) is kept only when it occurs at least R
        times as often as ``B → A`` (the author's rule, see docs/planning.md); self-loops are not affected.
        """
        state_kept = np.concatenate(([True], self.kept_items(min_support)))
        kept_pair: np.ndarray = state_kept[self.pair_src] & state_kept[self.pair_dst]
        keep: np.ndarray = (self.pair_support >= min_support - _EPS) & kept_pair
        if not self_loops:
            keep &= self.pair_src != self.pair_dst
        if min_direction_ratio is not None:
            keep &= self.pair_count >= min_direction_ratio * self.reverse_counts() - _EPS
        return keep

    def reverse_counts(self) -> np.ndarray:
        """For each pair ``A → B``, the occurrences of ``B → A`` (0 when it never occurs; 0 for self-loops)."""
        width = len(self.items) + 1
        keys = self.pair_src.astype(np.int64) * width + self.pair_dst
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        reverse = self.pair_dst.astype(np.int64) * width + self.pair_src
        at = np.clip(np.searchsorted(sorted_keys, reverse), 0, max(len(keys) - 1, 0))
        found = (sorted_keys[at] == reverse) & (self.pair_src != self.pair_dst) if len(keys) else at.astype(bool)
        return np.where(found, self.pair_count[order][at] if len(keys) else 0, 0)

    def support_of(self, item: str) -> float:
        """Support of one item (0 when absent)."""
        i = np.searchsorted(self.items, item)
        if i < len(self.items) and self.items[i] == item:
            return float(self.item_support[i])
        return 0.0

    def pair_support_of(self, a: str, b: str) -> float:
        """Support of the ordered consecutive pair ``a → b`` (``a`` may be ``<start>``)."""
        codes = {name: i + 1 for i, name in enumerate(self.items)}
        codes[START] = 0
        if a not in codes or b not in codes:
            return 0.0
        hit = np.flatnonzero((self.pair_src == codes[a]) & (self.pair_dst == codes[b]))
        return float(self.pair_support[hit[0]]) if hit.size else 0.0


def count_support(sequences: Iterable[Sequence[str]] | Encoded) -> SupportTable:
    """Count items and consecutive pairs with a few sorts over integer keys (memory: ~20 bytes per token)."""
    enc = encode(sequences)
    offsets = enc.offsets
    lengths = np.diff(offsets)
    nonempty = lengths > 0
    n = int(nonempty.sum())
    n_items = len(enc.items)
    n_states = n_items + 1
    seq_of = np.repeat((np.cumsum(nonempty) - 1).astype(np.int32), lengths)  # only non-empty ones count
    codes = enc.codes

    # items: distinct (item, sequence) keys
    key = codes.astype(np.int64)
    key *= max(n, 1)
    key += seq_of
    key.sort()
    distinct = _first_flags(key)
    item_sequences = np.bincount(key[distinct] // max(n, 1), minlength=n_items).astype(np.int64)
    del key, distinct

    # pairs in state space (<start> = 0): the first item of each sequence, then consecutive items
    same = seq_of[1:] == seq_of[:-1]
    starts = offsets[:-1][nonempty]
    pair = np.empty(n + int(same.sum()), dtype=np.int64)
    pair[:n] = codes[starts].astype(np.int64) + 1
    tail = codes[:-1][same].astype(np.int64) + 1
    tail *= n_states
    tail += codes[1:][same]
    tail += 1
    pair[n:] = tail
    del tail
    sid = np.empty(pair.size, dtype=np.int64)
    sid[:n] = np.arange(n)
    sid[n:] = seq_of[1:][same]
    del same, seq_of
    keys, counts, seq_counts = _pair_counts(pair, sid, n)
    return SupportTable(
        items=enc.items,
        n_sequences=n,
        n_empty=len(lengths) - n,
        item_sequences=item_sequences,
        pair_src=(keys // n_states).astype(np.int32),
        pair_dst=(keys % n_states).astype(np.int32),
        pair_count=counts,
        pair_sequences=seq_counts,
    )


def _first_flags(sorted_values: np.ndarray) -> np.ndarray:
    flags = np.empty(sorted_values.size, dtype=bool)
    if sorted_values.size:
        flags[0] = True
        np.not_equal(sorted_values[1:], sorted_values[:-1], out=flags[1:])
    return flags


def _pair_counts(pair: np.ndarray, sid: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct pair keys, their occurrences, and the number of distinct sequences each occurs in."""
    if pair.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    n = max(n, 1)
    if int(pair.max()) < (1 << 62) // n:
        combined = pair * n
        combined += sid
        del pair, sid
        combined.sort()
        pk = combined // n
        in_seq = _first_flags(combined)
        del combined
    else:  # keys too large to combine: sort by (pair, sequence) instead
        order = np.lexsort((sid, pair))
        pk, s = pair[order], sid[order]
        in_seq = _first_flags(pk) | np.concatenate(([True], s[1:] != s[:-1]))
    run = _first_flags(pk)
    starts = np.flatnonzero(run)
    keys = pk[starts]
    counts = np.diff(np.append(starts, pk.size)).astype(np.int64)
    seq_counts = np.add.reduceat(in_seq.astype(np.int64), starts)
    return keys, counts, seq_counts


@dataclass(frozen=True)
class SweepRow:
    """What a threshold does to the chain (thesis Figure 4.13 and its two guidelines).

    ``objects`` is every object seen in the data; an object pruned as an item has no transitions at all.
    ``no_outgoing`` / ``no_incoming`` count objects without a kept transition to / from *another* state
    (a self-loop alone connects nothing; ``<start>`` counts as a source of incoming transitions).
    ``unreachable`` counts objects no path from ``<start>`` reaches (guideline 1: must be 0).
    Cycles ignore self-loops and are counted through strongly connected components of the kept graph:
    ``cyclic_components`` is the number of components with two or more states, ``cyclic_states`` the states
    in them, and ``cyclic_transitions`` the kept transitions inside them (exactly the transitions that lie on
    some cycle). Guideline 2 asks for these to be small.
    """

    min_support: float
    objects: int
    items_kept: int
    transitions: int
    self_loops: int
    no_outgoing: int
    no_incoming: int
    unreachable: int
    cyclic_components: int
    cyclic_states: int
    cyclic_transitions: int

    def as_dict(self) -> dict[str, float | int]:
        return dict(self.__dict__)


def graph_report(table: SupportTable, min_support: float, *, self_loops: bool = True) -> SweepRow:
    """The :class:`SweepRow` for one threshold."""
    keep = table.kept_pairs(min_support, self_loops=self_loops)
    src, dst = table.pair_src[keep].astype(np.int64), table.pair_dst[keep].astype(np.int64)
    items_kept = int(table.kept_items(min_support).sum())
    return transition_report(min_support, len(table.items), items_kept, src, dst, len(table.items) + 1)


def transition_report(
    min_support: float, objects: int, items_kept: int, src: np.ndarray, dst: np.ndarray, n_states: int
) -> SweepRow:
    """The :class:`SweepRow` of a transition graph over states ``0..n_states-1`` (0 = ``<start>``); objects
    beyond the graph's states (pruned ones) count as having no transitions."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    missing = objects - (n_states - 1)
    loops = src == dst
    s, d = src[~loops], dst[~loops]
    has_out = np.zeros(n_states, dtype=bool)
    has_in = np.zeros(n_states, dtype=bool)
    has_out[s] = True
    has_in[d] = True
    graph = csr_matrix((np.ones(s.size), (s, d)), shape=(n_states, n_states))
    reached = np.zeros(n_states, dtype=bool)
    reached[breadth_first_order(graph, 0, directed=True, return_predecessors=False)] = True
    _, labels = connected_components(graph, directed=True, connection="strong")
    sizes = np.bincount(labels, minlength=labels.max() + 1 if labels.size else 0)
    cyclic = sizes >= 2
    return SweepRow(
        min_support=float(min_support),
        objects=objects,
        items_kept=items_kept,
        transitions=int(src.size),
        self_loops=int(loops.sum()),
        no_outgoing=int((~has_out[1:]).sum()) + missing,
        no_incoming=int((~has_in[1:]).sum()) + missing,
        unreachable=int((~reached[1:]).sum()) + missing,
        cyclic_components=int(cyclic.sum()),
        cyclic_states=int(sizes[cyclic].sum()),
        cyclic_transitions=int((labels[s] == labels[d]).sum() if s.size else 0),
    )


def sweep(
    sequences: Iterable[Sequence[str]] | Encoded | SupportTable,
    thresholds: Iterable[float],
    *,
    self_loops: bool = True,
) -> list[SweepRow]:
    """One :class:`SweepRow` per threshold; the data is counted once."""
    table = sequences if isinstance(sequences, SupportTable) else count_support(sequences)
    return [graph_report(table, t, self_loops=self_loops) for t in thresholds]


def parse_range(spec: str) -> list[float]:
    """``"0.005:0.1:0.005"`` → ``[0.005, 0.01, ..., 0.1]`` (stop included when it falls on the grid)."""
    parts = spec.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"sweep {spec!r}: expected START:STOP:STEP with numbers, e.g. 0.005:0.1:0.005") from None
    if len(values) != 3:
        raise InputError(f"sweep {spec!r}: expected START:STOP:STEP, e.g. 0.005:0.1:0.005")
    start, stop, step = values
    if not all(np.isfinite(values)):
        raise InputError(f"sweep {spec!r}: START, STOP and STEP must be finite numbers")
    if step <= 0 or start < 0 or stop < start or stop > 1:
        raise InputError(f"sweep {spec!r}: expected 0 <= START <= STOP <= 1 and STEP > 0")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise InputError(f"sweep {spec!r}: {count} thresholds; use a larger STEP (at most 10000)")
    return [round(start + i * step, 12) for i in range(count)]
