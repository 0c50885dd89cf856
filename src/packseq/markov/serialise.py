"""The chain's JSON form inside a model file (docs/model-format.md): writing it, and reading it back validated."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from packseq.catalogue import START
from packseq.errors import ModelError
from packseq.markov._sparse import CSR
from packseq.markov.chain import MarkovChain

__all__ = ["chain_from_dict", "chain_to_dict"]

_MAX_COUNT = 2**63 - 1


def chain_to_dict(chain: MarkovChain) -> dict[str, Any]:
    """JSON-ready form of ``chain`` (see docs/model-format.md)."""
    return {
        "states": list(chain.states),
        "min_support": chain.min_support,
        "self_loops": chain.self_loops,
        "n_sequences": chain.n_sequences,
        "items": dict(sorted(chain.item_sequences.items())),
        "transitions": [[a, b, c, s, p] for a, b, p, c, s in chain.transitions()],
        "levels": (
            None
            if chain.explicit_levels is None
            else {
                chain.states[i]: [[[chain.states[j], p] for j, p in level] for level in table]
                for i, table in enumerate(chain.explicit_levels)
            }
        ),
    }


def _fail(where: str, message: str) -> ModelError:
    return ModelError(f"{where}: {message}")


def _number(value: Any, where: str, *, lo: float = 0.0, hi: float = 1.0) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise _fail(where, f"expected a number in [{lo}, {hi}], got {_short(value)}")
    return float(value)


def _count(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _MAX_COUNT:
        raise _fail(where, f"expected a non-negative integer (at most 2**63 - 1), got {_short(value)}")
    return value


def _short(value: Any) -> str:
    """``repr`` capped, so a hostile file cannot make an error message huge."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def chain_from_dict(data: Any, *, where: str = "chain", cls: type[MarkovChain] = MarkovChain) -> MarkovChain:
    """Validate and build a chain from its JSON form; errors name the field (``chain.transitions[12][4]: ...``)."""
    if not isinstance(data, Mapping):
        raise _fail(where, f"expected an object, got {type(data).__name__}")
    for key in ("states", "transitions"):
        if key not in data:
            raise _fail(f"{where}.{key}", "missing")
    states = data["states"]
    if not isinstance(states, list) or not states or not all(isinstance(s, str) for s in states):
        raise _fail(f"{where}.states", "expected a non-empty list of state names")
    if states[0] != START:
        raise _fail(f"{where}.states[0]", f"expected {START!r}, got {states[0]!r}")
    index: dict[str, int] = {}
    for i, s in enumerate(states):
        if s in index:
            raise _fail(f"{where}.states[{i}]", f"duplicate state {s!r}")
        index[s] = i
    min_support = data.get("min_support")
    if min_support is not None:
        min_support = _number(min_support, f"{where}.min_support")
    self_loops = data.get("self_loops", True)
    if not isinstance(self_loops, bool):
        raise _fail(f"{where}.self_loops", f"expected true or false, got {self_loops!r}")
    n_seq = data.get("n_sequences")
    if n_seq is not None:
        n_seq = _count(n_seq, f"{where}.n_sequences")
    items = data.get("items") or {}
    if not isinstance(items, Mapping):
        raise _fail(f"{where}.items", "expected an object mapping object names to sequence counts")
    item_sequences = {}
    for name, c in items.items():
        item_sequences[name] = _count(c, f"{where}.items[{name!r}]")
        if n_seq is not None and c > n_seq:
            raise _fail(f"{where}.items[{name!r}]", f"{c} sequences is more than n_sequences = {n_seq}")
    transitions = data["transitions"]
    if not isinstance(transitions, list):
        raise _fail(f"{where}.transitions", "expected a list of [from, to, count, sequences, probability]")
    n = len(states)
    rows, cols, probs, counts, seqs = [], [], [], [], []
    seen: set[tuple[int, int]] = set()
    for t, row in enumerate(transitions):
        at = f"{where}.transitions[{t}]"
        if not isinstance(row, list) or len(row) != 5:
            raise _fail(at, f"expected [from, to, count, sequences, probability], got {row!r}")
        a, b, c, s, p = row
        for k, name in ((0, a), (1, b)):
            if not isinstance(name, str) or name not in index:
                raise _fail(f"{at}[{k}]", f"{name!r} is not one of {where}.states")
        if index[b] == 0:
            raise _fail(f"{at}[1]", f"no transition may lead into {START!r}")
        if (index[a], index[b]) in seen:
            raise _fail(at, f"duplicate transition {a!r} -> {b!r}")
        seen.add((index[a], index[b]))
        rows.append(index[a])
        cols.append(index[b])
        probs.append(_number(p, f"{at}[4]"))
        counts.append(None if c is None else _count(c, f"{at}[2]"))
        seqs.append(None if s is None else _count(s, f"{at}[3]"))
    if len({c is None for c in counts}) > 1:
        raise _fail(f"{where}.transitions", "counts must be given for every transition or for none")
    prob_m = CSR.from_coo(probs, rows, cols, (n, n))  # numpy only: loading a model for planning needs no scipy
    count_m = seq_m = None
    sums = prob_m.row_sums()
    if counts and counts[0] is not None:
        count_m = CSR.from_coo(counts, rows, cols, (n, n), dtype=np.int64)
        totals = count_m.row_sums()
        for t, (i, c, p) in enumerate(zip(rows, counts, probs, strict=True)):
            expected = c / totals[i] if totals[i] else 0.0
            if abs(expected - p) > 1e-9:
                raise _fail(
                    f"{where}.transitions[{t}][4]",
                    f"probability {p} does not match count {c} / {totals[i]} outgoing = {expected:.12g} "
                    "(set every count to null to use hand-edited probabilities)",
                )
        if all(s is not None for s in seqs):
            seq_m = CSR.from_coo(seqs, rows, cols, (n, n), dtype=np.int64)
    for i in np.flatnonzero(sums > 1 + 1e-6).tolist():
        raise _fail(f"{where}.transitions", f"probabilities out of {states[i]!r} sum to {sums[i]:.9g}, more than 1")
    explicit: list[list[list[tuple[int, float]]]] | None = None
    levels = data.get("levels")
    if levels is not None:
        if not isinstance(levels, Mapping):
            raise _fail(f"{where}.levels", "expected null or an object mapping each state to its levels")
        explicit = [[] for _ in range(n)]
        for name, table in levels.items():
            at = f"{where}.levels[{name!r}]"
            if name not in index:
                raise _fail(at, f"{name!r} is not one of {where}.states")
            if not isinstance(table, list):
                raise _fail(at, "expected a list of levels")
            parsed = []
            for k, level in enumerate(table):
                if not isinstance(level, list):
                    raise _fail(f"{at}[{k}]", "expected a list of [state, probability]")
                entries = []
                for e, entry in enumerate(level):
                    if (
                        not isinstance(entry, list)
                        or len(entry) != 2
                        or not isinstance(entry[0], str)
                        or entry[0] not in index
                    ):
                        raise _fail(
                            f"{at}[{k}][{e}]", f"expected [state, probability] with a known state, got {entry!r}"
                        )
                    entries.append((index[entry[0]], _number(entry[1], f"{at}[{k}][{e}][1]")))
                parsed.append(entries)
            explicit[index[name]] = parsed
    return cls(
        states,
        prob_m,
        counts=count_m,
        pair_sequences=seq_m,
        item_sequences=item_sequences,
        n_sequences=n_seq,
        min_support=min_support,
        self_loops=self_loops,
        explicit_levels=explicit,
    )
