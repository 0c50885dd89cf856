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

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.errors import ModelError
from packseq.models.base import OrderModel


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

    @property
    def n_choices(self) -> int:
        """Number of choices with at least two distinct candidates."""
        return len(self.starts)


def build_steps(sequences: Sequence[Sequence[str]], index: Mapping[str, int]) -> Steps:
    """Turn orders into choice rows; steps with a single distinct candidate carry no information and are dropped."""
    n_obj = len(index)
    group: list[int] = []
    obj: list[int] = []
    last: list[int] = []
    count: list[int] = []
    chosen: list[bool] = []
    progress: list[float] = []
    starts: list[int] = []
    g = 0
    for seq in sequences:
        idx = [index[o] for o in seq]
        left = Counter(idx)
        prev = n_obj
        for t, pick in enumerate(idx):
            if len(left) > 1:
                starts.append(len(obj))
                for cand in sorted(left):
                    group.append(g)
                    obj.append(cand)
                    last.append(prev)
                    count.append(left[cand])
                    chosen.append(cand == pick)
                    progress.append(t / len(idx))
                g += 1
            left[pick] -= 1
            if not left[pick]:
                del left[pick]
            prev = pick
    return Steps(
        group=np.asarray(group, dtype=np.int64),
        obj=np.asarray(obj, dtype=np.int64),
        last=np.asarray(last, dtype=np.int64),
        count=np.asarray(count, dtype=float),
        chosen=np.asarray(chosen, dtype=bool),
        progress=np.asarray(progress, dtype=float),
        starts=np.asarray(starts, dtype=np.int64),
        n_objects=n_obj,
    )


@dataclass
class Block:
    """A parameter vector of length ``size`` read at ``index`` for each row (times ``weight`` when given)."""

    name: str
    index: np.ndarray
    size: int
    l2: float
    weight: np.ndarray | None = None


@dataclass
class Design:
    """The linear score of every candidate row: sum of block look-ups plus ``dense @ beta``."""

    blocks: list[Block] = field(default_factory=list)
    dense: np.ndarray | None = None
    dense_names: list[str] = field(default_factory=list)
    dense_l2: float = 1.0


def _unpack(theta: np.ndarray, design: Design) -> tuple[list[np.ndarray], np.ndarray]:
    parts = []
    at = 0
    for b in design.blocks:
        parts.append(theta[at : at + b.size])
        at += b.size
    return parts, theta[at:]


def _scores(theta: np.ndarray, design: Design) -> np.ndarray:
    parts, beta = _unpack(theta, design)
    n_rows = len(design.blocks[0].index) if design.blocks else len(design.dense)  # type: ignore[arg-type]
    s = np.zeros(n_rows)
    for b, p in zip(design.blocks, parts, strict=True):
        s += p[b.index] if b.weight is None else p[b.index] * b.weight
    if design.dense is not None and design.dense.shape[1]:
        s += design.dense @ beta
    return s


def _group_log_softmax(s: np.ndarray, steps: Steps) -> tuple[np.ndarray, np.ndarray]:
    """Per-row log-probabilities within each choice, and the log normalisers."""
    peak = np.maximum.reduceat(s, steps.starts)
    shifted = s - peak[steps.group]
    log_z = np.log(np.add.reduceat(np.exp(shifted), steps.starts)) + peak
    return s - log_z[steps.group], log_z


def fit_logit(design: Design, steps: Steps, *, max_iter: int = 500) -> dict[str, np.ndarray]:
    """MAP parameters of the conditional logit; raises :class:`ModelError` when there is nothing to learn from."""
    from scipy.optimize import minimize

    if steps.n_choices == 0:
        raise ModelError("cannot fit: the training orders contain no step with two or more distinct objects")
    n_dense = 0 if design.dense is None else design.dense.shape[1]
    sizes = [b.size for b in design.blocks]
    lam = np.concatenate([np.full(b.size, b.l2) for b in design.blocks] + [np.full(n_dense, design.dense_l2)])
    chosen = steps.chosen.astype(float)

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        s = _scores(theta, design)
        logp, _ = _group_log_softmax(s, steps)
        nll = -float(logp[steps.chosen].sum())
        resid = np.exp(logp) - chosen
        grads = []
        for b, size in zip(design.blocks, sizes, strict=True):
            w = resid if b.weight is None else resid * b.weight
            grads.append(np.bincount(b.index, weights=w, minlength=size))
        if n_dense:
            grads.append(design.dense.T @ resid)  # type: ignore[union-attr]
        grad = np.concatenate(grads) if grads else np.zeros(0)
        return nll + 0.5 * float(np.sum(lam * theta * theta)), grad + lam * theta

    theta0 = np.zeros(len(lam))
    result = minimize(objective, theta0, jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
    theta = result.x
    if not np.all(np.isfinite(theta)):
        raise ModelError("conditional-logit fit diverged (non-finite parameters); try a larger l2 penalty")
    parts, beta = _unpack(theta, design)
    out = {b.name: p.copy() for b, p in zip(design.blocks, parts, strict=True)}
    out["dense"] = beta.copy()
    return out


def softmax(scores: np.ndarray) -> np.ndarray:
    """``exp(s) / sum exp(s)`` computed stably."""
    w = np.exp(scores - scores.max())
    return w / w.sum()


class ChoiceModel(OrderModel):
    """Shared behaviour of the conditional-logit families: distributions from scores, beam decoding.

    A subclass implements :meth:`_score`, the score of each distinct candidate given what is in the box.
    ``order`` runs a beam search over the model's own log-probabilities (width ``beam_width_``; 1 = greedy),
    so the decoded order is the most probable one the search finds, with copies counted once per type.
    """

    beam_width_: int = 3

    def _score(self, candidates: list[str], counts: np.ndarray, history: Sequence[str], progress: float) -> np.ndarray:
        raise NotImplementedError

    def _log_distribution(self, history: Sequence[str], left: Counter[str]) -> tuple[list[str], np.ndarray]:
        candidates = sorted(left)
        counts = np.array([left[c] for c in candidates], dtype=float)
        done = len(history)
        s = self._score(candidates, counts, history, done / (done + int(counts.sum())))
        s = s - s.max()
        return candidates, s - np.log(np.exp(s).sum())

    def next_distribution(self, history: Sequence[str], remaining: Sequence[str]) -> dict[str, float]:
        """P(next = o) over the distinct remaining objects (positive, sums to 1)."""
        if not remaining:
            raise ModelError(f"{self.kind} model: next_distribution needs at least one remaining object")
        candidates, logp = self._log_distribution(history, Counter(remaining))
        p = np.exp(logp)
        p = np.maximum(p, 1e-300)
        p /= p.sum()
        return dict(zip(candidates, p.tolist(), strict=True))

    def order(
        self,
        objects: Sequence[str],
        *,
        history: Sequence[str] = (),
        rng: np.random.Generator | None = None,
    ) -> list[str]:
        """The most probable order the beam finds (deterministic; ``rng`` is not used)."""
        width = max(1, int(self.beam_width_))
        beams: list[tuple[float, list[str], Counter[str]]] = [(0.0, [], Counter(objects))]
        for _ in range(len(objects)):
            grown: list[tuple[float, list[str], Counter[str]]] = []
            for logp, seq, left in beams:
                candidates, step = self._log_distribution([*history, *seq], left)
                best = np.argsort(-step, kind="stable")[:width]
                for j in best:
                    pick = candidates[int(j)]
                    rest = left.copy()
                    rest[pick] -= 1
                    if not rest[pick]:
                        del rest[pick]
                    grown.append((logp + float(step[j]), [*seq, pick], rest))
            grown.sort(key=lambda b: -b[0])
            beams = grown[:width]
        return beams[0][1] if beams else []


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
