"""Train a model: the chain and every order-model family, fitted on the same sequences, with provenance."""

from __future__ import annotations

import datetime as _dt
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from packseq import __version__
from packseq.errors import ModelError, PackseqError
from packseq.markov.chain import MarkovChain
from packseq.markov.mining import DEFAULT_MIN_SUPPORT, Encoded, SupportTable, count_support
from packseq.model import Model, names_mode
from packseq.models.base import OrderModel
from packseq.planning.options import CHAIN_METHOD_NAMES
from packseq.sequences import SequenceSource, content_hash

__all__ = ["FAMILY_MAX_OBJECTS", "model_from_counts", "train_model"]

FAMILY_MAX_OBJECTS = 1000
"""Most objects the families are trained over by default: most fits grow with objects x choice steps (and
precedence's and plackett-luce's tables with objects squared), so past this ``train`` skips them with one
warning naming the option that raises it (``--family-max-objects``). The families whose fit is bounded at
any size (``OrderModel.scales``: position) are still trained; the chain has no such limit (docs/scale.md)."""


LEGACY_OPTIONS = {"attributes": "attributes"}
"""Training keywords from before per-family options, and the family each one belongs to (the CLI's
``--attributes FILE`` is ``family_options={"attributes": {"attributes": FILE}}``)."""


def train_model(
    sequences: Sequence[Sequence[str]] | SequenceSource | Encoded,
    *,
    min_support: float = DEFAULT_MIN_SUPPORT,
    self_loops: bool = True,
    min_direction_ratio: float | None = None,
    selection: Mapping[str, Any] | None = None,
    source: str | SequenceSource = "sequences",
    families: Sequence[str] | None = None,
    family_options: Mapping[str, Mapping[str, Any]] | None = None,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    **legacy_options: Any,
) -> Model:
    """Fit the chain and the families (all registered ones, or those named in ``families``).

    ``min_direction_ratio`` adds the author's direction filter to the chain (:meth:`MarkovChain.fit`);
    ``selection`` (which events and participants a BoxED folder gave) is recorded in the provenance.
    ``family_options`` maps a family kind to its hyperparameters, e.g. ``{"plackett-luce": {"l2": 3.0}}``; an
    unknown kind or option, or options for a family that is not trained, is a :class:`ModelError` naming it.
    ``attributes=path`` (from before per-family options) is the attribute family's ``attributes`` option. The
    options actually applied are recorded under ``options["family_options"]``. A family that refuses to fit
    (raises a :class:`PackseqError`) while training every family without options of its own is left out with
    a warning, and the reason is recorded under ``provenance["families_skipped"]``.
    """
    from packseq import models

    if isinstance(sequences, SequenceSource):
        source = sequences
    elif isinstance(sequences, Encoded):
        source = SequenceSource(None, str(source), "sequences", encoded=sequences)
    else:
        source = SequenceSource([tuple(s) for s in sequences], str(getattr(source, "name", source)), "sequences")
    kinds = models.available() if families is None else list(families)
    _family_options(kinds, family_options, legacy_options)  # refused before the (long) counting
    table = count_support(source.encoded)
    seqs = [s for s in source.sequences if s] if kinds else []
    return model_from_counts(
        table,
        seqs,
        source_name=source.name,
        source_kind=source.kind,
        content_hash=content_hash(source),
        min_support=min_support,
        self_loops=self_loops,
        min_direction_ratio=min_direction_ratio,
        selection=selection,
        families=families,
        family_max_objects=family_max_objects,
        family_options=family_options,
        **legacy_options,
    )


def model_from_counts(
    table: SupportTable,
    family_sequences: Sequence[Sequence[str]],
    *,
    source_name: str,
    source_kind: str,
    content_hash: str,
    min_support: float = DEFAULT_MIN_SUPPORT,
    self_loops: bool = True,
    min_direction_ratio: float | None = None,
    selection: Mapping[str, Any] | None = None,
    families: Sequence[str] | None = None,
    provenance: Mapping[str, Any] | None = None,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    family_options: Mapping[str, Mapping[str, Any]] | None = None,
    **legacy_options: Any,
) -> Model:
    """The model of counted data: every engine's counts (:mod:`packseq.engines`) become a model here.

    ``family_sequences`` are the non-empty sequences the families fit on (all of them in memory, a bounded
    sample for an engine); ``provenance`` adds entries (e.g. that sample's size) to the recorded ones.
    With more than ``family_max_objects`` objects (None: no limit) the families that do not scale
    (``OrderModel.scales``) are skipped with one warning, or, when they were asked for by name, refused.
    """
    from packseq import models

    if not table.n_sequences:
        raise ModelError(f"cannot train on {source_name!r}: it holds no non-empty sequence")
    chain = MarkovChain.fit(
        table, min_support=min_support, self_loops=self_loops, min_direction_ratio=min_direction_ratio
    )
    kinds = models.available() if families is None else list(families)
    per_family = _family_options(kinds, family_options, legacy_options)
    seqs = family_sequences if kinds else []
    fitted: dict[str, OrderModel] = {}
    skipped: dict[str, str] = {}
    if kinds and family_max_objects is not None and len(table.items) > family_max_objects:
        reason = (
            f"{len(table.items)} objects is more than the families' limit of {family_max_objects} "
            "(--family-max-objects N raises it; their fits grow with the number of objects)"
        )
        unbounded = [k for k in kinds if not models.get(k).scales]
        if families is not None and unbounded:
            raise ModelError(f"cannot train families {', '.join(unbounded)}: {reason}")
        if unbounded:
            kept = [k for k in kinds if k not in unbounded]
            also = f"; trained: {', '.join(kept)}" if kept else ""
            warnings.warn(f"model families {', '.join(unbounded)} not trained: {reason}{also}", stacklevel=3)
        skipped = dict.fromkeys(unbounded, reason)
        kinds = [k for k in kinds if k not in unbounded]
    for k in kinds:
        if k in CHAIN_METHOD_NAMES:
            raise ModelError(f"family kind {k!r} clashes with a chain method ({', '.join(CHAIN_METHOD_NAMES)})")
        try:
            fitted[k] = models.get(k)().set_params(**per_family.get(k, {})).fit(seqs)
        except PackseqError as exc:
            if families is not None or k in per_family:
                raise
            skipped[k] = str(exc)
            warnings.warn(f"model family {k!r} not trained: {exc}", stacklevel=3)
    vocabulary = chain.vocabulary
    record: dict[str, Any] = {
        "source": source_name,
        "source_kind": source_kind,
        "sequences": table.n_sequences,
        "content_hash": content_hash,
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        **(provenance or {}),
    }
    if skipped:
        record["families_skipped"] = skipped
    if selection:
        record["selection"] = dict(selection)
    options: dict[str, Any] = {"min_support": min_support, "self_loops": self_loops}
    if min_direction_ratio is not None:
        options["min_direction_ratio"] = min_direction_ratio
    applied = {k: _jsonable_options(per_family[k]) for k in sorted(per_family) if k in fitted and per_family[k]}
    if applied:
        options["family_options"] = applied
    return Model(chain, fitted, record, vocabulary, options, names_mode(vocabulary, source_kind))


def _family_options(
    kinds: Sequence[str], given: Mapping[str, Mapping[str, Any]] | None, legacy: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Per-family options, checked against the families being trained and their hyperparameters."""
    from packseq import models

    if given is not None and not isinstance(given, Mapping):
        raise ModelError(f"family_options must map family kinds to options, got {type(given).__name__}")
    out: dict[str, dict[str, Any]] = {}
    for kind, options in (given or {}).items():
        family = models.get(kind)  # an unknown kind names itself and the known ones
        if not isinstance(options, Mapping):
            raise ModelError(f"family_options[{kind!r}] must map option names to values, got {options!r:.60}")
        out[kind] = dict(options)
        family().set_params(**out[kind])  # an unknown option names itself and the family's options
    for name, value in legacy.items():
        if name not in LEGACY_OPTIONS:
            raise ModelError(
                f"unknown training option {name!r}; family hyperparameters go in family_options, "
                f"e.g. family_options={{'plackett-luce': {{'l2': 3.0}}}}"
            )
        if value is not None:
            out.setdefault(LEGACY_OPTIONS[name], {}).setdefault(name, value)
    for kind in out:
        if kind not in kinds:
            raise ModelError(
                f"options were given for the {kind} family, which is not being trained "
                f"(families: {', '.join(kinds) or 'none'})"
            )
    return out


def _jsonable_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """Options as the model file records them: JSON scalars as given, anything else (a path, a table) as text."""
    return {
        k: v if v is None or isinstance(v, str | int | float | bool) else str(getattr(v, "path", v))
        for k, v in options.items()
    }
