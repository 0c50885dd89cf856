"""Attribute model: objects described by their properties, so an object never seen in training can be placed.

Every object is a feature vector ``phi(o)`` from the attribute file (:mod:`packseq.catalogue.attributes`):
log mass, log volume and fragility level (standardised over the file's objects) and 0/1 shape-class
indicators. The file's rigidity class is not used: it nearly repeats fragility and shape, and leaving it out
placed held-out objects better (``docs/models.md``). At each step the candidate ``o`` among the remaining
objects scores

    s(o | box) = w . phi(o)                           heavy, large, robust objects first (learned, not assumed)
               + v . phi(o) * (progress - 1/2)        how that preference changes as the box fills
               + r[o]                                 what the attributes miss about a *trained* object
               + S[shape(last), shape(o)]             e.g. fruit tends to follow fruit (``<start>`` row first)
               + b_same * [o == last] + b_copies * log(copies of o left)

with ``P(o) ∝ exp(s(o))`` over the distinct remaining objects: a Plackett–Luce model whose utilities are a
function of the attributes. It is fitted by penalised maximum likelihood (:mod:`packseq.models._choice`). The
residual ``r`` is a random effect with a strong Gaussian prior: an object seen often may deviate from what
its attributes predict, an object never seen has ``r = 0`` and is placed by its attributes alone.

Names are matched exactly first, then through the BoxED catalogue (``"cracker box"`` is ``003 cracker box``);
the model stores the attributes of every object of the file, so it can place them all without the file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Self

import numpy as np

from packseq.catalogue.attributes import AttributeTable, load_attributes, parse_attributes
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

__all__ = ["AttributeModel", "default_features"]


DEFAULTS: dict[str, float] = {
    "l2": 1.0,
    "l2_slope": 1.0,
    "l2_residual": 10.0,
    "l2_shape_transition": 1.0,
    "beam_width": 3,
}
"""Penalties (inverse prior variances) of each parameter group and the decoder's beam width. ``l2`` = 1 is a
unit-variance prior on each standardised attribute's weight; the others are what participant-grouped inner
cross-validation of the next-object log-likelihood chose on BoxED (``docs/models.md``)."""


@register
class AttributeModel(ChoiceModel):
    """Plackett–Luce whose utilities are a function of object attributes (plus a shrunk per-object residual).

    ``attributes``: the attribute file (a path, an :class:`AttributeTable`, or ``None`` for the packaged file);
    ``l2``, ``l2_slope``, ``l2_residual``, ``l2_shape_transition``: penalties of the attribute weights (and the
    shared coefficients), their drift, the per-object residual and the shape transitions; ``beam_width``: the
    decoder's beam.
    """

    kind = "attributes"

    def __init__(
        self,
        *,
        attributes: str | Path | AttributeTable | None = None,
        l2: float = DEFAULTS["l2"],
        l2_slope: float = DEFAULTS["l2_slope"],
        l2_residual: float = DEFAULTS["l2_residual"],
        l2_shape_transition: float = DEFAULTS["l2_shape_transition"],
        beam_width: int = 3,
    ) -> None:
        self.attributes = attributes
        self.l2 = l2
        self.l2_slope = l2_slope
        self.l2_residual = l2_residual
        self.l2_shape_transition = l2_shape_transition
        self.beam_width = beam_width

    def _validated(self) -> dict[str, Any]:
        """The numeric hyperparameters as applied (recorded in the model file's ``options``)."""
        return {
            "l2": self._positive("l2"),
            "l2_slope": self._positive("l2_slope"),
            "l2_residual": self._positive("l2_residual"),
            "l2_shape_transition": self._positive("l2_shape_transition"),
            "beam_width": self._integer("beam_width", minimum=1),
        }

    def _table(self) -> tuple[AttributeTable, str]:
        """The attribute table ``attributes`` names, and the label recorded as ``attributes_source``."""
        source = self.attributes
        if isinstance(source, AttributeTable):
            return source, source.path
        if source is not None and not isinstance(source, str | Path):
            raise ModelError(
                f"attributes model: option 'attributes' must be an attribute file path, an AttributeTable or None "
                f"(the packaged file), got {type(source).__name__}"
            )
        return load_attributes(source), "packaged" if source is None else str(Path(source))

    def fit(self, sequences: Sequences) -> Self:
        """Fit on orders whose objects the attribute file (option ``attributes``) describes."""
        opts = self._validated()
        table, label = self._table()
        self._set_state(table, {}, opts, source=label)
        keys = [[self._key(o) for o in seq] for seq in sequences]
        if len({o for seq in keys for o in seq}) < 2:
            raise ModelError("attributes model: training orders must contain at least two distinct objects")
        steps = build_steps(keys, self.index_)
        n, s = len(self.objects_), len(self.shapes_)
        k = len(self.feature_names_)
        same = (steps.obj == steps.last).astype(float)[:, None]
        shape_last = np.where(steps.last == n, s, self.shape_of_[np.minimum(steps.last, n - 1)])
        # utilities u = F w + r with w ~ N(0, I / l2) and r ~ N(0, I / l2_residual), fitted as u with the
        # marginal prior N(0, S), S = F F' / l2 + I / l2_residual: the same MAP, and far better conditioned
        # than fitting w and r separately (they trade off along directions only the prior pins down)
        features = self.features_
        prior = features @ features.T / opts["l2"] + np.eye(n) / opts["l2_residual"]
        design = Design(
            blocks=[
                Block("utility", steps.obj, n, 1.0, precision=np.linalg.inv(prior)),
                Block(
                    "slope_weights", steps.obj, n, opts["l2_slope"], weight=steps.progress - 0.5, basis=self.features_
                ),
                Block(
                    "shape_transition",
                    shape_last * s + self.shape_of_[steps.obj],
                    (s + 1) * s,
                    opts["l2_shape_transition"],
                ),
            ],
            dense=np.hstack([same, np.log(steps.count)[:, None]]),
            dense_l2=opts["l2"],
        )
        theta = fit_logit(design, steps)
        solved = np.linalg.solve(prior, theta["utility"])
        parameters = {
            "features": self.feature_names_,
            "center": self.center_,
            "scale": self.scale_,
            "weights": features.T @ solved / opts["l2"],
            "residual": solved / opts["l2_residual"],
            "slope_weights": theta["slope_weights"],
            "shape_transition": theta["shape_transition"].reshape(s + 1, s),
            "same": float(theta["dense"][0]),
            "copies": float(theta["dense"][1]),
            "trained": sorted({o for seq in keys for o in seq}),
        }
        assert len(parameters["weights"]) == k
        return self._set_state(table, parameters, opts, source=label)

    def _set_state(
        self, table: AttributeTable, parameters: dict[str, Any], options: dict[str, Any], *, source: str
    ) -> Self:
        """The fitted state from the attribute table and the parameters (missing ones: zero, for the fit's start)."""
        self._forget()
        self.table_ = table
        self.source_ = source
        self.objects_ = sorted(table.objects)
        self.index_ = {o: i for i, o in enumerate(self.objects_)}
        self.shapes_ = list(table.shapes)
        self.options_ = dict(options)
        self.beam_width_ = int(options["beam_width"])
        self.context_depth_ = 1
        self.feature_names_ = list(parameters.get("features", default_features(table)))
        raw = _raw_features(table, self.objects_, self.feature_names_)
        center, scale = _standardisation(self.feature_names_, raw)
        self.center_ = np.asarray(parameters.get("center", center), dtype=float)
        self.scale_ = np.asarray(parameters.get("scale", scale), dtype=float)
        self.features_ = (raw - self.center_) / self.scale_
        k = len(self.feature_names_)
        s = len(self.shapes_)
        self.weights_ = np.asarray(parameters.get("weights", np.zeros(k)), dtype=float)
        self.slope_weights_ = np.asarray(parameters.get("slope_weights", np.zeros(k)), dtype=float)
        self.residual_ = np.asarray(parameters.get("residual", np.zeros(len(self.objects_))), dtype=float)
        self.shape_transition_ = np.asarray(parameters.get("shape_transition", np.zeros((s + 1, s))), dtype=float)
        self.same_ = float(parameters.get("same", 0.0))
        self.copies_ = float(parameters.get("copies", 0.0))
        self.trained_ = sorted(parameters.get("trained", []))
        self.shape_of_ = np.array([self.shapes_.index(table.objects[o].shape) for o in self.objects_])
        return self

    def _key(self, name: str) -> str:
        """The attribute-file key of ``name``; :class:`UnknownObjectError` (with suggestions) if it has none."""
        return self.table_[name].name

    def knows(self, name: str) -> bool:
        """Whether the attribute file described ``name`` (so the model can place it, trained on it or not)."""
        return isinstance(name, str) and self.table_.key(name) is not None

    def utility(self, obj: str) -> float:
        """Context-free utility of ``obj`` at mid-packing (higher = packed earlier)."""
        i = self.index_[self._key(obj)]
        return float(self.features_[i] @ self.weights_ + self.residual_[i])

    def _tables(self, types: tuple[str, ...], context: tuple[str, ...]) -> ProgressTables:
        known = self._cached("known", dict)  # name -> (row of the object, its shape), None: no attributes
        if len(known) > 10_000:  # names come from requests: keep the map bounded
            known.clear()
        for c in context:  # `types` come first in `context`
            if c not in known:
                key = self.table_.key(c)
                known[c] = None if key is None else (self.index_[key], int(self.shape_of_[self.index_[key]]))
        idx = np.array([known[c][0] if known[c] is not None else self.index_[self._key(c)] for c in types])
        phi = self.features_[idx]
        n_shapes = len(self.shapes_)
        # rows of the shape-transition table: each context object's shape, then a zero row for an object
        # without attributes (history only), then <start>
        table = self._cached(
            "shape_rows",
            lambda: np.vstack(
                [self.shape_transition_[:n_shapes], np.zeros((1, n_shapes)), self.shape_transition_[n_shapes]]
            ),
        )
        rows = [n_shapes if known[c] is None else known[c][1] for c in context]
        rows.append(n_shapes + 1)
        return ProgressTables(
            static=phi @ self.weights_ + self.residual_[idx],
            drift=phi @ self.slope_weights_,
            transition=table[np.array(rows)][:, self.shape_of_[idx]],
            same=self.same_,
        )

    def to_dict(self) -> dict[str, Any]:
        """Attributes of every object, the class vocabularies, standardisation, every weight and the options."""
        self._check_fitted()
        return {
            "kind": self.kind,
            "attributes_source": self.source_,
            "objects": {o: self.table_.objects[o].to_dict() for o in self.objects_},
            "classes": {
                "shape": self.shapes_,
                "rigidity": list(self.table_.rigidities),
                "fragility": list(self.table_.fragilities),
            },
            "features": self.feature_names_,
            "center": self.center_.tolist(),
            "scale": self.scale_.tolist(),
            "weights": self.weights_.tolist(),
            "slope_weights": self.slope_weights_.tolist(),
            "residual": self.residual_.tolist(),
            "shape_transition": self.shape_transition_.tolist(),
            "same": self.same_,
            "copies": self.copies_,
            "trained": self.trained_,
            "options": dict(self.options_),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; raises :class:`ModelError` naming the bad field."""
        if not isinstance(data, dict):
            raise ModelError(f"attributes model: expected an object, got {type(data).__name__}")
        objects, classes = data.get("objects"), data.get("classes")
        if not isinstance(objects, dict) or not objects:
            raise ModelError("attributes model: field 'objects' must map object names to their attributes")
        if not isinstance(classes, dict):
            raise ModelError("attributes model: field 'classes' must declare 'shape', 'rigidity' and 'fragility'")
        document = {
            "classes": {
                "shape": classes.get("shape"),
                "rigidity": classes.get("rigidity"),
                "fragility": {str(level): "" for level in classes.get("fragility", [])} or None,
            },
            "sources": {"model": "stored in the model file"},
            "objects": [
                {"name": name, **{f: {"value": v, "source": "model"} for f, v in values.items() if v is not None}}
                if isinstance(values, dict)
                else values
                for name, values in objects.items()
            ],
        }
        try:
            table = parse_attributes(document, path="model field 'objects'")
        except Exception as exc:  # a DataError from the attribute validator, reported as a model problem
            raise ModelError(f"attributes model: {exc}") from None
        n, s = len(table.objects), len(table.shapes)
        names = field_strings(cls.kind, data, "features")
        for name in names:
            if not _known_feature(name, table):
                raise ModelError(
                    f"attributes model: field 'features' has {name!r}; expected {list(CONTINUOUS)} or "
                    f"'shape=<class>' / 'rigidity=<class>' with a class the model declares"
                )
        k = len(names)
        trained = field_strings(cls.kind, data, "trained")
        if not set(trained) <= set(table.objects):
            raise ModelError(f"attributes model: field 'trained' names objects without attributes: {trained!r:.80}")
        parameters: dict[str, Any] = {
            "features": names,
            "center": field_array(cls.kind, data, "center", (k,)),
            "scale": field_array(cls.kind, data, "scale", (k,)),
            "weights": field_array(cls.kind, data, "weights", (k,)),
            "slope_weights": field_array(cls.kind, data, "slope_weights", (k,)),
            "residual": field_array(cls.kind, data, "residual", (n,)),
            "shape_transition": field_array(cls.kind, data, "shape_transition", (s + 1, s)),
            "same": field_scalar(cls.kind, data, "same"),
            "copies": field_scalar(cls.kind, data, "copies"),
            "trained": trained,
        }
        if np.any(parameters["scale"] <= 0):
            raise ModelError("attributes model: field 'scale' must be positive")
        model = cls._from_file_options(data)
        model.attributes = table  # a refit uses the attributes the model was fitted with
        return model._set_state(table, parameters, model._validated(), source=str(data.get("attributes_source", "")))


def default_features(table: AttributeTable) -> list[str]:
    """The features a new fit uses: log mass, log volume, fragility and one indicator per shape class.

    A stored model keeps its own list, so a model fitted with other features (e.g. rigidity indicators, as
    early versions did) still loads and predicts as it was fitted.
    """
    return [*CONTINUOUS, *(f"shape={s}" for s in table.shapes)]


def _known_feature(name: str, table: AttributeTable) -> bool:
    kind, _, value = name.partition("=")
    if name in CONTINUOUS:
        return True
    return (kind == "shape" and value in table.shapes) or (kind == "rigidity" and value in table.rigidities)


def _raw_features(table: AttributeTable, objects: Sequence[str], names: Sequence[str]) -> np.ndarray:
    """The unstandardised feature matrix (one row per object, one column per feature name)."""
    columns = []
    for name in names:
        kind, _, value = name.partition("=")
        if name == "log mass":
            columns.append([np.log(table.objects[o].mass_g) for o in objects])
        elif name == "log volume":
            columns.append([np.log(table.objects[o].volume) for o in objects])
        elif name == "fragility":
            columns.append([float(table.objects[o].fragility) for o in objects])
        elif kind == "shape":
            columns.append([float(table.objects[o].shape == value) for o in objects])
        elif kind == "rigidity":
            columns.append([float(table.objects[o].rigidity == value) for o in objects])
        else:
            raise ModelError(f"attributes model: unknown feature {name!r}")
    return np.array(columns, dtype=float).T.reshape(len(objects), len(names))


CONTINUOUS = ("log mass", "log volume", "fragility")
"""Features standardised over the file's objects; class indicators stay 0/1 so each class effect has the
same prior whether the class has two members or ten."""


def _standardisation(names: Sequence[str], raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and scale of each feature: mean and standard deviation for the continuous ones, (0, 1) otherwise."""
    continuous = np.array([n in CONTINUOUS for n in names])
    sd = raw.std(axis=0)
    center = np.where(continuous, raw.mean(axis=0), 0.0)
    scale = np.where(continuous & (sd > 1e-12), sd, 1.0)
    return center, scale
