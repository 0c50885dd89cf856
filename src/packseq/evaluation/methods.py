"""Evaluated methods: for each name, how to fit it on training orders and how it answers a test scene.

A fitted method does two things with a test scene: (a) order the multiset the person packed, (b) under
teacher forcing, rank the distinct remaining objects given the person's true history (and, if it defines
probabilities, give their distribution). The names are

* ``random``: a uniformly random order; scored by its *expected* value (see :class:`RandomMethod`);
* ``greedy``, ``beam-n``, ``beam-3``: decoders of the thesis's Markov chain (``packseq.planning.planner``),
  looked up in the method registry (:mod:`packseq.planning.options`), so names are case-insensitive and
  ``beam`` means what it means in ``packseq plan``: the beam decoder with the default ``max_length`` (3),
  i.e. ``beam-3`` (``evaluate`` has no ``--max-length``);
* every registered :mod:`packseq.models` family by its ``kind`` (``position``, ``precedence`` and whatever
  else is registered), fitted with ``fit(sequences)`` and asked through the ``OrderModel`` interface, so a
  new family is evaluated with no change here.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from packseq.catalogue import START
from packseq.errors import InputError, ModelError, PackseqError, UnknownObjectError
from packseq.evaluation import metrics
from packseq.planning.options import PlanOptions, canonical_method, get_method

__all__ = [
    "BASELINES",
    "CHAIN_SMOOTHING",
    "RANDOM_DRAWS",
    "FitContext",
    "FittedMethod",
    "default_methods",
    "fit_method",
    "known_methods",
    "methods_of_model",
    "resolve_methods",
]

CHAIN_SMOOTHING = 0.01
"""Additive smoothing of the chain's next-object probabilities (probability scale, see :class:`ChainMethod`)."""

RANDOM_DRAWS = 200
"""Random orders drawn per scene to estimate the random baseline's expected footrule."""

CHAIN_BASELINES = ("greedy", "beam-n", "beam-3")
"""The chain decoders every report has, by their thesis names (entries of the method registry)."""
BASELINES = ("random", "position", "precedence", *CHAIN_BASELINES)
"""Methods in every report (``position`` and ``precedence`` are registered families)."""



@dataclass
class FitContext:
    """What a method is fitted on, plus a cache shared by the methods of one fold (one chain per fold)."""

    sequences: list[tuple[str, ...]]
    seed: int = 0
    chain_options: dict[str, Any] = field(default_factory=dict)
    cache: dict[str, Any] = field(default_factory=dict)
    model: Any = None
    """A fixed :class:`packseq.model.Model` (``evaluate --model``): its chain and families are used as they are,
    nothing is fitted on ``sequences``."""

    def cached(self, key: str, build: Callable[[], Any]) -> Any:
        """``build()`` once per context."""
        if key not in self.cache:
            self.cache[key] = build()
        return self.cache[key]


class FittedMethod(ABC):
    """A method fitted on one fold's training orders."""

    name: str
    probabilistic: bool = False

    @abstractmethod
    def order(self, objects: Sequence[str], rng: np.random.Generator) -> list[str]:
        """A full order of the multiset ``objects``."""

    @abstractmethod
    def next_ranking(self, history: Sequence[str], remaining: Sequence[str]) -> tuple[list[str], dict | None]:
        """Distinct remaining objects best first, and their probabilities (``None`` without probabilities)."""

    def score(self, actual: Sequence[str], rng: np.random.Generator) -> dict[str, float]:
        """Per-scene figures against the person's order ``actual`` (NaN where undefined)."""
        predicted = self.order(actual, rng)
        out = {
            "kendall_tau": metrics.kendall_tau(predicted, actual),
            "footrule": metrics.footrule(predicted, actual),
            "first_object": metrics.first_object(predicted, actual),
        }
        out.update(self.teacher_forced(actual))
        return out

    def score_unseen(
        self, actual: Sequence[str], obj: str, rng: np.random.Generator
    ) -> tuple[float, float, str | None]:
        """``(|error of obj's normalised position|, tau of the whole order, note)`` for a left-out ``obj``.

        A method that refuses a name outside its training vocabulary (``UnknownObjectError``) orders the
        rest and gets ``obj``'s copies appended last; the note says so.
        """
        note = None
        try:
            predicted = list(self.order(actual, rng))
        except UnknownObjectError:
            rest = [o for o in actual if o != obj]
            predicted = [*self.order(rest, rng), *(o for o in actual if o == obj)]
            note = "refuses objects outside its training vocabulary: they are appended last"
        error = abs(metrics.normalised_position(predicted, obj) - metrics.normalised_position(actual, obj))
        return error, metrics.kendall_tau(predicted, actual), note

    def position_errors(self, actual: Sequence[str], rng: np.random.Generator) -> dict[str, float]:
        """``|error|`` of every type's normalised position in this method's order of ``actual``."""
        predicted = list(self.order(actual, rng))
        pred = metrics.normalised_positions(predicted)
        return {o: abs(pred[o] - p) for o, p in metrics.normalised_positions(actual).items()}

    def teacher_forced(self, actual: Sequence[str]) -> dict[str, float]:
        """Mean top-1, top-3 and NLL over the steps with a real choice (two or more distinct objects left)."""
        top1: list[float] = []
        top3: list[float] = []
        nll: list[float] = []
        actual = list(actual)
        for i, obj in enumerate(actual):
            remaining = actual[i:]
            if len(set(remaining)) < 2:
                continue
            ranking, probs = self.next_ranking(actual[:i], remaining)
            t1, t3, ll = metrics.step_scores(obj, ranking, probs)
            top1.append(t1)
            top3.append(t3)
            if ll is not None:
                nll.append(ll)
        return {
            "next_top1": _mean(top1),
            "next_top3": _mean(top3),
            "nll": _mean(nll) if self.probabilistic else math.nan,
        }


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def _ranked(probs: dict[str, float]) -> list[str]:
    return sorted(probs, key=lambda o: (-probs[o], o))


class RandomMethod(FittedMethod):
    """A uniformly random order of the multiset, scored by its expected value per scene.

    Exact expectations where they are known: Kendall's tau-b is 0 (reversing an order negates tau and
    leaves the uniform distribution unchanged), first-object accuracy is ``copies of the true first type /
    n``, top-k is ``min(k, d) / d`` and the NLL is ``ln d`` with ``d`` distinct objects left. The footrule
    has no simple closed form with copies and is the mean over :data:`RANDOM_DRAWS` seeded draws.
    """

    name = "random"
    probabilistic = True

    def order(self, objects: Sequence[str], rng: np.random.Generator) -> list[str]:
        """One random order."""
        out = list(objects)
        rng.shuffle(out)
        return out

    def next_ranking(self, history: Sequence[str], remaining: Sequence[str]) -> tuple[list[str], dict | None]:
        """All distinct remaining objects equally likely (ranked by name)."""
        distinct = sorted(set(remaining))
        return distinct, {o: 1.0 / len(distinct) for o in distinct}

    def score(self, actual: Sequence[str], rng: np.random.Generator) -> dict[str, float]:
        """Expected figures of a uniformly random order."""
        types = sorted(set(actual))
        true_pos = metrics.type_positions(actual, types)
        codes = np.array([types.index(o) for o in actual])
        draws = np.tile(codes, (RANDOM_DRAWS, 1))
        draws = rng.permuted(draws, axis=1)
        total = np.zeros((RANDOM_DRAWS, len(types)))
        rows = np.repeat(np.arange(RANDOM_DRAWS), len(actual))
        np.add.at(total, (rows, draws.ravel()), np.tile(np.arange(len(actual), dtype=float), RANDOM_DRAWS))
        pos = total / np.bincount(codes, minlength=len(types))
        tau_defined = not math.isnan(float(metrics.tau_b(true_pos, true_pos)))
        steps = [len(set(actual[i:])) for i in range(len(actual))]
        steps = [d for d in steps if d >= 2]
        return {
            "kendall_tau": 0.0 if tau_defined else math.nan,
            "footrule": float(np.mean(metrics.footrule_similarity(pos, true_pos))) if len(types) > 1 else math.nan,
            "first_object": Counter(actual)[actual[0]] / len(actual),
            "next_top1": _mean([1.0 / d for d in steps]),
            "next_top3": _mean([min(3, d) / d for d in steps]),
            "nll": _mean([math.log(d) for d in steps]),
        }

    def score_unseen(
        self, actual: Sequence[str], obj: str, rng: np.random.Generator
    ) -> tuple[float, float, str | None]:
        """Expected position error over :data:`RANDOM_DRAWS` draws; tau's expectation is exactly 0."""
        n = len(actual)
        copies = sum(1 for o in actual if o == obj)
        true = metrics.normalised_position(actual, obj)
        draws = np.argsort(rng.random((RANDOM_DRAWS, n)), axis=1)[:, :copies]  # slots the copies land in
        error = float(np.mean(np.abs(draws.mean(axis=1) / (n - 1) - true)))
        types = sorted(set(actual))
        pos = metrics.type_positions(actual, types)
        tau = 0.0 if not math.isnan(float(metrics.tau_b(pos, pos))) else math.nan
        return error, tau, None

    def position_errors(self, actual: Sequence[str], rng: np.random.Generator) -> dict[str, float]:
        """Expected ``|error|`` of every type's normalised position (see :meth:`score_unseen`)."""
        return {o: self.score_unseen(actual, o, rng)[0] for o in dict.fromkeys(actual)}


class FamilyMethod(FittedMethod):
    """A registered :class:`packseq.models.base.OrderModel` family, asked through its interface."""

    probabilistic = True

    def __init__(self, name: str, model: Any) -> None:
        self.name = name
        self.model = model

    def order(self, objects: Sequence[str], rng: np.random.Generator) -> list[str]:
        """The family's own decoder."""
        return list(self.model.order(list(objects), history=(), rng=rng))

    def next_ranking(self, history: Sequence[str], remaining: Sequence[str]) -> tuple[list[str], dict | None]:
        """The family's ``next_distribution``, most probable first (ties by name)."""
        probs = self.model.next_distribution(list(history), list(remaining))
        distinct = set(remaining)
        if set(probs) - distinct:
            raise ModelError(
                f"model family {self.name!r}: next_distribution returned objects that are not remaining: "
                f"{sorted(set(probs) - distinct)}"
            )
        return _ranked(probs), probs


class ChainMethod(FittedMethod):
    """A decoder (greedy, Beam-N, Beam-3) of the thesis's first-order Markov chain.

    *Order*: the planner's full plan of the multiset (``Planner(...).plan(objects).plan``): Beam-3 restarts
    at ``<start>`` for every chunk of three, as in the thesis's VR study.

    *Teacher-forced next object*: the decoder is put in the state it would be in after the person's
    history: the last placed object, except that Beam-3 is back at ``<start>`` at the beginning of each of
    its chunks (steps 0, 3, 6, ...) and plans only to the end of the current chunk (3, 2, 1 objects ahead);
    greedy and Beam-N are at ``<start>`` only at step 0 (and whenever the last object is not a chain state,
    e.g. one left out by ``--unseen``). The top-1 prediction is the first object of the decoder's plan of the
    remaining objects from that state (:func:`restarted_chain`); the other ranks follow the chain's level
    table from that state (closest level first, then the level probability), and objects the chain cannot
    reach from it come last, by name.

    *Probabilities*: first-order transitions from that same state, restricted to the distinct remaining
    objects, with additive smoothing ``p(b) = (P(b | state) + a) / sum over remaining c of (P(c | state) + a)``,
    ``a`` = :data:`CHAIN_SMOOTHING`. Greedy and Beam-N therefore share one NLL; Beam-3's differs at its chunk
    starts.
    """

    probabilistic = True

    def __init__(
        self,
        name: str,
        model: Any,
        *,
        beam_width: int | None,
        max_length: int | None,
        seed: int,
        from_state: dict[str, Any] | None = None,
    ) -> None:
        from packseq.planning.planner import Planner

        self.name = name
        self.model = model
        self.chain = model.chain
        self.max_length = max_length
        self.beam_width = beam_width
        method = "greedy" if beam_width is None else "beam"
        options: dict[str, Any] = {"method": method, "max_length": max_length, "seed": seed}
        if beam_width is not None:
            options["beam_width"] = beam_width
        self.planner = Planner(model, **options)
        self._from_state: dict[str, Any] = {} if from_state is None else from_state
        """Restarted chains by state (see :func:`restarted_chain`), shared by the decoders of one fold."""

    def order(self, objects: Sequence[str], rng: np.random.Generator) -> list[str]:
        """The planner's full plan, unreachable objects included by its fallback."""
        return list(self.planner.plan(list(objects)).plan)

    def state(self, history: Sequence[str]) -> str:
        """The chain state the decoder is in after ``history``."""
        if not history:
            return START
        if self.max_length is not None and len(history) % self.max_length == 0:
            return START
        last = history[-1]
        return last if last in self.chain else START

    def next_ranking(self, history: Sequence[str], remaining: Sequence[str]) -> tuple[list[str], dict | None]:
        """Decoder's first pick, then the level-table order; smoothed first-order probabilities."""
        state = self.state(history)
        distinct = sorted(set(remaining))
        ranking = self._level_ranking(state, distinct)
        first = self._first_pick(history, state, remaining)
        if first is not None and first in ranking:
            ranking.remove(first)
            ranking.insert(0, first)
        return ranking, self._probabilities(state, distinct)

    def _level_ranking(self, state: str, distinct: list[str]) -> list[str]:
        wanted = set(distinct)
        out: list[str] = []
        for level in self.chain.levels(state):
            for obj, _ in level:
                if obj in wanted and obj not in out:
                    out.append(obj)
        out.extend(o for o in distinct if o not in out)
        return out

    def _first_pick(self, history: Sequence[str], state: str, remaining: Sequence[str]) -> str | None:
        lookahead = None if self.max_length is None else self.max_length - len(history) % self.max_length
        if self.beam_width is None or lookahead == 1:
            return None  # greedy's pick (and a one-object beam's) is the head of the level-table ranking
        chain = self.chain if state == START else self._restarted(state)
        known = [o for o in remaining if o in chain]
        plan = plan_from(chain, known, beam_width=self.beam_width, max_length=lookahead) if known else []
        return plan[0] if plan else None

    def _restarted(self, state: str) -> Any:
        if state not in self._from_state:
            self._from_state[state] = restarted_chain(self.chain, state)
        return self._from_state[state]

    def _probabilities(self, state: str, distinct: list[str]) -> dict[str, float]:
        successors = self.chain.successors(state) if state in self.chain else {}
        weights = {o: successors.get(o, 0.0) + CHAIN_SMOOTHING for o in distinct}
        total = sum(weights.values())
        return {o: w / total for o, w in weights.items()}


def restarted_chain(chain: Any, state: str) -> Any:
    """A copy of ``chain`` whose ``<start>`` has the transitions of ``state``.

    Decoding it from ``<start>`` is decoding ``chain`` from ``state``: nothing transitions into ``<start>``,
    so the level table of the new ``<start>`` is the level table of ``state`` (same states, same order, so
    the same tie-breaks). Built only from the chain's public API.
    """
    from packseq.markov.chain import MarkovChain

    rows = {a: chain.successors(a) for a in chain.states if a != START}
    rows[START] = chain.successors(state)
    return MarkovChain.from_probabilities(rows, states=chain.states)


def plan_from(
    chain: Any, objects: Sequence[str], *, beam_width: int | None, max_length: int | None = None
) -> list[str]:
    """The decoder's plan of ``objects`` from ``<start>`` of ``chain`` (greedy when ``beam_width`` is None)."""
    from packseq.markov import decoding

    if beam_width is None:
        return list(decoding.greedy(chain, list(objects), max_length=max_length))
    return list(decoding.beam_search(chain, list(objects), beam_width=beam_width, max_length=max_length))


def _chain_model(ctx: FitContext) -> Any:
    from packseq.training import train_model

    if ctx.model is not None:
        return ctx.model
    return ctx.cached("chain-model", lambda: train_model(ctx.sequences, families=[], **ctx.chain_options))


def _fit_chain(name: str, ctx: FitContext) -> FittedMethod:
    """A chain decoder as the registry defines it, with PlanOptions' defaults (greedy: one chunk, as the thesis)."""
    model = _chain_model(ctx)
    shared = ctx.cached("chain-from-state", dict)
    spec, defaults = get_method(name), PlanOptions()
    if spec.decoder == "greedy":
        return ChainMethod(name, model, beam_width=None, max_length=None, seed=ctx.seed, from_state=shared)
    max_length = spec.chunk_length(defaults)
    return ChainMethod(
        name, model, beam_width=defaults.beam_width, max_length=max_length, seed=ctx.seed, from_state=shared
    )


def _families() -> list[str]:
    from packseq import models

    return models.available()


def methods_of_model(model: Any) -> list[str]:
    """What a fixed model can be evaluated with: ``random``, the chain decoders, then the families it holds."""
    return list(dict.fromkeys(["random", *CHAIN_BASELINES, *sorted(getattr(model, "families", {}) or {})]))


def known_methods() -> list[str]:
    """Every method name ``--methods`` accepts: the baselines, then the other registered families."""
    return list(dict.fromkeys([*BASELINES, *_families()]))


def default_methods() -> list[str]:
    """All baselines and all registered families."""
    return known_methods()


def _evaluated_name(raw: str) -> str:
    """The registry's name (case, aliases), with ``beam`` spelled by its thesis name for the default length."""
    name = canonical_method(raw)
    if name == "beam":
        length = get_method(name).chunk_length(PlanOptions())
        name = "beam-n" if length is None else f"beam-{length}"
    return name


def resolve_methods(spec: str | Sequence[str] | None, model: Any = None) -> list[str]:
    """Method names from a ``--methods`` value (comma-separated, case-insensitive); ``None`` = the default.

    With a fixed ``model`` the methods are those it can answer (:func:`methods_of_model`).
    """
    known = known_methods() if model is None else methods_of_model(model)
    if spec is None:
        return default_methods() if model is None else known
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[str] = []
    for raw in items:
        if not raw.strip():
            continue
        name = _evaluated_name(raw)
        if name == "all":
            out.extend(known)
            continue
        if name not in known:
            what = "unknown method" if model is None else "the model has no method"
            raise InputError(f"--methods: {what} {raw.strip()!r}; expected some of {', '.join(known)}")
        out.append(name)
    if not out:
        raise InputError(f"--methods is empty; expected some of {', '.join(known)}")
    return list(dict.fromkeys(out))


def fit_method(name: str, ctx: FitContext) -> FittedMethod:
    """Fit method ``name`` on ``ctx.sequences``."""
    if name == "random":
        return RandomMethod()
    try:
        if name in CHAIN_BASELINES:
            return _fit_chain(name, ctx)
        if ctx.model is not None:
            families = getattr(ctx.model, "families", {}) or {}
            if name not in families:
                raise ModelError(f"method {name!r}: the model has no such family (it has {sorted(families)})")
            return FamilyMethod(name, families[name])
        from packseq import models

        family = models.get(name)
        return FamilyMethod(name, family().fit(ctx.sequences))
    except PackseqError:
        raise
    except Exception as exc:  # a family's own bug must name the family, not surface as a bare traceback
        raise ModelError(f"method {name!r} failed to fit on {len(ctx.sequences)} orders: {exc}") from exc
