"""Contextual Plackett–Luce: which object still on the table goes in next, given what is already in the box.

Each step of a packing order is a choice among the distinct objects left. Candidate ``o`` scores

    s(o | box) = u[o]                                  how early o is packed, all else equal
               + slope[o] * (progress - 1/2)           o drifts earlier or later as the box fills
               + T[last, o]                            o tends to follow the object just placed (``<start>`` first)
               + b_same * [o == last]                  copies of one object go in one after another
               + b_copies * log(copies of o left)      an object with many copies left is likelier next

and ``P(o) = exp(s(o)) / sum over remaining r of exp(s(r))``. Without the context terms this is the classic
Plackett–Luce ranking model; the terms are what "conditioned on what is in the box" means here: the last
object placed and how far the packing has got. All parameters are fitted jointly by penalised maximum
likelihood (see :mod:`packseq.models._choice`); the penalties are Gaussian priors, strongest on the 600
transition weights, so a transition seen a few times moves little. Defaults were chosen by participant-grouped
inner cross-validation of the next-object log-likelihood on BoxED (``docs/models.md``).

An object never seen in training gets every parameter at its prior mean 0: a neutral utility, no drift,
no transition preference. It is placed mid-way; use the attribute model to place it by its properties.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from packseq.errors import ModelError
from packseq.models._choice import (
    Block,
    ChoiceModel,
    Design,
    ProgressTables,
    build_steps,
    field_array,
    field_scalar,
    field_strings,
    fit_logit,
)
from packseq.models.base import Sequences, register

__all__ = ["PlackettLuceModel"]


DEFAULTS: dict[str, float] = {"l2": 3.0, "l2_slope": 1.0, "l2_transition": 3.0, "beam_width": 3}
"""Penalties (inverse prior variances) and the decoder's beam width, as participant-grouped inner
cross-validation of the next-object log-likelihood chose them on BoxED (``docs/models.md``)."""


@register
class PlackettLuceModel(ChoiceModel):
    """Plackett–Luce over the remaining objects with the last object and the fill level as context.

    ``l2``, ``l2_slope``, ``l2_transition``: penalties (inverse prior variances) of the utilities (and the two
    shared coefficients), the drift slopes and the transition weights; ``beam_width``: the decoder's beam.
    """

    kind = "plackett-luce"

    def __init__(
        self,
        *,
        l2: float = DEFAULTS["l2"],
        l2_slope: float = DEFAULTS["l2_slope"],
        l2_transition: float = DEFAULTS["l2_transition"],
        beam_width: int = 3,
    ) -> None:
        self.l2 = l2
        self.l2_slope = l2_slope
        self.l2_transition = l2_transition
        self.beam_width = beam_width

    def _validated(self) -> dict[str, Any]:
        """The hyperparameters as applied (and recorded in the model file's ``options``)."""
        return {
            "l2": self._positive("l2"),
            "l2_slope": self._positive("l2_slope"),
            "l2_transition": self._positive("l2_transition"),
            "beam_width": self._integer("beam_width", minimum=1),
        }

    def fit(self, sequences: Sequences) -> Self:
        """Penalised maximum likelihood of every parameter at once; see the module docstring."""
        opts = self._validated()
        vocabulary = sorted({o for seq in sequences for o in seq})
        if len(vocabulary) < 2:
            raise ModelError("plackett-luce model: training orders must contain at least two distinct objects")
        index = {o: i for i, o in enumerate(vocabulary)}
        n = len(vocabulary)
        steps = build_steps(sequences, index)
        same = (steps.obj == steps.last).astype(float)
        design = Design(
            blocks=[
                Block("utility", steps.obj, n, opts["l2"]),
                Block("slope", steps.obj, n, opts["l2_slope"], weight=steps.progress - 0.5),
                Block("transition", steps.last * n + steps.obj, (n + 1) * n, opts["l2_transition"]),
            ],
            dense=np.stack([same, np.log(steps.count)], axis=1),
            dense_l2=opts["l2"],
        )
        theta = fit_logit(design, steps)
        return self._set_state(
            vocabulary,
            theta["utility"],
            theta["slope"],
            theta["transition"].reshape(n + 1, n),
            float(theta["dense"][0]),
            float(theta["dense"][1]),
            opts,
        )

    def _set_state(
        self,
        vocabulary: Sequence[str],
        utility: np.ndarray,
        slope: np.ndarray,
        transition: np.ndarray,
        same: float,
        copies: float,
        options: dict[str, Any],
    ) -> Self:
        self._forget()
        self.vocabulary_ = list(vocabulary)
        self.index_ = {o: i for i, o in enumerate(self.vocabulary_)}
        n = len(self.vocabulary_)
        # one extra slot (index n) for an unseen object, whose parameters stay 0; row n + 1 of T is <start>
        self.utility_ = np.append(np.asarray(utility, float), 0.0)
        self.slope_ = np.append(np.asarray(slope, float), 0.0)
        t = np.zeros((n + 2, n + 1))
        t[:n, :n] = np.asarray(transition, float)[:n]
        t[n + 1, :n] = np.asarray(transition, float)[n]
        self.transition_ = t
        self.same_ = float(same)
        self.copies_ = float(copies)
        self.options_ = dict(options)
        self.beam_width_ = int(options["beam_width"])
        self.context_depth_ = 1
        return self

    def _tables(self, types: tuple[str, ...], context: tuple[str, ...]) -> ProgressTables:
        n = len(self.vocabulary_)
        kinds = np.array([self.index_.get(c, n) for c in types])
        rows = np.array([self.index_.get(c, n) for c in context] + [n + 1])  # last row: <start>
        return ProgressTables(
            static=self.utility_[kinds],
            drift=self.slope_[kinds],
            transition=self.transition_[rows][:, kinds],
            same=self.same_,
        )

    def utility(self, obj: str) -> float:
        """The context-free utility of ``obj`` (higher = packed earlier; 0 for an unseen object)."""
        return float(self.utility_[self.index_.get(obj, len(self.vocabulary_))])

    def to_dict(self) -> dict[str, Any]:
        """Vocabulary, every parameter and the options applied by the fit (JSON-ready)."""
        self._check_fitted()
        n = len(self.vocabulary_)
        transition = np.vstack([self.transition_[:n, :n], self.transition_[n + 1, :n]])
        return {
            "kind": self.kind,
            "vocabulary": self.vocabulary_,
            "utility": self.utility_[:n].tolist(),
            "slope": self.slope_[:n].tolist(),
            "transition": transition.tolist(),
            "same": self.same_,
            "copies": self.copies_,
            "options": dict(self.options_),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; raises :class:`ModelError` naming the bad field."""
        if not isinstance(data, dict):
            raise ModelError(f"plackett-luce model: expected an object, got {type(data).__name__}")
        vocabulary = field_strings(cls.kind, data, "vocabulary")
        n = len(vocabulary)
        utility = field_array(cls.kind, data, "utility", (n,))
        slope = field_array(cls.kind, data, "slope", (n,))
        transition = field_array(cls.kind, data, "transition", (n + 1, n))
        same = field_scalar(cls.kind, data, "same")
        copies = field_scalar(cls.kind, data, "copies")
        model = cls._from_file_options(data)
        return model._set_state(vocabulary, utility, slope, transition, same, copies, model._validated())
