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

_EPS = 1e-12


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


def _distinct_counts(key: np.ndarray, group: np.ndarray, n_groups: int) -> tuple[np.ndarray, np.ndarray]:
    """For each distinct ``key``: how many distinct ``group`` values it occurs with. ``group`` < ``n_groups``."""
    if key.size == 0:
        return key, key
    kmax = int(key.max()) + 1
    if kmax < (1 << 62) // max(n_groups, 1):
        combined = np.unique(key * n_groups + group)
        return np.unique(combined // n_groups, return_counts=True)
    order = np.lexsort((group, key))
    k, g = key[order], group[order]
    new = np.ones(k.size, dtype=bool)
    new[1:] = (k[1:] != k[:-1]) | (g[1:] != g[:-1])
    return np.unique(k[new], return_counts=True)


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
        return self.item_sequences / max(self.n_sequences, 1)

    @property
    def pair_support(self) -> np.ndarray:
        return self.pair_sequences / max(self.n_sequences, 1)

    def kept_items(self, min_support: float) -> np.ndarray:
        """Boolean mask over ``items``."""
        return self.item_support >= min_support - _EPS

    def kept_pairs(self, min_support: float, *, self_loops: bool = True) -> np.ndarray:
        """Boolean mask over the pairs: frequent pairs whose both ends are kept items or ``<start>``."""
        state_kept = np.concatenate(([True], self.kept_items(min_support)))
        keep = (self.pair_support >= min_support - _EPS) & state_kept[self.pair_src] & state_kept[self.pair_dst]
        if not self_loops:
            keep &= self.pair_src != self.pair_dst
        return keep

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
    """Count items and consecutive pairs in one vectorised pass."""
    enc = encode(sequences)
    offsets = enc.offsets
    lengths = np.diff(offsets)
    nonempty = lengths > 0
    n = int(nonempty.sum())
    n_items = len(enc.items)
    n_states = n_items + 1
    # renumber sequences so that only non-empty ones count
    seq_ids = np.cumsum(nonempty) - 1
    seq_of = np.repeat(seq_ids, lengths)
    state = enc.codes.astype(np.int64) + 1

    item_codes, item_counts = _distinct_counts(state - 1, seq_of, max(n, 1))
    item_sequences = np.zeros(n_items, dtype=np.int64)
    item_sequences[item_codes] = item_counts

    same = seq_of[1:] == seq_of[:-1]
    firsts = state[offsets[:-1][nonempty]]
    src = np.concatenate((np.zeros(n, dtype=np.int64), state[:-1][same]))
    dst = np.concatenate((firsts, state[1:][same]))
    sid = np.concatenate((np.arange(n, dtype=np.int64), seq_of[1:][same]))
    pair_key = src * n_states + dst
    keys, counts = np.unique(pair_key, return_counts=True)
    seq_keys, seq_counts = _distinct_counts(pair_key, sid, max(n, 1))
    assert np.array_equal(keys, seq_keys)
    return SupportTable(
        items=enc.items,
        n_sequences=n,
        n_empty=len(lengths) - n,
        item_sequences=item_sequences,
        pair_src=(keys // n_states).astype(np.int32),
        pair_dst=(keys % n_states).astype(np.int32),
        pair_count=counts.astype(np.int64),
        pair_sequences=seq_counts.astype(np.int64),
    )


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
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    n_items = len(table.items)
    n_states = n_items + 1
    keep = table.kept_pairs(min_support, self_loops=self_loops)
    src, dst = table.pair_src[keep].astype(np.int64), table.pair_dst[keep].astype(np.int64)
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
        objects=n_items,
        items_kept=int(table.kept_items(min_support).sum()),
        transitions=int(keep.sum()),
        self_loops=int(loops.sum()),
        no_outgoing=int((~has_out[1:]).sum()),
        no_incoming=int((~has_in[1:]).sum()),
        unreachable=int((~reached[1:]).sum()),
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
    if step <= 0 or start < 0 or stop < start or stop > 1:
        raise InputError(f"sweep {spec!r}: expected 0 <= START <= STOP <= 1 and STEP > 0")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise InputError(f"sweep {spec!r}: {count} thresholds; use a larger STEP (at most 10000)")
    return [round(start + i * step, 12) for i in range(count)]
