"""Regularised conditional logit over "which object goes in next", shared by the ranking and attribute families.

A packing order of ``n`` objects is ``n`` successive choices: at each step the person picks one of the
distinct objects still on the table. A contextual Plackett–Luce model gives each candidate ``o`` a score
``s(o | state)`` that is linear in its parameters and takes ``P(o) = exp(s(o)) / sum_r exp(s(r))`` over the
distinct remaining objects. The fit maximises the log-likelihood of the observed choices minus an L2 penalty
``lam / 2 * ||theta||^2`` per parameter block (a Gaussian prior of standard deviation ``1 / sqrt(lam)``), so
every parameter is shrunk towards "no effect" and rare objects or transitions cannot overfit. The problem is
convex; L-BFGS with the exact gradient solves it in a few hundred milliseconds at BoxED's size.

Families describe their score with :class:`Design`: *blocks* are parameter vectors looked up by an index per
candidate row (optionally times a weight), and *dense* columns are shared coefficients.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from bisect import bisect_left
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from packseq.errors import ModelError
from packseq.models.base import OrderModel, check_temperature, draw


@dataclass(frozen=True)
class Steps:
    """Every real choice of every training order, one row per (choice, distinct candidate).

    Rows of one choice are contiguous; ``starts[g]`` is the first row of choice ``g``. The object placed
    just before is ``last`` (``n_objects`` stands for the empty box).
    """

    group: np.ndarray
    obj: np.ndarray
    last: np.ndarray
    count: np.ndarray
    chosen: np.ndarray
    progress: np.ndarray
    starts: np.ndarray
    n_objects: int
    back: np.ndarray
    """``back[row, k]``: the object placed ``k + 1`` steps before (``n_objects`` = before the start)."""

    @property
    def n_choices(self) -> int:
        """Number of choices with at least two distinct candidates."""
        return len(self.starts)


MAX_ROWS = 3_000_000
"""Largest number of (choice, candidate) rows a family fits on (BoxED has about 30,000)."""

BATCH_CELLS = 4_000_000
"""Orders are turned into rows in batches of about this many (token, object) cells."""


def build_steps(sequences: Sequence[Sequence[str]], index: Mapping[str, int], *, depth: int = 1) -> Steps:
    """Turn orders into choice rows; steps with a single distinct candidate carry no information and are dropped.

    ``depth`` is how many previous objects each row remembers in ``back``. Vectorised over many orders at
    once (the copies left of every object at every step are the order's totals minus a running count), in
    batches so that memory stays bounded for a large vocabulary. Raises :class:`ModelError` when the orders
    would give more than :data:`MAX_ROWS` rows: these families are meant for BoxED-sized data.
    """
    n_obj = len(index)
    seqs = [[index[o] for o in seq] for seq in sequences if len(seq)]
    bound = sum(len(q) * (len(q) + 1) // 2 for q in seqs)
    if bound > MAX_ROWS:
        raise ModelError(
            f"{len(seqs)} orders with up to {bound} (choice, candidate) rows are more than these families fit "
            f"(at most {MAX_ROWS}); train them on fewer orders, or train only the chain (--families none)"
        )
    parts: list[Steps] = []
    batch: list[list[int]] = []
    tokens = 0
    per_batch = max(1, BATCH_CELLS // max(n_obj, 1))
    for q in seqs:
        batch.append(q)
        tokens += len(q)
        if tokens >= per_batch:
            parts.append(_steps_of(batch, n_obj, depth))
            batch, tokens = [], 0
    if batch or not parts:
        parts.append(_steps_of(batch, n_obj, depth))
    if len(parts) == 1:
        return parts[0]
    groups = np.cumsum([0] + [p.n_choices for p in parts[:-1]])
    rows = np.cumsum([0] + [len(p.obj) for p in parts[:-1]])
    return Steps(
        group=np.concatenate([p.group + g for p, g in zip(parts, groups, strict=True)]),
        obj=np.concatenate([p.obj for p in parts]),
        last=np.concatenate([p.last for p in parts]),
        count=np.concatenate([p.count for p in parts]),
        chosen=np.concatenate([p.chosen for p in parts]),
        progress=np.concatenate([p.progress for p in parts]),
        starts=np.concatenate([p.starts + r for p, r in zip(parts, rows, strict=True)]),
        n_objects=n_obj,
        back=np.concatenate([p.back for p in parts]),
    )


def _steps_of(seqs: list[list[int]], n_obj: int, depth: int) -> Steps:
    lengths = np.array([len(q) for q in seqs], dtype=np.int64)
    flat = np.array([i for q in seqs for i in q], dtype=np.int64)
    seq_id = np.repeat(np.arange(len(seqs)), lengths)
    first = (np.cumsum(lengths) - lengths).astype(np.int64)
    t = np.arange(len(flat)) - first[seq_id]
    one_hot = np.zeros((len(flat), n_obj))
    one_hot[np.arange(len(flat)), flat] = 1.0
    running = np.cumsum(one_hot, axis=0) - one_hot  # placed before this step, counted from the batch's start
    if len(seqs):
        totals = np.add.reduceat(one_hot, first, axis=0)
        left = totals[seq_id] - (running - running[first][seq_id])
    else:
        left = np.zeros((0, n_obj))
    real = np.flatnonzero((left > 0).sum(axis=1) > 1)
    step_of_row, cand = np.nonzero(left[real] > 0)
    step = real[step_of_row]
    back = np.full((len(step), depth), n_obj, dtype=np.int64)
    for k in range(depth):
        ok = t[step] > k
        back[ok, k] = flat[step[ok] - k - 1]
    starts = np.flatnonzero(np.diff(np.concatenate([[-1], step_of_row])) != 0).astype(np.int64)
    return Steps(
        group=step_of_row.astype(np.int64),
        obj=cand.astype(np.int64),
        last=back[:, 0].copy() if depth else np.full(len(step), n_obj, dtype=np.int64),
        count=left[step, cand],
        chosen=cand == flat[step],
        progress=t[step] / lengths[seq_id[step]],
        starts=starts,
        n_objects=n_obj,
        back=back,
    )


@dataclass
class Block:
    """A table of ``size`` values read at ``index`` for each row (times ``weight`` when given).

    Without ``basis`` the table itself is the parameter vector. With ``basis`` (shape ``(size, k)``, e.g. the
    objects' attribute vectors) the table is ``basis @ beta`` and the ``k`` coefficients are the parameters,
    which is far cheaper than expanding the features to every row.
    """

    name: str
    index: np.ndarray
    size: int
    l2: float
    weight: np.ndarray | None = None
    basis: np.ndarray | None = None
    precision: np.ndarray | None = None
    """A full prior precision matrix (``n_params`` square) replacing ``l2 * identity``."""

    @property
    def n_params(self) -> int:
        """Number of free parameters of the block."""
        return self.size if self.basis is None else self.basis.shape[1]

    def table(self, params: np.ndarray) -> np.ndarray:
        """The looked-up values for a parameter vector."""
        return params if self.basis is None else (self.basis * params).sum(axis=1)


@dataclass
class Design:
    """The linear score of every candidate row: sum of block look-ups plus ``dense @ beta``."""

    blocks: list[Block] = field(default_factory=list)
    dense: np.ndarray | None = None
    dense_names: list[str] = field(default_factory=list)
    dense_l2: float = 1.0

    @property
    def columns(self) -> list[np.ndarray]:
        """The dense columns as contiguous vectors (cached: the fit reads them hundreds of times)."""
        cached = self.__dict__.get("_columns")
        if cached is None:
            width = 0 if self.dense is None else self.dense.shape[1]
            cached = [np.ascontiguousarray(self.dense[:, j]) for j in range(width)]  # type: ignore[index]
            self.__dict__["_columns"] = cached
        return cached


def _offsets(design: Design) -> list[int]:
    at, out = 0, []
    for b in design.blocks:
        out.append(at)
        at += b.n_params
    return out


def _unpack(theta: np.ndarray, design: Design) -> tuple[list[np.ndarray], np.ndarray]:
    parts = []
    at = 0
    for b in design.blocks:
        parts.append(theta[at : at + b.n_params])
        at += b.n_params
    return parts, theta[at:]


def _scores(theta: np.ndarray, design: Design) -> np.ndarray:
    parts, beta = _unpack(theta, design)
    n_rows = len(design.blocks[0].index) if design.blocks else len(design.dense)  # type: ignore[arg-type]
    s = np.zeros(n_rows)
    for b, p in zip(design.blocks, parts, strict=True):
        values = b.table(p)
        s += values[b.index] if b.weight is None else values[b.index] * b.weight
    if design.dense is not None:
        for j, column in enumerate(design.columns):  # element-wise: no BLAS call on tiny arrays
            s += beta[j] * column
    return s


def _group_log_softmax(s: np.ndarray, steps: Steps) -> tuple[np.ndarray, np.ndarray]:
    """Per-row log-probabilities within each choice, and the log normalisers."""
    peak = np.maximum.reduceat(s, steps.starts)
    shifted = s - peak[steps.group]
    log_z = np.log(np.add.reduceat(np.exp(shifted), steps.starts)) + peak
    return s - log_z[steps.group], log_z


def fit_logit(design: Design, steps: Steps, *, max_iter: int = 1000) -> dict[str, np.ndarray]:
    """MAP parameters of the conditional logit; raises :class:`ModelError` when there is nothing to learn from."""
    if steps.n_choices == 0:
        raise ModelError("cannot fit: the training orders contain no step with two or more distinct objects")
    n_dense = 0 if design.dense is None else design.dense.shape[1]
    lam = np.concatenate(
        [np.zeros(b.n_params) if b.precision is not None else np.full(b.n_params, b.l2) for b in design.blocks]
        + [np.full(n_dense, design.dense_l2)]
    )
    full = [(at, b.precision) for at, b in zip(_offsets(design), design.blocks, strict=True) if b.precision is not None]
    chosen = steps.chosen.astype(float)

    def penalty(theta: np.ndarray) -> tuple[float, np.ndarray]:
        value = 0.5 * float(np.sum(lam * theta * theta))
        grad = lam * theta
        for at, prec in full:
            part = theta[at : at + len(prec)]
            pg = (prec * part).sum(axis=1)
            value += 0.5 * float((part * pg).sum())
            grad[at : at + len(prec)] += pg
        return value, grad

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        s = _scores(theta, design)
        logp, _ = _group_log_softmax(s, steps)
        nll = -float(logp[steps.chosen].sum())
        resid = np.exp(logp) - chosen
        grads = []
        for b in design.blocks:
            w = resid if b.weight is None else resid * b.weight
            per_value = np.bincount(b.index, weights=w, minlength=b.size)
            grads.append(per_value if b.basis is None else (b.basis * per_value[:, None]).sum(axis=0))
        if n_dense:
            grads.append(np.array([float((column * resid).sum()) for column in design.columns]))
        grad = np.concatenate(grads) if grads else np.zeros(0)
        pen, pen_grad = penalty(theta)
        return nll + pen, grad + pen_grad

    # precondition: rescale every parameter by the square root of its curvature at the start (the diagonal
    # of the penalised Hessian at theta = 0); rare transitions and well-determined weights then move alike
    prior_diagonal = lam.copy()
    for at, prec in full:
        prior_diagonal[at : at + len(prec)] += np.diag(prec)
    d = np.sqrt(_hessian_diagonal(design, steps) + prior_diagonal)

    def scaled(phi: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = objective(phi / d)
        return f, g / d

    theta = minimise_lbfgs(scaled, np.zeros(len(lam)), max_iter=max_iter) / d
    if not np.all(np.isfinite(theta)):
        raise ModelError("conditional-logit fit diverged (non-finite parameters); try a larger l2 penalty")
    parts, beta = _unpack(theta, design)
    out = {b.name: p.copy() for b, p in zip(design.blocks, parts, strict=True)}
    out["dense"] = beta.copy()
    return out


def _hessian_diagonal(design: Design, steps: Steps) -> np.ndarray:
    """Diagonal of the unpenalised negative log-likelihood's Hessian at ``theta = 0`` (uniform choices)."""
    sizes = np.diff(np.append(steps.starts, len(steps.group)))
    p = 1.0 / sizes[steps.group]
    out = []
    for b in design.blocks:
        w = np.ones(len(b.index)) if b.weight is None else b.weight
        if b.basis is None:
            first = np.bincount(b.index, weights=p * w * w, minlength=b.size)
            # sum over choices of (sum of p * w over the choice's rows with this index) squared
            key = steps.group * b.size + b.index
            keys, inverse = np.unique(key, return_inverse=True)
            per = np.bincount(inverse, weights=p * w)
            second = np.bincount(keys % b.size, weights=per * per, minlength=b.size)
        else:
            x = b.basis[b.index] * w[:, None]
            first = (p[:, None] * x * x).sum(axis=0)
            second = (np.add.reduceat(p[:, None] * x, steps.starts) ** 2).sum(axis=0)
        out.append(np.maximum(first - second, 0.0))
    if design.dense is not None and design.dense.shape[1]:
        x = design.dense
        first = (p[:, None] * x * x).sum(axis=0)
        second = (np.add.reduceat(p[:, None] * x, steps.starts) ** 2).sum(axis=0)
        out.append(np.maximum(first - second, 0.0))
    return np.concatenate(out) if out else np.zeros(0)


def minimise_lbfgs(
    fun: Callable[[np.ndarray], tuple[float, np.ndarray]],
    x0: np.ndarray,
    *,
    max_iter: int = 1000,
    gtol: float = 1e-6,
) -> np.ndarray:
    """Minimise a smooth convex function given its value and gradient (scipy's L-BFGS-B).

    BLAS is held to one thread while it runs: the matrices are tiny, and a multi-threaded OpenBLAS on a busy
    machine spends milliseconds spinning threads on each call (a 50-fold slowdown measured on 2 shared cores).
    scipy is imported here, not at module level: planning with a fitted family never needs it.
    """
    from scipy.optimize import minimize
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        result = minimize(
            fun, np.asarray(x0, dtype=float), jac=True, method="L-BFGS-B", options={"maxiter": max_iter, "gtol": gtol}
        )
    return np.asarray(result.x)


def softmax(scores: np.ndarray) -> np.ndarray:
    """``exp(s) / sum exp(s)`` computed stably."""
    w = np.exp(scores - scores.max())
    out: np.ndarray = w / w.sum()
    return out


_max_at, _row_sum, _exp, _log = np.maximum.reduceat, np.add.reduce, np.exp, np.log
"""The decoder's per-step ufuncs, bound once (each step calls them on a few dozen numbers)."""

StepScorer = Callable[[int, np.ndarray, list[np.ndarray]], np.ndarray]
"""``score(t, copies, back) -> scores (B, K)``, a new array, for ``B`` partial orders at decoding step ``t``.

``copies`` (shape ``(B, K)``) is the copies term ``copies_ * log(copies left)`` of every type, ``-inf`` for a
type with no copy left (which so scores ``-inf``); the family adds it where its sum of terms has it.
``back[k]`` (shape ``(B,)``) holds the context index of the object placed ``k + 1`` steps before.
"""


class Tables(ABC):
    """What a family precomputes for one set of candidate types and context names (cached per set)."""

    def row(self, progress: float, copies: np.ndarray, back: list[int]) -> np.ndarray:
        """The scores ``(K,)`` of one partial order at fill level ``progress`` (``copies``: shape ``(K,)``)."""
        scores = self.scorer(np.array([progress]), False, 1)(0, copies[None, :], [np.array([b]) for b in back])
        out: np.ndarray = scores[0]
        return out

    @abstractmethod
    def scorer(self, progress: np.ndarray, distinct: bool, width: int) -> StepScorer:
        """The step scorer when step ``t`` is at fill level ``progress[t]``, for at most ``width`` beams.

        ``distinct``: every type has a single copy, so from step 1 on the object just placed has none left and
        a term that only changes its own type's score may be skipped (that score is ``-inf`` whatever it adds).
        """


TABLE_CELLS = 1 << 16
"""Largest number of cells of a table precomputed for one call (512 KiB of float64)."""


class ProgressTables(Tables):
    """``s = static + drift * (progress - 1/2) + transition[last] + same[last] + copies``.

    The score of the ranking and attribute families, summed in that order (so every score is the same float
    as the term-by-term sum). The first two terms are computed for every step at once, one row per beam (an
    addition of equal shapes is twice as fast as a broadcast one on arrays this small); ``same[last]`` is zero
    except in the last object's own column, so for a multiset of distinct objects it is skipped after step 0.
    """

    def __init__(self, static: np.ndarray, drift: np.ndarray, transition: np.ndarray, same: float) -> None:
        self.static = static
        self.drift = drift
        self.transition = transition
        """``(C + 1, K)``: the row of each context index (the last row is ``<start>``)."""
        self.same = same
        self._same_rows: np.ndarray | None = None

    @property
    def same_rows(self) -> np.ndarray:
        """``same[j]``: the same-object bonus in context ``j``'s own column, zero elsewhere (built when needed)."""
        if self._same_rows is None:
            own = np.arange(len(self.static))
            self._same_rows = self.same * (np.arange(len(self.transition))[:, None] == own)
        return self._same_rows

    def scorer(self, progress: np.ndarray, distinct: bool, width: int) -> StepScorer:
        """Look-ups of the last object's rows on top of the step's context-free scores."""
        head = (self.static + self.drift * (progress[:, None] - 0.5))[:, None, :]
        if head.size * width <= TABLE_CELLS:
            head = np.repeat(head, width, axis=1)
        transition, n_types = self.transition, len(self.static)

        def score(t: int, copies: np.ndarray, back: list[np.ndarray]) -> np.ndarray:
            last = back[0]
            s = transition.take(last, axis=0)
            s += head[t] if len(last) == width else head[t, : len(last)]
            # after <start> or an object not in the set, the bonus row is all zeros and adding it changes nothing
            if not distinct or (t == 0 and last[0] < n_types):
                s += self.same_rows.take(last, axis=0)
            s += copies
            return s

        return score

    def row(self, progress: float, copies: np.ndarray, back: list[int]) -> np.ndarray:
        """The scores of one partial order (``next_distribution``): the same sum, on vectors."""
        s = self.static + self.drift * (progress - 0.5)
        last = back[0]
        s += self.transition[last]
        if last < len(self.static):
            s += self.same_rows[last]
        s += copies
        out: np.ndarray = s
        return out


class ChoiceModel(OrderModel):
    """Shared behaviour of the conditional-logit families: distributions from scores, beam decoding.

    A subclass implements :meth:`_tables`: given the distinct candidate ``types`` and the ``context`` names
    (``types`` first, then any other object of the recent history), it returns the :class:`Tables` that score
    every type for a batch of partial orders, each described by how many copies of each type are left and by
    the context indices of its last ``context_depth_`` objects (``len(context)`` = before the start). Tables
    are cached per (types, context), so a repeated object set skips that work (fitted parameters never change).
    ``order`` runs a beam search over the model's own log-probabilities (width ``beam_width_``; 1 = greedy),
    all beams scored at once per step and followed by back-pointers, so 24 objects take a few tenths of a ms.
    A subclass's fitted state sets ``beam_width_``, ``context_depth_`` and ``copies_``, and calls
    :meth:`_forget` first so that a refit never reuses tables of the previous fit.
    """

    CACHE_SIZE: ClassVar[int] = 512
    """Object sets whose tables are kept (each a few kB for BoxED-sized sets)."""

    def __getstate__(self) -> dict[str, Any]:
        """Pickled and copied without the derived look-ups (``_cached_*``), which are rebuilt on demand."""
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_cached_")}

    def _forget(self) -> None:
        """Drop the derived look-ups (before new fitted state is set)."""
        for key in [k for k in self.__dict__ if k.startswith("_cached_")]:
            del self.__dict__[key]

    def _cached(self, name: str, build: Callable[[], Any]) -> Any:
        """A derived look-up kept on the instance as ``_cached_<name>`` (fitted parameters never change)."""
        key = "_cached_" + name
        value = self.__dict__.get(key)
        if value is None:
            value = self.__dict__[key] = build()
        return value

    def _tables(self, types: tuple[str, ...], context: tuple[str, ...]) -> Tables:
        raise NotImplementedError

    def _log_copies(self, most: int) -> np.ndarray:
        """``copies_ * log(c)`` for ``c = 0..most`` with ``-inf`` at 0 (no copy left: not a candidate)."""
        cached = self.__dict__.get("_cached_log_copies")
        if cached is None or len(cached) <= most:
            size = max(64, 2 * most + 1)
            cached = np.empty(size)
            cached[0] = -np.inf
            cached[1:] = self.copies_ * np.log(np.arange(1, size, dtype=float))
            self.__dict__["_cached_log_copies"] = cached
        return cached

    def _prepare(
        self, objects: Sequence[str], history: Sequence[str]
    ) -> tuple[list[str], Tables, list[int], list[int]]:
        """Sorted distinct types, their tables, their copies, and the context indices of the recent history."""
        kinds = set(objects)
        left = Counter(objects) if len(kinds) < len(objects) else None
        types = tuple(sorted(kinds))
        depth = max(1, int(self.context_depth_))
        recent = list(history[-depth:])
        extra = tuple(h for h in dict.fromkeys(recent) if h not in kinds)
        n = len(types)
        back = [bisect_left(types, h) if h in kinds else n + extra.index(h) for h in reversed(recent)]
        back += [n + len(extra)] * (depth - len(recent))
        cache = self._cached("tables", dict)
        key = (types, extra)
        tables = cache.get(key)
        if tables is None:
            tables = self._tables(types, types + extra)
            if len(cache) >= self.CACHE_SIZE:
                cache.clear()
            cache[key] = tables
        copies = [1] * n if left is None else [left[t] for t in types]
        return list(types), tables, copies, back

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """P(next = o) over the distinct remaining objects (positive, sums to 1)."""
        self._check_fitted()
        if not remaining:
            raise ModelError(f"{self.kind} model: next_distribution needs at least one remaining object")
        types, tables, copies, back = self._prepare(remaining, history)
        progress = len(history) / (len(history) + len(remaining))
        s = tables.row(progress, self._log_copies(max(copies))[copies], back)
        p = np.maximum(softmax(s), 1e-300)
        p /= p.sum()
        return dict(zip(types, p.tolist(), strict=True))

    def order(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
    ) -> list[str]:
        """The most probable order the beam finds (deterministic; ``rng`` is not used).

        Each step keeps the ``width`` best extensions of the beams, ties going to the earlier beam and then to
        the earlier type (a stable sort of the flattened scores). Once every beam has a single type left, the
        remaining steps have log-probability 0 and cannot reorder the beams, so the best beam is finished
        with that type's copies without scoring them (for distinct objects: the last step is never scored).
        """
        self._check_fitted()
        if not objects:
            return []
        width = max(1, int(self.beam_width_))
        types, tables, copies, back0 = self._prepare(objects, history)
        n_types, total, done = len(types), len(objects), len(history)
        most = max(copies)
        distinct = most == 1
        log_copies = self._log_copies(most)
        score = tables.scorer(np.arange(done, done + total) / (done + total), distinct, width)
        beam_of, pick_of, offsets = self._beam_indices(width, n_types)
        counts = np.array([copies])
        term = log_copies[counts]
        back = [np.array([b]) for b in back0]
        deep = len(back) > 1
        # cost = -log P of each beam's prefix; (lse - z) + cost is exactly the negated log-probability of an
        # extension, (z - lse) + logp, so an ascending stable sort ranks extensions as a descending one would
        cost = np.zeros((1, 1))
        steps: list[list[int]] = []
        for t in range(total):
            if total - t <= most and (distinct or np.count_nonzero(counts) == len(counts)):
                break  # every beam has copies of one type left
            s = score(t, term, back)
            s -= _max_at(s.reshape(-1), offsets[len(s)]).reshape(-1, 1)  # the max is exact in any order
            # numpy's stub makes keepdims keyword-only, reduce takes it positionally (kept so: hot loop)
            grown = _log(_row_sum(_exp(s), 1, None, None, True)) - s  # type: ignore[call-overload]
            grown += cost
            flat = grown.ravel()
            best = flat.argsort(kind="stable")[:width] if width > 1 else flat.argmin(keepdims=True)
            value = flat[best]
            if (not distinct or len(s) * (total - t) < width) and value[-1] == np.inf:
                keep = value < np.inf  # fewer than `width` extensions are possible
                best, value = best[keep], value[keep]
            steps.append(best.tolist())
            if distinct and t == total - 2:
                break  # every new beam has a single object left
            beam, pick = beam_of[best], pick_of[best]
            cost = value[:, None]
            if distinct:
                term = term.take(beam, axis=0)  # contiguous, so ravel() is a view
                term.ravel()[offsets[len(best)] + pick] = -np.inf
            else:
                counts = counts.take(beam, axis=0)
                counts.ravel()[offsets[len(best)] + pick] -= 1
                term = log_copies[counts]
            back = [pick, *(b.take(beam) for b in back[:-1])] if deep else [pick]
        row = 0
        path: list[int] = []
        for cells in reversed(steps):
            row, pick = divmod(cells[row], n_types)
            path.append(pick)
        path.reverse()
        if distinct:  # the one type not on the path
            path.append(n_types * (n_types - 1) // 2 - sum(path))
        else:
            rest = counts[0]
            for i in np.flatnonzero(rest).tolist():
                path.extend([i] * int(rest[i]))
        return [types[i] for i in path]

    def sample(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
        temperature: float = 1.0,
    ) -> list[str]:
        """An order drawn step by step from the model's distribution at ``temperature`` (see the base class).

        The same scores as :meth:`next_distribution`, through the batched step scorer of one beam, so the
        tables are built once per object set rather than once per step.
        """
        self._check_fitted()
        inverse = 1.0 / check_temperature(temperature)
        rng = rng if rng is not None else np.random.default_rng()
        if not objects:
            return []
        types, tables, copies, back0 = self._prepare(objects, history)
        total, done = len(objects), len(history)
        most = max(copies)
        distinct = most == 1
        log_copies = self._log_copies(most)
        score = tables.scorer(np.arange(done, done + total) / (done + total), distinct, 1)
        counts = np.array([copies])
        term = log_copies[counts]
        back = [np.array([b]) for b in back0]
        path: list[int] = []
        for t in range(total):
            alive = np.flatnonzero(counts[0])
            if len(alive) == 1:
                path.extend([int(alive[0])] * int(counts[0, alive[0]]))
                break
            s = score(t, term, back)[0]
            pick = int(draw(s * inverse, rng))
            path.append(pick)
            counts[0, pick] -= 1
            term = log_copies[counts]
            back = [np.array([pick]), *back[:-1]]
        return [types[i] for i in path]

    def step_logits(self, order: Sequence[str], *, history: Sequence[str] = ()) -> list[tuple[np.ndarray, int]]:
        """The base class's teacher-forced log-probabilities, through the batched step scorer (see :meth:`sample`)."""
        self._check_fitted()
        if not order:
            return []
        types, tables, copies, back0 = self._prepare(order, history)
        index = {t: i for i, t in enumerate(types)}
        total, done = len(order), len(history)
        most = max(copies)
        log_copies = self._log_copies(most)
        score = tables.scorer(np.arange(done, done + total) / (done + total), most == 1, 1)
        counts = np.array([copies])
        back = [np.array([b]) for b in back0]
        out: list[tuple[np.ndarray, int]] = []
        for t, obj in enumerate(order):
            pick = index[obj]
            alive = np.flatnonzero(counts[0])
            if len(alive) > 1:
                s = score(t, log_copies[counts], back)[0][alive]
                s = s - s.max()
                out.append((s - np.log(np.exp(s).sum()), int(np.searchsorted(alive, pick))))
            counts[0, pick] -= 1
            back = [np.array([pick]), *back[:-1]]
        return out

    def _beam_indices(self, width: int, n_types: int) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Beam and type of each flattened (beam, type) cell, and the first cell of each row for ``n`` beams."""
        cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, list[np.ndarray]]]
        cache = self._cached("beams", dict)
        key = (width, n_types)
        found = cache.get(key)
        if found is None:
            cells = np.arange(width * n_types)
            beam: np.ndarray = cells // n_types
            kind: np.ndarray = cells % n_types
            starts: list[np.ndarray] = [np.arange(n) * n_types for n in range(width + 1)]
            found = beam, kind, starts
            if len(cache) >= 64:
                cache.clear()
            cache[key] = found
        indices: tuple[np.ndarray, np.ndarray, list[np.ndarray]] = found
        return indices


def field_strings(kind: str, data: Mapping[str, Any], field: str) -> list[str]:
    """A model-file field that must be a list of distinct names."""
    value = data.get(field)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value) or len(set(value)) != len(value):
        raise ModelError(f"{kind} model: field {field!r} must be a list of distinct object names, got {value!r:.80}")
    return value


def field_array(kind: str, data: Mapping[str, Any], field: str, shape: tuple[int, ...]) -> np.ndarray:
    """A model-file field that must be finite numbers of a given shape."""
    if field not in data:
        raise ModelError(f"{kind} model: field {field!r} is missing")
    try:
        value = np.asarray(data[field], dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{kind} model: field {field!r} must hold numbers of shape {shape}") from None
    if value.shape != shape:
        raise ModelError(f"{kind} model: field {field!r} must have shape {shape}, got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise ModelError(f"{kind} model: field {field!r} contains a non-finite number")
    return value


def field_scalar(kind: str, data: Mapping[str, Any], field: str) -> float:
    """A model-file field that must be one finite number."""
    value = data.get(field)
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ModelError(f"{kind} model: field {field!r} must be a finite number, got {value!r}")
    return float(value)


def group_normalise(weights: np.ndarray, steps: Steps) -> np.ndarray:
    """Rescale non-negative row weights so that each choice's rows sum to 1."""
    totals = np.add.reduceat(weights, steps.starts)
    out: np.ndarray = weights / totals[steps.group]
    return out


def row_probabilities(scores: np.ndarray, steps: Steps) -> np.ndarray:
    """Softmax of row scores within each choice."""
    logp, _ = _group_log_softmax(scores, steps)
    out: np.ndarray = np.exp(logp)
    return out
