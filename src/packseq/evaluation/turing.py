"""An automated Turing test of packing orders: can a classifier tell a method's orders from a person's?

A classifier two-sample test (Lopez-Paz & Oquab, "Revisiting Classifier Two-Sample Tests", ICLR 2017). For
every test scene there are two orders of the same objects: the person's, and one the method produced after
being fitted on *other* people only (the participant-grouped folds of :func:`grouped_folds`). A *judge* sees
features of an order alone (:func:`order_features`: which type comes before which, each type's relative
position, the first and the last type) and is cross-validated on the same folds, so both orders of a scene
and every scene of a participant session are always in the same fold, and a judge never scores an order of
a person it was trained on. Its out-of-fold ROC AUC is the figure: 0.5 = the method's orders cannot be told
from people's, 1 = always told apart.

* The 95% interval resamples participant sessions (:mod:`packseq.evaluation.bootstrap`), the out-of-fold
  scores held fixed.
* The p-value (AUC > 0.5) swaps the two labels of each scene at random, again with the out-of-fold scores
  fixed: under the null hypothesis the person's and the method's order of a scene are exchangeable, and a
  held-out score depends only on the order's features, so every swap is equally likely.
* τ to the person: Kendall's τ-b between the method's order and the person's (:func:`metrics.kendall_tau`).
* τ profile: τ-b between the method's order of a scene and *other* sessions' people's orders of the scenes
  that share at least :data:`MIN_OVERLAP` types with it, over the shared types; beside the same figure for the
  person's own order. A sampler that looks human has the people's profile; the most probable order of a
  good model has a higher one (it is more typical than any person).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.errors import InputError, ModelError, PackseqError
from packseq.evaluation import metrics
from packseq.evaluation.bootstrap import Interval, cluster_weights, summarise
from packseq.evaluation.methods import (
    ChainMethod,
    FitContext,
    FittedMethod,
    fit_method,
    known_methods,
    resolve_methods,
)
from packseq.evaluation.runner import method_rng
from packseq.evaluation.splits import EvalScene, Fold

__all__ = [
    "JUDGES",
    "MIN_OVERLAP",
    "SAMPLE_SUFFIX",
    "TuringEvaluation",
    "default_turing_methods",
    "evaluate_turing",
    "order_features",
    "resolve_turing_methods",
    "weighted_auc",
]

SAMPLE_SUFFIX = "-sample"
"""``attributes-sample``: the method's orders drawn from its next-object distribution (``PlanOptions.sample``)."""

JUDGES = ("boosting", "logistic")
"""``HistGradientBoostingClassifier`` (the judge the targets are stated for) and ``LogisticRegression``."""

MIN_OVERLAP = 4
"""Types two scenes must share for their orders to enter the τ profile (fewer say little about order)."""

BOOSTING_ROUNDS = 100
"""Trees of the boosting judge (8 leaves each, 32 bins: a few hundred rows need no more)."""

INNER_FOLDS = 2
"""Grouped folds of the calibration inside each training fold (2: each fold's calibration costs two fits)."""

PERMUTATIONS = 2000
"""Label swaps of the permutation test (the smallest p-value it can give is 1 / 2001)."""

PROFILE_BINS = np.linspace(-1.0, 1.0, 21)
"""Histogram edges of the τ profile (in the JSON, for ``plot turing``)."""

Progress = Callable[[str, int], None]


# --- methods ----------------------------------------------------------------------------------------------


def _base(name: str) -> tuple[str, bool]:
    return (name[: -len(SAMPLE_SUFFIX)], True) if name.endswith(SAMPLE_SUFFIX) else (name, False)


_CHAIN_SAMPLERS = {"greedy": None, "beam-n": None, "beam-3": 3}
"""Chain methods with a sampled variant: the chain drawn step by step, restarted at ``<start>`` per chunk."""


def default_turing_methods() -> list[str]:
    """Every evaluated method, then the sampled variant of every family and of the chain."""
    known = known_methods()
    sampled = [f"{m}{SAMPLE_SUFFIX}" for m in known if m != "random" and m not in ("beam-n", "beam-3")]
    return [*known, *sampled]


def resolve_turing_methods(spec: str | Sequence[str] | None) -> list[str]:
    """``--methods`` for ``--turing``: any evaluated method, or one followed by ``-sample``."""
    if spec is None:
        return default_turing_methods()
    items = [s.strip().lower() for s in (spec.split(",") if isinstance(spec, str) else spec) if s.strip()]
    out: list[str] = []
    for raw in items:
        base, sample = _base(raw)
        if sample and base == "random":
            raise InputError("--methods: 'random-sample' has no sampling variant (random is already a uniform draw)")
        try:
            (name,) = resolve_methods([base])
        except InputError:
            raise InputError(
                f"--methods: unknown method {raw!r}; expected some of {', '.join(default_turing_methods())} "
                f"(any method but random may end in {SAMPLE_SUFFIX})"
            ) from None
        out.append(name + (SAMPLE_SUFFIX if sample else ""))
    if not out:
        raise InputError(f"--methods is empty; expected some of {', '.join(default_turing_methods())}")
    return list(dict.fromkeys(out))


class _Sampler:
    """A fitted method's sampled variant: a family's ``sample``, or the chain drawn chunk by chunk."""

    def __init__(self, name: str, fitted: FittedMethod, temperature: float) -> None:
        self.name = name
        self.fitted = fitted
        self.temperature = temperature

    def order(self, objects: Sequence[str], rng: np.random.Generator) -> list[str]:
        model: Any = getattr(self.fitted, "model", None)
        if not isinstance(self.fitted, ChainMethod):
            if not hasattr(model, "sample"):
                raise InputError(f"--methods: {self.name!r}: method {self.fitted.name!r} has no sampling variant")
            return list(model.sample(list(objects), rng=rng, temperature=self.temperature))
        from packseq.planning.planner import Planner

        base = self.fitted.name
        planner = Planner(
            model,
            method="sample",
            max_length=_CHAIN_SAMPLERS.get(base) or 0,
            temperature=self.temperature,
            seed=int(rng.integers(2**62)),
        )
        return list(planner.plan(list(objects)).plan)


def _temperature(base: str, fold: Fold, given: float | None, temperatures: dict[str, float] | None, seed: int) -> float:
    """``given``; else ``temperatures[key]``; else calibrated on the fold's training people (as ``train`` does)."""
    if given is not None:
        return given
    key = "chain" if base in _CHAIN_SAMPLERS else base
    if temperatures is not None:
        return float(temperatures.get(key, 1.0))
    if key == "chain":
        return 1.0  # not calibrated (packseq.calibration)
    from packseq.calibration import calibrate_temperatures

    found = calibrate_temperatures(
        fold.train_orders, [s.group for s in fold.train], [base], folds=INNER_FOLDS, seed=seed
    )
    return float(found.get(base, 1.0))


# --- features ---------------------------------------------------------------------------------------------


def order_features(order: Sequence[str], vocabulary: Sequence[str]) -> np.ndarray:
    """Features of one order over ``vocabulary`` (NaN where a type is absent).

    ``[relative position of each type (copies averaged, 0 = first, 1 = last)] + [for each pair a < b of types:
    the share of copy pairs with a before b, minus 1/2] + [one-hot first type] + [one-hot last type]``.
    """
    v = len(vocabulary)
    index = {o: i for i, o in enumerate(vocabulary)}
    codes = np.array([index[o] for o in order], dtype=int)
    n = len(codes)
    rel = np.arange(n) / max(n - 1, 1)
    counts = np.bincount(codes, minlength=v).astype(float)
    present = counts > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        position = np.bincount(codes, weights=rel, minlength=v) / counts
    position[~present] = np.nan
    # before[a, b]: copy pairs with a before b (an upper-triangular count over the order)
    onehot = np.zeros((n, v))
    onehot[np.arange(n), codes] = 1.0
    seen = np.cumsum(onehot, axis=0) - onehot  # copies of each type placed before step t
    before = seen.T @ onehot  # before[a, b] = sum over b's copies of a's copies placed earlier
    i, j = np.triu_indices(v, 1)
    pairs = counts[i] * counts[j]
    with np.errstate(invalid="ignore", divide="ignore"):
        precedence = before[i, j] / pairs - 0.5
    precedence[pairs == 0] = np.nan
    first = np.zeros(v)
    last = np.zeros(v)
    if n:
        first[codes[0]] = 1.0
        last[codes[-1]] = 1.0
    return np.concatenate([position, precedence, first, last])


def _judge(kind: str, seed: int, rows: int = 400) -> Any:
    from packseq._extras import require

    require("turing", "sklearn", feature="packseq evaluate --turing")
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if kind == "boosting":
        return HistGradientBoostingClassifier(
            max_iter=BOOSTING_ROUNDS,
            max_leaf_nodes=8,
            max_bins=32,
            min_samples_leaf=max(2, min(20, rows // 20)),  # scikit-learn's 20, smaller for a small dataset
            early_stopping=False,
            random_state=seed,
        )
    return make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000))


def _judged(kind: str, x: np.ndarray, y: np.ndarray, fold: np.ndarray, seed: int) -> np.ndarray:
    """Out-of-fold P(order is the method's) for every row."""
    from threadpoolctl import threadpool_limits

    _judge(kind, seed)  # import scikit-learn first: a limit applies only to the thread pools already loaded
    out = np.zeros(len(y))
    data = x if kind == "boosting" else np.nan_to_num(x, nan=0.0)
    with threadpool_limits(1):  # a few hundred rows: threads cost more than they save, badly on a busy machine
        for f in np.unique(fold):
            test = fold == f
            keep = ~np.isnan(data[~test]).all(axis=0)  # a type no training order has says nothing
            judge = _judge(kind, seed, int((~test).sum()))
            judge.fit(data[~test][:, keep], y[~test])
            out[test] = judge.predict_proba(data[test][:, keep])[:, 1]
    return out


# --- AUC -------------------------------------------------------------------------------------------------


def weighted_auc(scores: np.ndarray, labels: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """ROC AUC (ties count 1/2) for each row of ``weights`` (shape ``(R, n)``; one weight per item).

    The Mann–Whitney form, computed for every resample at once from one sort of the scores.
    """
    _, group = np.unique(scores, return_inverse=True)
    n_groups = int(group.max()) + 1 if len(group) else 0
    onehot = np.zeros((len(scores), n_groups))
    onehot[np.arange(len(scores)), group] = 1.0
    w = np.atleast_2d(weights)
    pos = (w * (labels == 1)) @ onehot
    neg = (w * (labels == 0)) @ onehot
    below = np.cumsum(neg, axis=1) - neg
    wins = (pos * (below + 0.5 * neg)).sum(axis=1)
    total = pos.sum(axis=1) * neg.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, wins / total, np.nan)


def _permutation_p(scores: np.ndarray, labels: np.ndarray, pair: np.ndarray, observed: float, seed: int) -> float:
    """P(AUC >= observed) when the two labels of each scene are swapped at random (see the module doc)."""
    from scipy.stats import rankdata

    ranks = rankdata(scores)
    n_pairs = int(pair.max()) + 1
    method_rank = np.zeros(n_pairs)
    person_rank = np.zeros(n_pairs)
    method_rank[pair[labels == 1]] = ranks[labels == 1]
    person_rank[pair[labels == 0]] = ranks[labels == 0]
    rng = np.random.default_rng([seed, 0x7E57])
    swap = rng.random((PERMUTATIONS, n_pairs)) < 0.5
    rank_sum = np.where(swap, person_rank, method_rank).sum(axis=1)
    auc = (rank_sum - n_pairs * (n_pairs + 1) / 2) / (n_pairs * n_pairs)
    return float((1 + np.sum(auc >= observed - 1e-12)) / (1 + PERMUTATIONS))


def _roc(scores: np.ndarray, labels: np.ndarray) -> dict[str, list[float]]:
    from sklearn.metrics import roc_curve

    fpr, tpr, _ = roc_curve(labels, scores)
    return {"fpr": [round(float(v), 4) for v in fpr], "tpr": [round(float(v), 4) for v in tpr]}


# --- the τ profile ----------------------------------------------------------------------------------------


def _sign_tensors(orders: Sequence[Sequence[str]], vocabulary: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per order: sign(pos_a - pos_b) for every ordered type pair (0 where a type is absent), and presence."""
    types = list(vocabulary)
    pos = np.array([metrics.type_positions(o, types) for o in orders])
    present = ~np.isnan(pos)
    diff = pos[:, :, None] - pos[:, None, :]
    signs = np.nan_to_num(np.sign(diff), nan=0.0).reshape(len(orders), -1)
    both = (present[:, :, None] & present[:, None, :]).reshape(len(orders), -1).astype(float)
    return signs, both


def _tau_matrix(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """τ-b between every order of ``a`` and every order of ``b`` over the types both contain."""
    sa, pa = a
    sb, pb = b
    concordant = sa @ sb.T
    untied_a = np.abs(sa) @ pb.T
    untied_b = pa @ np.abs(sb).T
    with np.errstate(invalid="ignore", divide="ignore"):
        tau: np.ndarray = concordant / np.sqrt(untied_a * untied_b)
    tau[(untied_a == 0) | (untied_b == 0)] = np.nan
    return tau


@dataclass
class _Profile:
    """Which (scene, other scene) pairs enter the τ profile, and the people's own profile."""

    mask: np.ndarray
    people_signs: tuple[np.ndarray, np.ndarray]
    people: np.ndarray

    @classmethod
    def build(cls, scenes: Sequence[EvalScene], vocabulary: Sequence[str]) -> _Profile:
        signs = _sign_tensors([s.order for s in scenes], vocabulary)
        types = signs[1].reshape(len(scenes), len(vocabulary), len(vocabulary)).diagonal(axis1=1, axis2=2)
        overlap = types @ types.T
        groups = np.array([str(s.group) for s in scenes])
        mask = (overlap >= MIN_OVERLAP) & (groups[:, None] != groups[None, :])
        return cls(mask, signs, _tau_matrix(signs, signs))

    def of(self, orders: Sequence[Sequence[str]], vocabulary: Sequence[str]) -> np.ndarray:
        return _tau_matrix(_sign_tensors(orders, vocabulary), self.people_signs)

    def per_scene(self, tau: np.ndarray) -> np.ndarray:
        """Mean τ of each scene's order to the other sessions' people (NaN without a partner)."""
        use = self.mask & ~np.isnan(tau)
        counts = use.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(counts > 0, np.where(use, tau, 0.0).sum(axis=1) / counts, np.nan)

    def histogram(self, tau: np.ndarray) -> list[float]:
        values = tau[self.mask & ~np.isnan(tau)]
        counts, _ = np.histogram(values, bins=PROFILE_BINS)
        return [round(float(c) / max(len(values), 1), 5) for c in counts]


# --- the evaluation ---------------------------------------------------------------------------------------


@dataclass
class TuringEvaluation:
    """Out-of-fold judge scores, τ figures and their summaries, per method."""

    methods: list[str]
    folds: int
    scenes: list[EvalScene]
    figures: dict[str, dict[str, Any]]
    """Per method: ``auc`` / ``auc_logistic`` / ``kendall_tau`` / ``profile`` (:class:`Interval`), ``p_value`` /
    ``p_value_logistic`` (float), ``temperature`` (float or None), ``roc`` / ``roc_logistic``, ``histogram``."""
    people: dict[str, Any] = field(default_factory=dict)
    """The people's own τ profile: ``profile`` (:class:`Interval`) and ``histogram``."""
    seconds: float = 0.0
    seed: int = 0
    bins: list[float] = field(default_factory=lambda: [round(float(b), 3) for b in PROFILE_BINS])

    def to_json(self) -> dict[str, Any]:
        """``{"methods": {NAME: {figure: {"mean", "ci95"} | number}}, "people": ..., "folds", "scenes"}``."""

        def clean(value: Any) -> Any:
            if isinstance(value, Interval):
                return value.to_json()
            if isinstance(value, float) and not math.isfinite(value):
                return None
            return value

        return {
            "methods": {m: {k: clean(v) for k, v in f.items()} for m, f in self.figures.items()},
            "people": {k: clean(v) for k, v in self.people.items()},
            "profile_bins": self.bins,
            "folds": self.folds,
            "scenes": len(self.scenes),
            "seconds": round(self.seconds, 2),
        }


def evaluate_turing(
    folds: Sequence[Fold],
    methods: Sequence[str],
    *,
    seed: int = 0,
    temperature: float | None = None,
    temperatures: dict[str, float] | None = None,
    chain_options: dict[str, Any] | None = None,
    judges: Sequence[str] = JUDGES,
    progress: Progress | None = None,
) -> TuringEvaluation:
    """Fit each method on each fold's training people, draw one order per test scene, judge, summarise.

    ``temperature`` sets every sampled variant's temperature; without it each uses ``temperatures[key]``
    (family kind, or ``chain``; missing = 1), and without those each family's temperature is calibrated on
    each fold's training people by :func:`packseq.calibration.calibrate_temperatures` (``INNER_FOLDS`` folds),
    so the test people never choose it. ``temperature`` in a figure is the mean over the folds.
    """
    started = time.perf_counter()
    if judges:
        _judge(judges[0], seed)  # a missing scikit-learn fails here, before any fitting
    if temperature is not None and (not isinstance(temperature, int | float) or not 0 < temperature <= 100):
        raise InputError(f"--temperature must be a number in (0, 100], got {temperature!r}")
    scenes = [s for fold in folds for s in fold.test]
    fold_of = np.array([fold.index for fold in folds for _ in fold.test])
    if len(folds) < 2 or len(scenes) < 4 * len(folds):
        raise InputError(
            f"--turing needs at least 2 folds of at least 4 scenes each; got {len(scenes)} scenes in {len(folds)} "
            "folds (use a larger dataset or fewer --folds)"
        )
    vocabulary = sorted({o for s in scenes for o in s.order})
    people_x = np.array([order_features(s.order, vocabulary) for s in scenes])
    profile = _Profile.build(scenes, vocabulary)
    weights = cluster_weights([s.group for s in scenes], seed=seed)
    people_profile = profile.per_scene(profile.people)
    figures: dict[str, dict[str, Any]] = {}
    for name in methods:
        base, sampled = _base(name)
        orders: list[list[str]] = []
        chosen: list[float] = []
        for fold in folds:
            ctx = FitContext(fold.train_orders, seed=seed, chain_options=dict(chain_options or {}))
            fitted = fit_method(base, ctx)
            drawer: Any = fitted
            if sampled:
                used_temperature = _temperature(base, fold, temperature, temperatures, seed)
                chosen.append(used_temperature)
                drawer = _Sampler(name, fitted, used_temperature)
            for scene in fold.test:
                try:
                    orders.append(list(drawer.order(scene.order, method_rng(seed, scene.name, name))))
                except PackseqError as exc:
                    raise ModelError(f"method {name!r} on scene {scene.name}: {exc}") from exc
            if progress is not None:
                progress(f"{name}: fold {fold.index + 1}/{len(folds)}", 1)
        figures[name] = _judge_method(
            name, orders, scenes, people_x, vocabulary, fold_of, weights, profile, judges, seed
        )
        figures[name]["temperature"] = round(float(np.mean(chosen)), 4) if chosen else None
    people = {
        "profile": summarise(people_profile, weights),
        "histogram": profile.histogram(profile.people),
    }
    return TuringEvaluation(list(methods), len(folds), scenes, figures, people, time.perf_counter() - started, seed)


def _judge_method(
    name: str,
    orders: list[list[str]],
    scenes: Sequence[EvalScene],
    people_x: np.ndarray,
    vocabulary: list[str],
    fold_of: np.ndarray,
    weights: np.ndarray,
    profile: _Profile,
    judges: Sequence[str],
    seed: int,
) -> dict[str, Any]:
    n = len(scenes)
    method_x = np.array([order_features(o, vocabulary) for o in orders])
    x = np.concatenate([people_x, method_x])
    y = np.concatenate([np.zeros(n, dtype=int), np.ones(n, dtype=int)])
    fold = np.concatenate([fold_of, fold_of])
    pair = np.concatenate([np.arange(n), np.arange(n)])
    row_weights = np.concatenate([weights, weights], axis=1)
    out: dict[str, Any] = {}
    for kind in judges:
        suffix = "" if kind == JUDGES[0] else f"_{kind}"
        scores = _judged(kind, x, y, fold, seed)
        auc = float(weighted_auc(scores, y, np.ones((1, 2 * n)))[0])
        resampled = weighted_auc(scores, y, row_weights)
        lo, hi = np.nanpercentile(resampled, [2.5, 97.5])
        out[f"auc{suffix}"] = Interval(round(auc, 6), round(float(lo), 6), round(float(hi), 6))
        out[f"p_value{suffix}"] = _permutation_p(scores, y, pair, auc, seed)
        out[f"roc{suffix}"] = _roc(scores, y)
    taus = np.array([metrics.kendall_tau(o, s.order) for o, s in zip(orders, scenes, strict=True)])
    out["kendall_tau"] = summarise(taus, weights)
    tau = profile.of(orders, vocabulary)
    out["profile"] = summarise(profile.per_scene(tau), weights)
    out["histogram"] = profile.histogram(tau)
    return out
